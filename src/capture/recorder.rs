//! Writing captures into a dataset: the frame file and its manifest row, each atomically, then
//! the frame measured at once against the pattern found on the reference frame.

use super::CaptureError;
use crate::camera::CameraModel;
use crate::cv::imgproc::Frame;
use crate::dataset::{parse_rig, ManifestTable, Rig};
use crate::fit::ArcStatus;
use crate::measure::{measure_frame, BoardMap, BoardReport, JointResult, MeasureSettings, Setup};
use crate::output::{OutDir, Policy};
use std::path::{Path, PathBuf};

/// The journal owner shared by `init` and `capture`: both build a dataset.
pub const DATASET_OWNER: &str = "dataset";

/// Folder of captured frames inside the dataset.
pub const FRAMES_DIR: &str = "frames";

/// One capture: what was written and what the frame measured.
#[derive(Debug, Clone)]
pub struct Captured {
    /// The frame file, relative to the dataset.
    pub frame: String,
    /// Tension given for the frame (N).
    pub tension_n: f64,
    /// The case number (the manifest's `case` column).
    pub case: u32,
    /// Each joint's measurement, base first.
    pub joints: Vec<JointResult>,
    /// Why the frame could not be measured at all.
    pub error: Option<String>,
}

impl Captured {
    /// True when every joint measured ok.
    pub fn ok(&self) -> bool {
        self.error.is_none() && self.joints.iter().all(|j| j.arc.status == ArcStatus::Ok)
    }

    /// What to tell the researcher while the module can still be re-photographed.
    pub fn lines(&self) -> Vec<String> {
        let mut out = Vec::new();
        if let Some(e) = &self.error {
            out.push(format!("{}: FAILED: {e}", self.frame));
        }
        for j in &self.joints {
            let a = &j.arc;
            let value = if a.status == ArcStatus::Failed || !a.bend_deg.is_finite() {
                "—".to_string()
            } else {
                format!("{:.2}° ± {:.2}°", a.bend_deg, a.bend_sigma_deg)
            };
            let note = if a.reason.is_empty() {
                String::new()
            } else {
                format!(" — {}", a.reason)
            };
            out.push(format!(
                "  joint {} ({}): {value} [{}]{note}",
                j.joint,
                j.colour,
                a.status.name()
            ));
        }
        if !self.ok() {
            out.push("  → re-take this frame (u undoes it) while the load is still hanging".into());
        }
        out
    }
}

/// A dataset being captured into.
pub struct Recorder {
    dir: OutDir,
    root: PathBuf,
    rig: Rig,
    camera: CameraModel,
    settings: MeasureSettings,
    manifest: ManifestTable,
    setup: Option<Setup>,
    next_number: usize,
    unlisted: Vec<String>,
    done: Vec<Captured>,
}

