//! `tendon-bench fit-modulus` and `tendon-bench validate`.

use super::args::DimensionArgs;
use super::ExitStatus;
use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::{Path, PathBuf};
use tendon_bench::mechanics::ModuleDimensions;
use tendon_bench::modulus::data::{
    average_cases, bundled_single, bundled_tables, read_multi_noted, read_single, set_module,
    SinglePoint,
};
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

/// Reads the single-module inputs, every point measured with `module`; no inputs: the bundled
/// set, measured with Table 2.2's module whatever the flags say (with a note when they differ).
fn load_single(
    inputs: &[PathBuf],
    length_mm: Option<f64>,
    module: ModuleDimensions,
) -> Result<(Vec<SinglePoint>, Vec<String>, String)> {
    let (mut points, skipped, source) = read_inputs(inputs, length_mm)?;
    if inputs.is_empty() {
        if !module.is_nominal() {
            eprintln!("{}", bundled_note("single-module set"));
        }
    } else {
        set_module(&mut points, module);
    }
    Ok((points, skipped, source))
}

/// Why the module flags do not apply to the bundled data.
fn bundled_note(what: &str) -> String {
    format!(
        "note: the module flags apply to input files only; the bundled {what} was measured with \
         Table 2.2's module and is modelled with it"
    )
}

fn read_inputs(
    inputs: &[PathBuf],
    length_mm: Option<f64>,
) -> Result<(Vec<SinglePoint>, Vec<String>, String)> {
    if inputs.is_empty() {
        return Ok((
            bundled_single()?,
            vec![],
            "bundled datasets/paper/table-4.1-reconstructed.csv (RECONSTRUCTED)".into(),
        ));
    }
    let mut all = Vec::new();
    let mut skipped = Vec::new();
    for p in inputs {
        let (pts, sk) = read_single(p, length_mm)?;
        all.extend(pts);
        skipped.extend(sk);
    }
    let names = inputs
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ");
    Ok((all, skipped, names))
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
    let (points, skipped, source) = load_single(&a.inputs, a.length_mm, module)?;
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
    let (points, mut skipped, source) = load_single(&a.single, a.length_mm, module)?;
    let tables = if a.multi.is_empty() {
        if !module.is_nominal() {
            eprintln!("{}", bundled_note("Tables 4.3–4.5"));
        }
        bundled_tables()?
    } else {
        if !a.multi_length_mm.is_empty() && a.multi_length_mm.len() != a.multi.len() {
            bail!(
                "--multi-length-mm has {} values for {} --multi files: give one per file, in order",
                a.multi_length_mm.len(),
                a.multi.len()
            );
        }
        let mut tables = Vec::new();
        for (i, p) in a.multi.iter().enumerate() {
            // Missing cells (a case whose frames failed) are skipped, each with its line.
            let (t, notes) = read_multi_noted(p, a.multi_length_mm.get(i).copied())?;
            for n in &notes {
                eprintln!("{n}");
            }
            skipped.extend(notes);
            tables.push(t.with_module(module));
        }
        tables
    };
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
