//! The tables of the `print-model` command: ranked predictions of Eqs 2.7–2.11 (with the
//! link-length deviations they imply, the inputs of Eqs 3.2–3.5), the ANOVA report of a refit
//! (sequential and adjusted sums of squares, F, p, R², coefficients, equations), and the
//! consistency findings of a coefficient set against Table 2.9.
//!
//! # Conventions
//! - Factor levels are printed by their keys (`formlabs`, `45`, `0.050`, …); dimensions in mm,
//!   scores on the 1–3 scale of [`super::factors`].
//! - Ranking: the diameter by closeness to the design value (Δ = predicted − design, mm),
//!   scores by highest; equal values (within 1e-12) share a rank.
//! - The p-values implied by the coefficients agree with Table 2.9 within
//!   [`P_VALUE_TOLERANCE`].
//!
//! The functions only build tables and text; the command line prints and writes them.

use super::check::{self, CheckReport, P_VALUE_TOLERANCE};
use super::factors::response_kind;
use super::glm::to_coefficient_set;
use super::model::{grid, PUBLISHED_SOURCE};
use super::{
    isotropic_deviations, CoefficientSet, NominalLinks, PrintMeasurements, PrintingError,
    ResolvedModel, ResponseFit, ResponseKind,
};
use crate::output::{Cell, Format, Table};

type Result<T> = std::result::Result<T, PrintingError>;

/// What [`predictions`] ranks by and adds.
#[derive(Debug, Clone)]
pub struct PredictOptions {
    /// Equation index to rank by.
    pub rank_eq: usize,
    /// As-designed vertebra diameter (mm; §2.7.3: 3 mm), for the diameter error.
    pub design_diameter_mm: f64,
    /// Nominal links for the deviations Δν the predicted diameter implies (isotropic
    /// shrinkage); `None`: no deviation columns. Needs an equation for `diameter_mm`.
    pub deviations: Option<NominalLinks>,
}

/// The coefficient set of `--coefficients` (`None`: the bundled Eqs 2.7–2.11; `-`: stdin)
/// with the `--override`s (`EQ:FACTOR:LEVEL=VALUE`) applied in order.
pub fn load_coefficients(
    path: Option<&std::path::Path>,
    overrides: &[String],
) -> Result<CoefficientSet> {
    let mut set = match path {
        None => CoefficientSet::published(),
        Some(p) => {
            let limit = crate::input::limits::TABLE_CSV;
            let text = crate::input::read_text(p, "coefficient file", limit).map_err(|e| {
                PrintingError::Io {
                    path: p.display().to_string(),
                    message: e.to_string(),
                }
            })?;
            CoefficientSet::parse(&p.display().to_string(), &text)?
        }
    };
    for o in overrides {
        set.apply_override(&o.parse()?)?;
    }
    Ok(set)
}

/// What `print-model predict` was asked, before validation: the levels given per factor
/// (levels as typed; none: not given), whether every combination of the others is ranked,
/// the response to rank by, and the nominal dimensions (mm).
#[derive(Debug, Clone)]
pub struct PredictRequest {
    /// Printers.
    pub printer: Vec<String>,
    /// Resin colours.
    pub resin: Vec<String>,
    /// Print orientations (°).
    pub orientation_deg: Vec<String>,
    /// Layer heights (mm).
    pub layer_height_mm: Vec<String>,
    /// Tendon-channel diameters (mm).
    pub channel_dia_mm: Vec<String>,
    /// Rank every level combination of the factors not given (`--all`).
    pub all: bool,
    /// Response to rank by (column name or equation number): the diameter by closeness to the
    /// design value, scores by highest.
    pub rank_by: String,
    /// As-designed vertebra diameter (mm; §2.7.3: 3 mm).
    pub design_diameter_mm: f64,
    /// Add the link-length deviations Δν the predicted diameter implies (`--deviations`).
    pub deviations: bool,
    /// Nominal vertebra length L_v for the deviations (mm; Table 2.2).
    pub vertebra_length_mm: f64,
    /// Nominal top link length l_J1 for the deviations (mm).
    pub lj1_mm: f64,
    /// Nominal base link length l_J2 for the deviations (mm).
    pub lj2_mm: f64,
}

/// Largest printed-part dimension accepted (mm): the printer's build volume is far below.
pub const MAX_PART_MM: f64 = 1000.0;