impl Recorder {
    /// Opens the dataset folder `root` (it must hold a valid rig.toml naming a readable
    /// calibration); the manifest is read when present. A manifest tendon-bench did not write
    /// (a dataset made by hand) is only rewritten with `force`.
    pub fn open(
        root: &Path,
        settings: MeasureSettings,
        force: bool,
        read_calibration: impl Fn(&Path) -> Result<CameraModel, String>,
    ) -> Result<Recorder, CaptureError> {
        let rig_path = root.join("rig.toml");
        let text = crate::input::read_text(&rig_path, "rig.toml", crate::input::limits::RIG_TOML)
            .map_err(|e| CaptureError::Dataset(e.to_string()))?;
        let (rig, problems) = parse_rig(&rig_path, &text);
        let Some(rig) = rig else {
            let list: Vec<String> = problems.iter().map(|p| p.to_string()).collect();
            return Err(CaptureError::Dataset(list.join("\n")));
        };
        let camera = read_calibration(&rig.calibration).map_err(|e| {
            CaptureError::Dataset(format!(
                "{}: camera.calibration: {}: {e}",
                rig_path.display(),
                rig.calibration.display()
            ))
        })?;
        let man_path = root.join("manifest.csv");
        let manifest = if man_path.exists() {
            let t = crate::input::read_text(
                &man_path,
                "manifest.csv",
                crate::input::limits::MANIFEST_CSV,
            )
            .map_err(|e| CaptureError::Dataset(e.to_string()))?;
            ManifestTable::parse(&man_path, &t).map_err(|p| CaptureError::Dataset(p.to_string()))?
        } else {
            ManifestTable::new()
        };
        let dir = OutDir::open(root, &[], DATASET_OWNER, Policy::Add, force)
            .map_err(|e| CaptureError::Dataset(e.to_string()))?;
        if man_path.exists() && !force && dir.foreign().iter().any(|f| f == "manifest.csv") {
            return Err(CaptureError::Dataset(format!(
                "{}: written by hand (not by tendon-bench init/capture): pass --force to let capture rewrite it with the new rows",
                man_path.display()
            )));
        }
        // New frames are numbered after every frame the manifest lists and every `fNNNN` file
        // in frames/ (a row dropped from the manifest by hand leaves its file behind; a file
        // copied in by hand is not listed): a capture never writes over a frame file.
        let listed = manifest.frames();
        let on_disk = frame_files(&root.join(FRAMES_DIR));
        let unlisted: Vec<String> = on_disk
            .iter()
            .filter(|name| frame_number(name).is_some())
            .map(|name| format!("{FRAMES_DIR}/{name}"))
            .filter(|rel| !listed.contains(&rel.as_str()))
            .collect();
        let next_number = listed
            .iter()
            .copied()
            .chain(on_disk.iter().map(|f| f.as_str()))
            .filter_map(frame_number)
            .max()
            .unwrap_or(0)
            + 1;
        Ok(Recorder {
            dir,
            root: root.to_path_buf(),
            rig,
            camera,
            settings,
            manifest,
            setup: None,
            next_number,
            unlisted,
            done: Vec::new(),
        })
    }

    /// Files in frames/ that the manifest did not list when the dataset was opened (kept;
    /// new frames are numbered after them), relative to the dataset.
    pub fn unlisted_frames(&self) -> &[String] {
        &self.unlisted
    }

    /// The number the next capture's file gets (`frames/fNNNN.ext`), unless a file of that
    /// name appears meanwhile.
    pub fn next_number(&self) -> usize {
        self.next_number
    }

    fn next_frame_name(&self, ext: &str) -> String {
        format!("{FRAMES_DIR}/f{:04}.{ext}", self.next_number)
    }

    /// The calibration's camera.
    pub fn camera(&self) -> &CameraModel {
        &self.camera
    }

    /// Refuses a frame whose size differs from the calibration's; `name` is the frame's file
    /// or place in the source (for the message).
    pub fn check_size(&self, width: u32, height: u32, name: &str) -> Result<(), CaptureError> {
        let (cw, ch) = (self.camera.width_px, self.camera.height_px);
        if (width, height) != (cw, ch) {
            return Err(CaptureError::Source(format!(
                "{name}: the frame is {width}×{height} px but the calibration {} is for {cw}×{ch} px: calibrate this camera at this resolution first",
                self.rig.calibration.display()
            )));
        }
        Ok(())
    }

    /// Finds the background pattern on `frame` (named `name` in messages) once; later frames
    /// reuse it.
    pub fn set_reference(
        &mut self,
        frame: &Frame,
        name: &str,
    ) -> Result<BoardReport, CaptureError> {
        self.check_size(frame.width(), frame.height(), name)?;
        let gray = frame
            .gray()
            .map_err(|e| CaptureError::Source(e.to_string()))?;
        let board = BoardMap::find(&gray, &self.camera, &self.rig.pattern)
            .map_err(|e| CaptureError::Pattern(e.to_string()))?;
        let report = board.report();
        self.setup = Some(Setup {
            rig: self.rig.clone(),
            board,
            settings: self.settings.clone(),
        });
        Ok(report)
    }

    /// True once the pattern is known.
    pub fn has_reference(&self) -> bool {
        self.setup.is_some()
    }

