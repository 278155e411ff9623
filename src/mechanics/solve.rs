//! Solvers for the mechanics models, kept apart from the equations.
//!
//! [`VwSolver`] solves the virtual-work system rᵢ(θ) = 0 (Eq 3.28) for all joint angles at once:
//! a tip-to-base back-substitution gives the start (exact when gravity is neglected, because the
//! system is then triangular), and Levenberg–Marquardt (the `levenberg-marquardt` crate, with
//! the model's analytic Jacobian) polishes it whenever the residual is above tolerance.
//! Non-convergence is returned as a [`SolveReport`], never as a panic.
//!
//! Joint friction is set-valued (the model's docs): a joint below its break-away moment is held
//! straight. The polish is an active-set iteration — joints held at the start stay fixed at 0
//! while Levenberg–Marquardt moves the others; a held joint whose driving moment then exceeds
//! its break-away moment is released and the solve repeated (at most n + 1 rounds). Every joint's
//! friction state and every tension floored at 0 by channel friction is reported per joint
//! ([`JointReport`]).

use super::virtual_work::{FrictionState, VirtualWork};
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

/// What holds or limits one joint at a solution: its tendon tension after channel friction and
/// what its joint friction does. Nothing the model clips or floors goes unreported.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointReport {
    /// Joint number, 1 = base.
    pub joint: usize,
    /// Tendon tension at this joint after channel friction, Eq 3.26 (N).
    pub tension_n: f64,
    /// True when the channel friction before this joint removes more than the applied tension
    /// and the tension is floored at 0 (a slack tendon pushes nothing).
    pub tension_floored: bool,
    /// Tension the channels before this joint remove, (i − 1)·μ_f·N (N).
    pub tension_lost_n: f64,
    /// What the joint friction does at the solution (Eq 3.27).
    pub friction: FrictionState,
}

impl JointReport {
    /// The clamps and holds of this joint, in words (empty when nothing is clipped or held).
    pub fn notes(&self, applied_tension_n: f64) -> Vec<String> {
        let mut v = Vec::new();
        if self.tension_floored {
            v.push(format!(
                "joint {}: tendon tension floored at 0 N — the channels before it remove {:.6} N \
                 of the applied {applied_tension_n} N (Eq 3.26)",
                self.joint, self.tension_lost_n
            ));
        }
        if let FrictionState::Held {
            driving_moment_n_mm,
            break_away_n_mm,
        } = self.friction
        {
            v.push(format!(
                "joint {}: held straight by joint friction — driving moment {driving_moment_n_mm:.6} \
                 N·mm within the break-away moment {break_away_n_mm:.6} N·mm (Eq 3.27)",
                self.joint
            ));
        }
        v
    }
}

/// Joint angles with the report of how they were found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VwSolution {
    /// θ₁ … θₙ (rad), base to tip.
    pub theta_rad: Vec<f64>,
    /// How the solve ended.
    pub report: SolveReport,
    /// One report per joint, base first: tension floors and friction holds.
    pub joints: Vec<JointReport>,
}

impl VwSolution {
    /// Joint numbers (1 = base) held straight by joint friction.
    pub fn held_by_friction(&self) -> Vec<usize> {
        self.joints
            .iter()
            .filter(|j| j.friction.is_held())
            .map(|j| j.joint)
            .collect()
    }

    /// Joint numbers (1 = base) whose tendon tension is floored at 0.
    pub fn tension_floored(&self) -> Vec<usize> {
        self.joints
            .iter()
            .filter(|j| j.tension_floored)
            .map(|j| j.joint)
            .collect()
    }

