//! General linear model with sum-to-zero effect coding, fitted by least squares via QR, and its
//! ANOVA — what Minitab's "Fit General Linear Model" reports for main-effects models, which is
//! how Eqs 2.7–2.11 and Table 2.9 were made (§2.7.3).
//!
//! # Model and coding
//! y = μ + Σ_f α_f(level) + ε with Σ_levels α_f = 0 for every factor f. A factor with k levels
//! present in the data gets k − 1 columns: level j < k − 1 is coded +1 in column j, the last level
//! −1 in every column of the factor, other levels 0 (Minitab's (−1, 0, +1) coding; statsmodels'
//! `C(x, Sum)`). The last level's effect is −Σ of the others; its standard error is
//! √(1ᵀ C_f 1) with C_f the factor's block of the coefficient covariance.
//!
//! # Solver
//! Householder QR of the n × p design matrix (nalgebra), β = R⁻¹ Qᵀy, Cov β = s² R⁻¹R⁻ᵀ. A column
//! whose R diagonal is below [`RANK_RTOL`] × its norm is aliased with the columns before it: the
//! fit is refused and the message names the factor level.
//!
//! # Sums of squares
//! - Sequential (Type I, Minitab "Seq SS"): each factor's share of ‖Qᵀy‖² in the order of the
//!   factors (Eqs 2.7–2.11's order), i.e. the RSS drop when the factor is added after the earlier ones.
//! - Adjusted (Type III, Minitab "Adj SS"): RSS without the factor − RSS of the full model. F and p
//!   use the adjusted SS. Balanced designs make both equal; unbalanced ones are fitted and both are
//!   reported. Empty design cells are fine for a main-effects model as long as every effect is
//!   estimable; they are counted in [`DesignSummary`].
//!
//! p-values: F(df_f, df_error) and two-sided Student t from `statrs`.
//! Written by hand (on nalgebra's QR) because no maintained Rust crate fits ANOVA models.

use super::data::{Observation, PrintMeasurements};
use super::error::{PrintingError, Result};
use super::model::{Coefficient, CoefficientSet, Equation, SignSource};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use statrs::distribution::{ContinuousCDF, FisherSnedecor, StudentsT};
use std::collections::HashMap;

/// Relative size of an R diagonal entry, against its column's norm, below which the column is
/// taken as linearly dependent on the columns before it.
pub const RANK_RTOL: f64 = 1e-9;

/// One line of the ANOVA table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AnovaRow {
    /// Factor column name, or `model` for the whole model.
    pub source: String,
    /// Degrees of freedom (levels present − 1; parameters − 1 for the model).
    pub df: usize,
    /// Sequential (Type I) sum of squares, Minitab's "Seq SS".
    pub seq_ss: f64,
    /// Adjusted (Type III) sum of squares, Minitab's "Adj SS".
    pub adj_ss: f64,
    /// Adjusted mean square `adj_ss / df`.
    pub adj_ms: f64,
    /// F statistic `adj_ms / MSE`.
    pub f: f64,
    /// p-value: upper tail of F(df, error df) at `f`.
    pub p: f64,
}

/// One coefficient: the constant, or one level's effect.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CoefRow {
    /// Factor name, or `constant`.
    pub factor: String,
    /// Level key (empty for the constant).
    pub level: String,
    /// Estimated constant or effect, in the response's unit.
    pub coef: f64,
    /// Standard error of `coef`.
    pub se: f64,
    /// t statistic `coef / se`.
    pub t: f64,
    /// Two-sided p-value of `t` (Student t with the error degrees of freedom).
    pub p: f64,
    /// The last level's effect, derived as −Σ of the others.
    pub derived: bool,
}

/// Balance of the design actually used for one response.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignSummary {
    /// Level combinations of the levels present.
    pub cells: usize,
    /// Cells without any part.
    pub empty_cells: usize,
    /// Fewest parts in a cell (0 when a cell is empty).
    pub min_parts_per_cell: usize,
    /// Most parts in a cell.
    pub max_parts_per_cell: usize,
    /// Every cell holds the same number of parts.
    pub balanced: bool,
    /// (factor, level) of the design without any part for this response.
    pub absent_levels: Vec<(String, String)>,
}

