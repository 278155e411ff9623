//! The `validate` run: quasi-static errors on single modules, virtual-work errors on the
//! multi-joint tables, parameter identification and model comparison; tables, files and plots.

use super::identify::{
    identify, predictions, standard_variants, Identified, BOOTSTRAP_METHOD, TENSION_LOSS_NAME,
};
use super::multi::{compare, ChainParams, TableComparison};
use super::single::{tension_errors, LengthErrors};
use crate::mechanics::{Coupling, Friction, ModuleDimensions};
use crate::modulus::data::{AveragedPoint, MultiJointTable};
use crate::modulus::error::Result;
use crate::modulus::invert::InversionModel;
use crate::modulus::report::{
    fit_modulus, geometry_table, surface_chart, FitModulusReport, ModuleUse, Rendered,
};
use crate::modulus::surface::{PolySurface, PUBLISHED_EQ_4_5};
use crate::modulus::synthetic::angle_for_surface;
use crate::output::{Cell, Format, Table};
use crate::plot::{Chart, Series};
use serde::Serialize;

/// The dissertation's maximum QS-vs-experiment tension errors (Section 4.3): (L, N).
pub const STATED_QS_MAX_ERROR: [(f64, f64); 3] = [(3.0, 0.10), (6.0, 0.13), (9.0, 0.28)];
/// Friction coefficients the dissertation assumes in Section 3.4.3's cases.
pub const ASSUMED_FRICTION: f64 = 0.25;
/// Modulus the dissertation assumes for its virtual-work studies.
pub const ASSUMED_MU: f64 = 0.91;

/// One virtual-work evaluation at assumed parameters.
#[derive(Debug, Clone, Serialize)]
pub struct AssumedComparison {
    /// The multi-joint coupling used.
    pub coupling: Coupling,
    /// True with the assumed friction ([`ASSUMED_FRICTION`] for μ_f and μ_R), false without.
    pub friction: bool,
    /// The comparison with every joint at [`ASSUMED_MU`], or why the model could not be solved.
    pub result: std::result::Result<TableComparison, super::multi::PredictionError>,
}

/// Everything `validate` computes.
#[derive(Debug, Clone, Serialize)]
pub struct ValidateReport {
    /// The `fit-modulus` identification on the single-module points.
    pub modulus: FitModulusReport,
    /// Quasi-static tension errors per joint length with the fitted μ(L, θ).
    pub qs_fitted: Vec<LengthErrors>,
    /// Quasi-static tension errors per joint length with the published Eq 4.5.
    pub qs_published: Vec<LengthErrors>,
    /// Per multi-joint table (by name): the virtual-work model at assumed parameters, with and
    /// without coupling and friction.
    pub assumed: Vec<(String, Vec<AssumedComparison>)>,
    /// Parameters identified from the multi-joint tables, one per model variant.
    pub identified: Vec<Identified>,
    /// Index into `identified` of the variant with the smallest BIC.
    pub best: usize,
    /// Things that did not work and make the run partial (non-convergence).
    pub failures: Vec<String>,
    /// Findings about the models or the published numbers (e.g. a surface giving μ ≤ 0).
    pub notes: Vec<String>,
    /// The module geometry each model comparison used: the single modules', then each table's.
    pub modules: Vec<ModuleUse>,
    /// The multi-joint tables compared (not serialised).
    #[serde(skip)]
    pub tables: Vec<MultiJointTable>,
    /// The single-module points compared (not serialised).
    #[serde(skip)]
    pub points: Vec<AveragedPoint>,
    /// How the modules are modelled (not serialised).
    #[serde(skip)]
    pub spec: InversionModel,
}

/// Most residual-bootstrap refits `validate --bootstrap` runs (each a full LM fit; 1000, the
/// default, takes seconds).
pub const MAX_BOOTSTRAP: usize = 100_000;

/// Refuses a `--bootstrap` count above [`MAX_BOOTSTRAP`].
pub fn check_bootstrap(
    refits: usize,
) -> std::result::Result<usize, crate::input::values::ValueError> {
    crate::input::values::count_at_most(
        "--bootstrap",
        refits,
        MAX_BOOTSTRAP,
        "refits; each is a full Levenberg–Marquardt fit",
    )
}

