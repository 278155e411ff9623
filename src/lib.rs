//! tendon-bench: characterise tendon-driven continuum robot modules on a test bench.
//!
//! The library does all the work; the `tendon-bench` binary is a thin command-line layer over it.
//! Each capability lives in its own module folder:
//!
//! - [`camera`]: the pinhole + distortion camera model.
//! - [`cv`]: the one OpenCV adapter (all `opencv` calls; plain Rust types out).
//! - [`dataset`]: bench dataset format (manifest.csv, rig.toml) and `dataset check`.
//! - [`fit`]: circle and arc fits (Kåsa Eqs 4.1–4.4, Taubin, Hyper, geometric LM) for bend angles.
//! - [`measure`]: bend angles from a dataset's frames (segmentation, centre line, pattern mapping, fits).
//! - [`mechanics`]: the tube moment, quasi-static and virtual-work models (dissertation Ch. 3).
//! - [`numeric`]: quadrature and root finding shared by the models.
//! - [`reproduce`]: recomputes the dissertation's published figures and compares.
//! - [`output`]: tables (terminal, CSV, Markdown) and atomic file writing.
//! - [`synth`]: synthetic images with ground truth (plane/pattern scenes through a camera model).

pub mod camera;
pub mod cv;
pub mod dataset;
pub mod fit;
pub mod measure;
pub mod mechanics;
pub mod numeric;
pub mod output;
pub mod reproduce;
pub mod synth;
