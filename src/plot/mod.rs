//! Charts (line, scatter, error-bar series) rendered to SVG and PNG with `plotters`.
//!
//! This module owns chart rendering only; callers describe a [`Chart`] in plain data and get SVG
//! text or PNG bytes back. Text in PNGs uses the bundled DejaVu Sans (Bitstream Vera licence,
//! `DejaVuSans-LICENSE.txt` beside it), registered with plotters' `ab_glyph` backend, so no system
//! fonts are needed. Every chart in the crate should go through here.

use crate::output::{write_atomic, OutputError};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;
use thiserror::Error;

static FONT: &[u8] = include_bytes!("DejaVuSans.ttf");

/// Matplotlib's "tab10" colours: distinct and readable on white.
const PALETTE: [(u8, u8, u8); 10] = [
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

fn colour(i: usize) -> RGBAColor {
    let (r, g, b) = PALETTE[i % PALETTE.len()];
    RGBColor(r, g, b).to_rgba()
}
static REGISTER: Once = Once::new();

/// Registers the bundled font for plotters (idempotent). Call before any plotters text.
pub fn ensure_fonts() {
    REGISTER.call_once(|| {
        for style in [
            FontStyle::Normal,
            FontStyle::Bold,
            FontStyle::Italic,
            FontStyle::Oblique,
        ] {
            let _ = plotters::style::register_font("sans-serif", style, FONT);
        }
    });
}

/// A chart could not be drawn or written.
#[derive(Debug, Error)]
pub enum PlotError {
    /// The chart could not be drawn or encoded as PNG.
    #[error("drawing chart '{title}': {message}")]
    Draw {
        /// The chart's title.
        title: String,
        /// The drawing backend's or PNG encoder's message.
        message: String,
    },
    /// The image file could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeriesKind {
    /// A solid line through the points in order.
    Line,
    /// A dashed line through the points in order.
    DashedLine,
    /// Markers at the points, with error bars when the series has a `y_range`.
    Points,
}

/// One data series.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// The legend entry (the legend is drawn when any series has one).
    pub label: String,
    /// How the series is drawn.
    pub kind: SeriesKind,
    /// (x, y) in the chart's axis units; non-finite points are left out of the axis ranges.
    pub points: Vec<(f64, f64)>,
    /// Vertical error bars (low, high) per point, drawn with [`SeriesKind::Points`].
    pub y_range: Option<Vec<(f64, f64)>>,
    /// Index into the palette.
    pub colour: usize,
}

impl Series {
    /// A solid line in palette colour `colour`.
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>, colour: usize) -> Series {
        Series {
            label: label.into(),
            kind: SeriesKind::Line,
            points,
            y_range: None,
            colour,
        }
    }
    /// A dashed line in palette colour `colour`.
    pub fn dashed(label: impl Into<String>, points: Vec<(f64, f64)>, colour: usize) -> Series {
        Series {
            label: label.into(),
            kind: SeriesKind::DashedLine,
            points,
            y_range: None,
            colour,
        }
    }
    /// Markers without error bars in palette colour `colour`.
    pub fn points(label: impl Into<String>, points: Vec<(f64, f64)>, colour: usize) -> Series {
        Series {
            label: label.into(),
            kind: SeriesKind::Points,
            points,
            y_range: None,
            colour,
        }
    }
    /// Points with vertical bars from `low` to `high`.
    pub fn error_bars(
        label: impl Into<String>,
        points: Vec<(f64, f64)>,
        y_range: Vec<(f64, f64)>,
        colour: usize,
    ) -> Series {
        Series {
            label: label.into(),
            kind: SeriesKind::Points,
            points,
            y_range: Some(y_range),
            colour,
        }
    }
}

/// A 2-D chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Chart {
    /// The caption above the plot.
    pub title: String,
    /// The x axis's label (with its unit).
    pub x_label: String,
    /// The y axis's label (with its unit).
    pub y_label: String,
    /// The series, drawn in order; empty ones are skipped.
    pub series: Vec<Series>,
    /// Image width (px; default 800).
    pub width_px: u32,
    /// Image height (px; default 520).
    pub height_px: u32,
}

