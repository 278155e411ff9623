//! Coefficient sets of the print-process model (Eqs 2.7–2.11 or a fitted model) and prediction.
//!
//! A coefficient file is a long CSV, one coefficient a line:
//! `equation,response,factor,level,coefficient[,sign_in_source]` with `factor = constant` (empty
//! level) for the intercept. The bundled file is `datasets/print-model/published_coefficients.csv`;
//! `sign_in_source = missing` marks a coefficient whose sign the text extraction of the
//! dissertation lost (the sign written is the one that makes the factor's effects sum to zero).
//!
//! The prediction of Eq 2.x is `constant + Σ_factors effect(factor, level)` (sum-to-zero effect
//! coding: each effect is the level's mean minus the grand mean). A factor whose printed effects
//! do not sum to zero cannot be such an effect; [`resolve`] decides what to do with it
//! ([`InconsistencyPolicy`]) and records the decision, so a prediction never uses them silently.

use super::check::{sum_to_zero_violations, SumToZero};
use super::error::{PrintingError, Result};
use super::factors::{standard_factor, standard_factors, FactorSpec};
use serde::Serialize;

/// Where a coefficient's sign came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum SignSource {
    /// Printed in the dissertation (or written in the file).
    Printed,
    /// Not legible in the source text; the file's sign makes the effects sum to zero.
    Reconstructed,
    /// Estimated by `fit`.
    Fitted,
    /// Set by the user with `--override`.
    Override,
}

/// One coefficient and the provenance of its sign.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Coefficient {
    /// The coefficient, in the response's unit (mm for `diameter_mm`).
    pub value: f64,
    /// Where the value's sign came from.
    pub sign: SignSource,
}

/// One regression equation: `response = intercept + Σ effects`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Equation {
    /// The dissertation's equation number (`2.7` …) or `fit`.
    pub equation: String,
    /// The response column it predicts (`diameter_mm`, `channel_a_score`, …).
    pub response: String,
    /// The constant term, in the response's unit.
    pub intercept: f64,
    /// `effects[f][l]`: effect of level `l` of factor `f` (`None`: not in the file).
    pub effects: Vec<Vec<Option<Coefficient>>>,
}

/// A set of equations over common factors.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CoefficientSet {
    /// Where the set came from (file name), for messages.
    pub source: String,
    /// The factors that index every equation's `effects` (standard ones first, in their order).
    pub factors: Vec<FactorSpec>,
    /// The equations, in order of first appearance in the file.
    pub equations: Vec<Equation>,
}

/// The published coefficients of Eqs 2.7–2.11, bundled.
pub const PUBLISHED_CSV: &str =
    include_str!("../../datasets/print-model/published_coefficients.csv");
/// Name used for the bundled file in messages.
pub const PUBLISHED_SOURCE: &str = "datasets/print-model/published_coefficients.csv";

/// Level index per factor of a [`CoefficientSet`], in its factor order.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize)]
pub struct PrintSettings(pub Vec<usize>);

/// The error at `line` of coefficient file `source_name`.
fn coefficients_error(source_name: &str, line: u64, message: String) -> PrintingError {
    PrintingError::Coefficients {
        source_name: source_name.to_string(),
        line,
        message,
    }
}

/// One line of a coefficient file, as read.
struct RawCoefficient {
    line: u64,
    equation: String,
    response: String,
    factor: String,
    level: String,
    value: f64,
    sign: SignSource,
}

/// Positions of a coefficient file's columns (`sign_in_source` is optional).
struct Columns {
    equation: usize,
    response: usize,
    factor: usize,
    level: usize,
    coefficient: usize,
    sign: Option<usize>,
}

