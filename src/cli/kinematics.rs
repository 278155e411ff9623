//! `tendon-bench kinematics ...`: forward and inverse kinematics, Jacobian and manipulability,
//! the wall grid and pictures, over `tendon_bench::kinematics`.

use super::args::parse_values;
use super::ExitStatus;
use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use nalgebra::Vector3;
use std::path::{Path, PathBuf};
use tendon_bench::kinematics::grid::{summarise, wall_grid_with_progress};
use tendon_bench::kinematics::ik::{default_starts, solve, solve_multistart, IkSettings};
use tendon_bench::kinematics::motions::{
    zeta_difference_norm, INITIAL_Q_DISPLAY, PAPER_TOLERANCE_DEG, PAPER_TOLERANCE_MM,
};
use tendon_bench::kinematics::rotation::{zyx_from_matrix, zyz_from_matrix};
use tendon_bench::kinematics::{
    draw, manipulability, motion, Ellipsoid, IkGoal, Motion, Robot, TABLE_3_4,
};
use tendon_bench::output::{write_atomic, Cell, Format, Table};

/// Most IK iterations per start (`--max-iterations`).
const MAX_IK_ITERATIONS: usize = 1_000_000;

#[derive(Debug, Subcommand)]
pub enum KinematicsCommand {
    /// Forward kinematics (Eq 3.1): position, rotation matrix, ZYZ (Eqs 3.6–3.8) and ZYX Euler.
    /// With no --q/--motion: Table 3.4's motions A–E, compared with the table.
    Fk(FkArgs),
    /// Inverse kinematics onto the bladder wall, sensor normal to it (Eqs 3.13–3.15).
    /// With no --target/--motion: Table 3.4's motions A–E, compared with the table.
    Ik(IkArgs),
    /// Jacobian, det J, Yoshikawa manipulability (Eqs 3.17–3.18) and the wall-contact task
    /// manipulability at given joints (default: motions A–E).
    Jacobian(FkArgs),
    /// IK over a grid of wall points: reachability, iterations, residuals, manipulability.
    Grid(GridArgs),
    /// Draw the robot in the bladder (front, side and top views) as SVG.
    Draw(DrawArgs),
}

/// Robot and bladder description files.
#[derive(Debug, Clone, Args)]
pub struct DescriptionArgs {
    /// Robot description TOML (default: the bundled Table 3.1 robot).
    #[arg(long)]
    robot: Option<PathBuf>,
    /// Bladder ellipsoid TOML (default: the bundled 93 × 96 × 82 mm bladder).
    #[arg(long)]
    bladder: Option<PathBuf>,
}

impl DescriptionArgs {
    /// True when the bundled robot is used (the dissertation's tables apply to it).
    pub fn is_bundled(&self) -> bool {
        self.robot.is_none()
    }
    pub fn robot(&self) -> Result<Robot> {
        Ok(match &self.robot {
            Some(p) => Robot::from_file(p)?,
            None => Robot::bundled(),
        })
    }
    pub fn bladder(&self) -> Result<Ellipsoid> {
        Ok(match &self.bladder {
            Some(p) => Ellipsoid::from_file(p)?,
            None => Ellipsoid::bundled(),
        })
    }
}

/// Table output.
#[derive(Debug, Clone, Args)]
pub struct TableOut {
    /// Output format on stdout.
    #[arg(long, value_enum, default_value = "text")]
    format: Format,
    /// Also write the table as CSV to this file (atomically).
    #[arg(long)]
    out: Option<PathBuf>,
}

impl TableOut {
    /// Prints the table and its notes: on stdout after the table for text/markdown, on stderr
    /// for CSV (so stdout stays machine-readable).
    pub fn emit(&self, table: &Table, notes: &[String]) -> Result<()> {
        print!("{}", table.render(self.format));
        let notes_out: Vec<String> = notes.iter().map(|n| format!("note: {n}")).collect();
        match self.format {
            Format::Csv => notes_out.iter().for_each(|n| eprintln!("{n}")),
            _ => {
                if !notes_out.is_empty() {
                    println!();
                }
                notes_out.iter().for_each(|n| println!("{n}"));
            }
        }
        if let Some(p) = &self.out {
            write_atomic(p, table.render(Format::Csv).as_bytes())?;
            eprintln!("wrote {}", p.display());
        }
        Ok(())
    }
}

