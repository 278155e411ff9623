//! `tendon-bench print-model predict|fit|check|simulate`: the print-process model of §2.7.

use super::args::{FormatArg, OutputArgs};
use super::ExitStatus;
use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand, ValueEnum};
use std::path::PathBuf;
use tendon_bench::output::{write_atomic, Format, OutDir, Policy, Table};
use tendon_bench::printing::report::{self, PredictOptions};
use tendon_bench::printing::{
    fit_all, read_measurements, resolve, simulate, CoefficientSet, InconsistencyPolicy,
    NominalLinks, Override, ReadOptions, ResolvedModel, ResponseFit, SimulationOptions,
};

/// Largest printed-part dimension accepted (mm): the printer's build volume is far below.
const MAX_PART_MM: f64 = 1000.0;
/// Most simulated parts per level combination (72 combinations: 72 000 parts at most).
const MAX_DUPLICATES: usize = 1000;

#[derive(Debug, Subcommand)]
pub enum PrintModelCommand {
    /// Predict the vertebra diameter and the four quality scores for given printer settings
    /// (Eqs 2.7–2.11); --all ranks every level combination.
    Predict(PredictArgs),
    /// Fit the general linear model (sum-to-zero effect coding, QR) to a measurement CSV and
    /// print the ANOVA per response (sequential and adjusted SS, F, p, R²) and the coefficients.
    Fit(FitArgs),
    /// Check a coefficient set: effects summing to zero, signs reconstructed from the text, and
    /// (bundled set) the ANOVA the coefficients imply against Table 2.9.
    Check(CheckArgs),
    /// Draw a synthetic measurement CSV from the model (the dissertation's design, 36 parts per
    /// printer × resin batch) with Gaussian noise.
    Simulate(SimulateArgs),
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum PolicyArg {
    /// Leave such a factor out of that equation (predictions averaged over its levels)
    OmitFactor,
    /// Use the coefficients as printed
    AsPrinted,
    /// Refuse
    Fail,
}

/// Which coefficients to use.
#[derive(Debug, Args)]
pub struct ModelSource {
    /// Coefficient file (`fit --out` writes one as model.csv); default: the bundled Eqs 2.7–2.11.
    #[arg(long)]
    coefficients: Option<PathBuf>,
    /// Replace one coefficient, e.g. `2.9:orientation_deg:90=0.1667` (repeatable).
    #[arg(
        long = "override",
        value_name = "EQ:FACTOR:LEVEL=VALUE",
        allow_hyphen_values = true
    )]
    overrides: Vec<String>,
    /// What to do with a factor whose effects do not sum to zero (Eqs 2.9, 2.10 orientation).
    #[arg(long, value_enum, default_value = "omit-factor")]
    inconsistent: PolicyArg,
}

impl ModelSource {
    fn set(&self) -> Result<CoefficientSet> {
        let mut set = match &self.coefficients {
            None => CoefficientSet::published(),
            Some(p) => {
                let text = std::fs::read_to_string(p)
                    .with_context(|| format!("cannot read {}", p.display()))?;
                CoefficientSet::parse(&p.display().to_string(), &text)?
            }
        };
        for o in &self.overrides {
            let o: Override = o.parse()?;
            set.apply_override(&o)?;
        }
        Ok(set)
    }

    fn resolved(&self) -> Result<ResolvedModel> {
        let policy = match self.inconsistent {
            PolicyArg::OmitFactor => InconsistencyPolicy::OmitFactor,
            PolicyArg::AsPrinted => InconsistencyPolicy::AsPrinted,
            PolicyArg::Fail => InconsistencyPolicy::Fail,
        };
        let m = resolve(self.set()?, policy)?;
        for n in m.notes() {
            eprintln!("warning: {n}");
        }
        Ok(m)
    }
}

