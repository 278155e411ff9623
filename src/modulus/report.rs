//! The `fit-modulus` run: invert, fit, compare with the published Eq 4.5, and render tables,
//! CSV files and the μ-surface plot.

use super::data::AveragedPoint;
use super::error::{ModulusError, Result};
use super::invert::{invert_points, InversionModel, ModulusPoint, Unexplained};
use super::surface::{
    candidate_fits, fit_supported, rounding_sensitivity, PolySurface, SurfaceFit, PUBLISHED_EQ_4_5,
};
use crate::mechanics::ModuleDimensions;
use crate::output::{Cell, Format, Table};
use crate::plot::{Chart, Series};
use serde::Serialize;

/// A module geometry the models used, and for what.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModuleUse {
    /// What was modelled with it: "single modules", or a multi-joint table's name.
    pub modelled: String,
    /// The module geometry.
    pub module: ModuleDimensions,
    /// Joint lengths modelled with it (mm).
    pub lengths_mm: Vec<f64>,
    /// Case-averaged points (single modules) or table rows.
    pub points: usize,
}

/// The distinct modules of single-module points, with their lengths and point counts.
pub fn module_uses(points: &[AveragedPoint]) -> Vec<ModuleUse> {
    let mut out: Vec<ModuleUse> = Vec::new();
    for p in points {
        match out.iter_mut().find(|u| u.module == p.module) {
            Some(u) => {
                u.points += 1;
                if !u.lengths_mm.contains(&p.length_mm) {
                    u.lengths_mm.push(p.length_mm);
                }
            }
            None => out.push(ModuleUse {
                modelled: "single modules".into(),
                module: p.module,
                lengths_mm: vec![p.length_mm],
                points: 1,
            }),
        }
    }
    for u in &mut out {
        u.lengths_mm.sort_by(f64::total_cmp);
    }
    out
}

/// The module geometry the models used (what the report states).
pub fn geometry_table(uses: &[ModuleUse]) -> Table {
    let mut t = Table::new(
        "Module geometry modelled (l₁ = l₂ = L/2)",
        &[
            "modelled",
            "joint_lengths_mm",
            "points",
            "vertebra_length_mm",
            "vertebra_diameter_mm",
            "tube_outer_diameter_mm",
            "tendon_offset_mm",
            "geometry_source",
        ],
    );
    for u in uses {
        t.push(vec![
            u.modelled.clone().into(),
            u.lengths_mm
                .iter()
                .map(|l| l.to_string())
                .collect::<Vec<_>>()
                .join(" / ")
                .into(),
            u.points.to_string().into(),
            Cell::num(u.module.vertebra_length_mm, 3),
            Cell::num(u.module.vertebra_diameter_mm, 3),
            Cell::num(u.module.tube_outer_diameter_mm, 3),
            Cell::num(u.module.tendon_offset_mm, 3),
            (if u.module.is_nominal() {
                "Table 2.2 (nominal)"
            } else {
                "the dataset's own"
            })
            .into(),
        ]);
    }
    t
}

/// Fit statistics the dissertation states for Eq 4.5 (Section 4.3).
pub const STATED_FIT: [(&str, f64); 4] = [
    ("SSE", 1.5e-3),
    ("R²", 0.99),
    ("adjusted R²", 0.97),
    ("RMSE", 10.0e-3),
];
/// μ_exp per length as the dissertation states it: (L, min, max, mean, SD).
pub const STATED_MU_EXP: [(f64, f64, f64, f64, f64); 4] = [
    (3.0, 0.21, 0.31, 0.26, 0.04),
    (6.0, 0.20, 0.34, 0.27, 0.05),
    (9.0, 0.21, 0.36, 0.29, 0.05),
    (12.0, 0.27, 0.44, 0.35, 0.05),
];

