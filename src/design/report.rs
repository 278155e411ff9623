//! The table of `design-opt`: for each tube modulus μ, the as-designed module and the printed
//! optimum of Table 2.8 evaluated under the model, and the solver's optimum under each set of
//! lower bounds, with the tension, the reduction against the as-designed module, the active
//! constraints (Eqs 2.5–2.6) and bounds, and the notes on what reproduces.
//!
//! # Conventions
//! Lengths mm (r_T, D, l₁, l₂ in [`VARIABLES`] order), tension N, μ N/mm², the bend angle θ in
//! degrees at this boundary. Table 2.8's tensions are shown only for the dissertation's problem
//! (θ = 90°, the default quasi-static reading) and a μ of Table 2.8.

use super::{
    BoundsSet, DesignError, DesignProblem, AS_DESIGNED, PAPER_LOWER, PAPER_OPTIMUM, TABLE_2_8,
    VARIABLES,
};
use crate::mechanics::QuasiStaticOptions;
use crate::output::{Cell, Table};

/// Which lower bounds on l₁, l₂ `design-opt` solves under: one set or both.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BoundsChoice {
    /// X_L as printed (l₁, l₂ ≥ 2.5 mm).
    Printed,
    /// l₁, l₂ ≥ L_min = 1.5 mm (Eq 2.6).
    Relaxed,
    /// Both sets, printed first.
    Both,
}

impl BoundsChoice {
    /// The bounds sets, in the order solved.
    pub fn sets(self) -> Vec<BoundsSet> {
        match self {
            BoundsChoice::Printed => vec![BoundsSet::Printed],
            BoundsChoice::Relaxed => vec![BoundsSet::Relaxed],
            BoundsChoice::Both => vec![BoundsSet::Printed, BoundsSet::Relaxed],
        }
    }
}

/// The tube moduli μ (N/mm², a value list as typed for `--mu-n-per-mm2`), each > 0, after
/// checking the bend angle to hold `theta_deg` lies in (0, 180)°.
pub fn design_inputs(
    mu: &str,
    theta_deg: f64,
) -> Result<Vec<f64>, crate::input::values::ValueError> {
    use crate::input::values::{parse_values, ValueError};
    let mus = parse_values("mu", mu)?;
    if let Some(m) = mus.iter().find(|m| **m <= 0.0) {
        return Err(ValueError(format!(
            "invalid parameter mu = {m}: must be > 0"
        )));
    }
    if !(theta_deg > 0.0 && theta_deg < 180.0) {
        return Err(ValueError(format!(
            "invalid parameter theta_deg = {theta_deg}: must lie in (0, 180)°"
        )));
    }
    Ok(mus)
}

/// The design-opt table with its notes and the solves that did not converge.
#[derive(Debug, Clone)]
pub struct DesignTable {
    /// One block of rows per μ: as designed, printed optimum, one optimum per bounds set.
    pub table: Table,
    /// Notes on Table 2.8 (the dissertation's problem only).
    pub notes: Vec<String>,
    /// `mu = …, bounds …: solver did not converge: …` per failed solve.
    pub failures: Vec<String>,
}

fn xs(x: &[f64; 4]) -> Vec<Cell> {
    x.iter().map(|v| Cell::num(*v, 4)).collect()
}

/// The constraints and bounds the printed optimum violates under `base`.
fn printed_optimum_violations(base: &DesignProblem) -> Vec<String> {
    base.constraint_values(&PAPER_OPTIMUM)
        .iter()
        .filter(|c| c.margin < -1e-9)
        .map(|c| c.name.to_string())
        .chain(
            (0..4)
                .filter(|&i| PAPER_OPTIMUM[i] < PAPER_LOWER[i])
                .map(|i| {
                    format!(
                        "X_L: {} = {} < {}",
                        VARIABLES[i], PAPER_OPTIMUM[i], PAPER_LOWER[i]
                    )
                }),
        )
        .collect()
}

fn problem(mu: f64, set: BoundsSet, theta_deg: f64, options: QuasiStaticOptions) -> DesignProblem {
    let mut p = DesignProblem::paper(mu, set);
    p.theta_rad = theta_deg.to_radians();
    p.options = options;
    p
}

