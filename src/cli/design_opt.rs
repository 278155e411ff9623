//! `tendon-bench design-opt`: the geometric design optimisation of Section 2.5 (Eqs 2.1–2.6),
//! compared with Table 2.8.

use super::args::{parse_values, ArmArg, PrefactorArg};
use super::kinematics::TableOut;
use super::ExitStatus;
use anyhow::{bail, Result};
use clap::{Args, ValueEnum};
use tendon_bench::design::{
    BoundsSet, DesignProblem, AS_DESIGNED, PAPER_LOWER, PAPER_OPTIMUM, TABLE_2_8,
};
use tendon_bench::mechanics::QuasiStaticOptions;
use tendon_bench::output::{Cell, Table};

#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
enum BoundsArg {
    /// X_L as printed (l1, l2 ≥ 2.5 mm)
    Printed,
    /// l1, l2 ≥ L_min = 1.5 mm (Eq 2.6), as the printed optimum l1 = 1.55 implies
    Relaxed,
    /// both
    Both,
}

#[derive(Debug, Args)]
pub struct DesignOptArgs {
    /// Tube shear moduli μ (N/mm²); Table 2.8 uses 0.22 and 2.
    #[arg(long = "mu-n-per-mm2", alias = "mu", default_value = "0.22,2")]
    mu: String,
    /// Bend angle to hold (deg); Table 2.8 uses 90.
    #[arg(long, default_value_t = 90.0)]
    theta_deg: f64,
    /// Lower bounds on l1, l2.
    #[arg(long, value_enum, default_value = "both")]
    bounds: BoundsArg,
    /// Reading of the tube moment's prefactor (quasi-static model).
    #[arg(long, value_enum, default_value = "joint-length")]
    prefactor: PrefactorArg,
    /// Tendon moment arm (quasi-static model).
    #[arg(long, value_enum, default_value = "full-angle")]
    arm: ArmArg,
    #[command(flatten)]
    out: TableOut,
}

pub fn run(a: DesignOptArgs) -> Result<ExitStatus> {
    let mus = parse_values("mu", &a.mu)?;
    if let Some(m) = mus.iter().find(|m| **m <= 0.0) {
        bail!("invalid parameter mu = {m}: must be > 0");
    }
    if !(a.theta_deg > 0.0 && a.theta_deg < 180.0) {
        bail!(
            "invalid parameter theta_deg = {}: must lie in (0, 180)°",
            a.theta_deg
        );
    }
    let sets: Vec<BoundsSet> = match a.bounds {
        BoundsArg::Printed => vec![BoundsSet::Printed],
        BoundsArg::Relaxed => vec![BoundsSet::Relaxed],
        BoundsArg::Both => vec![BoundsSet::Printed, BoundsSet::Relaxed],
    };
    let options = QuasiStaticOptions {
        prefactor: a.prefactor.into(),
        arm: a.arm.into(),
    };
    let mut t = Table::new(
        format!(
            "Design optimisation (Eqs 2.1-2.6, COBYLA): minimum tension at θ = {}°",
            a.theta_deg
        ),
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
    let mut status = ExitStatus::Success;
    let mut notes = Vec::new();
    let is_paper = (a.theta_deg - 90.0).abs() < 1e-12 && options == QuasiStaticOptions::default();
    for &mu in &mus {
        let paper = TABLE_2_8
            .iter()
            .find(|(m, _, _)| (m - mu).abs() < 1e-12)
            .filter(|_| is_paper);
        let mut base = DesignProblem::paper(mu, BoundsSet::Printed);
        base.theta_rad = a.theta_deg.to_radians();
        base.options = options;
        let t_as = base.tension_n(&AS_DESIGNED)?;
        let xs = |x: &[f64; 4]| x.iter().map(|v| Cell::num(*v, 4)).collect::<Vec<_>>();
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
        let viol: Vec<String> = base
            .constraint_values(&PAPER_OPTIMUM)
            .iter()
            .filter(|c| c.margin < -1e-9)
            .map(|c| c.name.to_string())
            .chain(
                (0..4)
                    .filter(|&i| PAPER_OPTIMUM[i] < PAPER_LOWER[i])
                    .map(|i| {
                        format!(
                            "X_L: {} = {} < {}",
                            tendon_bench::design::VARIABLES[i],
                            PAPER_OPTIMUM[i],
                            PAPER_LOWER[i]
                        )
                    }),
            )
            .collect();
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
        for &set in &sets {
            let mut p = DesignProblem::paper(mu, set);
            p.theta_rad = a.theta_deg.to_radians();
            p.options = options;
            let r = p.solve()?;
            if !r.converged {
                status = ExitStatus::Partial;
                eprintln!(
                    "mu = {mu}, bounds {set:?}: solver did not converge: {}",
                    r.status
                );
            }
            let active: Vec<String> = r
                .constraints
                .iter()
                .filter(|c| c.active)
                .map(|c| c.name.to_string())
                .chain(r.active_bounds.iter().cloned())
                .collect();
            let mut row = vec![
                Cell::num(mu, 3),
                format!(
                    "optimum, bounds {}",
                    if set == BoundsSet::Printed {
                        "printed (l ≥ 2.5)"
                    } else {
                        "relaxed (l ≥ 1.5)"
                    }
                )
                .into(),
            ];
            row.extend(xs(&r.x));
            row.extend([
                Cell::num(r.tension_n, 4),
                "".into(),
                Cell::num(r.reduction_factor, 3),
                active.join("; ").into(),
                r.indifferent.join(" ").into(),
                format!(
                    "{}{}",
                    if r.converged {
                        "converged: "
                    } else {
                        "NOT converged: "
                    },
                    r.status
                )
                .into(),
                r.evaluations.to_string().into(),
            ]);
            t.push(row);
        }
    }
    if is_paper {
        notes.push("as designed reproduces Table 2.8 (see the rows above); the printed optimum (1.30, 3.20, 1.55, 7.11) gives a much lower tension than Table 2.8's 2.49 / 22.61 N under the same model, and its l1 = 1.55 violates the printed bound X_L (l1 ≥ 2.5): Table 2.8's optimum does not reproduce".into());
        notes.push("what the solver finds instead: the tension falls monotonically with l2 and rises with the tube wall and with l1, so the optimum sits on the bounds — l2 at X_U (10 mm), D at g2 (D = d + t_min = 3.2 mm, a 0.1 mm wall), l1 at its lower bound; the collision constraint g1 (Eq 2.5) reduces at 90° to l2 ≥ d/2 and is inactive. The printed optimum's interior l2 = 7.11 is not a stationary point of this model. With the full-angle tendon arm the arm is exactly l2 at 90°, so r_T does not enter the objective and its value is arbitrary (objective_ignores)".into());
        notes.push("the optimum does not depend on μ (T ∝ μ), as the dissertation's identical optima for μ = 0.22 and 2 say; its X0 has r_T = 2.5 mm, outside g5 (r_T ≤ 1.3 mm): the solver starts from X0 clamped into the box".into());
    }
    a.out.emit(&t, &notes)?;
    Ok(status)
}
