//! Bend-angle measurement over a dataset's frames (dissertation Section 4.1.1, Fig 4.2).
//!
//! This module owns the pipeline from an encoded frame to per-joint bend angles: decoding,
//! the pattern check and colour balance ([`segment`]), per-colour segmentation and the marker's
//! centre line, pixels → millimetres on the marker plane through the camera calibration and the
//! background pattern's pose ([`board`]), the arc fit per joint and then of adjacent joints as
//! one chain joined by their vertebrae ([`crate::fit::fit_chain`], in `frame`), and the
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
mod messages;
mod run;
pub mod segment;
pub mod summary;

pub use board::{BoardMap, BoardReport};
pub use decode_check::decode_check;
pub use frame::{
    decode_frame, measure_frame, measure_frame_timed, JointResult, Settings, Setup, StageTimes,
};
pub use messages::default_out;
pub use run::{decode_only, run, run_keeping_overlays, PatternReference, RunOutcome};
pub use summary::summary_table;

use thiserror::Error;

/// Why a frame (or a whole run) could not be measured.
#[derive(Debug, Error)]
pub enum MeasureError {
    #[error("cannot read {path}: {source}")]
    Read {
        path: std::path::PathBuf,
        source: std::io::Error,
    },
    #[error("corrupt or unreadable image: {0}")]
    Decode(String),
    #[error("truncated JPEG: no end-of-image marker ({bytes} bytes)")]
    Truncated { bytes: usize },
    #[error("frame is {width}×{height} px but the calibration is for {cal_width}×{cal_height} px")]
    Size {
        width: u32,
        height: u32,
        cal_width: u32,
        cal_height: u32,
    },
    #[error("pattern not found: {0}")]
    Pattern(String),
    #[error("pattern not visible: light/dark contrast {found:.0} grey levels, expected ≥ {needed:.0} (view blocked or camera moved?)")]
    PatternHidden { found: f64, needed: f64 },
    #[error(
        "pattern fit residual {rms_px:.2} px rms is above the limit of {limit_px:.2} px (a correct \
         calibration leaves ≈ 0.1 px): the calibration file {} probably does not describe this \
         camera and lens (a wrong distortion coefficient or focal length?); nothing is measured \
         through it",
        calibration.display()
    )]
    PatternResidual {
        rms_px: f64,
        limit_px: f64,
        calibration: std::path::PathBuf,
    },
    #[error(
        "output folder {out} is inside the dataset folder {dataset}: nothing may be written there"
    )]
    OutputInsideDataset {
        out: std::path::PathBuf,
        dataset: std::path::PathBuf,
    },
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
    #[error(transparent)]
    Guard(#[from] crate::output::GuardError),
    #[error("{0}")]
    Cv(#[from] crate::cv::CvError),
}
