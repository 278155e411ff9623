//! Undistorting an image or a folder of images with a calibration: which file goes where
//! ([`plan`]), refusing outputs that exist, each job run independently ([`run_jobs`]: one bad
//! image never stops the folder), and the `input,output,status` table of the run.
//!
//! A single image goes to the output path (a file, or an existing folder to put it in); a
//! folder goes to the output folder, same file names, written through [`OutDir`] (never into
//! the input folder or onto the calibration file). Image sizes are pixels; the image must have
//! the calibration's size.

use super::images::{has_image_extension, list_photos, load_picture};
use super::undistort::undistort_picture;
use super::{CameraModel, Picture};
use crate::cv;
use crate::output::guard::check_file_output;
use crate::output::{write_atomic, Cell, GuardError, OutDir, Policy, Table};
use nalgebra::Matrix3;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Why the jobs cannot be planned.
#[derive(Debug, Error)]
pub enum JobsError {
    /// The input is a folder, the output an existing file.
    #[error("{0} exists and is not a folder (the input is a folder)")]
    OutputNotFolder(String),
    /// The input folder cannot be listed.
    #[error("{path}: cannot list")]
    List {
        /// The folder.
        path: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The input folder holds no image.
    #[error("{0}: no image files (.jpg, .png, …) in the folder")]
    NoImages(String),
    /// The single output is refused by the output guard.
    #[error("{0} (the output may not be the input image, its folder or the calibration)")]
    Refused(GuardError),
    /// The output folder is refused by the output guard.
    #[error(transparent)]
    Guard(#[from] GuardError),
    /// The input does not exist.
    #[error("{0}: no such file or folder")]
    NoInput(String),
    /// An output has no image extension.
    #[error("{0}: output needs an image extension (.png, .jpg, .bmp, .tif, …)")]
    Extension(String),
    /// An output exists and overwriting was not asked for.
    #[error("{0} already exists (pass --force to overwrite)")]
    Exists(String),
}

/// The planned jobs: (input, output) pairs, and the output folder when the input is a folder.
pub struct Jobs {
    /// (input image, output image) pairs.
    pub pairs: Vec<(PathBuf, PathBuf)>,
    /// The output folder, opened through the output guard (folder input only).
    pub folder: Option<OutDir>,
}

/// Checks a request of `undistort` before anything is read: `alpha` within [0, 1], an
/// output given, neither the input nor the output `-` (stdin/stdout). Returns the output.
pub fn check_request<'a>(
    input: &Path,
    output: Option<&'a Path>,
    alpha: Option<f64>,
) -> Result<&'a Path, crate::input::values::ValueError> {
    use crate::input::values::ValueError;
    if let Some(al) = alpha.filter(|al| !(0.0..=1.0).contains(al)) {
        return Err(ValueError(format!(
            "invalid parameter alpha = {al}: must lie in [0, 1]"
        )));
    }
    let Some(output) = output else {
        return Err(ValueError("give the output image or folder".into()));
    };
    if crate::output::print::is_stdio(output) || crate::output::print::is_stdio(input) {
        return Err(ValueError(
            "undistort reads and writes image files: '-' (stdin/stdout) is not taken".into(),
        ));
    }
    Ok(output)
}

/// `.ext` of an output image (lower case).
fn extension(p: &Path) -> Result<String, JobsError> {
    match p.extension().filter(|_| has_image_extension(p)) {
        Some(e) => Ok(format!(".{}", e.to_string_lossy().to_lowercase())),
        None => Err(JobsError::Extension(p.display().to_string())),
    }
}

/// Plans the jobs of `input` (an image or a folder of images) into `output`; `calib` is an
/// input too (never overwritten). Existing outputs are refused unless `force`.
pub fn plan(input: &Path, output: &Path, calib: &Path, force: bool) -> Result<Jobs, JobsError> {
    let mut folder = None;
    let pairs: Vec<(PathBuf, PathBuf)> = if input.is_dir() {
        if output.exists() && !output.is_dir() {
            return Err(JobsError::OutputNotFolder(output.display().to_string()));
        }
        let (files, _) = list_photos(input).map_err(|source| JobsError::List {
            path: input.display().to_string(),
            source,
        })?;
        if files.is_empty() {
            return Err(JobsError::NoImages(input.display().to_string()));
        }
        folder = Some(OutDir::open(
            output,
            &[input, calib],
            "undistort",
            Policy::Add,
            force,
        )?);
        files
            .into_iter()
            .filter_map(|f| {
                let o = output.join(f.file_name()?);
                Some((f, o))
            })
            .collect()
    } else if input.is_file() {
        let out = match input.file_name() {
            Some(name) if output.is_dir() => output.join(name),
            _ => output.to_path_buf(),
        };
        // The image's folder is an input too (a folder of frames): nothing is written there.
        let folder = match input.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        check_file_output(&out, &[input, calib, folder]).map_err(JobsError::Refused)?;
        vec![(input.to_path_buf(), out)]
    } else {
        return Err(JobsError::NoInput(input.display().to_string()));
    };
    for (_, o) in &pairs {
        extension(o)?;
        if o.exists() && !force {
            return Err(JobsError::Exists(o.display().to_string()));
        }
    }
    Ok(Jobs { pairs, folder })
}