/// μ_exp statistics of one joint length.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LengthSummary {
    /// Joint length L (mm).
    pub length_mm: f64,
    /// Explained points at this length.
    pub points: usize,
    /// Smallest μ_exp (N/mm²).
    pub mu_min: f64,
    /// Largest μ_exp (N/mm²).
    pub mu_max: f64,
    /// Mean μ_exp (N/mm²).
    pub mu_mean: f64,
    /// Sample standard deviation of μ_exp (N/mm²; NaN for a single point).
    pub mu_sd: f64,
    /// Smallest case-averaged bend angle (°).
    pub theta_min_deg: f64,
    /// Largest case-averaged bend angle (°).
    pub theta_max_deg: f64,
    /// The published Eq 4.5 over this length's angles: min and max.
    pub published_min: f64,
    /// Largest value of the published Eq 4.5 over this length's angles (N/mm²).
    pub published_max: f64,
    /// Rounding sensitivity of Eq 4.5 at this length's mid angle: worst case and 1σ.
    pub rounding_worst: f64,
    /// Eq 4.5's rounding sensitivity at the mid angle as one standard deviation (N/mm²).
    pub rounding_sd: f64,
    /// True when this length was left out of the fit (`--exclude-length-mm`).
    pub excluded: bool,
}

/// Everything `fit-modulus` computes.
#[derive(Debug, Clone, Serialize)]
pub struct FitModulusReport {
    /// Points with their μ_exp, at every length (excluded ones too).
    pub points: Vec<ModulusPoint>,
    /// Points no modulus explains, with the reason.
    pub unexplained: Vec<Unexplained>,
    /// The module geometry each point was modelled with.
    pub modules: Vec<ModuleUse>,
    /// Joint lengths left out of the fit (mm).
    pub excluded_lengths_mm: Vec<f64>,
    /// μ_exp statistics per joint length, shortest first.
    pub lengths: Vec<LengthSummary>,
    /// The reported surface: Eq 4.5's poly24, or the highest-order surface the data support.
    pub fit: SurfaceFit,
    /// Why the reported surface is not Eq 4.5's poly24, when it is not.
    pub surface_note: Option<String>,
    /// Every identifiable surface up to order (2, 4), best leave-one-out RMS first.
    pub candidates: Vec<SurfaceFit>,
    /// SSE and RMSE of the fitted surface on held-out points, when given.
    pub validation: Option<(usize, f64, f64)>,
    /// How many of the `--validation` points are also fitted points (same L, T and θ): those
    /// are not held out.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub validation_fitted: Option<usize>,
    /// What the validation score cannot claim: points that were fitted, points outside the
    /// fitted lengths (the surface extrapolated).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub validation_notes: Vec<String>,
    /// Joint lengths whose μ_exp is an order of magnitude from the other lengths' (see
    /// [`length_outliers`]): tensions in another unit, another tube, a wrong length.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub length_notes: Vec<String>,
    /// SSE and RMSE of the published coefficients on the fitted points.
    pub published_sse: f64,
    /// RMSE of the published coefficients on the fitted points (N/mm²).
    pub published_rmse: f64,
}

impl FitModulusReport {
    /// The candidate the data support best (smallest leave-one-out RMS).
    pub fn best(&self) -> Option<&SurfaceFit> {
        self.candidates.first()
    }
}

fn sd(v: &[f64]) -> f64 {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
}

/// A joint length whose mean μ_exp is more than this factor above or below the median of the
/// lengths' means is named. μ is one tube material's modulus: the dissertation's four
/// lengths agree within 1.4× (0.26–0.36 N/mm²), while tensions typed in grams instead of
/// newtons make a length's μ_exp about 100× the others'.
pub const LENGTH_OUTLIER_FACTOR: f64 = 5.0;

/// What every note of [`length_outliers`] starts with.
pub const LENGTH_OUTLIER_PREFIX: &str = "μ_exp at L =";

/// Notes for the lengths whose mean μ_exp differs from the median of all lengths' means by
/// more than [`LENGTH_OUTLIER_FACTOR`] (the lower middle one for an even count, so that one
/// outlier among three or two among four do not move it off the good lengths); needs three
/// lengths or more.
pub fn length_outliers(lengths: &[LengthSummary]) -> Vec<String> {
    let mut means: Vec<f64> = lengths
        .iter()
        .map(|l| l.mu_mean)
        .filter(|m| m.is_finite() && *m > 0.0)
        .collect();
    if means.len() < 3 {
        return Vec::new();
    }
    means.sort_by(f64::total_cmp);
    let median = means[(means.len() - 1) / 2];
    let mut notes = Vec::new();
    for l in lengths
        .iter()
        .filter(|l| l.mu_mean.is_finite() && l.mu_mean > 0.0)
    {
        let ratio = l.mu_mean / median;
        if !(1.0 / LENGTH_OUTLIER_FACTOR..=LENGTH_OUTLIER_FACTOR).contains(&ratio) {
            notes.push(format!(
                "{LENGTH_OUTLIER_PREFIX} {} mm: mean {:.4} N/mm², {ratio:.3}× the lengths' median {median:.4} N/mm² — one tube material has one modulus: are this length's tensions in another unit (grams give ≈ 102×), its tube another material or its length_mm wrong?",
                l.length_mm, l.mu_mean
            ));
        }
    }
    notes
}

