//! Geometric design optimisation of one continuum module (dissertation Section 2.5, Eqs 2.1–2.6):
//! minimise the tendon tension that holds a bend angle over x = (r_T, D, l₁, l₂), subject to the
//! self-collision constraint (Eqs 2.4–2.5, [`collision`]) and the manufacturing constraints
//! (Eq 2.6), within the box X_L ≤ x ≤ X_U.
//!
//! This module owns the *problem* (objective, constraints, bounds, the printed settings) and
//! its report; the tension comes from the existing quasi-static model
//! ([`crate::mechanics::QuasiStatic`], Eqs 3.21–3.23) — no second tube model — and the solver is
//! COBYLA from the maintained `cobyla` crate (a translation of NLopt 2.7.1's, which treats each
//! inequality constraint individually and never evaluates outside the bounds). The dissertation
//! used MATLAB's interior-point `fmincon`; COBYLA is derivative-free, which suits an objective
//! that is itself a quadrature.
//!
//! # Conventions
//! Lengths mm, tension N, μ N/mm², θ radians inside (degrees at the boundary). Constraints are
//! reported as *margins* m(x) ≥ 0 when satisfied: m₁ = −g₁ (Eq 2.5 is g₁ < 0), m₂…m₅ = g₂…g₅
//! (Eq 2.6 is g > 0). A constraint or bound is *active* at the optimum when its margin is below
//! [`ACTIVE_TOLERANCE_MM`].
//!
//! # What the printed problem says, and what it contradicts
//! X_L = (1, 2.5, 2.5, 2.5), X_U = (10, 10, 10, 10), X₀ = (2.5, 2.5, 2.5, 2.5) mm, t_min = 0.2,
//! L_min = 1.5, w_min = 0.2 mm, d = 3 mm. X_L's l₁ ≥ 2.5 contradicts both the as-designed
//! l₁ = 1.5 and the printed optimum l₁ = 1.55; X_L's D ≥ 2.5 allows a tube thinner than the
//! vertebra (D < d); X_U's r_T ≤ 10 and X₀'s r_T = 2.5 violate g₅ (r_T ≤ d/2 − w_min = 1.3). The
//! solver's box is therefore X_L/X_U intersected with what the model can evaluate (D ≥ d + 0.001,
//! r_T ≤ d/2), the start is X₀ clamped into it, and [`BoundsSet::Relaxed`] replaces X_L's
//! l₁, l₂ ≥ 2.5 by Eq 2.6's L_min = 1.5.

pub mod collision;
pub mod report;

use crate::mechanics::{Loads, MechanicsError, ModuleGeometry, QuasiStatic, QuasiStaticOptions};
use collision::{collision_points, g1_collision};
use serde::Serialize;
use thiserror::Error;

/// Margin (mm or mm²) below which a constraint or bound counts as active.
pub const ACTIVE_TOLERANCE_MM: f64 = 1e-3;

/// Errors of the design problem set-up.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DesignError {
    /// A problem parameter is out of range.
    #[error("invalid parameter {name} = {value}: {expected}")]
    InvalidParameter {
        /// The parameter (e.g. `mu`).
        name: &'static str,
        /// The value given.
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
    /// A variable's bounds are empty once intersected with what the model can evaluate.
    #[error("bounds for {name}: lower {lower} > upper {upper} after intersecting with what the model accepts")]
    EmptyBox {
        /// The variable ([`VARIABLES`]).
        name: &'static str,
        /// The lower bound after intersection (mm).
        lower: f64,
        /// The upper bound after intersection (mm).
        upper: f64,
    },
    /// The quasi-static model rejected a geometry or failed.
    #[error(transparent)]
    Mechanics(#[from] MechanicsError),
}

/// Result of the design problem's calls.
pub type Result<T> = std::result::Result<T, DesignError>;

/// Names of the design variables in x's order.
pub const VARIABLES: [&str; 4] = ["r_T_mm", "D_mm", "l1_mm", "l2_mm"];

/// Section 2.5.2's bounds and start, as printed (mm, order r_T, D, l₁, l₂).
pub const PAPER_LOWER: [f64; 4] = [1.0, 2.5, 2.5, 2.5];
/// Section 2.5.2's upper bound X_U, as printed (mm).
pub const PAPER_UPPER: [f64; 4] = [10.0, 10.0, 10.0, 10.0];
/// Section 2.5.2's start X₀, as printed (mm).
pub const PAPER_START: [f64; 4] = [2.5, 2.5, 2.5, 2.5];
/// Table 2.8's as-designed module and its printed "optimum" (mm).
pub const AS_DESIGNED: [f64; 4] = [1.0, 4.0, 1.5, 1.5];
/// Table 2.8's printed optimum x* (mm, order r_T, D, l₁, l₂).
pub const PAPER_OPTIMUM: [f64; 4] = [1.30, 3.20, 1.55, 7.11];
/// Table 2.8's tensions (N): as designed and optimised, for μ = 0.22 and 2.
pub const TABLE_2_8: [(f64, f64, f64); 2] = [(0.22, 11.38, 2.49), (2.0, 103.5, 22.61)];

/// Which lower bounds on l₁, l₂ to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum BoundsSet {
    /// X_L as printed (l₁, l₂ ≥ 2.5 mm).
    Printed,
    /// l₁, l₂ ≥ L_min = 1.5 mm (Eq 2.6), as the printed optimum l₁ = 1.55 implies.
    Relaxed,
}

