//! Print-process model of the vertebrae (dissertation §2.7): how printer, resin colour, print
//! orientation, layer height and tendon-channel diameter change the printed vertebra's diameter
//! and the quality of its channels A and B, prongs and pins.
//!
//! This module owns the published general linear model (Eqs 2.7–2.11, bundled as data in
//! `datasets/print-model/` with their equation numbers, and Table 2.9), prediction and ranking of
//! level combinations, the consistency checks of the published coefficients, refitting the model
//! from a lab's measurements (sum-to-zero effect coding, QR least squares, ANOVA with sequential
//! and adjusted sums of squares), synthetic measurement sets, and the hand-over of a predicted
//! dimensional deviation to a pose-error computation; [`report`] builds the tables the command
//! line prints. It must not compute kinematics (that is the
//! kinematics module's, reached through [`pose::PoseErrorModel`]), read the command line or
//! write files.
//!
//! # Conventions
//! - Responses: `diameter_mm` (Eq 2.7, mm), `channel_a_score` (2.8), `channel_b_score` (2.9),
//!   `prongs_score` (2.10), `pins_score` (2.11); scores are 1 = poor, 2 = good, 3 = excellent.
//! - Factors and levels ([`factors`]): `printer` anycubic | formlabs | peopoly, `resin` clear | grey,
//!   `orientation_deg` 45 | 90 (degrees), `layer_height_mm` 0.025 | 0.050, `channel_dia_mm`
//!   0.6 | 0.7 | 0.8. Factor order is Eqs 2.7–2.11's; it fixes the sequential sums of squares.
//! - Effect coding: each effect is a level mean minus the grand mean, so a factor's effects sum
//!   to zero, and the constant is the grand mean.
//! - The published coefficients are kept exactly as printed; where the source is inconsistent
//!   ([`check`]) predictions say what was done instead of using them silently
//!   ([`model::InconsistencyPolicy`]).

pub mod check;
pub mod data;
pub mod error;
pub mod factors;
pub mod glm;
pub mod model;
pub mod pose;
pub mod report;
pub mod simulate;

pub use check::{table_2_9, CheckReport};
pub use data::{parse_measurements, read_measurements, PrintMeasurements, ReadOptions};
pub use error::PrintingError;
pub use factors::{standard_factors, FactorSpec, ResponseKind};
pub use glm::{fit_all, fit_response, ResponseFit};
pub use model::{
    resolve, CoefficientSet, InconsistencyPolicy, Override, PrintSettings, ResolvedModel,
};
pub use pose::{
    implied_pose_errors, isotropic_deviations, LinkDeviations, NominalLinks, PoseErrorModel,
};
pub use simulate::{simulate, SimulationOptions};
