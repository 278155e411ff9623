//! Pose error from manufacturing and joint tolerances (Section 3.1.2, Eqs 3.2–3.5).
//!
//! The actual pose is T_actual = T (I ± Σᵢ T*_νᵢ Δνᵢ) (Eq 3.4) with the influence matrices
//! T*_νᵢ = T⁻¹ ∂T/∂νᵢ (Eq 3.3), obtained here by exact differentiation of the chain:
//! - a vertebra dimension ν ∈ {L_v, l_J1, l_J2} lengthens every continuum link a = L2 = L_v +
//!   l_J1 + l_J2 (rows whose `a_mm = "L2"`), so ∂p/∂ν = Σ x̂_{row−1} over those rows and the
//!   orientation does not change;
//! - a joint tolerance Δq_j moves the pose along the Jacobian column j (mm per mm or per rad;
//!   rad per rad).
//!
//! With all Δν taken at their magnitude (Table 3.2 lists |Δν|), the position error is
//! |Σᵢ ∂p/∂νᵢ Δνᵢ| and the orientation error the angle of Σᵢ ∂ω/∂νᵢ Δνᵢ (a first-order
//! rotation vector, in degrees). Eq 3.5 compares Z-Y-Z Euler vectors instead; that literal value
//! is reported beside it ([`PoseError::orientation_error_zyz_deg`]), from T_actual with its
//! rotation re-orthonormalised (exp of the rotation vector).
//!
//! At zero joints the continuum segment is straight, every L2 link is collinear, and each
//! dimension's error is exactly n·Δν (5 × 0.277 = 1.385 mm, …): Table 3.2.

use super::error::{KinematicsError, Result};
use super::fk::Pose;
use super::robot::Robot;
use super::rotation::zyz_from_matrix;
use nalgebra::{Rotation3, Vector3};
use serde::Serialize;

/// One tolerance: a vertebra dimension or a joint variable.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Tolerance {
    /// Vertebra cylindrical length L_v (mm).
    VertebraLength(f64),
    /// Top link joint length l_J1 (mm).
    LinkJ1(f64),
    /// Base link joint length l_J2 (mm).
    LinkJ2(f64),
    /// A joint variable by index, in internal units (rad or mm).
    Joint {
        /// Index of the variable in [`Robot::variables`] (0-based).
        index: usize,
        /// The tolerance, in the variable's internal unit (rad or mm).
        delta: f64,
    },
}

impl Tolerance {
    /// Label used in tables: ΔL_v, Δl_J1, Δl_J2, Δ<variable>.
    pub fn label(&self, robot: &Robot) -> String {
        match self {
            Tolerance::VertebraLength(_) => "ΔL_v".into(),
            Tolerance::LinkJ1(_) => "Δl_J1".into(),
            Tolerance::LinkJ2(_) => "Δl_J2".into(),
            Tolerance::Joint { index, .. } => {
                format!(
                    "Δ{}",
                    robot.variables.get(*index).map_or("?", |v| v.name.as_str())
                )
            }
        }
    }
}

/// Table 3.2's measured vertebra variations (Section 3.1.2): |ΔL_v|, |Δl_J1|, |Δl_J2| in mm.
pub const TABLE_3_2_DELTAS_MM: [f64; 3] = [0.277, 0.074, 0.123];
/// Section 3.1.2's joint tolerances: 0.002° for every revolute joint and θ, 0.0762 mm for D_p.
pub const JOINT_TOLERANCE_DEG: f64 = 0.002;
/// Section 3.1.2's tolerance of the prismatic joint D_p (mm), with [`JOINT_TOLERANCE_DEG`].
pub const PRISMATIC_TOLERANCE_MM: f64 = 0.0762;

/// The pose error of a set of tolerances at one configuration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PoseError {
    /// |P_actual − P_theor| (mm).
    pub position_error_mm: f64,
    /// Angle of the first-order orientation change (degrees).
    pub orientation_error_deg: f64,
    /// Eq 3.5 literally: |ζ_actual − ζ_theor| with ζ the Z-Y-Z Euler angles (degrees); `None`
    /// when the theoretical orientation is at a Z-Y-Z singularity (sin β ≈ 0), where Euler
    /// differences are meaningless.
    pub orientation_error_zyz_deg: Option<f64>,
}

/// Influence of one tolerance: (∂p/∂ν, ∂ω/∂ν) per unit of ν.
fn influence(robot: &Robot, q: &[f64], tol: &Tolerance) -> Result<(Vector3<f64>, Vector3<f64>)> {
    match tol {
        Tolerance::VertebraLength(_) | Tolerance::LinkJ1(_) | Tolerance::LinkJ2(_) => {
            if robot.continuum.is_none() {
                return Err(KinematicsError::InvalidParameter {
                    name: "tolerance",
                    value: 0.0,
                    expected: "vertebra tolerances need a robot with a [continuum] segment",
                });
            }
            let frames = robot.frames(q);
            let mut dp = Vector3::zeros();
            for (k, row) in robot.rows.iter().enumerate() {
                if row.a_is_module_pitch {
                    // a_{i−1} translates along x̂ of the frame before the row.
                    dp += frames[k].rotation.column(0);
                }
            }
            Ok((dp, Vector3::zeros()))
        }
        Tolerance::Joint { index, .. } => {
            if *index >= robot.dof() {
                return Err(KinematicsError::InvalidParameter {
                    name: "tolerance joint index",
                    value: *index as f64,
                    expected: "must name a joint of the robot",
                });
            }
            let (_, j) = robot.jacobian(q);
            let c = j.column(*index);
            Ok((
                Vector3::new(c[0], c[1], c[2]),
                Vector3::new(c[3], c[4], c[5]),
            ))
        }
    }
}

