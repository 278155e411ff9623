//! `tendon-bench print-model predict|fit|check|simulate`: the print-process model of §2.7.

use super::args::OutputArgs;
use super::ExitStatus;
use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand, ValueEnum};
use std::path::PathBuf;
use tendon_bench::output::{write_atomic, Cell, Format, Table};
use tendon_bench::printing::check::{self, CheckReport, P_VALUE_TOLERANCE};
use tendon_bench::printing::factors::response_kind;
use tendon_bench::printing::glm::to_coefficient_set;
use tendon_bench::printing::model::PUBLISHED_SOURCE;
use tendon_bench::printing::{
    fit_all, isotropic_deviations, read_measurements, resolve, simulate, table_2_9, CoefficientSet,
    InconsistencyPolicy, NominalLinks, Override, ReadOptions, ResolvedModel, ResponseFit,
    ResponseKind, SimulationOptions,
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
    format: Format,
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
    format: Format,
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
    out(&table.render(output.format))?;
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
    let settings = tendon_bench::printing::model::grid(&choices);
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
    let nominal = NominalLinks {
        design_diameter_mm: a.design_diameter_mm,
        vertebra_length_mm: a.vertebra_length_mm,
        l_j1_mm: a.lj1_mm,
        l_j2_mm: a.lj2_mm,
    };
    let dia_eq = set.equation_index("diameter_mm");
    if a.deviations && dia_eq.is_none() {
        bail!(
            "--deviations needs an equation for diameter_mm (Eq 2.7) in {}",
            set.source
        );
    }

    // Values per setting and equation.
    let mut values = Vec::with_capacity(settings.len());
    for s in &settings {
        let v: Vec<f64> = (0..set.equations.len())
            .map(|e| model.predict(e, s))
            .collect::<Result<_, _>>()?;
        values.push(v);
    }
    let kind = response_kind(&set.equations[rank_eq].response);
    let score = |v: &[f64]| -> f64 {
        match kind {
            ResponseKind::DimensionMm => -(v[rank_eq] - a.design_diameter_mm).abs(),
            _ => v[rank_eq],
        }
    };
    let mut order: Vec<usize> = (0..settings.len()).collect();
    order.sort_by(|&i, &j| score(&values[j]).total_cmp(&score(&values[i])));
    let mut ranks = vec![0usize; settings.len()];
    for (pos, &i) in order.iter().enumerate() {
        ranks[i] = if pos > 0 && (score(&values[order[pos - 1]]) - score(&values[i])).abs() <= 1e-12
        {
            ranks[order[pos - 1]]
        } else {
            pos + 1
        };
    }

    let mut header: Vec<String> = set.factors.iter().map(|f| f.name.clone()).collect();
    for e in &set.equations {
        header.push(e.response.clone());
        if response_kind(&e.response) == ResponseKind::DimensionMm {
            header.push(format!("{}_error_mm", e.response.trim_end_matches("_mm")));
        }
    }
    if settings.len() > 1 {
        header.push(format!("rank_by_{}", set.equations[rank_eq].response));
    }
    if a.deviations {
        header.extend(["scale", "delta_lv_mm", "delta_lj1_mm", "delta_lj2_mm"].map(String::from));
    }
    let omitted: Vec<String> = (0..set.equations.len())
        .flat_map(|e| model.omitted_factors(e).into_iter().map(move |f| (e, f)))
        .map(|(e, f)| format!("Eq {}: {f} left out", set.equations[e].equation))
        .collect();
    if !omitted.is_empty() {
        header.push("notes".into());
    }
    let hdr: Vec<&str> = header.iter().map(String::as_str).collect();
    let title = format!(
        "Print-process model ({}); ranked by {}",
        set.source, set.equations[rank_eq].response
    );
    let mut table = Table::new(title, &hdr);
    for &i in &order {
        let s = &settings[i];
        let mut row: Vec<Cell> =
            s.0.iter()
                .zip(&set.factors)
                .map(|(&l, f)| Cell::text(f.levels[l].key.clone()))
                .collect();
        for (e, eq) in set.equations.iter().enumerate() {
            row.push(Cell::num(values[i][e], 4));
            if response_kind(&eq.response) == ResponseKind::DimensionMm {
                row.push(Cell::num(values[i][e] - a.design_diameter_mm, 4));
            }
        }
        if settings.len() > 1 {
            row.push(Cell::text(ranks[i].to_string()));
        }
        if a.deviations {
            let d = isotropic_deviations(values[i][dia_eq.unwrap_or(0)], &nominal)?;
            row.push(Cell::num(d.scale, 6));
            row.push(Cell::num(d.delta_vertebra_length_mm, 4));
            row.push(Cell::num(d.delta_l_j1_mm, 4));
            row.push(Cell::num(d.delta_l_j2_mm, 4));
        }
        if !omitted.is_empty() {
            row.push(Cell::text(omitted.join("; ")));
        }
        table.push(row);
    }
    emit(&a.output, &table)?;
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
    let results = fit_all(&ds);
    let mut fits: Vec<ResponseFit> = Vec::new();
    let mut failures = Vec::new();
    for r in results {
        match r {
            Ok(f) => fits.push(f),
            Err(e) => failures.push(e),
        }
    }
    if fits.is_empty() {
        let first = failures
            .into_iter()
            .next()
            .map(|e| e.to_string())
            .unwrap_or_default();
        bail!("{first}");
    }
    for e in &failures {
        eprintln!("error: {e}");
    }
    let names: Vec<String> = ds.factors.iter().map(|f| f.name.clone()).collect();
    let d = super::args::count_at_most("--decimals", a.decimals, 17, "an f64 holds 17 digits")?;

    let mut anova = Table::new(
        "Analysis of Variance",
        &[
            "response", "source", "df", "seq_ss", "adj_ss", "adj_ms", "f_value", "p_value",
        ],
    );
    let mut summary = Table::new(
        "Model Summary",
        &[
            "response",
            "n",
            "n_missing",
            "parameters",
            "s",
            "r_squared",
            "r_squared_adj",
            "balanced",
            "empty_cells",
            "parts_per_cell",
        ],
    );
    let mut coefs = Table::new(
        "Coefficients",
        &[
            "response", "factor", "level", "coef", "se_coef", "t_value", "p_value", "derived",
        ],
    );
    let mut equations = String::new();
    for f in &fits {
        for r in f.anova.iter().chain(std::iter::once(&f.model)) {
            anova.push(vec![
                f.response.clone().into(),
                r.source.clone().into(),
                Cell::text(r.df.to_string()),
                Cell::num(r.seq_ss, d),
                Cell::num(r.adj_ss, d),
                Cell::num(r.adj_ms, d),
                Cell::num(r.f, 4),
                Cell::num(r.p, 4),
            ]);
        }
        anova.push(vec![
            f.response.clone().into(),
            "error".into(),
            Cell::text(f.error_df.to_string()),
            Cell::num(f.error_ss, d),
            Cell::num(f.error_ss, d),
            Cell::num(f.error_ss / f.error_df as f64, d),
            "".into(),
            "".into(),
        ]);
        anova.push(vec![
            f.response.clone().into(),
            "total".into(),
            Cell::text(f.total_df.to_string()),
            Cell::num(f.total_ss, d),
            "".into(),
            "".into(),
            "".into(),
            "".into(),
        ]);
        let ppc = if f.design.min_parts_per_cell == f.design.max_parts_per_cell {
            f.design.min_parts_per_cell.to_string()
        } else {
            format!(
                "{}–{}",
                f.design.min_parts_per_cell, f.design.max_parts_per_cell
            )
        };
        summary.push(vec![
            f.response.clone().into(),
            Cell::text(f.n.to_string()),
            Cell::text(f.n_missing.to_string()),
            Cell::text(f.parameters.to_string()),
            Cell::num(f.s, d),
            Cell::num(f.r_squared, 4),
            Cell::num(f.r_squared_adj, 4),
            Cell::text(if f.design.balanced { "yes" } else { "no" }),
            Cell::text(format!("{} of {}", f.design.empty_cells, f.design.cells)),
            Cell::text(ppc),
        ]);
        for c in &f.coefficients {
            coefs.push(vec![
                f.response.clone().into(),
                c.factor.clone().into(),
                c.level.clone().into(),
                Cell::num(c.coef, d),
                Cell::num(c.se, d),
                Cell::num(c.t, 3),
                Cell::num(c.p, 4),
                Cell::text(if c.derived { "yes" } else { "" }),
            ]);
        }
        equations.push_str(&f.equation_text(&names, d));
        equations.push('\n');
        for (fac, lev) in &f.design.absent_levels {
            eprintln!(
                "note: {}: no parts at {fac} = {lev}; that level has no coefficient",
                f.response
            );
        }
    }
    match a.format {
        Format::Csv => out(&anova.render(Format::Csv))?,
        fmt => {
            let mut text = format!(
                "{}: {} parts; factors {}\n\n",
                ds.path,
                ds.rows.len(),
                names.join(", ")
            );
            for t in [&anova, &summary, &coefs] {
                text.push_str(&t.render(fmt));
                text.push('\n');
            }
            text.push_str(&format!(
                "Regression Equations (sum-to-zero effect coding)\n{equations}"
            ));
            out(&text)?;
        }
    }
    if let Some(out) = &a.out {
        let dir = tendon_bench::output::OutDir::open(
            out,
            &[a.measurements.as_path()],
            "print-model fit",
            tendon_bench::output::Policy::Fresh,
            a.force,
        )?;
        if a.force {
            dir.clear();
        }
        let json = serde_json::json!({ "source": ds.path, "fits": fits, "failures": failures.iter().map(|e| e.to_string()).collect::<Vec<_>>() });
        let files: [(&str, String); 6] = [
            ("anova.csv", anova.render(Format::Csv)),
            ("summary.csv", summary.render(Format::Csv)),
            ("coefficients.csv", coefs.render(Format::Csv)),
            ("equations.txt", equations.clone()),
            ("model.csv", to_coefficient_set(&ds, &fits).to_csv()),
            ("fit.json", serde_json::to_string_pretty(&json)?),
        ];
        for (name, body) in files {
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
    let mut rep = CheckReport::run(&set, &table_2_9());
    let bundled = a.model.coefficients.is_none();
    if !bundled {
        // Table 2.9 and N = 216 describe the dissertation's data, not a user's file.
        rep.implied.clear();
        rep.level_sums.clear();
    }
    let mut findings = Table::new(
        format!(
            "Consistency of {}",
            if bundled {
                PUBLISHED_SOURCE.to_string()
            } else {
                set.source.clone()
            }
        ),
        &[
            "check", "equation", "response", "factor", "status", "detail",
        ],
    );
    let n_effects = set.equations.len() * set.factors.len();
    findings.push(vec![
        "sum_to_zero".into(),
        "all".into(),
        "all".into(),
        "all".into(),
        Cell::text(if rep.violations.is_empty() {
            "ok"
        } else {
            "FAIL"
        }),
        Cell::text(format!(
            "{} of {n_effects} factor effect sets sum to zero within the 4-decimal rounding",
            n_effects - rep.violations.len()
        )),
    ]);
    for v in &rep.violations {
        findings.push(vec![
            "sum_to_zero".into(),
            v.equation.clone().into(),
            v.response.clone().into(),
            v.factor.clone().into(),
            "FAIL".into(),
            Cell::text(format!(
                "{v}; one sign is wrong (set it with --override EQ:FACTOR:LEVEL=VALUE)"
            )),
        ]);
    }
    for r in &rep.reconstructed {
        findings.push(vec![
            "sign_reconstructed".into(),
            r.equation.clone().into(),
            r.response.clone().into(),
            r.factor.clone().into(),
            "note".into(),
            Cell::text(format!(
                "{} = {:+.4}: sign not legible in the source text; taken so the effects sum to zero",
                r.level, r.value
            )),
        ]);
    }
    let bad_sums: Vec<_> = rep.level_sums.iter().filter(|s| !s.ok()).collect();
    if !rep.level_sums.is_empty() {
        let worst = rep
            .level_sums
            .iter()
            .map(|s| s.off_integer)
            .fold(0.0, f64::max);
        findings.push(vec![
            "whole_level_sums".into(),
            "2.8–2.11".into(),
            "scores".into(),
            "all".into(),
            Cell::text(if bad_sums.is_empty() { "ok" } else { "FAIL" }),
            Cell::text(format!(
                "{} of {} level sums (N/k)·(constant + effect) are whole numbers for N = {} (largest distance {worst:.4})",
                rep.level_sums.len() - bad_sums.len(),
                rep.level_sums.len(),
                check::DISSERTATION_PARTS
            )),
        ]);
    }
    out(&findings.render(a.format))?;
    if !rep.implied.is_empty() {
        let mut t = Table::new(
            format!(
                "ANOVA implied by the coefficients and Table 2.9's R² (balanced, N = {}) vs Table 2.9's p-values (tolerance {P_VALUE_TOLERANCE})",
                check::DISSERTATION_PARTS
            ),
            &["equation", "response", "factor", "df", "ss", "f_value", "p_implied", "p_table_2_9", "status", "note"],
        );
        for a in &rep.implied {
            for r in &a.rows {
                let ok = r
                    .p_published
                    .is_none_or(|p| (r.p_implied - p).abs() <= P_VALUE_TOLERANCE);
                t.push(vec![
                    a.equation.clone().into(),
                    a.response.clone().into(),
                    r.factor.clone().into(),
                    Cell::text(r.df.to_string()),
                    Cell::num(r.ss, 4),
                    Cell::num(r.f, 3),
                    Cell::num(r.p_implied, 4),
                    r.p_published
                        .map(|p| Cell::num(p, 3))
                        .unwrap_or_else(|| "".into()),
                    Cell::text(if ok { "ok" } else { "FAIL" }),
                    Cell::text(if r.repaired {
                        "effects taken as ±|α|"
                    } else {
                        ""
                    }),
                ]);
            }
        }
        out(&format!("\n{}", t.render(a.format)))?;
        let sig: Vec<String> = rep
            .implied
            .iter()
            .map(|a| format!("{} {:.4}", a.response, a.sigma))
            .collect();
        eprintln!("residual σ implied by Table 2.9: {}", sig.join(", "));
    }
    let n = rep.failures();
    if n > 0 {
        eprintln!("{n} check(s) failed");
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
        let implied = check::implied_anova(&model.set, &table_2_9(), check::DISSERTATION_PARTS);
        model
            .set
            .equations
            .iter()
            .map(|e| {
                implied.iter().find(|i| i.response == e.response).map(|i| i.sigma).with_context(|| {
                    format!("--noise-sd implied: Table 2.9 has no R² for `{}`; give --noise-sd values", e.response)
                })
            })
            .collect::<Result<_>>()?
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