/// Runs every validation step; `bootstrap` resamples for the best variant.
pub fn validate(
    points: &[AveragedPoint],
    exclude_mm: &[f64],
    tables: &[MultiJointTable],
    spec: &InversionModel,
    bootstrap: usize,
    seed: u64,
) -> Result<ValidateReport> {
    let modulus = fit_modulus(points, exclude_mm, None, spec)?;
    let fitted = |l: f64, th: f64| modulus.fit.predict(l, th);
    let published = |l: f64, th: f64| PolySurface::EQ_4_5.eval(&PUBLISHED_EQ_4_5, l, th);
    let (qs_fitted, _) = tension_errors(points, &fitted, spec);
    let (qs_published, _) = tension_errors(points, &published, spec);
    let mut failures = Vec::new();
    let mut notes: Vec<String> = modulus.surface_note.iter().cloned().collect();
    for (what, groups) in [
        ("fitted surface", &qs_fitted),
        ("published Eq 4.5", &qs_published),
    ] {
        for g in groups.iter().filter(|g| !g.failures.is_empty()) {
            notes.push(format!(
                "the {what} cannot be used at L = {} mm for {} of {} points (first: {})",
                g.length_mm,
                g.failures.len(),
                g.failures.len() + g.points,
                g.failures[0]
            ));
        }
    }
    failures.extend(opposite_bends(tables));
    let mut assumed = Vec::new();
    for t in tables {
        let mut v = Vec::new();
        for coupling in [Coupling::Printed, Coupling::Uncoupled] {
            for friction in [false, true] {
                let params = ChainParams {
                    mu_per_joint: vec![ASSUMED_MU; t.joints],
                    friction: if friction {
                        Friction {
                            mu_f: ASSUMED_FRICTION,
                            mu_r: ASSUMED_FRICTION,
                            ..Friction::default()
                        }
                    } else {
                        Friction::none()
                    },
                    coupling,
                };
                let result = compare(t, &params);
                if let Err(e) = &result {
                    failures.push(e.to_string());
                }
                v.push(AssumedComparison {
                    coupling,
                    friction,
                    result,
                });
            }
        }
        assumed.push((t.name.clone(), v));
    }
    let mut identified: Vec<Identified> = standard_variants()
        .iter()
        .map(|v| identify(tables, v, 0, seed))
        .collect();
    failures.extend(identification_failures(&identified, tables));
    let best = identified
        .iter()
        .enumerate()
        .filter(|(_, i)| i.converged && i.bic.is_finite())
        .min_by(|a, b| a.1.bic.total_cmp(&b.1.bic))
        .map(|(k, _)| k)
        .unwrap_or(0);
    if bootstrap > 0 && identified[best].bic.is_finite() {
        let v = identified[best].variant.clone();
        identified[best] = identify(tables, &v, bootstrap, seed);
        if identified[best].bootstrap_failures > 0 {
            failures.push(format!(
                "{} of {bootstrap} bootstrap fits of '{}' did not converge",
                identified[best].bootstrap_failures, v.name
            ));
        }
    }
    let mut modules = modulus.modules.clone();
    modules.extend(tables.iter().map(|t| ModuleUse {
        modelled: t.name.clone(),
        module: t.module,
        lengths_mm: vec![t.length_mm],
        points: t.rows.len(),
    }));
    Ok(ValidateReport {
        modules,
        spec: *spec,
        modulus,
        qs_fitted,
        qs_published,
        assumed,
        identified,
        best,
        failures,
        notes,
        tables: tables.to_vec(),
        points: points.to_vec(),
    })
}

