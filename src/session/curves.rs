//! Model curves of a session (`fit-modulus/curves.json`, `validate/curves.json`): the model
//! stages write the curves the report draws, so the report reads stage results only and never
//! re-fits.
//!
//! A curve is the model's bend angle θ (degrees) as a function of tendon tension T (newtons).
//! Each curve carries its **domain**: the tension and angle range where the model's parameters
//! were identified and the data lie. The points inside the domain are `points`;
//! `extrapolated_below` / `extrapolated_above` hold the model beyond the measured angles (drawn
//! dashed, labelled "extrapolated"). A curve
//! is never drawn where the model gives no value (μ ≤ 0, beyond its angle limit, a solver that
//! did not converge) or outside the joint lengths the μ(L, θ) surface was fitted on: such a
//! curve is listed in `omitted` with its reason, for the plot's caption. Every curve is a
//! function of tension — tension strictly increasing along every part — which
//! [`ModelCurve::check`] verifies and the writers enforce, so a fold cannot be drawn.
//!
//! The quasi-static curve of a single module of length L is T(θ) of Eqs 3.22–3.23 with the
//! fitted μ(L, θ) of Eq 4.5, evaluated on an angle grid; the virtual-work curves of a
//! multi-joint module are the identified model's joint angles at the measured tensions
//! (Section 3.3, Eq 3.39 and its friction terms).

use crate::modulus::invert::InversionModel;
use crate::modulus::report::FitModulusReport;
use crate::output::{OutDir, OutputError};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// File name of a stage's model curves.
pub const CURVES_FILE: &str = "curves.json";

/// One point of a model curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    /// Tendon tension (N).
    pub tension_n: f64,
    /// The model's bend angle (°).
    pub bend_deg: f64,
}

/// Where a curve holds: the tension and angle ranges of its identified, measured part.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Domain {
    /// Lowest tension of the domain (N).
    pub tension_min_n: f64,
    /// Highest tension of the domain (N).
    pub tension_max_n: f64,
    /// Lowest bend angle of the domain (°).
    pub bend_min_deg: f64,
    /// Highest bend angle of the domain (°).
    pub bend_max_deg: f64,
}

impl Domain {
    /// True when `p` lies inside the domain (both ranges, with a relative tolerance of 1e-9).
    pub fn contains(&self, p: &CurvePoint) -> bool {
        let within = |v: f64, lo: f64, hi: f64| {
            let tol = 1e-9 * lo.abs().max(hi.abs()).max(1.0);
            v >= lo - tol && v <= hi + tol
        };
        within(p.tension_n, self.tension_min_n, self.tension_max_n)
            && within(p.bend_deg, self.bend_min_deg, self.bend_max_deg)
    }
}

/// A model curve of one joint of one dataset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelCurve {
    /// The dataset's name in the session.
    pub dataset: String,
    /// Joint number, 1 = base.
    pub joint: usize,
    /// What the curve is (model, equations, parameters).
    pub model: String,
    /// Where the curve holds (drawn solid).
    pub domain: Domain,
    /// The curve inside its domain, by increasing tension.
    pub points: Vec<CurvePoint>,
    /// The model beyond the measured angles, below and above the domain, each by increasing
    /// tension and ending (below) or starting (above) at the domain's edge; drawn dashed.
    pub extrapolated_below: Vec<CurvePoint>,
    /// The part above the domain (see `extrapolated_below`).
    pub extrapolated_above: Vec<CurvePoint>,
}

