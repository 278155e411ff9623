//! Calibration pictures as SVG (plotters' SVG backend; text is left to the SVG viewer's fonts,
//! so no font files are needed): the per-view error bar chart and the corner-coverage map.

use super::calibrate::{Calibration, DetectionSet};
use plotters::prelude::*;
use thiserror::Error;

#[derive(Debug, Error)]
#[error("cannot draw {what}: {message}")]
pub struct PlotError {
    pub what: &'static str,
    pub message: String,
}

fn err<E: std::fmt::Debug>(what: &'static str) -> impl Fn(E) -> PlotError {
    move |e| PlotError { what, message: format!("{e:?}") }
}

const KEPT: RGBColor = RGBColor(70, 110, 170);
const DROPPED: RGBColor = RGBColor(200, 60, 50);

/// Bar per view (kept blue, dropped red) with the overall RMS and the rejection threshold.
pub fn per_view_chart_svg(cal: &Calibration, set: &DetectionSet) -> Result<String, PlotError> {
    let what = "per-view error chart";
    // Kept and dropped views in file order.
    let mut bars: Vec<(usize, String, f64, bool)> =
        cal.used.iter().map(|u| (u.view, u.name.clone(), u.rms_px, false)).collect();
    bars.extend(cal.dropped.iter().map(|d| (d.view, d.name.clone(), d.rms_px, true)));
    bars.sort_by_key(|b| b.0);
    let threshold = cal.dropped.last().map(|d| d.threshold_px);
    let ymax = bars.iter().map(|b| b.2).chain(threshold).fold(cal.rms_px, f64::max) * 1.15;
    let n = bars.len().max(1);
    let width = (120 + 34 * n).clamp(480, 2400) as u32;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, 420)).into_drawing_area();
        root.fill(&WHITE).map_err(err(what))?;
        let title = format!("Per-view RMS reprojection error — overall {:.3} px, {} views kept", cal.rms_px, cal.used.len());
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(90)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..n as f64, 0.0..ymax.max(1e-6))
            .map_err(err(what))?;
        let names: Vec<String> = bars.iter().map(|b| b.1.clone()).collect();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n * 2 + 1)
            .x_label_formatter(&|x| {
                let i = x.floor() as usize;
                if (x - i as f64 - 0.5).abs() < 1e-6 && i < names.len() {
                    names[i].clone()
                } else {
                    String::new()
                }
            })
            .x_label_style(("sans-serif", 12).into_font().transform(FontTransform::Rotate90))
            .y_desc("RMS reprojection error (px)")
            .draw()
            .map_err(err(what))?;
        chart
            .draw_series(bars.iter().enumerate().map(|(i, b)| {
                let c = if b.3 { DROPPED } else { KEPT };
                Rectangle::new([(i as f64 + 0.15, 0.0), (i as f64 + 0.85, b.2)], c.filled())
            }))
            .map_err(err(what))?;
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(0.0, cal.rms_px), (n as f64, cal.rms_px)], BLACK.stroke_width(1))))
            .map_err(err(what))?
            .label(format!("overall RMS {:.3} px", cal.rms_px))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        if let Some(t) = threshold {
            chart
                .draw_series(std::iter::once(PathElement::new(vec![(0.0, t), (n as f64, t)], DROPPED.stroke_width(1))))
                .map_err(err(what))?
                .label(format!("rejection threshold {t:.3} px (dropped views red)"))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], DROPPED));
        }
        chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw().map_err(err(what))?;
        root.present().map_err(err(what))?;
    }
    let _ = set;
    Ok(svg)
}

/// The image frame with every kept corner (dot) over the coverage grid (cell shade ∝ corner
/// count; empty cells hatched red).
pub fn coverage_map_svg(cal: &Calibration, set: &DetectionSet) -> Result<String, PlotError> {
    let what = "coverage map";
    let (w, h) = set.image_size_px.unwrap_or((1, 1));
    let cov = &cal.coverage;
    let scale = (720.0 / w as f64).min(540.0 / h as f64);
    let (pw, ph) = ((w as f64 * scale) as u32 + 90, (h as f64 * scale) as u32 + 100);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (pw, ph)).into_drawing_area();
        root.fill(&WHITE).map_err(err(what))?;
        let title = format!(
            "Corner coverage — {:.0} % of {}×{} cells, {} corners in {} views",
            cov.fraction * 100.0,
            cov.cells_x,
            cov.cells_y,
            cal.used.len() * cal.options.board.corner_count(),
            cal.used.len()
        );
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(50)
            .build_cartesian_2d(-0.5..w as f64 - 0.5, h as f64 - 0.5..-0.5)
            .map_err(err(what))?;
        chart.configure_mesh().disable_mesh().x_desc("u (px)").y_desc("v (px)").draw().map_err(err(what))?;
        let max = *cov.counts.iter().max().unwrap_or(&1).max(&1) as f64;
        let (cw, ch) = (w as f64 / cov.cells_x as f64, h as f64 / cov.cells_y as f64);
        chart
            .draw_series(cov.counts.iter().enumerate().map(|(i, &n)| {
                let (cx, cy) = ((i as u32 % cov.cells_x) as f64, (i as u32 / cov.cells_x) as f64);
                let style = if n == 0 { DROPPED.mix(0.25).filled() } else { KEPT.mix(0.1 + 0.5 * n as f64 / max).filled() };
                Rectangle::new([(cx * cw - 0.5, cy * ch - 0.5), ((cx + 1.0) * cw - 0.5, (cy + 1.0) * ch - 0.5)], style)
            }))
            .map_err(err(what))?;
        let corners = cal.used.iter().flat_map(|u| set.views[u.view].corners_px.iter());
        chart.draw_series(corners.map(|p| Circle::new((p.x, p.y), 2, BLACK.filled()))).map_err(err(what))?;
        root.present().map_err(err(what))?;
    }
    Ok(svg)
}