/// Runs the identification on case-averaged points.
pub fn fit_modulus(
    points: &[AveragedPoint],
    exclude_mm: &[f64],
    validation: Option<&[AveragedPoint]>,
    spec: &InversionModel,
) -> Result<FitModulusReport> {
    let (all, unexplained) = invert_points(points, spec);
    let is_excluded = |l: f64| exclude_mm.iter().any(|e| (e - l).abs() < 1e-9);
    let used: Vec<ModulusPoint> = all
        .iter()
        .filter(|p| !is_excluded(p.length_mm))
        .cloned()
        .collect();
    if used.is_empty() {
        return Err(ModulusError::NotIdentifiable(format!(
            "no points left to fit ({} explained, lengths {:?} mm excluded)",
            all.len(),
            exclude_mm
        )));
    }
    let (fit, surface_note) = fit_supported(&used)?;
    let candidates = candidate_fits(&used);
    let mut lengths = Vec::new();
    let mut ls: Vec<f64> = all.iter().map(|p| p.length_mm).collect();
    ls.sort_by(f64::total_cmp);
    ls.dedup();
    for l in ls {
        let g: Vec<&ModulusPoint> = all.iter().filter(|p| p.length_mm == l).collect();
        let mus: Vec<f64> = g.iter().map(|p| p.mu_exp).collect();
        let ths: Vec<f64> = g.iter().map(|p| p.bend_deg).collect();
        let pubs: Vec<f64> = g
            .iter()
            .map(|p| PolySurface::EQ_4_5.eval(&PUBLISHED_EQ_4_5, l, p.theta_rad()))
            .collect();
        let (tmin, tmax) = (
            ths.iter().copied().fold(f64::INFINITY, f64::min),
            ths.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        );
        let (rw, rs) = rounding_sensitivity(l, (0.5 * (tmin + tmax)).to_radians());
        lengths.push(LengthSummary {
            length_mm: l,
            points: g.len(),
            mu_min: mus.iter().copied().fold(f64::INFINITY, f64::min),
            mu_max: mus.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            mu_mean: mus.iter().sum::<f64>() / mus.len() as f64,
            mu_sd: if mus.len() > 1 { sd(&mus) } else { f64::NAN },
            theta_min_deg: tmin,
            theta_max_deg: tmax,
            published_min: pubs.iter().copied().fold(f64::INFINITY, f64::min),
            published_max: pubs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            rounding_worst: rw,
            rounding_sd: rs,
            excluded: is_excluded(l),
        });
    }
    let (validation, validation_fitted, validation_notes) = match validation {
        Some(v) => score_validation(&fit, &used, v, spec),
        None => (None, None, Vec::new()),
    };
    let published_sse: f64 = used
        .iter()
        .map(|p| {
            (PolySurface::EQ_4_5.eval(&PUBLISHED_EQ_4_5, p.length_mm, p.theta_rad()) - p.mu_exp)
                .powi(2)
        })
        .sum();
    Ok(FitModulusReport {
        published_rmse: (published_sse / used.len() as f64).sqrt(),
        published_sse,
        points: all,
        unexplained,
        modules: module_uses(points),
        excluded_lengths_mm: exclude_mm.to_vec(),
        length_notes: length_outliers(&lengths),
        lengths,
        fit,
        surface_note,
        candidates,
        validation,
        validation_fitted,
        validation_notes,
    })
}