/// Every line of a coefficient file: the header's columns, then one coefficient a line.
fn read_coefficient_lines(source_name: &str, text: &str) -> Result<Vec<RawCoefficient>> {
    let err = |line: u64, message: String| coefficients_error(source_name, line, message);
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header: Vec<String> = rdr
        .headers()
        .map_err(|e| err(1, e.to_string()))?
        .iter()
        .map(|h| h.to_ascii_lowercase())
        .collect();
    let col = |name: &str| -> Result<usize> {
        header.iter().position(|h| h == name).ok_or_else(|| {
            err(
                1,
                format!(
                    "missing column `{name}`; the header has: {}",
                    header.join(", ")
                ),
            )
        })
    };
    let cols = Columns {
        equation: col("equation")?,
        response: col("response")?,
        factor: col("factor")?,
        level: col("level")?,
        coefficient: col("coefficient")?,
        sign: header.iter().position(|h| h == "sign_in_source"),
    };
    let mut raws = Vec::new();
    for rec in rdr.records() {
        let rec =
            rec.map_err(|e| err(e.position().map(|p| p.line()).unwrap_or(0), e.to_string()))?;
        raws.push(coefficient_line(source_name, &rec, &cols)?);
    }
    if raws.is_empty() {
        return Err(err(1, "no coefficients".into()));
    }
    Ok(raws)
}

/// One record of a coefficient file: a finite coefficient, a known sign source, an equation
/// and a response.
fn coefficient_line(
    source_name: &str,
    rec: &csv::StringRecord,
    cols: &Columns,
) -> Result<RawCoefficient> {
    let err = |line: u64, message: String| coefficients_error(source_name, line, message);
    let line = rec.position().map(|p| p.line()).unwrap_or(0);
    let get = |i: usize| rec.get(i).unwrap_or("").to_string();
    let vtext = get(cols.coefficient);
    let value: f64 = vtext
        .parse()
        .ok()
        .filter(|v: &f64| v.is_finite())
        .ok_or_else(|| {
            err(
                line,
                format!("coefficient '{vtext}' is not a finite number"),
            )
        })?;
    let sign = match cols
        .sign
        .map(get)
        .unwrap_or_default()
        .to_ascii_lowercase()
        .as_str()
    {
        "" | "printed" => SignSource::Printed,
        "missing" | "reconstructed" => SignSource::Reconstructed,
        "fitted" => SignSource::Fitted,
        "override" => SignSource::Override,
        other => {
            return Err(err(
                line,
                format!("sign_in_source '{other}' is not printed, missing, fitted or override"),
            ))
        }
    };
    let equation = get(cols.equation);
    let response = get(cols.response);
    if equation.is_empty() || response.is_empty() {
        return Err(err(line, "equation and response must not be empty".into()));
    }
    Ok(RawCoefficient {
        line,
        equation,
        response,
        factor: get(cols.factor).to_ascii_lowercase(),
        level: get(cols.level),
        value,
        sign,
    })
}

/// The factors of a coefficient file: their names and specs.
fn factors_of(raws: &[RawCoefficient]) -> (Vec<String>, Vec<FactorSpec>) {
    // Factors: the standard ones in their order, with standard levels when every level in the
    // file is one of them; other factors (from `fit --any-levels`) with the file's levels.
    let mut names: Vec<String> = Vec::new();
    for r in raws.iter().filter(|r| r.factor != "constant") {
        if !names.contains(&r.factor) {
            names.push(r.factor.clone());
        }
    }
    let std_order = standard_factors();
    names.sort_by_key(|n| {
        std_order
            .iter()
            .position(|f| &f.name == n)
            .unwrap_or(usize::MAX)
    });
    let factors: Vec<FactorSpec> = names
        .iter()
        .map(|n| {
            let levels: Vec<String> = raws
                .iter()
                .filter(|r| &r.factor == n)
                .map(|r| r.level.clone())
                .collect();
            match standard_factor(n) {
                Some(s) if levels.iter().all(|l| s.parse_level(l).is_some()) => s,
                _ => FactorSpec::open(n, &levels),
            }
        })
        .collect();
    (names, factors)
}

