//! The camera: the pinhole + lens-distortion model shared by calibration, measurement and the
//! synthetic renderer.
//!
//! This module owns the camera *model* in plain Rust / nalgebra types. Calibration from photos,
//! reading and writing calibration files, and whole-image undistortion are added beside it; any
//! OpenCV call goes through the crate's OpenCV adapter, never directly from here.
//!
//! # Conventions
//! - Pixel coordinates (u, v): u to the right, v down, (0, 0) at the **centre** of the top-left
//!   pixel (OpenCV's convention). Units `_px`.
//! - Camera frame: x right, y down, z forward along the optical axis (OpenCV's convention);
//!   world → camera poses are `nalgebra::Isometry3` with translations in mm.
//! - Distortion: OpenCV's model — radial k₁, k₂, k₃ (and k₄, k₅, k₆ in the rational form),
//!   tangential p₁, p₂ — in OpenCV's coefficient order (k₁, k₂, p₁, p₂, k₃, k₄, k₅, k₆); or
//!   OpenCV's fisheye model (k₁ … k₄), see [`model`].

pub mod board;
pub mod calibfile;
pub mod calibrate;
pub mod compare;
pub mod filestorage;
pub mod images;
/// The lens model lives below both this module and the OpenCV adapter ([`crate::lens`]).
pub use crate::lens as model;
pub mod outputs;
pub mod plots;
pub mod region;
pub mod report;
pub mod settings;
pub mod subpix;
pub mod uncertainty;
pub mod undistort;
pub mod undistort_jobs;

pub use board::{BoardError, BoardGeometry, BoardSize};
pub use calibfile::{read_calibration, read_camera, CalibFileError, CalibrationFile, FileFormat};
pub use calibrate::{
    calibrate, detect_folder, Calibration, CalibrationError, CalibrationOptions, DetectionSet,
    Target,
};
pub use compare::{projection_difference, projection_difference_split, ProjectionDiff};
pub use images::{ImageLoadError, Picture};
pub use model::{CameraModel, Distortion, LensModel};