impl Chart {
    /// An empty 800 × 520 px chart with these title and axis labels.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Chart {
        Chart {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
            width_px: 800,
            height_px: 520,
        }
    }

    /// The chart with `s` added.
    pub fn with(mut self, s: Series) -> Chart {
        self.series.push(s);
        self
    }

    fn bounds(&self) -> ((f64, f64), (f64, f64)) {
        let mut xs = (f64::INFINITY, f64::NEG_INFINITY);
        let mut ys = (f64::INFINITY, f64::NEG_INFINITY);
        for s in &self.series {
            for (i, &(x, y)) in s.points.iter().enumerate() {
                if x.is_finite() && y.is_finite() {
                    xs = (xs.0.min(x), xs.1.max(x));
                    ys = (ys.0.min(y), ys.1.max(y));
                }
                if let Some((lo, hi)) = s.y_range.as_ref().and_then(|r| r.get(i)) {
                    if lo.is_finite() && hi.is_finite() {
                        ys = (ys.0.min(*lo), ys.1.max(*hi));
                    }
                }
            }
        }
        let pad = |(a, b): (f64, f64)| {
            if !a.is_finite() {
                return (0.0, 1.0);
            }
            let w = (b - a).abs().max(1e-9);
            (a - 0.05 * w, b + 0.05 * w)
        };
        (pad(xs), pad(ys))
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let ((x0, x1), (y0, y1)) = self.bounds();
        let mut chart = ChartBuilder::on(&root)
            .caption(&self.title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(|e| e.to_string())?;
        for s in self.series.iter().filter(|s| !s.points.is_empty()) {
            let colour = colour(s.colour);
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .copied()
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .collect();
            let legend_colour = colour;
            match s.kind {
                SeriesKind::Line => chart
                    .draw_series(LineSeries::new(pts, colour.stroke_width(2)))
                    .map_err(|e| e.to_string())?
                    .label(&s.label)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], legend_colour.stroke_width(2))
                    }),
                SeriesKind::DashedLine => chart
                    .draw_series(DashedLineSeries::new(pts, 6, 4, colour.stroke_width(2)))
                    .map_err(|e| e.to_string())?
                    .label(&s.label)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], legend_colour.stroke_width(1))
                    }),
                SeriesKind::Points => {
                    if let Some(r) = &s.y_range {
                        let bars: Vec<_> = s
                            .points
                            .iter()
                            .zip(r)
                            .filter(|((x, y), (lo, hi))| {
                                x.is_finite() && y.is_finite() && lo.is_finite() && hi.is_finite()
                            })
                            .map(|(&(x, y), &(lo, hi))| {
                                ErrorBar::new_vertical(x, lo, y, hi, colour.filled(), 6)
                            })
                            .collect();
                        chart.draw_series(bars).map_err(|e| e.to_string())?;
                    }
                    chart
                        .draw_series(pts.into_iter().map(|p| Circle::new(p, 3, colour.filled())))
                        .map_err(|e| e.to_string())?
                        .label(&s.label)
                        .legend(move |(x, y)| Circle::new((x + 9, y), 3, legend_colour.filled()))
                }
            };
        }
        if self.series.iter().any(|s| !s.label.is_empty()) {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperLeft)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(|e| e.to_string())?;
        }
        root.present().map_err(|e| e.to_string())?;
        Ok(())
    }

    /// SVG text of the chart.
    pub fn to_svg(&self) -> Result<String, PlotError> {
        ensure_fonts();
        let mut s = String::new();
        {
            let root = SVGBackend::with_string(&mut s, (self.width_px, self.height_px))
                .into_drawing_area();
            self.draw(root).map_err(|message| PlotError::Draw {
                title: self.title.clone(),
                message,
            })?;
        }
        Ok(s)
    }

    /// PNG bytes of the chart.
    pub fn to_png(&self) -> Result<Vec<u8>, PlotError> {
        ensure_fonts();
        let (w, h) = (self.width_px, self.height_px);
        let mut buf = vec![255u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            self.draw(root).map_err(|message| PlotError::Draw {
                title: self.title.clone(),
                message,
            })?;
        }
        let img = image::RgbImage::from_raw(w, h, buf).ok_or_else(|| PlotError::Draw {
            title: self.title.clone(),
            message: "bitmap size".into(),
        })?;
        let mut png = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .map_err(|e| PlotError::Draw {
                title: self.title.clone(),
                message: e.to_string(),
            })?;
        Ok(png)
    }

    /// Writes `<stem>.svg` and `<stem>.png` atomically.
    pub fn write(&self, stem: &Path) -> Result<(), PlotError> {
        write_atomic(&stem.with_extension("svg"), self.to_svg()?.as_bytes())?;
        write_atomic(&stem.with_extension("png"), &self.to_png()?)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_svg_and_png_with_text() {
        let c = Chart::new("Test θ", "θ (°)", "T (N)")
            .with(Series::line(
                "model",
                vec![(0.0, 0.0), (1.0, 2.0), (2.0, 3.0)],
                0,
            ))
            .with(Series::error_bars(
                "measured",
                vec![(1.0, 1.8)],
                vec![(1.6, 2.0)],
                1,
            ));
        let svg = c.to_svg().unwrap();
        assert!(svg.contains("<svg") && svg.contains("Test θ") && svg.contains("measured"));
        let png = c.to_png().unwrap();
        let img = image::load_from_memory(&png).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (800, 520));
        // Something other than white was drawn.
        assert!(img.pixels().filter(|p| p.0 != [255, 255, 255]).count() > 1000);
    }
}
