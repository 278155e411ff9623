//! Consistency checks of a coefficient set, and of the published one against Table 2.9.
//!
//! 1. **Sum to zero.** Under the effect coding of Eqs 2.7–2.11 each factor's effects sum to zero.
//!    Eq 2.9 prints Orientation −0.1667/−0.1667 and Eq 2.10 −0.0324/−0.0324: one sign of each
//!    pair is wrong. The text (§2.7.3: "channel B prints better at 90°") supports
//!    Orientation₍₉₀°₎ = +0.1667 for Eq 2.9; nothing in the text decides Eq 2.10.
//! 2. **Reconstructed signs.** Coefficients whose sign the text extraction lost (Eq 2.8's
//!    Layer Height₍₀.₀₂₅₎ and Channel Dia₍₀.₆₎), listed so the reader knows they were inferred.
//! 3. **Implied ANOVA vs Table 2.9.** In a balanced design of N parts, a factor with k levels and
//!    effects αⱼ has SS = (N/k)·Σαⱼ²; with Table 2.9's R², SS_total = SS_model/R², so the error
//!    mean square, every F and every p-value follow. With N = 216 (3 printers × 2 resins × 36 parts
//!    per batch, §2.7.1) this reproduces every p-value of Table 2.9 — it also shows that Table 2.9's
//!    `Pin` column belongs to Eq 2.11 and `Prongs` to Eq 2.10. A two-level factor whose effects do
//!    not sum to zero is taken as ±|α| there (its SS does not depend on which sign is wrong).
//! 4. **Whole-number level sums.** Scores are integers 1–3, so (N/k)·(constant + αⱼ) — the sum of
//!    the scores of the parts at a level — must be a whole number, as must N·constant.

use super::error::{PrintingError, Result};
use super::factors::{response_kind, ResponseKind};
use super::model::{CoefficientSet, SignSource};
use serde::Serialize;
use statrs::distribution::{ContinuousCDF, FisherSnedecor};
use std::fmt;

/// Half a unit in the 4th decimal: the rounding of each printed coefficient.
pub const COEFFICIENT_ROUNDING: f64 = 0.5e-4;
/// Parts in the dissertation's experiment: 3 printers × 2 resins × 36 parts per batch (§2.7.1).
pub const DISSERTATION_PARTS: usize = 216;
/// Accepted |p_implied − p_Table 2.9|: 0.0005 for the table's 3-decimal printing plus up to
/// 0.0015 from the coefficients' and R²'s rounding. Largest observed: 0.0013, Eq 2.7's resin
/// (p 0.7867 vs 0.788), whose effect 0.0041 carries ±1.2 % rounding, ±2.4 % in F.
pub const P_VALUE_TOLERANCE: f64 = 0.002;

/// Table 2.9 (p-values and R² of the published model), bundled.
pub const TABLE_2_9_CSV: &str = include_str!("../../datasets/print-model/table_2_9.csv");

/// A factor whose effects do not sum to zero.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SumToZero {
    /// Index (0-based) of the equation in the set.
    pub equation_index: usize,
    /// Index (0-based) of the factor in the set.
    pub factor_index: usize,
    /// The equation number (`2.7` …) or `fit`.
    pub equation: String,
    /// The response column the equation predicts.
    pub response: String,
    /// The factor's name.
    pub factor: String,
    /// (level, effect) as given.
    pub effects: Vec<(String, f64)>,
    /// Sum of the given effects.
    pub sum: f64,
    /// Largest |sum| explained by 4-decimal rounding.
    pub tolerance: f64,
}

impl fmt::Display for SumToZero {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let eff: Vec<String> = self
            .effects
            .iter()
            .map(|(l, v)| format!("{l} → {v:+.4}"))
            .collect();
        write!(
            f,
            "Eq {} ({}): {} effects {} sum to {:+.4}, not 0 (±{:.5} allowed for rounding)",
            self.equation,
            self.response,
            self.factor,
            eff.join(", "),
            self.sum,
            self.tolerance
        )
    }
}

/// Every factor of every equation whose given effects do not sum to zero within rounding.
pub fn sum_to_zero_violations(set: &CoefficientSet) -> Vec<SumToZero> {
    let mut out = Vec::new();
    for (ei, e) in set.equations.iter().enumerate() {
        for (fi, spec) in set.factors.iter().enumerate() {
            let effects: Vec<(String, f64)> = e.effects[fi]
                .iter()
                .enumerate()
                .filter_map(|(l, c)| c.map(|c| (spec.levels[l].key.clone(), c.value)))
                .collect();
            if effects.len() < 2 {
                continue;
            }
            let sum: f64 = effects.iter().map(|x| x.1).sum();
            let tolerance = effects.len() as f64 * COEFFICIENT_ROUNDING + 1e-12;
            if sum.abs() > tolerance {
                out.push(SumToZero {
                    equation_index: ei,
                    factor_index: fi,
                    equation: e.equation.clone(),
                    response: e.response.clone(),
                    factor: spec.name.clone(),
                    effects,
                    sum,
                    tolerance,
                });
            }
        }
    }
    out
}