/// The optimisation problem of Eqs 2.1–2.6.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignProblem {
    /// Bend angle to hold (rad); Table 2.8 uses 90°.
    pub theta_rad: f64,
    /// Tube shear modulus μ (N/mm²).
    pub mu: f64,
    /// Vertebra diameter d (mm), fixed.
    pub vertebra_diameter_mm: f64,
    /// Vertebra cylindrical length l_v (mm), fixed.
    pub vertebra_length_mm: f64,
    /// Smallest excess t_min of the tube diameter D over the vertebra diameter d (mm, Eq 2.6's
    /// g₂).
    pub t_min_mm: f64,
    /// Smallest vertebra face distance L_min (mm, Eq 2.6's g₃, g₄).
    pub l_min_mm: f64,
    /// Smallest wall between tendon hole and vertebra edge w_min (mm, Eq 2.6's g₅).
    pub w_min_mm: f64,
    /// Lower bounds X_L (mm, order r_T, D, l₁, l₂).
    pub lower: [f64; 4],
    /// Upper bounds X_U (mm, order r_T, D, l₁, l₂).
    pub upper: [f64; 4],
    /// Start X₀ (mm, order r_T, D, l₁, l₂); clamped into the solver's box.
    pub start: [f64; 4],
    /// Settings of the quasi-static tension model.
    pub options: QuasiStaticOptions,
    /// External loads (vertebra weight, gravity, tip contact force) of the quasi-static model.
    pub loads: Loads,
}

/// One constraint's value at a design.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConstraintValue {
    /// The constraint, e.g. "g5 d/2 - r_T - w_min".
    pub name: &'static str,
    /// The equation it comes from ("Eq 2.5" or "Eq 2.6").
    pub equation: &'static str,
    /// ≥ 0 when satisfied.
    pub margin: f64,
    /// The margin is within [`ACTIVE_TOLERANCE_MM`] of 0.
    pub active: bool,
}

/// How the solve ended, and where.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignReport {
    /// COBYLA stopped on a tolerance (not the evaluation limit) at a point satisfying the
    /// constraints.
    pub converged: bool,
    /// COBYLA's status, with a note when the returned point violates the constraints.
    pub status: String,
    /// Objective evaluations made.
    pub evaluations: usize,
    /// x* = (r_T, D, l₁, l₂) in mm.
    pub x: [f64; 4],
    /// The tension at x* (N).
    pub tension_n: f64,
    /// The start used: X₀ clamped into the solver's box (mm).
    pub start: [f64; 4],
    /// The solver's lower bounds (mm): X_L intersected with what the model accepts.
    pub lower: [f64; 4],
    /// The solver's upper bounds (mm): X_U intersected with what the model accepts.
    pub upper: [f64; 4],
    /// Constraint margins at x*, in Eq 2.5, 2.6 order.
    pub constraints: Vec<ConstraintValue>,
    /// Bounds the optimum sits on, e.g. "D_mm ≥ 3.2".
    pub active_bounds: Vec<String>,
    /// Tension of the as-designed module ([`AS_DESIGNED`]) at θ (N).
    pub as_designed_tension_n: f64,
    /// T(as designed) / T(x*).
    pub reduction_factor: f64,
    /// Variables whose value does not change the objective at x* (|∂T/∂x| relative < 1e-9), so
    /// the solver's value for them is arbitrary.
    pub indifferent: Vec<&'static str>,
}

impl DesignProblem {
    /// Section 2.5's problem for shear modulus `mu` at 90°, with the printed settings and the
    /// dissertation's default reading of the quasi-static model.
    pub fn paper(mu: f64, bounds: BoundsSet) -> DesignProblem {
        let mut lower = PAPER_LOWER;
        if bounds == BoundsSet::Relaxed {
            lower[2] = 1.5;
            lower[3] = 1.5;
        }
        DesignProblem {
            theta_rad: std::f64::consts::FRAC_PI_2,
            mu,
            vertebra_diameter_mm: 3.0,
            vertebra_length_mm: 5.0,
            t_min_mm: 0.2,
            l_min_mm: 1.5,
            w_min_mm: 0.2,
            lower,
            upper: PAPER_UPPER,
            start: PAPER_START,
            options: QuasiStaticOptions::default(),
            loads: Loads::default(),
        }
    }

