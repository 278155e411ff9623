//! Pictures as SVG text (plotters' SVG backend, no font dependencies: text is laid out by
//! plotters' naive estimator and rendered by the viewer):
//! - [`robot_three_view_svg`]: the robot in the bladder for given joints, front (x–z), side
//!   (y–z) and top (x–y) views, with an optional wall target and its normal;
//! - [`wall_map_svg`]: reachability and Yoshikawa manipulability of a wall grid over azimuth ×
//!   elevation.
//!
//! The functions return the SVG text; writing it (atomically) is the caller's job.

use super::bladder::Ellipsoid;
use super::grid::GridPoint;
use super::robot::Robot;
use nalgebra::Vector3;
use plotters::prelude::*;

/// A drawing failed inside plotters (only on an internal error: the SVG backend writes to a
/// string).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("drawing {what}: {message}")]
pub struct DrawError {
    /// The drawing step that failed (e.g. "background").
    pub what: &'static str,
    /// The plotting backend's error.
    pub message: String,
}

fn de<E: std::fmt::Debug>(what: &'static str) -> impl Fn(E) -> DrawError {
    move |e| DrawError {
        what,
        message: format!("{e:?}"),
    }
}

/// Three orthographic views of the robot at joints `q` (internal units) inside `bladder`;
/// `target` = (point, outward normal) is drawn as a red cross with its normal.
pub fn robot_three_view_svg(
    robot: &Robot,
    q: &[f64],
    bladder: &Ellipsoid,
    target: Option<(Vector3<f64>, Vector3<f64>)>,
    title: &str,
) -> Result<String, DrawError> {
    let frames = robot.frames(q);
    let mut pts: Vec<Vector3<f64>> = Vec::new();
    // From the frame after row 1 (the robot's base point); {B} itself is the bladder centre.
    for f in frames.iter().skip(1) {
        if pts.last().is_none_or(|p| (p - f.position_mm).norm() > 1e-9) {
            pts.push(f.position_mm);
        }
    }
    let tip = frames.last().map(|f| (f.position_mm, f.tool_axis()));
    let s = bladder.semi_axes_mm;
    let c = bladder.centre_mm;
    let half = s.max() * 1.15;
    let mut svg = String::new();
    crate::plot::ensure_fonts();
    {
        let root = SVGBackend::with_string(&mut svg, (1260, 470)).into_drawing_area();
        root.fill(&WHITE).map_err(de("background"))?;
        let root = root
            .titled(title, ("sans-serif", 20))
            .map_err(de("title"))?;
        let panels = root.split_evenly((1, 3));
        // (name, horizontal axis, vertical axis) as indices into (x, y, z).
        let views = [
            ("front (x–z)", 0usize, 2usize),
            ("side (y–z)", 1, 2),
            ("top (x–y)", 0, 1),
        ];
        for (panel, (name, h, v)) in panels.iter().zip(views) {
            let axis = ["x (mm)", "y (mm)", "z (mm)"];
            let mut ch = ChartBuilder::on(panel)
                .caption(name, ("sans-serif", 16))
                .margin(8)
                .x_label_area_size(30)
                .y_label_area_size(40)
                .build_cartesian_2d(c[h] - half..c[h] + half, c[v] - half..c[v] + half)
                .map_err(de("axes"))?;
            ch.configure_mesh()
                .x_desc(axis[h])
                .y_desc(axis[v])
                .light_line_style(WHITE.mix(0.0))
                .draw()
                .map_err(de("mesh"))?;
            // Ellipsoid outline in this view.
            let outline: Vec<(f64, f64)> = (0..=120)
                .map(|k| {
                    let t = k as f64 / 120.0 * std::f64::consts::TAU;
                    (c[h] + s[h] * t.cos(), c[v] + s[v] * t.sin())
                })
                .collect();
            ch.draw_series(LineSeries::new(outline, BLUE.mix(0.6).stroke_width(2)))
                .map_err(de("bladder"))?
                .label("bladder wall")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], BLUE.mix(0.6)));
            let chain: Vec<(f64, f64)> = pts.iter().map(|p| (p[h], p[v])).collect();
            ch.draw_series(LineSeries::new(chain.clone(), BLACK.stroke_width(3)))
                .map_err(de("robot"))?
                .label("robot")
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 16, y)], BLACK.stroke_width(3))
                });
            ch.draw_series(
                chain
                    .iter()
                    .map(|&(x, y)| Circle::new((x, y), 3, BLACK.filled())),
            )
            .map_err(de("joints"))?;
            if let Some((p, a)) = tip {
                let e = p + a * 8.0;
                ch.draw_series(std::iter::once(PathElement::new(
                    vec![(p[h], p[v]), (e[h], e[v])],
                    GREEN.stroke_width(2),
                )))
                .map_err(de("sensor axis"))?
                .label("sensor axis x̂")
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 16, y)], GREEN.stroke_width(2))
                });
            }
            if let Some((p, n)) = target {
                let e = p - n * 10.0;
                ch.draw_series(std::iter::once(Cross::new(
                    (p[h], p[v]),
                    6,
                    RED.stroke_width(2),
                )))
                .map_err(de("target"))?
                .label("target, inward normal")
                .legend(|(x, y)| Cross::new((x + 8, y), 5, RED.stroke_width(2)));
                ch.draw_series(std::iter::once(PathElement::new(
                    vec![(p[h], p[v]), (e[h], e[v])],
                    RED.stroke_width(1),
                )))
                .map_err(de("normal"))?;
            }
            ch.configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK.mix(0.3))
                .position(SeriesLabelPosition::LowerRight)
                .draw()
                .map_err(de("legend"))?;
        }
        root.present().map_err(de("svg"))?;
    }
    Ok(svg)
}