/// The fitted surface's score on the `--validation` points `v`: (points, SSE, RMSE), how many of
/// them are fitted points (`used`) too, and notes on what the score cannot claim (fitted points
/// are not held out; points outside the fitted lengths are extrapolated).
#[allow(clippy::type_complexity)]
fn score_validation(
    fit: &SurfaceFit,
    used: &[ModulusPoint],
    v: &[AveragedPoint],
    spec: &InversionModel,
) -> (Option<(usize, f64, f64)>, Option<usize>, Vec<String>) {
    let mut validation_notes = Vec::new();
    let (vp, _) = invert_points(v, spec);
    let sse: f64 = vp
        .iter()
        .map(|p| (fit.predict(p.length_mm, p.theta_rad()) - p.mu_exp).powi(2))
        .sum();
    let same = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(1.0);
    let fitted = vp
        .iter()
        .filter(|p| {
            used.iter().any(|u| {
                same(u.length_mm, p.length_mm)
                    && same(u.tension_n, p.tension_n)
                    && same(u.bend_deg, p.bend_deg)
            })
        })
        .count();
    if fitted > 0 {
        validation_notes.push(format!(
            "{fitted} of the {} validation points are fitted points too (same L, T and \
             θ): SSE_val is not a held-out score",
            vp.len()
        ));
    }
    let (lo, hi) = used
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), u| {
            (a.min(u.length_mm), b.max(u.length_mm))
        });
    let outside = vp
        .iter()
        .filter(|p| p.length_mm < lo - 1e-9 || p.length_mm > hi + 1e-9)
        .count();
    if outside > 0 {
        validation_notes.push(format!(
            "{outside} of the {} validation points lie outside the fitted lengths \
             {lo}–{hi} mm: the surface is extrapolated there",
            vp.len()
        ));
    }
    (
        Some((vp.len(), sse, (sse / vp.len().max(1) as f64).sqrt())),
        Some(fitted),
        validation_notes,
    )
}

/// Terminal text and the files to write.
pub struct Rendered {
    /// The summary printed on the terminal.
    pub terminal: String,
    /// Files to write: (name in the output folder, contents).
    pub files: Vec<(String, Vec<u8>)>,
}

impl Rendered {
    /// What stdout shows: with `json` the file named `json_file` (the report as JSON), else
    /// the terminal summary.
    pub fn stdout(&self, json: bool, json_file: &str) -> String {
        match self.files.iter().find(|(n, _)| n == json_file) {
            Some((_, bytes)) if json => String::from_utf8_lossy(bytes).into_owned(),
            _ => self.terminal.clone(),
        }
    }

    /// Writes every file into `out` (its earlier results removed first with `--force`).
    pub fn write_to(
        &self,
        out: &crate::output::OutDir,
    ) -> std::result::Result<(), crate::output::OutputError> {
        out.replace_files(self.files.iter().map(|(n, b)| (n, b)))
    }
}

/// Unit of the coefficient p_nm of Lⁿθᵐ (L in mm, θ in rad, μ in N/mm²).
pub fn coefficient_unit(n: u32, m: u32) -> String {
    let pow = |sym: &str, k: u32| match k {
        0 => String::new(),
        1 => sym.to_string(),
        k => format!("{sym}^{k}"),
    };
    let den: Vec<String> = [pow("mm", n), pow("rad", m)]
        .into_iter()
        .filter(|s| !s.is_empty())
        .collect();
    if den.is_empty() {
        "N/mm²".into()
    } else {
        format!("N/mm² per {}", den.join("·"))
    }
}

/// Coefficient table of a fit, with the published values beside Eq 4.5's. Each row's values are
/// in its `unit`.
pub fn coefficient_table(fit: &SurfaceFit) -> Table {
    let mut t = Table::new(
        format!("{} coefficients (L in mm, θ in rad)", fit.surface.name()),
        &["coefficient", "unit", "fitted", "std_error", "published"],
    );
    let published = fit.surface == PolySurface::EQ_4_5;
    for (i, (c, (n, m))) in fit.coefficients.iter().zip(fit.surface.terms()).enumerate() {
        t.push(vec![
            c.name.clone().into(),
            coefficient_unit(n, m).into(),
            Cell::num(c.value, 5),
            Cell::num(c.std_error, 5),
            if published {
                Cell::num(PUBLISHED_EQ_4_5[i], 2)
            } else {
                "".into()
            },
        ]);
    }
    t
}

