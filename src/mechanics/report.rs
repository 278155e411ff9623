//! The tables of the `model` command: the tube moment (Eqs 3.19–3.21), quasi-static tensions
//! and bend angles (Eqs 3.22–3.23), virtual-work joint angles (Eqs 3.24–3.28) and the two-term
//! exponential fit of Table 3.5.
//!
//! # Conventions
//! Angles in the tables are degrees (`*_deg`), converted from the models' radians here;
//! tensions N, moments N·mm, μ N/mm². A value the model cannot give (an unreachable tension, a
//! bend angle outside the model's range) is an empty cell with the reason in the `status`
//! column, never a number.

use super::expfit::{fit_two_term_exponential, ExpFit};
use super::{MechanicsError, QuasiStatic, TubeMoment, VirtualWork, VwSolver};
use crate::output::{Cell, Table};

/// A table, the lines to print beside it, and whether a row failed.
#[derive(Debug, Clone)]
pub struct ModelTable {
    /// The table.
    pub table: Table,
    /// `what = value: why` lines in row order: rows the model could not give or that did not
    /// converge, and the friction notes of virtual work.
    pub messages: Vec<String>,
    /// Some row failed or did not converge.
    pub partial: bool,
}

/// M_R and dM_R/dθ at every angle of `theta_deg` for modulus `mu` (N/mm²).
pub fn moment_table(
    tube: &TubeMoment,
    theta_deg: &[f64],
    mu: f64,
) -> Result<Table, MechanicsError> {
    let mut t = Table::new("", &["theta_deg", "moment_n_mm", "slope_n_mm_per_rad"]);
    for &th in theta_deg {
        let m = tube.moment_checked(th.to_radians(), mu)?;
        let (_, dm) = tube.moment_and_slope(th.to_radians(), mu);
        t.push(vec![Cell::num(th, 4), Cell::num(m, 9), Cell::num(dm, 9)]);
    }
    Ok(t)
}

/// `(input, value)` rows of a one-input model: `ok` or the model's reason in `status`.
fn sweep(
    header: [&str; 3],
    inputs: &[f64],
    decimals: (usize, usize),
    f: impl Fn(f64) -> Result<f64, MechanicsError>,
) -> ModelTable {
    let mut t = Table::new("", &header);
    let mut failures = Vec::new();
    for &x in inputs {
        match f(x) {
            Ok(v) => t.push(vec![
                Cell::num(x, decimals.0),
                Cell::num(v, decimals.1),
                "ok".into(),
            ]),
            Err(e) => {
                failures.push(format!("{} = {x}: {e}", header[0]));
                t.push(vec![
                    Cell::num(x, decimals.0),
                    Cell::num(f64::NAN, 0),
                    e.to_string().into(),
                ]);
            }
        }
    }
    ModelTable {
        table: t,
        partial: !failures.is_empty(),
        messages: failures,
    }
}

/// Quasi-static tension T(θ) (Eqs 3.22–3.23) at every angle of `theta_deg`.
pub fn tension_table(m: &QuasiStatic, theta_deg: &[f64]) -> ModelTable {
    sweep(
        ["theta_deg", "tension_n", "status"],
        theta_deg,
        (4, 9),
        |th| m.tension_n(th.to_radians()),
    )
}

/// Quasi-static bend angle θ(T) (the inverse of Eqs 3.22–3.23) at every tension.
pub fn angle_table(m: &QuasiStatic, tensions_n: &[f64]) -> ModelTable {
    sweep(
        ["tension_n", "theta_deg", "status"],
        tensions_n,
        (6, 9),
        |tn| m.bend_angle_rad(tn).map(f64::to_degrees),
    )
}

/// Virtual-work joint angles (Eqs 3.24–3.28) for every tension: the angles, their sum, the
/// solve, the joints held by friction or with a floored tension, and notes.
pub fn vw_table(model: &VirtualWork, joints: usize, tensions_n: &[f64]) -> ModelTable {
    let mut header = vec!["tension_n".to_string()];
    header.extend((1..=joints).map(|i| format!("theta{i}_deg")));
    header.extend(
        [
            "total_deg",
            "converged",
            "iterations",
            "residual_n_mm",
            "termination",
            "held_by_friction",
            "tension_floored",
            "notes",
        ]
        .map(String::from),
    );
    let hdr: Vec<&str> = header.iter().map(String::as_str).collect();
    let mut t = Table::new("", &hdr);
    let (mut messages, mut partial) = (Vec::new(), false);
    let list = |v: Vec<usize>| {
        v.iter()
            .map(|j| j.to_string())
            .collect::<Vec<_>>()
            .join(";")
    };
    for (tn, s) in tensions_n
        .iter()
        .zip(VwSolver::default().sweep(model, tensions_n))
    {
        let mut row = vec![Cell::num(*tn, 6)];
        // The point an unconverged solve stopped at is no solution of the model: its angle cells
        // stay empty (NaN), as `model tension` leaves an unreachable angle's; `termination` says
        // why.
        let shown = |deg: f64| {
            if s.report.converged {
                deg
            } else {
                f64::NAN
            }
        };
        row.extend(
            s.theta_rad
                .iter()
                .map(|th| Cell::num(shown(th.to_degrees()), 6)),
        );
        row.push(Cell::num(
            shown(s.theta_rad.iter().sum::<f64>().to_degrees()),
            6,
        ));
        row.push(s.report.converged.to_string().into());
        row.push(s.report.iterations.to_string().into());
        row.push(Cell::num(s.report.residual_norm_n_mm, 3));
        row.push(s.report.termination.clone().into());
        row.push(list(s.held_by_friction()).into());
        row.push(list(s.tension_floored()).into());
        let notes = s.notes(*tn);
        messages.extend(notes.iter().map(|n| format!("tension_n = {tn}: {n}")));
        row.push(notes.join("; ").into());
        if !s.report.converged {
            partial = true;
            messages.push(format!(
                "tension_n = {tn}: not converged: {}",
                s.report.termination
            ));
        }
        t.push(row);
    }
    ModelTable {
        table: t,
        messages,
        partial,
    }
}

