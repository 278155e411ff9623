//! Command-line definition (clap derive) and dispatch. Only this layer uses `anyhow`.

mod args;
mod calibrate;
mod dataset;
mod measure;
mod synth;
mod model;
mod reproduce;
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
pub enum Command {
    /// Evaluate the mechanics models (tube moment, quasi-static, virtual work, Table 3.5 fit).
    #[command(subcommand, after_help = EXIT_CODES)]
    Model(model::ModelCommand),
    /// Recompute the dissertation's published figures and compare: paper | computed | status.
    #[command(after_help = EXIT_CODES)]
    Reproduce(reproduce::ReproduceArgs),
    /// Calibrate the camera from a folder of checkerboard photos (OpenCV/ROS files, report, plots).
    #[command(after_help = EXIT_CODES)]
    Calibrate(calibrate::CalibrateArgs),
    /// Undistort an image or a folder of images with a calibration file.
    #[command(after_help = EXIT_CODES)]
    Undistort(undistort::UndistortArgs),
    /// Bench datasets: `dataset check DIR` lists every problem of a dataset folder.
    #[command(subcommand, after_help = EXIT_CODES)]
    Dataset(dataset::DatasetCommand),
    /// Bend angles per joint for every frame of a dataset (angles.csv, summary.csv, run.json).
    #[command(after_help = EXIT_CODES)]
    Measure(measure::MeasureArgs),
    /// Render a synthetic bench dataset with ground truth (truth.csv).
    #[command(after_help = EXIT_CODES)]
    Synth(synth::SynthArgs),
}

/// Outcome of a command that ran to the end.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExitStatus {
    Success,
    /// Some items failed; they were reported.
    Partial,
}

impl From<ExitStatus> for ExitCode {
    fn from(s: ExitStatus) -> ExitCode {
        match s {
            ExitStatus::Success => ExitCode::SUCCESS,
            ExitStatus::Partial => ExitCode::from(3),
        }
    }
}

pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { ExitCode::from(2) } else { ExitCode::SUCCESS };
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
        Command::Model(m) => model::run(m),
        Command::Reproduce(a) => reproduce::run(a),
        Command::Calibrate(a) => calibrate::run(a),
        Command::Undistort(a) => undistort::run(a),
        Command::Dataset(c) => dataset::run(c),
        Command::Measure(a) => measure::run(a),
        Command::Synth(a) => synth::run(a),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn cli_definition_is_valid() {
        Cli::command().debug_assert();
    }
}
