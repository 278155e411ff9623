//! `tendon-bench kinematics ...`: forward and inverse kinematics, Jacobian and manipulability,
//! the wall grid and pictures, over `tendon_bench::kinematics`.

use super::args::{progress_bar, write_file, ForceArgs, FormatArgs, TableOut};
use super::ExitStatus;
use anyhow::Result;
use clap::{Args, Subcommand};
use std::path::PathBuf;
use tendon_bench::kinematics::ik::IkSettings;
use tendon_bench::kinematics::report::{self, IkRequest, Report};
use tendon_bench::kinematics::{Ellipsoid, Robot};
use tendon_bench::output::{OutDir, Policy};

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
        Ok(report::robot_or_bundled(self.robot.as_deref())?)
    }
    pub fn bladder(&self) -> Result<Ellipsoid> {
        Ok(report::bladder_or_bundled(self.bladder.as_deref())?)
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
    Ok(report::configs(a.q.as_deref(), a.motion.as_deref())?)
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
        let scale = self.orientation_scale_mm_per_rad;
        let (tol_mm, tol_deg, max) = (self.tol_mm, self.tol_deg, self.max_iterations);
        Ok(report::ik_settings(tol_mm, tol_deg, max, scale)?)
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

fn ik(a: IkArgs) -> Result<ExitStatus> {
    let robot = a.desc.robot()?;
    let bladder = a.desc.bladder()?;
    let settings = IkSettings {
        record_path: a.path.is_some(),
        ..a.settings.settings()?
    };
    let request = IkRequest {
        target: a.target.as_deref(),
        motion: a.motion.as_deref(),
        start: a.start.as_deref(),
        multistart: a.multistart,
        path: a.path.as_deref(),
        svg: a.svg.as_deref(),
    };
    let (targets, starts) = report::ik_plan(&robot, &request)?;
    let run = report::inverse(&robot, &bladder, &targets, &starts, &settings)?;
    for f in &run.failures {
        eprintln!("{f}");
    }
    let force = a.out.output.force;
    report::write_ik_files(&robot, &bladder, &request, &targets, &run, force)?;
    emit(&a.out, &run.report)?;
    Ok(ExitStatus::partial_if(!run.failures.is_empty()))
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
    #[command(flatten)]
    force: ForceArgs,
    #[command(flatten)]
    settings: IkSettingsArgs,
    #[command(flatten)]
    desc: DescriptionArgs,
    #[command(flatten)]
    format: FormatArgs,
}

fn grid(a: GridArgs) -> Result<ExitStatus> {
    let (robot, bladder) = (a.desc.robot()?, a.desc.bladder()?);
    let settings = a.settings.settings()?;
    let points = report::grid_size(a.elevations, a.azimuths)?;
    let force = a.force.force;
    let out = (a.out.as_deref())
        .map(|o| OutDir::open(o, &[], "kinematics grid", Policy::Fresh, force))
        .transpose()?;
    // The largest grid (10⁶ points, the limit above) takes about 20 minutes on two cores, so the
    // progress (points, rate, time left) is shown on a terminal.
    let bar = progress_bar(
        points as u64,
        "{bar:40} {pos}/{len} points  {per_sec}  eta {eta}",
    );
    let grid = (a.elevations, a.azimuths);
    let run = report::grid_run(&robot, &bladder, grid, &settings, &|| bar.inc(1));
    bar.finish_and_clear();
    let (r, files) = run?;
    super::args::print_table(a.format.format, &r.table, &r.notes)?;
    if let Some(dir) = out {
        dir.replace_files(files)?;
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
    /// SVG file to write ('-': stdout).
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    force: ForceArgs,
    #[command(flatten)]
    desc: DescriptionArgs,
}

fn draw_cmd(a: DrawArgs) -> Result<ExitStatus> {
    let robot = a.desc.robot()?;
    let bladder = a.desc.bladder()?;
    let svg = report::draw_svg(&robot, &bladder, a.q.as_deref(), a.motion.as_deref())?;
    write_file(&a.out, svg.as_bytes(), a.force.force)?;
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