impl ModelCurve {
    /// Checks the curve's invariants: every point finite, `points` inside the domain, the
    /// extrapolated parts outside it (but for the point where they join it), tension strictly
    /// increasing along each.
    pub fn check(&self) -> Result<(), String> {
        let increasing = |v: &[CurvePoint]| v.windows(2).all(|w| w[1].tension_n > w[0].tension_n);
        let finite = |v: &[CurvePoint]| {
            v.iter()
                .all(|p| p.tension_n.is_finite() && p.bend_deg.is_finite())
        };
        let parts = [
            &self.points,
            &self.extrapolated_below,
            &self.extrapolated_above,
        ];
        if !parts.iter().all(|p| finite(p)) {
            return Err(format!(
                "{} joint {}: a point is not finite",
                self.dataset, self.joint
            ));
        }
        let below = self
            .extrapolated_below
            .split_last()
            .map_or(&[][..], |x| x.1);
        let above = self
            .extrapolated_above
            .split_first()
            .map_or(&[][..], |x| x.1);
        if !parts.iter().all(|p| increasing(p))
            || below
                .iter()
                .any(|p| p.tension_n >= self.domain.tension_min_n)
            || above
                .iter()
                .any(|p| p.tension_n <= self.domain.tension_max_n)
        {
            return Err(format!(
                "{} joint {}: tension does not increase along the curve (not a function of tension)",
                self.dataset, self.joint
            ));
        }
        if let Some(p) = self.points.iter().find(|p| !self.domain.contains(p)) {
            return Err(format!(
                "{} joint {}: point ({} N, {}°) outside the curve's domain",
                self.dataset, self.joint, p.tension_n, p.bend_deg
            ));
        }
        Ok(())
    }
}

/// A curve the model cannot give, and why (for the plot's caption).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OmittedCurve {
    /// The dataset's name in the session.
    pub dataset: String,
    /// Joint number, 1 = base (0: every joint of the dataset).
    pub joint: usize,
    /// The model that gave no curve.
    pub model: String,
    /// Why (μ ≤ 0, outside the fitted lengths, not converged, …).
    pub reason: String,
}

/// The curves one stage wrote.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CurveSet {
    /// The curves drawn.
    pub curves: Vec<ModelCurve>,
    /// The curves the model could not give, with the reason.
    pub omitted: Vec<OmittedCurve>,
}

/// Reading a curves file failed.
#[derive(Debug, thiserror::Error)]
pub enum CurvesError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// The system's error.
        source: std::io::Error,
    },
    /// The file is not a curves.json.
    #[error("{path}: not a curves file: {source}")]
    Parse {
        /// The file.
        path: String,
        /// The JSON error, with line and column.
        source: serde_json::Error,
    },
    /// A curve breaks its own contract (a point outside its domain, tension not increasing).
    #[error("{path}: {reason}")]
    Invalid {
        /// The file.
        path: String,
        /// What is wrong.
        reason: String,
    },
}

impl CurveSet {
    /// Adds a curve or, when it breaks an invariant, an omitted entry with the reason.
    pub fn push(&mut self, c: Result<ModelCurve, OmittedCurve>) {
        match c {
            Ok(c) => match c.check() {
                Ok(()) => self.curves.push(c),
                Err(reason) => self.omitted.push(OmittedCurve {
                    dataset: c.dataset,
                    joint: c.joint,
                    model: c.model,
                    reason,
                }),
            },
            Err(o) => self.omitted.push(o),
        }
    }

    /// The curves and omissions of `dataset`.
    pub fn of<'a>(
        &'a self,
        dataset: &'a str,
    ) -> (
        impl Iterator<Item = &'a ModelCurve> + 'a,
        impl Iterator<Item = &'a OmittedCurve> + 'a,
    ) {
        (
            self.curves.iter().filter(move |c| c.dataset == dataset),
            self.omitted.iter().filter(move |c| c.dataset == dataset),
        )
    }

    /// Writes [`CURVES_FILE`] into `out`.
    pub fn write(&self, out: &OutDir) -> Result<(), OutputError> {
        let text = serde_json::to_string_pretty(self).unwrap_or_default();
        out.write(CURVES_FILE, text.as_bytes())
    }

    /// Reads a curves file and checks every curve's invariants.
    pub fn read(path: &Path) -> Result<CurveSet, CurvesError> {
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| CurvesError::Read {
            path: p.clone(),
            source,
        })?;
        let set: CurveSet = serde_json::from_str(&text).map_err(|source| CurvesError::Parse {
            path: p.clone(),
            source,
        })?;
        for c in &set.curves {
            c.check().map_err(|reason| CurvesError::Invalid {
                path: p.clone(),
                reason,
            })?;
        }
        Ok(set)
    }
}

/// Model label of the quasi-static curves.
pub const QUASI_STATIC: &str = "quasi-static model, fitted μ(L, θ) (Eqs 3.22–3.23, 4.5)";

