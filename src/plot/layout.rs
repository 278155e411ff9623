//! The chart's layout as a display list in pixels, shared by the SVG and PNG renderers so the
//! two look the same: title, light grid, axes with ticks labelled for their range, the series,
//! and the legend below the plot area (outside the data). Text is measured with the bundled
//! font's metrics ([`super::font`]), so labels are placed where they do not collide.

use super::font::metrics;
use super::{Chart, Series, SeriesKind};

/// An sRGB colour.
pub(crate) type Rgb = (u8, u8, u8);

/// Horizontal anchor of a text.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Anchor {
    Start,
    Middle,
    End,
}

/// One drawing instruction; coordinates in pixels, y down.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Item {
    /// Opens an SVG group with a class and `data-*` attributes (ignored by the PNG renderer).
    Group {
        class: String,
        data: Vec<(String, String)>,
    },
    /// Closes the innermost group.
    End,
    /// A polyline; `dash` is (dash, gap) in px.
    Line {
        pts: Vec<(f64, f64)>,
        colour: Rgb,
        width: f64,
        dash: Option<(f64, f64)>,
    },
    /// A circle, filled or (`open`) outlined on white.
    Dot {
        c: (f64, f64),
        r: f64,
        colour: Rgb,
        open: bool,
    },
    /// A rectangle, filled and/or outlined.
    Rect {
        class: &'static str,
        x: f64,
        y: f64,
        w: f64,
        h: f64,
        fill: Option<Rgb>,
        stroke: Option<Rgb>,
        data: Vec<(String, String)>,
    },
    /// A line of text at its baseline; `vertical` rotates it by −90° (reading upwards).
    Text {
        class: &'static str,
        x: f64,
        y: f64,
        text: String,
        size: f64,
        anchor: Anchor,
        vertical: bool,
        colour: Rgb,
    },
}

/// Matplotlib's "tab10" colours: distinct and readable on white.
pub(crate) const PALETTE: [Rgb; 10] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
];

const INK: Rgb = (29, 29, 31);
const MUTED: Rgb = (85, 85, 85);
const GRID: Rgb = (232, 232, 232);
const FRAME: Rgb = (160, 160, 160);
const MARGIN: f64 = 10.0;
const TICK_FONT: f64 = 12.0;
const AXIS_FONT: f64 = 13.0;
const LEGEND_FONT: f64 = 12.0;
const LEGEND_LINE: f64 = 16.0;
const LEGEND_SYMBOL: f64 = 26.0;
const LEGEND_GAP: f64 = 18.0;
const TICK_LEN: f64 = 4.0;

/// Tick step for `span` with about `target` intervals: 1, 2 or 5 × a power of ten.
pub(crate) fn nice_step(span: f64, target: f64) -> f64 {
    let raw = (span / target.max(1.0)).abs().max(1e-300);
    let mag = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw * (1.0 - 1e-9))
        .unwrap_or(10.0 * mag)
}

/// The next larger 1-2-5 step.
fn next_step(step: f64) -> f64 {
    nice_step(step * 1.0001, 1.0)
}

/// Decimals that show a multiple of `step` exactly (0 for 1, 5, 10…; 1 for 0.2…).
pub(crate) fn decimals(step: f64) -> usize {
    (0..=9)
        .find(|&d| {
            let v = step * 10f64.powi(d as i32);
            (v - v.round()).abs() < 1e-6 * v.abs().max(1.0)
        })
        .unwrap_or(9)
}

/// A tick label: `v` with the decimals of `step` ("100", "0.25", never "100.0" for a step of
/// 20; "−0.4" with a minus sign), in scientific notation for very large or very small steps.
pub(crate) fn tick_label(v: f64, step: f64) -> String {
    if !(1e-5..1e6).contains(&step) {
        return format!("{v:.1e}");
    }
    let d = decimals(step);
    let s = format!("{v:.d$}");
    // "-0" and "-0.00" read as zero; a negative number gets a minus sign, not a hyphen.
    let digits = s.trim_start_matches('-');
    if s.starts_with('-') && !digits.chars().all(|c| c == '0' || c == '.') {
        format!("\u{2212}{digits}")
    } else {
        digits.to_string()
    }
}

/// Multiples of `step` inside [lo, hi].
fn ticks(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    (first..=last.max(first - 1))
        .map(|k| k as f64 * step)
        .filter(|v| *v >= lo - 1e-9 * step && *v <= hi + 1e-9 * step)
        .collect()
}

fn text_w(t: &str, size: f64) -> f64 {
    metrics().width(t, size)
}

