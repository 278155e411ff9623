//! Metrics of the bundled DejaVu Sans through `ab_glyph` (the font library plotters already uses
//! for its text): the advance, left side bearing and pair kerning of every glyph. The chart
//! layout measures its text with them (the SVG asks the viewer for the same font, so the page
//! lays the text out to within kerning differences), and the PNG renderer places each glyph at
//! its pen position with them (plotters' own text drawing drops the side bearing, which spaces
//! letters unevenly).

use ab_glyph::{Font, FontRef, GlyphId};
use std::sync::OnceLock;

/// Horizontal metrics of the bundled font, in font units.
#[derive(Debug)]
pub struct Metrics {
    /// Font units per em.
    pub units_per_em: f64,
    /// Ascender (font units, positive up).
    pub ascender: f64,
    /// Descender (font units, negative down).
    pub descender: f64,
    font: FontRef<'static>,
}

impl Metrics {
    /// Reads the metrics from a TrueType font file's bytes (`None` when it does not parse).
    pub fn parse(d: &'static [u8]) -> Option<Metrics> {
        let font = FontRef::try_from_slice(d).ok()?;
        Some(Metrics {
            units_per_em: font.units_per_em()? as f64,
            ascender: font.ascent_unscaled() as f64,
            descender: font.descent_unscaled() as f64,
            font,
        })
    }

    /// The glyph of `c` (0, the font's missing-glyph box, when it has none).
    fn glyph(&self, c: char) -> GlyphId {
        self.font.glyph_id(c)
    }

    /// True when the font has a glyph for `c`.
    pub fn has_glyph(&self, c: char) -> bool {
        self.glyph(c).0 != 0
    }

    /// Each character of `text` with its pen position and left side bearing, in em units
    /// (multiply by the font size in px), and the total advance.
    pub fn layout(&self, text: &str) -> (Vec<(char, f64, f64)>, f64) {
        let mut pen = 0.0;
        let mut prev: Option<GlyphId> = None;
        let mut out = Vec::with_capacity(text.len());
        for c in text.chars() {
            let g = self.glyph(c);
            if let Some(p) = prev {
                pen += self.font.kern_unscaled(p, g) as f64;
            }
            let adv = self.font.h_advance_unscaled(g) as f64;
            let lsb = self.font.h_side_bearing_unscaled(g) as f64;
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
        for c in "θμσ±–°²₀ (N/mm²)".chars().filter(|c| *c != ' ') {
            assert!(m.has_glyph(c), "{c}");
        }
        // Kerning pairs exist (e.g. "AV" is narrower than "A" + "V").
        assert!(m.width("AV", 10.0) < m.width("A", 10.0) + m.width("V", 10.0));
        // The pen moves by the advances.
        let (g, w) = m.layout("ab");
        assert_eq!(g[0].1, 0.0);
        assert!(g[1].1 > 0.0 && w > g[1].1);
    }
}
