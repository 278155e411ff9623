//! The kinematics and design figures: Table 3.2 (pose error), Table 3.4 (IK motions) and
//! Table 2.8's optimum as the constrained solver finds it (Section 2.5).

use super::{Published, Row, Status};
use crate::design::{BoundsSet, DesignProblem, TABLE_2_8};
use crate::kinematics::motions::{zeta_difference_norm, PAPER_TOLERANCE_DEG, TABLE_3_4};
use crate::kinematics::pose_error::{
    combined_tolerances, pose_error, table_3_2, PAPER_COMBINED_ORIENTATION_DEG,
    PAPER_COMBINED_POSITION_MM, TABLE_3_2_DELTAS_MM,
};
use crate::kinematics::robot::Robot;

/// Table 3.2 is printed to 3 decimals (the acceptance: exact to 3 decimals).
const TABLE_3_2_TOL_MM: f64 = 0.0005;
/// Combined e_pose: ±0.001 mm (the acceptance tolerance).
const E_POSE_TOL_MM: f64 = 0.001;
/// Table 3.4 evaluated positions: within 0.15 mm (the acceptance tolerance; the facts file explains a
/// constant +0.1 mm in z from d₁ = −41 vs −40.9).
const TABLE_3_4_TOL_MM: f64 = 0.15;
/// Table 3.4's E_ζ is recomputed from its ζ columns, which are themselves printed to 2 decimals:
/// each component difference carries up to ±0.01 of rounding, the norm of three up to
/// √3·0.01 ≈ 0.017.
const E_ZETA_TOL: f64 = 0.02;

fn row(
    source: &str,
    quantity: String,
    paper: Published,
    computed: Option<f64>,
    status: Status,
    note: String,
    decimals: usize,
) -> Row {
    Row {
        source: source.into(),
        quantity,
        paper,
        computed,
        computed_as_stated: None,
        status,
        note,
        decimals,
    }
}

/// Kinematics and design comparison rows.
pub fn rows() -> Result<Vec<Row>, String> {
    let mut out = Vec::new();
    let robot = Robot::bundled();
    let q0 = vec![0.0; robot.dof()];
    let t32 = table_3_2(&robot, &q0, TABLE_3_2_DELTAS_MM).map_err(|e| e.to_string())?;
    for r in &t32 {
        let c = r.error.position_error_mm;
        let ok = (c - r.paper_position_mm).abs() <= TABLE_3_2_TOL_MM;
        out.push(row(
            "Table 3.2",
            format!("{}: tip position error at zero joints (mm)", r.label),
            Published::Num(r.paper_position_mm),
            Some(c),
            if ok {
                Status::Reproduced
            } else {
                Status::Differs
            },
            "influence matrices by differentiation (Eqs 3.2–3.5); exact to 3 decimals".into(),
            3,
        ));
    }
    let comb = pose_error(
        &robot,
        &q0,
        &combined_tolerances(&robot, TABLE_3_2_DELTAS_MM),
    )
    .map_err(|e| e.to_string())?;
    let ok = (comb.position_error_mm - PAPER_COMBINED_POSITION_MM).abs() <= E_POSE_TOL_MM;
    out.push(row(
        "Section 3.1.2",
        "combined e_pose, position (mm)".into(),
        Published::Num(PAPER_COMBINED_POSITION_MM),
        Some(comb.position_error_mm),
        if ok {
            Status::Reproduced
        } else {
            Status::Differs
        },
        "vertebra tolerances + 0.002° per angle + 0.0762 mm prismatic; tolerance ±0.001 mm".into(),
        4,
    ));
    out.push(row(
        "Section 3.1.2",
        "combined e_pose, orientation (°)".into(),
        Published::Num(PAPER_COMBINED_ORIENTATION_DEG),
        Some(comb.orientation_error_deg),
        Status::Differs,
        "the same tolerances give this; the printed 0.008° does not follow".into(),
        4,
    ));
    for m in &TABLE_3_4 {
        let q = robot
            .q_from_display(&m.q_display)
            .map_err(|e| e.to_string())?;
        let p = robot.fk(&q).position_mm;
        let d = ((p.x - m.evaluated_mm[0]).powi(2)
            + (p.y - m.evaluated_mm[1]).powi(2)
            + (p.z - m.evaluated_mm[2]).powi(2))
        .sqrt();
        out.push(row(
            "Table 3.4",
            format!(
                "motion {}: |FK(computed joints) − evaluated position| (mm)",
                m.name
            ),
            Published::Num(0.0),
            Some(d),
            if d <= TABLE_3_4_TOL_MM {
                Status::Reproduced
            } else {
                Status::Differs
            },
            "Craig MDH of Table 3.1; a constant +0.1 mm in z (d₁ = −41 printed, −40.9 fits)".into(),
            3,
        ));
        let zeta = zeta_difference_norm(m);
        let value_ok = (zeta - m.e_zeta_printed).abs() <= E_ZETA_TOL;
        out.push(row(
            "Table 3.4",
            format!(
                "motion {}: E_ζ (printed against a {PAPER_TOLERANCE_DEG}° tolerance)",
                m.name
            ),
            Published::Num(m.e_zeta_printed),
            Some(zeta),
            if value_ok {
                Status::ClaimFails
            } else {
                Status::Differs
            },
            format!(
                "the value reproduces as the norm of the ZYX-Euler differences in radians \
                 (within {E_ZETA_TOL}); that is {:.0}°, so the paper's claim that IK met the \
                 {PAPER_TOLERANCE_DEG}° tolerance fails",
                zeta.to_degrees()
            ),
            2,
        ));
    }
    for (mu, as_designed, optimum) in TABLE_2_8 {
        let rep = DesignProblem::paper(mu, BoundsSet::Printed)
            .solve()
            .map_err(|e| e.to_string())?;
        out.push(row(
            "Table 2.8",
            format!("optimised T at 90°, μ = {mu}, solver's optimum (N)"),
            Published::Num(optimum),
            Some(rep.tension_n),
            Status::NotReproducible,
            format!(
                "COBYLA over (r_T, D, l₁, l₂) with Eqs 2.4–2.6 finds x = ({:.2}, {:.2}, {:.2}, {:.2}) mm, {:.1}× below as designed ({as_designed} N); the printed optimum does not reproduce",
                rep.x[0], rep.x[1], rep.x[2], rep.x[3], rep.reduction_factor
            ),
            3,
        ));
    }
    Ok(out)
}
