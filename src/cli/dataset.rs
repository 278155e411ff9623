//! `tendon-bench dataset check DIR`: validate a bench dataset and list every problem.

use super::ExitStatus;
use anyhow::Result;
use clap::{Args, Subcommand};
use std::path::PathBuf;
use tendon_bench::dataset::{check, verdict};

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
    /// with the calibration's (without it, the size in each frame's header is compared).
    #[arg(long)]
    pub decode: bool,
}

pub fn run(c: DatasetCommand) -> Result<ExitStatus> {
    match c {
        DatasetCommand::Check(a) => {
            let (ds, mut problems) = check(&a.dir, tendon_bench::camera::read_camera);
            match (a.decode, &ds) {
                (true, Some(d)) => problems.extend(tendon_bench::measure::decode_check(d)),
                // The sizes in the frames' headers: cheap, and a wrong camera shows at once.
                (false, Some(d)) => problems.extend(tendon_bench::measure::header_check(d)),
                _ => {}
            }
            for p in &problems {
                println!("{p}");
            }
            let (line, partial) =
                verdict(&a.dir, ds.as_ref(), &problems).map_err(anyhow::Error::msg)?;
            eprintln!("{line}");
            Ok(ExitStatus::partial_if(partial))
        }
    }
}
