//! `tendon-bench print-model predict|fit|check|simulate`: the print-process model of §2.7.

use super::args::value_enum;
use super::args::{print_out, print_tables, write_file, CsvTableOut, ForceArgs, FormatArgs};
use super::ExitStatus;
use anyhow::Result;
use clap::{Args, Subcommand};
use std::path::PathBuf;
use tendon_bench::output::{OutDir, Policy};
use tendon_bench::printing::report::{self, PredictRequest};
use tendon_bench::printing::{
    read_measurements, resolve, simulate, CoefficientSet, InconsistencyPolicy, ReadOptions,
    ResolvedModel,
};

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

value_enum!(PolicyArg => InconsistencyPolicy {
    /// Leave such a factor out of that equation (predictions averaged over its levels)
    OmitFactor => OmitFactor,
    /// Use the coefficients as printed
    AsPrinted => AsPrinted,
    /// Refuse
    Fail => Fail,
});

/// Which coefficients to use.
#[derive(Debug, Args)]
pub struct ModelSource {
    /// Coefficient file (`fit --out` writes one as model.csv; '-': stdin); default: the bundled
    /// Eqs 2.7–2.11.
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
        let path = self.coefficients.as_deref();
        Ok(report::load_coefficients(path, &self.overrides)?)
    }

    fn resolved(&self) -> Result<ResolvedModel> {
        let m = resolve(self.set()?, self.inconsistent.into())?;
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
    output: CsvTableOut,
}

#[derive(Debug, Args)]
pub struct FitArgs {
    /// Measurement CSV: one part a row; factor columns printer, resin, orientation_deg,
    /// layer_height_mm, channel_dia_mm; response columns diameter_mm, channel_a_score, …
    /// ('-': stdin).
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
    /// text and markdown show every table; csv prints the ANOVA table only; json the three.
    #[command(flatten)]
    format: FormatArgs,
    /// Decimals of coefficients and sums of squares.
    #[arg(long, default_value_t = 4)]
    decimals: usize,
    /// Write anova.csv, coefficients.csv, summary.csv, equations.txt, model.csv (for
    /// `predict --coefficients`) and fit.json into this folder (atomically; never into the
    /// input's folder). Earlier results there are replaced only with `--force`.
    #[arg(long = "out", alias = "out-dir")]
    out: Option<PathBuf>,
    #[command(flatten)]
    force: ForceArgs,
}

#[derive(Debug, Args)]
pub struct CheckArgs {
    #[command(flatten)]
    model: ModelSource,
    #[command(flatten)]
    format: FormatArgs,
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
    /// Write the CSV here (atomically; '-': stdout, the default).
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    force: ForceArgs,
    #[command(flatten)]
    model: ModelSource,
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
    let request = PredictRequest {
        printer: a.printer,
        resin: a.resin,
        orientation_deg: a.orientation_deg,
        layer_height_mm: a.layer_height_mm,
        channel_dia_mm: a.channel_dia_mm,
        all: a.all,
        rank_by: a.rank_by,
        design_diameter_mm: a.design_diameter_mm,
        deviations: a.deviations,
        vertebra_length_mm: a.vertebra_length_mm,
        lj1_mm: a.lj1_mm,
        lj2_mm: a.lj2_mm,
    };
    a.output.emit(&report::predict_table(&model, &request)?)?;
    Ok(ExitStatus::Success)
}

fn fit(a: FitArgs) -> Result<ExitStatus> {
    let opts = ReadOptions::from_lists(a.factors, a.response, a.any_levels);
    let ds = read_measurements(&a.measurements, &opts)?;
    if let Some(note) = ds.ignored_note() {
        eprintln!("{note}");
    }
    let (fits, failures) = report::fit_responses(&ds)?;
    for e in &failures {
        eprintln!("error: {e}");
    }
    let names: Vec<String> = ds.factors.iter().map(|f| f.name.clone()).collect();
    let d = report::check_decimals(a.decimals)?;
    let rep = report::fit_report(&fits, &names, d);
    for n in &rep.notes {
        eprintln!("note: {n}");
    }
    rep.print(&ds, &names, a.format.format.into())?;
    if let Some(out) = &a.out {
        let inputs: Vec<&std::path::Path> = [a.measurements.as_path()]
            .into_iter()
            .filter(|p| !super::args::is_stdio(Some(p)))
            .collect();
        let force = a.force.force;
        let dir = OutDir::open(out, &inputs, "print-model fit", Policy::Fresh, force)?;
        dir.replace_files(rep.files(&ds, &fits, &failures)?)?;
        eprintln!("wrote anova.csv, summary.csv, coefficients.csv, equations.txt, model.csv, fit.json to {}", dir.shown().display());
    }
    Ok(ExitStatus::partial_if(!failures.is_empty()))
}

fn check_cmd(a: CheckArgs) -> Result<ExitStatus> {
    let set = a.model.set()?;
    let t = report::check_tables(&set, a.model.coefficients.is_none());
    let tables: Vec<_> = std::iter::once(&t.findings).chain(&t.implied).collect();
    print_tables(a.format.format, &tables, &[])?;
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
    report::check_decimals(a.decimals)?;
    let opts = report::simulation_options(
        &model.set,
        a.duplicates,
        &a.noise_sd,
        a.seed,
        a.drop_fraction,
        a.missing_fraction,
    )?;
    let ds = simulate(&model, &opts)?;
    let text = ds.to_csv(a.decimals);
    match a.out.as_deref().filter(|p| !super::args::is_stdio(Some(p))) {
        Some(p) => {
            write_file(p, text.as_bytes(), a.force.force)?;
            eprintln!("{} parts", ds.rows.len());
        }
        None => print_out(&text)?,
    }
    Ok(ExitStatus::Success)
}