/// The fit and ANOVA of one response.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ResponseFit {
    /// The response column fitted.
    pub response: String,
    /// Parts used.
    pub n: usize,
    /// Parts left out for a missing measurement.
    pub n_missing: usize,
    /// Parameters (constant + Σ(k − 1)).
    pub parameters: usize,
    /// One row per factor.
    pub anova: Vec<AnovaRow>,
    /// The whole model's row (source `model`; sequential and adjusted SS both the model SS).
    pub model: AnovaRow,
    /// Error degrees of freedom n − parameters.
    pub error_df: usize,
    /// Error (residual) sum of squares.
    pub error_ss: f64,
    /// Total degrees of freedom n − 1.
    pub total_df: usize,
    /// Total sum of squares about the mean.
    pub total_ss: f64,
    /// Residual standard deviation S = √MSE.
    pub s: f64,
    /// R² = 1 − error SS / total SS.
    pub r_squared: f64,
    /// R² adjusted for the number of parameters, 1 − MSE / (total SS / (n − 1)).
    pub r_squared_adj: f64,
    /// Constant first, then every present level of every factor (the dissertation's layout).
    pub coefficients: Vec<CoefRow>,
    /// Balance of the design of the parts used.
    pub design: DesignSummary,
    /// Factor labels and level labels, for the equation text.
    #[serde(skip)]
    labels: Vec<(String, Vec<(String, String)>)>,
}

struct Ls {
    beta: DVector<f64>,
    rss: f64,
    /// Qᵀy (first p entries).
    qty: DVector<f64>,
    /// R⁻¹ (p × p).
    r_inv: DMatrix<f64>,
}

/// Least squares by Householder QR; `Err(column)` for the first aliased column.
fn least_squares(x: &DMatrix<f64>, y: &DVector<f64>) -> std::result::Result<Ls, usize> {
    let p = x.ncols();
    let qr = x.clone().qr();
    let r = qr.r();
    for j in 0..p {
        let norm = x.column(j).norm();
        if r[(j, j)].abs() <= RANK_RTOL * norm.max(f64::MIN_POSITIVE) {
            return Err(j);
        }
    }
    let mut qty_full = y.clone();
    qr.q_tr_mul(&mut qty_full);
    let qty = qty_full.rows(0, p).into_owned();
    let beta = r.solve_upper_triangular(&qty).ok_or(p.saturating_sub(1))?;
    let resid = y - x * &beta;
    let r_inv = r
        .solve_upper_triangular(&DMatrix::identity(p, p))
        .ok_or(p.saturating_sub(1))?;
    Ok(Ls {
        beta,
        rss: resid.norm_squared(),
        qty,
        r_inv,
    })
}

/// Fits response `r` of `ds`.
pub fn fit_response(ds: &PrintMeasurements, r: usize) -> Result<ResponseFit> {
    let response = ds.responses[r].clone();
    let used: Vec<&Observation> = ds.rows.iter().filter(|o| o.values[r].is_some()).collect();
    let n = used.len();
    let n_missing = ds.rows.len() - n;
    if n == 0 {
        return Err(PrintingError::TooFewObservations {
            response,
            n,
            p: 1,
            needed: 2,
        });
    }

    let PresentLevels {
        present,
        absent_levels,
    } = present_levels(ds, &used, &response, n_missing)?;
    let p = 1 + present.iter().map(|l| l.len() - 1).sum::<usize>();
    if n <= p {
        return Err(PrintingError::TooFewObservations {
            response,
            n,
            p,
            needed: p + 1,
        });
    }

    let design = Design::new(ds, &response, r, &used, present);
    let full = least_squares(&design.x, &design.y).map_err(|c| {
        let (factor, level) = design.column_name(c);
        PrintingError::NotEstimable {
            response: response.clone(),
            factor,
            level,
            detail: format!(
                "{n} parts; check the design table for levels that always occur together"
            ),
        }
    })?;

    let df_error = n - p;
    let mse = full.rss / df_error as f64;
    let y = &design.y;
    let mean = y.mean();
    let total_ss: f64 = y.iter().map(|v| (v - mean).powi(2)).sum();
    let anova = design.anova(&full, mse, df_error)?;
    let model_ss = (total_ss - full.rss).max(0.0);
    let model_fv = model_ss / (p - 1) as f64 / mse;
    let model = AnovaRow {
        source: "model".into(),
        df: p - 1,
        seq_ss: model_ss,
        adj_ss: model_ss,
        adj_ms: model_ss / (p - 1) as f64,
        f: model_fv,
        p: f_sf(p - 1, df_error, model_fv),
    };
    let coefficients = design.coefficients(&full, mse, df_error);
    let summary = design_summary(&used, &design.present, absent_levels);

    Ok(ResponseFit {
        response,
        n,
        n_missing,
        parameters: p,
        anova,
        model,
        error_df: df_error,
        error_ss: full.rss,
        total_df: n - 1,
        total_ss,
        s: mse.sqrt(),
        r_squared: 1.0 - full.rss / total_ss,
        r_squared_adj: 1.0 - mse / (total_ss / (n - 1) as f64),
        coefficients,
        design: summary,
        labels: ds
            .factors
            .iter()
            .map(|f| {
                (
                    f.label.clone(),
                    f.levels
                        .iter()
                        .map(|l| (l.key.clone(), l.label.clone()))
                        .collect(),
                )
            })
            .collect(),
    })
}