/// Number formatting for `data-*` attributes: the shortest text that reads back as the same
/// number.
pub(crate) fn num(v: f64) -> String {
    format!("{v}")
}

/// Breaks `text` into lines at most `max_w` px wide at `size` (at spaces; a single word longer
/// than that stays whole).
fn wrap(text: &str, size: f64, max_w: f64) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut cur = String::new();
    for w in text.split(' ') {
        let cand = if cur.is_empty() {
            w.to_string()
        } else {
            format!("{cur} {w}")
        };
        if !cur.is_empty() && text_w(&cand, size) > max_w {
            lines.push(std::mem::take(&mut cur));
            cur = w.to_string();
        } else {
            cur = cand;
        }
    }
    if !cur.is_empty() || lines.is_empty() {
        lines.push(cur);
    }
    lines
}

/// One legend entry: the series' symbol and its label (wrapped).
struct Entry<'a> {
    series: &'a Series,
    lines: Vec<String>,
    width: f64,
}

/// The pixel ↔ data mapping of the plot area.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Frame {
    pub left: f64,
    pub top: f64,
    pub width: f64,
    pub height: f64,
    pub x: (f64, f64),
    pub y: (f64, f64),
}

impl Frame {
    fn px(&self, (x, y): (f64, f64)) -> (f64, f64) {
        (
            self.left + (x - self.x.0) / (self.x.1 - self.x.0) * self.width,
            self.top + self.height - (y - self.y.0) / (self.y.1 - self.y.0) * self.height,
        )
    }
}

/// The laid-out chart: its size (the height can grow to make room for the legend) and items.
pub(crate) struct Layout {
    pub width: u32,
    pub height: u32,
    pub items: Vec<Item>,
}

fn finite(p: &(f64, f64)) -> bool {
    p.0.is_finite() && p.1.is_finite()
}

impl Chart {
    /// The legend: one entry per distinct (label, kind, colour) of the drawn series.
    fn entries(&self, max_w: f64) -> Vec<Entry<'_>> {
        let mut out: Vec<Entry> = Vec::new();
        for s in &self.series {
            if s.label.is_empty() || !s.points.iter().any(finite) {
                continue;
            }
            if out.iter().any(|e| {
                e.series.label == s.label && e.series.kind == s.kind && e.series.colour == s.colour
            }) {
                continue;
            }
            let lines = wrap(&s.label, LEGEND_FONT, max_w - LEGEND_SYMBOL - 6.0);
            let width = LEGEND_SYMBOL
                + 6.0
                + lines
                    .iter()
                    .map(|l| text_w(l, LEGEND_FONT))
                    .fold(0.0, f64::max);
            out.push(Entry {
                series: s,
                lines,
                width,
            });
        }
        out
    }

    /// The title's font size: 16 px, shrunk to fit the width (down to 10 px).
    fn title_size(&self) -> f64 {
        let w = self.width_px as f64;
        let mut title_size: f64 = 16.0;
        while title_size > 10.0 && text_w(&self.title, title_size) > w - 2.0 * MARGIN {
            title_size -= 1.0;
        }
        title_size
    }

    /// The x ticks with their labels: the caller's, or about one per 80 px with labels at
    /// least 12 px apart over a plot `plot_w` wide.
    fn x_ticks(&self, (x0, x1): (f64, f64), plot_w: f64) -> Vec<(f64, String)> {
        if let Some(t) = &self.x_ticks {
            return t.clone();
        }
        let mut step = nice_step(x1 - x0, plot_w / 80.0);
        loop {
            let t: Vec<(f64, String)> = ticks(x0, x1, step)
                .into_iter()
                .map(|v| (v, tick_label(v, step)))
                .collect();
            let widest = t
                .iter()
                .map(|(_, l)| text_w(l, TICK_FONT))
                .fold(0.0, f64::max);
            if widest + 12.0 <= step / (x1 - x0) * plot_w || t.len() <= 2 {
                break t;
            }
            step = next_step(step);
        }
    }

    /// Lays the chart out.
    pub(crate) fn layout(&self) -> Layout {
        let w = self.width_px as f64;
        let ((x0, x1), (y0, y1)) = self.bounds();
        let mut items = Vec::new();
        let title_size = self.title_size();
        let top = MARGIN + title_size * 1.3 + 10.0;
        // Legend below the x-axis title, in columns of the widest entry.
        let entries = self.entries(w - 2.0 * MARGIN);
        let legend = LegendGrid::new(&entries, w - 2.0 * MARGIN);
        let x_band = TICK_LEN + 6.0 + TICK_FONT + 8.0 + AXIS_FONT + 4.0;
        // The plot keeps at least half the requested height; the picture grows otherwise.
        let plot_h_wanted = self.height_px as f64 - top - x_band - legend.height() - MARGIN;
        let min_h = 0.5 * self.height_px as f64;
        let height = if plot_h_wanted < min_h {
            self.height_px as f64 + (min_h - plot_h_wanted)
        } else {
            self.height_px as f64
        };
        let plot_h = plot_h_wanted.max(min_h);
        // y ticks: about one per 45 px.
        let y_step = nice_step(y1 - y0, plot_h / 45.0);
        let y_ticks = ticks(y0, y1, y_step);
        let y_labels: Vec<String> = y_ticks.iter().map(|v| tick_label(*v, y_step)).collect();
        let y_lab_w = y_labels
            .iter()
            .map(|l| text_w(l, TICK_FONT))
            .fold(0.0, f64::max);
        let left = MARGIN + AXIS_FONT * 1.3 + 8.0 + y_lab_w + 6.0 + TICK_LEN;
        let guess_right = MARGIN + 20.0;
        let x_ticks = self.x_ticks((x0, x1), w - left - guess_right);
        // Room on the right for the last tick label's half.
        let right_pad = x_ticks
            .last()
            .map(|(_, l)| text_w(l, TICK_FONT) / 2.0 + 2.0)
            .unwrap_or(0.0)
            .max(16.0);
        let frame = Frame {
            left,
            top,
            width: w - left - MARGIN - right_pad,
            height: plot_h,
            x: (x0, x1),
            y: (y0, y1),
        };
        items.push(Item::Text {
            class: "title",
            x: w / 2.0,
            y: MARGIN + title_size,
            text: self.title.clone(),
            size: title_size,
            anchor: Anchor::Middle,
            vertical: false,
            colour: INK,
        });
        grid_items(&mut items, &frame, &x_ticks, &y_ticks);
        x_axis_items(&mut items, &frame, &x_ticks, &self.x_label);
        y_axis_items(&mut items, &frame, &y_ticks, &y_labels, &self.y_label);
        for s in &self.series {
            series_items(&mut items, s, &frame);
        }
        legend.items(&mut items, top + plot_h + x_band + 6.0);
        Layout {
            width: self.width_px,
            height: height.round() as u32,
            items,
        }
    }
}

