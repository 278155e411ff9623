//! `tendon-bench reproduce`: the dissertation's figures, recomputed.

use super::ExitStatus;
use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;
use tendon_bench::output::{write_atomic, Format};
use tendon_bench::reproduce::{all_rows, summary, table};

#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// Format printed on the terminal.
    #[arg(long, value_enum, default_value = "text")]
    format: super::args::FormatArg,
    /// Folder for reproduce.csv and reproduce.md (written atomically).
    #[arg(long)]
    out: Option<PathBuf>,
}

pub fn run(a: ReproduceArgs) -> Result<ExitStatus> {
    let rows = all_rows().context("recomputing the dissertation's figures")?;
    let t = table(&rows);
    print!("{}", t.render(a.format.into()));
    eprintln!("{}", summary(&rows));
    if let Some(dir) = a.out {
        write_atomic(&dir.join("reproduce.csv"), t.render(Format::Csv).as_bytes())?;
        write_atomic(
            &dir.join("reproduce.md"),
            t.render(Format::Markdown).as_bytes(),
        )?;
        eprintln!("wrote {}/reproduce.csv and reproduce.md", dir.display());
    }
    Ok(ExitStatus::Success)
}
