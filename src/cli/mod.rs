//! Command-line definition (clap derive) and dispatch. Only this layer uses `anyhow`.

mod args;
mod calibrate;
mod capture;
mod dataset;
mod design_opt;
mod kinematics;
mod measure;
mod model;
mod modulus;
mod pose_error;
mod print_model;
mod reproduce;
mod run;
mod shell;
mod synth;
mod undistort;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

const EXIT_CODES: &str = "\
Exit codes:
  0  success
  1  error: invalid input or parameters, unreadable files, nothing was computed
  2  command-line usage error
  3  partial: the run finished but some items failed (unreachable tension, non-converged
     solve, failed frame); each failure is reported in the output and on stderr";

/// Characterise tendon-driven continuum robot modules on a test bench.
#[derive(Debug, Parser)]
#[command(name = "tendon-bench", version, about, after_help = EXIT_CODES)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
#[allow(clippy::large_enum_variant)]
pub enum Command {
    /// The main job: a bench session end to end (calibrate → measure → fit-modulus → validate
    /// → reproduce) with report.html; no --session: the bundled default session.
    Run(run::RunArgs),
    /// Evaluate the mechanics models (tube moment, quasi-static, virtual work, Table 3.5 fit).
    #[command(subcommand)]
    Model(model::ModelCommand),
    /// Identify the tube's equivalent shear modulus μ(L, θ) (Eq 4.5) from single-module data.
    #[command(name = "fit-modulus")]
    FitModulus(modulus::FitModulusArgs),
    /// Compare the models with single-module and multi-joint data; identify their parameters.
    Validate(modulus::ValidateArgs),
    /// Recompute the dissertation's published figures and compare: paper | computed | status.
    Reproduce(reproduce::ReproduceArgs),
    /// Print-process model of the vertebrae (Eqs 2.7–2.11): predict, fit, check, simulate.
    #[command(subcommand, name = "print-model")]
    PrintModel(print_model::PrintModelCommand),
    /// Manipulator kinematics (Sections 3.1-3.2): fk, ik, jacobian, grid, draw.
    #[command(subcommand)]
    Kinematics(kinematics::KinematicsCommand),
    /// Pose error from manufacturing and joint tolerances (Eqs 3.2-3.5); no arguments: Table 3.2.
    PoseError(pose_error::PoseErrorArgs),
    /// Geometric design optimisation of a module (Eqs 2.1-2.6), compared with Table 2.8.
    DesignOpt(design_opt::DesignOptArgs),
    /// Calibrate the camera from a folder of checkerboard photos (OpenCV/ROS files, report, plots).
    Calibrate(calibrate::CalibrateArgs),
    /// Undistort an image or a folder of images with a calibration file.
    Undistort(undistort::UndistortArgs),
    /// Bench datasets: `dataset check DIR` lists every problem of a dataset folder.
    #[command(subcommand)]
    Dataset(dataset::DatasetCommand),
    /// Bend angles per joint for every frame of a dataset (angles.csv, summary.csv, run.json).
    Measure(measure::MeasureArgs),
    /// Render a synthetic bench dataset with ground truth (truth.csv).
    Synth(synth::SynthArgs),
    /// Write a session skeleton to edit (session.toml, a dataset with a commented rig.toml and
    /// an empty manifest.csv, calibration/, README.txt). Never overwrites.
    Init(capture::InitArgs),
    /// Grab frames into a dataset from a camera, a video or an image sequence, with tensions
    /// typed, planned or from a load-cell log; every frame is measured at once.
    Capture(capture::CaptureArgs),
    /// Print a shell-completion script (bash, zsh, fish, elvish, powershell).
    Completions(shell::CompletionsArgs),
    /// Write man pages for tendon-bench and every subcommand.
    Man(shell::ManArgs),
}

/// Outcome of a command that ran to the end.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExitStatus {
    Success,
    /// Some items failed; they were reported.
    Partial,
}

impl ExitStatus {
    /// Partial when some item failed (`partial`), else success.
    pub fn partial_if(partial: bool) -> ExitStatus {
        if partial {
            ExitStatus::Partial
        } else {
            ExitStatus::Success
        }
    }
}

impl From<ExitStatus> for ExitCode {
    fn from(s: ExitStatus) -> ExitCode {
        match s {
            ExitStatus::Success => ExitCode::SUCCESS,
            ExitStatus::Partial => ExitCode::from(3),
        }
    }
}

/// The command-line definition; every command's --help ends with the exit codes.
pub fn command() -> clap::Command {
    use clap::CommandFactory;
    Cli::command().mut_subcommands(|s| s.after_help(EXIT_CODES))
}

pub fn main() -> ExitCode {
    use clap::FromArgMatches;
    let mut cmd = command();
    if std::env::args().any(|a| a == "--version" || a == "-V") {
        // Printed once before exiting: leaking the string gives clap the 'static it wants.
        let v: &'static str = Box::leak(shell::long_version().into_boxed_str());
        cmd = cmd.version(v).long_version(v);
    }
    let cli = match cmd
        .try_get_matches()
        .and_then(|m| Cli::from_arg_matches(&m))
    {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    match run(cli) {
        Ok(s) => s.into(),
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<ExitStatus> {
    match cli.command {
        Command::Run(a) => run::run(a),
        Command::Model(m) => model::run(m),
        Command::Reproduce(a) => reproduce::run(a),
        Command::FitModulus(a) => modulus::fit_modulus(a),
        Command::Validate(a) => modulus::validate(a),
        Command::PrintModel(c) => print_model::run(c),
        Command::Kinematics(k) => kinematics::run(k),
        Command::PoseError(a) => pose_error::run(a),
        Command::DesignOpt(a) => design_opt::run(a),
        Command::Calibrate(a) => calibrate::run(a),
        Command::Undistort(a) => undistort::run(a),
        Command::Dataset(c) => dataset::run(c),
        Command::Measure(a) => measure::run(a),
        Command::Synth(a) => synth::run(a),
        Command::Init(a) => capture::run_init(a),
        Command::Capture(a) => capture::run_capture(a),
        Command::Completions(a) => shell::completions(a),
        Command::Man(a) => shell::man(a),
    }
}
