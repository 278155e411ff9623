//! Charts (line, scatter, error-bar series) rendered to SVG and PNG.
//!
//! This module owns chart rendering only; callers describe a [`Chart`] in plain data and get SVG
//! text or PNG bytes back. One layout feeds both renderers, so the SVG and the PNG
//! look the same: a light grid, ticks labelled with the decimals their step needs, the legend
//! below the plot area (never over the data). Text is measured with the metrics of the bundled
//! DejaVu Sans (Bitstream Vera licence, `DejaVuSans-LICENSE.txt` beside it); the SVG asks the
//! viewer for that font, the PNG rasterises its glyphs through plotters' `ab_glyph` backend, so
//! no system fonts are needed. Every chart in the crate should go through here.
//!
//! The SVG is meant to be checked as well as looked at: every series is a
//! `<g class="series line|dashed|points">` with `data-label`, `data-points` (its points in data
//! units, `x,y` pairs) and the caller's [`Series::data`] attributes; every error bar is a
//! `<g class="errbar" data-x data-y data-low data-high>`; the plot area is
//! `<rect class="plot-frame">` with its data ranges (`data-x-min` … `data-y-max`), so a test can
//! map drawn pixels back to data units.

pub mod font;
mod layout;
mod render;

use crate::output::{write_atomic, OutputError};
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;
use thiserror::Error;

static FONT: &[u8] = include_bytes!("DejaVuSans.ttf");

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
    /// The renderer failed.
    #[error("drawing chart '{title}': {message}")]
    Draw {
        /// The chart's title.
        title: String,
        /// What failed.
        message: String,
    },
    /// The file could not be written.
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
    /// A thinner dotted line through the points in order (a reference, e.g. the truth).
    DottedLine,
    /// A dot per point (with vertical error bars when the series has `y_range`).
    Points,
    /// An open circle per point (with error bars as [`SeriesKind::Points`]): the same kind of
    /// data as a filled series beside it, set apart (e.g. compared with an extrapolated model).
    OpenPoints,
}

/// One data series.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text (empty: no legend entry).
    pub label: String,
    /// How it is drawn.
    pub kind: SeriesKind,
    /// The points in data units; a non-finite point is not drawn (and breaks a line).
    pub points: Vec<(f64, f64)>,
    /// Vertical error bars (low, high) per point, drawn with [`SeriesKind::Points`].
    pub y_range: Option<Vec<(f64, f64)>>,
    /// Index into the palette.
    pub colour: usize,
    /// `data-*` attributes of the series' SVG group (name without `data-`, value), e.g. a
    /// model curve's kind and domain, for checks of the drawn page.
    pub data: Vec<(String, String)>,
}

impl Series {
    fn new(
        label: impl Into<String>,
        kind: SeriesKind,
        points: Vec<(f64, f64)>,
        colour: usize,
    ) -> Series {
        Series {
            label: label.into(),
            kind,
            points,
            y_range: None,
            colour,
            data: Vec::new(),
        }
    }
    /// A solid line.
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>, colour: usize) -> Series {
        Series::new(label, SeriesKind::Line, points, colour)
    }
    /// A dashed line.
    pub fn dashed(label: impl Into<String>, points: Vec<(f64, f64)>, colour: usize) -> Series {
        Series::new(label, SeriesKind::DashedLine, points, colour)
    }
    /// A dotted line.
    pub fn dotted(label: impl Into<String>, points: Vec<(f64, f64)>, colour: usize) -> Series {
        Series::new(label, SeriesKind::DottedLine, points, colour)
    }
    /// Dots.
    pub fn points(label: impl Into<String>, points: Vec<(f64, f64)>, colour: usize) -> Series {
        Series::new(label, SeriesKind::Points, points, colour)
    }
    /// Open circles (see [`SeriesKind::OpenPoints`]).
    pub fn open_points(label: impl Into<String>, points: Vec<(f64, f64)>, colour: usize) -> Series {
        Series::new(label, SeriesKind::OpenPoints, points, colour)
    }
    /// Open circles (see [`SeriesKind::OpenPoints`]) with vertical bars from `low` to `high`.
    pub fn open_error_bars(
        label: impl Into<String>,
        points: Vec<(f64, f64)>,
        y_range: Vec<(f64, f64)>,
        colour: usize,
    ) -> Series {
        Series {
            y_range: Some(y_range),
            ..Series::new(label, SeriesKind::OpenPoints, points, colour)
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
            y_range: Some(y_range),
            ..Series::new(label, SeriesKind::Points, points, colour)
        }
    }
    /// Adds a `data-{key}` attribute to the series' SVG group.
    pub fn with_data(mut self, key: impl Into<String>, value: impl Into<String>) -> Series {
        self.data.push((key.into(), value.into()));
        self
    }
}