/// The legend's entries in columns of the widest one.
struct LegendGrid<'e, 'a> {
    rows: Vec<&'e [Entry<'a>]>,
    col_w: f64,
}

impl<'e, 'a> LegendGrid<'e, 'a> {
    /// `entries` in as many columns as fit `avail` px.
    fn new(entries: &'e [Entry<'a>], avail: f64) -> Self {
        let col_w = entries.iter().map(|e| e.width).fold(0.0, f64::max);
        let cols = (((avail + LEGEND_GAP) / (col_w + LEGEND_GAP)).floor() as usize).max(1);
        LegendGrid {
            rows: entries.chunks(cols).collect(),
            col_w,
        }
    }

    /// Lines of a row (its entry with the most lines).
    fn row_h(r: &[Entry]) -> f64 {
        r.iter().map(|e| e.lines.len()).max().unwrap_or(1) as f64
    }

    /// The legend's height (px), 0 without entries.
    fn height(&self) -> f64 {
        if self.rows.is_empty() {
            0.0
        } else {
            self.rows.iter().map(|r| Self::row_h(r)).sum::<f64>() * LEGEND_LINE + 10.0
        }
    }

    /// The legend's items, its first row at `y`.
    fn items(&self, items: &mut Vec<Item>, mut y: f64) {
        if self.rows.is_empty() {
            return;
        }
        items.push(Item::Group {
            class: "legend".into(),
            data: vec![],
        });
        for row in &self.rows {
            for (k, e) in row.iter().enumerate() {
                let x = MARGIN + k as f64 * (self.col_w + LEGEND_GAP);
                let mid = y + LEGEND_LINE / 2.0;
                legend_symbol(items, e.series, x, mid);
                for (i, l) in e.lines.iter().enumerate() {
                    items.push(Item::Text {
                        class: "legend-label",
                        x: x + LEGEND_SYMBOL + 6.0,
                        y: mid + LEGEND_FONT * 0.35 + i as f64 * LEGEND_LINE,
                        text: l.clone(),
                        size: LEGEND_FONT,
                        anchor: Anchor::Start,
                        vertical: false,
                        colour: INK,
                    });
                }
            }
            y += Self::row_h(row) * LEGEND_LINE;
        }
        items.push(Item::End);
    }
}