    /// Writes the frame (its original bytes when given, else PNG) under a new name and its
    /// manifest row, each atomically, then measures it. `extra` cells go to further manifest
    /// columns. An existing file is never replaced: its number is skipped.
    pub fn grab(
        &mut self,
        frame: &Frame,
        original: Option<(&[u8], &str)>,
        tension_n: f64,
        case: u32,
        extra: &[(&str, String)],
    ) -> Result<Captured, CaptureError> {
        let Some(setup) = &self.setup else {
            return Err(CaptureError::Pattern("no reference frame yet".into()));
        };
        let (bytes, ext) = match original {
            Some((b, e)) => (b.to_vec(), e.to_string()),
            None => (
                frame
                    .encode(".png")
                    .map_err(|e| CaptureError::Source(e.to_string()))?,
                "png".to_string(),
            ),
        };
        let mut rel = self.next_frame_name(&ext);
        while self.dir.exists(&rel) || self.manifest.frames().contains(&rel.as_str()) {
            self.next_number += 1;
            rel = self.next_frame_name(&ext);
        }
        self.dir
            .write(&rel, &bytes)
            .map_err(|e| CaptureError::Write(e.to_string()))?;
        let mut cells = vec![
            ("frame", rel.clone()),
            ("tension_n", format!("{tension_n}")),
            ("case", case.to_string()),
        ];
        cells.extend(extra.iter().cloned());
        self.manifest.push(&cells);
        if let Err(e) = self.write_manifest() {
            self.manifest.rows.pop();
            let _ = self.dir.remove_own(&rel);
            return Err(e);
        }
        self.next_number += 1;
        let (joints, error) = match measure_frame(setup, frame) {
            Ok(j) => (j, None),
            Err(e) => (Vec::new(), Some(e.to_string())),
        };
        let c = Captured {
            frame: rel,
            tension_n,
            case,
            joints,
            error,
        };
        self.done.push(c.clone());
        Ok(c)
    }

    fn write_manifest(&self) -> Result<(), CaptureError> {
        self.dir
            .write("manifest.csv", self.manifest.to_csv().as_bytes())
            .map_err(|e| CaptureError::Write(e.to_string()))
    }

    /// Undoes the last capture of this session: its manifest row, then its file.
    pub fn undo(&mut self) -> Result<Option<String>, CaptureError> {
        let Some(last) = self.done.pop() else {
            return Ok(None);
        };
        let i = self
            .manifest
            .frames()
            .iter()
            .rposition(|f| *f == last.frame);
        if let Some(i) = i {
            let row = self.manifest.rows.remove(i);
            if let Err(e) = self.write_manifest() {
                self.manifest.rows.insert(i, row);
                self.done.push(last);
                return Err(e);
            }
        }
        self.dir
            .remove_own(&last.frame)
            .map_err(|e| CaptureError::Write(e.to_string()))?;
        Ok(Some(last.frame))
    }

    /// Captures of this session, in order.
    pub fn captured(&self) -> &[Captured] {
        &self.done
    }

    /// The dataset folder.
    pub fn root(&self) -> &Path {
        &self.root
    }
}

/// The names of the files in `dir` (none when it is absent), sorted.
fn frame_files(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.flatten()
                .filter(|e| e.file_type().is_ok_and(|t| !t.is_dir()))
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}

/// The number of a frame named `frames/fNNNN.ext`.
fn frame_number(rel: &str) -> Option<usize> {
    let name = rel.rsplit('/').next()?;
    let stem = name.split('.').next()?;
    stem.strip_prefix('f')?.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_numbers_are_read_from_fnnnn_names_only() {
        assert_eq!(frame_number("frames/f0002.png"), Some(2));
        assert_eq!(frame_number("f0117.jpg"), Some(117));
        assert_eq!(frame_number("frames/f12345.png"), Some(12345));
        assert_eq!(frame_number("frames/.f0003.png.tmp-77"), None);
        assert_eq!(frame_number("frames/photo.png"), None);
        assert_eq!(frame_number("frames/f0002-old.png"), None);
    }

    #[test]
    fn frame_files_lists_the_files_of_a_folder_not_its_sub_folders() {
        let t = tempfile::tempdir().unwrap();
        assert!(frame_files(&t.path().join("absent")).is_empty());
        std::fs::write(t.path().join("f0009.png"), b"x").unwrap();
        std::fs::write(t.path().join("f0002.jpg"), b"x").unwrap();
        std::fs::create_dir(t.path().join("f0050")).unwrap();
        assert_eq!(frame_files(t.path()), ["f0002.jpg", "f0009.png"]);
    }
}
