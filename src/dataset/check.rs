//! Opening and validating a dataset folder.

use super::{parse_manifest, parse_rig, FrameEntry, Problem, Rig, Severity};
use crate::camera::CameraModel;
use crate::input::{limits, read_text, InputError};
use std::collections::HashSet;
use std::path::{Path, PathBuf};

/// File extensions taken as frames when scanning a folder (lower case).
pub const IMAGE_EXTENSIONS: [&str; 6] = ["jpg", "jpeg", "png", "bmp", "tif", "tiff"];

/// A dataset that can be measured: its rig, camera and the manifest rows whose files exist.
#[derive(Debug, Clone)]
pub struct Dataset {
    /// The dataset folder.
    pub root: PathBuf,
    /// The rig described by `rig.toml`.
    pub rig: Rig,
    /// The camera read from the calibration file `rig.toml` names.
    pub camera: CameraModel,
    /// Manifest rows that passed validation and whose file exists.
    pub frames: Vec<FrameEntry>,
    /// Manifest rows that passed validation but whose file is not on disk (each also a
    /// [`Problem`]); a measurement reports them as failed frames.
    pub missing: Vec<FrameEntry>,
    /// Every input file read so far (rig.toml, manifest.csv, calibration).
    pub inputs: Vec<PathBuf>,
}

/// Folder (directly under the dataset folder) holding the calibration's source views; its
/// images are not frames.
pub const CALIBRATION_DIR: &str = "calibration";

/// Image files under `dir` (recursively; hidden entries and the top-level [`CALIBRATION_DIR`]
/// skipped), as paths relative to it with `/` separators, sorted.
pub fn list_frames(dir: &Path) -> Vec<String> {
    use crate::input::walk::{files, Descend};
    files(dir, Descend::AllBut(&[CALIBRATION_DIR]))
        .unwrap_or_default()
        .into_iter()
        .filter(|f| {
            Path::new(f)
                .extension()
                .map(|x| IMAGE_EXTENSIONS.contains(&x.to_string_lossy().to_lowercase().as_str()))
                .unwrap_or(false)
        })
        .collect()
}

/// A file that could not be read as text: a fatal problem with the line where known.
fn input_problem(path: &Path, e: InputError) -> Problem {
    let line = match &e {
        InputError::NotUtf8 { line, .. } | InputError::Binary { line, .. } => Some(*line),
        _ => None,
    };
    let message = match &e {
        InputError::Read { message, .. } => format!("cannot read: {message}"),
        other => {
            // The message without its leading "path:line: ".
            let full = other.to_string();
            let prefix = match line {
                Some(l) => format!("{}:{l}: ", path.display()),
                None => format!("{}: ", path.display()),
            };
            full.strip_prefix(&prefix).unwrap_or(&full).to_string()
        }
    };
    Problem::new(Severity::Fatal, path, line, None, message)
}

/// The verdict of `dataset check` on the dataset in `dir`: when it can be measured, the
/// summary line (frames, joints, problems) and whether any problem was found; otherwise the
/// error naming how many fatal and other problems were listed.
pub fn verdict(
    dir: &Path,
    ds: Option<&Dataset>,
    problems: &[Problem],
) -> Result<(String, bool), String> {
    let fatal = problems
        .iter()
        .filter(|p| p.severity == Severity::Fatal)
        .count();
    let item = problems.len() - fatal;
    match ds {
        Some(d) => Ok((
            format!(
                "{}: {} frames, {} joint(s), {} problem(s)",
                dir.display(),
                d.frames.len(),
                d.rig.joints.len(),
                problems.len()
            ),
            item > 0,
        )),
        None => Err(format!(
            "{}: cannot be measured ({fatal} fatal and {item} other problem(s) listed above)",
            dir.display()
        )),
    }
}

