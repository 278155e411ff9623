//! Virtual-work model versus the multi-joint tables (Tables 4.3–4.5).

use crate::mechanics::{Coupling, Friction, Loads, VirtualWork, VwJoint, VwOptions, VwSolver};
use crate::modulus::data::MultiJointTable;
use serde::Serialize;

/// Parameters of one chain evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainParams {
    /// μ of each joint, base first (N/mm²).
    pub mu_per_joint: Vec<f64>,
    /// Friction in the joints ([`Friction::none`] for none).
    pub friction: Friction,
    /// Whether each joint also carries the next joint's moment (Eq 3.25/3.28 as printed) or not.
    pub coupling: Coupling,
}

/// The model for a table with `params`: the table's own module (its `module` dimensions at its
/// joint length, l₁ = l₂ = L/2).
pub fn model_for(
    table: &MultiJointTable,
    params: &ChainParams,
) -> Result<VirtualWork, PredictionError> {
    let g = table.module.geometry(table.length_mm);
    let joints = params
        .mu_per_joint
        .iter()
        .map(|&mu| VwJoint { geometry: g, mu })
        .collect();
    VirtualWork::new(
        joints,
        Loads::default(),
        params.friction,
        VwOptions {
            coupling: params.coupling,
            ..Default::default()
        },
    )
    .map_err(PredictionError::Model)
}

/// Why the virtual-work model gave no angles for a table.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PredictionError {
    /// The model cannot be built with these parameters.
    #[error(transparent)]
    Model(crate::mechanics::MechanicsError),
    /// The solver did not converge at one of the table's tensions.
    #[error("{table} at {tension_n} N: {termination}")]
    NotConverged {
        /// The table's name.
        table: String,
        /// The tension (N).
        tension_n: f64,
        /// How the solver ended.
        termination: String,
    },
}

/// Written as its message (validate's JSON keeps the text it always had).
impl Serialize for PredictionError {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.to_string())
    }
}

/// Model angles (°) per row and joint, with the solver's non-convergence as an error.
pub fn predict(
    table: &MultiJointTable,
    params: &ChainParams,
) -> Result<Vec<Vec<f64>>, PredictionError> {
    let model = model_for(table, params)?;
    let tensions: Vec<f64> = table.rows.iter().map(|r| r.tension_n).collect();
    VwSolver::default()
        .sweep(&model, &tensions)
        .into_iter()
        .zip(&tensions)
        .map(|(s, t)| {
            if s.report.converged {
                Ok(s.theta_rad.iter().map(|v| v.to_degrees()).collect())
            } else {
                Err(PredictionError::NotConverged {
                    table: table.name.clone(),
                    tension_n: *t,
                    termination: s.report.termination.clone(),
                })
            }
        })
        .collect()
}

/// How one table compares with the model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TableComparison {
    /// The table's name.
    pub table: String,
    /// Joints in the chain.
    pub joints: usize,
    /// Joint length L of every joint (mm).
    pub length_mm: f64,
    /// RMS over rows and joints of (model − measured mean) (°).
    pub rms_deg: f64,
    /// RMS of (model − measured mean) per joint, base first (°).
    pub per_joint_rms_deg: Vec<f64>,
    /// Mean of (model − measured mean) per joint, base first (°).
    pub per_joint_bias_deg: Vec<f64>,
    /// Mean over tensions of θ₁/θₙ, measured and model.
    pub measured_base_to_tip: f64,
    /// Mean over tensions of θ₁/θₙ of the model.
    pub model_base_to_tip: f64,
    /// RMS of each case's deviation from the case mean (°): the measurement scatter; NaN with
    /// one case.
    pub case_scatter_rms_deg: f64,
    /// Model angles (°) per row and joint.
    pub model_deg: Vec<Vec<f64>>,
}

/// RMS of each case's deviation from the per-row case mean, over rows, cases and joints (°),
/// on the rows with two cases or more; NaN when no row has two (one case shows no scatter: it
/// is unknown, not 0).
pub fn case_scatter_rms_deg(table: &MultiJointTable) -> f64 {
    let mut s = 0.0;
    let mut n = 0usize;
    for r in table.rows.iter().filter(|r| r.cases_deg.len() >= 2) {
        let mean = r.mean_deg();
        for c in &r.cases_deg {
            for (v, m) in c.iter().zip(&mean) {
                s += (v - m).powi(2);
                n += 1;
            }
        }
    }
    if n == 0 {
        return f64::NAN;
    }
    (s / n as f64).sqrt()
}

/// Compares the model with `params` against the table's case means.
pub fn compare(
    table: &MultiJointTable,
    params: &ChainParams,
) -> Result<TableComparison, PredictionError> {
    let model_deg = predict(table, params)?;
    let n = table.joints;
    let mut sq = vec![0.0; n];
    let mut bias = vec![0.0; n];
    let (mut mr, mut pr) = (0.0, 0.0);
    for (row, pred) in table.rows.iter().zip(&model_deg) {
        let meas = row.mean_deg();
        for j in 0..n {
            let e = pred[j] - meas[j];
            sq[j] += e * e;
            bias[j] += e;
        }
        mr += meas[0] / meas[n - 1];
        pr += pred[0] / pred[n - 1];
    }
    let rows = table.rows.len() as f64;
    Ok(TableComparison {
        table: table.name.clone(),
        joints: n,
        length_mm: table.length_mm,
        rms_deg: (sq.iter().sum::<f64>() / (rows * n as f64)).sqrt(),
        per_joint_rms_deg: sq.iter().map(|s| (s / rows).sqrt()).collect(),
        per_joint_bias_deg: bias.iter().map(|b| b / rows).collect(),
        measured_base_to_tip: mr / rows,
        model_base_to_tip: pr / rows,
        case_scatter_rms_deg: case_scatter_rms_deg(table),
        model_deg,
    })
}