/// A 2-D chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Chart {
    /// Title above the plot.
    pub title: String,
    /// x-axis title.
    pub x_label: String,
    /// y-axis title.
    pub y_label: String,
    /// The series, drawn in order.
    pub series: Vec<Series>,
    /// Width of the picture (px).
    pub width_px: u32,
    /// Height of the picture (px); it grows when the legend needs more room than the plot can
    /// give (the plot keeps at least half of it).
    pub height_px: u32,
    /// The x ticks and their labels, instead of evenly spaced numbers (e.g. view numbers).
    pub x_ticks: Option<Vec<(f64, String)>>,
    /// `data-*` attributes of the SVG's root element.
    pub data: Vec<(String, String)>,
}

impl Chart {
    /// An empty 800 × 520 chart.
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
            x_ticks: None,
            data: Vec::new(),
        }
    }

    /// Adds a series.
    pub fn with(mut self, s: Series) -> Chart {
        self.series.push(s);
        self
    }

    /// Adds a `data-{key}` attribute to the SVG's root element.
    pub fn with_data(mut self, key: impl Into<String>, value: impl Into<String>) -> Chart {
        self.data.push((key.into(), value.into()));
        self
    }

    /// The data ranges drawn: every finite point and error bar, padded by 5 % on each side.
    fn bounds(&self) -> ((f64, f64), (f64, f64)) {
        let mut xs = (f64::INFINITY, f64::NEG_INFINITY);
        let mut ys = (f64::INFINITY, f64::NEG_INFINITY);
        for s in &self.series {
            for (i, &(x, y)) in s.points.iter().enumerate() {
                if x.is_finite() && y.is_finite() {
                    xs = (xs.0.min(x), xs.1.max(x));
                    ys = (ys.0.min(y), ys.1.max(y));
                    if let Some((lo, hi)) = s.y_range.as_ref().and_then(|r| r.get(i)) {
                        if lo.is_finite() && hi.is_finite() {
                            ys = (ys.0.min(*lo), ys.1.max(*hi));
                        }
                    }
                }
            }
        }
        if let Some(t) = &self.x_ticks {
            for (x, _) in t {
                xs = (xs.0.min(*x), xs.1.max(*x));
            }
        }
        let pad = |(a, b): (f64, f64)| {
            if !a.is_finite() {
                return (0.0, 1.0);
            }
            let w = (b - a).abs().max(1e-9 * a.abs().max(b.abs())).max(1e-12);
            (a - 0.05 * w, b + 0.05 * w)
        };
        (pad(xs), pad(ys))
    }

    fn err(&self, message: String) -> PlotError {
        PlotError::Draw {
            title: self.title.clone(),
            message,
        }
    }

    /// SVG text of the chart.
    pub fn to_svg(&self) -> Result<String, PlotError> {
        Ok(render::svg(&self.layout(), &self.data))
    }

    /// PNG bytes of the chart (the same layout as the SVG).
    pub fn to_png(&self) -> Result<Vec<u8>, PlotError> {
        let l = self.layout();
        let buf = render::rgb(&l).map_err(|m| self.err(m))?;
        let img = image::RgbImage::from_raw(l.width, l.height, buf)
            .ok_or_else(|| self.err("bitmap size".into()))?;
        let mut png = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .map_err(|e| self.err(e.to_string()))?;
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

    #[test]
    fn the_svg_carries_series_points_error_bars_and_the_frame() {
        let c = Chart::new("t", "x", "y")
            .with_data("figure", "1")
            .with(Series::line("model", vec![(0.0, 0.0), (2.0, 3.0)], 0).with_data("kind", "model"))
            .with(Series::error_bars(
                "measured",
                vec![(1.0, 1.5), (f64::NAN, 1.0), (2.0, 2.5)],
                vec![(1.0, 2.0), (0.0, 2.0), (2.5, 2.5)],
                1,
            ));
        let svg = c.to_svg().unwrap();
        assert!(svg.contains("<svg xmlns") && svg.contains("data-figure=\"1\""));
        assert!(svg.contains(
            "<g class=\"series line\" data-label=\"model\" data-points=\"0,0 2,3\" data-kind=\"model\">"
        ));
        assert!(svg.contains("data-points=\"1,1.5 2,2.5\""), "{svg}");
        assert_eq!(svg.matches("<g class=\"errbar\"").count(), 2);
        assert!(svg.contains("<rect class=\"plot-frame\""));
        // The grid and the legend below the plot.
        assert!(svg.contains("<g class=\"grid\">") && svg.contains("<g class=\"legend\">"));
        assert_eq!(svg.matches("class=\"legend-label\"").count(), 2);
    }
}
