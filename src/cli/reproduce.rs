//! `tendon-bench reproduce`: the dissertation's figures, recomputed.

use super::args::{print_table, ForceArgs, FormatArgs};
use super::ExitStatus;
use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;
use tendon_bench::output::{Format, OutDir, Policy};
use tendon_bench::reproduce::{all_rows, summary, table};

#[derive(Debug, Args)]
pub struct ReproduceArgs {
    #[command(flatten)]
    format: FormatArgs,
    /// Folder for reproduce.csv and reproduce.md (written atomically).
    #[arg(long, alias = "out-dir")]
    out: Option<PathBuf>,
    #[command(flatten)]
    force: ForceArgs,
}

pub fn run(a: ReproduceArgs) -> Result<ExitStatus> {
    let out = a
        .out
        .as_deref()
        .map(|d| OutDir::open(d, &[], "reproduce", Policy::Fresh, a.force.force))
        .transpose()?;
    let rows = all_rows().context("recomputing the dissertation's figures")?;
    let t = table(&rows);
    print_table(a.format.format, &t, &[])?;
    eprintln!("{}", summary(&rows));
    if let Some(dir) = out {
        dir.write("reproduce.csv", t.render(Format::Csv).as_bytes())?;
        dir.write("reproduce.md", t.render(Format::Markdown).as_bytes())?;
        eprintln!(
            "wrote {}/reproduce.csv and reproduce.md",
            dir.shown().display()
        );
    }
    Ok(ExitStatus::Success)
}