/// Angle grid steps of a quasi-static curve over its domain.
const QS_STEPS: usize = 40;
/// The dashed extrapolation reaches down to 0° and up to this factor × the largest measured
/// angle, where the model still gives a value.
const QS_EXTRAPOLATE_ABOVE: f64 = 1.1;

/// The quasi-static curve of the single-module dataset `dataset` (joint length `length_mm`,
/// module `module` in `spec`), whose measured angles span `measured_deg`, with the surface of
/// `fit`: drawn over the measured angles that lie inside the surface's fitted angles, dashed
/// beyond down to 0° and up to 1.1 × the largest measured angle, as long as the model gives an
/// increasing tension. `Err` when the length is outside the fitted lengths, or the model has no
/// value or folds (T not increasing in θ) inside the domain.
pub fn quasi_static_curve(
    dataset: &str,
    length_mm: f64,
    module: &crate::mechanics::ModuleDimensions,
    measured_deg: (f64, f64),
    fit: &FitModulusReport,
    spec: &InversionModel,
) -> Result<ModelCurve, OmittedCurve> {
    let omit = |reason: String| OmittedCurve {
        dataset: dataset.to_string(),
        joint: 1,
        model: QUASI_STATIC.to_string(),
        reason,
    };
    let (fit_lo, fit_hi) = surface_angles(fit, length_mm).map_err(omit)?;
    let (lo, hi) = (measured_deg.0.max(fit_lo), measured_deg.1.min(fit_hi));
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(omit(format!(
            "the measured angles {:.1}–{:.1}° do not overlap the angles the surface was fitted on \
             ({fit_lo:.1}–{fit_hi:.1}°)",
            measured_deg.0, measured_deg.1
        )));
    }
    let tension = |deg: f64| -> Result<f64, String> {
        let th = deg.to_radians();
        let mu = fit.fit.predict(length_mm, th);
        if mu.is_nan() || mu <= 0.0 {
            return Err(format!(
                "the fitted μ(L, θ) is {mu:.3} N/mm² ≤ 0 at θ = {deg:.1}°"
            ));
        }
        let t = spec
            .model_of(module, length_mm, mu)
            .and_then(|m| m.tension_n(th))
            .map_err(|e| format!("the model gives no tension at θ = {deg:.1}°: {e}"))?;
        if t.is_finite() {
            Ok(t)
        } else {
            Err(format!(
                "the model's tension is not finite at θ = {deg:.1}°"
            ))
        }
    };
    let mut points = Vec::with_capacity(QS_STEPS + 1);
    for k in 0..=QS_STEPS {
        let deg = lo + (hi - lo) * k as f64 / QS_STEPS as f64;
        let t = tension(deg).map_err(|e| omit(format!("{e}, inside the measured angles")))?;
        if let Some(prev) = points.last().map(|p: &CurvePoint| p.tension_n) {
            if t <= prev {
                return Err(omit(format!(
                    "with the fitted μ(L, θ) the model's tension decreases at θ = {deg:.1}° \
                     (the curve would fold back): no curve is drawn"
                )));
            }
        }
        points.push(CurvePoint {
            tension_n: t,
            bend_deg: deg,
        });
    }
    let domain = Domain {
        tension_min_n: points[0].tension_n,
        tension_max_n: points[QS_STEPS].tension_n,
        bend_min_deg: lo,
        bend_max_deg: hi,
    };
    // Dashed beyond: walk outwards while the model gives a value and T keeps its order.
    let step = (hi - lo) / QS_STEPS as f64;
    let mut below = extrapolate(&tension, lo, -step, 0.0, domain.tension_min_n);
    below.reverse();
    let top = QS_EXTRAPOLATE_ABOVE * measured_deg.1;
    let above = extrapolate(&tension, hi, step, top, domain.tension_max_n);
    // The domain's ends join the dashed parts to the solid one.
    let mut extrapolated_below = below;
    if !extrapolated_below.is_empty() {
        extrapolated_below.push(points[0]);
    }
    let mut extrapolated_above = Vec::new();
    if !above.is_empty() {
        extrapolated_above.push(points[QS_STEPS]);
        extrapolated_above.extend(above);
    }
    Ok(ModelCurve {
        dataset: dataset.to_string(),
        joint: 1,
        model: QUASI_STATIC.to_string(),
        domain,
        points,
        extrapolated_below,
        extrapolated_above,
    })
}

