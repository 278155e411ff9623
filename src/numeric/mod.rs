//! Small numerical building blocks shared by the models: Gauss–Legendre quadrature rules and a
//! bracketed scalar root finder; the medians of the crate (over statrs).
//!
//! This module owns only generic numerics; it knows nothing about tubes, tendons or cameras and
//! must not depend on any other module of the crate. Least-squares problems are solved with the
//! `levenberg-marquardt` crate by the modules that pose them.
//!
//! Written by hand, and why:
//! - Gauss–Legendre nodes: the maintained `gauss-quad` crate would pull a second `nalgebra`
//!   (0.35) beside the 0.34 that `levenberg-marquardt` needs; the Newton iteration on the
//!   three-term Legendre recurrence (Golub & Welsch's nodes computed as in Press et al.,
//!   *Numerical Recipes*, §4.6 `gauleg`) is a few lines and is tested against tabulated nodes.
//! - Brent's method (Brent 1973, *Algorithms for Minimization without Derivatives*, ch. 4):
//!   `argmin`'s `BrentRoot` needs an executor and allocations per call, too heavy for the inner
//!   loop of a tension sweep.

pub mod quadrature;
pub mod roots;
pub mod stats;

pub use quadrature::GaussLegendre;
pub use roots::{brent_root, RootError};