/// A coefficient whose sign is not in the source.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Reconstructed {
    /// The equation number (`2.7` …) or `fit`.
    pub equation: String,
    /// The response column the equation predicts.
    pub response: String,
    /// The factor's name.
    pub factor: String,
    /// The level's key.
    pub level: String,
    /// The coefficient with its reconstructed sign.
    pub value: f64,
}

/// Coefficients marked `sign_in_source = missing`.
pub fn reconstructed_signs(set: &CoefficientSet) -> Vec<Reconstructed> {
    let mut out = Vec::new();
    for e in &set.equations {
        for (fi, spec) in set.factors.iter().enumerate() {
            for (l, c) in e.effects[fi].iter().enumerate() {
                if let Some(c) = c.filter(|c| c.sign == SignSource::Reconstructed) {
                    out.push(Reconstructed {
                        equation: e.equation.clone(),
                        response: e.response.clone(),
                        factor: spec.name.clone(),
                        level: spec.levels[l].key.clone(),
                        value: c.value,
                    });
                }
            }
        }
    }
    out
}

/// Table 2.9: p-value per (factor, response) and R² per response.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PublishedAnova {
    /// Response columns, in the table's order.
    pub responses: Vec<String>,
    /// (factor, p-value per response)
    pub p_values: Vec<(String, Vec<f64>)>,
    /// R² per response, in the order of `responses`.
    pub r_squared: Vec<f64>,
}

/// Parses Table 2.9 in the bundled layout (`term,<response>…`; a row `r_squared`).
pub fn parse_table_2_9(source_name: &str, text: &str) -> Result<PublishedAnova> {
    let err = |line: u64, message: String| PrintingError::Coefficients {
        source_name: source_name.into(),
        line,
        message,
    };
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header: Vec<String> = rdr
        .headers()
        .map_err(|e| err(1, e.to_string()))?
        .iter()
        .map(String::from)
        .collect();
    let responses = header[1..].to_vec();
    let mut p_values = Vec::new();
    let mut r_squared = None;
    for rec in rdr.records() {
        let rec = rec.map_err(|e| err(0, e.to_string()))?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let vals: Vec<f64> = rec
            .iter()
            .skip(1)
            .map(|v| {
                v.parse::<f64>()
                    .map_err(|_| err(line, format!("'{v}' is not a number")))
            })
            .collect::<Result<_>>()?;
        if vals.len() != responses.len() {
            return Err(err(
                line,
                format!("{} values for {} responses", vals.len(), responses.len()),
            ));
        }
        match &rec[0] {
            "r_squared" => r_squared = Some(vals),
            t => p_values.push((t.to_string(), vals)),
        }
    }
    let r_squared = r_squared.ok_or_else(|| err(1, "no r_squared row".into()))?;
    Ok(PublishedAnova {
        responses,
        p_values,
        r_squared,
    })
}

/// One factor's line of the ANOVA implied by the coefficients.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ImpliedRow {
    /// The factor's name.
    pub factor: String,
    /// Degrees of freedom: levels − 1.
    pub df: usize,
    /// Sum of squares (N/k)·Σαⱼ² (response units²).
    pub ss: f64,
    /// F statistic against the implied error mean square.
    pub f: f64,
    /// p-value of `f`.
    pub p_implied: f64,
    /// Table 2.9's p-value, when the table lists the factor.
    pub p_published: Option<f64>,
    /// Effects did not sum to zero and were taken as ±|α| (two levels) or centred.
    pub repaired: bool,
}

/// The ANOVA implied by one equation's coefficients, Table 2.9's R² and N.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ImpliedAnova {
    /// The equation number (`2.7` …) or `fit`.
    pub equation: String,
    /// The response column the equation predicts.
    pub response: String,
    /// Parts in the design, N.
    pub n_total: usize,
    /// Error degrees of freedom: N − 1 − the factors' degrees of freedom.
    pub df_error: usize,
    /// Table 2.9's R² for the response.
    pub r_squared: f64,
    /// Residual standard deviation implied (response units).
    pub sigma: f64,
    /// One row per factor, in the set's factor order.
    pub rows: Vec<ImpliedRow>,
}

impl ImpliedAnova {
    /// Largest |p_implied − p_published| over the factors with a published p.
    pub fn max_p_difference(&self) -> f64 {
        self.rows
            .iter()
            .filter_map(|r| r.p_published.map(|p| (r.p_implied - p).abs()))
            .fold(0.0, f64::max)
    }
}

