//! tendon-bench: characterise tendon-driven continuum robot modules on a test bench.
//!
//! The library does all the work; the `tendon-bench` binary is a thin command-line layer over it.
//! Each capability lives in its own module folder:
//!
//! - [`camera`]: camera calibration, calibration files and their output set, undistortion.
//! - [`lens`]: the pinhole + distortion camera model (plain types, below the OpenCV adapter).
//! - [`capture`]: `init` and `capture`: from the bench (camera, video, image sequence) to a dataset.
//! - [`cv`]: the one OpenCV adapter (all `opencv` calls; plain Rust types out).
//! - [`design`]: geometric design optimisation of a module (Eqs 2.1–2.6) over the quasi-static model.
//! - [`kinematics`]: robot/bladder descriptions, FK, Jacobian, IK on the bladder wall, pose error (Ch. 3.1–3.2).
//! - [`input`]: reading the user's text files (size limits, UTF-8, errors naming file and line)
//!   and the one folder walker.
//! - [`dataset`]: bench dataset format (manifest.csv, rig.toml) and `dataset check`.
//! - [`fit`]: circle and arc fits (Kåsa Eqs 4.1–4.4, Taubin, Hyper, geometric LM) for bend angles.
//! - [`measure`]: bend angles from a dataset's frames (segmentation, centre line, pattern mapping, fits).
//! - [`mechanics`]: the tube moment, quasi-static and virtual-work models (dissertation Ch. 3).
//! - [`numeric`]: quadrature, root finding and medians shared by the crate.
//! - [`report`]: self-contained HTML and Markdown reports.
//! - [`reproduce`]: recomputes the dissertation's published figures and compares.
//! - [`printing`]: the print-process model of the vertebrae (Eqs 2.7–2.11): predict, check, refit.
//! - [`output`]: tables (terminal, CSV, Markdown), atomic file writing, guarded output folders.
//! - [`modulus`]: equivalent shear modulus identification, Eq 4.5 surface (Section 4.2).
//! - [`validation`]: models vs measurements, parameter identification, model comparison (4.3–4.4).
//! - [`plot`]: charts to SVG and PNG (bundled font).
//! - [`session`]: `tendon-bench run`: a session's stages end to end, run records, the report.
//! - [`synth`]: synthetic images with ground truth (plane/pattern scenes through a camera model).

#![warn(missing_docs)]

pub mod camera;
pub mod capture;
pub mod cv;
pub mod dataset;
pub mod design;
pub mod fit;
pub mod input;
pub mod kinematics;
pub mod lens;
pub mod measure;
pub mod mechanics;
pub mod modulus;
pub mod numeric;
pub mod output;
pub mod plot;
pub mod printing;
pub mod report;
pub mod reproduce;
pub mod session;
pub mod synth;
pub mod validation;