/// The coefficients of a two-term exponential fit T = a·e^{bθ} + c·e^{dθ} (θ in rad).
pub fn expfit_table(f: &ExpFit) -> Table {
    let mut t = Table::new(
        "",
        &[
            "a_n",
            "b_per_rad",
            "c_n",
            "d_per_rad",
            "r_squared",
            "rmse_n",
            "theta_unit",
            "converged",
        ],
    );
    t.push(vec![
        Cell::num(f.a, 6),
        Cell::num(f.b, 6),
        Cell::num(f.c, 6),
        Cell::num(f.d, 6),
        Cell::num(f.r_squared, 9),
        Cell::num(f.rmse_n, 6),
        "rad".into(),
        f.converged.to_string().into(),
    ]);
    t
}

/// An error of a `model` command: a value refused or the model's.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// A command-line value refused (names the flag and the value).
    #[error(transparent)]
    Value(#[from] crate::input::values::ValueError),
    /// The model refused a parameter or could not be solved.
    #[error(transparent)]
    Mechanics(#[from] MechanicsError),
}

/// The two-term exponential fit (Table 3.5) of the quasi-static tension sampled at every
/// angle of `theta_deg` (each within the model's range).
pub fn expfit(m: &QuasiStatic, theta_deg: &[f64]) -> Result<ExpFit, ModelError> {
    checks::angles(theta_deg, m.max_angle_rad().to_degrees())?;
    let th: Vec<f64> = theta_deg.iter().map(|d| d.to_radians()).collect();
    let tn: Vec<f64> = th
        .iter()
        .map(|&x| m.tension_n(x))
        .collect::<Result<_, _>>()?;
    Ok(fit_two_term_exponential(&th, &tn)?)
}

/// The checks of the `model` command's values, each refusal naming the flag, the value and
/// the bound.
pub mod checks {
    use crate::input::values::{count_at_most, in_range, parse_values, show, ValueError};
    use crate::mechanics::error::MAX_MODULUS_N_PER_MM2;
    use crate::mechanics::virtual_work::MAX_JOINTS;

    type Result<T> = std::result::Result<T, ValueError>;

    /// Most tensions one `model vw` run solves (each a Newton/LM solve of n joints).
    pub const MAX_VW_TENSIONS: usize = 10_000;

    /// `--mu-n-per-mm2` within (0, 1e5] N/mm².
    pub fn mu(mu: f64) -> Result<f64> {
        if mu <= 0.0 {
            return Err(ValueError(format!(
                "invalid --mu-n-per-mm2 = {}: must be > 0 N/mm²",
                show(mu)
            )));
        }
        in_range(
            "--mu-n-per-mm2",
            mu,
            0.0,
            MAX_MODULUS_N_PER_MM2,
            "N/mm² (above every solid's shear modulus; elastomer tubes are ≈ 0.1–10)",
        )
    }

    /// The bend angles (°) of the value list `spec` typed for `name`, each within [0, `max_deg`].
    pub fn angle_list(name: &str, spec: &str, max_deg: f64) -> Result<Vec<f64>> {
        let theta = parse_values(name, spec)?;
        angles(&theta, max_deg)?;
        Ok(theta)
    }

    /// Bend angles (°) within [0, `max_deg`].
    pub fn angles(theta_deg: &[f64], max_deg: f64) -> Result<()> {
        match theta_deg.iter().find(|t| !(0.0..=max_deg).contains(*t)) {
            Some(t) => Err(ValueError(format!(
                "invalid parameter theta_deg = {t}: must lie in [0, {max_deg}]°"
            ))),
            None => Ok(()),
        }
    }

    /// The joints, tensions (N) and per-joint moduli (N/mm², one for all joints or one per
    /// joint, base first) of `model vw`, checked.
    pub fn vw(joints: usize, tension_n: &str, mu: &str) -> Result<(Vec<f64>, Vec<f64>)> {
        if joints == 0 {
            return Err(ValueError(
                "invalid --joints = 0: need at least one joint".into(),
            ));
        }
        count_at_most(
            "--joints",
            joints,
            MAX_JOINTS,
            "a solve costs O(n³); the bench's segments have 1–3 joints",
        )?;
        let tensions = parse_values("tension_n", tension_n)?;
        if tensions.len() > MAX_VW_TENSIONS {
            return Err(ValueError(format!(
                "invalid --tension-n = {tension_n}: {} tensions; at most {MAX_VW_TENSIONS} per run",
                tensions.len()
            )));
        }
        if let Some(t) = tensions.iter().find(|t| **t < 0.0) {
            return Err(ValueError(format!(
                "invalid parameter tension_n = {t}: must be ≥ 0"
            )));
        }
        let mus = parse_values("mu", mu)?;
        for &m in &mus {
            self::mu(m)?;
        }
        let mus = match mus.len() {
            1 => vec![mus[0]; joints],
            n if n == joints => mus,
            n => {
                return Err(ValueError(format!(
                    "--mu-n-per-mm2 has {n} values for {joints} joints: give one, or one per joint"
                )))
            }
        };
        Ok((tensions, mus))
    }
}
