//! The tables, notes and verdicts of the `kinematics` and `pose-error` commands: forward
//! kinematics against Table 3.4's evaluated poses, the Jacobian and manipulability (Eqs
//! 3.17–3.18), inverse kinematics onto the wall judged against Table 3.4's own tolerance, the
//! wall grid, and the pose error from tolerances against Table 3.2 (Eqs 3.2–3.5).
//!
//! # Conventions
//! - Joint values in the tables are display units (mm for D_p, degrees for the angles), in the
//!   robot file's variable order; positions in mm in the bladder frame {B}.
//! - Table 3.4's orientation columns are Z-Y-X Euler angles in radians (`zyx_*_rad`), the Z-Y-Z
//!   Euler angles of Eq 3.6 are printed in degrees (`zyz_*_deg`).
//! - Table 3.4's verdict uses the dissertation's tolerance ε_d = [1 mm, 4°]
//!   ([`PAPER_TOLERANCE_MM`], [`PAPER_TOLERANCE_DEG`]); Table 3.2 entries count as reproduced
//!   within half their last printed digit ([`THREE_DECIMALS`]).
//!
//! Each function returns a [`Report`]: a [`Table`] and the notes a reader needs to read it; the
//! command line prints both.

use super::draw::{self, DrawError};
use super::grid::{GridPoint, GridSummary};
use super::ik::{solve, solve_multistart, IkSettings, IkSolution, PathPoint};
use super::motions::{zeta_difference_norm, PAPER_TOLERANCE_DEG, PAPER_TOLERANCE_MM};
use super::pose_error::{
    combined_tolerances, pose_error, table_3_2, PAPER_COMBINED_ORIENTATION_DEG,
    PAPER_COMBINED_POSITION_MM, TABLE_3_2_DELTAS_MM,
};
use super::rotation::{zyx_from_matrix, zyz_from_matrix};
use super::{manipulability, motion, Ellipsoid, IkGoal, KinematicsError, Motion, Robot, TABLE_3_4};
use crate::input::values::{count_at_most, parse_values, ValueError};
use crate::output::{Cell, Table};
use nalgebra::Vector3;
use std::path::Path;

type Result<T> = std::result::Result<T, KinematicsError>;

/// Most IK iterations per start (`--max-iterations`).
pub const MAX_IK_ITERATIONS: usize = 1_000_000;