#[derive(Debug, Args)]
pub struct PredictArgs {
    /// Printer(s): anycubic, formlabs, peopoly (comma list).
    #[arg(long, value_delimiter = ',')]
    printer: Vec<String>,
    /// Resin colour(s): clear, grey.
    #[arg(long, value_delimiter = ',')]
    resin: Vec<String>,
    /// Print orientation(s) in degrees: 45, 90.
    #[arg(long, value_delimiter = ',')]
    orientation_deg: Vec<String>,
    /// Layer height(s) in mm: 0.025, 0.050.
    #[arg(long, value_delimiter = ',')]
    layer_height_mm: Vec<String>,
    /// Tendon-channel diameter(s) in mm: 0.6, 0.7, 0.8.
    #[arg(long, value_delimiter = ',')]
    channel_dia_mm: Vec<String>,
    /// Every level combination of the factors not given, ranked.
    #[arg(long)]
    all: bool,
    /// Response to rank by (column name or equation number): the diameter by closeness to the
    /// design value, scores by highest.
    #[arg(long, default_value = "diameter_mm")]
    rank_by: String,
    /// As-designed vertebra diameter (§2.7.3: 3 mm), for the diameter error and deviations.
    #[arg(value_parser = super::args::finite_f64, long, default_value_t = 3.0)]
    design_diameter_mm: f64,
    /// Add the link-length deviations Δν = (ΔL_v, Δl_J1, Δl_J2) the predicted diameter implies
    /// (isotropic shrinkage), the inputs of the pose-error analysis (Eqs 3.2–3.5, Table 3.2).
    #[arg(long)]
    deviations: bool,
    /// Nominal vertebra length L_v for --deviations (mm; Table 2.2).
    #[arg(value_parser = super::args::finite_f64, long, default_value_t = 5.0)]
    vertebra_length_mm: f64,
    /// Nominal top link length l_J1 for --deviations (mm; L/2 of the 3 mm joint).
    #[arg(value_parser = super::args::finite_f64, long, default_value_t = 1.5)]
    lj1_mm: f64,
    /// Nominal base link length l_J2 for --deviations (mm; L/2 of the 3 mm joint).
    #[arg(value_parser = super::args::finite_f64, long, default_value_t = 1.5)]
    lj2_mm: f64,
    #[command(flatten)]
    model: ModelSource,
    #[command(flatten)]
    output: OutputArgs,
}

#[derive(Debug, Args)]
pub struct FitArgs {
    /// Measurement CSV: one part a row; factor columns printer, resin, orientation_deg,
    /// layer_height_mm, channel_dia_mm; response columns diameter_mm, channel_a_score, ….
    measurements: PathBuf,
    /// Factor columns to fit, in model order (default: all five of §2.7.1).
    #[arg(long, value_delimiter = ',')]
    factors: Vec<String>,
    /// Response columns (default: every standard response column present).
    #[arg(long, value_delimiter = ',')]
    response: Vec<String>,
    /// Take each factor's levels from the data (e.g. another printer) instead of §2.7.1's.
    #[arg(long)]
    any_levels: bool,
    /// Stdout format: text and markdown show every table; csv prints the ANOVA table only.
    #[arg(long, value_enum, default_value = "text")]
    format: FormatArg,
    /// Decimals of coefficients and sums of squares.
    #[arg(long, default_value_t = 4)]
    decimals: usize,
    /// Write anova.csv, coefficients.csv, summary.csv, equations.txt, model.csv (for
    /// `predict --coefficients`) and fit.json into this folder (atomically; never into the
    /// input's folder). Earlier results there are replaced only with `--force`.
    #[arg(long = "out", alias = "out-dir")]
    out: Option<PathBuf>,
    /// Replace the results of an earlier fit in the `--out` folder.
    #[arg(long)]
    force: bool,
}

#[derive(Debug, Args)]
pub struct CheckArgs {
    #[command(flatten)]
    model: ModelSource,
    #[arg(long, value_enum, default_value = "text")]
    format: FormatArg,
}

#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Parts per level combination (3 → 36 parts per printer × resin batch, as in §2.7.1).
    #[arg(long, default_value_t = 3)]
    duplicates: usize,
    /// Noise σ: `implied` (from Table 2.9's R², per response) or one value / one per equation.
    #[arg(long, default_value = "implied")]
    noise_sd: String,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Probability that a part is lost (unbalanced design).
    #[arg(value_parser = super::args::finite_f64, long, default_value_t = 0.0)]
    drop_fraction: f64,
    /// Probability that a single measurement is missing (empty cell).
    #[arg(value_parser = super::args::finite_f64, long, default_value_t = 0.0)]
    missing_fraction: f64,
    /// Decimals written.
    #[arg(long, default_value_t = 6)]
    decimals: usize,
    /// Write the CSV here (atomically) instead of stdout.
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    model: ModelSource,
}