    /// Every clamp and hold of the solution, in words, for applied tension `tension_n`.
    pub fn notes(&self, tension_n: f64) -> Vec<String> {
        self.joints
            .iter()
            .flat_map(|j| j.notes(tension_n))
            .collect()
    }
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

/// Levenberg–Marquardt over the free joints; held joints stay at their value (0).
struct Problem<'a> {
    model: &'a VirtualWork,
    tension_n: f64,
    /// Every joint's angle (rad); only `free` ones are parameters.
    theta: Vec<f64>,
    free: Vec<usize>,
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        for (i, &k) in self.free.iter().enumerate() {
            self.theta[k] = x[i];
        }
    }

    fn params(&self) -> DVector<f64> {
        DVector::from_iterator(self.free.len(), self.free.iter().map(|&k| self.theta[k]))
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        let mut r = vec![0.0; self.model.len()];
        self.model.residuals(self.tension_n, &self.theta, &mut r);
        let r = DVector::from_iterator(self.free.len(), self.free.iter().map(|&k| r[k]));
        r.iter().all(|v| v.is_finite()).then_some(r)
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let n = self.model.len();
        let mut j = DMatrix::zeros(n, n);
        self.model.jacobian(self.tension_n, &self.theta, &mut j);
        let m = self.free.len();
        Some(DMatrix::from_fn(m, m, |a, b| {
            j[(self.free[a], self.free[b])]
        }))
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
                joints: joint_reports(model, 0.0, &vec![f64::NAN; n]),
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
                    tension_n,
                    th.clone(),
                    0,
                    norm,
                    "exact back-substitution".into(),
                    self,
                );
            }
        }
        let mut theta = start
            .or_else(|| warm_start.map(<[f64]>::to_vec))
            .unwrap_or_else(|| vec![0.0; n]);
        // Active set: joints at exactly 0 with a break-away moment start held.
        let mut held: Vec<bool> = (0..n)
            .map(|k| theta[k] == 0.0 && model.friction_moments()[k] > 0.0)
            .collect();
        let mut evaluations = 0;
        let mut why = String::from("levenberg-marquardt: no free joint");
        for _round in 0..=n {
            let free: Vec<usize> = (0..n).filter(|&k| !held[k]).collect();
            if !free.is_empty() {
                let problem = Problem {
                    model,
                    tension_n,
                    theta: theta.clone(),
                    free,
                };
                let lm = LevenbergMarquardt::new()
                    .with_patience(self.max_evaluations.div_ceil(n + 1).max(1))
                    .with_tol(1e-14);
                let (problem, report) = lm.minimize(problem);
                theta = problem.theta;
                evaluations += report.number_of_evaluations;
                why = format!("levenberg-marquardt: {:?}", report.termination);
            }
            // Release the held joint whose driving moment exceeds its break-away moment most.
            let mut g = vec![0.0; n];
            model.driving_moments(tension_n, &theta, &mut g);
            let excess = (0..n)
                .filter(|&k| held[k])
                .map(|k| (k, g[k].abs() - model.friction_moments()[k]))
                .filter(|&(_, e)| e > self.tolerance_n_mm)
                .max_by(|a, b| a.1.total_cmp(&b.1));
            match excess {
                Some((k, _)) => {
                    held[k] = false;
                    // Start it just off 0 on the side it is driven to.
                    theta[k] = 1e-9 * g[k].signum();
                }
                None => break,
            }
        }
        model.residuals(tension_n, &theta, &mut r);
        let norm = norm(&r);
        finish(model, tension_n, theta, evaluations, norm, why, self)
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
    tension_n: f64,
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
        joints: joint_reports(model, tension_n, &theta),
        theta_rad: theta,
        report: SolveReport {
            converged,
            iterations,
            residual_norm_n_mm: residual,
            termination,
        },
    }
}