/// A request of the `kinematics` commands that cannot be served: a value refused (naming the
/// flag and the value), a description or joint vector refused, a combination of flags that
/// does not go together, or a picture that cannot be drawn.
#[derive(Debug, thiserror::Error)]
pub enum RequestError {
    /// A command-line value refused (names the flag and the value).
    #[error(transparent)]
    Value(#[from] ValueError),
    /// A description, joint vector or solver setting refused.
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    /// `flag: why` (the flag's value refused by the robot).
    #[error("{flag}: {error}")]
    Flag {
        /// The flag whose value the robot refused (e.g. `--start`).
        flag: &'static str,
        /// Why the robot refused it.
        error: KinematicsError,
    },
    /// Flags that do not go together; the message says which.
    #[error("{0}")]
    Usage(&'static str),
    /// A picture could not be drawn.
    #[error(transparent)]
    Draw(#[from] DrawError),
    /// An output file or folder could not be written.
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
}

/// The robot described in `path`, or the bundled Table 3.1 robot.
pub fn robot_or_bundled(path: Option<&Path>) -> Result<Robot> {
    path.map_or_else(|| Ok(Robot::bundled()), Robot::from_file)
}

/// The bladder described in `path`, or the bundled 93 × 96 × 82 mm bladder.
pub fn bladder_or_bundled(path: Option<&Path>) -> Result<Ellipsoid> {
    path.map_or_else(|| Ok(Ellipsoid::bundled()), Ellipsoid::from_file)
}

/// The IK solver settings of the command line, checked: tolerances `tol_mm` (mm) and
/// `tol_deg` (°), at most [`MAX_IK_ITERATIONS`] iterations per start, and the millimetres of
/// position error worth one radian of orientation error.
pub fn ik_settings(
    tol_mm: f64,
    tol_deg: f64,
    max_iterations: usize,
    orientation_scale_mm_per_rad: f64,
) -> std::result::Result<IkSettings, RequestError> {
    count_at_most(
        "--max-iterations",
        max_iterations,
        MAX_IK_ITERATIONS,
        "iterations per start; Table 3.4's longest solve took 11 129",
    )?;
    let s = IkSettings {
        tolerance_mm: tol_mm,
        tolerance_deg: tol_deg,
        max_iterations,
        orientation_scale_mm_per_rad,
        ..IkSettings::default()
    };
    s.validate()?;
    Ok(s)
}

/// A point `x,y,z` (mm) as typed for the flag `name`.
pub fn parse_point(name: &str, s: &str) -> std::result::Result<Vector3<f64>, ValueError> {
    let v = parse_values(name, s)?;
    if v.len() != 3 {
        return Err(ValueError(format!(
            "{name}: expected x,y,z (3 values in mm), got {} values '{s}'",
            v.len()
        )));
    }
    Ok(Vector3::new(v[0], v[1], v[2]))
}

/// What `kinematics ik` is asked: a wall target `x,y,z` (mm) or Table 3.4 motions by name,
/// the start joints (display units, as typed), multistart, and the files of one solution.
#[derive(Debug, Clone, Copy, Default)]
pub struct IkRequest<'a> {
    /// `--target` as typed.
    pub target: Option<&'a str>,
    /// `--motion`: comma-separated motion names.
    pub motion: Option<&'a str>,
    /// `--start` as typed.
    pub start: Option<&'a str>,
    /// Try the built-in further starts when the start does not converge.
    pub multistart: bool,
    /// `--path`: the IK path's CSV file.
    pub path: Option<&'a Path>,
    /// `--svg`: the solution's picture.
    pub svg: Option<&'a Path>,
}

/// The targets and start joints (internal units) of an IK request, checked: the files of one
/// solution need exactly one target and cannot go to stdout.
pub fn ik_plan(
    robot: &Robot,
    r: &IkRequest,
) -> std::result::Result<(Vec<IkTarget>, Vec<Vec<f64>>), RequestError> {
    let point = r.target.map(|t| parse_point("target", t)).transpose()?;
    let targets = ik_targets(point, r.motion)?;
    let files = [r.path, r.svg];
    if files.iter().any(Option::is_some) && targets.len() != 1 {
        return Err(RequestError::Usage(
            "--path and --svg need exactly one target (--target or a single --motion)",
        ));
    }
    if files
        .iter()
        .flatten()
        .any(|p| crate::output::print::is_stdio(p))
    {
        return Err(RequestError::Usage(
            "--path and --svg write files ('-' is not taken: stdout carries the table)",
        ));
    }
    let start = r.start.map(|s| parse_values("start", s)).transpose()?;
    let starts = ik_starts(robot, start, r.multistart).map_err(|error| RequestError::Flag {
        flag: "--start",
        error,
    })?;
    Ok((targets, starts))
}

/// Writes the files of one IK solution that `r` asks for (replacing existing ones only with
/// `force`): the path as CSV (`--path`), then the solution's three-view SVG (`--svg`).
pub fn write_ik_files(
    robot: &Robot,
    bladder: &Ellipsoid,
    r: &IkRequest,
    targets: &[IkTarget],
    run: &IkRun,
    force: bool,
) -> std::result::Result<(), RequestError> {
    use crate::output::print::write_file;
    if let (Some(path), [o]) = (r.path, run.outcomes.as_slice()) {
        let t = path_table(robot, &o.solution.path);
        write_file(path, t.render(crate::output::Format::Csv).as_bytes(), force)?;
    }
    if let (Some(svg), [o], [t]) = (r.svg, run.outcomes.as_slice(), targets) {
        let text = solution_svg(robot, bladder, t, &o.solution)?;
        write_file(svg, text.as_bytes(), force)?;
    }
    Ok(())
}

/// The points of a wall grid of `elevations` × `azimuths` cells: 1 to 1,000,000.
pub fn grid_size(elevations: usize, azimuths: usize) -> std::result::Result<usize, ValueError> {
    let points = elevations.saturating_mul(azimuths);
    if points == 0 || points > 1_000_000 {
        return Err(ValueError(format!(
            "invalid grid {elevations} × {azimuths}: needs 1 to 1,000,000 points"
        )));
    }
    Ok(points)
}

/// An error of [`inverse`]: a target that is not a usable goal, or the solver's.
#[derive(Debug, thiserror::Error)]
pub enum IkRunError {
    /// The target named `label` is not on the wall (or not finite).
    #[error("{label}")]
    Target {
        /// The target's label.
        label: String,
        /// Why it is not usable.
        #[source]
        source: Box<KinematicsError>,
    },
    /// The solver refused its settings or start.
    #[error(transparent)]
    Solver(#[from] Box<KinematicsError>),
}

/// Agreement required to call a 3-decimal table entry reproduced (half its last digit).
pub const THREE_DECIMALS: f64 = 0.0005;

/// A table with the notes printed after it.
#[derive(Debug, Clone)]
pub struct Report {
    /// The table.
    pub table: Table,
    /// Sentences a reader needs to read the table (printed as `note: …`).
    pub notes: Vec<String>,
}

/// A configuration to evaluate: a label, joints in display units and the Table 3.4 row if any.
#[derive(Debug, Clone)]
pub struct Config {
    /// Row label (`q` or the motion's name).
    pub label: String,
    /// Joint values in display units (mm, degrees).
    pub q_display: Vec<f64>,
    /// The Table 3.4 motion the joints come from.
    pub motion: Option<&'static Motion>,
}

/// The motions named in `list` (comma-separated, A–E), or all of Table 3.4 when `None`.
pub fn motions(list: Option<&str>) -> Result<Vec<&'static Motion>> {
    match list {
        Some(m) => m.split(',').map(motion).collect(),
        None => Ok(TABLE_3_4.iter().collect()),
    }
}

/// One configuration at `q_display` (display units, a value list as typed for `--q`), or the
/// computed joints of the motions named in `list` (all of Table 3.4 when neither is given).
pub fn configs(
    q_display: Option<&str>,
    list: Option<&str>,
) -> std::result::Result<Vec<Config>, RequestError> {
    if let Some(v) = q_display.map(|q| parse_values("q", q)).transpose()? {
        return Ok(vec![Config {
            label: "q".into(),
            q_display: v,
            motion: None,
        }]);
    }
    Ok(motions(list)?
        .into_iter()
        .map(|m| Config {
            label: m.name.into(),
            q_display: m.q_display.to_vec(),
            motion: Some(m),
        })
        .collect())
}

fn limit_note(robot: &Robot, label: &str, q: &[f64]) -> Option<String> {
    robot
        .check_limits(q)
        .err()
        .map(|e| format!("{label}: {e} (evaluated anyway)"))
}

/// `prefix` followed by one `<name>_<unit>` column per joint variable, then `suffix`.
fn joint_header(robot: &Robot, prefix: &[&str], suffix: &[&str]) -> Vec<String> {
    let mut h: Vec<String> = prefix.iter().map(|s| s.to_string()).collect();
    h.extend(
        robot
            .variables
            .iter()
            .map(|v| format!("{}_{}", v.name, v.unit())),
    );
    h.extend(suffix.iter().map(|s| s.to_string()));
    h
}

fn table(title: impl Into<String>, header: &[String]) -> Table {
    let h: Vec<&str> = header.iter().map(String::as_str).collect();
    Table::new(title, &h)
}

fn sci(v: f64) -> Cell {
    Cell::text(format!("{v:.3e}"))
}

fn det_cell(det_j: Option<f64>, decimals: usize) -> Cell {
    det_j.map_or(Cell::text(""), |d| {
        Cell::text(format!("{:.*e}", decimals, d))
    })
}

/// Forward kinematics (Eq 3.1) of each configuration: position, Z-Y-Z (Eqs 3.6–3.8) and Z-Y-X
/// Euler angles, the rotation matrix, and for Table 3.4's motions the table's evaluated pose,
/// the difference and the sensor axis' angle to the wall normal.
pub fn forward(robot: &Robot, bladder: &Ellipsoid, cfgs: &[Config]) -> Result<Report> {
    let mut hdr = joint_header(robot, &["config"], &[]);
    hdr.extend(
        [
            "x_mm",
            "y_mm",
            "z_mm",
            "zyz_alpha_deg",
            "zyz_beta_deg",
            "zyz_gamma_deg",
            "zyx_a_rad",
            "zyx_b_rad",
            "zyx_c_rad",
        ]
        .map(String::from),
    );
    hdr.extend((1..=3).flat_map(|i| (1..=3).map(move |k| format!("r{i}{k}"))));
    hdr.extend(
        [
            "paper_x_mm",
            "paper_y_mm",
            "paper_z_mm",
            "paper_diff_mm",
            "paper_zyx_a_rad",
            "paper_zyx_b_rad",
            "paper_zyx_c_rad",
            "axis_vs_wall_normal_deg",
            "within_limits",
        ]
        .map(String::from),
    );
    let mut t = table("Forward kinematics (Craig MDH, Eq 3.1)", &hdr);
    let mut notes = Vec::new();
    let mut max_diff: f64 = 0.0;
    let mut dz = Vec::new();
    for c in cfgs {
        let q = robot.q_from_display(&c.q_display)?;
        let pose = robot.fk(&q);
        let p = pose.position_mm;
        let mut row: Vec<Cell> = vec![c.label.clone().into()];
        row.extend(c.q_display.iter().map(|v| Cell::num(*v, 4)));
        row.extend([p.x, p.y, p.z].iter().map(|v| Cell::num(*v, 4)));
        let zyz = zyz_from_matrix(&pose.rotation);
        row.extend(zyz.iter().map(|v| Cell::num(v.to_degrees(), 4)));
        row.extend(
            zyx_from_matrix(&pose.rotation)
                .iter()
                .map(|v| Cell::num(*v, 4)),
        );
        row.extend(pose.rotation.transpose().iter().map(|v| Cell::num(*v, 6)));
        let within = limit_note(robot, &c.label, &q);
        if let Some(m) = c.motion {
            let ev = Vector3::from(m.evaluated_mm);
            let d = (p - ev).norm();
            max_diff = max_diff.max(d);
            dz.push(p.z - ev.z);
            row.extend(m.evaluated_mm.iter().map(|v| Cell::num(*v, 2)));
            row.push(Cell::num(d, 4));
            row.extend(m.evaluated_zyx_rad.iter().map(|v| Cell::num(*v, 2)));
            let n = bladder.outward_normal(&Vector3::from(m.desired_mm));
            let cos = pose.tool_axis().dot(&n).clamp(-1.0, 1.0);
            row.push(Cell::num(cos.acos().to_degrees(), 2));
        } else {
            row.extend((0..8).map(|_| Cell::text("")));
        }
        row.push(if within.is_some() { "no" } else { "yes" }.into());
        notes.extend(within);
        t.push(row);
    }
    if !dz.is_empty() {
        let mean_dz = dz.iter().sum::<f64>() / dz.len() as f64;
        notes.push(format!(
            "Table 3.4's evaluated positions are within {max_diff:.3} mm of this FK (acceptance 0.15 mm); the offset is mostly in z (mean {mean_dz:+.3} mm): the table fits d1 = -40.9 mm, not Table 3.1's printed -41 mm"
        ));
        notes.push("Table 3.4's orientation columns are Z-Y-X Euler angles in radians (they equal zyx_*_rad here), not the Z-Y-Z degrees of Eq 3.6 its footnote names".into());
        notes.push("axis_vs_wall_normal_deg: angle between the sensor axis and the outward wall normal at the motion's desired point — Table 3.4's evaluated poses are not normal to the wall".into());
    }
    Ok(Report { table: t, notes })
}

/// The geometric Jacobian of each configuration (six rows), with det J, Yoshikawa's
/// manipulability (Eqs 3.17–3.18), the rank, the smallest singular value and the wall-contact
/// task manipulability.
pub fn jacobian(robot: &Robot, cfgs: &[Config]) -> Result<Report> {
    let mut hdr: Vec<String> = vec!["config".into(), "row".into()];
    hdr.extend(robot.variables.iter().map(|v| format!("d_{}", v.name)));
    hdr.extend(
        [
            "det_j",
            "yoshikawa_w",
            "rank",
            "min_singular_value",
            "task_yoshikawa_w",
        ]
        .map(String::from),
    );
    let mut t = table(
        "Geometric Jacobian (rows vx vy vz in mm, wx wy wz in rad; per rad or per mm)",
        &hdr,
    );
    let mut notes = Vec::new();
    for c in cfgs {
        let q = robot.q_from_display(&c.q_display)?;
        notes.extend(limit_note(robot, &c.label, &q));
        let (pose, j) = robot.jacobian(&q);
        let m = manipulability(&j, Some(&pose.tool_axis()));
        for (r, name) in ["vx", "vy", "vz", "wx", "wy", "wz"].iter().enumerate() {
            let mut row: Vec<Cell> = vec![c.label.clone().into(), (*name).into()];
            row.extend((0..j.ncols()).map(|k| Cell::num(j[(r, k)], 6)));
            if r == 0 {
                row.push(det_cell(m.det_j, 3));
                row.push(sci(m.yoshikawa));
                row.push(m.rank.to_string().into());
                row.push(sci(m.min_singular_value));
                row.push(Cell::num(m.task_yoshikawa.unwrap_or(f64::NAN), 3));
            } else {
                row.extend((0..5).map(|_| Cell::text("")));
            }
            t.push(row);
        }
    }
    if robot.dof() == 6 {
        notes.push("the four hyper-spherical axes of Table 3.1 meet in one point, so J has rank 5 everywhere: det J and Yoshikawa's w (Eqs 3.17-3.18) are 0 up to round-off at every configuration, unlike the non-zero values of Fig 3.6. task_yoshikawa_w is the measure of the five wall-contact directions (position and the sensor axis tilt)".into());
    }
    Ok(Report { table: t, notes })
}

/// A wall point to reach: a label, the point (mm, frame {B}) and the Table 3.4 row if any.
#[derive(Debug, Clone)]
pub struct IkTarget {
    /// Row label (`target` or the motion's name).
    pub label: String,
    /// The wall point (mm).
    pub point_mm: Vector3<f64>,
    /// The Table 3.4 motion whose desired point this is.
    pub motion: Option<&'static Motion>,
}

/// One target at `point_mm`, or the desired points of the motions named in `list` (all of Table
/// 3.4 when neither is given).
pub fn ik_targets(point_mm: Option<Vector3<f64>>, list: Option<&str>) -> Result<Vec<IkTarget>> {
    if let Some(p) = point_mm {
        return Ok(vec![IkTarget {
            label: "target".into(),
            point_mm: p,
            motion: None,
        }]);
    }
    Ok(motions(list)?
        .into_iter()
        .map(|m| IkTarget {
            label: m.name.to_string(),
            point_mm: Vector3::from(m.desired_mm),
            motion: Some(m),
        })
        .collect())
}

/// The solution of one target of [`inverse`].
#[derive(Debug, Clone)]
pub struct IkOutcome {
    /// The solution (joints, report, recorded path when asked for).
    pub solution: IkSolution,
    /// Starts tried before it converged (or all of them).
    pub starts_tried: usize,
}

/// The IK table with one solution per target.
#[derive(Debug, Clone)]
pub struct IkRun {
    /// Table and notes.
    pub report: Report,
    /// One outcome per target, in order.
    pub outcomes: Vec<IkOutcome>,
    /// `label: not converged …` lines, one per target that did not converge.
    pub failures: Vec<String>,
}

/// Table 3.4's verdict on its own motion: whether E_p and E_ζ (read as the radians it is) lie
/// within ε_d = [1 mm, 4°] and the computed joints within the robot's limits.
pub fn paper_verdict(robot: &Robot, m: &Motion) -> String {
    let zeta = zeta_difference_norm(m);
    let meets =
        m.e_p_mm <= PAPER_TOLERANCE_MM && m.e_zeta_printed.to_degrees() <= PAPER_TOLERANCE_DEG;
    let lim = robot
        .q_from_display(&m.q_display)
        .ok()
        .and_then(|q| robot.check_limits(&q).err());
    match (meets, &lim) {
        (true, None) => "yes".to_string(),
        (true, Some(e)) => format!("no: {e}"),
        (false, None) => format!(
            "no: E_zeta {:.2} rad = {:.0}° > 4°",
            zeta,
            m.e_zeta_printed.to_degrees()
        ),
        (false, Some(e)) => {
            format!("no: E_zeta {:.0}° > 4°; {e}", m.e_zeta_printed.to_degrees())
        }
    }
}

fn ik_header(robot: &Robot) -> Vec<String> {
    joint_header(
        robot,
        &[
            "target",
            "x_mm",
            "y_mm",
            "z_mm",
            "converged",
            "termination",
            "starts_tried",
            "iterations",
            "position_error_mm",
            "axis_error_deg",
        ],
        &[
            "task_yoshikawa_w",
            "at_limits",
            "paper_iterations",
            "paper_e_p_mm",
            "paper_e_zeta_printed",
            "paper_e_zeta_as_deg",
            "paper_meets_own_tolerance",
        ],
    )
}

/// Solves the IK (Eqs 3.13–3.15, sensor normal to the wall) for every target from `starts`
/// (several: multistart), and tabulates the solutions beside Table 3.4's row and verdict.
pub fn inverse(
    robot: &Robot,
    bladder: &Ellipsoid,
    targets: &[IkTarget],
    starts: &[Vec<f64>],
    settings: &IkSettings,
) -> std::result::Result<IkRun, IkRunError> {
    let mut t = table(
        format!(
            "Inverse kinematics to the wall, sensor normal (tolerance {} mm, {}°)",
            settings.tolerance_mm, settings.tolerance_deg
        ),
        &ik_header(robot),
    );
    let mut outcomes = Vec::new();
    let mut failures = Vec::new();
    for tg in targets {
        let goal = IkGoal::on_wall(bladder, tg.point_mm).map_err(|source| IkRunError::Target {
            label: tg.label.clone(),
            source: Box::new(source),
        })?;
        let (sol, tried) = if starts.len() == 1 {
            (
                solve(robot, &goal, &starts[0], settings).map_err(Box::new)?,
                1,
            )
        } else {
            let ms = solve_multistart(robot, &goal, starts, settings).map_err(Box::new)?;
            (ms.solution, ms.starts_tried)
        };
        let r = &sol.report;
        if !r.converged {
            failures.push(format!(
                "{}: not converged after {} iterations: {} (position error {:.4} mm, axis error {:.4}°)",
                tg.label,
                r.iterations,
                r.termination.describe(),
                r.position_error_mm,
                r.orientation_error_deg
            ));
        }
        let (pose, j) = robot.jacobian(&sol.q);
        let mm = manipulability(&j, Some(&pose.tool_axis()));
        let p = tg.point_mm;
        let mut row: Vec<Cell> = vec![
            tg.label.clone().into(),
            Cell::num(p.x, 3),
            Cell::num(p.y, 3),
            Cell::num(p.z, 3),
            r.converged.to_string().into(),
            r.termination.describe().into(),
            tried.to_string().into(),
            r.iterations.to_string().into(),
            Cell::num(r.position_error_mm, 5),
            Cell::num(r.orientation_error_deg, 5),
        ];
        row.extend(robot.q_to_display(&sol.q).iter().map(|v| Cell::num(*v, 3)));
        row.push(Cell::num(mm.task_yoshikawa.unwrap_or(f64::NAN), 3));
        row.push(r.at_limits.join(" ").into());
        match tg.motion {
            Some(m) => row.extend([
                m.iterations.to_string().into(),
                Cell::num(m.e_p_mm, 2),
                Cell::num(m.e_zeta_printed, 2),
                Cell::num(m.e_zeta_printed.to_degrees(), 1),
                paper_verdict(robot, m).into(),
            ]),
            None => row.extend((0..5).map(|_| Cell::text(""))),
        }
        t.push(row);
        outcomes.push(IkOutcome {
            solution: sol,
            starts_tried: tried,
        });
    }
    let mut notes = Vec::new();
    if targets.iter().any(|t| t.motion.is_some()) {
        notes.push("paper_e_zeta_printed is Table 3.4's E_zeta: the norm of the difference of its Z-Y-X Euler angles in radians, compared in the dissertation with a 4° tolerance (epsilon_d = [1 mm, 4°]); read as the radians it is, none is within 4° (the smallest, motion D's 0.83 rad, is 48°), and motion D's computed D_p = -0.54 mm is outside the prismatic joint's 0-130 mm limit: no motion of Table 3.4 meets its own tolerance".into());
        notes.push("this IK asks the sensor axis (end-effector x, along the last link) to point along the wall's outward normal, i.e. the sensor presses into the wall; Table 3.4's desired orientations are inconsistent on this (motions B and D outward, A and E near inward, C neither)".into());
    }
    Ok(IkRun {
        report: Report { table: t, notes },
        outcomes,
        failures,
    })
}

/// The IK path (joints in display units, errors, det J, manipulability per accepted
/// iteration) as a table for `--path`.
pub fn path_table(robot: &Robot, pts: &[PathPoint]) -> Table {
    let hdr = joint_header(
        robot,
        &["iteration"],
        &[
            "position_error_mm",
            "axis_error_deg",
            "det_j",
            "yoshikawa_w",
            "task_yoshikawa_w",
        ],
    );
    let mut t = table("", &hdr);
    for p in pts {
        let mut row: Vec<Cell> = vec![p.iteration.to_string().into()];
        row.extend(robot.q_to_display(&p.q).iter().map(|v| Cell::num(*v, 6)));
        row.push(Cell::num(p.position_error_mm, 6));
        row.push(Cell::num(p.orientation_error_deg, 6));
        row.push(det_cell(p.det_j, 3));
        row.push(sci(p.yoshikawa));
        row.push(Cell::num(p.task_yoshikawa, 4));
        t.push(row);
    }
    t
}

/// A 3-view SVG of an IK solution reaching `target`, titled with its termination and errors.
pub fn solution_svg(
    robot: &Robot,
    bladder: &Ellipsoid,
    target: &IkTarget,
    sol: &IkSolution,
) -> std::result::Result<String, DrawError> {
    let r = &sol.report;
    let title = format!(
        "{}: IK solution, {} ({:.3} mm, {:.3}°)",
        target.label,
        r.termination.describe(),
        r.position_error_mm,
        r.orientation_error_deg
    );
    let p = target.point_mm;
    draw::robot_three_view_svg(
        robot,
        &sol.q,
        bladder,
        Some((p, bladder.outward_normal(&p))),
        &title,
    )
}

/// The start joints of an IK run (internal units): `start_display` (display units), or Table
/// 3.4's initial pose (D_p = 10 mm, angles 0) for a 6-DOF robot and zeros otherwise; with
/// `multistart` the built-in further starts after it.
pub fn ik_starts(
    robot: &Robot,
    start_display: Option<Vec<f64>>,
    multistart: bool,
) -> Result<Vec<Vec<f64>>> {
    let d = start_display.unwrap_or_else(|| match robot.dof() {
        6 => super::motions::INITIAL_Q_DISPLAY.to_vec(),
        n => vec![0.0; n],
    });
    let mut starts = vec![robot.q_from_display(&d)?];
    if multistart {
        starts.extend(super::ik::default_starts(robot).into_iter().skip(1));
    }
    Ok(starts)
}

/// What `kinematics draw` shows: the joints (display units), the wall target with its normal,
/// and the title — at `q` (its text as typed, for the title), at a Table 3.4 motion's computed
/// joints with its desired point, or at q = 0.
pub type DrawPose = (Vec<f64>, Option<(Vector3<f64>, Vector3<f64>)>, String);

/// The pose of `kinematics draw` (see [`DrawPose`]).
pub fn draw_pose(
    robot: &Robot,
    bladder: &Ellipsoid,
    q: Option<(Vec<f64>, &str)>,
    motion_name: Option<&str>,
) -> Result<DrawPose> {
    Ok(match (q, motion_name) {
        (Some((q, text)), _) => (q, None, format!("{} at q = [{text}]", robot.name)),
        (None, Some(m)) => {
            let m = motion(m)?;
            let p = Vector3::from(m.desired_mm);
            let title = format!(
                "Table 3.4 motion {}: computed joints, desired point",
                m.name
            );
            (
                m.q_display.to_vec(),
                Some((p, bladder.outward_normal(&p))),
                title,
            )
        }
        (None, None) => (
            vec![0.0; robot.dof()],
            None,
            format!("{} at q = 0", robot.name),
        ),
    })
}

/// The three-view SVG of `kinematics draw` at the pose of [`draw_pose`], `q` as typed for
/// `--q` (display units: mm, degrees).
pub fn draw_svg(
    robot: &Robot,
    bladder: &Ellipsoid,
    q: Option<&str>,
    motion_name: Option<&str>,
) -> std::result::Result<String, RequestError> {
    let q = q
        .map(|t| parse_values("q", t).map(|v| (v, t)))
        .transpose()?;
    let (q_display, target, title) = draw_pose(robot, bladder, q, motion_name)?;
    let q = robot.q_from_display(&q_display)?;
    Ok(draw::robot_three_view_svg(
        robot, &q, bladder, target, &title,
    )?)
}

/// Files to write into an output folder: (name, contents).
pub type NamedFiles = Vec<(&'static str, String)>;

/// An error of [`grid_run`]: the solver's or the drawing's.
#[derive(Debug, thiserror::Error)]
pub enum GridRunError {
    /// The solver refused the robot, grid or settings.
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    /// A picture could not be drawn.
    #[error(transparent)]
    Draw(#[from] DrawError),
}

/// IK over the wall grid (`grid` = elevations, azimuths) from the built-in starts, `tick`
/// after every point: the summary report and the files of `--out` (grid.csv: every point,
/// map.svg: the reachability / manipulability map).
pub fn grid_run(
    robot: &Robot,
    bladder: &Ellipsoid,
    grid: (usize, usize),
    settings: &IkSettings,
    tick: &(dyn Fn() + Sync),
) -> std::result::Result<(Report, NamedFiles), GridRunError> {
    let starts = super::ik::default_starts(robot);
    let t0 = std::time::Instant::now();
    let pts = super::grid::wall_grid_with_progress(
        robot, bladder, grid.0, grid.1, settings, &starts, tick,
    )?;
    let secs = t0.elapsed().as_secs_f64();
    let s = super::grid::summarise(&pts);
    let r = grid_summary(&pts, &s, grid, settings, starts.len(), secs);
    let title = format!("{} in {}: wall IK", robot.name, bladder.name);
    let files = vec![
        (
            "grid.csv",
            grid_points(robot, &pts).render(crate::output::Format::Csv),
        ),
        ("map.svg", draw::wall_map_svg(&pts, grid.0, grid.1, &title)?),
    ];
    Ok((r, files))
}

/// Largest vertebra variation accepted by `--deltas-mm` (mm): twice the 5 mm vertebra length.
pub const MAX_DELTA_MM: f64 = 10.0;

/// The vertebra variations |ΔL_v|, |Δl_J1|, |Δl_J2| (mm) of `pose-error --deltas-mm`, checked.
pub fn pose_error_deltas(
    spec: &str,
) -> std::result::Result<[f64; 3], crate::input::values::ValueError> {
    use crate::input::values::{parse_values, show, ValueError};
    let d = parse_values("deltas_mm", spec)?;
    let [a, b, c] = d.as_slice() else {
        return Err(ValueError(format!(
            "invalid parameter deltas_mm = {spec}: expected three finite values ΔL_v,Δl_J1,Δl_J2 in mm"
        )));
    };
    for (part, v) in ["ΔL_v", "Δl_J1", "Δl_J2"].iter().zip(&d) {
        if v.abs() > MAX_DELTA_MM {
            return Err(ValueError(format!(
                "invalid --deltas-mm = {spec}: {part} = {} mm; each variation must lie in \
                 [-{MAX_DELTA_MM}, {MAX_DELTA_MM}] mm (twice the 5 mm vertebra length)",
                show(*v)
            )));
        }
    }
    Ok([*a, *b, *c])
}

/// The grid summary (`quantity,value`) and its notes; `grid` = (elevations, azimuths),
/// `starts` the number of fixed starts, `wall_seconds` the solve time.
pub fn grid_summary(
    pts: &[GridPoint],
    s: &GridSummary,
    grid: (usize, usize),
    settings: &IkSettings,
    starts: usize,
    wall_seconds: f64,
) -> Report {
    let mut t = Table::new(
        format!(
            "IK over {} wall points ({} elevations × {} azimuths), tolerance {} mm / {}°",
            s.points, grid.0, grid.1, settings.tolerance_mm, settings.tolerance_deg
        ),
        &["quantity", "value"],
    );
    let e2 = |v: f64| Cell::text(format!("{v:.2e}"));
    let rows: Vec<(&str, Cell)> = vec![
        ("points", s.points.to_string().into()),
        ("reachable", s.reachable.to_string().into()),
        ("reachable_fraction", Cell::num(s.reachable_fraction, 4)),
        ("iterations_total", s.iterations_total.to_string().into()),
        ("iterations_mean", Cell::num(s.iterations_mean, 1)),
        ("iterations_max", s.iterations_max.to_string().into()),
        (
            "max_position_error_mm (reachable)",
            e2(s.max_position_error_mm),
        ),
        (
            "max_axis_error_deg (reachable)",
            e2(s.max_orientation_error_deg),
        ),
        (
            "min_task_yoshikawa_w (reachable)",
            Cell::num(s.min_task_yoshikawa, 4),
        ),
        (
            "max_task_yoshikawa_w (reachable)",
            Cell::num(s.max_task_yoshikawa, 4),
        ),
        ("max_abs_det_j", e2(s.max_abs_det_j)),
        ("wall_seconds", Cell::num(wall_seconds, 3)),
    ];
    for (k, v) in rows {
        t.push(vec![k.into(), v]);
    }
    let unreach: Vec<f64> = pts
        .iter()
        .filter(|p| !p.reachable)
        .map(|p| p.wall.elevation_deg)
        .collect();
    let mut notes = vec![format!(
        "a point is reachable when one of {starts} fixed starts (Table 3.4's initial pose first) converges within the tolerances and the joint limits"
    )];
    if let (Some(lo), Some(hi)) = (
        unreach.iter().copied().reduce(f64::min),
        unreach.iter().copied().reduce(f64::max),
    ) {
        notes.push(format!("unreachable points lie at elevations {lo:.1}° … {hi:.1}° (the robot enters at the bottom pole, z = -41 mm)"));
    }
    notes.push(format!("det J is 0 up to round-off everywhere (max |det J| = {:.1e}): the 4R base axes meet in one point; the map shows the wall-contact task manipulability instead", s.max_abs_det_j));
    Report { table: t, notes }
}

/// Every grid point (grid.csv): wall position, reachability, the solve, the joints in display
/// units, det J and the task manipulability.
pub fn grid_points(robot: &Robot, pts: &[GridPoint]) -> Table {
    let hdr = joint_header(
        robot,
        &[
            "azimuth_deg",
            "elevation_deg",
            "x_mm",
            "y_mm",
            "z_mm",
            "reachable",
            "termination",
            "start",
            "starts_tried",
            "iterations",
            "position_error_mm",
            "axis_error_deg",
        ],
        &["det_j", "task_yoshikawa_w"],
    );
    let mut g = table("", &hdr);
    for p in pts {
        let w = p.wall.position_mm;
        let mut row: Vec<Cell> = vec![
            Cell::num(p.wall.azimuth_deg, 3),
            Cell::num(p.wall.elevation_deg, 3),
            Cell::num(w.x, 4),
            Cell::num(w.y, 4),
            Cell::num(w.z, 4),
            p.reachable.to_string().into(),
            p.termination.describe().into(),
            p.start.to_string().into(),
            p.starts_tried.to_string().into(),
            p.iterations.to_string().into(),
            sci(p.position_error_mm),
            sci(p.orientation_error_deg),
        ];
        row.extend(robot.q_to_display(&p.q).iter().map(|v| Cell::num(*v, 4)));
        row.push(det_cell(p.manipulability.det_j, 2));
        row.push(Cell::num(
            p.manipulability.task_yoshikawa.unwrap_or(f64::NAN),
            4,
        ));
        g.push(row);
    }
    g
}

fn reproduced(paper: f64, ours: f64) -> bool {
    (paper - ours).abs() <= THREE_DECIMALS
}

/// The joints (display units) of `pose-error --q` as typed, or zeros (Table 3.2's pose).
pub fn pose_error_joints(
    robot: &Robot,
    q: Option<&str>,
) -> std::result::Result<Vec<f64>, ValueError> {
    match q {
        Some(q) => parse_values("q", q),
        None => Ok(vec![0.0; robot.dof()]),
    }
}

/// Table 3.2 (Eqs 3.2–3.5) at `q_display` with vertebra variations `deltas_mm` = |ΔL_v|,
/// |Δl_J1|, |Δl_J2|, plus the combined e_pose; the dissertation's values and a verdict are
/// shown when they apply (bundled robot, q = 0, Section 3.1.2's variations).
pub fn pose_error_table(
    robot: &Robot,
    q_display: &[f64],
    deltas_mm: [f64; 3],
    bundled: bool,
) -> Result<Report> {
    let q = robot.q_from_display(q_display)?;
    let at_zero = q.iter().all(|v| *v == 0.0);
    let paper_applies = at_zero && deltas_mm == TABLE_3_2_DELTAS_MM && bundled;
    let shown: Vec<String> = q_display.iter().map(|v| v.to_string()).collect();
    let mut t = Table::new(
        format!(
            "Pose error from tolerances (Eqs 3.2-3.5) at q = [{}]",
            shown.join(", ")
        ),
        &[
            "uncertainty",
            "position_error_mm",
            "paper_position_mm",
            "orientation_error_deg",
            "orientation_error_zyz_deg",
            "paper_orientation_deg",
            "status",
        ],
    );
    let zyz = |v: Option<f64>| v.map_or(Cell::text("singular"), |x| Cell::num(x, 4));
    let paper = |v: f64| {
        if paper_applies {
            Cell::num(v, 3)
        } else {
            Cell::text("")
        }
    };
    for r in table_3_2(robot, &q, deltas_mm)? {
        let e = &r.error;
        let st = match paper_applies {
            false => "",
            true if reproduced(r.paper_position_mm, e.position_error_mm)
                && reproduced(r.paper_orientation_deg, e.orientation_error_deg) =>
            {
                "reproduced"
            }
            true => "differs",
        };
        t.push(vec![
            r.label.into(),
            Cell::num(e.position_error_mm, 4),
            paper(r.paper_position_mm),
            Cell::num(e.orientation_error_deg, 4),
            zyz(e.orientation_error_zyz_deg),
            paper(r.paper_orientation_deg),
            st.into(),
        ]);
    }
    let c = pose_error(robot, &q, &combined_tolerances(robot, deltas_mm))?;
    let st = match (
        paper_applies,
        reproduced(PAPER_COMBINED_POSITION_MM, c.position_error_mm),
        reproduced(PAPER_COMBINED_ORIENTATION_DEG, c.orientation_error_deg),
    ) {
        (false, _, _) => "",
        (true, true, true) => "reproduced",
        (true, true, false) => "position reproduced; orientation differs",
        _ => "differs",
    };
    t.push(vec![
        "all (vertebrae, 0.002° joints, 0.0762 mm D_p)".into(),
        Cell::num(c.position_error_mm, 4),
        paper(PAPER_COMBINED_POSITION_MM),
        Cell::num(c.orientation_error_deg, 4),
        zyz(c.orientation_error_zyz_deg),
        paper(PAPER_COMBINED_ORIENTATION_DEG),
        st.into(),
    ]);
    let mut notes = vec![
        "all tolerances are applied with the same sign (Table 3.2 lists |Δν|); at q = 0 the continuum is straight and each vertebra dimension moves the tip by n·Δν along it (n = 5 links of L2 = L_v + l_J1 + l_J2)".to_string(),
        "orientation_error_deg is the angle of the first-order rotation; orientation_error_zyz_deg is Eq 3.5 literally, the norm of the Z-Y-Z Euler difference".to_string(),
    ];
    if paper_applies {
        notes.push(format!(
            "combined: the prismatic tolerance 0.0762 mm adds collinearly to 2.370 mm; the five 0.002° joint tolerances give {:.4}°, the dissertation prints 0.008°",
            c.orientation_error_deg
        ));
    }
    Ok(Report { table: t, notes })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_motion_of_table_3_4_meets_its_own_tolerance() {
        let robot = Robot::bundled();
        for m in TABLE_3_4.iter() {
            let v = paper_verdict(&robot, m);
            assert!(v.starts_with("no: "), "{}: {v}", m.name);
        }
        // Motion D: 0.83 rad is 48° > 4°, and its D_p = -0.54 mm is below the 0 mm limit.
        let d = paper_verdict(&robot, motion("D").unwrap());
        assert!(d.contains("48° > 4°") && d.contains("D_p"), "{d}");
    }

    #[test]
    fn table_3_2_reproduces_at_zero() {
        let robot = Robot::bundled();
        let r = pose_error_table(&robot, &[0.0; 6], TABLE_3_2_DELTAS_MM, true).unwrap();
        let csv = r.table.render(crate::output::Format::Csv);
        // The seven single-tolerance rows reproduce Table 3.2 within half the last digit.
        assert_eq!(csv.matches(",reproduced").count(), 7, "{csv}");
    }
}