/// Reachability (left) and log₁₀ wall-contact task manipulability (right; det J itself is 0
/// everywhere for Table 3.1's robot, see [`super::fk::Manipulability`]) of a wall grid, as cells
/// over azimuth × elevation. Unreachable cells are grey with a red cross.
pub fn wall_map_svg(
    points: &[GridPoint],
    n_elevation: usize,
    n_azimuth: usize,
    title: &str,
) -> Result<String, DrawError> {
    let daz = 360.0 / n_azimuth.max(1) as f64;
    let del = 180.0 / n_elevation.max(1) as f64;
    let reach: Vec<&GridPoint> = points.iter().filter(|p| p.reachable).collect();
    let logw = |p: &GridPoint| {
        p.manipulability
            .task_yoshikawa
            .unwrap_or(0.0)
            .max(1e-300)
            .log10()
    };
    let (wmin, wmax) = reach
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(logw(p)), b.max(logw(p)))
        });
    let (wmin, wmax) = if wmin.is_finite() && wmax > wmin {
        (wmin, wmax)
    } else {
        (0.0, 1.0)
    };
    let imax = points
        .iter()
        .map(|p| p.iterations)
        .max()
        .unwrap_or(1)
        .max(1) as f64;
    let mut svg = String::new();
    crate::plot::ensure_fonts();
    {
        let root = SVGBackend::with_string(&mut svg, (1260, 520)).into_drawing_area();
        root.fill(&WHITE).map_err(de("background"))?;
        let root = root
            .titled(title, ("sans-serif", 20))
            .map_err(de("title"))?;
        let panels = root.split_evenly((1, 2));
        let captions = [
            format!(
                "reachable: {} of {} (colour: log10 iterations, max {})",
                reach.len(),
                points.len(),
                imax as usize
            ),
            format!("log10 task manipulability w_t (reachable), {wmin:.2} … {wmax:.2}"),
        ];
        for (k, panel) in panels.iter().enumerate() {
            let mut ch = ChartBuilder::on(panel)
                .caption(&captions[k], ("sans-serif", 15))
                .margin(10)
                .x_label_area_size(32)
                .y_label_area_size(42)
                .build_cartesian_2d(-180.0..180.0, -90.0..90.0)
                .map_err(de("axes"))?;
            ch.configure_mesh()
                .x_desc("azimuth (deg)")
                .y_desc("elevation (deg)")
                .disable_mesh()
                .draw()
                .map_err(de("mesh"))?;
            ch.draw_series(points.iter().map(|p| {
                let (az, el) = (p.wall.azimuth_deg, p.wall.elevation_deg);
                let color = if !p.reachable {
                    RGBColor(200, 200, 200)
                } else if k == 0 {
                    ViridisRGB::get_color_normalized(
                        (p.iterations.max(1) as f64).log10(),
                        0.0,
                        imax.log10().max(1e-9),
                    )
                } else {
                    ViridisRGB::get_color_normalized(logw(p), wmin, wmax)
                };
                Rectangle::new(
                    [
                        (az - daz / 2.0, el - del / 2.0),
                        (az + daz / 2.0, el + del / 2.0),
                    ],
                    color.filled(),
                )
            }))
            .map_err(de("cells"))?;
            ch.draw_series(points.iter().filter(|p| !p.reachable).map(|p| {
                Cross::new(
                    (p.wall.azimuth_deg, p.wall.elevation_deg),
                    3,
                    RED.stroke_width(1),
                )
            }))
            .map_err(de("unreachable"))?;
        }
        root.present().map_err(de("svg"))?;
    }
    Ok(svg)
}
