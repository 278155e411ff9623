//! Synthetic images with known ground truth: a small ray-casting renderer for scenes of planar
//! (and other) surfaces seen through a [`CameraModel`](crate::camera::CameraModel), plus photometric effects.
//!
//! This module owns image *synthesis* for tests, benchmarks and acceptance checks: it produces
//! pictures whose geometry is known exactly, so calibration and measurement can be scored
//! against the truth. It must not depend on calibration or measurement code (they depend on
//! it). Everything here is plain Rust, deterministic from a seed, except two calls through the
//! crate's OpenCV adapter: libjpeg's JPEG encoding ([`bench`]) and the Bayer demosaicing of the
//! sensor model ([`sensor`]).
//!
//! # Pipeline
//! 1. **Scene** ([`Scene`]): a background colour and a list of [`Surface`]s in the world frame.
//!    [`PatternPlane`] is a plane carrying a [`PlanePattern`] — a colour as a function of plane
//!    coordinates in mm ([`Checkerboard`], [`Uniform`], or any closure via [`FnPattern`]).
//!    Patterns return `None` outside their extent, so a plane can be a bounded sheet (a board,
//!    a marker) with what is behind it showing around it. Other shapes (cylinders, …) implement
//!    [`Surface`] themselves.
//! 2. **Geometry** ([`render`]): rays are cast through the camera's *inverse* distortion
//!    ([`CameraModel::pixel_to_normalized`](crate::camera::CameraModel::pixel_to_normalized)),
//!    so lens distortion is exact; the nearest opaque hit gives the colour. One ray per pixel
//!    centre, then `supersampling²` sub-pixel rays averaged (box-filter anti-aliasing) on the
//!    pixels with an edge in their neighbourhood (adaptive, see
//!    [`RenderOptions`]). The result is a [`LinearImage`] of `f32` RGB in 0…1.
//! 3. **Photometry** ([`Photometric::develop_rgb`] / [`Photometric::develop_gray`]):
//!    illumination gradient and vignetting, colour cast, Gaussian blur, Gaussian noise,
//!    8-bit quantisation and an optional JPEG round trip at a given quality — or, physically
//!    modelled, [`SensorPipeline::develop`]: natural vignetting, tilted focus, lateral colour,
//!    a Bayer sensor with shot and read noise, demosaicing and a phone's processing.
//! 4. **The bench rig** ([`rig`]): pattern, vertebrae, tube and marker arcs; [`bench`] writes a
//!    complete dataset with `truth.csv` (it is the one part that encodes JPEG through the
//!    crate's OpenCV adapter, for libjpeg's 4:2:0 chroma).
//! 5. **Calibration views** ([`calibration_views`]): checkerboard views at varied, seeded poses
//!    with the true board → camera pose and true corner pixels beside each image.
//!
//! # Conventions
//! - Pixels: (u, v), u right, v down, (0, 0) at the **centre** of the top-left pixel (OpenCV's
//!   convention, as in [`crate::camera`]); sub-sample (i, j) lies at a jittered point of cell `[i/n − ½, (i + 1)/n − ½)` (stratified sampling, see [`RenderOptions`]).
//! - Frames: world → camera poses are `Isometry3` (OpenCV's camera frame: x right, y down,
//!   z forward); a [`PatternPlane`]'s pose maps plane coordinates (x, y, 0) in mm to the world.
//!   Lengths in mm.
//! - Colours: [`Colour`] is RGB, each channel 0…1, proportional to the 8-bit value written
//!   (no gamma is modelled).
//! - Determinism: the geometry has no randomness; noise uses ChaCha8 streams keyed by
//!   (seed, row), so images are identical whatever the number of threads.
//!
//! # Example
//! ```
//! use nalgebra::{Isometry3, Point2};
//! use tendon_bench::camera::{BoardGeometry, CameraModel, Distortion};
//! use tendon_bench::synth::*;
//!
//! let camera = CameraModel {
//!     fx_px: 300.0, fy_px: 300.0, cx_px: 79.5, cy_px: 59.5, skew_px: 0.0,
//!     distortion: Distortion { k1: -0.1, ..Default::default() },
//!     width_px: 160, height_px: 120,
//! };
//! let board = BoardGeometry::new(5, 4, 10.0).unwrap();
//! // A board on the world's z = 0 plane, a red disc 5 mm in front of it, grey behind.
//! let disc = FnPattern(|p: Point2<f64>| (p.coords.norm() < 8.0).then_some(Colour::rgb(0.9, 0.1, 0.1)));
//! let scene = Scene::new(Colour::grey(0.4))
//!     .with(PatternPlane::new(Isometry3::identity(), Checkerboard::new(board)))
//!     .with(PatternPlane::new(Isometry3::translation(20.0, 15.0, -5.0), disc));
//! let world_to_camera = Isometry3::translation(-20.0, -15.0, 250.0);
//! let linear = render(&scene, &camera, &world_to_camera, &RenderOptions { supersampling: 2 }).unwrap();
//! let photo = Photometric { blur_sigma_px: 0.6, noise_sigma_levels: 2.0, jpeg_quality: Some(90), seed: 7, ..Default::default() }
//!     .develop_rgb(&linear)
//!     .unwrap();
//! let centre = photo.get_pixel(80, 60).0; // the disc, seen at the image centre
//! assert!(centre[0] > 150 && centre[1] < 100);
//! ```
//!
//! Written by hand because no maintained crate renders through OpenCV's distortion model with
//! exact inverse mapping; the pieces are small (ray–plane intersection, box filter, separable
//! Gaussian).

pub mod bench;
mod colour;
mod pattern;
mod photometric;
pub mod plan;
mod render;
pub mod rig;
mod scene;
pub mod sensor;
pub mod truth;
mod views;

pub use colour::Colour;
pub use pattern::{Checkerboard, FnPattern, PlanePattern, Uniform};
pub use photometric::{Illumination, Photometric};
pub use render::{
    render, render_over, render_with, Backdrop, CameraRays, LinearImage, RenderOptions,
};
pub use scene::{Hit, PatternPlane, Ray, Scene, Surface};
pub use sensor::{Demosaic, SensorPipeline};
pub use views::{calibration_views, PoseLayout, SyntheticView, ViewSetOptions, DESIGNED_CYCLE};

use thiserror::Error;

/// A synthesis request that cannot be met; each variant names the parameter and value.
#[derive(Debug, Error, PartialEq)]
pub enum SynthError {
    /// A parameter is out of range or not finite.
    #[error("invalid parameter {name} = {value}: {expected}")]
    Parameter {
        /// The parameter's name (e.g. `illumination.gain`).
        name: &'static str,
        /// The value given.
        value: f64,
        /// What a valid value is.
        expected: &'static str,
    },
    /// A calibration view could not be posed with the whole board inside the image.
    #[error("could not place view {view} with the whole board inside the image after {attempts} attempts (board too large for the camera's field of view?)")]
    Placement {
        /// The view's index (0-based).
        view: usize,
        /// Poses tried before giving up.
        attempts: usize,
    },
    /// The JPEG round trip (or the sensor model's demosaicing) failed; holds why.
    #[error("JPEG round trip failed: {0}")]
    Jpeg(String),
}

pub(crate) fn check(
    name: &'static str,
    value: f64,
    ok: bool,
    expected: &'static str,
) -> Result<(), SynthError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(SynthError::Parameter {
            name,
            value,
            expected,
        })
    }
}
