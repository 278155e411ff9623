//! `tendon-bench fit-modulus` and `tendon-bench validate`.

use super::args::{is_stdio, print_out, DimensionArgs, ForceArgs, FormatArg, FormatArgs};
use super::ExitStatus;
use anyhow::{bail, Result};
use clap::Args;
use std::path::{Path, PathBuf};
use tendon_bench::mechanics::ModuleDimensions;
use tendon_bench::modulus::data::{average_cases, read_single, set_module};
use tendon_bench::modulus::inputs::{excluded_lengths, load_multi, load_single, SingleInputs};
use tendon_bench::modulus::invert::ModuleSpec;
use tendon_bench::modulus::report as mreport;
use tendon_bench::output::{OutDir, Policy};
use tendon_bench::validation::report as vreport;

#[derive(Debug, Args)]
pub struct FitModulusArgs {
    /// Single-module CSV files (`length_mm,tension_n,case,bend_deg`, or `measure`'s angles.csv;
    /// '-': stdin). None: the bundled reconstructed Table 4.1 (datasets/paper/).
    inputs: Vec<PathBuf>,
    /// Joint length (mm) for inputs without a length_mm column.
    #[arg(value_parser = super::args::finite_f64, long, allow_negative_numbers = true)]
    length_mm: Option<f64>,
    /// Joint lengths (mm) left out of the surface fit (the dissertation leaves out 12 mm);
    /// `--exclude-length-mm none` keeps every length.
    #[arg(long, value_delimiter = ',', default_value = "12")]
    exclude_length_mm: Vec<String>,
    /// Held-out single-module points for SSE_val / RMSE_val (otherwise leave-one-out only).
    #[arg(long)]
    validation: Option<PathBuf>,
    /// The module the inputs were measured with (l₁ = l₂ = L/2; defaults: Table 2.2).
    #[command(flatten)]
    module: DimensionArgs,
    /// Output folder (written atomically; never an input folder).
    #[arg(long, alias = "out-dir", default_value = "out/fit-modulus")]
    out: PathBuf,
    #[command(flatten)]
    force: ForceArgs,
    /// The summary printed on the terminal (json: the report, as fit-modulus.json).
    #[command(flatten)]
    format: FormatArgs,
}

#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// Single-module CSV files (as for fit-modulus). None: the bundled reconstructed Table 4.1.
    #[arg(long = "single")]
    single: Vec<PathBuf>,
    /// Joint length (mm) for single-module inputs without a length_mm column.
    #[arg(value_parser = super::args::finite_f64, long, allow_negative_numbers = true)]
    length_mm: Option<f64>,
    /// Joint lengths (mm) left out of the surface fit.
    #[arg(long, value_delimiter = ',', default_value = "12")]
    exclude_length_mm: Vec<String>,
    /// Multi-joint tables in the Tables 4.3–4.5 layout (or `measure`'s summary.csv). None: the
    /// bundled Tables 4.3, 4.4, 4.5.
    #[arg(long = "multi")]
    multi: Vec<PathBuf>,
    /// Joint length (mm) of each --multi file without a length_mm column, in the same order.
    #[arg(value_parser = super::args::finite_f64, long = "multi-length-mm", allow_negative_numbers = true)]
    multi_length_mm: Vec<f64>,
    /// The module every input was measured with (l₁ = l₂ = L/2; defaults: Table 2.2).
    #[command(flatten)]
    module: DimensionArgs,
    /// Residual-bootstrap refits for the best-supported variant's intervals (whole-row residual
    /// vectors resampled within each table; covers model misfit and case scatter). 0: none;
    /// at most 100000.
    #[arg(long, default_value_t = 1000)]
    bootstrap: usize,
    /// Seed of the bootstrap.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output folder (written atomically; never an input folder).
    #[arg(long, alias = "out-dir", default_value = "out/validate")]
    out: PathBuf,
    #[command(flatten)]
    force: ForceArgs,
    /// The summary printed on the terminal (json: the report, as validate.json).
    #[command(flatten)]
    format: FormatArgs,
}

/// Opens the output folder: never the folder of an input, earlier results replaced only with
/// `--force`.
fn open_out(out: &Path, inputs: &[PathBuf], owner: &str, force: ForceArgs) -> Result<OutDir> {
    let inputs: Vec<&Path> = inputs
        .iter()
        .map(|p| p.as_path())
        .filter(|p| !is_stdio(Some(p)))
        .collect();
    let o = std::fs::canonicalize(out).unwrap_or_else(|_| out.to_path_buf());
    for i in &inputs {
        if let Some(dir) = i.parent().and_then(|d| {
            std::fs::canonicalize(if d.as_os_str().is_empty() {
                Path::new(".")
            } else {
                d
            })
            .ok()
        }) {
            if o == dir {
                bail!("--out {} is the folder of input {}: tendon-bench never writes into an input folder", out.display(), i.display());
            }
        }
    }
    Ok(OutDir::open(
        out,
        &inputs,
        owner,
        Policy::Fresh,
        force.force,
    )?)
}

