//! Manipulator kinematics of the transurethral robot (dissertation Sections 3.1–3.2): the
//! robot and bladder descriptions, forward kinematics, the Jacobian, inverse kinematics onto
//! the bladder wall, singularity and manipulability, the pose error from manufacturing
//! tolerances, and pictures of all of it; [`report`] builds the tables, notes and verdicts the
//! command line prints.
//!
//! This module owns the kinematic models and their solvers; it reads only the description
//! files it is given (or the bundled ones) and writes only the SVG files asked of
//! [`draw`]. It does not touch the mechanics models (the design optimisation in
//! [`crate::design`] does), the camera or the command line.
//!
//! # Conventions
//! - Units: mm; angles are **radians** inside every function and every `q` vector, degrees at
//!   the boundary (description files, `*_deg` names, `q_display` vectors).
//! - Frames: {B} at the bladder ellipsoid's centre, z up the bladder axis; the robot enters at
//!   the bottom (row 1's d = −41 mm). Craig's modified DH: ^{i−1}_iT = Rx(α) Tx(a) Rz(θ) Tz(d).
//! - Joint vector in Table 3.4's order q = [D_p, θ_R1, θ_P, θ_Y, θ_R2, θ]; the continuum's n
//!   joints each turn θ_k = θ/n.
//! - The sensor axis is the end-effector frame's x̂ (along the last link, out of the tip).
//! - Orientation outputs: rotation matrix; Z-Y-Z Euler (Eqs 3.6–3.8); Z-Y-X Euler (Table 3.4's
//!   columns). The IK uses axis-angle errors, free of Euler singularities.
//!
//! Written by hand because no maintained crate does Craig-MDH chains with coupled continuum
//! joints: the chain and Jacobian (≈ 100 lines), the damped-least-squares loop; linear algebra is
//! nalgebra's, pictures plotters', parallel grids rayon's.

pub mod bladder;
pub mod draw;
pub mod error;
pub mod fk;
pub mod grid;
pub mod ik;
pub mod motions;
pub mod pose_error;
pub mod report;
pub mod robot;
pub mod rotation;

pub use bladder::{Ellipsoid, WallPoint};
pub use error::KinematicsError;
pub use fk::{manipulability, Manipulability, Pose};
pub use ik::{
    solve, solve_multistart, IkGoal, IkReport, IkSettings, IkSolution, Orientation, Termination,
};
pub use motions::{motion, Motion, TABLE_3_4};
pub use robot::{Robot, Variable, VariableKind};
