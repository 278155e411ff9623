//! Model-versus-experiment validation (dissertation Sections 4.3–4.4) and identification of the
//! parameters the dissertation could only assume.
//!
//! - [`single`]: the quasi-static model with a modulus surface μ(L, θ) against single-module
//!   points — tension errors per joint length (Section 4.3 reports 0.10, 0.13, 0.28 N max).
//! - [`multi`]: the virtual-work model against the multi-joint tables (4.3–4.5) — per-joint angle
//!   errors and base-to-tip ratios for the printed coupled form and the uncoupled variant, with and
//!   without friction.
//! - [`identify`]: Levenberg–Marquardt identification of tube moduli (shared, per length, per
//!   table, per joint), the tendon tension loss and the joint friction, with Jacobian and
//!   bootstrap confidence intervals and a model-comparison table (RMS, AIC, BIC).
//!
//! This module compares and fits; the equations are [`crate::mechanics`]'s. Angles in results are
//! degrees; tensions N; μ in N/mm².

pub mod identify;
pub mod multi;
pub mod report;
pub mod single;
