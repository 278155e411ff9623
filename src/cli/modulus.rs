//! `tendon-bench fit-modulus` and `tendon-bench validate`.

use super::args::{print_out, DimensionArgs, ForceArgs, FormatArg, FormatArgs};
use super::ExitStatus;
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use tendon_bench::mechanics::ModuleDimensions;
use tendon_bench::modulus::data::average_cases;
use tendon_bench::modulus::inputs::{
    check_multi_lengths, excluded_lengths, load_multi, load_single, load_validation, open_out,
    SingleInputs,
};
use tendon_bench::modulus::invert::InversionModel;
use tendon_bench::modulus::report as mreport;
use tendon_bench::output::OutDir;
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
    print_out(&rendered.stdout(format == FormatArg::Json, json))?;
    rendered.write_to(out)?;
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
    let out = open_out(&a.out, &inputs, "fit-modulus", a.force.force)?;
    let module = a.module.dimensions()?;
    let SingleInputs {
        points,
        skipped,
        source,
        ..
    } = single(&a.inputs, a.length_mm, module)?;
    let validation = (a.validation.as_deref())
        .map(|p| load_validation(p, a.length_mm, module))
        .transpose()?;
    let spec = InversionModel::with_module(module);
    let report = mreport::fit_modulus(
        &average_cases(&points),
        &excluded_lengths(&a.exclude_length_mm)?,
        validation.as_deref(),
        &spec,
    )?;
    let format = a.format.format;
    let rendered = mreport::render(&report, &source, &skipped, format.into());
    finish(&out, format, &rendered, "fit-modulus.json")?;
    let partial = !(report.unexplained.is_empty() && skipped.is_empty());
    Ok(ExitStatus::partial_if(partial))
}

pub fn validate(a: ValidateArgs) -> Result<ExitStatus> {
    vreport::check_bootstrap(a.bootstrap)?;
    let mut inputs = a.single.clone();
    inputs.extend(a.multi.iter().cloned());
    let out = open_out(&a.out, &inputs, "validate", a.force.force)?;
    let module = a.module.dimensions()?;
    let SingleInputs {
        points,
        mut skipped,
        source,
        ..
    } = single(&a.single, a.length_mm, module)?;
    check_multi_lengths(&a.multi, &a.multi_length_mm)?;
    let (tables, notes) = load_multi(&a.multi, &a.multi_length_mm, module)?;
    for n in &notes {
        eprintln!("{n}");
    }
    if !a.multi.is_empty() {
        skipped.extend(notes);
    }
    let spec = InversionModel::with_module(module);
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
    let partial = !(report.failures.is_empty() && skipped.is_empty());
    Ok(ExitStatus::partial_if(partial))
}