#[derive(Debug, Args)]
pub struct FkArgs {
    /// Joint values q = D_p,θ_R1,θ_P,θ_Y,θ_R2,θ (mm, degrees), in the robot file's variable order.
    #[arg(long, allow_hyphen_values = true, conflicts_with = "motion")]
    q: Option<String>,
    /// Table 3.4 motions by name (A–E), comma-separated: their computed joint values.
    #[arg(long)]
    motion: Option<String>,
    #[command(flatten)]
    desc: DescriptionArgs,
    #[command(flatten)]
    out: TableOut,
}

/// A configuration to evaluate: a label, joints in display units and the Table 3.4 row if any.
struct Config {
    label: String,
    q_display: Vec<f64>,
    motion: Option<&'static Motion>,
}

fn configs(q: &Option<String>, motions: &Option<String>) -> Result<Vec<Config>> {
    if let Some(q) = q {
        let v = parse_values("q", q)?;
        return Ok(vec![Config {
            label: "q".into(),
            q_display: v,
            motion: None,
        }]);
    }
    let list: Vec<&'static Motion> = match motions {
        Some(m) => m.split(',').map(motion).collect::<Result<_, _>>()?,
        None => TABLE_3_4.iter().collect(),
    };
    Ok(list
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

fn fk(a: FkArgs) -> Result<ExitStatus> {
    let robot = a.desc.robot()?;
    let bladder = a.desc.bladder()?;
    let cfgs = configs(&a.q, &a.motion)?;
    let mut hdr: Vec<String> = vec!["config".into()];
    hdr.extend(
        robot
            .variables
            .iter()
            .map(|v| format!("{}_{}", v.name, v.unit())),
    );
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
    let h: Vec<&str> = hdr.iter().map(String::as_str).collect();
    let mut t = Table::new("Forward kinematics (Craig MDH, Eq 3.1)", &h);
    let mut notes = Vec::new();
    let mut max_diff: f64 = 0.0;
    let mut dz = Vec::new();
    for c in &cfgs {
        let q = robot.q_from_display(&c.q_display)?;
        let pose = robot.fk(&q);
        let p = pose.position_mm;
        let zyz = zyz_from_matrix(&pose.rotation);
        let zyx = zyx_from_matrix(&pose.rotation);
        let mut row: Vec<Cell> = vec![c.label.clone().into()];
        row.extend(c.q_display.iter().map(|v| Cell::num(*v, 4)));
        row.extend([p.x, p.y, p.z].iter().map(|v| Cell::num(*v, 4)));
        row.extend(zyz.iter().map(|v| Cell::num(v.to_degrees(), 4)));
        row.extend(zyx.iter().map(|v| Cell::num(*v, 4)));
        row.extend(pose.rotation.transpose().iter().map(|v| Cell::num(*v, 6)));
        let within = limit_note(&robot, &c.label, &q);
        if let Some(m) = c.motion {
            let ev = Vector3::from(m.evaluated_mm);
            let d = (p - ev).norm();
            max_diff = max_diff.max(d);
            dz.push(p.z - ev.z);
            row.extend(m.evaluated_mm.iter().map(|v| Cell::num(*v, 2)));
            row.push(Cell::num(d, 4));
            row.extend(m.evaluated_zyx_rad.iter().map(|v| Cell::num(*v, 2)));
            let n = bladder.outward_normal(&Vector3::from(m.desired_mm));
            row.push(Cell::num(
                pose.tool_axis()
                    .dot(&n)
                    .clamp(-1.0, 1.0)
                    .acos()
                    .to_degrees(),
                2,
            ));
        } else {
            row.extend((0..8).map(|_| Cell::text("")));
        }
        row.push(if within.is_some() {
            "no".into()
        } else {
            "yes".into()
        });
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
    a.out.emit(&t, &notes)?;
    Ok(ExitStatus::Success)
}

fn jacobian(a: FkArgs) -> Result<ExitStatus> {
    let robot = a.desc.robot()?;
    let cfgs = configs(&a.q, &a.motion)?;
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
    let h: Vec<&str> = hdr.iter().map(String::as_str).collect();
    let mut t = Table::new(
        "Geometric Jacobian (rows vx vy vz in mm, wx wy wz in rad; per rad or per mm)",
        &h,
    );
    let mut notes = Vec::new();
    for c in &cfgs {
        let q = robot.q_from_display(&c.q_display)?;
        notes.extend(limit_note(&robot, &c.label, &q));
        let (pose, j) = robot.jacobian(&q);
        let m = manipulability(&j, Some(&pose.tool_axis()));
        for (r, name) in ["vx", "vy", "vz", "wx", "wy", "wz"].iter().enumerate() {
            let mut row: Vec<Cell> = vec![c.label.clone().into(), (*name).into()];
            row.extend((0..j.ncols()).map(|k| Cell::num(j[(r, k)], 6)));
            if r == 0 {
                row.push(
                    m.det_j
                        .map_or(Cell::text(""), |d| Cell::text(format!("{d:.3e}"))),
                );
                row.push(Cell::text(format!("{:.3e}", m.yoshikawa)));
                row.push(m.rank.to_string().into());
                row.push(Cell::text(format!("{:.3e}", m.min_singular_value)));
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
    a.out.emit(&t, &notes)?;
    Ok(ExitStatus::Success)
}

/// IK solver settings on the command line.
#[derive(Debug, Clone, Args)]
pub struct IkSettingsArgs {
    /// Position tolerance (mm).
    #[arg(value_parser = super::args::finite_f64, long, default_value_t = 0.01)]
    tol_mm: f64,
    /// Orientation tolerance (degrees: angle between the sensor axis and the wall normal).
    #[arg(value_parser = super::args::finite_f64, long, default_value_t = 0.01)]
    tol_deg: f64,
    /// Iterations per start.
    #[arg(long, default_value_t = 500)]
    max_iterations: usize,
    /// Millimetres of position error worth one radian of orientation error.
    #[arg(value_parser = super::args::finite_f64, long, default_value_t = 20.0)]
    orientation_scale_mm_per_rad: f64,
}

impl IkSettingsArgs {
    fn settings(&self) -> Result<IkSettings> {
        super::args::count_at_most(
            "--max-iterations",
            self.max_iterations,
            MAX_IK_ITERATIONS,
            "iterations per start; Table 3.4's longest solve took 11 129",
        )?;
        let s = IkSettings {
            tolerance_mm: self.tol_mm,
            tolerance_deg: self.tol_deg,
            max_iterations: self.max_iterations,
            orientation_scale_mm_per_rad: self.orientation_scale_mm_per_rad,
            ..IkSettings::default()
        };
        s.validate()?;
        Ok(s)
    }
}

#[derive(Debug, Args)]
pub struct IkArgs {
    /// Wall target x,y,z (mm); the sensor is asked to be normal to the wall there.
    #[arg(long, allow_hyphen_values = true, conflicts_with = "motion")]
    target: Option<String>,
    /// Table 3.4 motions by name (A–E), comma-separated: their desired points.
    #[arg(long)]
    motion: Option<String>,
    /// Start joints D_p,θ_R1,θ_P,θ_Y,θ_R2,θ (mm, deg); default Table 3.4's initial pose
    /// (D_p = 10 mm, angles 0).
    #[arg(long, allow_hyphen_values = true)]
    start: Option<String>,
    /// When the start does not converge, try the built-in list of further starts.
    #[arg(long)]
    multistart: bool,
    /// Write the IK path (joints, errors, det J, manipulability per accepted iteration) as CSV;
    /// one target only.
    #[arg(long)]
    path: Option<PathBuf>,
    /// Write a 3-view SVG of the solution; one target only.
    #[arg(long)]
    svg: Option<PathBuf>,
    #[command(flatten)]
    settings: IkSettingsArgs,
    #[command(flatten)]
    desc: DescriptionArgs,
    #[command(flatten)]
    out: TableOut,
}

fn parse_point(name: &str, s: &str) -> Result<Vector3<f64>> {
    let v = parse_values(name, s)?;
    if v.len() != 3 {
        bail!(
            "{name}: expected x,y,z (3 values in mm), got {} values '{s}'",
            v.len()
        );
    }
    Ok(Vector3::new(v[0], v[1], v[2]))
}

fn ik(a: IkArgs) -> Result<ExitStatus> {
    let robot = a.desc.robot()?;
    let bladder = a.desc.bladder()?;
    let settings = a.settings.settings()?;
    let targets: Vec<(String, Vector3<f64>, Option<&'static Motion>)> = if let Some(t) = &a.target {
        vec![("target".into(), parse_point("target", t)?, None)]
    } else {
        let list: Vec<&'static Motion> = match &a.motion {
            Some(m) => m.split(',').map(motion).collect::<Result<_, _>>()?,
            None => TABLE_3_4.iter().collect(),
        };
        list.into_iter()
            .map(|m| (m.name.to_string(), Vector3::from(m.desired_mm), Some(m)))
            .collect()
    };
    if (a.path.is_some() || a.svg.is_some()) && targets.len() != 1 {
        bail!("--path and --svg need exactly one target (--target or a single --motion)");
    }
    let start_display = match &a.start {
        Some(s) => parse_values("start", s)?,
        None if robot.dof() == 6 => INITIAL_Q_DISPLAY.to_vec(),
        None => vec![0.0; robot.dof()],
    };
    let q0 = robot.q_from_display(&start_display).context("--start")?;
    let mut starts = vec![q0.clone()];
    if a.multistart {
        starts.extend(default_starts(&robot).into_iter().skip(1));
    }
    let mut hdr: Vec<String> = [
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
    ]
    .map(String::from)
    .to_vec();
    hdr.extend(
        robot
            .variables
            .iter()
            .map(|v| format!("{}_{}", v.name, v.unit())),
    );
    hdr.extend(
        [
            "task_yoshikawa_w",
            "at_limits",
            "paper_iterations",
            "paper_e_p_mm",
            "paper_e_zeta_printed",
            "paper_e_zeta_as_deg",
            "paper_meets_own_tolerance",
        ]
        .map(String::from),
    );
    let h: Vec<&str> = hdr.iter().map(String::as_str).collect();
    let mut t = Table::new(
        format!(
            "Inverse kinematics to the wall, sensor normal (tolerance {} mm, {}°)",
            settings.tolerance_mm, settings.tolerance_deg
        ),
        &h,
    );
    let mut status = ExitStatus::Success;
    let mut notes = Vec::new();
    let record = a.path.is_some();
    for (label, p, m) in &targets {
        let goal = IkGoal::on_wall(&bladder, *p).with_context(|| label.clone())?;
        let s = IkSettings {
            record_path: record,
            ..settings
        };
        let (sol, tried) = if starts.len() == 1 {
            (solve(&robot, &goal, &q0, &s)?, 1)
        } else {
            let ms = solve_multistart(&robot, &goal, &starts, &s)?;
            let tried = ms.starts_tried;
            (ms.solution, tried)
        };
        let r = &sol.report;
        if !r.converged {
            status = ExitStatus::Partial;
            eprintln!(
                "{label}: not converged after {} iterations: {} (position error {:.4} mm, axis error {:.4}°)",
                r.iterations,
                r.termination.describe(),
                r.position_error_mm,
                r.orientation_error_deg
            );
        }
        let (pose, j) = robot.jacobian(&sol.q);
        let mm = manipulability(&j, Some(&pose.tool_axis()));
        let mut row: Vec<Cell> = vec![
            label.clone().into(),
            Cell::num(p.x, 3),
            Cell::num(p.y, 3),
            Cell::num(p.z, 3),
        ];
        row.push(r.converged.to_string().into());
        row.push(r.termination.describe().into());
        row.push(tried.to_string().into());
        row.push(r.iterations.to_string().into());
        row.push(Cell::num(r.position_error_mm, 5));
        row.push(Cell::num(r.orientation_error_deg, 5));
        row.extend(robot.q_to_display(&sol.q).iter().map(|v| Cell::num(*v, 3)));
        row.push(Cell::num(mm.task_yoshikawa.unwrap_or(f64::NAN), 3));
        row.push(r.at_limits.join(" ").into());
        match m {
            Some(m) => {
                let zeta = zeta_difference_norm(m);
                let meets = m.e_p_mm <= PAPER_TOLERANCE_MM
                    && m.e_zeta_printed.to_degrees() <= PAPER_TOLERANCE_DEG;
                let lim = robot
                    .q_from_display(&m.q_display)
                    .ok()
                    .and_then(|q| robot.check_limits(&q).err());
                row.push(m.iterations.to_string().into());
                row.push(Cell::num(m.e_p_mm, 2));
                row.push(Cell::num(m.e_zeta_printed, 2));
                row.push(Cell::num(m.e_zeta_printed.to_degrees(), 1));
                row.push(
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
                    .into(),
                );
            }
            None => row.extend((0..5).map(|_| Cell::text(""))),
        }
        t.push(row);
        if let Some(path) = &a.path {
            write_path_csv(path, &robot, &sol.path)?;
            eprintln!("wrote {}", path.display());
        }
        if let Some(svg) = &a.svg {
            let title = format!(
                "{label}: IK solution, {} ({:.3} mm, {:.3}°)",
                r.termination.describe(),
                r.position_error_mm,
                r.orientation_error_deg
            );
            let text = draw::robot_three_view_svg(
                &robot,
                &sol.q,
                &bladder,
                Some((*p, bladder.outward_normal(p))),
                &title,
            )?;
            write_atomic(svg, text.as_bytes())?;
            eprintln!("wrote {}", svg.display());
        }
    }
    if targets.iter().any(|(_, _, m)| m.is_some()) {
        notes.push("paper_e_zeta_printed is Table 3.4's E_zeta: the norm of the difference of its Z-Y-X Euler angles in radians, compared in the dissertation with a 4° tolerance (epsilon_d = [1 mm, 4°]); read as the radians it is, none is within 4° (the smallest, motion D's 0.83 rad, is 48°), and motion D's computed D_p = -0.54 mm is outside the prismatic joint's 0-130 mm limit: no motion of Table 3.4 meets its own tolerance".into());
        notes.push("this IK asks the sensor axis (end-effector x, along the last link) to point along the wall's outward normal, i.e. the sensor presses into the wall; Table 3.4's desired orientations are inconsistent on this (motions B and D outward, A and E near inward, C neither)".into());
    }
    a.out.emit(&t, &notes)?;
    Ok(status)
}

fn write_path_csv(
    path: &Path,
    robot: &Robot,
    pts: &[tendon_bench::kinematics::ik::PathPoint],
) -> Result<()> {
    let mut hdr: Vec<String> = vec!["iteration".into()];
    hdr.extend(
        robot
            .variables
            .iter()
            .map(|v| format!("{}_{}", v.name, v.unit())),
    );
    hdr.extend(
        [
            "position_error_mm",
            "axis_error_deg",
            "det_j",
            "yoshikawa_w",
            "task_yoshikawa_w",
        ]
        .map(String::from),
    );
    let h: Vec<&str> = hdr.iter().map(String::as_str).collect();
    let mut t = Table::new("", &h);
    for p in pts {
        let mut row: Vec<Cell> = vec![p.iteration.to_string().into()];
        row.extend(robot.q_to_display(&p.q).iter().map(|v| Cell::num(*v, 6)));
        row.push(Cell::num(p.position_error_mm, 6));
        row.push(Cell::num(p.orientation_error_deg, 6));
        row.push(
            p.det_j
                .map_or(Cell::text(""), |d| Cell::text(format!("{d:.3e}"))),
        );
        row.push(Cell::text(format!("{:.3e}", p.yoshikawa)));
        row.push(Cell::num(p.task_yoshikawa, 4));
        t.push(row);
    }
    write_atomic(path, t.render(Format::Csv).as_bytes())?;
    Ok(())
}

#[derive(Debug, Args)]
pub struct GridArgs {
    /// Elevation rows of the wall grid (cell centres from −90° to 90°).
    #[arg(long, default_value_t = 25)]
    elevations: usize,
    /// Azimuth columns of the wall grid (cell centres over 360°).
    #[arg(long, default_value_t = 24)]
    azimuths: usize,
    /// Folder for grid.csv (every point) and map.svg (reachability / manipulability map);
    /// earlier results there are replaced only with `--force`.
    #[arg(long = "out", alias = "out-dir")]
    out: Option<PathBuf>,
    /// Replace the results of an earlier grid in the `--out` folder.
    #[arg(long)]
    force: bool,
    #[command(flatten)]
    settings: IkSettingsArgs,
    #[command(flatten)]
    desc: DescriptionArgs,
    /// Output format of the summary on stdout.
    #[arg(long, value_enum, default_value = "text")]
    format: Format,
}

fn grid(a: GridArgs) -> Result<ExitStatus> {
    let robot = a.desc.robot()?;
    let bladder = a.desc.bladder()?;
    let settings = a.settings.settings()?;
    let points = a.elevations.saturating_mul(a.azimuths);
    if points == 0 || points > 1_000_000 {
        bail!(
            "invalid grid {} × {}: needs 1 to 1,000,000 points",
            a.elevations,
            a.azimuths
        );
    }
    let starts = default_starts(&robot);
    let t0 = std::time::Instant::now();
    // The largest grid (10⁶ points, the limit above) takes about 20 minutes on two cores, so the
    // progress (points, rate, time left) is shown on a terminal.
    let bar = indicatif::ProgressBar::new(points as u64);
    if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} points  {per_sec}  eta {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
    } else {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let pts = wall_grid_with_progress(
        &robot,
        &bladder,
        a.elevations,
        a.azimuths,
        &settings,
        &starts,
        &|| bar.inc(1),
    );
    bar.finish_and_clear();
    let pts = pts?;
    let secs = t0.elapsed().as_secs_f64();
    let s = summarise(&pts);
    let mut t = Table::new(
        format!(
            "IK over {} wall points ({} elevations × {} azimuths), tolerance {} mm / {}°",
            s.points, a.elevations, a.azimuths, settings.tolerance_mm, settings.tolerance_deg
        ),
        &["quantity", "value"],
    );
    let rows: Vec<(&str, Cell)> = vec![
        ("points", s.points.to_string().into()),
        ("reachable", s.reachable.to_string().into()),
        ("reachable_fraction", Cell::num(s.reachable_fraction, 4)),
        ("iterations_total", s.iterations_total.to_string().into()),
        ("iterations_mean", Cell::num(s.iterations_mean, 1)),
        ("iterations_max", s.iterations_max.to_string().into()),
        (
            "max_position_error_mm (reachable)",
            Cell::text(format!("{:.2e}", s.max_position_error_mm)),
        ),
        (
            "max_axis_error_deg (reachable)",
            Cell::text(format!("{:.2e}", s.max_orientation_error_deg)),
        ),
        (
            "min_task_yoshikawa_w (reachable)",
            Cell::num(s.min_task_yoshikawa, 4),
        ),
        (
            "max_task_yoshikawa_w (reachable)",
            Cell::num(s.max_task_yoshikawa, 4),
        ),
        (
            "max_abs_det_j",
            Cell::text(format!("{:.2e}", s.max_abs_det_j)),
        ),
        ("wall_seconds", Cell::num(secs, 3)),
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
        "a point is reachable when one of {} fixed starts (Table 3.4's initial pose first) converges within the tolerances and the joint limits",
        starts.len()
    )];
    if let (Some(lo), Some(hi)) = (
        unreach.iter().copied().reduce(f64::min),
        unreach.iter().copied().reduce(f64::max),
    ) {
        notes.push(format!("unreachable points lie at elevations {lo:.1}° … {hi:.1}° (the robot enters at the bottom pole, z = -41 mm)"));
    }
    notes.push(format!("det J is 0 up to round-off everywhere (max |det J| = {:.1e}): the 4R base axes meet in one point; the map shows the wall-contact task manipulability instead", s.max_abs_det_j));
    print!("{}", t.render(a.format));
    let to_err = a.format == Format::Csv;
    for n in &notes {
        if to_err {
            eprintln!("note: {n}")
        } else {
            println!("note: {n}")
        }
    }
    if let Some(out) = &a.out {
        let dir = tendon_bench::output::OutDir::open(
            out,
            &[],
            "kinematics grid",
            tendon_bench::output::Policy::Fresh,
            a.force,
        )?;
        if a.force {
            dir.clear();
        }
        let mut hdr: Vec<String> = [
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
        ]
        .map(String::from)
        .to_vec();
        hdr.extend(
            robot
                .variables
                .iter()
                .map(|v| format!("{}_{}", v.name, v.unit())),
        );
        hdr.extend(["det_j", "task_yoshikawa_w"].map(String::from));
        let h: Vec<&str> = hdr.iter().map(String::as_str).collect();
        let mut g = Table::new("", &h);
        for p in &pts {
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
                Cell::text(format!("{:.3e}", p.position_error_mm)),
                Cell::text(format!("{:.3e}", p.orientation_error_deg)),
            ];
            row.extend(robot.q_to_display(&p.q).iter().map(|v| Cell::num(*v, 4)));
            row.push(
                p.manipulability
                    .det_j
                    .map_or(Cell::text(""), |d| Cell::text(format!("{d:.2e}"))),
            );
            row.push(Cell::num(
                p.manipulability.task_yoshikawa.unwrap_or(f64::NAN),
                4,
            ));
            g.push(row);
        }
        dir.write("grid.csv", g.render(Format::Csv).as_bytes())?;
        let svg = draw::wall_map_svg(
            &pts,
            a.elevations,
            a.azimuths,
            &format!("{} in {}: wall IK", robot.name, bladder.name),
        )?;
        dir.write("map.svg", svg.as_bytes())?;
        eprintln!("wrote {}/grid.csv and map.svg", dir.shown().display());
    }
    Ok(ExitStatus::Success)
}

#[derive(Debug, Args)]
pub struct DrawArgs {
    /// Joint values D_p,θ_R1,θ_P,θ_Y,θ_R2,θ (mm, deg).
    #[arg(long, allow_hyphen_values = true, conflicts_with = "motion")]
    q: Option<String>,
    /// A Table 3.4 motion (A–E): its computed joints and desired point.
    #[arg(long)]
    motion: Option<String>,
    /// SVG file to write.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    desc: DescriptionArgs,
}

fn draw_cmd(a: DrawArgs) -> Result<ExitStatus> {
    let robot = a.desc.robot()?;
    let bladder = a.desc.bladder()?;
    let (q_display, target, title) = match (&a.q, &a.motion) {
        (Some(q), _) => (
            parse_values("q", q)?,
            None,
            format!("{} at q = [{q}]", robot.name),
        ),
        (None, Some(m)) => {
            let m = motion(m)?;
            let p = Vector3::from(m.desired_mm);
            (
                m.q_display.to_vec(),
                Some((p, bladder.outward_normal(&p))),
                format!(
                    "Table 3.4 motion {}: computed joints, desired point",
                    m.name
                ),
            )
        }
        (None, None) => (
            vec![0.0; robot.dof()],
            None,
            format!("{} at q = 0", robot.name),
        ),
    };
    let q = robot.q_from_display(&q_display)?;
    let svg = draw::robot_three_view_svg(&robot, &q, &bladder, target, &title)?;
    write_atomic(&a.out, svg.as_bytes())?;
    eprintln!("wrote {}", a.out.display());
    Ok(ExitStatus::Success)
}

pub fn run(cmd: KinematicsCommand) -> Result<ExitStatus> {
    match cmd {
        KinematicsCommand::Fk(a) => fk(a),
        KinematicsCommand::Ik(a) => ik(a),
        KinematicsCommand::Jacobian(a) => jacobian(a),
        KinematicsCommand::Grid(a) => grid(a),
        KinematicsCommand::Draw(a) => draw_cmd(a),
    }
}