/// Effects of factor `f` of equation `e` made to sum to zero for the SS computation.
fn centred_effects(set: &CoefficientSet, e: usize, f: usize) -> (Vec<f64>, bool) {
    let a: Vec<f64> = set.equations[e].effects[f]
        .iter()
        .flatten()
        .map(|c| c.value)
        .collect();
    let k = a.len() as f64;
    let sum: f64 = a.iter().sum();
    if sum.abs() <= k * COEFFICIENT_ROUNDING + 1e-12 {
        return (a, false);
    }
    if a.len() == 2 && (a[0].abs() - a[1].abs()).abs() <= 2.0 * COEFFICIENT_ROUNDING {
        let m = 0.5 * (a[0].abs() + a[1].abs());
        return (vec![m, -m], true);
    }
    (a.iter().map(|x| x - sum / k).collect(), true)
}

/// The ANOVA that `set`'s coefficients imply in a balanced design of `n_total` parts, with R²
/// from `table`; for every equation whose response `table` lists.
pub fn implied_anova(
    set: &CoefficientSet,
    table: &PublishedAnova,
    n_total: usize,
) -> Vec<ImpliedAnova> {
    let mut out = Vec::new();
    for (ei, e) in set.equations.iter().enumerate() {
        let Some(ri) = table.responses.iter().position(|r| *r == e.response) else {
            continue;
        };
        let r2 = table.r_squared[ri];
        let mut rows = Vec::new();
        for (fi, spec) in set.factors.iter().enumerate() {
            let (a, repaired) = centred_effects(set, ei, fi);
            let k = a.len();
            let ss = n_total as f64 / k as f64 * a.iter().map(|x| x * x).sum::<f64>();
            let p_published = table
                .p_values
                .iter()
                .find(|(f, _)| *f == spec.name)
                .map(|(_, p)| p[ri]);
            rows.push(ImpliedRow {
                factor: spec.name.clone(),
                df: k - 1,
                ss,
                f: f64::NAN,
                p_implied: f64::NAN,
                p_published,
                repaired,
            });
        }
        let ss_model: f64 = rows.iter().map(|r| r.ss).sum();
        let df_model: usize = rows.iter().map(|r| r.df).sum();
        let df_error = n_total.saturating_sub(df_model + 1);
        let ss_error = ss_model / r2 - ss_model;
        let mse = ss_error / df_error as f64;
        for r in &mut rows {
            r.f = r.ss / r.df as f64 / mse;
            r.p_implied = FisherSnedecor::new(r.df as f64, df_error as f64)
                .map(|d| d.sf(r.f))
                .unwrap_or(f64::NAN);
        }
        out.push(ImpliedAnova {
            equation: e.equation.clone(),
            response: e.response.clone(),
            n_total,
            df_error,
            r_squared: r2,
            sigma: mse.sqrt(),
            rows,
        });
    }
    out
}

/// A level's implied score sum and its distance to a whole number.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LevelSum {
    /// The equation number (`2.7` …) or `fit`.
    pub equation: String,
    /// The response column the equation predicts.
    pub response: String,
    /// `constant` for the total N·constant.
    pub factor: String,
    /// The level's key; empty for `constant`.
    pub level: String,
    /// Parts at the level: N/k (N for `constant`).
    pub parts: f64,
    /// Implied sum of the scores of those parts: parts × (constant + effect).
    pub sum: f64,
    /// Distance of `sum` to the nearest whole number.
    pub off_integer: f64,
    /// Largest `off_integer` explained by 4-decimal rounding.
    pub tolerance: f64,
}

impl LevelSum {
    /// True when `sum` is a whole number within `tolerance`.
    pub fn ok(&self) -> bool {
        self.off_integer <= self.tolerance
    }
}

/// Implied score sums of the score equations (check 4 in the module docs).
pub fn level_sums(set: &CoefficientSet, n_total: usize) -> Vec<LevelSum> {
    let mut out = Vec::new();
    for e in set
        .equations
        .iter()
        .filter(|e| response_kind(&e.response) == ResponseKind::Score)
    {
        let mut push = |factor: &str, level: &str, parts: f64, mean: f64, tolerance: f64| {
            let sum = parts * mean;
            out.push(LevelSum {
                equation: e.equation.clone(),
                response: e.response.clone(),
                factor: factor.into(),
                level: level.into(),
                parts,
                sum,
                off_integer: (sum - sum.round()).abs(),
                tolerance,
            });
        };
        let n = n_total as f64;
        push("constant", "", n, e.intercept, n * COEFFICIENT_ROUNDING);
        for (fi, spec) in set.factors.iter().enumerate() {
            let k = spec.levels.len() as f64;
            for (l, c) in e.effects[fi].iter().enumerate() {
                if let Some(c) = c {
                    push(
                        &spec.name,
                        &spec.levels[l].key,
                        n / k,
                        e.intercept + c.value,
                        n / k * 2.0 * COEFFICIENT_ROUNDING,
                    );
                }
            }
        }
    }
    out
}

