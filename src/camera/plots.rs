//! Calibration pictures as SVG (plotters' SVG backend; text is left to the SVG viewer's fonts,
//! so no font files are needed): the per-view error bar chart, the corner-coverage map, the
//! residual vectors of every view (one panel per view) and the projection-uncertainty map.

use super::calibrate::{Calibration, DetectionSet};
use plotters::prelude::*;
use thiserror::Error;

/// A calibration picture that could not be drawn.
#[derive(Debug, Error)]
#[error("cannot draw {what}: {message}")]
pub struct PlotError {
    /// Which picture (e.g. "per-view error chart").
    pub what: &'static str,
    /// The plotting backend's error.
    pub message: String,
}

fn err<E: std::fmt::Debug>(what: &'static str) -> impl Fn(E) -> PlotError {
    move |e| PlotError {
        what,
        message: format!("{e:?}"),
    }
}

const KEPT: RGBColor = RGBColor(70, 110, 170);
const DROPPED: RGBColor = RGBColor(200, 60, 50);
const FLAGGED: RGBColor = RGBColor(230, 150, 30);

/// Bar per view (kept blue, flagged orange, dropped red) with the overall RMS and the
/// high-RMS flag threshold (or `--reject`'s threshold).
pub fn per_view_chart_svg(cal: &Calibration, set: &DetectionSet) -> Result<String, PlotError> {
    let what = "per-view error chart";
    // Kept and dropped views in file order.
    // (view, name, rms, colour)
    let mut bars: Vec<(usize, String, f64, RGBColor)> = cal
        .used
        .iter()
        .map(|u| {
            let c = if cal.flagged.iter().any(|f| f.view == u.view) {
                FLAGGED
            } else {
                KEPT
            };
            (u.view, u.name.clone(), u.rms_px, c)
        })
        .collect();
    bars.extend(
        cal.dropped
            .iter()
            .map(|d| (d.view, d.name.clone(), d.rms_px, DROPPED)),
    );
    bars.sort_by_key(|b| b.0);
    let threshold = cal.flagged.first().map(|f| f.threshold_px).or_else(|| {
        cal.dropped
            .iter()
            .rfind(|d| d.reason == super::calibrate::DropReason::RmsOutlier)
            .map(|d| d.threshold_px)
    });
    let ymax = bars
        .iter()
        .map(|b| b.2)
        .chain(threshold)
        .fold(cal.rms_px, f64::max)
        * 1.15;
    let n = bars.len().max(1);
    let width = (120 + 34 * n).clamp(480, 2400) as u32;
    let mut svg = String::new();
    {
        crate::plot::ensure_fonts();
        let root = SVGBackend::with_string(&mut svg, (width, 420)).into_drawing_area();
        root.fill(&WHITE).map_err(err(what))?;
        let title = format!(
            "Per-view RMS reprojection error — overall {:.3} px, {} views kept",
            cal.rms_px,
            cal.used.len()
        );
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
            .x_label_style(
                ("sans-serif", 12)
                    .into_font()
                    .transform(FontTransform::Rotate90),
            )
            .y_desc("RMS reprojection error (px)")
            .draw()
            .map_err(err(what))?;
        chart
            .draw_series(bars.iter().enumerate().map(|(i, b)| {
                Rectangle::new(
                    [(i as f64 + 0.15, 0.0), (i as f64 + 0.85, b.2)],
                    b.3.filled(),
                )
            }))
            .map_err(err(what))?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(0.0, cal.rms_px), (n as f64, cal.rms_px)],
                BLACK.stroke_width(1),
            )))
            .map_err(err(what))?
            .label(format!("overall RMS {:.3} px", cal.rms_px))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        if let Some(t) = threshold {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(0.0, t), (n as f64, t)],
                    DROPPED.stroke_width(1),
                )))
                .map_err(err(what))?
                .label(format!(
                    "high-RMS threshold {t:.3} px (flagged views orange, kept; dropped views red)"
                ))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], FLAGGED));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(err(what))?;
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
    let (pw, ph) = (
        (w as f64 * scale) as u32 + 90,
        (h as f64 * scale) as u32 + 100,
    );
    let mut svg = String::new();
    {
        crate::plot::ensure_fonts();
        let root = SVGBackend::with_string(&mut svg, (pw, ph)).into_drawing_area();
        root.fill(&WHITE).map_err(err(what))?;
        let title = format!(
            "Corner coverage — {:.0} % of {}×{} cells, {} corners in {} views",
            cov.fraction * 100.0,
            cov.cells_x,
            cov.cells_y,
            cal.points_used(),
            cal.used.len()
        );
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(42)
            .y_label_area_size(50)
            .build_cartesian_2d(-0.5..w as f64 - 0.5, h as f64 - 0.5..-0.5)
            .map_err(err(what))?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("u (px)")
            .y_desc("v (px)")
            .draw()
            .map_err(err(what))?;
        let max = *cov.counts.iter().max().unwrap_or(&1).max(&1) as f64;
        let (cw, ch) = (w as f64 / cov.cells_x as f64, h as f64 / cov.cells_y as f64);
        chart
            .draw_series(cov.counts.iter().enumerate().map(|(i, &n)| {
                let (cx, cy) = (
                    (i as u32 % cov.cells_x) as f64,
                    (i as u32 / cov.cells_x) as f64,
                );
                let style = if n == 0 {
                    DROPPED.mix(0.25).filled()
                } else {
                    KEPT.mix(0.1 + 0.5 * n as f64 / max).filled()
                };
                Rectangle::new(
                    [
                        (cx * cw - 0.5, cy * ch - 0.5),
                        ((cx + 1.0) * cw - 0.5, (cy + 1.0) * ch - 0.5),
                    ],
                    style,
                )
            }))
            .map_err(err(what))?;
        let corners = cal
            .used
            .iter()
            .flat_map(|u| u.points.iter().map(|&k| set.views[u.view].corners_px[k]));
        chart
            .draw_series(corners.map(|p| Circle::new((p.x, p.y), 2, BLACK.filled())))
            .map_err(err(what))?;
        root.present().map_err(err(what))?;
    }
    Ok(svg)
}

