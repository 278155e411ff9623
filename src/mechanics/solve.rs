//! Solvers for the mechanics models, kept apart from the equations.
//!
//! [`VwSolver`] solves the virtual-work system rᵢ(θ) = 0 (Eq 3.28) for all joint angles at once:
//! a tip-to-base back-substitution gives the start (exact when gravity is neglected, because the
//! system is then triangular), and Levenberg–Marquardt (the `levenberg-marquardt` crate, with
//! the model's analytic Jacobian) polishes it whenever the residual is above tolerance.
//! Non-convergence is returned as a [`SolveReport`], never as a panic.

use super::virtual_work::VirtualWork;
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{storage::Owned, DMatrix, DVector, Dyn};
use serde::Serialize;
use std::f64::consts::PI;

/// How a solve ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SolveReport {
    /// True when the residual norm is below tolerance and every angle is within [−π, π].
    pub converged: bool,
    /// Residual evaluations used by Levenberg–Marquardt (0 when back-substitution was exact).
    pub iterations: usize,
    /// Euclidean norm of the residuals at the returned angles (N·mm).
    pub residual_norm_n_mm: f64,
    /// Why the solve stopped, in words.
    pub termination: String,
}

/// Joint angles with the report of how they were found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VwSolution {
    /// θ₁ … θₙ (rad), base to tip.
    pub theta_rad: Vec<f64>,
    pub report: SolveReport,
}

/// Settings of the virtual-work solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VwSolver {
    /// Residual norm accepted as converged (N·mm).
    pub tolerance_n_mm: f64,
    /// Residual evaluations allowed to Levenberg–Marquardt.
    pub max_evaluations: usize,
}

impl Default for VwSolver {
    fn default() -> Self {
        VwSolver {
            tolerance_n_mm: 1e-9,
            max_evaluations: 200,
        }
    }
}

struct Problem<'a> {
    model: &'a VirtualWork,
    tension_n: f64,
    theta: DVector<f64>,
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.theta.copy_from(x);
    }

    fn params(&self) -> DVector<f64> {
        self.theta.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        let mut r = DVector::zeros(self.model.len());
        self.model
            .residuals(self.tension_n, self.theta.as_slice(), r.as_mut_slice());
        r.iter().all(|v| v.is_finite()).then_some(r)
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let n = self.model.len();
        let mut j = DMatrix::zeros(n, n);
        self.model
            .jacobian(self.tension_n, self.theta.as_slice(), &mut j);
        Some(j)
    }
}

impl VwSolver {
    /// Solves for the joint angles at applied tension `tension_n` (N). `warm_start` (e.g. the
    /// previous point of a sweep) is used when back-substitution is not exact.
    pub fn solve(
        &self,
        model: &VirtualWork,
        tension_n: f64,
        warm_start: Option<&[f64]>,
    ) -> VwSolution {
        let n = model.len();
        if !tension_n.is_finite() || tension_n < 0.0 {
            return VwSolution {
                theta_rad: vec![f64::NAN; n],
                report: SolveReport {
                    converged: false,
                    iterations: 0,
                    residual_norm_n_mm: f64::NAN,
                    termination: format!("invalid tension_n = {tension_n}: must be finite and ≥ 0"),
                },
            };
        }
        let mut r = vec![0.0; n];
        let start = model.back_substitution_from(tension_n, warm_start);
        if let Some(th) = &start {
            model.residuals(tension_n, th, &mut r);
            let norm = norm(&r);
            if norm <= self.tolerance_n_mm {
                return finish(
                    model,
                    th.clone(),
                    0,
                    norm,
                    "exact back-substitution".into(),
                    self,
                );
            }
        }
        let x0 = start
            .or_else(|| warm_start.map(<[f64]>::to_vec))
            .unwrap_or_else(|| vec![0.0; n]);
        let problem = Problem {
            model,
            tension_n,
            theta: DVector::from_vec(x0),
        };
        let lm = LevenbergMarquardt::new()
            .with_patience(self.max_evaluations.div_ceil(n + 1).max(1))
            .with_tol(1e-14);
        let (problem, report) = lm.minimize(problem);
        let theta = problem.theta.as_slice().to_vec();
        model.residuals(tension_n, &theta, &mut r);
        let norm = norm(&r);
        let why = format!("levenberg-marquardt: {:?}", report.termination);
        finish(model, theta, report.number_of_evaluations, norm, why, self)
    }

