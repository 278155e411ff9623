//! Table 3.4 of the dissertation: the five IK test motions A–E, as printed.
//!
//! Facts re-computed from the table (see the README's kinematics section):
//! - Its ζ columns are **Z-Y-X Euler angles in radians** (MATLAB `rotm2eul`'s default), though
//!   the footnote says (α, β, γ) in degrees and Eq 3.6 defines Z-Y-Z.
//! - Its E_ζ is the norm of the radian ζ difference (3.14, 3.85, 3.34, 0.83, 3.79), compared
//!   with a "4°" tolerance: read as radians, no motion but D meets the orientation tolerance
//!   (3.14 rad = 180°: motion A's evaluated sensor axis points the opposite way).
//! - Motion D's computed D_p = −0.54 mm is outside the prismatic joint's 0–130 mm limit.
//! - FK of the computed joints lands on the evaluated positions within 0.09–0.12 mm, a constant
//!   +0.1 mm in z: they fit d₁ = −40.9 mm, not Table 3.1's −41.
//! - The initial pose (0, 0, 9.10) is D_p = 10 mm with all angles 0 (and d₁ = −40.9).

// The printed values 3.14 / -3.14 are the table's, not approximations of π to be replaced.
#![allow(clippy::approx_constant)]

use super::error::{KinematicsError, Result};

/// One row of Table 3.4.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// The motion's letter, A–E.
    pub name: &'static str,
    /// Desired position in {B} as printed (mm).
    pub desired_mm: [f64; 3],
    /// Desired orientation as printed (ZYX Euler, radians).
    pub desired_zyx_rad: [f64; 3],
    /// Evaluated position in {B} as printed (mm).
    pub evaluated_mm: [f64; 3],
    /// Evaluated orientation as printed (ZYX Euler, radians).
    pub evaluated_zyx_rad: [f64; 3],
    /// Computed joints q = [D_p (mm), θ_R1, θ_P, θ_Y, θ_R2, θ (deg)].
    pub q_display: [f64; 6],
    /// Position error E_p as printed (mm).
    pub e_p_mm: f64,
    /// As printed; labelled degrees, computed from radians.
    pub e_zeta_printed: f64,
    /// IK iterations as printed.
    pub iterations: usize,
}

/// Initial pose of every motion: position (mm) and ZYX orientation (rad) as printed.
pub const INITIAL_POSITION_MM: [f64; 3] = [0.0, 0.0, 9.10];
/// Initial orientation as printed (ZYX Euler, rad).
pub const INITIAL_ZYX_RAD: [f64; 3] = [0.0, -1.57, -3.14];
/// The joint vector of the initial pose: D_p = 10 mm, every angle 0.
pub const INITIAL_Q_DISPLAY: [f64; 6] = [10.0, 0.0, 0.0, 0.0, 0.0, 0.0];
/// Table 3.4's (and Section 3.2.2's) tolerance ε_d = [1 mm, 4°].
pub const PAPER_TOLERANCE_MM: f64 = 1.0;
/// Table 3.4's orientation tolerance as printed (labelled °, with [`PAPER_TOLERANCE_MM`]).
pub const PAPER_TOLERANCE_DEG: f64 = 4.0;

/// Table 3.4's five motions A–E, as printed.
pub const TABLE_3_4: [Motion; 5] = [
    Motion {
        name: "A",
        desired_mm: [9.49, 2.08, 40.01],
        desired_zyx_rad: [-0.20, 1.39, -0.17],
        evaluated_mm: [9.41, 2.04, 39.02],
        evaluated_zyx_rad: [0.04, -1.32, 1.42],
        q_display: [40.69, 45.74, -3.68, 1.16, -142.12, -11.22],
        e_p_mm: 0.99,
        e_zeta_printed: 3.14,
        iterations: 11129,
    },
    Motion {
        name: "B",
        desired_mm: [-8.47, 26.92, 33.09],
        desired_zyx_rad: [1.89, -1.02, -0.76],
        evaluated_mm: [-8.36, 26.52, 32.24],
        evaluated_zyx_rad: [2.07, -1.21, 3.08],
        q_display: [38.30, 51.15, -13.47, -16.38, 61.03, -5.61],
        e_p_mm: 0.94,
        e_zeta_printed: 3.85,
        iterations: 927,
    },
    Motion {
        name: "C",
        desired_mm: [39.52, -8.67, 20.45],
        desired_zyx_rad: [0.20, 0.58, 0.06],
        evaluated_mm: [39.53, -8.34, 19.55],
        evaluated_zyx_rad: [-0.18, -0.99, -2.86],
        q_display: [32.71, 2.19, -33.00, 8.21, 5.62, -1.29],
        e_p_mm: 0.96,
        e_zeta_printed: 3.34,
        iterations: 1534,
    },
    Motion {
        name: "D",
        desired_mm: [-13.71, 24.51, -33.09],
        desired_zyx_rad: [2.11, 1.01, 0.61],
        evaluated_mm: [-13.83, 24.80, -32.93],
        evaluated_zyx_rad: [1.44, 0.58, 0.85],
        q_display: [-0.54, 25.83, 35.58, 17.63, -6.44, -153.08],
        e_p_mm: 0.35,
        e_zeta_printed: 0.83,
        iterations: 8,
    },
    Motion {
        name: "E",
        desired_mm: [14.34, -45.54, -4.28],
        desired_zyx_rad: [1.25, -0.12, -0.09],
        evaluated_mm: [14.11, -44.78, -4.65],
        evaluated_zyx_rad: [-1.19, -0.67, -2.93],
        q_display: [19.36, 155.06, 40.15, -38.05, 160.33, -5.96],
        e_p_mm: 0.88,
        e_zeta_printed: 3.79,
        iterations: 751,
    },
];

/// Looks a motion up by name (case-insensitive).
pub fn motion(name: &str) -> Result<&'static Motion> {
    TABLE_3_4
        .iter()
        .find(|m| m.name.eq_ignore_ascii_case(name.trim()))
        .ok_or_else(|| KinematicsError::UnknownMotion {
            name: name.to_string(),
        })
}

/// Norm of the printed ζ difference (radians), i.e. what the table's E_ζ column computes.
pub fn zeta_difference_norm(m: &Motion) -> f64 {
    (0..3)
        .map(|k| (m.desired_zyx_rad[k] - m.evaluated_zyx_rad[k]).powi(2))
        .sum::<f64>()
        .sqrt()
}