/// Largest residual (px) of any point of any kept view (1e-9 when there is none).
fn largest_residual_px(cal: &Calibration) -> f64 {
    cal.used
        .iter()
        .flat_map(|u| u.points.iter().map(|&k| u.residuals_px[k].norm()))
        .fold(0.0f64, f64::max)
        .max(1e-9)
}

/// Draws kept view `u`'s residual vectors (detected − reprojected, × `gain`) into `area`: the
/// image frame, every point's vector, points left out as gross errors in red with a dot.
fn residual_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    cal: &Calibration,
    set: &DetectionSet,
    u: &super::calibrate::UsedView,
    gain: f64,
    caption_size: u32,
) -> Result<(), PlotError> {
    let what = "residual picture";
    let (w, h) = set.image_size_px.unwrap_or((1, 1));
    let v = &set.views[u.view];
    let flagged = cal.flagged.iter().any(|f| f.view == u.view);
    let gross = cal
        .rejected_corners
        .iter()
        .filter(|r| r.view == u.view)
        .count();
    let mut caption = format!("{} — RMS {:.3} px", u.name, u.rms_px);
    if flagged {
        caption += " (flagged: high RMS, kept)";
    }
    if gross > 0 {
        caption += &format!(", {gross} gross point(s) left out");
    }
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", caption_size))
        .margin(6)
        .build_cartesian_2d(-0.5..w as f64 - 0.5, h as f64 - 0.5..-0.5)
        .map_err(err(what))?;
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(-0.5, -0.5), (w as f64 - 0.5, h as f64 - 0.5)],
            BLACK.mix(0.4).stroke_width(1),
        )))
        .map_err(err(what))?;
    let used: std::collections::HashSet<usize> = u.points.iter().copied().collect();
    chart
        .draw_series(v.corners_px.iter().enumerate().map(|(k, p)| {
            let r = u.residuals_px[k];
            let colour = if used.contains(&k) { KEPT } else { DROPPED };
            PathElement::new(
                vec![(p.x, p.y), (p.x + gain * r.x, p.y + gain * r.y)],
                colour.stroke_width(1),
            )
        }))
        .map_err(err(what))?;
    chart
        .draw_series(
            v.corners_px
                .iter()
                .enumerate()
                .filter(|(k, _)| !used.contains(k))
                .map(|(_, p)| Circle::new((p.x, p.y), 3, DROPPED.filled())),
        )
        .map_err(err(what))?;
    Ok(())
}