/// The levels of each factor that occur among a response's parts.
struct PresentLevels {
    /// Per factor, the indices of the levels present, in design order.
    present: Vec<Vec<usize>>,
    /// (factor, level) of every level that does not occur.
    absent_levels: Vec<(String, String)>,
}

/// Levels present, per factor, in design order, among the parts `used`, and the (factor,
/// level) of the absent ones; a factor left with one level is an error.
fn present_levels(
    ds: &PrintMeasurements,
    used: &[&Observation],
    response: &str,
    n_missing: usize,
) -> Result<PresentLevels> {
    let n = used.len();
    let mut present: Vec<Vec<usize>> = Vec::new();
    let mut absent_levels = Vec::new();
    for (f, spec) in ds.factors.iter().enumerate() {
        let mut seen = vec![false; spec.levels.len()];
        for o in used {
            seen[o.levels[f]] = true;
        }
        let lv: Vec<usize> = (0..spec.levels.len()).filter(|&l| seen[l]).collect();
        for l in (0..spec.levels.len()).filter(|&l| !seen[l]) {
            absent_levels.push((spec.name.clone(), spec.levels[l].key.clone()));
        }
        if lv.len() < 2 {
            let context = if n_missing > 0 {
                format!(" (after leaving out {n_missing} parts without a `{response}` value)")
            } else {
                String::new()
            };
            return Err(PrintingError::FactorHasOneLevel {
                path: ds.path.clone(),
                column: spec.name.clone(),
                level: spec.levels[lv[0]].key.clone(),
                rows: n,
                first_line: used.first().map(|o| o.line).unwrap_or(0),
                last_line: used.last().map(|o| o.line).unwrap_or(0),
                context,
            });
        }
        present.push(lv);
    }
    Ok(PresentLevels {
        present,
        absent_levels,
    })
}

/// The upper tail of F(df1, df_error) at `f` (NaN when the distribution is undefined).
fn f_sf(df1: usize, df_error: usize, f: f64) -> f64 {
    FisherSnedecor::new(df1 as f64, df_error as f64)
        .map(|d| d.sf(f))
        .unwrap_or(f64::NAN)
}

/// One response's design: the levels present per factor, the effect-coded design matrix with
/// each factor's column range, and the response vector.
struct Design<'a> {
    ds: &'a PrintMeasurements,
    response: &'a str,
    present: Vec<Vec<usize>>,
    ranges: Vec<std::ops::Range<usize>>,
    x: DMatrix<f64>,
    y: DVector<f64>,
}

