//! Mechanics of a tendon-driven continuum module: the neo-Hookean tube's reaction moment, the
//! quasi-static single-module model and the virtual-work n-module model with friction.
//!
//! This module owns the *models*: each exposes tensions, moments, residuals and analytic
//! derivatives as plain functions of the parameters. Solving them (root finds, least squares) is
//! done in [`solve`], kept apart so the equations can be read and tested on their own. Nothing
//! here reads files, images or the command line.
//!
//! Equations follow Chapter 3 of the dissertation (Adejokun): Eqs 3.19–3.21 for the tube,
//! Eqs 3.22–3.23 for the quasi-static module, Eqs 3.24–3.28 for virtual work, and Table 3.5's
//! two-term exponential form for [`expfit`]. Where the printed equations are ambiguous, the
//! reading implemented is the one that reproduces the dissertation's own numbers (see the README,
//! "What reproduces").
//!
//! # Conventions
//! - Units: lengths in mm, forces in N, shear modulus μ in N/mm² (= MPa), moments in N·mm.
//! - Angles are **radians** inside every formula and every function taking `theta_rad`; names
//!   ending in `_deg` are degrees and are converted at the boundary.
//! - Joint frame: ŷ along the proximal vertebra's axis (base → tip), x̂ across it; the tendon runs
//!   at x = −r_T, and a positive bend angle θ rotates the distal vertebra toward the tendon
//!   (counter-clockwise about ẑ). Joints are numbered 1 = base … n = tip.
//! - The tube is bent about its edge as printed in Eq 3.20 (c' ≥ 0, so every fibre stretches,
//!   λ ≥ 1); for θ < 0 the moment is taken odd, M_R(−θ) = −M_R(θ), by the tube's symmetry.

pub mod error;
pub mod expfit;
pub mod geometry;
pub mod quasi_static;
pub mod report;
pub mod solve;
pub mod tube;
pub mod virtual_work;

pub use error::MechanicsError;
pub use geometry::{Gravity, Loads, ModuleDimensions, ModuleGeometry};
pub use quasi_static::{QuasiStatic, QuasiStaticOptions, TendonArm};
pub use solve::{JointReport, SolveReport, VwSolution, VwSolver};
pub use tube::{MomentPrefactor, TubeMoment};
pub use virtual_work::{
    Coupling, Friction, FrictionState, ParameterJacobian, VirtualWork, VwJoint, VwOptions,
};

/// Degrees → radians.
pub fn deg_to_rad(deg: f64) -> f64 {
    deg.to_radians()
}

/// Radians → degrees.
pub fn rad_to_deg(rad: f64) -> f64 {
    rad.to_degrees()
}