/// The level combinations and options of a [`PredictRequest`], every value checked (each
/// refusal names the flag, the value and the bound).
pub fn predict_plan(
    model: &ResolvedModel,
    r: &PredictRequest,
) -> Result<(Vec<Vec<usize>>, PredictOptions)> {
    use crate::input::values::{in_range, ValueError};
    let set = &model.set;
    let given: Vec<(String, Vec<String>)> = [
        ("printer", &r.printer),
        ("resin", &r.resin),
        ("orientation_deg", &r.orientation_deg),
        ("layer_height_mm", &r.layer_height_mm),
        ("channel_dia_mm", &r.channel_dia_mm),
    ]
    .into_iter()
    .filter(|(_, v)| !v.is_empty())
    .map(|(n, v)| (n.to_string(), v.clone()))
    .collect();
    let missing: Vec<String> = set
        .factors
        .iter()
        .filter(|f| !given.iter().any(|(n, _)| *n == f.name))
        .map(|f| format!("--{} ({})", f.name.replace('_', "-"), f.level_list()))
        .collect();
    if !r.all && !missing.is_empty() {
        return Err(ValueError(format!(
            "missing factor level(s): {}; give every factor or pass --all",
            missing.join(", ")
        ))
        .into());
    }
    let choices = model.level_choices(&given)?;
    let rank_eq = set.equation_index(&r.rank_by).ok_or_else(|| {
        ValueError(format!(
            "--rank-by '{}': no such response or equation",
            r.rank_by
        ))
    })?;
    let dims = [
        ("--design-diameter-mm", r.design_diameter_mm),
        ("--vertebra-length-mm", r.vertebra_length_mm),
        ("--lj1-mm", r.lj1_mm),
        ("--lj2-mm", r.lj2_mm),
    ];
    for (flag, v) in dims {
        if v <= 0.0 {
            return Err(ValueError(format!("invalid {flag} = {v}: must be > 0 mm")).into());
        }
        in_range(flag, v, 0.0, MAX_PART_MM, "mm (a printed vertebra part)")?;
    }
    if r.deviations && set.equation_index("diameter_mm").is_none() {
        return Err(ValueError(format!(
            "--deviations needs an equation for diameter_mm (Eq 2.7) in {}",
            set.source
        ))
        .into());
    }
    let opts = PredictOptions {
        rank_eq,
        design_diameter_mm: r.design_diameter_mm,
        deviations: r.deviations.then_some(NominalLinks {
            design_diameter_mm: r.design_diameter_mm,
            vertebra_length_mm: r.vertebra_length_mm,
            l_j1_mm: r.lj1_mm,
            l_j2_mm: r.lj2_mm,
        }),
    };
    Ok((choices, opts))
}

/// The ranked predictions of a [`PredictRequest`] (see [`predict_plan`], [`predictions`]).
pub fn predict_table(model: &ResolvedModel, r: &PredictRequest) -> Result<Table> {
    let (choices, opts) = predict_plan(model, r)?;
    predictions(model, &choices, &opts)
}

/// Fits every response of `ds` ([`super::fit_all`]): the fits, and the errors of the
/// responses that could not be fitted, each in response order; the first error when no
/// response could be fitted.
pub fn fit_responses(ds: &PrintMeasurements) -> Result<(Vec<ResponseFit>, Vec<PrintingError>)> {
    let (fits, failures): (Vec<_>, Vec<_>) =
        super::fit_all(ds).into_iter().partition(|r| r.is_ok());
    let fits: Vec<ResponseFit> = fits.into_iter().filter_map(|r| r.ok()).collect();
    let failures: Vec<PrintingError> = failures.into_iter().filter_map(|r| r.err()).collect();
    if fits.is_empty() {
        let none = || crate::input::values::ValueError(String::new()).into();
        return Err(failures.into_iter().next().unwrap_or_else(none));
    }
    Ok((fits, failures))
}

/// `--decimals` of `fit` and `simulate`: at most 17 (an f64 holds 17 digits).
pub fn check_decimals(
    decimals: usize,
) -> std::result::Result<usize, crate::input::values::ValueError> {
    crate::input::values::count_at_most("--decimals", decimals, 17, "an f64 holds 17 digits")
}

/// Most simulated parts per level combination (72 combinations: 72 000 parts at most).
pub const MAX_DUPLICATES: usize = 1000;

