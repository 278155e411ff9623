//! `tendon-bench undistort --calib <file> <in> <out>`: remap an image or a folder of images.

use super::args::{print_table, CsvFormatArgs};
use super::ExitStatus;
use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::PathBuf;
use tendon_bench::camera::read_calibration;
use tendon_bench::camera::undistort::output_camera_matrix;
use tendon_bench::camera::undistort_jobs;

/// Undistort an image, or every image of a folder, with a calibration file.
///
/// A single image goes to <OUT> (a file, or an existing folder to put it in); a folder goes to
/// the folder <OUT> (created), same file names, with camera.yml: the undistorted images'
/// calibration (the output camera matrix, no distortion), which is also printed. Nothing is
/// written into the input folder (for a single image: its folder).
#[derive(Debug, Args)]
pub struct UndistortArgs {
    /// Calibration file (OpenCV FileStorage YAML, XML, JSON or .gz, or ROS camera_info YAML;
    /// radial–tangential or fisheye model).
    #[arg(long)]
    pub calib: PathBuf,
    /// Input image or folder.
    pub input: PathBuf,
    /// Output image or folder (or --out).
    #[arg(required_unless_present = "out")]
    pub output: Option<PathBuf>,
    /// Output image or folder, as the second argument.
    #[arg(long, conflicts_with = "output")]
    pub out: Option<PathBuf>,
    /// Output camera matrix from getOptimalNewCameraMatrix with this alpha (0: only valid
    /// pixels, 1: all source pixels; for fisheye calibrations the balance of
    /// fisheye::estimateNewCameraMatrixForUndistortRectify); default: keep the calibrated K.
    #[arg(long, allow_negative_numbers = true)]
    pub alpha: Option<f64>,
    /// Overwrite existing output files.
    #[arg(long)]
    pub force: bool,
    /// The per-image results table on stdout.
    #[command(flatten)]
    pub format: CsvFormatArgs,
}

pub fn run(a: UndistortArgs) -> Result<ExitStatus> {
    let output = a.output.as_deref().or(a.out.as_deref());
    let output = undistort_jobs::check_request(&a.input, output, a.alpha)?;
    let cal = read_calibration(&a.calib)?;
    for w in &cal.warnings {
        eprintln!("warning: {}: {w}", a.calib.display());
    }
    let cam = cal.camera;
    let new_k =
        output_camera_matrix(&cam, a.alpha).context("computing the output camera matrix")?;
    let jobs = undistort_jobs::plan(&a.input, output, &a.calib, a.force)?;
    // The output images' calibration first: a refusal (a camera.yml the tool did not write)
    // comes before any image is written.
    let written = undistort_jobs::write_output_calibration(&jobs, &cam, &new_k)?;
    let results = undistort_jobs::run_jobs(&jobs, &cam, &new_k, &a.calib);
    let failed = results.iter().filter(|r| r.is_err()).count();
    for e in results.iter().filter_map(|r| r.as_ref().err()) {
        eprintln!("warning: {e}");
    }
    let t = undistort_jobs::results_table(&jobs, &results);
    print_table(a.format.format, &t, &[])?;
    let n = jobs.pairs.len();
    eprintln!("undistorted {} of {n} images", n - failed);
    // The output images follow the output camera matrix without distortion: say which, and
    // write it beside a folder's images, so that whoever measures on them need not guess it.
    let out_cam = undistort_jobs::output_camera(&cam, &new_k);
    eprintln!(
        "output images' camera: fx {:.3} fy {:.3} cx {:.3} cy {:.3} px, no distortion{}",
        out_cam.fx_px,
        out_cam.fy_px,
        out_cam.cx_px,
        out_cam.cy_px,
        written
            .map(|p| format!(" (written to {})", p.display()))
            .unwrap_or_default()
    );
    if failed == n {
        bail!("no image was undistorted");
    }
    Ok(ExitStatus::partial_if(failed > 0))
}