/// The light grid at the ticks and the plot frame (with its data ranges as attributes).
fn grid_items(items: &mut Vec<Item>, frame: &Frame, x_ticks: &[(f64, String)], y_ticks: &[f64]) {
    let (left, top) = (frame.left, frame.top);
    let bottom = top + frame.height;
    let ((x0, x1), (y0, y1)) = (frame.x, frame.y);
    items.push(Item::Group {
        class: "grid".into(),
        data: vec![],
    });
    for (v, _) in x_ticks {
        let (px, _) = frame.px((*v, y0));
        items.push(Item::Line {
            pts: vec![(px, top), (px, bottom)],
            colour: GRID,
            width: 1.0,
            dash: None,
        });
    }
    for v in y_ticks {
        let (_, py) = frame.px((x0, *v));
        items.push(Item::Line {
            pts: vec![(left, py), (left + frame.width, py)],
            colour: GRID,
            width: 1.0,
            dash: None,
        });
    }
    items.push(Item::End);
    items.push(Item::Rect {
        class: "plot-frame",
        x: left,
        y: top,
        w: frame.width,
        h: frame.height,
        fill: None,
        stroke: Some(FRAME),
        data: vec![
            ("x-min".into(), num(x0)),
            ("x-max".into(), num(x1)),
            ("y-min".into(), num(y0)),
            ("y-max".into(), num(y1)),
        ],
    });
}

/// The x axis: ticks, their labels and the axis title.
fn x_axis_items(items: &mut Vec<Item>, frame: &Frame, x_ticks: &[(f64, String)], label: &str) {
    let bottom = frame.top + frame.height;
    items.push(Item::Group {
        class: "axis x".into(),
        data: vec![],
    });
    for (v, l) in x_ticks {
        let (px, _) = frame.px((*v, frame.y.0));
        items.push(Item::Line {
            pts: vec![(px, bottom), (px, bottom + TICK_LEN)],
            colour: MUTED,
            width: 1.0,
            dash: None,
        });
        items.push(Item::Text {
            class: "tick",
            x: px,
            y: bottom + TICK_LEN + 4.0 + TICK_FONT * 0.8,
            text: l.clone(),
            size: TICK_FONT,
            anchor: Anchor::Middle,
            vertical: false,
            colour: MUTED,
        });
    }
    items.push(Item::Text {
        class: "axis-label",
        x: frame.left + frame.width / 2.0,
        y: bottom + TICK_LEN + 6.0 + TICK_FONT + 8.0 + AXIS_FONT * 0.8,
        text: label.to_string(),
        size: AXIS_FONT,
        anchor: Anchor::Middle,
        vertical: false,
        colour: INK,
    });
    items.push(Item::End);
}

/// The y axis: ticks, their labels and the (vertical) axis title.
fn y_axis_items(
    items: &mut Vec<Item>,
    frame: &Frame,
    y_ticks: &[f64],
    y_labels: &[String],
    label: &str,
) {
    let left = frame.left;
    items.push(Item::Group {
        class: "axis y".into(),
        data: vec![],
    });
    for (v, l) in y_ticks.iter().zip(y_labels) {
        let (_, py) = frame.px((frame.x.0, *v));
        items.push(Item::Line {
            pts: vec![(left - TICK_LEN, py), (left, py)],
            colour: MUTED,
            width: 1.0,
            dash: None,
        });
        items.push(Item::Text {
            class: "tick",
            x: left - TICK_LEN - 4.0,
            y: py + TICK_FONT * 0.35,
            text: l.clone(),
            size: TICK_FONT,
            anchor: Anchor::End,
            vertical: false,
            colour: MUTED,
        });
    }
    items.push(Item::Text {
        class: "axis-label",
        x: MARGIN + AXIS_FONT * 0.9,
        y: frame.top + frame.height / 2.0,
        text: label.to_string(),
        size: AXIS_FONT,
        anchor: Anchor::Middle,
        vertical: true,
        colour: INK,
    });
    items.push(Item::End);
}

/// Line width (px) and (dash, gap) pattern of a line kind.
fn stroke(kind: SeriesKind) -> (f64, Option<(f64, f64)>) {
    match kind {
        SeriesKind::DashedLine => (2.0, Some((6.0, 4.0))),
        SeriesKind::DottedLine => (1.5, Some((1.5, 3.0))),
        _ => (2.0, None),
    }
}