    /// The module geometry of design x.
    pub fn geometry(&self, x: &[f64; 4]) -> ModuleGeometry {
        ModuleGeometry {
            l1_mm: x[2],
            l2_mm: x[3],
            vertebra_length_mm: self.vertebra_length_mm,
            vertebra_diameter_mm: self.vertebra_diameter_mm,
            tube_outer_diameter_mm: x[1],
            tendon_offset_mm: x[0],
        }
    }

    /// Objective f(x): the tension holding θ (Eq 2.1), from the quasi-static model.
    pub fn tension_n(&self, x: &[f64; 4]) -> Result<f64> {
        let m = QuasiStatic::new(self.geometry(x), self.mu, self.loads, self.options)?;
        Ok(m.tension_n(self.theta_rad)?)
    }

    /// Constraint margins (≥ 0 satisfied), in Eq 2.5, 2.6 order.
    pub fn constraints(&self, x: &[f64; 4]) -> [f64; 5] {
        let d = self.vertebra_diameter_mm;
        let p = collision_points(d, x[2], x[3], self.theta_rad);
        [
            -g1_collision(&p),
            x[1] - d - self.t_min_mm,
            x[2] - self.l_min_mm,
            x[3] - self.l_min_mm,
            0.5 * d - x[0] - self.w_min_mm,
        ]
    }

