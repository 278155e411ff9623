//! `tendon-bench fit-modulus` and `tendon-bench validate`.

use super::args::DimensionArgs;
use super::ExitStatus;
use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::{Path, PathBuf};
use tendon_bench::mechanics::ModuleDimensions;
use tendon_bench::modulus::data::{average_cases, read_single, set_module};
use tendon_bench::modulus::inputs::{load_multi, load_single, SingleInputs};
use tendon_bench::modulus::invert::ModuleSpec;
use tendon_bench::modulus::report as mreport;
use tendon_bench::output::write_atomic;
use tendon_bench::validation::report as vreport;

#[derive(Debug, Args)]
pub struct FitModulusArgs {
    /// Single-module CSV files (`length_mm,tension_n,case,bend_deg`, or `measure`'s angles.csv).
    /// None: the bundled reconstructed Table 4.1 (datasets/paper/).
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
    #[arg(long, default_value = "out/fit-modulus")]
    out: PathBuf,
    /// Format of the summary printed on the terminal.
    #[arg(long, value_enum, default_value = "text")]
    format: super::args::FormatArg,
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
    /// Output folder.
    #[arg(long, default_value = "out/validate")]
    out: PathBuf,
    /// Format of the summary printed on the terminal.
    #[arg(long, value_enum, default_value = "text")]
    format: super::args::FormatArg,
}

fn excluded(spec: &[String]) -> Result<Vec<f64>> {
    if spec.len() == 1 && spec[0].eq_ignore_ascii_case("none") {
        return Ok(vec![]);
    }
    spec.iter()
        .map(|s| {
            let v: f64 = s
                .trim()
                .parse()
                .with_context(|| format!("--exclude-length-mm: '{s}' is not a number"))?;
            if !(v.is_finite() && v > 0.0) {
                bail!("invalid parameter exclude_length_mm = {v}: must be finite and > 0");
            }
            Ok(v)
        })
        .collect()
}

/// Refuses to write into a folder that holds one of the inputs.
fn check_out(out: &Path, inputs: &[PathBuf]) -> Result<()> {
    let o = std::fs::canonicalize(out).unwrap_or_else(|_| out.to_path_buf());
    for i in inputs {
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
    Ok(())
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

fn write_files(out: &Path, files: &[(String, Vec<u8>)]) -> Result<()> {
    for (name, bytes) in files {
        write_atomic(&out.join(name), bytes)?;
    }
    Ok(())
}

pub fn fit_modulus(a: FitModulusArgs) -> Result<ExitStatus> {
    let mut inputs = a.inputs.clone();
    inputs.extend(a.validation.clone());
    check_out(&a.out, &inputs)?;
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
        &excluded(&a.exclude_length_mm)?,
        validation.as_deref(),
        &spec,
    )?;
    let rendered = mreport::render(&report, &source, &skipped, a.format.into());
    print!("{}", rendered.terminal);
    write_files(&a.out, &rendered.files)?;
    eprintln!(
        "wrote {} files to {}",
        rendered.files.len(),
        a.out.display()
    );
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
    check_out(&a.out, &inputs)?;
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
        &excluded(&a.exclude_length_mm)?,
        &tables,
        &spec,
        a.bootstrap,
        a.seed,
    )?;
    let rendered = vreport::render(&report, &source, a.format.into());
    print!("{}", rendered.terminal);
    write_files(&a.out, &rendered.files)?;
    eprintln!(
        "wrote {} files to {}",
        rendered.files.len(),
        a.out.display()
    );
    Ok(if report.failures.is_empty() && skipped.is_empty() {
        ExitStatus::Success
    } else {
        ExitStatus::Partial
    })
}