/// The series' group: its kind, label and points (data units) as attributes, then its marks.
fn series_items(items: &mut Vec<Item>, s: &Series, frame: &Frame) {
    let colour = PALETTE[s.colour % PALETTE.len()];
    let kind = match s.kind {
        SeriesKind::Line => "line",
        SeriesKind::DashedLine => "dashed",
        SeriesKind::DottedLine => "dotted",
        SeriesKind::Points => "points",
        SeriesKind::OpenPoints => "open-points",
    };
    let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(finite).collect();
    let mut data = vec![
        ("label".to_string(), s.label.clone()),
        (
            "points".to_string(),
            pts.iter()
                .map(|(x, y)| format!("{},{}", num(*x), num(*y)))
                .collect::<Vec<_>>()
                .join(" "),
        ),
    ];
    data.extend(s.data.iter().cloned());
    items.push(Item::Group {
        class: format!("series {kind}"),
        data,
    });
    match s.kind {
        SeriesKind::Line | SeriesKind::DashedLine | SeriesKind::DottedLine => {
            let (width, dash) = stroke(s.kind);
            // A non-finite point breaks the line.
            for run in s.points.split(|p| !finite(p)) {
                if run.len() >= 2 {
                    items.push(Item::Line {
                        pts: run.iter().map(|p| frame.px(*p)).collect(),
                        colour,
                        width,
                        dash,
                    });
                }
            }
        }
        SeriesKind::Points | SeriesKind::OpenPoints => {
            for (i, p) in s.points.iter().enumerate() {
                if !finite(p) {
                    continue;
                }
                let (cx, cy) = frame.px(*p);
                if let Some(&(lo, hi)) = s.y_range.as_ref().and_then(|r| r.get(i)) {
                    if lo.is_finite() && hi.is_finite() {
                        let (_, ylo) = frame.px((p.0, lo));
                        let (_, yhi) = frame.px((p.0, hi));
                        items.push(Item::Group {
                            class: "errbar".into(),
                            data: vec![
                                ("x".into(), num(p.0)),
                                ("y".into(), num(p.1)),
                                ("low".into(), num(lo)),
                                ("high".into(), num(hi)),
                            ],
                        });
                        for pts in [
                            vec![(cx, ylo), (cx, yhi)],
                            vec![(cx - 3.0, ylo), (cx + 3.0, ylo)],
                            vec![(cx - 3.0, yhi), (cx + 3.0, yhi)],
                        ] {
                            items.push(Item::Line {
                                pts,
                                colour,
                                width: 1.2,
                                dash: None,
                            });
                        }
                        items.push(Item::End);
                    }
                }
                items.push(Item::Dot {
                    c: (cx, cy),
                    r: 3.0,
                    colour,
                    open: s.kind == SeriesKind::OpenPoints,
                });
            }
        }
    }
    items.push(Item::End);
}

/// A legend entry's symbol, `LEGEND_SYMBOL` wide from `x`, centred on `y`.
fn legend_symbol(items: &mut Vec<Item>, s: &Series, x: f64, y: f64) {
    let colour = PALETTE[s.colour % PALETTE.len()];
    match s.kind {
        SeriesKind::Line | SeriesKind::DashedLine | SeriesKind::DottedLine => {
            let (width, dash) = stroke(s.kind);
            items.push(Item::Line {
                pts: vec![(x, y), (x + LEGEND_SYMBOL, y)],
                colour,
                width,
                dash,
            })
        }
        SeriesKind::Points | SeriesKind::OpenPoints => {
            let c = x + LEGEND_SYMBOL / 2.0;
            if s.y_range.is_some() {
                items.push(Item::Line {
                    pts: vec![(c, y - 6.0), (c, y + 6.0)],
                    colour,
                    width: 1.2,
                    dash: None,
                });
            }
            items.push(Item::Dot {
                c: (c, y),
                r: 3.0,
                colour,
                open: s.kind == SeriesKind::OpenPoints,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_labelled_for_their_step() {
        assert_eq!(nice_step(100.0, 5.0), 20.0);
        assert_eq!(nice_step(1.0, 4.0), 0.5);
        assert_eq!(tick_label(100.0, 20.0), "100");
        assert_eq!(tick_label(0.25, 0.05), "0.25");
        assert_eq!(tick_label(-0.0, 0.1), "0.0");
        assert_eq!(tick_label(1.5, 0.5), "1.5");
        assert_eq!(tick_label(-0.4, 0.2), "−0.4");
        assert_eq!(ticks(-0.3, 1.1, 0.5), vec![0.0, 0.5, 1.0]);
        assert_eq!(decimals(0.02), 2);
        assert_eq!(next_step(2.0), 5.0);
    }

    #[test]
    fn long_legend_labels_wrap() {
        let l = wrap(
            "a long label that does not fit in a narrow column",
            12.0,
            120.0,
        );
        assert!(l.len() > 2, "{l:?}");
        assert!(l.iter().all(|x| text_w(x, 12.0) <= 120.0));
    }
}