/// The angles (deg) the μ(L, θ) surface was fitted on at `length_mm` (over all fitted lengths
/// when this length was not one of them), or why the surface does not hold at this length.
fn surface_angles(fit: &FitModulusReport, length_mm: f64) -> Result<(f64, f64), String> {
    let fitted: Vec<_> = fit.lengths.iter().filter(|l| !l.excluded).collect();
    let lmin = fitted
        .iter()
        .map(|l| l.length_mm)
        .fold(f64::INFINITY, f64::min);
    let lmax = fitted
        .iter()
        .map(|l| l.length_mm)
        .fold(f64::NEG_INFINITY, f64::max);
    if fitted.is_empty() || length_mm < lmin - 1e-9 || length_mm > lmax + 1e-9 {
        let why = if fit
            .excluded_lengths_mm
            .iter()
            .any(|e| (e - length_mm).abs() < 1e-9)
        {
            " (this length is excluded from the fit in session.toml's [fit])"
        } else {
            ""
        };
        return Err(format!(
            "L = {length_mm} mm is outside the joint lengths the μ(L, θ) surface was fitted on \
             ({lmin}–{lmax} mm){why}: the model has no identified μ here"
        ));
    }
    // The surface's angles: at this length when it was fitted, else over all fitted lengths.
    let (fit_lo, fit_hi) = match fitted
        .iter()
        .find(|l| (l.length_mm - length_mm).abs() < 1e-9)
    {
        Some(l) => (l.theta_min_deg, l.theta_max_deg),
        None => (
            fitted
                .iter()
                .map(|l| l.theta_min_deg)
                .fold(f64::INFINITY, f64::min),
            fitted
                .iter()
                .map(|l| l.theta_max_deg)
                .fold(f64::NEG_INFINITY, f64::max),
        ),
    };
    Ok((fit_lo, fit_hi))
}

/// The model's points from `from_deg` outwards by `step_deg` (negative: down) while the angle
/// stays on this side of `limit_deg` (exclusive below 0°), the model gives a tension and the
/// tension keeps moving away from `edge_n` (the domain's tension at `from_deg`), in walking
/// order.
fn extrapolate(
    tension: &dyn Fn(f64) -> Result<f64, String>,
    from_deg: f64,
    step_deg: f64,
    limit_deg: f64,
    edge_n: f64,
) -> Vec<CurvePoint> {
    let mut out = Vec::new();
    let mut last = edge_n;
    let mut deg = from_deg + step_deg;
    let inside = |d: f64| {
        if step_deg < 0.0 {
            d > limit_deg
        } else {
            d <= limit_deg + 1e-12
        }
    };
    while inside(deg) {
        match tension(deg) {
            Ok(t) if (t - last) * step_deg.signum() > 0.0 => {
                out.push(CurvePoint {
                    tension_n: t,
                    bend_deg: deg,
                });
                last = t;
            }
            _ => break,
        }
        deg += step_deg;
    }
    out
}