/// Statistics of the reported fit, with the dissertation's stated values beside a poly24 fit
/// (they describe Eq 4.5's poly24 only). Each row's values are in its `unit` (μ in N/mm²).
pub fn statistics_table(r: &FitModulusReport) -> Table {
    let f = &r.fit;
    let eq_4_5 = f.surface == PolySurface::EQ_4_5;
    let mut t = Table::new(
        if eq_4_5 {
            "Eq 4.5 surface fit statistics".to_string()
        } else {
            format!(
                "{} surface fit statistics (not Eq 4.5's poly24: the dissertation's values do not apply)",
                f.surface.name()
            )
        },
        &[
            "statistic",
            "unit",
            "tendon_bench_value",
            "dissertation_value",
        ],
    );
    let stated = |k: &str| {
        STATED_FIT
            .iter()
            .find(|s| s.0 == k && eq_4_5)
            .map(|s| Cell::num(s.1, 4))
            .unwrap_or_else(|| "".into())
    };
    const MU2: &str = "(N/mm²)²";
    const MU: &str = "N/mm²";
    let mut row = |name: String, unit: &str, value: Cell, paper: Cell| {
        t.push(vec![name.into(), unit.into(), value, paper]);
    };
    row(
        "points / terms".into(),
        "count",
        format!("{} / {}", f.n_points, f.surface.terms().len()).into(),
        (if eq_4_5 { "21 / 12" } else { "" }).into(),
    );
    row("SSE".into(), MU2, Cell::num(f.sse, 6), stated("SSE"));
    row("R²".into(), "1", Cell::num(f.r_squared, 4), stated("R²"));
    row(
        "adjusted R²".into(),
        "1",
        Cell::num(f.adj_r_squared, 4),
        stated("adjusted R²"),
    );
    row("RMSE".into(), MU, Cell::num(f.rmse, 5), stated("RMSE"));
    row(
        "condition number (scaled design)".into(),
        "1",
        Cell::num(f.condition_number, 1),
        "".into(),
    );
    row(
        "leave-one-out SSE".into(),
        MU2,
        Cell::num(f.loo_sse, 6),
        "".into(),
    );
    row(
        "leave-one-out RMSE".into(),
        MU,
        Cell::num(f.loo_rmse, 5),
        "".into(),
    );
    if let Some((n, sse, rmse)) = r.validation {
        let held_out = match r.validation_fitted {
            Some(f) if f > 0 => format!("SSE_val ({n} points, {f} of them fitted: not held out)"),
            _ => format!("held-out SSE_val ({n} points)"),
        };
        row(held_out, MU2, Cell::num(sse, 6), Cell::num(10.2e-3, 4));
        let not_held_out = r.validation_fitted.is_some_and(|f| f > 0);
        row(
            if not_held_out {
                "RMSE_val (not held out)".into()
            } else {
                "held-out RMSE_val".into()
            },
            MU,
            Cell::num(rmse, 5),
            Cell::num(19.1e-3, 4),
        );
    }
    row(
        "published Eq 4.5 on these points: SSE".into(),
        MU2,
        Cell::num(r.published_sse, 6),
        "".into(),
    );
    row(
        "published Eq 4.5 on these points: RMS".into(),
        MU,
        Cell::num(r.published_rmse, 5),
        "".into(),
    );
    t
}

/// μ_exp statistics per joint length beside the dissertation's stated values, the published
/// Eq 4.5's range and its rounding sensitivity.
pub fn lengths_table(r: &FitModulusReport) -> Table {
    let mut t = Table::new(
        "μ_exp per joint length (N/mm²), with the published Eq 4.5 and its rounding sensitivity",
        &[
            "length_mm",
            "points",
            "theta_range_deg",
            "mu_exp_range_n_per_mm2",
            "mu_exp_mean_n_per_mm2",
            "mu_exp_sd_n_per_mm2",
            "dissertation_mu_exp_range_n_per_mm2",
            "dissertation_mu_exp_mean_n_per_mm2",
            "dissertation_mu_exp_sd_n_per_mm2",
            "published_eq_4_5_mu_range_n_per_mm2",
            "eq_4_5_rounding_worst_n_per_mm2",
            "eq_4_5_rounding_sd_n_per_mm2",
            "in_fit",
        ],
    );
    for l in &r.lengths {
        let st = STATED_MU_EXP
            .iter()
            .find(|s| (s.0 - l.length_mm).abs() < 1e-9);
        t.push(vec![
            Cell::num(l.length_mm, 1),
            l.points.to_string().into(),
            format!("{:.2}–{:.2}", l.theta_min_deg, l.theta_max_deg).into(),
            format!("{:.3}–{:.3}", l.mu_min, l.mu_max).into(),
            Cell::num(l.mu_mean, 3),
            Cell::num(l.mu_sd, 3),
            st.map(|s| format!("{:.2}–{:.2}", s.1, s.2))
                .unwrap_or_default()
                .into(),
            st.map(|s| Cell::num(s.3, 2)).unwrap_or_else(|| "".into()),
            st.map(|s| Cell::num(s.4, 2)).unwrap_or_else(|| "".into()),
            format!("{:.3}–{:.3}", l.published_min, l.published_max).into(),
            Cell::num(l.rounding_worst, 3),
            Cell::num(l.rounding_sd, 3),
            (if l.excluded { "excluded" } else { "yes" }).into(),
        ]);
    }
    t
}

