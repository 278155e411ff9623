//! `tendon-bench undistort --calib <file> <in> <out>`: remap an image or a folder of images.

use super::ExitStatus;
use anyhow::{bail, Context, Result};
use clap::Args;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use tendon_bench::camera::images::{has_image_extension, list_images, load_picture};
use tendon_bench::camera::undistort::{output_camera_matrix, undistort_picture};
use tendon_bench::camera::{read_calibration, Picture};
use tendon_bench::cv;
use tendon_bench::output::guard::check_file_output;
use tendon_bench::output::{write_atomic, Cell, Format, OutDir, Policy, Table};

/// Undistort an image, or every image of a folder, with a calibration file.
///
/// A single image goes to <OUT> (a file, or an existing folder to put it in); a folder goes to
/// the folder <OUT> (created), same file names. Nothing is written into the input folder.
#[derive(Debug, Args)]
pub struct UndistortArgs {
    /// Calibration file (OpenCV FileStorage YAML, XML, JSON or .gz, or ROS camera_info YAML;
    /// radial–tangential or fisheye model).
    #[arg(long)]
    pub calib: PathBuf,
    /// Input image or folder.
    pub input: PathBuf,
    /// Output image or folder.
    pub output: PathBuf,
    /// Output camera matrix from getOptimalNewCameraMatrix with this alpha (0: only valid
    /// pixels, 1: all source pixels; for fisheye calibrations the balance of
    /// fisheye::estimateNewCameraMatrixForUndistortRectify); default: keep the calibrated K.
    #[arg(long, allow_negative_numbers = true)]
    pub alpha: Option<f64>,
    /// Overwrite existing output files.
    #[arg(long)]
    pub force: bool,
}

fn extension(p: &Path) -> Result<String> {
    if !has_image_extension(p) {
        bail!(
            "{}: output needs an image extension (.png, .jpg, .bmp, .tif, …)",
            p.display()
        );
    }
    Ok(format!(
        ".{}",
        p.extension()
            .expect("checked")
            .to_string_lossy()
            .to_lowercase()
    ))
}

pub fn run(a: UndistortArgs) -> Result<ExitStatus> {
    if let Some(al) = a.alpha {
        if !(0.0..=1.0).contains(&al) {
            bail!("invalid parameter alpha = {al}: must lie in [0, 1]");
        }
    }
    let cal = read_calibration(&a.calib)?;
    for w in &cal.warnings {
        eprintln!("warning: {}: {w}", a.calib.display());
    }
    let cam = cal.camera;
    let new_k =
        output_camera_matrix(&cam, a.alpha).context("computing the output camera matrix")?;
    // A folder is written through the output guard; a single file is checked against the input.
    let mut folder: Option<OutDir> = None;
    let jobs: Vec<(PathBuf, PathBuf)> = if a.input.is_dir() {
        if a.output.exists() && !a.output.is_dir() {
            bail!(
                "{} exists and is not a folder (the input is a folder)",
                a.output.display()
            );
        }
        let (files, _) =
            list_images(&a.input).with_context(|| format!("{}: cannot list", a.input.display()))?;
        if files.is_empty() {
            bail!(
                "{}: no image files (.jpg, .png, …) in the folder",
                a.input.display()
            );
        }
        let dir = OutDir::open(
            &a.output,
            &[&a.input, &a.calib],
            "undistort",
            Policy::Add,
            a.force,
        )?;
        let jobs = files
            .into_iter()
            .map(|f| {
                let o = a
                    .output
                    .join(f.file_name().expect("listed files have names"));
                (f, o)
            })
            .collect();
        folder = Some(dir);
        jobs
    } else if a.input.is_file() {
        let out = if a.output.is_dir() {
            a.output
                .join(a.input.file_name().expect("a file has a name"))
        } else {
            a.output.clone()
        };
        check_file_output(&out, &[&a.input, &a.calib]).map_err(|e| {
            anyhow::anyhow!("{e} (the output may not be the input file or the calibration)")
        })?;
        vec![(a.input.clone(), out)]
    } else {
        bail!("{}: no such file or folder", a.input.display());
    };
    for (_, o) in &jobs {
        extension(o)?;
        if o.exists() && !a.force {
            bail!("{} already exists (pass --force to overwrite)", o.display());
        }
    }
    let results: Vec<Result<(), String>> = jobs
        .par_iter()
        .map(|(i, o)| {
            (|| -> Result<()> {
                let pic = load_picture(i)?;
                let (w, h) = pic.dimensions();
                if (w, h) != (cam.width_px, cam.height_px) {
                    bail!(
                        "{}: image is {w}×{h} px, the calibration {} is for {}×{} px",
                        i.display(),
                        a.calib.display(),
                        cam.width_px,
                        cam.height_px
                    );
                }
                let ext = extension(o)?;
                let bytes = match undistort_picture(&pic, &cam, &new_k)? {
                    Picture::Gray(g) => cv::encode_gray(&ext, &g)?,
                    Picture::Rgb(c) => cv::encode_rgb(&ext, &c)?,
                };
                match &folder {
                    Some(dir) => {
                        let name = o.file_name().expect("listed files have names");
                        dir.write(&name.to_string_lossy(), &bytes)?
                    }
                    None => write_atomic(o, &bytes)?,
                }
                Ok(())
            })()
            .map_err(|e| format!("{e:#}"))
        })
        .collect();
    let mut t = Table::new("undistort", &["input", "output", "status"]);
    let mut failed = 0;
    for ((i, o), r) in jobs.iter().zip(&results) {
        let status = match r {
            Ok(()) => "ok".to_string(),
            Err(e) => {
                failed += 1;
                eprintln!("warning: {e}");
                format!("failed: {e}")
            }
        };
        t.push(vec![
            Cell::text(i.display().to_string()),
            Cell::text(o.display().to_string()),
            Cell::text(status),
        ]);
    }
    print!("{}", t.render(Format::Csv));
    eprintln!(
        "undistorted {} of {} images",
        jobs.len() - failed,
        jobs.len()
    );
    if failed == jobs.len() {
        bail!("no image was undistorted");
    }
    Ok(if failed > 0 {
        ExitStatus::Partial
    } else {
        ExitStatus::Success
    })
}