impl<'a> Design<'a> {
    /// The design matrix of the parts `used` for response `r` (module docs: sum-to-zero coding).
    fn new(
        ds: &'a PrintMeasurements,
        response: &'a str,
        r: usize,
        used: &[&Observation],
        present: Vec<Vec<usize>>,
    ) -> Design<'a> {
        let n = used.len();
        let p = 1 + present.iter().map(|l| l.len() - 1).sum::<usize>();
        // Design matrix and the column range of each factor.
        let mut x = DMatrix::<f64>::zeros(n, p);
        let y = DVector::from_iterator(n, used.iter().map(|o| o.values[r].unwrap_or(f64::NAN)));
        let mut ranges = Vec::new();
        let mut col = 1;
        for lv in &present {
            ranges.push(col..col + lv.len() - 1);
            col += lv.len() - 1;
        }
        for (i, o) in used.iter().enumerate() {
            x[(i, 0)] = 1.0;
            for (f, lv) in present.iter().enumerate() {
                let pos = lv.iter().position(|&l| l == o.levels[f]).unwrap_or(0);
                let start = ranges[f].start;
                if pos + 1 == lv.len() {
                    for c in ranges[f].clone() {
                        x[(i, c)] = -1.0;
                    }
                } else {
                    x[(i, start + pos)] = 1.0;
                }
            }
        }
        Design {
            ds,
            response,
            present,
            ranges,
            x,
            y,
        }
    }

    /// (factor, level) of design column `c`, or ("constant", "").
    fn column_name(&self, c: usize) -> (String, String) {
        for (f, rg) in self.ranges.iter().enumerate() {
            if rg.contains(&c) {
                let l = self.present[f][c - rg.start];
                return (
                    self.ds.factors[f].name.clone(),
                    self.ds.factors[f].levels[l].key.clone(),
                );
            }
        }
        ("constant".into(), String::new())
    }

    /// One ANOVA row per factor: sequential SS from Qᵀy, adjusted SS from the model without
    /// the factor, F and p from the adjusted SS.
    fn anova(&self, full: &Ls, mse: f64, df_error: usize) -> Result<Vec<AnovaRow>> {
        let p = self.x.ncols();
        let mut anova = Vec::new();
        for (f, rg) in self.ranges.iter().enumerate() {
            let seq_ss: f64 = rg.clone().map(|c| full.qty[c].powi(2)).sum();
            let keep: Vec<usize> = (0..p).filter(|c| !rg.contains(c)).collect();
            let xr = self.x.select_columns(&keep);
            // A sub-model of a full-rank model is full rank.
            let reduced = least_squares(&xr, &self.y).map_err(|c| PrintingError::NotEstimable {
                response: self.response.to_string(),
                factor: self.column_name(keep[c]).0,
                level: self.column_name(keep[c]).1,
                detail: "in the model without one factor".into(),
            })?;
            let adj_ss = (reduced.rss - full.rss).max(0.0);
            let df = rg.len();
            let adj_ms = adj_ss / df as f64;
            let fv = adj_ms / mse;
            anova.push(AnovaRow {
                source: self.ds.factors[f].name.clone(),
                df,
                seq_ss,
                adj_ss,
                adj_ms,
                f: fv,
                p: f_sf(df, df_error, fv),
            });
        }
        Ok(anova)
    }

    /// Coefficients with standard errors: the constant, then every present level of every
    /// factor, the last one derived as −Σ of the others.
    fn coefficients(&self, full: &Ls, mse: f64, df_error: usize) -> Vec<CoefRow> {
        let cov = &full.r_inv * full.r_inv.transpose() * mse;
        let t_dist = StudentsT::new(0.0, 1.0, df_error as f64).ok();
        let row = |factor: String, level: String, coef: f64, var: f64, derived: bool| {
            let se = var.max(0.0).sqrt();
            let t = coef / se;
            let p = t_dist
                .as_ref()
                .map(|d| 2.0 * d.sf(t.abs()))
                .unwrap_or(f64::NAN);
            CoefRow {
                factor,
                level,
                coef,
                se,
                t,
                p,
                derived,
            }
        };
        let mut coefficients = vec![row(
            "constant".into(),
            String::new(),
            full.beta[0],
            cov[(0, 0)],
            false,
        )];
        for (f, rg) in self.ranges.iter().enumerate() {
            let spec = &self.ds.factors[f];
            let present = &self.present[f];
            for (j, c) in rg.clone().enumerate() {
                coefficients.push(row(
                    spec.name.clone(),
                    spec.levels[present[j]].key.clone(),
                    full.beta[c],
                    cov[(c, c)],
                    false,
                ));
            }
            let last = *present.last().unwrap_or(&0);
            let coef = -rg.clone().map(|c| full.beta[c]).sum::<f64>();
            let var: f64 = rg
                .clone()
                .flat_map(|a| rg.clone().map(move |b| (a, b)))
                .map(|(a, b)| cov[(a, b)])
                .sum();
            coefficients.push(row(
                spec.name.clone(),
                spec.levels[last].key.clone(),
                coef,
                var,
                true,
            ));
        }
        coefficients
    }
}

