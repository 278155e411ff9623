//! Synthetic measurement sets drawn from a coefficient set: the dissertation's design (§2.7.1,
//! every printer × resin batch holds 3 channel diameters × 2 orientations × 2 layer heights ×
//! `duplicates` parts — 36 for 3 duplicates) with Gaussian noise, and optionally parts lost at
//! random (unbalanced designs) or single measurements missing.
//!
//! Used to test `fit` against known truth and to plan experiments (how many parts make an effect
//! significant). The noise σ per response defaults to the one Table 2.9's R² implies
//! ([`super::check::implied_anova`]).

use super::data::{Observation, PrintMeasurements};
use super::error::{PrintingError, Result};
use super::model::ResolvedModel;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use statrs::distribution::Normal;

/// What to draw.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulationOptions {
    /// Parts per level combination (3 in the dissertation: 36 parts per batch).
    pub duplicates: usize,
    /// Noise standard deviation per equation of the model (response units).
    pub noise_sd: Vec<f64>,
    /// Seed of the random draws (the same seed gives the same set).
    pub seed: u64,
    /// Probability that a part is lost (row dropped).
    pub drop_fraction: f64,
    /// Probability that one measurement of a part is missing (empty cell).
    pub missing_fraction: f64,
}

fn fraction(name: &str, v: f64) -> Result<f64> {
    if (0.0..1.0).contains(&v) {
        Ok(v)
    } else {
        Err(PrintingError::InvalidParameter {
            name: name.into(),
            value: v.to_string(),
            expected: "in [0, 1)".into(),
        })
    }
}

/// Draws a dataset from `model` (its predictions, with its inconsistency decisions, are the truth).
pub fn simulate(model: &ResolvedModel, opts: &SimulationOptions) -> Result<PrintMeasurements> {
    if opts.duplicates == 0 {
        return Err(PrintingError::InvalidParameter {
            name: "duplicates".into(),
            value: "0".into(),
            expected: "≥ 1".into(),
        });
    }
    let neq = model.set.equations.len();
    if opts.noise_sd.len() != neq {
        return Err(PrintingError::InvalidParameter {
            name: "noise_sd".into(),
            value: format!("{:?}", opts.noise_sd),
            expected: format!("one value per equation ({neq})"),
        });
    }
    let drop = fraction("drop_fraction", opts.drop_fraction)?;
    let missing = fraction("missing_fraction", opts.missing_fraction)?;
    let noise: Vec<Normal> = opts
        .noise_sd
        .iter()
        .map(|&sd| {
            Normal::new(0.0, sd).map_err(|_| PrintingError::InvalidParameter {
                name: "noise_sd".into(),
                value: sd.to_string(),
                expected: "finite and ≥ 0".into(),
            })
        })
        .collect::<Result<_>>()?;
    let mut rng = StdRng::seed_from_u64(opts.seed);
    let mut rows = Vec::new();
    for s in model.set.all_settings() {
        let truth: Vec<f64> = (0..neq)
            .map(|e| model.predict(e, &s))
            .collect::<Result<_>>()?;
        for _ in 0..opts.duplicates {
            let values: Vec<Option<f64>> = truth
                .iter()
                .zip(&noise)
                .map(|(t, n)| {
                    let v = t + rng.sample(n);
                    (rng.random::<f64>() >= missing).then_some(v)
                })
                .collect();
            if rng.random::<f64>() < drop {
                continue;
            }
            rows.push(Observation {
                line: rows.len() as u64 + 2,
                levels: s.0.clone(),
                values,
            });
        }
    }
    Ok(PrintMeasurements {
        path: format!("simulated (seed {})", opts.seed),
        factors: model.set.factors.clone(),
        responses: model
            .set
            .equations
            .iter()
            .map(|e| e.response.clone())
            .collect(),
        rows,
        ignored_columns: vec![],
    })
}
