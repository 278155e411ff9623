//! IK over a grid of bladder-wall points (in parallel with rayon): reachability, iterations,
//! residuals, det J and manipulability at each point.
//!
//! A point is **reachable** when some start of the start list converges to it within the IK
//! tolerances with the joints inside their limits; otherwise the best attempt is kept and the
//! point reported as unreachable with its residuals.

use super::bladder::{Ellipsoid, WallPoint};
use super::error::{KinematicsError, Result};
use super::fk::{manipulability, Manipulability};
use super::ik::{solve_multistart, IkGoal, IkSettings, Orientation, Termination};
use super::robot::Robot;
use rayon::prelude::*;
use serde::Serialize;

/// Result of the IK at one wall point.
#[derive(Debug, Clone, PartialEq)]
pub struct GridPoint {
    /// The wall point targeted (its normal is the goal axis).
    pub wall: WallPoint,
    /// Some start converged within the IK tolerances with the joints inside their limits.
    pub reachable: bool,
    /// How the kept attempt ended.
    pub termination: Termination,
    /// Start that produced the kept solution (index into the start list).
    pub start: usize,
    /// Starts tried before one converged (or all of them).
    pub starts_tried: usize,
    /// Iterations over all starts tried.
    pub iterations: usize,
    /// Position residual of the kept solution (mm).
    pub position_error_mm: f64,
    /// Angle between the tool axis and the wall normal at the kept solution (°).
    pub orientation_error_deg: f64,
    /// Joints of the kept solution (internal units).
    pub q: Vec<f64>,
    /// Manipulability at the kept solution, with the wall-contact task (tool axis).
    pub manipulability: Manipulability,
}

/// Totals over a grid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GridSummary {
    /// Grid points.
    pub points: usize,
    /// Reachable points.
    pub reachable: usize,
    /// Reachable share of the points (0…1).
    pub reachable_fraction: f64,
    /// IK iterations over all points and starts.
    pub iterations_total: usize,
    /// Mean iterations per point (all starts tried).
    pub iterations_mean: f64,
    /// Most iterations at one point.
    pub iterations_max: usize,
    /// Largest residuals over the reachable points.
    pub max_position_error_mm: f64,
    /// Largest orientation residual over the reachable points (°).
    pub max_orientation_error_deg: f64,
    /// Smallest and largest wall-contact task manipulability over the reachable points.
    pub min_task_yoshikawa: f64,
    /// Largest wall-contact task manipulability over the reachable points.
    pub max_task_yoshikawa: f64,
    /// Largest |det J| over all points (0 up to round-off for Table 3.1's robot, whose 4R base
    /// axes meet in one point).
    pub max_abs_det_j: f64,
}

/// Solves the wall-contact IK at every point of `bladder.grid(n_elevation, n_azimuth)`.
pub fn wall_grid(
    robot: &Robot,
    bladder: &Ellipsoid,
    n_elevation: usize,
    n_azimuth: usize,
    settings: &IkSettings,
    starts: &[Vec<f64>],
) -> Result<Vec<GridPoint>> {
    wall_grid_with_progress(
        robot,
        bladder,
        n_elevation,
        n_azimuth,
        settings,
        starts,
        &|| {},
    )
}

/// [`wall_grid`], calling `on_point` (from the worker threads) after each point is solved, for a
/// progress display.
pub fn wall_grid_with_progress(
    robot: &Robot,
    bladder: &Ellipsoid,
    n_elevation: usize,
    n_azimuth: usize,
    settings: &IkSettings,
    starts: &[Vec<f64>],
    on_point: &(dyn Fn() + Sync),
) -> Result<Vec<GridPoint>> {
    if n_elevation == 0 || n_azimuth == 0 {
        return Err(KinematicsError::InvalidParameter {
            name: "grid size",
            value: (n_elevation * n_azimuth) as f64,
            expected: "needs at least one elevation and one azimuth",
        });
    }
    settings.validate()?;
    let points = bladder.grid(n_elevation, n_azimuth);
    points
        .par_iter()
        .map(|w| {
            let goal = IkGoal {
                position_mm: w.position_mm,
                orientation: Orientation::Axis(w.outward_normal),
            };
            let m = solve_multistart(robot, &goal, starts, settings)?;
            let s = m.solution;
            let (pose, j) = robot.jacobian(&s.q);
            on_point();
            Ok(GridPoint {
                wall: *w,
                reachable: s.report.converged,
                termination: s.report.termination,
                start: m.start,
                starts_tried: m.starts_tried,
                iterations: m.total_iterations,
                position_error_mm: s.report.position_error_mm,
                orientation_error_deg: s.report.orientation_error_deg,
                q: s.q,
                manipulability: manipulability(&j, Some(&pose.tool_axis())),
            })
        })
        .collect()
}

/// Summarises a grid run.
pub fn summarise(points: &[GridPoint]) -> GridSummary {
    let reach: Vec<&GridPoint> = points.iter().filter(|p| p.reachable).collect();
    let it_total: usize = points.iter().map(|p| p.iterations).sum();
    let fold = |f: fn(&GridPoint) -> f64, init: f64, op: fn(f64, f64) -> f64| {
        reach.iter().map(|p| f(p)).fold(init, op)
    };
    GridSummary {
        points: points.len(),
        reachable: reach.len(),
        reachable_fraction: if points.is_empty() {
            0.0
        } else {
            reach.len() as f64 / points.len() as f64
        },
        iterations_total: it_total,
        iterations_mean: if points.is_empty() {
            0.0
        } else {
            it_total as f64 / points.len() as f64
        },
        iterations_max: points.iter().map(|p| p.iterations).max().unwrap_or(0),
        max_position_error_mm: fold(|p| p.position_error_mm, 0.0, f64::max),
        max_orientation_error_deg: fold(|p| p.orientation_error_deg, 0.0, f64::max),
        min_task_yoshikawa: fold(
            |p| p.manipulability.task_yoshikawa.unwrap_or(0.0),
            f64::INFINITY,
            f64::min,
        ),
        max_task_yoshikawa: fold(
            |p| p.manipulability.task_yoshikawa.unwrap_or(0.0),
            0.0,
            f64::max,
        ),
        max_abs_det_j: points
            .iter()
            .filter_map(|p| p.manipulability.det_j)
            .fold(0.0, |a, d| a.max(d.abs())),
    }
}