/// The candidate surfaces with their fit statistics (best leave-one-out RMSE first).
pub fn candidates_table(r: &FitModulusReport) -> Table {
    let mut t = Table::new(
        "Surfaces the data support (best leave-one-out RMSE first)",
        &[
            "surface",
            "terms",
            "sse_n2_per_mm4",
            "adj_r_squared",
            "rmse_n_per_mm2",
            "loo_rmse_n_per_mm2",
            "condition_number",
        ],
    );
    for f in &r.candidates {
        t.push(vec![
            f.surface.name().into(),
            f.surface.terms().len().to_string().into(),
            Cell::num(f.sse, 6),
            Cell::num(f.adj_r_squared, 4),
            Cell::num(f.rmse, 5),
            Cell::num(f.loo_rmse, 5),
            Cell::num(f.condition_number, 1),
        ]);
    }
    t
}

/// Every single-module point: μ_exp and the fitted μ for explained ones, the reason for
/// unexplained ones.
pub fn points_table(r: &FitModulusReport) -> Table {
    let mut t = Table::new(
        "Single-module points",
        &[
            "length_mm",
            "tension_n",
            "bend_deg",
            "mu_exp_n_per_mm2",
            "fitted_mu_n_per_mm2",
            "status",
        ],
    );
    for p in &r.points {
        t.push(vec![
            Cell::num(p.length_mm, 2),
            Cell::num(p.tension_n, 3),
            Cell::num(p.bend_deg, 3),
            Cell::num(p.mu_exp, 5),
            Cell::num(r.fit.predict(p.length_mm, p.theta_rad()), 5),
            "explained".into(),
        ]);
    }
    for u in &r.unexplained {
        t.push(vec![
            Cell::num(u.length_mm, 2),
            Cell::num(u.tension_n, 3),
            Cell::num(u.bend_deg, 3),
            Cell::num(f64::NAN, 0),
            Cell::num(f64::NAN, 0),
            format!("unexplained: {}", u.reason).into(),
        ]);
    }
    t
}

/// μ(θ) per joint length: μ_exp points, the fitted surface and the published Eq 4.5.
pub fn surface_chart(r: &FitModulusReport) -> Chart {
    let mut c = Chart::new(
        "Equivalent shear modulus μ_est,eq(L, θ) (Eq 4.5)",
        "bend angle θ (°)",
        "μ (N/mm²)",
    );
    for (i, l) in r.lengths.iter().enumerate() {
        let pts: Vec<(f64, f64)> = r
            .points
            .iter()
            .filter(|p| p.length_mm == l.length_mm)
            .map(|p| (p.bend_deg, p.mu_exp))
            .collect();
        c = c.with(Series::points(
            format!(
                "μ_exp, {} mm{}",
                l.length_mm,
                if l.excluded { " (excluded)" } else { "" }
            ),
            pts,
            i,
        ));
        if !l.excluded {
            let curve: Vec<(f64, f64)> = (0..=40)
                .map(|k| l.theta_min_deg + (l.theta_max_deg - l.theta_min_deg) * k as f64 / 40.0)
                .map(|d| (d, r.fit.predict(l.length_mm, d.to_radians())))
                .collect();
            c = c.with(Series::line(
                format!("fitted, {} mm", l.length_mm),
                curve,
                i,
            ));
            let publ: Vec<(f64, f64)> = (0..=40)
                .map(|k| l.theta_min_deg + (l.theta_max_deg - l.theta_min_deg) * k as f64 / 40.0)
                .map(|d| {
                    (
                        d,
                        PolySurface::EQ_4_5.eval(&PUBLISHED_EQ_4_5, l.length_mm, d.to_radians()),
                    )
                })
                .collect();
            c = c.with(Series::dashed(
                format!("published Eq 4.5, {} mm", l.length_mm),
                publ,
                i,
            ));
        }
    }
    c
}