/// The options of `print-model simulate`, checked: `noise_sd` is `implied` (from Table 2.9's
/// R², per response) or one value for every equation or one per equation.
pub fn simulation_options(
    set: &CoefficientSet,
    duplicates: usize,
    noise_sd: &str,
    seed: u64,
    drop_fraction: f64,
    missing_fraction: f64,
) -> Result<super::SimulationOptions> {
    use crate::input::values::{count_at_most, in_range, parse_values, ValueError};
    let neq = set.equations.len();
    in_range(
        "--drop-fraction",
        drop_fraction,
        0.0,
        1.0,
        "(a probability)",
    )?;
    in_range(
        "--missing-fraction",
        missing_fraction,
        0.0,
        1.0,
        "(a probability)",
    )?;
    count_at_most(
        "--duplicates",
        duplicates,
        MAX_DUPLICATES,
        "parts per level combination; 72 combinations each",
    )?;
    let noise_sd: Vec<f64> = if noise_sd.trim() == "implied" {
        implied_noise_sd(set).map_err(|r| {
            ValueError(format!(
                "--noise-sd implied: Table 2.9 has no R² for `{r}`; give --noise-sd values"
            ))
        })?
    } else {
        let v = parse_values("noise_sd", noise_sd)?;
        match v.len() {
            1 => vec![v[0]; neq],
            n if n == neq => v,
            n => {
                return Err(
                    ValueError(format!("--noise-sd: {n} values for {neq} equations")).into(),
                )
            }
        }
    };
    Ok(super::SimulationOptions {
        duplicates,
        noise_sd,
        seed,
        drop_fraction,
        missing_fraction,
    })
}