/// Writes to stdout; a closed pipe (`| head`) ends the output quietly instead of panicking.
fn out(text: &str) -> Result<()> {
    use std::io::Write;
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        r => Ok(r?),
    }
}

fn emit(output: &OutputArgs, table: &Table) -> Result<()> {
    out(&table.render(output.format.into()))?;
    if let Some(p) = &output.out {
        write_atomic(p, table.render(Format::Csv).as_bytes())?;
        eprintln!("wrote {}", p.display());
    }
    Ok(())
}

pub fn run(cmd: PrintModelCommand) -> Result<ExitStatus> {
    match cmd {
        PrintModelCommand::Predict(a) => predict(a),
        PrintModelCommand::Fit(a) => fit(a),
        PrintModelCommand::Check(a) => check_cmd(a),
        PrintModelCommand::Simulate(a) => simulate_cmd(a),
    }
}

fn predict(a: PredictArgs) -> Result<ExitStatus> {
    let model = a.model.resolved()?;
    let set = &model.set;
    let given: Vec<(String, Vec<String>)> = [
        ("printer", &a.printer),
        ("resin", &a.resin),
        ("orientation_deg", &a.orientation_deg),
        ("layer_height_mm", &a.layer_height_mm),
        ("channel_dia_mm", &a.channel_dia_mm),
    ]
    .into_iter()
    .filter(|(_, v)| !v.is_empty())
    .map(|(n, v)| (n.to_string(), v.clone()))
    .collect();
    if !a.all {
        let missing: Vec<String> = set
            .factors
            .iter()
            .filter(|f| !given.iter().any(|(n, _)| *n == f.name))
            .map(|f| format!("--{} ({})", f.name.replace('_', "-"), f.level_list()))
            .collect();
        if !missing.is_empty() {
            bail!(
                "missing factor level(s): {}; give every factor or pass --all",
                missing.join(", ")
            );
        }
    }
    let choices = model.level_choices(&given)?;
    let rank_eq = set
        .equation_index(&a.rank_by)
        .with_context(|| format!("--rank-by '{}': no such response or equation", a.rank_by))?;
    let dims = [
        ("--design-diameter-mm", a.design_diameter_mm),
        ("--vertebra-length-mm", a.vertebra_length_mm),
        ("--lj1-mm", a.lj1_mm),
        ("--lj2-mm", a.lj2_mm),
    ];
    for (flag, v) in dims {
        if v <= 0.0 {
            bail!("invalid {flag} = {v}: must be > 0 mm");
        }
        super::args::in_range(flag, v, 0.0, MAX_PART_MM, "mm (a printed vertebra part)")?;
    }
    if a.deviations && set.equation_index("diameter_mm").is_none() {
        bail!(
            "--deviations needs an equation for diameter_mm (Eq 2.7) in {}",
            set.source
        );
    }
    let opts = PredictOptions {
        rank_eq,
        design_diameter_mm: a.design_diameter_mm,
        deviations: a.deviations.then_some(NominalLinks {
            design_diameter_mm: a.design_diameter_mm,
            vertebra_length_mm: a.vertebra_length_mm,
            l_j1_mm: a.lj1_mm,
            l_j2_mm: a.lj2_mm,
        }),
    };
    emit(&a.output, &report::predictions(&model, &choices, &opts)?)?;
    Ok(ExitStatus::Success)
}

