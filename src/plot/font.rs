//! Metrics of the bundled DejaVu Sans, read from its TrueType tables (`head`, `hhea`, `hmtx`,
//! `cmap`, `kern`): the advance, left side bearing and pair kerning of every glyph. The chart
//! layout measures its text with them (the SVG asks the viewer for the same font, so the page
//! lays the text out to within kerning differences), and the PNG renderer places each glyph at
//! its pen position with them (plotters' own text drawing drops the side bearing, which spaces
//! letters unevenly).

use std::collections::HashMap;
use std::sync::OnceLock;

/// Horizontal metrics of the bundled font, in font units.
#[derive(Debug)]
pub struct Metrics {
    /// Font units per em.
    pub units_per_em: f64,
    /// Ascender (font units, positive up), from `hhea`.
    pub ascender: f64,
    /// Descender (font units, negative down), from `hhea`.
    pub descender: f64,
    /// (advance width, left side bearing) per glyph id.
    hmetrics: Vec<(u16, i16)>,
    /// Glyph id per character (BMP, from the `cmap` format 4 subtable).
    glyphs: HashMap<char, u16>,
    /// Kerning adjustments per (left glyph, right glyph), from `kern` format 0.
    kern: HashMap<(u16, u16), i16>,
}

fn u16_at(d: &[u8], o: usize) -> Option<u16> {
    Some(u16::from_be_bytes([*d.get(o)?, *d.get(o + 1)?]))
}

fn i16_at(d: &[u8], o: usize) -> Option<i16> {
    u16_at(d, o).map(|v| v as i16)
}

fn u32_at(d: &[u8], o: usize) -> Option<u32> {
    Some(u32::from_be_bytes([
        *d.get(o)?,
        *d.get(o + 1)?,
        *d.get(o + 2)?,
        *d.get(o + 3)?,
    ]))
}

impl Metrics {
    /// Reads the metrics from a TrueType font file's bytes (`None` when a table is missing or
    /// truncated).
    pub fn parse(d: &[u8]) -> Option<Metrics> {
        let n = u16_at(d, 4)? as usize;
        let mut tables = HashMap::new();
        for i in 0..n {
            let r = 12 + 16 * i;
            let tag = d.get(r..r + 4)?;
            tables.insert(tag, u32_at(d, r + 8)? as usize);
        }
        let head = *tables.get(&b"head"[..])?;
        let hhea = *tables.get(&b"hhea"[..])?;
        let hmtx = *tables.get(&b"hmtx"[..])?;
        let cmap = *tables.get(&b"cmap"[..])?;
        let units_per_em = u16_at(d, head + 18)? as f64;
        let ascender = i16_at(d, hhea + 4)? as f64;
        let descender = i16_at(d, hhea + 6)? as f64;
        let n_hmetrics = u16_at(d, hhea + 34)? as usize;
        let hmetrics = (0..n_hmetrics)
            .map(|i| Some((u16_at(d, hmtx + 4 * i)?, i16_at(d, hmtx + 4 * i + 2)?)))
            .collect::<Option<Vec<_>>>()?;
        let glyphs = Self::cmap4(d, cmap)?;
        let kern = tables
            .get(&b"kern"[..])
            .and_then(|&k| Self::kern0(d, k))
            .unwrap_or_default();
        Some(Metrics {
            units_per_em,
            ascender,
            descender,
            hmetrics,
            glyphs,
            kern,
        })
    }

    /// The character → glyph map of the Unicode BMP subtable (format 4).
    fn cmap4(d: &[u8], cmap: usize) -> Option<HashMap<char, u16>> {
        let n = u16_at(d, cmap + 2)? as usize;
        let sub = (0..n).find_map(|i| {
            let r = cmap + 4 + 8 * i;
            let (platform, encoding) = (u16_at(d, r)?, u16_at(d, r + 2)?);
            let off = cmap + u32_at(d, r + 4)? as usize;
            let unicode = platform == 0 || (platform == 3 && encoding == 1);
            (unicode && u16_at(d, off)? == 4).then_some(off)
        })?;
        let segs = u16_at(d, sub + 6)? as usize / 2;
        let ends = sub + 14;
        let starts = ends + 2 * segs + 2;
        let deltas = starts + 2 * segs;
        let ranges = deltas + 2 * segs;
        let mut map = HashMap::new();
        for s in 0..segs {
            let (end, start) = (u16_at(d, ends + 2 * s)?, u16_at(d, starts + 2 * s)?);
            let delta = u16_at(d, deltas + 2 * s)?;
            let range = u16_at(d, ranges + 2 * s)? as usize;
            if start == 0xFFFF {
                continue;
            }
            for c in start..=end {
                let g = if range == 0 {
                    c.wrapping_add(delta)
                } else {
                    let at = ranges + 2 * s + range + 2 * (c - start) as usize;
                    match u16_at(d, at)? {
                        0 => 0,
                        g => g.wrapping_add(delta),
                    }
                };
                if let Some(ch) = char::from_u32(c as u32) {
                    if g != 0 {
                        map.insert(ch, g);
                    }
                }
            }
        }
        Some(map)
    }

