//! tendon-bench: characterise tendon-driven continuum robot modules on a test bench.
//!
//! The library does all the work; the `tendon-bench` binary is a thin command-line layer over it.
//! Each capability lives in its own module folder:
//!
//! - [`camera`]: the pinhole + distortion camera model.
//! - [`cv`]: the one OpenCV adapter (all `opencv` calls; plain Rust types out).
//! - [`mechanics`]: the tube moment, quasi-static and virtual-work models (dissertation Ch. 3).
//! - [`numeric`]: quadrature and root finding shared by the models.
//! - [`reproduce`]: recomputes the dissertation's published figures and compares.
//! - [`printing`]: the print-process model of the vertebrae (Eqs 2.7–2.11): predict, check, refit.
//! - [`output`]: tables (terminal, CSV, Markdown) and atomic file writing.

pub mod camera;
pub mod cv;
pub mod mechanics;
pub mod numeric;
pub mod output;
pub mod printing;
pub mod reproduce;
pub mod modulus;
pub mod plot;
pub mod validation;
