//! Circle and arc fits for the bend-angle measurement (dissertation Section 4.1.1).
//!
//! This module owns the fits of a circle to the 2-D centre-line points of one marker, and the
//! arc quantities derived from them: bend angle θ = L / R (Section 4.1.1's L_cur / R_cur; see
//! [`ArcSettings::joint_length_mm`]), the sector angle
//! between the radii to the arc's ends, the radius, the fit RMS, the measured arc length and a
//! status. It works on plain points in millimetres; it never reads images, files or the
//! command line, and it knows nothing about colours or cameras.
//!
//! # Methods
//! - [`Method::Kasa`]: the dissertation's least-squares fit, Eqs 4.1–4.4 (Kåsa 1976): solve
//!   `[2x 2y 1]·[h k e]ᵀ = x² + y²` in the least-squares sense and take R² = e + h² + k².
//!   Kept so the source method can be reproduced. It is biased toward small radii on short arcs
//!   (θ over-estimated), see `/README.md`, "Circle fits on short arcs".
//! - [`Method::Taubin`]: Taubin (1991) algebraic fit, in Chernov's SVD form.
//! - [`Method::Hyper`]: the "hyperaccurate" algebraic fit of Al-Sharadqah & Chernov (2009),
//!   which removes the essential second-order bias; Chernov's HyperSVD form.
//! - [`Method::Geometric`] (default): orthogonal-distance least squares, Σ(|pᵢ − c| − R)²,
//!   minimised by Levenberg–Marquardt (`levenberg-marquardt` crate) from the Hyper fit.
//!
//! All four are written here by hand because no maintained Rust crate provides them; the
//! linear algebra is nalgebra's.
//!
//! # Conventions
//! - Points in mm in any right-handed planar frame; angles are radians inside the code and
//!   carry `_deg` in names when they are degrees.
//! - Curvature κ = 1/R ≥ 0 is what the fits return; a straight joint has κ = 0 (R = ∞), and
//!   every derived angle is computed from κ, so straight joints give 0°, never NaN or ∞.

mod arc;
mod chain;
mod circle;
mod geometric;

pub use arc::{
    assess_arc, edge_bias_sigma_deg, measure_arc, model_error_deg, ArcMeasurement, ArcSettings,
    ArcStatus, UNCERTAIN_PREFIX,
};
pub use chain::{fit_chain, ChainFit, ChainMarker, ChainSettings, MarkerTrace};
pub use circle::{fit_circle, hyper, kasa, taubin, ArcCoordinates, Circle};
pub use geometric::{geometric, GeometricReport};

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Circle-fit method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Kåsa algebraic fit, Eqs 4.1–4.4 (the dissertation's method).
    Kasa,
    /// Taubin algebraic fit (1991).
    Taubin,
    /// Hyper algebraic fit (Al-Sharadqah & Chernov 2009).
    Hyper,
    /// Geometric least squares by Levenberg–Marquardt, started from Hyper.
    #[default]
    Geometric,
}

impl Method {
    /// The name used in CLI options and output files.
    pub fn name(self) -> &'static str {
        match self {
            Method::Kasa => "kasa",
            Method::Taubin => "taubin",
            Method::Hyper => "hyper",
            Method::Geometric => "geometric",
        }
    }
}

/// A fit could not be computed at all.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FitError {
    /// Fewer points than the method needs.
    #[error("circle fit needs at least {needed} points, got {got}")]
    TooFewPoints {
        /// The minimum number of points for the method.
        needed: usize,
        /// The number of points given.
        got: usize,
    },
    /// A point has a NaN or infinite coordinate.
    #[error("circle fit input has a non-finite point at index {index}")]
    NonFinite {
        /// The index (0-based) of the bad point.
        index: usize,
    },
    /// The points determine no circle or line (e.g. all coincide), or a solve failed on them.
    #[error("circle fit: the points are degenerate ({detail})")]
    Degenerate {
        /// Which step failed, or why (e.g. `all points coincide`).
        detail: &'static str,
    },
}

#[cfg(test)]
mod tests;