/// Everything `print-model check` reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckReport {
    /// Factors whose effects do not sum to zero (check 1).
    pub violations: Vec<SumToZero>,
    /// Coefficients whose sign was reconstructed (check 2).
    pub reconstructed: Vec<Reconstructed>,
    /// Against Table 2.9 (only for sets with the published responses).
    pub implied: Vec<ImpliedAnova>,
    /// Implied score sums per level of the score equations (check 4).
    pub level_sums: Vec<LevelSum>,
}

impl CheckReport {
    /// Runs every check; checks 3–4 assume the dissertation's design of [`DISSERTATION_PARTS`].
    pub fn run(set: &CoefficientSet, table: &PublishedAnova) -> CheckReport {
        CheckReport {
            violations: sum_to_zero_violations(set),
            reconstructed: reconstructed_signs(set),
            implied: implied_anova(set, table, DISSERTATION_PARTS),
            level_sums: level_sums(set, DISSERTATION_PARTS),
        }
    }

    /// Number of failed checks (sum-to-zero violations, p-values off Table 2.9, fractional sums).
    pub fn failures(&self) -> usize {
        self.violations.len()
            + self
                .implied
                .iter()
                .flat_map(|a| &a.rows)
                .filter(|r| {
                    r.p_published
                        .is_some_and(|p| (r.p_implied - p).abs() > P_VALUE_TOLERANCE)
                })
                .count()
            + self.level_sums.iter().filter(|s| !s.ok()).count()
    }
}

/// The bundled Table 2.9.
pub fn table_2_9() -> PublishedAnova {
    // Checked by the tests; a parse failure is a build defect.
    parse_table_2_9("datasets/print-model/table_2_9.csv", TABLE_2_9_CSV)
        .expect("bundled Table 2.9 parses")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_same_sign_orientation_effects_of_eqs_2_9_and_2_10() {
        let v = sum_to_zero_violations(&CoefficientSet::published());
        let found: Vec<(&str, &str, f64)> = v
            .iter()
            .map(|v| (v.equation.as_str(), v.factor.as_str(), v.sum))
            .collect();
        assert_eq!(found.len(), 2, "{found:?}");
        assert_eq!((found[0].0, found[0].1), ("2.9", "orientation_deg"));
        assert!((found[0].2 - -0.3334).abs() < 1e-12);
        assert_eq!((found[1].0, found[1].1), ("2.10", "orientation_deg"));
        assert!((found[1].2 - -0.0648).abs() < 1e-12);
        assert!(
            v[0].to_string().contains("45 → -0.1667, 90 → -0.1667"),
            "{}",
            v[0]
        );
    }

    #[test]
    fn reconstructed_signs_are_eq_2_8s_two() {
        let r = reconstructed_signs(&CoefficientSet::published());
        let got: Vec<(&str, &str, &str)> = r
            .iter()
            .map(|r| (r.equation.as_str(), r.factor.as_str(), r.level.as_str()))
            .collect();
        assert_eq!(
            got,
            [
                ("2.8", "layer_height_mm", "0.025"),
                ("2.8", "channel_dia_mm", "0.6")
            ]
        );
    }

    /// Table 2.9's p-values follow from the coefficients, its R² and N = 216 (tolerance
    /// [`P_VALUE_TOLERANCE`]); the `Pin`/`Prongs` columns match Eqs 2.11/2.10.
    #[test]
    fn implied_anova_reproduces_table_2_9() {
        let rep = CheckReport::run(&CoefficientSet::published(), &table_2_9());
        assert_eq!(rep.implied.len(), 5);
        for a in &rep.implied {
            assert_eq!(a.df_error, 208);
            assert!(
                a.max_p_difference() <= P_VALUE_TOLERANCE,
                "Eq {}: {:?}",
                a.equation,
                a.rows
            );
        }
        // Diameter: σ = 0.2224 mm implied (hand computation: SS_model 1.4116, R² 0.1207).
        assert!(
            (rep.implied[0].sigma - 0.2224).abs() < 5e-4,
            "{}",
            rep.implied[0].sigma
        );
        assert!(rep.level_sums.iter().all(LevelSum::ok));
        assert_eq!(
            rep.failures(),
            2,
            "only the two sum-to-zero violations fail"
        );
    }
}