    /// The pairs of the first horizontal format-0 subtable of `kern`.
    fn kern0(d: &[u8], kern: usize) -> Option<HashMap<(u16, u16), i16>> {
        let n = u16_at(d, kern + 2)? as usize;
        let mut at = kern + 4;
        for _ in 0..n {
            let len = u16_at(d, at + 2)? as usize;
            let coverage = u16_at(d, at + 4)?;
            if coverage >> 8 == 0 && coverage & 1 == 1 {
                let pairs = u16_at(d, at + 6)? as usize;
                let mut m = HashMap::with_capacity(pairs);
                for p in 0..pairs {
                    let r = at + 14 + 6 * p;
                    m.insert((u16_at(d, r)?, u16_at(d, r + 2)?), i16_at(d, r + 4)?);
                }
                return Some(m);
            }
            at += len;
        }
        None
    }

    fn glyph(&self, c: char) -> u16 {
        self.glyphs.get(&c).copied().unwrap_or(0)
    }

    fn hmetric(&self, g: u16) -> (f64, f64) {
        let (adv, lsb) = self
            .hmetrics
            .get(g as usize)
            .or(self.hmetrics.last())
            .copied()
            .unwrap_or((0, 0));
        (adv as f64, lsb as f64)
    }

    /// Each character of `text` with its pen position and left side bearing, in em units
    /// (multiply by the font size in px), and the total advance.
    pub fn layout(&self, text: &str) -> (Vec<(char, f64, f64)>, f64) {
        let mut pen = 0.0;
        let mut prev: Option<u16> = None;
        let mut out = Vec::with_capacity(text.len());
        for c in text.chars() {
            let g = self.glyph(c);
            if let Some(p) = prev {
                pen += self.kern.get(&(p, g)).copied().unwrap_or(0) as f64;
            }
            let (adv, lsb) = self.hmetric(g);
            out.push((c, pen / self.units_per_em, lsb / self.units_per_em));
            pen += adv;
            prev = Some(g);
        }
        (out, pen / self.units_per_em)
    }

    /// Width of `text` at `size_px` (the CSS font size: px per em).
    pub fn width(&self, text: &str, size_px: f64) -> f64 {
        self.layout(text).1 * size_px
    }
}

/// The metrics of the bundled DejaVu Sans.
pub fn metrics() -> &'static Metrics {
    static M: OnceLock<Metrics> = OnceLock::new();
    M.get_or_init(|| Metrics::parse(super::FONT).expect("the bundled DejaVu Sans parses"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bundled_font_metrics_are_read() {
        let m = metrics();
        assert_eq!(m.units_per_em, 2048.0);
        assert!(m.ascender > 1500.0 && m.descender < -300.0);
        // 'i' is narrower than 'm', every character of the charts is mapped.
        assert!(m.width("i", 10.0) < m.width("m", 10.0) / 2.0);
        for c in "θμσ±–°²₀ (N/mm²)".chars() {
            assert!(m.glyphs.contains_key(&c), "{c}");
        }
        // Kerning pairs exist (e.g. "AV" is narrower than "A" + "V").
        assert!(!m.kern.is_empty());
        assert!(m.width("AV", 10.0) < m.width("A", 10.0) + m.width("V", 10.0));
        // The pen moves by the advances.
        let (g, w) = m.layout("ab");
        assert_eq!(g[0].1, 0.0);
        assert!(g[1].1 > 0.0 && w > g[1].1);
    }
}