/// The rows of Table 2.8 (as designed, printed optimum) for one μ; returns the as-designed
/// tension.
fn paper_rows(
    t: &mut Table,
    mu: f64,
    base: &DesignProblem,
    paper: Option<&(f64, f64, f64)>,
) -> Result<f64, DesignError> {
    let t_as = base.tension_n(&AS_DESIGNED)?;
    let mut row = vec![Cell::num(mu, 3), "as designed (Table 2.8)".into()];
    row.extend(xs(&AS_DESIGNED));
    row.extend([
        Cell::num(t_as, 4),
        paper.map_or(Cell::text(""), |p| Cell::num(p.1, 2)),
        Cell::num(1.0, 3),
        "".into(),
        "".into(),
        "".into(),
        "".into(),
    ]);
    t.push(row);
    let t_po = base.tension_n(&PAPER_OPTIMUM)?;
    let viol = printed_optimum_violations(base);
    let mut row = vec![Cell::num(mu, 3), "printed optimum (Table 2.8)".into()];
    row.extend(xs(&PAPER_OPTIMUM));
    row.extend([
        Cell::num(t_po, 4),
        paper.map_or(Cell::text(""), |p| Cell::num(p.2, 2)),
        Cell::num(t_as / t_po, 3),
        "".into(),
        "".into(),
        if viol.is_empty() {
            "feasible".into()
        } else {
            format!("violates {}", viol.join("; ")).into()
        },
        "".into(),
    ]);
    t.push(row);
    Ok(t_as)
}

/// Solves the design problem (Eqs 2.1–2.6, COBYLA) at bend angle `theta_deg` for every μ of
/// `mus` and every bounds set of `sets`, beside Table 2.8.
pub fn design_table(
    mus: &[f64],
    theta_deg: f64,
    sets: &[BoundsSet],
    options: QuasiStaticOptions,
) -> Result<DesignTable, DesignError> {
    let mut t = Table::new(
        format!("Design optimisation (Eqs 2.1-2.6, COBYLA): minimum tension at θ = {theta_deg}°"),
        &[
            "mu",
            "design",
            "r_T_mm",
            "D_mm",
            "l1_mm",
            "l2_mm",
            "tension_n",
            "paper_tension_n",
            "reduction_vs_as_designed",
            "active",
            "objective_ignores",
            "status",
            "evaluations",
        ],
    );
    let mut failures = Vec::new();
    let is_paper = (theta_deg - 90.0).abs() < 1e-12 && options == QuasiStaticOptions::default();
    for &mu in mus {
        let paper = TABLE_2_8
            .iter()
            .find(|(m, _, _)| (m - mu).abs() < 1e-12)
            .filter(|_| is_paper);
        let base = problem(mu, BoundsSet::Printed, theta_deg, options);
        paper_rows(&mut t, mu, &base, paper)?;
        for &set in sets {
            let r = problem(mu, set, theta_deg, options).solve()?;
            if !r.converged {
                failures.push(format!(
                    "mu = {mu}, bounds {set:?}: solver did not converge: {}",
                    r.status
                ));
            }
            let active: Vec<String> = r
                .constraints
                .iter()
                .filter(|c| c.active)
                .map(|c| c.name.to_string())
                .chain(r.active_bounds.iter().cloned())
                .collect();
            let bounds = if set == BoundsSet::Printed {
                "printed (l ≥ 2.5)"
            } else {
                "relaxed (l ≥ 1.5)"
            };
            let mut row = vec![Cell::num(mu, 3), format!("optimum, bounds {bounds}").into()];
            row.extend(xs(&r.x));
            let conv = if r.converged {
                "converged: "
            } else {
                "NOT converged: "
            };
            row.extend([
                Cell::num(r.tension_n, 4),
                "".into(),
                Cell::num(r.reduction_factor, 3),
                active.join("; ").into(),
                r.indifferent.join(" ").into(),
                format!("{conv}{}", r.status).into(),
                r.evaluations.to_string().into(),
            ]);
            t.push(row);
        }
    }
    let mut notes = Vec::new();
    if is_paper {
        notes.push("as designed reproduces Table 2.8 (see the rows above); the printed optimum (1.30, 3.20, 1.55, 7.11) gives a much lower tension than Table 2.8's 2.49 / 22.61 N under the same model, and its l1 = 1.55 violates the printed bound X_L (l1 ≥ 2.5): Table 2.8's optimum does not reproduce".into());
        notes.push("what the solver finds instead: the tension falls monotonically with l2 and rises with the tube wall and with l1, so the optimum sits on the bounds — l2 at X_U (10 mm), D at g2 (D = d + t_min = 3.2 mm, a 0.1 mm wall), l1 at its lower bound; the collision constraint g1 (Eq 2.5) reduces at 90° to l2 ≥ d/2 and is inactive. The printed optimum's interior l2 = 7.11 is not a stationary point of this model. With the full-angle tendon arm the arm is exactly l2 at 90°, so r_T does not enter the objective and its value is arbitrary (objective_ignores)".into());
        notes.push("the optimum does not depend on μ (T ∝ μ), as the dissertation's identical optima for μ = 0.22 and 2 say; its X0 has r_T = 2.5 mm, outside g5 (r_T ≤ 1.3 mm): the solver starts from X0 clamped into the box".into());
    }
    Ok(DesignTable {
        table: t,
        notes,
        failures,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_printed_optimum_violates_the_printed_lower_bound() {
        let base = DesignProblem::paper(0.22, BoundsSet::Printed);
        let v = printed_optimum_violations(&base);
        assert!(v.iter().any(|s| s == "X_L: l1_mm = 1.55 < 2.5"), "{v:?}");
    }
}