/// Design balance over the present levels: cells, empty cells and parts per cell.
fn design_summary(
    used: &[&Observation],
    present: &[Vec<usize>],
    absent_levels: Vec<(String, String)>,
) -> DesignSummary {
    let mut counts: HashMap<Vec<usize>, usize> = HashMap::new();
    for o in used {
        *counts.entry(o.levels.clone()).or_insert(0) += 1;
    }
    let cells: usize = present.iter().map(Vec::len).product();
    let empty_cells = cells - counts.len();
    let min_parts_per_cell = if empty_cells > 0 {
        0
    } else {
        counts.values().copied().min().unwrap_or(0)
    };
    let max_parts_per_cell = counts.values().copied().max().unwrap_or(0);
    DesignSummary {
        cells,
        empty_cells,
        min_parts_per_cell,
        max_parts_per_cell,
        balanced: empty_cells == 0 && min_parts_per_cell == max_parts_per_cell,
        absent_levels,
    }
}

/// Fits every response of `ds`; a response that cannot be fitted is an `Err` beside the others.
pub fn fit_all(ds: &PrintMeasurements) -> Vec<Result<ResponseFit>> {
    (0..ds.responses.len())
        .map(|r| fit_response(ds, r))
        .collect()
}

impl ResponseFit {
    /// The coefficient of `factor = level` (`constant`, "" for the intercept).
    pub fn coefficient(&self, factor: &str, level: &str) -> Option<&CoefRow> {
        self.coefficients
            .iter()
            .find(|c| c.factor == factor && c.level == level)
    }

    /// The fitted equation in the dissertation's layout (Eqs 2.7–2.11):
    /// `y = 2.9586 + 0.1030 Printer_(Anycubic) - 0.0656 Printer_(Formlabs) …`.
    pub fn equation_text(&self, factor_names: &[String], decimals: usize) -> String {
        let mut s = format!(
            "{} = {:.decimals$}",
            self.response, self.coefficients[0].coef
        );
        for c in &self.coefficients[1..] {
            let f = factor_names.iter().position(|n| *n == c.factor);
            let (label, level) = match f {
                Some(f) => {
                    let (fl, levels) = &self.labels[f];
                    let lk = levels
                        .iter()
                        .find(|(k, _)| *k == c.level)
                        .map(|(_, l)| l.clone());
                    (fl.clone(), lk.unwrap_or_else(|| c.level.clone()))
                }
                None => (c.factor.clone(), c.level.clone()),
            };
            let sign = if c.coef < 0.0 { '-' } else { '+' };
            s.push_str(&format!(
                " {sign} {:.decimals$} {label}_({level})",
                c.coef.abs()
            ));
        }
        s
    }
}

/// The fitted equations as a coefficient set (for `predict --coefficients`).
pub fn to_coefficient_set(ds: &PrintMeasurements, fits: &[ResponseFit]) -> CoefficientSet {
    let equations = fits
        .iter()
        .map(|fit| Equation {
            equation: format!("fit:{}", fit.response),
            response: fit.response.clone(),
            intercept: fit.coefficients[0].coef,
            effects: ds
                .factors
                .iter()
                .map(|spec| {
                    spec.levels
                        .iter()
                        .map(|l| {
                            fit.coefficient(&spec.name, &l.key).map(|c| Coefficient {
                                value: c.coef,
                                sign: SignSource::Fitted,
                            })
                        })
                        .collect()
                })
                .collect(),
        })
        .collect();
    CoefficientSet {
        source: ds.path.clone(),
        factors: ds.factors.clone(),
        equations,
    }
}