/// The equations of a coefficient file: one per response, each with one constant and each
/// factor level's effect at most once.
fn assemble_equations(
    source_name: &str,
    raws: &[RawCoefficient],
    names: &[String],
    factors: &[FactorSpec],
) -> Result<Vec<Equation>> {
    let err = |line: u64, message: String| coefficients_error(source_name, line, message);
    let mut equations: Vec<Equation> = Vec::new();
    let mut intercept_seen: Vec<bool> = Vec::new();
    for r in raws {
        let idx = match equations.iter().position(|e| e.equation == r.equation) {
            Some(i) => {
                if equations[i].response != r.response {
                    return Err(err(
                        r.line,
                        format!(
                            "equation {} is for response `{}` above, `{}` here",
                            r.equation, equations[i].response, r.response
                        ),
                    ));
                }
                i
            }
            None => {
                if equations.iter().any(|e| e.response == r.response) {
                    return Err(err(
                        r.line,
                        format!("response `{}` has two equations", r.response),
                    ));
                }
                equations.push(Equation {
                    equation: r.equation.clone(),
                    response: r.response.clone(),
                    intercept: f64::NAN,
                    effects: factors.iter().map(|f| vec![None; f.levels.len()]).collect(),
                });
                intercept_seen.push(false);
                equations.len() - 1
            }
        };
        if r.factor == "constant" {
            if intercept_seen[idx] {
                return Err(err(
                    r.line,
                    format!("equation {} has two constants", r.equation),
                ));
            }
            intercept_seen[idx] = true;
            equations[idx].intercept = r.value;
            continue;
        }
        let f = names.iter().position(|n| *n == r.factor).unwrap_or(0);
        let l = factors[f].parse_level(&r.level).ok_or_else(|| {
            err(
                r.line,
                format!("unknown level '{}' of {}", r.level, factors[f].name),
            )
        })?;
        let slot = &mut equations[idx].effects[f][l];
        if slot.is_some() {
            return Err(err(
                r.line,
                format!(
                    "equation {} gives {} = {} twice",
                    r.equation, r.factor, r.level
                ),
            ));
        }
        *slot = Some(Coefficient {
            value: r.value,
            sign: r.sign,
        });
    }
    for (e, seen) in equations.iter().zip(&intercept_seen) {
        if !seen {
            return Err(err(
                1,
                format!("equation {} has no constant term", e.equation),
            ));
        }
    }
    Ok(equations)
}

impl CoefficientSet {
    /// The published Eqs 2.7–2.11.
    pub fn published() -> CoefficientSet {
        // The bundled file is checked by the tests; a parse failure here is a build defect.
        CoefficientSet::parse(PUBLISHED_SOURCE, PUBLISHED_CSV).expect("bundled coefficients parse")
    }

    /// Parses a coefficient file (format in the module docs).
    pub fn parse(source_name: &str, text: &str) -> Result<CoefficientSet> {
        let raws = read_coefficient_lines(source_name, text)?;
        let (names, factors) = factors_of(&raws);
        let equations = assemble_equations(source_name, &raws, &names, &factors)?;
        Ok(CoefficientSet {
            source: source_name.to_string(),
            factors,
            equations,
        })
    }

    /// Writes the set in the coefficient-file format (parseable by [`CoefficientSet::parse`]).
    pub fn to_csv(&self) -> String {
        let mut w = csv::Writer::from_writer(Vec::new());
        let _ = w.write_record([
            "equation",
            "response",
            "factor",
            "level",
            "coefficient",
            "sign_in_source",
        ]);
        for e in &self.equations {
            let _ = w.write_record([
                &e.equation,
                &e.response,
                "constant",
                "",
                &format!("{}", e.intercept),
                "fitted",
            ]);
            for (f, spec) in self.factors.iter().enumerate() {
                for (l, c) in e.effects[f].iter().enumerate() {
                    if let Some(c) = c {
                        let sign = match c.sign {
                            SignSource::Printed => "printed",
                            SignSource::Reconstructed => "missing",
                            SignSource::Fitted => "fitted",
                            SignSource::Override => "override",
                        };
                        let _ = w.write_record([
                            e.equation.as_str(),
                            &e.response,
                            &spec.name,
                            &spec.levels[l].key,
                            &format!("{}", c.value),
                            sign,
                        ]);
                    }
                }
            }
        }
        String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
    }