/// One panel per kept view: the image frame, each point's residual (detected − reprojected) as
/// a vector magnified so that the largest residual of the set is 1/12 of the image width,
/// points left out as gross errors in red, the view's RMS in the title.
pub fn residuals_svg(cal: &Calibration, set: &DetectionSet) -> Result<String, PlotError> {
    let what = "residual picture";
    let (w, h) = set.image_size_px.unwrap_or((1, 1));
    let n = cal.used.len().max(1);
    let cols = n.min(4);
    let rows = n.div_ceil(cols);
    let pw = 300u32;
    let ph = ((pw as f64 * h as f64 / w as f64) as u32).max(60) + 40;
    let largest = largest_residual_px(cal);
    let gain = w as f64 / 12.0 / largest;
    let mut svg = String::new();
    {
        crate::plot::ensure_fonts();
        let root = SVGBackend::with_string(&mut svg, (pw * cols as u32, ph * rows as u32 + 40))
            .into_drawing_area();
        root.fill(&WHITE).map_err(err(what))?;
        let (title, body) = root.split_vertically(40);
        title
            .draw(&Text::new(
                format!(
                    "Residuals per view (detected − reprojected), magnified ×{gain:.0}; largest {largest:.3} px; red: left out as gross errors"
                ),
                (10, 12),
                ("sans-serif", 15),
            ))
            .map_err(err(what))?;
        let panels = body.split_evenly((rows, cols));
        for (u, area) in cal.used.iter().zip(panels.iter()) {
            residual_panel(area, cal, set, u, gain, 12)?;
        }
        root.present().map_err(err(what))?;
    }
    Ok(svg)
}

/// The residual picture of one kept view (`cal.used[index]`), 800 px wide, at the same
/// magnification as [`residuals_svg`] (the largest residual of the whole set is 1/12 of the
/// image width), so pictures of different views compare directly.
pub fn residual_view_svg(
    cal: &Calibration,
    set: &DetectionSet,
    index: usize,
) -> Result<String, PlotError> {
    let what = "residual picture";
    let u = cal.used.get(index).ok_or_else(|| PlotError {
        what,
        message: format!("no kept view number {index}"),
    })?;
    let (w, h) = set.image_size_px.unwrap_or((1, 1));
    let pw = 800u32;
    let ph = ((pw as f64 * h as f64 / w as f64) as u32).max(100) + 40;
    let largest = largest_residual_px(cal);
    let gain = w as f64 / 12.0 / largest;
    let mut svg = String::new();
    {
        crate::plot::ensure_fonts();
        let root = SVGBackend::with_string(&mut svg, (pw, ph + 30)).into_drawing_area();
        root.fill(&WHITE).map_err(err(what))?;
        let (title, body) = root.split_vertically(30);
        title
            .draw(&Text::new(
                format!(
                    "Residuals (detected − reprojected) ×{gain:.0} (set's largest {largest:.3} px); red: left out as gross errors"
                ),
                (10, 8),
                ("sans-serif", 14),
            ))
            .map_err(err(what))?;
        residual_panel(&body, cal, set, u, gain, 16)?;
        root.present().map_err(err(what))?;
    }
    Ok(svg)
}

/// A picture as (file name, SVG text).
pub type NamedSvg = (String, String);