/// Per-joint tension floors and friction states at a solution.
pub fn joint_reports(model: &VirtualWork, tension_n: f64, theta_rad: &[f64]) -> Vec<JointReport> {
    let tensions = model.joint_tensions(tension_n);
    let floored = model.floored_joints(tension_n);
    let loss = model.friction().tension_loss_n();
    let states = if theta_rad.iter().all(|t| t.is_finite()) {
        model.friction_states(tension_n, theta_rad)
    } else {
        vec![FrictionState::None; model.len()]
    };
    (0..model.len())
        .map(|k| JointReport {
            joint: k + 1,
            tension_n: tensions[k],
            tension_floored: floored.contains(&k),
            tension_lost_n: k as f64 * loss,
            friction: states[k],
        })
        .collect()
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

    fn one_joint_with_contact(contact_force_n: f64, mu_r: f64) -> VirtualWork {
        VirtualWork::uniform(
            1,
            ModuleGeometry::nominal(6.0),
            0.91,
            Loads {
                contact_force_n,
                ..Loads::default()
            },
            Friction {
                mu_r,
                ..Friction::default()
            },
            VwOptions::default(),
        )
        .unwrap()
    }

    /// Below break-away the joint stays straight, held by friction; friction never drives it
    /// backwards. Break-away: M_f = (W + F_C)·r_f·sin(atan μ_R) = 1.0003 N · 0.535 mm · 0.7071 =
    /// 0.37844 N·mm against the tendon's T·r_T (r_T = 1 mm at θ = 0).
    #[test]
    fn joint_friction_holds_below_break_away_and_never_reverses() {
        let m = one_joint_with_contact(1.0, 1.0);
        let m_f = (1.0 + 0.30e-3) * 0.535 * 1f64.atan().sin();
        assert!((m.friction_moments()[0] - m_f).abs() < 1e-12);
        let s = VwSolver::default().solve(&m, 0.001, None);
        assert!(s.report.converged, "{:?}", s.report);
        assert_eq!(s.theta_rad, vec![0.0], "held straight, not bent backwards");
        assert_eq!(s.held_by_friction(), vec![1]);
        let notes = s.notes(0.001);
        assert!(
            notes.len() == 1 && notes[0].contains("joint 1: held straight by joint friction"),
            "{notes:?}"
        );
        // Just below and just above the break-away tension T = M_f / r_T.
        let below = VwSolver::default().solve(&m, 0.999 * m_f, None);
        assert_eq!(below.theta_rad[0], 0.0);
        assert!(below.joints[0].friction.is_held());
        let above = VwSolver::default().solve(&m, 1.001 * m_f, None);
        assert!(
            above.report.converged && above.theta_rad[0] > 0.0,
            "{above:?}"
        );
        assert_eq!(above.joints[0].friction, FrictionState::Sliding);
        assert!(above.held_by_friction().is_empty());
        // A sweep from 0 N: never a negative angle.
        let tensions: Vec<f64> = (0..=40).map(|k| 0.025 * k as f64).collect();
        for (t, s) in tensions
            .iter()
            .zip(VwSolver::default().sweep(&m, &tensions))
        {
            assert!(s.report.converged, "{t} N: {:?}", s.report);
            assert!(
                s.theta_rad[0] >= 0.0,
                "{t} N: {}°",
                s.theta_rad[0].to_degrees()
            );
        }
    }

    /// With gravity the system is not triangular (Levenberg–Marquardt polishes it): the joints
    /// held by friction stay at 0 with |gᵢ| within the break-away moment, the others balance.
    #[test]
    fn held_joints_with_gravity_satisfy_the_friction_law() {
        let loads = Loads {
            vertebra_weight_n: 0.05,
            gravity: Gravity::Opposing,
            contact_force_n: 2.0,
        };
        let f = Friction {
            mu_r: 1.0,
            ..Friction::default()
        };
        let m = VirtualWork::uniform(
            3,
            ModuleGeometry::nominal(6.0),
            0.91,
            loads,
            f,
            VwOptions {
                coupling: crate::mechanics::Coupling::Uncoupled,
                ..Default::default()
            },
        )
        .unwrap();
        for t in [0.5, 1.0, 2.0, 6.0] {
            let s = VwSolver::default().solve(&m, t, None);
            assert!(s.report.converged, "{t} N: {:?}", s.report);
            let mut g = vec![0.0; 3];
            m.driving_moments(t, &s.theta_rad, &mut g);
            for (k, &gk) in g.iter().enumerate() {
                if s.joints[k].friction.is_held() {
                    assert_eq!(s.theta_rad[k], 0.0);
                    assert!(gk.abs() <= m.friction_moments()[k] + 1e-12);
                } else {
                    assert!(s.theta_rad[k] > 0.0, "{t} N joint {k}: {:?}", s.theta_rad);
                    let r = gk - m.friction_moments()[k];
                    assert!(r.abs() < 1e-8, "{t} N joint {k}: residual {r}");
                }
            }
        }
        // 0.5 N · 1 mm < M_f ≈ 2.1·0.535·0.707 N·mm: every joint held; 6 N breaks all away.
        assert_eq!(
            VwSolver::default().solve(&m, 0.5, None).held_by_friction(),
            vec![1, 2, 3]
        );
        assert!(VwSolver::default()
            .solve(&m, 6.0, None)
            .held_by_friction()
            .is_empty());
    }

    /// Channel friction beyond the applied tension floors the distal tensions at 0: reported per
    /// joint, never silently. μ_f = 2 with a normal load N = 0.75 N removes 1.5 N per channel.
    #[test]
    fn floored_tensions_are_reported_per_joint() {
        let m = VirtualWork::uniform(
            3,
            ModuleGeometry::nominal(6.0),
            0.91,
            Loads::default(),
            Friction {
                mu_f: 2.0,
                tendon_normal_load_n: 0.75,
                ..Friction::default()
            },
            VwOptions::default(),
        )
        .unwrap();
        let s = VwSolver::default().solve(&m, 1.0, None);
        assert!(s.report.converged, "{:?}", s.report);
        assert_eq!(s.tension_floored(), vec![2, 3]);
        assert_eq!(s.joints[1].tension_n, 0.0);
        assert!((s.joints[1].tension_lost_n - 2.0 * 0.75).abs() < 1e-12);
        let notes = s.notes(1.0);
        assert!(
            notes
                .iter()
                .any(|n| n.starts_with("joint 2: tendon tension floored at 0 N"))
                && notes
                    .iter()
                    .any(|n| n.starts_with("joint 3: tendon tension floored")),
            "{notes:?}"
        );
        // The unfloored joint 1 bends; 2 and 3 (slack tendon, no friction) stay straight.
        assert!(s.theta_rad[0] > 0.0 && s.theta_rad[1] == 0.0 && s.theta_rad[2] == 0.0);
        let s = VwSolver::default().solve(&m, 4.0, None);
        assert!(s.tension_floored().is_empty() && s.notes(4.0).is_empty());
    }
}
