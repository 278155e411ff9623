//! The two renderers of a [`super::layout::Layout`]: SVG text (groups with their `data-*`
//! attributes, text for the viewer to set in DejaVu Sans) and PNG pixels (shapes through
//! plotters' bitmap backend, then every glyph placed at its pen position with the bundled font).

use super::font::metrics;
use super::layout::{num, Anchor, Item, Layout, Rgb};
use plotters::prelude::*;
use std::fmt::Write as _;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A pixel coordinate with at most two decimals.
fn c(v: f64) -> String {
    let s = format!("{v:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

fn hex((r, g, b): Rgb) -> String {
    format!("#{r:02x}{g:02x}{b:02x}")
}

fn data_attrs(data: &[(String, String)]) -> String {
    data.iter()
        .map(|(k, v)| format!(" data-{k}=\"{}\"", esc(v)))
        .collect()
}

/// The SVG document of a layout; `data` goes on the root element as `data-*` attributes.
pub(crate) fn svg(l: &Layout, data: &[(String, String)]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"chart\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"DejaVu Sans, Verdana, sans-serif\"{}>",
        data_attrs(data),
        w = l.width,
        h = l.height
    );
    let _ = writeln!(
        s,
        "<rect width=\"{}\" height=\"{}\" fill=\"#ffffff\"/>",
        l.width, l.height
    );
    for it in &l.items {
        match it {
            Item::Group { class, data } => {
                let _ = writeln!(s, "<g class=\"{}\"{}>", esc(class), data_attrs(data));
            }
            Item::End => s.push_str("</g>\n"),
            Item::Line {
                pts,
                colour,
                width,
                dash,
            } => {
                let p: Vec<String> = pts
                    .iter()
                    .map(|(x, y)| format!("{},{}", c(*x), c(*y)))
                    .collect();
                let _ = writeln!(
                    s,
                    "<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"{}\"{}/>",
                    p.join(" "),
                    hex(*colour),
                    num(*width),
                    dash.map(|(a, b)| format!(" stroke-dasharray=\"{} {}\"", num(a), num(b)))
                        .unwrap_or_default()
                );
            }
            Item::Dot {
                c: (x, y),
                r,
                colour,
                open,
            } => {
                let paint = if *open {
                    format!(
                        "fill=\"#ffffff\" stroke=\"{}\" stroke-width=\"1.5\"",
                        hex(*colour)
                    )
                } else {
                    format!("fill=\"{}\"", hex(*colour))
                };
                let _ = writeln!(
                    s,
                    "<circle cx=\"{}\" cy=\"{}\" r=\"{}\" {paint}/>",
                    c(*x),
                    c(*y),
                    num(*r)
                );
            }
            Item::Rect {
                class,
                x,
                y,
                w,
                h,
                fill,
                stroke,
                data,
            } => {
                let _ = writeln!(
                    s,
                    "<rect class=\"{class}\" x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"{}\" stroke=\"{}\"{}/>",
                    c(*x),
                    c(*y),
                    c(*w),
                    c(*h),
                    fill.map(hex).unwrap_or_else(|| "none".into()),
                    stroke.map(hex).unwrap_or_else(|| "none".into()),
                    data_attrs(data)
                );
            }
            Item::Text {
                class,
                x,
                y,
                text,
                size,
                anchor,
                vertical,
                colour,
            } => {
                let a = match anchor {
                    Anchor::Start => "start",
                    Anchor::Middle => "middle",
                    Anchor::End => "end",
                };
                let _ = writeln!(
                    s,
                    "<text class=\"{class}\" x=\"{}\" y=\"{}\" font-size=\"{}\" text-anchor=\"{a}\" fill=\"{}\"{}>{}</text>",
                    c(*x),
                    c(*y),
                    num(*size),
                    hex(*colour),
                    if *vertical {
                        format!(" transform=\"rotate(-90 {} {})\"", c(*x), c(*y))
                    } else {
                        String::new()
                    },
                    esc(text)
                );
            }
        }
    }
    s.push_str("</svg>\n");
    s
}

/// Dashes of a polyline: the (dash, gap) pattern walked along it.
fn dashes(pts: &[(f64, f64)], (on, off): (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    let (mut drawing, mut left) = (true, on);
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let mut t = 0.0;
        if drawing && cur.is_empty() {
            cur.push(a);
        }
        while len - t > left {
            t += left;
            let p = (a.0 + (b.0 - a.0) * t / len, a.1 + (b.1 - a.1) * t / len);
            if drawing {
                cur.push(p);
                out.push(std::mem::take(&mut cur));
            } else {
                cur = vec![p];
            }
            drawing = !drawing;
            left = if drawing { on } else { off };
        }
        left -= len - t;
        if drawing {
            cur.push(b);
        }
    }
    if cur.len() >= 2 {
        out.push(cur);
    }
    out
}

fn colour((r, g, b): Rgb) -> RGBColor {
    RGBColor(r, g, b)
}

fn ipt((x, y): (f64, f64)) -> (i32, i32) {
    (x.round() as i32, y.round() as i32)
}

/// The shapes of a layout into an RGB buffer of its size.
fn draw_shapes(l: &Layout, buf: &mut [u8]) -> Result<(), String> {
    let root = BitMapBackend::with_buffer(buf, (l.width, l.height)).into_drawing_area();
    let e = |e: plotters::drawing::DrawingAreaErrorKind<_>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    for it in &l.items {
        match it {
            Item::Line {
                pts,
                colour: col,
                width,
                dash,
            } => {
                let style = colour(*col).stroke_width(width.round().max(1.0) as u32);
                let parts = match dash {
                    Some(d) => dashes(pts, *d),
                    None => vec![pts.clone()],
                };
                for p in parts {
                    root.draw(&PathElement::new(
                        p.into_iter().map(ipt).collect::<Vec<_>>(),
                        style,
                    ))
                    .map_err(e)?;
                }
            }
            Item::Dot {
                c,
                r,
                colour: col,
                open,
            } => {
                let r = r.round() as i32;
                if *open {
                    root.draw(&Circle::new(ipt(*c), r, WHITE.filled()))
                        .map_err(e)?;
                    root.draw(&Circle::new(ipt(*c), r, colour(*col).stroke_width(1)))
                        .map_err(e)?;
                } else {
                    root.draw(&Circle::new(ipt(*c), r, colour(*col).filled()))
                        .map_err(e)?;
                }
            }
            Item::Rect {
                x,
                y,
                w,
                h,
                fill,
                stroke,
                ..
            } => {
                let corners = [ipt((*x, *y)), ipt((x + w, y + h))];
                if let Some(f) = fill {
                    root.draw(&Rectangle::new(corners, colour(*f).filled()))
                        .map_err(e)?;
                }
                if let Some(s) = stroke {
                    root.draw(&Rectangle::new(corners, colour(*s).stroke_width(1)))
                        .map_err(e)?;
                }
            }
            Item::Group { .. } | Item::End | Item::Text { .. } => {}
        }
    }
    root.present().map_err(e)?;
    Ok(())
}

/// Every text of a layout blended into the RGB buffer, glyph by glyph: each glyph's outline
/// rasterised by plotters' font backend (the bundled font) and placed at its pen position plus
/// its left side bearing.
fn draw_texts(l: &Layout, buf: &mut [u8]) {
    super::ensure_fonts();
    let m = metrics();
    let (w, h) = (l.width as i32, l.height as i32);
    // plotters (ab_glyph) scales glyphs to ascender − descender = its size.
    let height_em = (m.ascender - m.descender) / m.units_per_em;
    for it in &l.items {
        let Item::Text {
            x,
            y,
            text,
            size,
            anchor,
            vertical,
            colour: (r, g, b),
            ..
        } = it
        else {
            continue;
        };
        let (glyphs, advance) = m.layout(text);
        let shift = match anchor {
            Anchor::Start => 0.0,
            Anchor::Middle => -advance * size / 2.0,
            Anchor::End => -advance * size,
        };
        let font = ("sans-serif", size * height_em).into_font();
        let half = (size * height_em / 2.0) as i32;
        for (ch, pen, lsb) in glyphs {
            if ch == ' ' {
                continue;
            }
            let gx = (shift + (pen + lsb) * size).floor() as i32;
            let mut plot = |px: i32, py: i32, cov: f32| -> Result<(), ()> {
                // Along the baseline u, down from it v.
                let (u, v) = (gx + px, py - half);
                let (sx, sy) = if *vertical {
                    (x.round() as i32 + v, y.round() as i32 - u)
                } else {
                    (x.round() as i32 + u, y.round() as i32 + v)
                };
                if sx >= 0 && sy >= 0 && sx < w && sy < h {
                    let i = 3 * (sy * w + sx) as usize;
                    let a = cov.clamp(0.0, 1.0) as f64;
                    for (k, c) in [*r, *g, *b].into_iter().enumerate() {
                        let old = buf[i + k] as f64;
                        buf[i + k] = (old * (1.0 - a) + c as f64 * a).round() as u8;
                    }
                }
                Ok(())
            };
            let _ = font.draw(&ch.to_string(), (0, 0), &mut plot);
        }
    }
}

/// The RGB pixels of a layout (3 bytes a pixel, rows top to bottom).
pub(crate) fn rgb(l: &Layout) -> Result<Vec<u8>, String> {
    let mut buf = vec![255u8; (l.width * l.height * 3) as usize];
    draw_shapes(l, &mut buf)?;
    draw_texts(l, &mut buf);
    Ok(buf)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dashed_line_is_cut_into_its_pattern() {
        let d = dashes(&[(0.0, 0.0), (25.0, 0.0)], (6.0, 4.0));
        // 0–6, 10–16, 20–25.
        assert_eq!(d.len(), 3, "{d:?}");
        assert_eq!(d[1], vec![(10.0, 0.0), (16.0, 0.0)]);
        assert_eq!(d[2], vec![(20.0, 0.0), (25.0, 0.0)]);
    }
}