/// The calibration's pictures as (file name, SVG text), for a command to write into its
/// output folder through [`crate::output::OutDir`]: `residuals.svg` (every kept view),
/// `residuals-<view>.svg` per kept view (`<view>` its file stem; a stem used twice gets the
/// view's number appended) and `uncertainty.svg` (absent, with the reason in the second value,
/// when the covariance was singular).
pub fn picture_files(
    cal: &Calibration,
    set: &DetectionSet,
) -> Result<(Vec<NamedSvg>, Option<String>), PlotError> {
    let mut files = vec![("residuals.svg".to_string(), residuals_svg(cal, set)?)];
    let mut seen = std::collections::HashSet::new();
    for (i, u) in cal.used.iter().enumerate() {
        let stem = std::path::Path::new(&u.name)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| format!("view{}", u.view + 1));
        let safe: String = stem
            .chars()
            .map(|c| {
                if c.is_alphanumeric() || "-_.".contains(c) {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        let name = if seen.insert(safe.clone()) {
            format!("residuals-{safe}.svg")
        } else {
            format!("residuals-{safe}-{}.svg", u.view + 1)
        };
        files.push((name, residual_view_svg(cal, set, i)?));
    }
    let missing = match uncertainty_map_svg(cal) {
        Ok(svg) => {
            files.push(("uncertainty.svg".to_string(), svg));
            None
        }
        Err(e) => Some(e.to_string()),
    };
    Ok((files, missing))
}

/// The 1σ projection-uncertainty map over the image (cell shade ∝ σ, the value printed in each
/// cell of a coarser grid), with the observed region's hulls outlined.
pub fn uncertainty_map_svg(cal: &Calibration) -> Result<String, PlotError> {
    let what = "uncertainty map";
    let Some(u) = &cal.uncertainty else {
        return Err(PlotError {
            what,
            message: "no uncertainty map (singular covariance)".into(),
        });
    };
    let (w, h) = (cal.camera.width_px as f64, cal.camera.height_px as f64);
    let scale = (720.0 / w).min(540.0 / h);
    let (pw, ph) = ((w * scale) as u32 + 90, (h * scale) as u32 + 100);
    let vmax = u.worst_inside_px.max(1e-9) * 2.0;
    let mut svg = String::new();
    {
        crate::plot::ensure_fonts();
        let root = SVGBackend::with_string(&mut svg, (pw, ph)).into_drawing_area();
        root.fill(&WHITE).map_err(err(what))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!(
                    "1σ projection uncertainty at {:.0} mm depth — worst inside the observed region {:.3} px ({:.4} mm)",
                    u.distance_mm,
                    u.worst_inside_px,
                    u.worst_inside_px * u.mm_per_px
                ),
                ("sans-serif", 14),
            )
            .margin(10)
            .x_label_area_size(42)
            .y_label_area_size(50)
            .build_cartesian_2d(-0.5..w - 0.5, h - 0.5..-0.5)
            .map_err(err(what))?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("u (px)")
            .y_desc("v (px)")
            .draw()
            .map_err(err(what))?;
        let (cw, ch) = (w / u.nx as f64, h / u.ny as f64);
        chart
            .draw_series(u.points_px.iter().zip(&u.sigma_px).map(|(p, s)| {
                let t = if s.is_finite() {
                    (s / vmax).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                let c = RGBColor(
                    (255.0 * t) as u8,
                    (230.0 * (1.0 - t) + 40.0 * t) as u8,
                    (120.0 * (1.0 - t)) as u8,
                );
                Rectangle::new(
                    [
                        (p.x - cw / 2.0, p.y - ch / 2.0),
                        (p.x + cw / 2.0, p.y + ch / 2.0),
                    ],
                    c.mix(0.8).filled(),
                )
            }))
            .map_err(err(what))?;
        for hull in &cal.region.hulls {
            let mut pts: Vec<(f64, f64)> = hull.iter().map(|p| (p.x, p.y)).collect();
            if let Some(f) = pts.first().copied() {
                pts.push(f);
            }
            chart
                .draw_series(std::iter::once(PathElement::new(pts, BLACK.mix(0.5))))
                .map_err(err(what))?;
        }
        let step = (u.nx / 8).max(1) as usize;
        chart
            .draw_series(
                u.points_px
                    .iter()
                    .zip(&u.sigma_px)
                    .enumerate()
                    .filter(|(i, _)| {
                        let (x, y) = (i % u.nx as usize, i / u.nx as usize);
                        x % step == step / 2 && y % step == step / 2
                    })
                    .map(|(_, (p, s))| {
                        Text::new(
                            if s.is_finite() {
                                format!("{s:.2}")
                            } else {
                                "–".into()
                            },
                            (p.x - cw, p.y),
                            ("sans-serif", 11),
                        )
                    }),
            )
            .map_err(err(what))?;
        root.present().map_err(err(what))?;
    }
    Ok(svg)
}