/// The single-module inputs, with their notes printed.
fn single(
    inputs: &[PathBuf],
    length_mm: Option<f64>,
    module: ModuleDimensions,
) -> Result<SingleInputs> {
    let s = load_single(inputs, length_mm, module)?;
    for n in &s.notes {
        eprintln!("{n}");
    }
    Ok(s)
}

/// Prints the summary (json: the report's JSON file) and writes every file.
fn finish(out: &OutDir, format: FormatArg, rendered: &mreport::Rendered, json: &str) -> Result<()> {
    match rendered.files.iter().find(|(n, _)| n == json) {
        Some((_, bytes)) if format == FormatArg::Json => {
            print_out(&String::from_utf8_lossy(bytes))?
        }
        _ => print_out(&rendered.terminal)?,
    }
    if out.force() {
        out.clear();
    }
    for (name, bytes) in &rendered.files {
        out.write(name, bytes)?;
    }
    eprintln!(
        "wrote {} files to {}",
        rendered.files.len(),
        out.shown().display()
    );
    Ok(())
}

pub fn fit_modulus(a: FitModulusArgs) -> Result<ExitStatus> {
    let mut inputs = a.inputs.clone();
    inputs.extend(a.validation.clone());
    let out = open_out(&a.out, &inputs, "fit-modulus", a.force)?;
    let module = a.module.dimensions()?;
    let SingleInputs {
        points,
        skipped,
        source,
        ..
    } = single(&a.inputs, a.length_mm, module)?;
    let validation = match &a.validation {
        Some(p) => {
            let mut v = read_single(p, a.length_mm)?.0;
            set_module(&mut v, module);
            Some(average_cases(&v))
        }
        None => None,
    };
    let spec = ModuleSpec::with_module(module);
    let report = mreport::fit_modulus(
        &average_cases(&points),
        &excluded_lengths(&a.exclude_length_mm)?,
        validation.as_deref(),
        &spec,
    )?;
    let format = a.format.format;
    let rendered = mreport::render(&report, &source, &skipped, format.into());
    finish(&out, format, &rendered, "fit-modulus.json")?;
    Ok(if report.unexplained.is_empty() && skipped.is_empty() {
        ExitStatus::Success
    } else {
        ExitStatus::Partial
    })
}

/// Most residual-bootstrap refits `validate --bootstrap` runs (each a full LM fit; 1000, the
/// default, takes seconds).
pub const MAX_BOOTSTRAP: usize = 100_000;

pub fn validate(a: ValidateArgs) -> Result<ExitStatus> {
    super::args::count_at_most(
        "--bootstrap",
        a.bootstrap,
        MAX_BOOTSTRAP,
        "refits; each is a full Levenberg–Marquardt fit",
    )?;
    let mut inputs = a.single.clone();
    inputs.extend(a.multi.iter().cloned());
    let out = open_out(&a.out, &inputs, "validate", a.force)?;
    let module = a.module.dimensions()?;
    let SingleInputs {
        points,
        mut skipped,
        source,
        ..
    } = single(&a.single, a.length_mm, module)?;
    if !a.multi.is_empty()
        && !a.multi_length_mm.is_empty()
        && a.multi_length_mm.len() != a.multi.len()
    {
        bail!(
            "--multi-length-mm has {} values for {} --multi files: give one per file, in order",
            a.multi_length_mm.len(),
            a.multi.len()
        );
    }
    let (tables, notes) = load_multi(&a.multi, &a.multi_length_mm, module)?;
    for n in &notes {
        eprintln!("{n}");
    }
    if !a.multi.is_empty() {
        skipped.extend(notes);
    }
    let spec = ModuleSpec::with_module(module);
    let report = vreport::validate(
        &average_cases(&points),
        &excluded_lengths(&a.exclude_length_mm)?,
        &tables,
        &spec,
        a.bootstrap,
        a.seed,
    )?;
    let format = a.format.format;
    let rendered = vreport::render(&report, &source, format.into());
    finish(&out, format, &rendered, "validate.json")?;
    Ok(if report.failures.is_empty() && skipped.is_empty() {
        ExitStatus::Success
    } else {
        ExitStatus::Partial
    })
}