fn fit(a: FitArgs) -> Result<ExitStatus> {
    let opts = ReadOptions {
        factors: (!a.factors.is_empty()).then(|| a.factors.clone()),
        responses: (!a.response.is_empty()).then(|| a.response.clone()),
        any_levels: a.any_levels,
    };
    let ds = read_measurements(&a.measurements, &opts)?;
    if !ds.ignored_columns.is_empty() {
        eprintln!(
            "note: ignored columns (neither factor nor response): {}",
            ds.ignored_columns.join(", ")
        );
    }
    let (fits, failures): (Vec<_>, Vec<_>) = fit_all(&ds).into_iter().partition(|r| r.is_ok());
    let fits: Vec<ResponseFit> = fits.into_iter().filter_map(|r| r.ok()).collect();
    let failures: Vec<_> = failures.into_iter().filter_map(|r| r.err()).collect();
    if fits.is_empty() {
        let first = failures.first().map(|e| e.to_string()).unwrap_or_default();
        bail!("{first}");
    }
    for e in &failures {
        eprintln!("error: {e}");
    }
    let names: Vec<String> = ds.factors.iter().map(|f| f.name.clone()).collect();
    let d = super::args::count_at_most("--decimals", a.decimals, 17, "an f64 holds 17 digits")?;
    let rep = report::fit_report(&fits, &names, d);
    for n in &rep.notes {
        eprintln!("note: {n}");
    }
    out(&rep.render(&ds, &names, a.format.into()))?;
    if let Some(out) = &a.out {
        let inputs = [a.measurements.as_path()];
        let dir = OutDir::open(out, &inputs, "print-model fit", Policy::Fresh, a.force)?;
        if a.force {
            dir.clear();
        }
        for (name, body) in rep.files(&ds, &fits, &failures)? {
            dir.write(name, body.as_bytes())?;
        }
        eprintln!("wrote anova.csv, summary.csv, coefficients.csv, equations.txt, model.csv, fit.json to {}", dir.shown().display());
    }
    Ok(if failures.is_empty() {
        ExitStatus::Success
    } else {
        ExitStatus::Partial
    })
}

fn check_cmd(a: CheckArgs) -> Result<ExitStatus> {
    let set = a.model.set()?;
    let t = report::check_tables(&set, a.model.coefficients.is_none());
    let format: Format = a.format.into();
    out(&t.findings.render(format))?;
    if let Some(implied) = &t.implied {
        out(&format!("\n{}", implied.render(format)))?;
    }
    if let Some(line) = &t.sigma_line {
        eprintln!("{line}");
    }
    if t.failures > 0 {
        eprintln!("{} check(s) failed", t.failures);
        Ok(ExitStatus::Partial)
    } else {
        Ok(ExitStatus::Success)
    }
}

fn simulate_cmd(a: SimulateArgs) -> Result<ExitStatus> {
    let model = a.model.resolved()?;
    let neq = model.set.equations.len();
    super::args::in_range(
        "--drop-fraction",
        a.drop_fraction,
        0.0,
        1.0,
        "(a probability)",
    )?;
    super::args::in_range(
        "--missing-fraction",
        a.missing_fraction,
        0.0,
        1.0,
        "(a probability)",
    )?;
    super::args::count_at_most(
        "--duplicates",
        a.duplicates,
        MAX_DUPLICATES,
        "parts per level combination; 72 combinations each",
    )?;
    super::args::count_at_most("--decimals", a.decimals, 17, "an f64 holds 17 digits")?;
    let noise_sd: Vec<f64> = if a.noise_sd.trim() == "implied" {
        report::implied_noise_sd(&model.set).map_err(|r| {
            anyhow::anyhow!(
                "--noise-sd implied: Table 2.9 has no R² for `{r}`; give --noise-sd values"
            )
        })?
    } else {
        let v = super::args::parse_values("noise_sd", &a.noise_sd)?;
        match v.len() {
            1 => vec![v[0]; neq],
            n if n == neq => v,
            n => bail!("--noise-sd: {n} values for {neq} equations"),
        }
    };
    let opts = SimulationOptions {
        duplicates: a.duplicates,
        noise_sd,
        seed: a.seed,
        drop_fraction: a.drop_fraction,
        missing_fraction: a.missing_fraction,
    };
    let ds = simulate(&model, &opts)?;
    let text = ds.to_csv(a.decimals);
    match &a.out {
        Some(p) => {
            write_atomic(p, text.as_bytes())?;
            eprintln!("wrote {} parts to {}", ds.rows.len(), p.display());
        }
        None => out(&text)?,
    }
    Ok(ExitStatus::Success)
}
