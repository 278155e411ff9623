//! `tendon-bench kinematics ...`: forward and inverse kinematics, Jacobian and manipulability,
//! the wall grid and pictures, over `tendon_bench::kinematics`.

use super::args::{parse_values, FormatArg};
use super::ExitStatus;
use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use nalgebra::Vector3;
use std::path::PathBuf;
use tendon_bench::kinematics::grid::{summarise, wall_grid_with_progress};
use tendon_bench::kinematics::ik::{default_starts, IkSettings};
use tendon_bench::kinematics::motions::INITIAL_Q_DISPLAY;
use tendon_bench::kinematics::report::{self, Report};
use tendon_bench::kinematics::{draw, motion, Ellipsoid, Robot};
use tendon_bench::output::Table;
use tendon_bench::output::{write_atomic, Format, OutDir, Policy};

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
    format: FormatArg,
    /// Also write the table as CSV to this file (atomically).
    #[arg(long)]
    out: Option<PathBuf>,
}

impl TableOut {
    /// Prints the table and its notes: on stdout after the table for text/markdown, on stderr
    /// for CSV (so stdout stays machine-readable).
    pub fn emit(&self, table: &Table, notes: &[String]) -> Result<()> {
        print!("{}", table.render(self.format.into()));
        let notes_out: Vec<String> = notes.iter().map(|n| format!("note: {n}")).collect();
        match self.format.into() {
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

/// Prints a report's table and notes (see [`TableOut::emit`]).
pub fn emit(out: &TableOut, r: &Report) -> Result<()> {
    out.emit(&r.table, &r.notes)
}

fn configs(a: &FkArgs) -> Result<Vec<report::Config>> {
    let q = a.q.as_deref().map(|q| parse_values("q", q)).transpose()?;
    Ok(report::configs(q, a.motion.as_deref())?)
}

fn fk(a: FkArgs) -> Result<ExitStatus> {
    let cfgs = configs(&a)?;
    emit(
        &a.out,
        &report::forward(&a.desc.robot()?, &a.desc.bladder()?, &cfgs)?,
    )?;
    Ok(ExitStatus::Success)
}

fn jacobian(a: FkArgs) -> Result<ExitStatus> {
    let cfgs = configs(&a)?;
    emit(&a.out, &report::jacobian(&a.desc.robot()?, &cfgs)?)?;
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
    let settings = IkSettings {
        record_path: a.path.is_some(),
        ..a.settings.settings()?
    };
    let point = a
        .target
        .as_deref()
        .map(|t| parse_point("target", t))
        .transpose()?;
    let targets = report::ik_targets(point, a.motion.as_deref())?;
    if (a.path.is_some() || a.svg.is_some()) && targets.len() != 1 {
        bail!("--path and --svg need exactly one target (--target or a single --motion)");
    }
    let start_display = match &a.start {
        Some(s) => parse_values("start", s)?,
        None if robot.dof() == 6 => INITIAL_Q_DISPLAY.to_vec(),
        None => vec![0.0; robot.dof()],
    };
    let q0 = robot.q_from_display(&start_display).context("--start")?;
    let mut starts = vec![q0];
    if a.multistart {
        starts.extend(default_starts(&robot).into_iter().skip(1));
    }
    let run = report::inverse(&robot, &bladder, &targets, &starts, &settings)?;
    for f in &run.failures {
        eprintln!("{f}");
    }
    if let (Some(path), [o]) = (&a.path, run.outcomes.as_slice()) {
        let t = report::path_table(&robot, &o.solution.path);
        write_atomic(path, t.render(Format::Csv).as_bytes())?;
        eprintln!("wrote {}", path.display());
    }
    if let (Some(svg), [o], [t]) = (&a.svg, run.outcomes.as_slice(), targets.as_slice()) {
        let text = report::solution_svg(&robot, &bladder, t, &o.solution)?;
        write_atomic(svg, text.as_bytes())?;
        eprintln!("wrote {}", svg.display());
    }
    emit(&a.out, &run.report)?;
    Ok(if run.failures.is_empty() {
        ExitStatus::Success
    } else {
        ExitStatus::Partial
    })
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
    format: FormatArg,
}

/// A progress bar on a terminal, hidden otherwise.
pub fn progress_bar(len: u64, template: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len);
    if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        bar.set_style(
            indicatif::ProgressStyle::with_template(template)
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
    } else {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    bar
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
    let bar = progress_bar(
        points as u64,
        "{bar:40} {pos}/{len} points  {per_sec}  eta {eta}",
    );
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
    let grid = (a.elevations, a.azimuths);
    let r = report::grid_summary(&pts, &s, grid, &settings, starts.len(), secs);
    let format: Format = a.format.into();
    print!("{}", r.table.render(format));
    for n in &r.notes {
        if format == Format::Csv {
            eprintln!("note: {n}")
        } else {
            println!("note: {n}")
        }
    }
    if let Some(out) = &a.out {
        let dir = OutDir::open(out, &[], "kinematics grid", Policy::Fresh, a.force)?;
        if a.force {
            dir.clear();
        }
        let g = report::grid_points(&robot, &pts);
        dir.write("grid.csv", g.render(Format::Csv).as_bytes())?;
        let title = format!("{} in {}: wall IK", robot.name, bladder.name);
        let svg = draw::wall_map_svg(&pts, a.elevations, a.azimuths, &title)?;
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