/// Every level combination of `choices` (level indices per factor) predicted by every
/// equation, ranked (best first) by `opts.rank_eq`.
pub fn predictions(
    model: &ResolvedModel,
    choices: &[Vec<usize>],
    opts: &PredictOptions,
) -> Result<Table> {
    let set = &model.set;
    let settings = grid(choices);
    let rank_eq = opts.rank_eq;
    let mut values = Vec::with_capacity(settings.len());
    for s in &settings {
        let v: Vec<f64> = (0..set.equations.len())
            .map(|e| model.predict(e, s))
            .collect::<Result<_>>()?;
        values.push(v);
    }
    let kind = response_kind(&set.equations[rank_eq].response);
    let score = |v: &[f64]| -> f64 {
        match kind {
            ResponseKind::DimensionMm => -(v[rank_eq] - opts.design_diameter_mm).abs(),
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
    let omitted: Vec<String> = (0..set.equations.len())
        .flat_map(|e| model.omitted_factors(e).into_iter().map(move |f| (e, f)))
        .map(|(e, f)| format!("Eq {}: {f} left out", set.equations[e].equation))
        .collect();
    let mut table = prediction_table(set, settings.len() > 1, opts, !omitted.is_empty());
    let dia_eq = set.equation_index("diameter_mm").unwrap_or(0);
    for &i in &order {
        let mut row: Vec<Cell> = settings[i]
            .0
            .iter()
            .zip(&set.factors)
            .map(|(&l, f)| Cell::text(f.levels[l].key.clone()))
            .collect();
        for (e, eq) in set.equations.iter().enumerate() {
            row.push(Cell::num(values[i][e], 4));
            if response_kind(&eq.response) == ResponseKind::DimensionMm {
                row.push(Cell::num(values[i][e] - opts.design_diameter_mm, 4));
            }
        }
        if settings.len() > 1 {
            row.push(Cell::text(ranks[i].to_string()));
        }
        if let Some(nominal) = &opts.deviations {
            let d = isotropic_deviations(values[i][dia_eq], nominal)?;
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
    Ok(table)
}

/// The empty prediction table: factors, responses (and diameter errors), rank, deviations,
/// notes.
fn prediction_table(
    set: &CoefficientSet,
    ranked: bool,
    opts: &PredictOptions,
    notes: bool,
) -> Table {
    let mut header: Vec<String> = set.factors.iter().map(|f| f.name.clone()).collect();
    for e in &set.equations {
        header.push(e.response.clone());
        if response_kind(&e.response) == ResponseKind::DimensionMm {
            header.push(format!("{}_error_mm", e.response.trim_end_matches("_mm")));
        }
    }
    if ranked {
        header.push(format!("rank_by_{}", set.equations[opts.rank_eq].response));
    }
    if opts.deviations.is_some() {
        header.extend(["scale", "delta_lv_mm", "delta_lj1_mm", "delta_lj2_mm"].map(String::from));
    }
    if notes {
        header.push("notes".into());
    }
    let hdr: Vec<&str> = header.iter().map(String::as_str).collect();
    let title = format!(
        "Print-process model ({}); ranked by {}",
        set.source, set.equations[opts.rank_eq].response
    );
    Table::new(title, &hdr)
}

/// The tables of a refit: the ANOVA, the model summary, the coefficients and the regression
/// equations (sum-to-zero effect coding).
#[derive(Debug, Clone)]
pub struct FitReport {
    /// Analysis of variance per response (factors, model, error, total).
    pub anova: Table,
    /// n, missing, parameters, s, R², adjusted R², balance per response.
    pub summary: Table,
    /// Coefficients with standard errors, t and p.
    pub coefficients: Table,
    /// The regression equations, one paragraph per response.
    pub equations: String,
    /// `response: no parts at factor = level` notes.
    pub notes: Vec<String>,
}

fn anova_rows(f: &ResponseFit, d: usize, anova: &mut Table) {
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
}

fn summary_row(f: &ResponseFit, d: usize) -> Vec<Cell> {
    let ppc = if f.design.min_parts_per_cell == f.design.max_parts_per_cell {
        f.design.min_parts_per_cell.to_string()
    } else {
        format!(
            "{}–{}",
            f.design.min_parts_per_cell, f.design.max_parts_per_cell
        )
    };
    vec![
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
    ]
}

/// The report of `fits` with factor names `names`, `decimals` decimals for coefficients and
/// sums of squares.
pub fn fit_report(fits: &[ResponseFit], names: &[String], decimals: usize) -> FitReport {
    let d = decimals;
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
    let mut notes = Vec::new();
    for f in fits {
        anova_rows(f, d, &mut anova);
        summary.push(summary_row(f, d));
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
        equations.push_str(&f.equation_text(names, d));
        equations.push('\n');
        for (fac, lev) in &f.design.absent_levels {
            notes.push(format!(
                "{}: no parts at {fac} = {lev}; that level has no coefficient",
                f.response
            ));
        }
    }
    FitReport {
        anova,
        summary,
        coefficients: coefs,
        equations,
        notes,
    }
}

impl FitReport {
    /// The terminal text: CSV prints the ANOVA table only; text and markdown every table and
    /// the equations after a line naming the data.
    pub fn render(&self, ds: &PrintMeasurements, names: &[String], fmt: Format) -> String {
        if fmt == Format::Csv {
            return self.anova.render(Format::Csv);
        }
        let mut text = format!(
            "{}: {} parts; factors {}\n\n",
            ds.path,
            ds.rows.len(),
            names.join(", ")
        );
        for t in [&self.anova, &self.summary, &self.coefficients] {
            text.push_str(&t.render(fmt));
            text.push('\n');
        }
        text.push_str(&format!(
            "Regression Equations (sum-to-zero effect coding)\n{}",
            self.equations
        ));
        text
    }

    /// Prints the refit on stdout in `format`: for JSON the ANOVA, summary and coefficient
    /// tables as one document, otherwise [`FitReport::render`].
    pub fn print(
        &self,
        ds: &PrintMeasurements,
        names: &[String],
        format: Format,
    ) -> std::result::Result<(), crate::output::OutputError> {
        use crate::output::print::{print_out, print_tables};
        match format {
            Format::Json => print_tables(
                format,
                &[&self.anova, &self.summary, &self.coefficients],
                &[],
            ),
            f => print_out(&self.render(ds, names, f)),
        }
    }

    /// The files of `fit --out`: anova.csv, summary.csv, coefficients.csv, equations.txt,
    /// model.csv (a coefficient set for `predict --coefficients`) and fit.json.
    pub fn files(
        &self,
        ds: &PrintMeasurements,
        fits: &[ResponseFit],
        failures: &[PrintingError],
    ) -> std::result::Result<Vec<(&'static str, String)>, serde_json::Error> {
        let failures: Vec<String> = failures.iter().map(|e| e.to_string()).collect();
        let json = serde_json::json!({ "source": ds.path, "fits": fits, "failures": failures });
        Ok(vec![
            ("anova.csv", self.anova.render(Format::Csv)),
            ("summary.csv", self.summary.render(Format::Csv)),
            ("coefficients.csv", self.coefficients.render(Format::Csv)),
            ("equations.txt", self.equations.clone()),
            ("model.csv", to_coefficient_set(ds, fits).to_csv()),
            ("fit.json", serde_json::to_string_pretty(&json)?),
        ])
    }
}

/// The findings of `print-model check`: the consistency table, the implied ANOVA against
/// Table 2.9 when it applies, and the residual σ line.
#[derive(Debug, Clone)]
pub struct CheckTables {
    /// sum-to-zero, reconstructed signs and whole level sums.
    pub findings: Table,
    /// ANOVA implied by the coefficients and Table 2.9's R² (bundled set only).
    pub implied: Option<Table>,
    /// `residual σ implied by Table 2.9: …` (bundled set only).
    pub sigma_line: Option<String>,
    /// Number of failed checks.
    pub failures: usize,
}

/// Runs the checks of `set` and tabulates them; `bundled`: the published set, the only one
/// Table 2.9 and N = 216 describe.
pub fn check_tables(set: &CoefficientSet, bundled: bool) -> CheckTables {
    let mut rep = CheckReport::run(set, &super::table_2_9());
    if !bundled {
        // Table 2.9 and N = 216 describe the dissertation's data, not a user's file.
        rep.implied.clear();
        rep.level_sums.clear();
    }
    let source = if bundled {
        PUBLISHED_SOURCE.to_string()
    } else {
        set.source.clone()
    };
    let findings = findings_table(set, &rep, &source);
    let (implied, sigma_line) = if rep.implied.is_empty() {
        (None, None)
    } else {
        let sig: Vec<String> = rep
            .implied
            .iter()
            .map(|a| format!("{} {:.4}", a.response, a.sigma))
            .collect();
        (
            Some(implied_table(&rep)),
            Some(format!(
                "residual σ implied by Table 2.9: {}",
                sig.join(", ")
            )),
        )
    };
    CheckTables {
        findings,
        implied,
        sigma_line,
        failures: rep.failures(),
    }
}

fn findings_table(set: &CoefficientSet, rep: &CheckReport, source: &str) -> Table {
    let mut findings = Table::new(
        format!("Consistency of {source}"),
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
    if !rep.level_sums.is_empty() {
        let bad = rep.level_sums.iter().filter(|s| !s.ok()).count();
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
            Cell::text(if bad == 0 { "ok" } else { "FAIL" }),
            Cell::text(format!(
                "{} of {} level sums (N/k)·(constant + effect) are whole numbers for N = {} (largest distance {worst:.4})",
                rep.level_sums.len() - bad,
                rep.level_sums.len(),
                check::DISSERTATION_PARTS
            )),
        ]);
    }
    findings
}

fn implied_table(rep: &CheckReport) -> Table {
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
    t
}

/// The residual σ per equation that Table 2.9's R² implies for the dissertation's balanced
/// design (N = 216); `Err(response)` names an equation Table 2.9 has no R² for.
pub fn implied_noise_sd(set: &CoefficientSet) -> std::result::Result<Vec<f64>, String> {
    let implied = check::implied_anova(set, &super::table_2_9(), check::DISSERTATION_PARTS);
    set.equations
        .iter()
        .map(|e| {
            implied
                .iter()
                .find(|i| i.response == e.response)
                .map(|i| i.sigma)
                .ok_or_else(|| e.response.clone())
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bundled_check_finds_the_two_inconsistent_orientation_effects() {
        let t = check_tables(&CoefficientSet::published(), true);
        let csv = t.findings.render(Format::Csv);
        // Eqs 2.9 and 2.10: the orientation effects do not sum to zero (one sign wrong).
        assert_eq!(csv.matches("sum_to_zero,2.").count(), 2, "{csv}");
        assert!(t.implied.is_some() && t.sigma_line.is_some());
        assert!(t.failures >= 2);
    }

    #[test]
    fn a_users_set_is_not_judged_against_table_2_9() {
        let t = check_tables(&CoefficientSet::published(), false);
        assert!(t.implied.is_none() && t.sigma_line.is_none());
    }
}