    /// Index of the equation named by its number (`2.9`) or its response (`channel_b_score`).
    pub fn equation_index(&self, name: &str) -> Option<usize> {
        let n = name
            .trim()
            .trim_start_matches("eq")
            .trim_start_matches("Eq")
            .trim();
        self.equations
            .iter()
            .position(|e| e.equation == n || e.response == name.trim())
    }

    /// Index of the factor `name`.
    pub fn factor_index(&self, name: &str) -> Option<usize> {
        let n = name.trim().to_ascii_lowercase();
        self.factors.iter().position(|f| f.name == n)
    }

    /// Every level combination, the first factor varying slowest.
    pub fn all_settings(&self) -> Vec<PrintSettings> {
        grid(
            &self
                .factors
                .iter()
                .map(|f| (0..f.levels.len()).collect())
                .collect::<Vec<_>>(),
        )
    }

    /// Applies a user override (`--override EQ:FACTOR:LEVEL=VALUE`).
    pub fn apply_override(&mut self, o: &Override) -> Result<()> {
        let bad = |expected: String| PrintingError::InvalidParameter {
            name: "override".into(),
            value: o.text.clone(),
            expected,
        };
        let e = self.equation_index(&o.equation).ok_or_else(|| {
            bad(format!(
                "no equation '{}' (known: {})",
                o.equation,
                self.equations
                    .iter()
                    .map(|e| format!("{}/{}", e.equation, e.response))
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })?;
        let f = self.factor_index(&o.factor).ok_or_else(|| {
            bad(format!(
                "no factor '{}' (known: {})",
                o.factor,
                self.factors
                    .iter()
                    .map(|f| f.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })?;
        let l = self.factors[f].parse_level(&o.level).ok_or_else(|| {
            bad(format!(
                "no level '{}' of {} (known: {})",
                o.level,
                o.factor,
                self.factors[f].level_list()
            ))
        })?;
        self.equations[e].effects[f][l] = Some(Coefficient {
            value: o.value,
            sign: SignSource::Override,
        });
        Ok(())
    }
}

/// Cartesian product of per-factor level choices, the first factor varying slowest.
pub fn grid(choices: &[Vec<usize>]) -> Vec<PrintSettings> {
    let mut out = vec![PrintSettings(Vec::new())];
    for c in choices {
        out = out
            .into_iter()
            .flat_map(|s| {
                c.iter().map(move |&l| {
                    let mut v = s.0.clone();
                    v.push(l);
                    PrintSettings(v)
                })
            })
            .collect();
    }
    out
}

/// A user's replacement of one coefficient: `EQ:FACTOR:LEVEL=VALUE`, e.g. `2.9:orientation_deg:90=0.1667`.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// The text as given, for messages.
    pub text: String,
    /// Equation number (`2.9`) or response name (`channel_b_score`).
    pub equation: String,
    /// Factor column name (`orientation_deg`).
    pub factor: String,
    /// Level as written (`90`).
    pub level: String,
    /// The coefficient replacing the one in the set, in the response's unit.
    pub value: f64,
}

impl std::str::FromStr for Override {
    type Err = PrintingError;
    fn from_str(s: &str) -> Result<Override> {
        let bad = || PrintingError::InvalidParameter {
            name: "override".into(),
            value: s.into(),
            expected: "EQ:FACTOR:LEVEL=VALUE, e.g. 2.9:orientation_deg:90=0.1667".into(),
        };
        let (lhs, v) = s.split_once('=').ok_or_else(bad)?;
        let parts: Vec<&str> = lhs.split(':').collect();
        let [e, f, l] = parts.as_slice() else {
            return Err(bad());
        };
        let value: f64 = v
            .trim()
            .parse()
            .ok()
            .filter(|x: &f64| x.is_finite())
            .ok_or_else(bad)?;
        Ok(Override {
            text: s.into(),
            equation: e.trim().into(),
            factor: f.trim().into(),
            level: l.trim().into(),
            value,
        })
    }
}

/// What to do with a factor whose effects do not sum to zero (Eqs 2.9 and 2.10's orientation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub enum InconsistencyPolicy {
    /// Leave the factor out of that equation: the prediction is averaged over its levels (exact
    /// whichever printed sign is wrong, since corrected effects average to zero). Default.
    #[default]
    OmitFactor,
    /// Use the coefficients as printed (flagged in the output).
    AsPrinted,
    /// Refuse to predict.
    Fail,
}

/// A coefficient set with the inconsistency decisions taken.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ResolvedModel {
    /// The coefficient set the decisions apply to.
    pub set: CoefficientSet,
    /// The policy applied to the factors in `violations`.
    pub policy: InconsistencyPolicy,
    /// Every factor whose effects do not sum to zero.
    pub violations: Vec<SumToZero>,
    /// `(equation index, factor index)` left out under [`InconsistencyPolicy::OmitFactor`].
    pub omitted: Vec<(usize, usize)>,
}

/// Checks `set` and applies `policy` to the factors whose effects do not sum to zero.
pub fn resolve(set: CoefficientSet, policy: InconsistencyPolicy) -> Result<ResolvedModel> {
    let violations = sum_to_zero_violations(&set);
    let mut omitted = Vec::new();
    match policy {
        InconsistencyPolicy::Fail if !violations.is_empty() => {
            return Err(PrintingError::Inconsistent {
                summary: violations
                    .iter()
                    .map(|v| v.to_string())
                    .collect::<Vec<_>>()
                    .join("; "),
            })
        }
        InconsistencyPolicy::OmitFactor => {
            for v in &violations {
                omitted.push((v.equation_index, v.factor_index));
            }
        }
        _ => {}
    }
    Ok(ResolvedModel {
        set,
        policy,
        violations,
        omitted,
    })
}

impl ResolvedModel {
    /// Predicted value of equation `eq` at `settings`.
    pub fn predict(&self, eq: usize, settings: &PrintSettings) -> Result<f64> {
        let e = &self.set.equations[eq];
        let mut y = e.intercept;
        for (f, &l) in settings.0.iter().enumerate() {
            if self.omitted.contains(&(eq, f)) {
                continue;
            }
            match e.effects[f][l] {
                Some(c) => y += c.value,
                None => {
                    return Err(PrintingError::MissingCoefficient {
                        equation: e.equation.clone(),
                        response: e.response.clone(),
                        factor: self.set.factors[f].name.clone(),
                        level: self.set.factors[f].levels[l].key.clone(),
                    })
                }
            }
        }
        Ok(y)
    }

    /// Factor names left out of equation `eq`.
    pub fn omitted_factors(&self, eq: usize) -> Vec<&str> {
        self.omitted
            .iter()
            .filter(|(e, _)| *e == eq)
            .map(|(_, f)| self.set.factors[*f].name.as_str())
            .collect()
    }

    /// Human-readable notes on what was done with inconsistent coefficients (empty when none).
    pub fn notes(&self) -> Vec<String> {
        self.violations
            .iter()
            .map(|v| match self.policy {
                InconsistencyPolicy::OmitFactor => format!(
                    "{v}: {} left out of Eq {} (predictions averaged over its levels; \
                     use --override to set the intended effects, or --inconsistent as-printed)",
                    v.factor, v.equation
                ),
                _ => format!("{v}: used as printed (--inconsistent as-printed)"),
            })
            .collect()
    }

    /// Parses `name=level` choices into settings; `None` entries mean "every level".
    pub fn level_choices(&self, given: &[(String, Vec<String>)]) -> Result<Vec<Vec<usize>>> {
        let mut out: Vec<Option<Vec<usize>>> = vec![None; self.set.factors.len()];
        for (name, levels) in given {
            let f = self
                .set
                .factor_index(name)
                .ok_or_else(|| PrintingError::UnknownFactor {
                    name: name.clone(),
                    expected: self
                        .set
                        .factors
                        .iter()
                        .map(|f| f.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", "),
                })?;
            let spec = &self.set.factors[f];
            let mut idx = Vec::new();
            for l in levels {
                let i = spec
                    .parse_level(l)
                    .ok_or_else(|| PrintingError::InvalidParameter {
                        name: spec.name.clone(),
                        value: l.clone(),
                        expected: format!("one of {}", spec.level_list()),
                    })?;
                if !idx.contains(&i) {
                    idx.push(i);
                }
            }
            out[f] = Some(idx);
        }
        Ok(out
            .into_iter()
            .enumerate()
            .map(|(f, o)| o.unwrap_or_else(|| (0..self.set.factors[f].levels.len()).collect()))
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn published_set_has_five_equations_over_five_factors() {
        let s = CoefficientSet::published();
        assert_eq!(s.equations.len(), 5);
        assert_eq!(s.factors.len(), 5);
        for e in &s.equations {
            for (f, spec) in s.factors.iter().enumerate() {
                assert_eq!(e.effects[f].len(), spec.levels.len());
                assert!(
                    e.effects[f].iter().all(Option::is_some),
                    "Eq {} {}",
                    e.equation,
                    spec.name
                );
            }
        }
        assert_eq!(s.all_settings().len(), 3 * 2 * 2 * 2 * 3);
    }

    #[test]
    fn csv_round_trip() {
        let s = CoefficientSet::published();
        let back = CoefficientSet::parse("x", &s.to_csv()).unwrap();
        assert_eq!(back.factors, s.factors);
        for (a, b) in back.equations.iter().zip(&s.equations) {
            assert_eq!(a.intercept, b.intercept);
            for (fa, fb) in a.effects.iter().zip(&b.effects) {
                for (ca, cb) in fa.iter().zip(fb) {
                    assert_eq!(ca.unwrap().value, cb.unwrap().value);
                }
            }
        }
    }

    #[test]
    fn bad_coefficient_file_names_line() {
        // An unknown printer makes the factor open-levelled (a fitted `--any-levels` model).
        let s = CoefficientSet::parse(
            "c.csv",
            "equation,response,factor,level,coefficient\n1,y,constant,,1\n1,y,printer,prusa,2\n",
        )
        .unwrap();
        assert_eq!(s.factors[0].levels[0].key, "prusa");
        let e = CoefficientSet::parse(
            "c.csv",
            "equation,response,factor,level,coefficient\n1,y,constant,,x\n",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("c.csv, line 2") && e.contains("'x'"), "{e}");
    }

    #[test]
    fn override_parses_and_applies() {
        let mut s = CoefficientSet::published();
        let o: Override = "2.9:orientation_deg:90=0.1667".parse().unwrap();
        s.apply_override(&o).unwrap();
        let e = s.equation_index("channel_b_score").unwrap();
        let f = s.factor_index("orientation_deg").unwrap();
        assert_eq!(s.equations[e].effects[f][1].unwrap().value, 0.1667);
        assert!("2.9:orientation=".parse::<Override>().is_err());
        let bad: Override = "2.9:orientation_deg:60=1".parse().unwrap();
        assert!(s
            .apply_override(&bad)
            .unwrap_err()
            .to_string()
            .contains("no level '60'"));
    }
}