/// The camera of the calibration file `rig` names (added to `inputs`), or a fatal problem of
/// `rig_path`'s `camera.calibration` naming the file once.
fn read_rig_camera(
    rig: &Rig,
    rig_path: &Path,
    read_calibration: &impl Fn(&Path) -> Result<CameraModel, String>,
    inputs: &mut Vec<PathBuf>,
    problems: &mut Vec<Problem>,
) -> Option<CameraModel> {
    match read_calibration(&rig.calibration) {
        Ok(c) => {
            inputs.push(rig.calibration.clone());
            Some(c)
        }
        Err(e) => {
            // The reader's message names the file already (most do); else name it here.
            let message = if e.contains(&rig.calibration.display().to_string()) {
                e
            } else {
                format!("{}: {e}", rig.calibration.display())
            };
            problems.push(Problem::new(
                Severity::Fatal,
                rig_path,
                None,
                Some("camera.calibration"),
                message,
            ));
            None
        }
    }
}

/// Opens and validates the dataset in `dir`, with `read_calibration` turning the rig's
/// calibration file into a camera. Returns the dataset when it can be measured (possibly with
/// item problems), and every problem found.
pub fn check(
    dir: &Path,
    read_calibration: impl Fn(&Path) -> Result<CameraModel, String>,
) -> (Option<Dataset>, Vec<Problem>) {
    let mut problems = Vec::new();
    let mut inputs = Vec::new();
    if !dir.is_dir() {
        problems.push(Problem::new(
            Severity::Fatal,
            dir,
            None,
            None,
            "not a folder",
        ));
        return (None, problems);
    }
    let rig_path = dir.join("rig.toml");
    let rig = match read_text(&rig_path, "rig.toml", limits::RIG_TOML) {
        Ok(text) => {
            inputs.push(rig_path.clone());
            let (rig, p) = parse_rig(&rig_path, &text);
            problems.extend(p);
            rig
        }
        Err(e) => {
            problems.push(input_problem(&rig_path, e));
            None
        }
    };
    let camera = rig
        .as_ref()
        .and_then(|r| read_rig_camera(r, &rig_path, &read_calibration, &mut inputs, &mut problems));
    let man_path = dir.join("manifest.csv");
    let mut entries = Vec::new();
    match read_text(&man_path, "manifest.csv", limits::MANIFEST_CSV) {
        Ok(text) => {
            inputs.push(man_path.clone());
            let (m, p) = parse_manifest(&man_path, &text);
            problems.extend(p);
            entries = m.entries;
        }
        Err(e) => problems.push(input_problem(&man_path, e)),
    }
    // Frames listed but absent, and images present but not listed.
    let on_disk: HashSet<String> = list_frames(dir).into_iter().collect();
    let calib_rel = rig.as_ref().and_then(|r| {
        r.calibration
            .strip_prefix(dir)
            .ok()
            .map(|p| p.to_string_lossy().replace('\\', "/"))
    });
    let mut frames = Vec::new();
    let mut missing = Vec::new();
    for e in entries {
        if dir.join(&e.frame).is_file() {
            frames.push(e);
        } else {
            missing.push(e.clone());
            problems.push(Problem::new(
                Severity::Item,
                &man_path,
                Some(e.line),
                Some(&e.frame),
                "frame listed in the manifest is not on disk",
            ));
        }
    }
    let listed: HashSet<&str> = frames.iter().map(|f| f.frame.as_str()).collect();
    let mut unlisted: Vec<&String> = on_disk
        .iter()
        .filter(|f| !listed.contains(f.as_str()) && Some(f.as_str()) != calib_rel.as_deref())
        .collect();
    unlisted.sort();
    for f in unlisted {
        // Frames whose manifest row was rejected are already reported by line.
        problems.push(Problem::new(
            Severity::Item,
            dir.join(f),
            None,
            Some(f),
            "image on disk is not listed in manifest.csv (not measured)",
        ));
    }
    if frames.is_empty() && !problems.iter().any(|p| p.severity == Severity::Fatal) {
        problems.push(Problem::new(
            Severity::Fatal,
            &man_path,
            None,
            None,
            "no measurable frames",
        ));
    }
    problems.sort_by_key(|a| (a.file.clone(), a.line));
    let fatal = problems.iter().any(|p| p.severity == Severity::Fatal);
    let dataset = match (fatal, rig, camera) {
        (false, Some(rig), Some(camera)) => Some(Dataset {
            root: dir.to_path_buf(),
            rig,
            camera,
            frames,
            missing,
            inputs,
        }),
        _ => None,
    };
    (dataset, problems)
}