    fn validate(&self) -> Result<()> {
        let chk = |name, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(DesignError::InvalidParameter {
                    name,
                    value: v,
                    expected: "must be finite and > 0",
                })
            }
        };
        chk("theta", self.theta_rad)?;
        chk("mu", self.mu)?;
        chk("vertebra_diameter_mm", self.vertebra_diameter_mm)?;
        chk("vertebra_length_mm", self.vertebra_length_mm)?;
        Ok(())
    }

    /// The solver's box: X_L/X_U intersected with what the model can evaluate.
    pub fn solver_box(&self) -> Result<([f64; 4], [f64; 4])> {
        let mut lo = self.lower;
        let mut hi = self.upper;
        lo[1] = lo[1].max(self.vertebra_diameter_mm + 1e-3);
        hi[0] = hi[0].min(0.5 * self.vertebra_diameter_mm);
        for i in 0..4 {
            if lo[i] > hi[i] || !lo[i].is_finite() || !hi[i].is_finite() || lo[i] <= 0.0 {
                return Err(DesignError::EmptyBox {
                    name: VARIABLES[i],
                    lower: lo[i],
                    upper: hi[i],
                });
            }
        }
        Ok((lo, hi))
    }

    /// Evaluates the constraints and bounds at x into named values.
    pub fn constraint_values(&self, x: &[f64; 4]) -> Vec<ConstraintValue> {
        const NAMES: [(&str, &str); 5] = [
            ("g1 self-collision A2 vs B1B2", "Eq 2.5"),
            ("g2 D - d - t_min", "Eq 2.6"),
            ("g3 l1 - L_min", "Eq 2.6"),
            ("g4 l2 - L_min", "Eq 2.6"),
            ("g5 d/2 - r_T - w_min", "Eq 2.6"),
        ];
        self.constraints(x)
            .iter()
            .zip(NAMES)
            .map(|(&m, (name, equation))| ConstraintValue {
                name,
                equation,
                margin: m,
                active: m.abs() <= ACTIVE_TOLERANCE_MM,
            })
            .collect()
    }

    /// Solves with COBYLA. Errors only for an invalid problem; a solver failure comes back as a
    /// report with `converged = false`.
    pub fn solve(&self) -> Result<DesignReport> {
        self.validate()?;
        let (lo, hi) = self.solver_box()?;
        let mut start = self.start;
        for i in 0..4 {
            start[i] = start[i].clamp(lo[i], hi[i]);
        }
        // A geometry the model rejects cannot occur inside the box; the large value is only a
        // guard so the solver never sees NaN.
        const REJECTED_N: f64 = 1e9;
        let evals = std::cell::Cell::new(0usize);
        let objective = |x: &[f64], _: &mut ()| {
            evals.set(evals.get() + 1);
            let xa = [x[0], x[1], x[2], x[3]];
            self.tension_n(&xa).unwrap_or(REJECTED_N)
        };
        let c = |k: usize, x: &[f64]| self.constraints(&[x[0], x[1], x[2], x[3]])[k];
        let c0 = |x: &[f64], _: &mut ()| c(0, x);
        let c1 = |x: &[f64], _: &mut ()| c(1, x);
        let c2 = |x: &[f64], _: &mut ()| c(2, x);
        let c3 = |x: &[f64], _: &mut ()| c(3, x);
        let c4 = |x: &[f64], _: &mut ()| c(4, x);
        let cons_ref: Vec<&dyn cobyla::Func<()>> = vec![&c0, &c1, &c2, &c3, &c4];
        let bounds: Vec<(f64, f64)> = (0..4).map(|i| (lo[i], hi[i])).collect();
        let stop = cobyla::StopTols {
            ftol_rel: 1e-12,
            xtol_abs: vec![1e-7; 4],
            ..Default::default()
        };
        let out = cobyla::minimize(
            objective,
            &start,
            &bounds,
            &cons_ref,
            (),
            4000,
            cobyla::RhoBeg::All(0.5),
            Some(stop),
        );
        let (converged, status, xv) = match out {
            Ok((s, x, _)) => (
                !matches!(s, cobyla::SuccessStatus::MaxEvalReached),
                format!("{s:?}"),
                x,
            ),
            Err((s, x, _)) => (false, format!("{s:?}"), x),
        };
        let x = [xv[0], xv[1], xv[2], xv[3]];
        let tension_n = self.tension_n(&x)?;
        let constraints = self.constraint_values(&x);
        let feasible = constraints.iter().all(|c| c.margin >= -ACTIVE_TOLERANCE_MM);
        let mut active_bounds = Vec::new();
        for i in 0..4 {
            if (x[i] - lo[i]).abs() <= ACTIVE_TOLERANCE_MM {
                active_bounds.push(format!("{} >= {}", VARIABLES[i], fmt(lo[i])));
            }
            if (hi[i] - x[i]).abs() <= ACTIVE_TOLERANCE_MM {
                active_bounds.push(format!("{} <= {}", VARIABLES[i], fmt(hi[i])));
            }
        }
        let indifferent = (0..4)
            .filter(|&i| {
                let h = 1e-4 * (hi[i] - lo[i]);
                let (mut a, mut b) = (x, x);
                a[i] = (x[i] + h).min(hi[i]);
                b[i] = (x[i] - h).max(lo[i]);
                match (self.tension_n(&a), self.tension_n(&b)) {
                    (Ok(ta), Ok(tb)) => ((ta - tb) / tension_n).abs() < 1e-9,
                    _ => false,
                }
            })
            .map(|i| VARIABLES[i])
            .collect();
        let as_designed_tension_n = self.tension_n(&AS_DESIGNED)?;
        Ok(DesignReport {
            converged: converged && feasible,
            status: if feasible {
                status
            } else {
                format!("{status}; constraints violated at the returned point")
            },
            evaluations: evals.get(),
            x,
            tension_n,
            start,
            lower: lo,
            upper: hi,
            constraints,
            active_bounds,
            as_designed_tension_n,
            reduction_factor: as_designed_tension_n / tension_n,
            indifferent,
        })
    }
}

fn fmt(v: f64) -> String {
    let s = format!("{v:.4}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn as_designed_tension_is_table_2_8() {
        for (mu, paper, _) in TABLE_2_8 {
            let p = DesignProblem::paper(mu, BoundsSet::Printed);
            let t = p.tension_n(&AS_DESIGNED).unwrap();
            assert!((t / paper - 1.0).abs() < 0.005, "μ={mu}: {t} vs {paper}");
        }
    }

    #[test]
    fn cobyla_respects_the_constraints_and_lowers_the_tension() {
        let p = DesignProblem::paper(0.22, BoundsSet::Printed);
        let r = p.solve().unwrap();
        assert!(r.converged, "{r:?}");
        assert!(
            r.constraints
                .iter()
                .all(|c| c.margin >= -ACTIVE_TOLERANCE_MM),
            "{r:?}"
        );
        assert!(r.tension_n < r.as_designed_tension_n);
        // No other feasible corner of the box does better (the objective is monotone in D, l₁, l₂).
        let (lo, hi) = p.solver_box().unwrap();
        for &d in &[lo[1], hi[1]] {
            for &l1 in &[lo[2], hi[2]] {
                for &l2 in &[lo[3], hi[3]] {
                    let x = [1.0, d, l1, l2];
                    if p.constraints(&x).iter().all(|m| *m >= 0.0) {
                        assert!(
                            p.tension_n(&x).unwrap() >= r.tension_n * (1.0 - 1e-6),
                            "{x:?}"
                        );
                    }
                }
            }
        }
    }
}