/// Virtual-work curves of the multi-joint dataset `dataset`: joint angles `predicted_deg[row][j]`
/// at the measured tensions `tensions_n` (one row per tension) of the identified `model`; the
/// domain is the measured tension range (the model is evaluated at the data only).
pub fn virtual_work_curves(
    dataset: &str,
    model: &str,
    tensions_n: &[f64],
    predicted_deg: &[Vec<f64>],
    joints: usize,
) -> Vec<Result<ModelCurve, OmittedCurve>> {
    (0..joints)
        .map(|j| {
            let mut pts: Vec<CurvePoint> = tensions_n
                .iter()
                .zip(predicted_deg)
                .filter_map(|(t, p)| {
                    Some(CurvePoint {
                        tension_n: *t,
                        bend_deg: *p.get(j)?,
                    })
                })
                .filter(|p| p.tension_n.is_finite() && p.bend_deg.is_finite())
                .collect();
            pts.sort_by(|a, b| a.tension_n.total_cmp(&b.tension_n));
            pts.dedup_by(|b, a| b.tension_n <= a.tension_n);
            if pts.len() < 2 {
                return Err(OmittedCurve {
                    dataset: dataset.to_string(),
                    joint: j + 1,
                    model: model.to_string(),
                    reason: "the model gave fewer than two finite angles at the measured tensions"
                        .into(),
                });
            }
            let range = |f: fn(&CurvePoint) -> f64| {
                pts.iter()
                    .map(f)
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                        (a.min(v), b.max(v))
                    })
            };
            let (tl, th) = range(|p| p.tension_n);
            let (bl, bh) = range(|p| p.bend_deg);
            Ok(ModelCurve {
                dataset: dataset.to_string(),
                joint: j + 1,
                model: model.to_string(),
                domain: Domain {
                    tension_min_n: tl,
                    tension_max_n: th,
                    bend_min_deg: bl,
                    bend_max_deg: bh,
                },
                points: pts,
                extrapolated_below: Vec::new(),
                extrapolated_above: Vec::new(),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(points: Vec<(f64, f64)>) -> ModelCurve {
        let pts: Vec<CurvePoint> = points
            .into_iter()
            .map(|(t, b)| CurvePoint {
                tension_n: t,
                bend_deg: b,
            })
            .collect();
        ModelCurve {
            dataset: "d".into(),
            joint: 1,
            model: "m".into(),
            domain: Domain {
                tension_min_n: 1.0,
                tension_max_n: 3.0,
                bend_min_deg: 5.0,
                bend_max_deg: 15.0,
            },
            points: pts,
            extrapolated_below: vec![],
            extrapolated_above: vec![],
        }
    }

    #[test]
    fn a_fold_or_a_point_outside_the_domain_is_refused() {
        assert!(curve(vec![(1.0, 5.0), (2.0, 10.0), (3.0, 15.0)])
            .check()
            .is_ok());
        let fold = curve(vec![(1.0, 5.0), (2.0, 10.0), (1.5, 15.0)]).check();
        assert!(fold.unwrap_err().contains("not a function of tension"));
        let out = curve(vec![(1.0, 5.0), (2.0, 10.0), (3.5, 15.0)]).check();
        assert!(out.unwrap_err().contains("outside the curve's domain"));
        let mut set = CurveSet::default();
        set.push(Ok(curve(vec![(2.0, 10.0), (1.0, 5.0)])));
        assert!(set.curves.is_empty());
        assert_eq!(set.omitted.len(), 1);
    }

    #[test]
    fn a_bad_curves_file_is_named_with_what_is_wrong() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join(CURVES_FILE);
        let err = CurveSet::read(&p).unwrap_err().to_string();
        assert!(err.contains("curves.json"), "{err}");
        std::fs::write(&p, "{ not json").unwrap();
        let err = CurveSet::read(&p).unwrap_err().to_string();
        assert!(err.contains("curves.json: not a curves file"), "{err}");
        // A fold written by hand is refused on reading, with the dataset and joint.
        let mut set = CurveSet::default();
        set.curves
            .push(curve(vec![(1.0, 5.0), (2.0, 10.0), (1.5, 15.0)]));
        std::fs::write(&p, serde_json::to_string(&set).unwrap()).unwrap();
        let err = CurveSet::read(&p).unwrap_err().to_string();
        assert!(
            err.contains("d joint 1") && err.contains("not a function of tension"),
            "{err}"
        );
    }

    #[test]
    fn virtual_work_curves_follow_the_measured_tensions() {
        let c = virtual_work_curves(
            "m",
            "vw",
            &[3.0, 1.0, 2.0],
            &[vec![9.0, 4.0], vec![3.0, 1.0], vec![6.0, 2.5]],
            2,
        );
        let c1 = c[1].as_ref().unwrap();
        assert_eq!(c1.joint, 2);
        assert_eq!(c1.points.len(), 3);
        assert_eq!(c1.points[0].tension_n, 1.0);
        assert_eq!(c1.points[2].bend_deg, 4.0);
        assert_eq!(
            (c1.domain.tension_min_n, c1.domain.tension_max_n),
            (1.0, 3.0)
        );
        assert!(c1.check().is_ok());
    }
}
