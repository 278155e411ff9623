//! Equivalent shear modulus identification (dissertation Section 4.2, Eq 4.5).
//!
//! From single-module tension–bend-angle points this module inverts the quasi-static model for
//! each point's experimental modulus μ_exp ([`invert`]), and fits the bivariate polynomial surface
//! μ_est,eq(L, θ) of Eq 4.5 by linear least squares with statistics, leave-one-out validation and a
//! search over lower-order surfaces ([`surface`]). It also evaluates the published Eq 4.5
//! coefficients and their rounding sensitivity. Input data (the bundled transcriptions of the
//! dissertation's tables, the reconstructed single-module set, and `measure`'s outputs) are read
//! in [`data`].
//!
//! This module owns the data readers and the modulus fit; it uses the models of
//! [`crate::mechanics`] and never re-implements them. Model-versus-experiment comparisons live in
//! [`crate::validation`].
//!
//! # Conventions
//! - θ is in **radians** inside Eq 4.5 (the only reading that gives moduli of the right
//!   magnitude); lengths in mm; μ in N/mm². Angles in files and tables are degrees (`_deg`).
//! - Eq 4.5's terms are Lⁿ θᵐ for n = 0…2, m = 0…4 − n, in the printed coefficient order
//!   (p00, p01, p02, p03, p04, p10, p11, p12, p13, p20, p21, p22).

pub mod data;
pub mod error;
pub mod inputs;
pub mod invert;
pub mod report;
pub mod surface;
pub mod synthetic;

pub use data::{MultiJointTable, SinglePoint};
pub use error::ModulusError;
pub use invert::{invert_points, ModulusPoint, Unexplained};
pub use surface::{fit_surface, PolySurface, SurfaceFit};