    /// Solves a sweep of tensions in order, warm-starting each point from the previous one.
    pub fn sweep(&self, model: &VirtualWork, tensions_n: &[f64]) -> Vec<VwSolution> {
        let mut out: Vec<VwSolution> = Vec::with_capacity(tensions_n.len());
        for &t in tensions_n {
            let warm = out.last().map(|s| s.theta_rad.clone());
            out.push(self.solve(model, t, warm.as_deref()));
        }
        out
    }
}

fn norm(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum::<f64>().sqrt()
}

fn finish(
    model: &VirtualWork,
    theta: Vec<f64>,
    iterations: usize,
    residual: f64,
    mut termination: String,
    s: &VwSolver,
) -> VwSolution {
    let mut in_range = theta.iter().all(|t| t.is_finite() && t.abs() <= PI);
    if !in_range {
        termination.push_str("; an angle is beyond ±180°, outside the tube model");
    } else if !model.arms_positive(&theta) {
        in_range = false;
        termination.push_str(
            "; a tendon arm is ≤ 0 at the root (the tendon crosses the joint axis): unphysical \
             branch, the tension cannot be held",
        );
    }
    let converged = residual.is_finite() && residual <= s.tolerance_n_mm && in_range;
    if !converged && residual > s.tolerance_n_mm {
        termination.push_str(&format!("; residual {residual:.3e} N·mm above tolerance"));
    }
    VwSolution {
        theta_rad: theta,
        report: SolveReport {
            converged,
            iterations,
            residual_norm_n_mm: residual,
            termination,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanics::virtual_work::VwOptions;
    use crate::mechanics::{Friction, Gravity, Loads, ModuleGeometry, VwJoint};

    #[test]
    fn gravity_coupled_system_converges_with_lm() {
        let loads = Loads {
            vertebra_weight_n: 0.05,
            gravity: Gravity::Assisting,
            ..Loads::default()
        };
        let joints = vec![
            VwJoint {
                geometry: ModuleGeometry::nominal(6.0),
                mu: 0.9,
            },
            VwJoint {
                geometry: ModuleGeometry::nominal(3.0),
                mu: 0.5,
            },
            VwJoint {
                geometry: ModuleGeometry::nominal(6.0),
                mu: 1.2,
            },
        ];
        let m = VirtualWork::new(joints, loads, Friction::none(), VwOptions::default()).unwrap();
        let s = VwSolver::default().solve(&m, 6.0, None);
        assert!(s.report.converged, "{:?}", s.report);
        assert!(s.report.iterations > 0);
        let mut r = vec![0.0; 3];
        m.residuals(6.0, &s.theta_rad, &mut r);
        assert!(r.iter().all(|v| v.abs() < 1e-9), "{r:?}");
    }

    #[test]
    fn invalid_tension_is_reported_not_panicked() {
        let m = VirtualWork::uniform(
            2,
            ModuleGeometry::nominal(3.0),
            1.0,
            Loads::default(),
            Friction::none(),
            VwOptions::default(),
        )
        .unwrap();
        let s = VwSolver::default().solve(&m, f64::NAN, None);
        assert!(!s.report.converged && s.report.termination.contains("tension_n"));
    }

    #[test]
    fn unreachable_tension_is_reported() {
        // 1 kN on a 3 mm module cannot be held below 180°.
        let m = VirtualWork::uniform(
            1,
            ModuleGeometry::nominal(3.0),
            0.2,
            Loads::default(),
            Friction::none(),
            VwOptions::default(),
        )
        .unwrap();
        let s = VwSolver {
            max_evaluations: 50,
            ..Default::default()
        }
        .solve(&m, 1000.0, None);
        assert!(!s.report.converged, "{:?}", s);
    }
}
