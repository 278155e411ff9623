//! `tendon-bench dataset check DIR`: validate a bench dataset and list every problem.

use super::ExitStatus;
use anyhow::{bail, Result};
use clap::{Args, Subcommand};
use std::path::PathBuf;
use tendon_bench::dataset::{check, Severity};

#[derive(Debug, Subcommand)]
pub enum DatasetCommand {
    /// Validate DIR (rig.toml, manifest.csv, calibration, frames on disk) and list every problem.
    Check(CheckArgs),
}

#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The dataset folder.
    pub dir: PathBuf,
    /// Also decode every frame (a truncated or corrupt file fails here) and compare its size
    /// with the calibration's.
    #[arg(long)]
    pub decode: bool,
}

pub fn run(c: DatasetCommand) -> Result<ExitStatus> {
    match c {
        DatasetCommand::Check(a) => {
            let (ds, mut problems) = check(&a.dir, super::measure::read_calibration);
            if let (true, Some(d)) = (a.decode, &ds) {
                problems.extend(tendon_bench::measure::decode_check(d));
            }
            for p in &problems {
                println!("{p}");
            }
            let fatal = problems
                .iter()
                .filter(|p| p.severity == Severity::Fatal)
                .count();
            let item = problems.len() - fatal;
            match ds {
                Some(d) => {
                    eprintln!(
                        "{}: {} frames, {} joint(s), {} problem(s)",
                        a.dir.display(),
                        d.frames.len(),
                        d.rig.joints.len(),
                        problems.len()
                    );
                    Ok(if item > 0 { ExitStatus::Partial } else { ExitStatus::Success })
                }
                None => bail!("{}: cannot be measured ({fatal} fatal and {item} other problem(s) listed above)", a.dir.display()),
            }
        }
    }
}