fn magnitude(t: &Tolerance) -> f64 {
    match t {
        Tolerance::VertebraLength(d) | Tolerance::LinkJ1(d) | Tolerance::LinkJ2(d) => *d,
        Tolerance::Joint { delta, .. } => *delta,
    }
}

/// Pose error of `tolerances` (all applied with the same sign) at joints `q` (internal units).
pub fn pose_error(robot: &Robot, q: &[f64], tolerances: &[Tolerance]) -> Result<PoseError> {
    robot.check_len(q.len())?;
    let mut dp = Vector3::zeros();
    let mut dw = Vector3::zeros();
    for t in tolerances {
        let m = magnitude(t);
        if !m.is_finite() {
            return Err(KinematicsError::InvalidParameter {
                name: "tolerance",
                value: m,
                expected: "must be finite",
            });
        }
        let (p, w) = influence(robot, q, t)?;
        dp += p * m.abs();
        dw += w * m.abs();
    }
    let theor: Pose = robot.fk(q);
    let r_act = Rotation3::new(dw).matrix() * theor.rotation;
    let z_t = zyz_from_matrix(&theor.rotation);
    let zyz = if z_t[1].sin().abs() > 1e-6 {
        let z_a = zyz_from_matrix(&r_act);
        let d: f64 = (0..3)
            .map(|k| {
                let mut x = z_a[k] - z_t[k];
                x = (x + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI)
                    - std::f64::consts::PI;
                x * x
            })
            .sum::<f64>()
            .sqrt();
        Some(d.to_degrees())
    } else {
        None
    };
    Ok(PoseError {
        position_error_mm: dp.norm(),
        orientation_error_deg: dw.norm().to_degrees(),
        orientation_error_zyz_deg: zyz,
    })
}

/// One row of Table 3.2: which vertebra tolerances, the paper's numbers and ours.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Table32Row {
    /// Which tolerances are combined (e.g. "ΔL_v, Δl_J1").
    pub label: String,
    /// The printed position error (mm).
    pub paper_position_mm: f64,
    /// The printed orientation error (°).
    pub paper_orientation_deg: f64,
    /// The pose error recomputed here.
    pub error: PoseError,
}

/// Table 3.2 as printed: position / orientation error for each combination of ΔL_v, Δl_J1,
/// Δl_J2 at zero joints.
pub const TABLE_3_2: [(&str, [bool; 3], f64, f64); 7] = [
    ("ΔL_v", [true, false, false], 1.385, 0.0),
    ("Δl_J1", [false, true, false], 0.370, 0.0),
    ("Δl_J2", [false, false, true], 0.615, 0.0),
    ("ΔL_v, Δl_J1", [true, true, false], 1.755, 0.0),
    ("ΔL_v, Δl_J2", [true, false, true], 2.000, 0.0),
    ("Δl_J1, Δl_J2", [false, true, true], 0.985, 0.0),
    ("ΔL_v, Δl_J1, Δl_J2", [true, true, true], 2.370, 0.0),
];
/// Section 3.1.2's combined e_pose = [2.446 mm, 0.008°].
pub const PAPER_COMBINED_POSITION_MM: f64 = 2.446;
/// Section 3.1.2's combined orientation error (°), with [`PAPER_COMBINED_POSITION_MM`].
pub const PAPER_COMBINED_ORIENTATION_DEG: f64 = 0.008;

/// Recomputes Table 3.2 at joints `q` (Table 3.2 itself is at q = 0).
pub fn table_3_2(robot: &Robot, q: &[f64], deltas_mm: [f64; 3]) -> Result<Vec<Table32Row>> {
    TABLE_3_2
        .iter()
        .map(|(label, on, pp, po)| {
            let mut t = Vec::new();
            if on[0] {
                t.push(Tolerance::VertebraLength(deltas_mm[0]));
            }
            if on[1] {
                t.push(Tolerance::LinkJ1(deltas_mm[1]));
            }
            if on[2] {
                t.push(Tolerance::LinkJ2(deltas_mm[2]));
            }
            Ok(Table32Row {
                label: label.to_string(),
                paper_position_mm: *pp,
                paper_orientation_deg: *po,
                error: pose_error(robot, q, &t)?,
            })
        })
        .collect()
}

/// Section 3.1.2's full tolerance set: the three vertebra variations, 0.002° on every angle
/// variable (θ_R1, θ_P, θ_Y, θ_R2, θ) and 0.0762 mm on every length variable (D_p).
pub fn combined_tolerances(robot: &Robot, deltas_mm: [f64; 3]) -> Vec<Tolerance> {
    let mut t = vec![
        Tolerance::VertebraLength(deltas_mm[0]),
        Tolerance::LinkJ1(deltas_mm[1]),
        Tolerance::LinkJ2(deltas_mm[2]),
    ];
    for (i, v) in robot.variables.iter().enumerate() {
        let delta = match v.kind {
            super::robot::VariableKind::Angle => JOINT_TOLERANCE_DEG.to_radians(),
            super::robot::VariableKind::Length => PRISMATIC_TOLERANCE_MM,
        };
        t.push(Tolerance::Joint { index: i, delta });
    }
    t
}
