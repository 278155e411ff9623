//! Quasi-static model with a modulus surface versus single-module measurements.

use crate::modulus::data::AveragedPoint;
use crate::modulus::invert::InversionModel;
use serde::Serialize;

/// Tension errors of one joint length.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LengthErrors {
    /// Joint length L (mm).
    pub length_mm: f64,
    /// Points the model could evaluate.
    pub points: usize,
    /// max |T_model − T_measured| (N).
    pub max_abs_error_n: f64,
    /// RMS of T_model − T_measured over the evaluated points (N; NaN when none).
    pub rms_error_n: f64,
    /// Points the model could not evaluate, with reasons.
    pub failures: Vec<String>,
}

/// One compared point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TensionComparison {
    /// Joint length L (mm).
    pub length_mm: f64,
    /// Case-averaged bend angle (°).
    pub bend_deg: f64,
    /// Applied tension (N).
    pub tension_n: f64,
    /// Tension the model needs to hold the angle with `mu` (N).
    pub model_tension_n: f64,
    /// Modulus μ(L, θ) used (N/mm²).
    pub mu: f64,
}

/// For each point, the tension the quasi-static model of the point's own module needs to hold
/// the measured angle with the modulus μ(L, θ), against the applied tension; grouped by joint
/// length.
pub fn tension_errors(
    points: &[AveragedPoint],
    mu: &dyn Fn(f64, f64) -> f64,
    spec: &InversionModel,
) -> (Vec<LengthErrors>, Vec<TensionComparison>) {
    let mut by_len: Vec<LengthErrors> = Vec::new();
    let mut rows = Vec::new();
    for p in points {
        let idx = match by_len.iter().position(|g| g.length_mm == p.length_mm) {
            Some(i) => i,
            None => {
                by_len.push(LengthErrors {
                    length_mm: p.length_mm,
                    points: 0,
                    max_abs_error_n: 0.0,
                    rms_error_n: 0.0,
                    failures: vec![],
                });
                by_len.len() - 1
            }
        };
        let g = &mut by_len[idx];
        let th = p.bend_deg.to_radians();
        let m = mu(p.length_mm, th);
        match spec
            .model_of(&p.module, p.length_mm, m)
            .and_then(|q| q.tension_n(th))
        {
            Ok(t) => {
                let e = t - p.tension_n;
                g.points += 1;
                g.max_abs_error_n = g.max_abs_error_n.max(e.abs());
                g.rms_error_n += e * e;
                rows.push(TensionComparison {
                    length_mm: p.length_mm,
                    bend_deg: p.bend_deg,
                    tension_n: p.tension_n,
                    model_tension_n: t,
                    mu: m,
                });
            }
            Err(e) => g.failures.push(format!(
                "T = {} N, θ = {}°, μ = {m:.4}: {e}",
                p.tension_n, p.bend_deg
            )),
        }
    }
    for g in &mut by_len {
        g.rms_error_n = if g.points > 0 {
            (g.rms_error_n / g.points as f64).sqrt()
        } else {
            f64::NAN
        };
    }
    by_len.sort_by(|a, b| a.length_mm.total_cmp(&b.length_mm));
    (by_len, rows)
}