use super::outputs::chain;

/// Undistorts one image into `output` (through `folder` when given).
fn run_one(
    input: &Path,
    output: &Path,
    cam: &CameraModel,
    new_k: &Matrix3<f64>,
    calib: &Path,
    folder: Option<&OutDir>,
) -> Result<(), Box<dyn std::error::Error>> {
    let pic = load_picture(input)?;
    let (w, h) = pic.dimensions();
    if (w, h) != (cam.width_px, cam.height_px) {
        return Err(format!(
            "{}: image is {w}×{h} px, the calibration {} is for {}×{} px",
            input.display(),
            calib.display(),
            cam.width_px,
            cam.height_px
        )
        .into());
    }
    let ext = extension(output)?;
    let bytes = match undistort_picture(&pic, cam, new_k)? {
        Picture::Gray(g) => cv::encode_gray(&ext, &g)?,
        Picture::Rgb(c) => cv::encode_rgb(&ext, &c)?,
    };
    match (folder, output.file_name()) {
        (Some(dir), Some(name)) => dir.write(&name.to_string_lossy(), &bytes)?,
        _ => write_atomic(output, &bytes)?,
    }
    Ok(())
}

/// Runs every job in parallel with camera `cam` and output camera matrix `new_k`; one result
/// per job, in order (`Err`: the reason, with its causes).
pub fn run_jobs(
    jobs: &Jobs,
    cam: &CameraModel,
    new_k: &Matrix3<f64>,
    calib: &Path,
) -> Vec<Result<(), String>> {
    jobs.pairs
        .par_iter()
        .map(|(i, o)| {
            run_one(i, o, cam, new_k, calib, jobs.folder.as_ref()).map_err(|e| chain(e.as_ref()))
        })
        .collect()
}

/// The camera of the undistorted images: the output camera matrix `new_k` (the calibrated K,
/// or getOptimalNewCameraMatrix's with `--alpha`), no distortion, the same image size.
pub fn output_camera(cam: &CameraModel, new_k: &Matrix3<f64>) -> CameraModel {
    CameraModel {
        fx_px: new_k[(0, 0)],
        fy_px: new_k[(1, 1)],
        cx_px: new_k[(0, 2)],
        cy_px: new_k[(1, 2)],
        skew_px: new_k[(0, 1)],
        distortion: super::Distortion::default(),
        ..*cam
    }
}

/// File name of the undistorted images' calibration in a folder run's output folder.
pub const OUTPUT_CALIBRATION: &str = "camera.yml";

/// Writes the undistorted images' calibration ([`output_camera`]) into a folder run's output
/// folder as [`OUTPUT_CALIBRATION`]; nothing for a single image. Returns the path written.
pub fn write_output_calibration(
    jobs: &Jobs,
    cam: &CameraModel,
    new_k: &Matrix3<f64>,
) -> Result<Option<PathBuf>, crate::output::OutputError> {
    let Some(dir) = &jobs.folder else {
        return Ok(None);
    };
    let file = super::calibfile::CalibrationFile::from_camera(output_camera(cam, new_k));
    let yaml = super::calibfile::to_opencv_yaml(&file);
    dir.write(OUTPUT_CALIBRATION, yaml.as_bytes())?;
    Ok(Some(dir.dir().join(OUTPUT_CALIBRATION)))
}

/// The `input,output,status` table of a run (`ok` or `failed: why`).
pub fn results_table(jobs: &Jobs, results: &[Result<(), String>]) -> Table {
    let mut t = Table::new("undistort", &["input", "output", "status"]);
    for ((i, o), r) in jobs.pairs.iter().zip(results) {
        let status = match r {
            Ok(()) => "ok".to_string(),
            Err(e) => format!("failed: {e}"),
        };
        t.push(vec![
            Cell::text(i.display().to_string()),
            Cell::text(o.display().to_string()),
            Cell::text(status),
        ]);
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outputs_need_an_image_extension() {
        assert_eq!(extension(Path::new("a/b.PNG")).unwrap(), ".png");
        let e = extension(Path::new("a/b.txt")).unwrap_err().to_string();
        assert!(e.contains("b.txt: output needs an image extension"), "{e}");
    }

    #[test]
    fn a_missing_input_is_named() {
        let d = tempfile::tempdir().unwrap();
        let e = match plan(&d.path().join("nope"), d.path(), Path::new("c.yml"), false) {
            Err(e) => e.to_string(),
            Ok(j) => panic!("planned {} jobs for a missing input", j.pairs.len()),
        };
        assert!(e.ends_with("nope: no such file or folder"), "{e}");
    }
}