#[cfg(test)]
mod tests {
    use super::super::data::{parse_measurements, ReadOptions};
    use super::*;

    /// Two factors, hand-computable: y = 10 + a(level) + b(level), exact (no noise but one part).
    #[test]
    fn exact_two_factor_fit_and_hand_anova() {
        // printer (3 levels) × resin (2 levels), 2 parts per cell; effects printer (1, -3, 2),
        // resin (0.5, -0.5); the last part of each cell is +0.1, the first −0.1.
        let mut text = String::from("printer,resin,y\n");
        for (pi, p) in ["anycubic", "formlabs", "peopoly"].iter().enumerate() {
            for (ri, r) in ["clear", "grey"].iter().enumerate() {
                for e in [-0.1, 0.1] {
                    let y = 10.0 + [1.0, -3.0, 2.0][pi] + [0.5, -0.5][ri] + e;
                    text.push_str(&format!("{p},{r},{y}\n"));
                }
            }
        }
        let opts = ReadOptions {
            factors: Some(vec!["printer".into(), "resin".into()]),
            responses: Some(vec!["y".into()]),
            any_levels: false,
        };
        let ds = parse_measurements("t.csv", &text, &opts).unwrap();
        let fit = fit_response(&ds, 0).unwrap();
        let c = |f: &str, l: &str| fit.coefficient(f, l).unwrap().coef;
        assert!((c("constant", "") - 10.0).abs() < 1e-12);
        assert!((c("printer", "formlabs") + 3.0).abs() < 1e-12);
        assert!((c("printer", "peopoly") - 2.0).abs() < 1e-12);
        assert!(fit.coefficient("printer", "peopoly").unwrap().derived);
        assert!((c("resin", "grey") + 0.5).abs() < 1e-12);
        // SS by hand: printer 4·(1+9+4) = 56, resin 6·(0.25+0.25) = 3, error 12·0.01 = 0.12.
        assert!(
            (fit.anova[0].seq_ss - 56.0).abs() < 1e-9 && (fit.anova[0].adj_ss - 56.0).abs() < 1e-9
        );
        assert!((fit.anova[1].adj_ss - 3.0).abs() < 1e-9);
        assert!((fit.error_ss - 0.12).abs() < 1e-9);
        assert_eq!((fit.error_df, fit.model.df, fit.total_df), (8, 3, 11));
        // F = (56/2)/(0.12/8) = 1866.67
        assert!((fit.anova[0].f - 1_866.666_666_666_7).abs() < 1e-6);
        assert!(fit.design.balanced);
        // SE of a level effect in a balanced design: s·√((k−1)/N) = √0.015·√(2/12).
        let se = (0.015f64 * 2.0 / 12.0).sqrt();
        assert!((fit.coefficient("printer", "anycubic").unwrap().se - se).abs() < 1e-12);
        assert!((fit.coefficient("printer", "peopoly").unwrap().se - se).abs() < 1e-12);
        let eq = fit.equation_text(
            &ds.factors
                .iter()
                .map(|f| f.name.clone())
                .collect::<Vec<_>>(),
            4,
        );
        assert_eq!(eq, "y = 10.0000 + 1.0000 Printer_(Anycubic) - 3.0000 Printer_(Formlabs) + 2.0000 Printer_(Peopoly) + 0.5000 Resin Color_(Clear) - 0.5000 Resin Color_(Gray)");
    }

    #[test]
    fn confounded_factors_are_refused_by_name() {
        // Every anycubic part is clear and every formlabs part grey: resin is aliased with printer.
        let text = "printer,resin,y\nanycubic,clear,1\nanycubic,clear,2\nformlabs,grey,3\nformlabs,grey,5\n";
        let opts = ReadOptions {
            factors: Some(vec!["printer".into(), "resin".into()]),
            responses: Some(vec!["y".into()]),
            any_levels: false,
        };
        let ds = parse_measurements("t.csv", text, &opts).unwrap();
        let e = fit_response(&ds, 0).unwrap_err().to_string();
        assert!(e.contains("resin = clear cannot be estimated"), "{e}");
    }
}