/// Renders the report: terminal summary in `format`, and the CSV/Markdown/JSON/plot files.
pub fn render(r: &FitModulusReport, source: &str, skipped: &[String], format: Format) -> Rendered {
    let tables = [
        statistics_table(r),
        coefficient_table(&r.fit),
        lengths_table(r),
        candidates_table(r),
    ];
    let geometry = geometry_table(&r.modules);
    let mut terminal = format!("fit-modulus on {source}\n");
    terminal.push_str(&format!(
        "{} points explained, {} unexplained; lengths excluded from the fit: {:?} mm\n",
        r.points.len(),
        r.unexplained.len(),
        r.excluded_lengths_mm
    ));
    for u in &r.modules {
        terminal.push_str(&format!(
            "module geometry modelled for L = {} mm: {}\n",
            u.lengths_mm
                .iter()
                .map(|l| l.to_string())
                .collect::<Vec<_>>()
                .join(", "),
            u.module.describe()
        ));
    }
    terminal.push('\n');
    for t in &tables {
        terminal.push_str(&t.render(format));
        terminal.push('\n');
    }
    if let Some(n) = &r.surface_note {
        terminal.push_str(&format!("note: {n}\n"));
    }
    for n in &r.validation_notes {
        terminal.push_str(&format!("note: {n}\n"));
    }
    for n in &r.length_notes {
        terminal.push_str(&format!("warning: {n}\n"));
    }
    if let Some(b) = r.best() {
        terminal.push_str(&format!(
            "The data support {} best (leave-one-out RMSE {:.5}, adjusted R² {:.4}); the reported {} has leave-one-out RMSE {:.5}.\n",
            b.surface.name(),
            b.loo_rmse,
            b.adj_r_squared,
            r.fit.surface.name(),
            r.fit.loo_rmse
        ));
    }
    for w in &r.fit.warnings {
        terminal.push_str(&format!("warning: {w}\n"));
    }
    for u in &r.unexplained {
        terminal.push_str(&format!(
            "unexplained: L {} mm, T {} N, θ {}°: {}\n",
            u.length_mm, u.tension_n, u.bend_deg, u.reason
        ));
    }
    for s in skipped {
        terminal.push_str(&format!("{s}\n"));
    }
    let mut md = format!("# fit-modulus\n\nInput: {source}\n\n");
    if let Some(n) = &r.surface_note {
        md.push_str(&format!("Note: {n}\n\n"));
    }
    for n in &r.validation_notes {
        md.push_str(&format!("Note: {n}\n\n"));
    }
    for n in &r.length_notes {
        md.push_str(&format!("**Warning:** {n}\n\n"));
    }
    md.push_str(&geometry.render(Format::Markdown));
    md.push('\n');
    for t in &tables {
        md.push_str(&t.render(Format::Markdown));
        md.push('\n');
    }
    let mut files = vec![
        (
            "fit-statistics.csv".to_string(),
            tables[0].render(Format::Csv).into_bytes(),
        ),
        (
            "coefficients.csv".to_string(),
            tables[1].render(Format::Csv).into_bytes(),
        ),
        (
            "lengths.csv".to_string(),
            tables[2].render(Format::Csv).into_bytes(),
        ),
        (
            "surfaces.csv".to_string(),
            tables[3].render(Format::Csv).into_bytes(),
        ),
        (
            "points.csv".to_string(),
            points_table(r).render(Format::Csv).into_bytes(),
        ),
        (
            "module-geometry.csv".to_string(),
            geometry.render(Format::Csv).into_bytes(),
        ),
        ("fit-modulus.md".to_string(), md.into_bytes()),
        (
            "fit-modulus.json".to_string(),
            serde_json::to_vec_pretty(r).unwrap_or_default(),
        ),
    ];
    let chart = surface_chart(r);
    if let (Ok(svg), Ok(png)) = (chart.to_svg(), chart.to_png()) {
        files.push(("mu-surface.svg".into(), svg.into_bytes()));
        files.push(("mu-surface.png".into(), png));
    }
    Rendered { terminal, files }
}
