//! Bend-angle measurement over a dataset's frames (dissertation Section 4.1.1, Fig 4.2).
//!
//! This module owns the pipeline from an encoded frame to per-joint bend angles: decoding,
//! the pattern check and colour balance ([`segment`]), per-colour segmentation and the marker's
//! centre line, pixels → millimetres on the marker plane through the camera calibration and the
//! background pattern's pose ([`board`]), the arc fit per joint and then of adjacent joints as
//! one chain joined by their vertebrae ([`crate::fit::fit_chain`], in `frame`), a second
//! reading of each joint from the outlines of the two vertebrae it joins (`vertebrae`),
//! combined with the marker's when the two agree, and the
//! outputs of a folder run (`angles.csv`, `summary.csv`, `run.json`, overlays). OpenCV is
//! reached only through [`crate::cv`]; the dataset format belongs to [`crate::dataset`]; it
//! never writes into the dataset folder.
//!
//! # Conventions
//! - Pixels: OpenCV's (centre of the top-left pixel is (0, 0)); mm on the pattern's plane in the
//!   board frame of the grown corner grid (origin at a seed corner, x along its columns).
//! - The marker plane lies `marker_height_mm` above the pattern plane, toward the camera.
//! - Joints are numbered 1 = base … n = tip as in rig.toml; angles in outputs are degrees.

pub mod angles;
pub mod board;
mod decode_check;
mod frame;
mod line_screen;
mod messages;
mod run;
pub mod segment;
pub mod summary;
mod vertebrae;

pub use board::{BoardMap, BoardReport};
pub use decode_check::{decode_check, header_check};
pub use frame::{
    decode_frame, measure_frame, measure_frame_timed, JointResult, MeasureSettings, Setup,
    StageTimes,
};
pub use messages::default_out;
pub use run::{decode_only, run, run_keeping_overlays, PatternReference, RunOutcome};
pub use summary::summary_table;

use thiserror::Error;

/// Why a frame (or a whole run) could not be measured.
#[derive(Debug, Error)]
pub enum MeasureError {
    /// A frame file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file that could not be read.
        path: std::path::PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The image decoder refused the frame; holds its message.
    #[error("corrupt or unreadable image: {0}")]
    Decode(String),
    /// A JPEG frame ends without its end-of-image marker (cut-off copy or transfer).
    #[error("truncated JPEG: no end-of-image marker ({bytes} bytes)")]
    Truncated {
        /// The file's size in bytes.
        bytes: usize,
    },
    /// The frame's size differs from the one the camera was calibrated at.
    #[error("frame is {width}×{height} px but the calibration is for {cal_width}×{cal_height} px")]
    Size {
        /// The frame's width (px).
        width: u32,
        /// The frame's height (px).
        height: u32,
        /// The calibration's image width (px).
        cal_width: u32,
        /// The calibration's image height (px).
        cal_height: u32,
    },
    /// The background pattern could not be found or fitted; holds why.
    #[error("pattern not found: {0}")]
    Pattern(String),
    /// The pattern's light/dark contrast in the frame is too low against its contrast where it
    /// was found (view blocked, camera moved, lighting changed).
    #[error("pattern not visible: light/dark contrast {found:.0} grey levels, expected ≥ {needed:.0} (view blocked or camera moved?)")]
    PatternHidden {
        /// The contrast in this frame (grey levels; 0 when it could not be sampled).
        found: f64,
        /// The contrast needed (grey levels): a fraction of the contrast where the pattern was found.
        needed: f64,
    },
    /// The pattern's pose fit leaves reprojection residuals too large for the calibration to
    /// describe this camera; nothing is measured through it.
    #[error(
        "pattern fit residual {rms_px:.2} px rms is above the limit of {limit_px:.2} px (a correct \
         calibration leaves ≈ 0.1 px): the calibration file {} probably does not describe this \
         camera and lens (a wrong distortion coefficient or focal length?); nothing is measured \
         through it",
        calibration.display()
    )]
    PatternResidual {
        /// The RMS reprojection residual of the pattern fit (px).
        rms_px: f64,
        /// The largest RMS residual accepted (px).
        limit_px: f64,
        /// The calibration file the rig names.
        calibration: std::path::PathBuf,
    },
    /// The output folder asked for lies inside the dataset folder, which is never written to.
    #[error(
        "output folder {out} is inside the dataset folder {dataset}: nothing may be written there"
    )]
    OutputInsideDataset {
        /// The output folder asked for.
        out: std::path::PathBuf,
        /// The dataset folder.
        dataset: std::path::PathBuf,
    },
    /// Writing an output file failed.
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
    /// The output folder or path was refused (it overlaps an input, is not a folder…).
    #[error(transparent)]
    Guard(#[from] crate::output::GuardError),
    /// An OpenCV call failed.
    #[error("{0}")]
    Cv(#[from] crate::cv::CvError),
    /// The frame holds no colour (a greyscale image): markers are found by their colour.
    #[error(
        "the frame has no colour (no pixel differs from grey by more than {max_chroma} levels: a greyscale image?); the markers are found by their colour — use the camera's colour photos"
    )]
    NoColour {
        /// The largest channel spread (max − min, levels) of any sampled pixel.
        max_chroma: u8,
    },
}