/// The tables' joints that bend the other way from the base joint (negative angles, as
/// summary.csv writes them), as failures: the virtual-work model bends every joint the
/// tendon's way and cannot explain them.
fn opposite_bends(tables: &[MultiJointTable]) -> Vec<String> {
    let mut failures = Vec::new();
    for t in tables {
        let opposite: Vec<usize> = (0..t.joints)
            .filter(|&j| {
                t.rows
                    .iter()
                    .any(|r| r.mean_deg().get(j).is_some_and(|v| *v < 0.0))
            })
            .collect();
        if !opposite.is_empty() {
            failures.push(format!(
                "{}: joint(s) {} bend the other way from the base joint (negative angles); the \
                 virtual-work model bends every joint the tendon's way and cannot explain them",
                t.name,
                opposite
                    .iter()
                    .map(|j| (j + 1).to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
    }
    failures
}

/// What the identified variants cannot claim, as failures: a variant with as many parameters as
/// fitted angles or more identifies nothing; one that did not converge; and a tension loss at or
/// above the smallest tension applied, which leaves the tendon slack there (a fitted number,
/// not a physical one).
fn identification_failures(identified: &[Identified], tables: &[MultiJointTable]) -> Vec<String> {
    let mut failures = Vec::new();
    for id in identified {
        if id.parameters >= id.observations {
            failures.push(format!(
                "'{}' has {} parameters for {} fitted angles: the data cannot identify it \
                 (no values, not ranked)",
                id.variant.name, id.parameters, id.observations
            ));
        }
        if !id.converged {
            failures.push(format!(
                "identification of '{}' did not converge: {}",
                id.variant.name, id.termination
            ));
        }
    }
    let least_tension_n = tables
        .iter()
        .flat_map(|t| t.rows.iter().map(|r| r.tension_n))
        .fold(f64::INFINITY, f64::min);
    for id in identified {
        for e in id
            .estimates
            .iter()
            .filter(|e| e.name.starts_with(TENSION_LOSS_NAME))
        {
            if e.value >= least_tension_n {
                failures.push(format!(
                    "'{}': identified {} = {:.3} N is not below the smallest tension applied, \
                     {least_tension_n:.3} N: the tendon would be slack there; not physical",
                    id.variant.name, TENSION_LOSS_NAME, e.value
                ));
            }
        }
    }
    failures
}

/// The closing line: the best-supported variant (or that none can be ranked) and the measured
/// case-to-case scatter per table (unknown with one case).
fn verdict(best: &Identified, scatter: &[f64]) -> String {
    if !best.bic.is_finite() {
        format!(
            "No variant can be ranked: none converged with fewer parameters than the {} \
             fitted angles.\n",
            best.observations
        )
    } else {
        format!(
        "Best-supported variant (smallest BIC): '{}' with {} parameters, rms {:.2}° (per table {}). \
         Case-to-case measurement scatter is {}, so a model explaining the data to the \
         measurement scatter would reach about that.\n",
        best.variant.name,
        best.parameters,
        best.rms_deg,
        best.per_table_rms_deg.iter().map(|(n, v)| format!("{n} {v:.2}°")).collect::<Vec<_>>().join(", "),
        scatter
            .iter()
            .map(|x| if x.is_finite() {
                format!("{x:.2} ° rms")
            } else {
                "unknown (one case)".to_string()
            })
            .collect::<Vec<_>>()
            .join(" / ")
    )
    }
}

fn qs_table(r: &ValidateReport) -> Table {
    let mut t = Table::new(
        "Quasi-static model vs single modules: tension error |T_model − T_applied| (N), with the \
         fitted μ(L, θ) and with the published Eq 4.5",
        &[
            "length_mm",
            "points_fitted_mu",
            "max_abs_tension_error_fitted_mu_n",
            "rms_tension_error_fitted_mu_n",
            "points_published_eq_4_5",
            "max_abs_tension_error_published_eq_4_5_n",
            "rms_tension_error_published_eq_4_5_n",
            "dissertation_max_abs_tension_error_n",
            "in_fit",
        ],
    );
    for (f, p) in r.qs_fitted.iter().zip(&r.qs_published) {
        let stated = STATED_QS_MAX_ERROR
            .iter()
            .find(|s| (s.0 - f.length_mm).abs() < 1e-9);
        let excluded = r
            .modulus
            .excluded_lengths_mm
            .iter()
            .any(|e| (e - f.length_mm).abs() < 1e-9);
        t.push(vec![
            Cell::num(f.length_mm, 1),
            f.points.to_string().into(),
            Cell::num(f.max_abs_error_n, 4),
            Cell::num(f.rms_error_n, 4),
            p.points.to_string().into(),
            Cell::num(p.max_abs_error_n, 4),
            Cell::num(p.rms_error_n, 4),
            stated
                .map(|s| Cell::num(s.1, 2))
                .unwrap_or_else(|| "".into()),
            (if excluded { "excluded" } else { "yes" }).into(),
        ]);
    }
    t
}

fn fmt_list(v: &[f64], d: usize) -> String {
    v.iter()
        .map(|x| format!("{x:.d$}"))
        .collect::<Vec<_>>()
        .join(" / ")
}

fn assumed_table(r: &ValidateReport) -> Table {
    let mut t = Table::new(
        format!("Virtual-work model at the assumed μ = {ASSUMED_MU} vs the multi-joint tables (angle errors, °)"),
        &[
            "table",
            "coupling",
            "friction",
            "rms_angle_error_deg",
            "per_joint_rms_angle_error_deg",
            "per_joint_mean_angle_error_deg",
            "base_to_tip_angle_ratio_measured",
            "base_to_tip_angle_ratio_model",
            "case_scatter_rms_deg",
        ],
    );
    for (name, v) in &r.assumed {
        for a in v {
            let fr = if a.friction {
                format!("μ_f = μ_R = {ASSUMED_FRICTION}")
            } else {
                "none".into()
            };
            match &a.result {
                Ok(c) => t.push(vec![
                    name.clone().into(),
                    a.coupling.name().into(),
                    fr.into(),
                    Cell::num(c.rms_deg, 2),
                    fmt_list(&c.per_joint_rms_deg, 2).into(),
                    fmt_list(&c.per_joint_bias_deg, 2).into(),
                    Cell::num(c.measured_base_to_tip, 2),
                    Cell::num(c.model_base_to_tip, 2),
                    Cell::num(c.case_scatter_rms_deg, 2),
                ]),
                Err(e) => t.push(vec![
                    name.clone().into(),
                    a.coupling.name().into(),
                    fr.into(),
                    e.to_string().into(),
                    "".into(),
                    "".into(),
                    "".into(),
                    "".into(),
                    "".into(),
                ]),
            }
        }
    }
    t
}

fn comparison_table(r: &ValidateReport) -> Table {
    let best_aic = r
        .identified
        .iter()
        .filter(|i| i.converged)
        .map(|i| i.aic)
        .fold(f64::INFINITY, f64::min);
    let best_bic = r
        .identified
        .iter()
        .filter(|i| i.converged)
        .map(|i| i.bic)
        .fold(f64::INFINITY, f64::min);
    let mut t = Table::new(
        "Model comparison on Tables 4.3–4.5 (case means; angles °)",
        &[
            "variant",
            "parameters",
            "rms_angle_error_deg",
            "max_abs_angle_error_deg",
            "per_table_rms_angle_error_deg",
            "aic",
            "delta_aic",
            "bic",
            "delta_bic",
            "converged",
        ],
    );
    for id in &r.identified {
        t.push(vec![
            id.variant.name.clone().into(),
            id.parameters.to_string().into(),
            Cell::num(id.rms_deg, 2),
            Cell::num(id.max_abs_deg, 2),
            id.per_table_rms_deg
                .iter()
                .map(|(_, v)| format!("{v:.2}"))
                .collect::<Vec<_>>()
                .join(" / ")
                .into(),
            Cell::num(id.aic, 1),
            Cell::num(id.aic - best_aic, 1),
            Cell::num(id.bic, 1),
            Cell::num(id.bic - best_bic, 1),
            id.converged.to_string().into(),
        ]);
    }
    t
}

fn estimates_table(r: &ValidateReport) -> Table {
    let mut t = Table::new(
        format!(
            "Identified parameters (95 % intervals: Jacobian; for the best variant also the {BOOTSTRAP_METHOD})"
        ),
        &[
            "variant",
            "parameter",
            "unit",
            "value",
            "std_error",
            "jacobian_ci95_low",
            "jacobian_ci95_high",
            "bootstrap_ci95_low",
            "bootstrap_ci95_high",
        ],
    );
    for id in &r.identified {
        for e in &id.estimates {
            let opt = |v: Option<f64>| v.map(|x| Cell::num(x, 4)).unwrap_or_else(|| "".into());
            t.push(vec![
                id.variant.name.clone().into(),
                e.name.clone().into(),
                e.unit.clone().into(),
                Cell::num(e.value, 4),
                Cell::num(e.std_error, 4),
                Cell::num(e.ci_low, 4),
                Cell::num(e.ci_high, 4),
                opt(e.boot_low),
                opt(e.boot_high),
            ]);
        }
    }
    t
}

/// Fig 4.5-like: bend angle vs tension per joint length, measured (case range as bars) and the
/// quasi-static model with the fitted μ(L, θ).
fn single_chart(r: &ValidateReport, spec: &InversionModel) -> Chart {
    let mut c = Chart::new(
        "Single modules: measured and quasi-static (fitted μ(L, θ))",
        "tendon tension (N)",
        "bend angle (°)",
    );
    // One series per (length, module): each curve is modelled with its points' own module.
    let mut groups: Vec<(f64, ModuleDimensions)> = Vec::new();
    for p in &r.points {
        if !groups.iter().any(|g| g.0 == p.length_mm && g.1 == p.module) {
            groups.push((p.length_mm, p.module));
        }
    }
    groups.sort_by(|a, b| a.0.total_cmp(&b.0));
    let several_modules = groups.iter().any(|g| g.1 != groups[0].1);
    for (i, &(l, module)) in groups.iter().enumerate() {
        let g: Vec<&AveragedPoint> = r
            .points
            .iter()
            .filter(|p| p.length_mm == l && p.module == module)
            .collect();
        let label = if several_modules {
            format!("{l} mm ({})", module.describe())
        } else {
            format!("{l} mm")
        };
        let pts = g.iter().map(|p| (p.tension_n, p.bend_deg)).collect();
        let bars = g
            .iter()
            .map(|p| {
                let lo = p.cases_deg.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = p
                    .cases_deg
                    .iter()
                    .copied()
                    .fold(f64::NEG_INFINITY, f64::max);
                (lo, hi)
            })
            .collect();
        c = c.with(Series::error_bars(
            format!("measured {label}"),
            pts,
            bars,
            i,
        ));
        let tmin = g.iter().map(|p| p.tension_n).fold(f64::INFINITY, f64::min);
        let tmax = g
            .iter()
            .map(|p| p.tension_n)
            .fold(f64::NEG_INFINITY, f64::max);
        // Where the surface gives μ ≤ 0 the model is undefined: no curve point there (the notes
        // say where the surface cannot be used), never a floored μ.
        let mu = |ll: f64, th: f64| {
            let m = r.modulus.fit.predict(ll, th);
            if m > 0.0 {
                m
            } else {
                f64::NAN
            }
        };
        let curve: Vec<(f64, f64)> = (0..=30)
            .map(|k| tmin + (tmax - tmin) * k as f64 / 30.0)
            .filter_map(|t| {
                angle_for_surface(spec, &module, l, t, &mu)
                    .ok()
                    .map(|th| (t, th.to_degrees()))
            })
            .collect();
        c = c.with(Series::line(format!("quasi-static {label}"), curve, i));
    }
    c
}

/// Fig 4.7-like: per table, measured joint angles (case range as bars) with the printed model at
/// μ = 0.91 (dashed) and the best identified variant (solid).
fn multi_chart(r: &ValidateReport, t: usize) -> Chart {
    let table = &r.tables[t];
    let best = &r.identified[r.best];
    let mut c = Chart::new(
        format!(
            "{}: {} × {} mm joints",
            table.name, table.joints, table.length_mm
        ),
        "tendon tension (N)",
        "bend angle (°)",
    );
    let stated = r.assumed[t]
        .1
        .iter()
        .find(|a| a.coupling == Coupling::Printed && !a.friction);
    let best_pred = predictions(best, &r.tables)
        .into_iter()
        .nth(t)
        .and_then(|p| p.ok());
    for j in 0..table.joints {
        let pts = table
            .rows
            .iter()
            .map(|row| (row.tension_n, row.mean_deg()[j]))
            .collect();
        let bars = table
            .rows
            .iter()
            .map(|row| {
                let v: Vec<f64> = row.cases_deg.iter().map(|c| c[j]).collect();
                (
                    v.iter().copied().fold(f64::INFINITY, f64::min),
                    v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                )
            })
            .collect();
        c = c.with(Series::error_bars(
            format!("joint {} measured", j + 1),
            pts,
            bars,
            j,
        ));
        if let Some(Ok(s)) = stated.map(|a| &a.result) {
            let line = table
                .rows
                .iter()
                .zip(&s.model_deg)
                .map(|(row, m)| (row.tension_n, m[j]))
                .collect();
            c = c.with(Series::dashed(
                format!("joint {} printed, μ 0.91", j + 1),
                line,
                j,
            ));
        }
        if let Some(p) = &best_pred {
            let line = table
                .rows
                .iter()
                .zip(p)
                .map(|(row, m)| (row.tension_n, m[j]))
                .collect();
            c = c.with(Series::line(
                format!("joint {} {}", j + 1, best.variant.name),
                line,
                j,
            ));
        }
    }
    c
}

/// Renders the report.
pub fn render(r: &ValidateReport, source: &str, format: Format) -> Rendered {
    let spec = r.spec;
    let geometry = geometry_table(&r.modules);
    let tables = [
        qs_table(r),
        assumed_table(r),
        comparison_table(r),
        estimates_table(r),
    ];
    let best = &r.identified[r.best];
    let scatter: Vec<f64> = r
        .assumed
        .iter()
        .filter_map(|(_, v)| {
            v.first()
                .and_then(|a| a.result.as_ref().ok())
                .map(|c| c.case_scatter_rms_deg)
        })
        .collect();
    let mut terminal = format!(
        "validate: single modules from {source}; multi-joint tables: {}\n\n",
        r.tables
            .iter()
            .map(|t| t.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    );
    terminal.push_str(&geometry.render(format));
    terminal.push('\n');
    for t in &tables {
        terminal.push_str(&t.render(format));
        terminal.push('\n');
    }
    let verdict = verdict(best, &scatter);
    terminal.push_str(&verdict);
    for n in &r.notes {
        terminal.push_str(&format!("note: {n}\n"));
    }
    for f in &r.failures {
        terminal.push_str(&format!("failure: {f}\n"));
    }
    let mut md = format!("# validate\n\nSingle modules: {source}\n\n");
    md.push_str(&geometry.render(Format::Markdown));
    md.push('\n');
    for t in &tables {
        md.push_str(&t.render(Format::Markdown));
        md.push('\n');
    }
    md.push_str(&verdict);
    for n in &r.notes {
        md.push_str(&format!("\n- note: {n}"));
    }
    for f in &r.failures {
        md.push_str(&format!("\n- failure: {f}"));
    }
    md.push('\n');
    let mut files = vec![
        (
            "qs-validation.csv".to_string(),
            tables[0].render(Format::Csv).into_bytes(),
        ),
        (
            "vw-assumed.csv".to_string(),
            tables[1].render(Format::Csv).into_bytes(),
        ),
        (
            "model-comparison.csv".to_string(),
            tables[2].render(Format::Csv).into_bytes(),
        ),
        (
            "identified-parameters.csv".to_string(),
            tables[3].render(Format::Csv).into_bytes(),
        ),
        (
            "module-geometry.csv".to_string(),
            geometry.render(Format::Csv).into_bytes(),
        ),
        ("validate.md".to_string(), md.into_bytes()),
        (
            "validate.json".to_string(),
            serde_json::to_vec_pretty(r).unwrap_or_default(),
        ),
    ];
    let mut charts = vec![
        ("fig-4.5-single-modules".to_string(), single_chart(r, &spec)),
        ("mu-surface".to_string(), surface_chart(&r.modulus)),
    ];
    for t in 0..r.tables.len() {
        let stem = format!(
            "fig-4.7-{}",
            r.tables[t]
                .name
                .to_lowercase()
                .replace([' ', '/', '\\'], "-")
        );
        charts.push((stem, multi_chart(r, t)));
    }
    for (stem, chart) in charts {
        if let (Ok(svg), Ok(png)) = (chart.to_svg(), chart.to_png()) {
            files.push((format!("{stem}.svg"), svg.into_bytes()));
            files.push((format!("{stem}.png"), png));
        }
    }
    Rendered { terminal, files }
}
