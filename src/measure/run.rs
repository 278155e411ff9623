//! A folder run: frames in parallel (rayon), one decoded frame per worker at a time, and the
//! output files written atomically outside the dataset folder.

use super::angles::AngleRow;
use super::board::{BoardMap, BoardReport};
use super::frame::{
    decode_frame, measure_frame, sample_squares, JointResult, MeasureSettings, Setup,
};
use super::summary::summary_table;
use super::MeasureError;
use crate::cv::imgproc::{overlay_png, Frame, Overlay};
use crate::dataset::{Dataset, FrameEntry, Problem, Severity};
use crate::fit::{ArcMeasurement, ArcStatus};
use crate::output::{Format, OutDir};
use nalgebra::Point2;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// One frame's record.
#[derive(Debug, Clone, Serialize)]
pub struct FrameRecord {
    pub entry: FrameEntry,
    /// BLAKE3 of the frame file's bytes, hex (empty when the file could not be read).
    pub blake3: String,
    pub joints: Vec<JointResult>,
    /// Why the whole frame failed.
    pub error: Option<String>,
    /// Per-frame pattern mapping, when the pattern is found per frame.
    pub board: Option<BoardReport>,
}

/// The outcome of a run.
#[derive(Debug, Clone, Serialize)]
pub struct RunOutcome {
    /// The output folder written.
    pub out_dir: PathBuf,
    /// Frames attempted (manifest rows, including those whose file is missing).
    pub frames: usize,
    /// Frames that failed as a whole (an error and every joint failed).
    pub failed_frames: usize,
    /// (frame, joint) rows with status `failed`.
    pub failed_joints: usize,
    /// (frame, joint) rows with status `warning` (measured but flagged).
    pub warning_joints: usize,
    /// The once-per-dataset pattern mapping, when one was used.
    pub board: Option<BoardReport>,
    /// The frame the dataset's pattern mapping was taken from, and how it was chosen.
    pub pattern_reference: Option<PatternReference>,
    /// Dataset problems: those of [`crate::dataset::check`] and those found by the run.
    pub problems: Vec<Problem>,
    /// True when anything failed or was flagged, or a dataset problem was found: exit code 3.
    pub partial: bool,
    /// Every frame's record, in manifest order (not serialised).
    #[serde(skip)]
    pub records: Vec<FrameRecord>,
}

/// Frames decoded to choose the once-per-dataset pattern: the reference is the frame whose
/// pattern mapping agrees with most of them (see [`choose_reference`]).
const PATTERN_TRIES: usize = 5;
/// A mapping agrees with a frame when the frame's light − dark contrast at the mapping's square
/// centres is at least this fraction of the contrast where the mapping was found — the same
/// test every frame passes before it is measured (half a square of camera shift, a rotation
/// or a mirror image puts the samples on edges and drops it near 0).
const AGREEMENT_CONTRAST: f64 = super::frame::MIN_FRAME_CONTRAST;

/// Which frame's pattern serves the whole dataset, and why.
#[derive(Debug, Clone, Serialize)]
pub struct PatternReference {
    /// The reference frame (path relative to the dataset).
    pub frame: String,
    /// Frames decoded for the choice (in manifest order) and, of them, those whose pattern
    /// the reference mapping fits.
    pub checked: Vec<String>,
    /// Of `checked`, the frames whose pattern the reference mapping fits.
    pub agreeing: Vec<String>,
    /// Frames of the sample that could not serve, with the reason.
    pub rejected: Vec<(String, String)>,
}

impl PatternReference {
    /// One line for stderr and the report.
    pub fn describe(&self) -> String {
        let mut s = format!(
            "pattern taken from {} (its mapping fits {} of the {} frames checked",
            self.frame,
            self.agreeing.len(),
            self.checked.len()
        );
        let others: Vec<&str> = self
            .checked
            .iter()
            .filter(|f| !self.agreeing.contains(f))
            .map(|f| f.as_str())
            .collect();
        if !others.is_empty() {
            s.push_str(&format!("; not {}", others.join(", ")));
        }
        s.push(')');
        s
    }
}

/// Chooses the dataset's pattern mapping by consistency: decodes the first [`PATTERN_TRIES`]
/// frames of the calibration's size, finds the pattern in them in turn, and keeps the mapping
/// that agrees with the most of them ([`AGREEMENT_CONTRAST`]), stopping as soon as one agrees
/// with a majority. A first frame of another size, rotated, mirrored or taken after the camera
/// moved therefore cannot become the reference of the good frames. Ties go to the earlier
/// frame. Returns the mapping and the record of the choice, or why none was found.
fn choose_reference(dataset: &Dataset) -> Result<(BoardMap, PatternReference), String> {
    let cam = &dataset.camera;
    let mut sample: Vec<(String, Frame)> = Vec::new();
    let mut rejected: Vec<(String, String)> = Vec::new();
    for e in dataset.frames.iter() {
        if sample.len() + rejected.len() >= PATTERN_TRIES {
            break;
        }
        match read_decode(&dataset.root, e) {
            Ok((_, f)) if f.width() != cam.width_px || f.height() != cam.height_px => {
                rejected.push((
                    e.frame.clone(),
                    MeasureError::Size {
                        width: f.width(),
                        height: f.height(),
                        cal_width: cam.width_px,
                        cal_height: cam.height_px,
                    }
                    .to_string(),
                ));
            }
            Ok((_, f)) => sample.push((e.frame.clone(), f)),
            Err((_, err)) => rejected.push((e.frame.clone(), err.to_string())),
        }
    }
    // (mapping, the frame it was found in, the frames it agrees with)
    let mut best: Option<(BoardMap, String, Vec<String>)> = None;
    for (name, f) in &sample {
        let found = f
            .gray()
            .map_err(MeasureError::from)
            .and_then(|g| BoardMap::find(&g, &dataset.camera, &dataset.rig.pattern));
        let board = match found {
            Ok(b) => b,
            Err(err) => {
                rejected.push((name.clone(), err.to_string()));
                continue;
            }
        };
        let agreeing: Vec<String> = sample
            .iter()
            .filter(|(_, g)| {
                let (_, contrast) = sample_squares(&board, g);
                contrast >= AGREEMENT_CONTRAST * board.contrast
            })
            .map(|(n, _)| n.clone())
            .collect();
        let majority = 2 * agreeing.len() > sample.len();
        if best.as_ref().is_none_or(|b| agreeing.len() > b.2.len()) {
            best = Some((board, name.clone(), agreeing));
        }
        if majority {
            break;
        }
    }
    let order = |n: &String| dataset.frames.iter().position(|e| &e.frame == n);
    rejected.sort_by_key(|r| order(&r.0));
    let checked: Vec<String> = sample.into_iter().map(|s| s.0).collect();
    match best {
        Some((board, frame, agreeing)) => Ok((
            board,
            PatternReference {
                frame,
                checked,
                agreeing,
                rejected,
            },
        )),
        None => Err(rejected
            .iter()
            .map(|(f, why)| format!("{f}: {why}"))
            .collect::<Vec<_>>()
            .join("; ")),
    }
}

/// BLAKE3 of a file's bytes, hex (64 digits): the content hash of the run record. It hashes
/// a 1080p JPEG in ≈ 0.1 ms with the CPU's SIMD units, where SHA-256 without the SHA
/// extensions took ≈ 2 ms — 8 % of a frame's measurement.
pub fn blake3_hex(bytes: &[u8]) -> String {
    blake3::hash(bytes).to_hex().to_string()
}

/// Why a frame could not be read or decoded, with its bytes when they were read.
type ReadFailure = (Option<Vec<u8>>, MeasureError);

fn read_decode(root: &Path, e: &FrameEntry) -> Result<(Vec<u8>, Frame), ReadFailure> {
    let path = root.join(&e.frame);
    let bytes =
        std::fs::read(&path).map_err(|source| (None, MeasureError::Read { path, source }))?;
    match decode_frame(&bytes) {
        Ok(f) => Ok((bytes, f)),
        Err(err) => Err((Some(bytes), err)),
    }
}

fn failed_joints(dataset: &Dataset, settings: &MeasureSettings, reason: &str) -> Vec<JointResult> {
    dataset
        .rig
        .joints
        .iter()
        .enumerate()
        .map(|(k, j)| JointResult {
            joint: k + 1,
            colour: j.colour.label(),
            arc: ArcMeasurement::failed(settings.method, 0, reason),
            kasa_bend_deg: f64::NAN,
            fit: super::frame::FIT_SINGLE,
            gap_mm: f64::NAN,
            washed_fraction: f64::NAN,
            bend_dir: f64::NAN,
            outer_end_mm: None,
            centre_px: Vec::new(),
            marker_bend_deg: f64::NAN,
            marker_sigma_deg: f64::NAN,
            vertebrae_bend_deg: f64::NAN,
            vertebrae_sigma_deg: f64::NAN,
            turn_reversed: false,
        })
        .collect()
}

fn overlay_for(board: &BoardMap, height_mm: f64, joints: &[JointResult]) -> Overlay {
    const PALETTE: [[u8; 3]; 3] = [[255, 255, 0], [0, 255, 255], [255, 0, 255]];
    let mut o = Overlay::default();
    for (&(_, p), _) in board.corners.iter().zip(0..) {
        o.dots.push((p, [0, 200, 0]));
    }
    for (i, j) in joints.iter().enumerate() {
        let c = PALETTE[i % PALETTE.len()];
        for p in &j.centre_px {
            o.dots.push((*p, [255, 255, 255]));
        }
        if let Some(circle) = &j.arc.circle {
            // The fitted arc over the centre line's extent, mapped back to pixels.
            let mm: Vec<Point2<f64>> = j
                .centre_px
                .iter()
                .filter_map(|p| board.pixel_to_plane_mm(*p, height_mm))
                .collect();
            if let (Some(first), Some(last)) = (mm.first(), mm.last()) {
                let (s0, s1) = (
                    circle.arc_coordinate_mm(first),
                    circle.arc_coordinate_mm(last),
                );
                let (foot, t) = circle.foot_and_tangent();
                let pts: Vec<Point2<f64>> = (0..=40)
                    .filter_map(|k| {
                        let s = s0 + (s1 - s0) * k as f64 / 40.0;
                        let p = match circle.centre() {
                            Some(cc) if circle.curvature_per_mm() > 1e-9 => {
                                let r0 = foot - cc;
                                let sign = if r0.x * t.y - r0.y * t.x >= 0.0 {
                                    1.0
                                } else {
                                    -1.0
                                };
                                let a = sign * s * circle.curvature_per_mm();
                                let (sa, ca) = a.sin_cos();
                                cc + nalgebra::Vector2::new(
                                    r0.x * ca - r0.y * sa,
                                    r0.x * sa + r0.y * ca,
                                )
                            }
                            _ => foot + t * s,
                        };
                        board.plane_to_pixel(p, height_mm)
                    })
                    .collect();
                o.lines.push((pts, c));
            }
        }
        let text = if j.arc.status == ArcStatus::Failed {
            format!(
                "joint {} ({}): failed - {}",
                j.joint, j.colour, j.arc.reason
            )
        } else {
            format!(
                "joint {} ({}): {:.2} deg  [{}]",
                j.joint,
                j.colour,
                j.arc.bend_deg,
                j.arc.status.name()
            )
        };
        o.texts
            .push((text, Point2::new(20.0, 40.0 + 36.0 * i as f64), c));
    }
    o
}

fn overlay_name(frame: &str) -> String {
    let stem = frame.rsplit_once('.').map(|x| x.0).unwrap_or(frame);
    format!("{}.png", stem.replace(['/', '\\'], "__"))
}

/// Measures every frame of `dataset` and writes `angles.csv`, `summary.csv`, `run.json` (and
/// `overlays/*.png`) into `out` (opened through the output guard with the dataset as an input).
/// The results of an earlier run in `out` are removed first, and `run.json` is written last:
/// a folder without `run.json` holds no finished result. `problems` are those found when the
/// dataset was checked; `tick` is called once per frame done (for a progress bar).
pub fn run(
    dataset: &Dataset,
    problems: &[Problem],
    settings: &MeasureSettings,
    out: &OutDir,
    tick: &(dyn Fn() + Sync),
) -> Result<RunOutcome, MeasureError> {
    run_keeping_overlays(dataset, problems, settings, out, tick, None)
}

/// [`run`], writing with `settings.overlays` only the overlays of the first `keep` frames
/// measured (in the natural order of the overlay file names: "f2" before "f10") instead of one
/// per frame, when `keep` is given — the same files as writing all and removing the rest,
/// without drawing and encoding the others. `None` = every frame's overlay.
pub fn run_keeping_overlays(
    dataset: &Dataset,
    problems: &[Problem],
    settings: &MeasureSettings,
    out: &OutDir,
    tick: &(dyn Fn() + Sync),
    keep: Option<usize>,
) -> Result<RunOutcome, MeasureError> {
    refuse_output_inside_dataset(dataset, out)?;
    out.clear();
    let started = std::time::Instant::now();
    let mut problems = problems.to_vec();
    let pattern = SharedPattern::choose(dataset, settings, &mut problems);
    let ctx = FrameRun {
        dataset,
        settings,
        height_mm: dataset.rig.pattern.marker_height_mm,
        overlay_dir: out.sub("overlays")?,
        overlay_rank: overlay_ranks(dataset),
        keep,
        pattern,
    };
    // Per frame: its record, whether it was measured (it may have an overlay) and whether its
    // overlay was written.
    let mut records: Vec<(FrameRecord, bool, bool)> = dataset
        .frames
        .par_iter()
        .enumerate()
        .map(|(i, e)| {
            let out = ctx.measure_entry(i, e);
            tick();
            out
        })
        .collect();
    // With `keep`: frames measured beyond the first `keep` by name take the places of those
    // among them that were not measured (decoded again; rare).
    if let (true, Some(k)) = (settings.overlays, keep) {
        ctx.redraw_missing_overlays(&mut records, k);
    }
    let mut records: Vec<FrameRecord> = records.into_iter().map(|r| r.0).collect();
    // Frames listed in the manifest but not on disk: failed rows, in manifest order.
    for e in &dataset.missing {
        let msg = format!("{}: frame listed in the manifest is not on disk", e.frame);
        records.push(FrameRecord {
            entry: e.clone(),
            blake3: String::new(),
            joints: failed_joints(dataset, settings, &msg),
            error: Some(msg),
            board: None,
        });
    }
    records.sort_by_key(|r| r.entry.line);
    flag_duplicates(dataset, &mut records, &mut problems);
    if !settings.pattern_per_frame {
        flag_reversed_order(dataset, &mut records, &mut problems);
    }
    let SharedPattern {
        board, reference, ..
    } = ctx.pattern;
    let board = board.as_ref().map(|b| b.report());
    let outcome = tally_outcome(out, records, board, reference, problems);
    write_results(dataset, settings, out, &outcome, started)?;
    Ok(outcome)
}

/// Refuses an output folder inside the dataset folder, or a dataset inside the output folder.
fn refuse_output_inside_dataset(dataset: &Dataset, out: &OutDir) -> Result<(), MeasureError> {
    let resolved = |p: &Path| crate::output::guard::resolve(p).unwrap_or_else(|_| p.to_path_buf());
    let (root, out_root) = (resolved(&dataset.root), out.dir());
    if out_root.starts_with(&root) || root.starts_with(&out_root) {
        return Err(MeasureError::OutputInsideDataset {
            out: out.shown(),
            dataset: dataset.root.clone(),
        });
    }
    Ok(())
}

/// The once-per-dataset pattern mapping, or why there is none.
struct SharedPattern {
    board: Option<BoardMap>,
    /// Why no frame of the sample gave a mapping.
    error: Option<String>,
    reference: Option<PatternReference>,
    /// The residual (px rms) of a mapping that did not fit its own corners.
    residual_error: Option<f64>,
}

impl SharedPattern {
    /// Pattern once per dataset (unless per frame), from the frame whose mapping most of the
    /// first frames share; a mapping that fails its residual check is a fatal dataset problem.
    fn choose(dataset: &Dataset, settings: &MeasureSettings, problems: &mut Vec<Problem>) -> Self {
        let mut shared = SharedPattern {
            board: None,
            error: None,
            reference: None,
            residual_error: None,
        };
        if !settings.pattern_per_frame {
            match choose_reference(dataset) {
                Ok((b, r)) => {
                    // A mapping that does not fit its own corners is not measured through: every
                    // frame fails with the calibration named, and the dataset's problems say so.
                    match b.check_residual(&dataset.rig.calibration) {
                        Ok(()) => shared.board = Some(b),
                        Err(err) => {
                            problems.push(Problem::new(
                                Severity::Fatal,
                                dataset.rig.calibration.clone(),
                                None,
                                Some("camera.calibration"),
                                err.to_string(),
                            ));
                            shared.residual_error = Some(b.residual_rms_px);
                        }
                    }
                    shared.reference = Some(r);
                }
                Err(why) => shared.error = Some(why),
            }
        }
        shared
    }
}

/// With `keep`: each frame's rank among the frames by overlay name in natural order; the first
/// `keep` of them are drawn in the parallel pass, later ones only in place of those that could
/// not be measured.
fn overlay_ranks(dataset: &Dataset) -> Vec<usize> {
    let mut order: Vec<usize> = (0..dataset.frames.len()).collect();
    order.sort_by_cached_key(|&i| {
        crate::session::spec::natural_key(&overlay_name(&dataset.frames[i].frame))
    });
    let mut rank = vec![0; order.len()];
    for (r, &i) in order.iter().enumerate() {
        rank[i] = r;
    }
    rank
}

/// What every frame's measurement of a run shares.
struct FrameRun<'a> {
    dataset: &'a Dataset,
    settings: &'a MeasureSettings,
    height_mm: f64,
    overlay_dir: OutDir,
    overlay_rank: Vec<usize>,
    keep: Option<usize>,
    pattern: SharedPattern,
}

impl FrameRun<'_> {
    /// True when frame `i`'s overlay is drawn in the parallel pass.
    fn draw_now(&self, i: usize) -> bool {
        self.settings.overlays && self.keep.is_none_or(|k| self.overlay_rank[i] < k)
    }

    /// The pattern mapping a frame is measured through: the shared one, or the frame's own.
    fn frame_board(&self, frame: &Frame) -> Result<std::borrow::Cow<'_, BoardMap>, MeasureError> {
        let dataset = self.dataset;
        match &self.pattern.board {
            Some(b) => Ok(std::borrow::Cow::Borrowed(b)),
            None if self.settings.pattern_per_frame => frame
                .gray()
                .map_err(MeasureError::from)
                .and_then(|g| BoardMap::find(&g, &dataset.camera, &dataset.rig.pattern))
                .and_then(|b| b.check_residual(&dataset.rig.calibration).map(|()| b))
                .map(std::borrow::Cow::Owned),
            None if self.pattern.residual_error.is_some() => Err(MeasureError::PatternResidual {
                rms_px: self.pattern.residual_error.unwrap_or(f64::NAN),
                limit_px: super::board::MAX_RESIDUAL_RMS_PX,
                calibration: dataset.rig.calibration.clone(),
            }),
            None => Err(MeasureError::Pattern(format!(
                "not found in the first {} frames ({})",
                PATTERN_TRIES.min(dataset.frames.len()),
                self.pattern.error.clone().unwrap_or_default()
            ))),
        }
    }

    /// Draws and writes a frame's overlay; the error is the record's message.
    fn write_overlay(
        &self,
        e: &FrameEntry,
        frame: &Frame,
        board: &BoardMap,
        joints: &[JointResult],
    ) -> Result<(), String> {
        let o = overlay_for(board, self.height_mm, joints);
        overlay_png(frame, &o)
            .map_err(MeasureError::from)
            .and_then(|png| Ok(self.overlay_dir.write(&overlay_name(&e.frame), &png)?))
            .map_err(|err| format!("overlay not written: {err}"))
    }

    /// A frame's record whose every joint failed for `msg`.
    fn failed_record(
        &self,
        e: &FrameEntry,
        blake3: String,
        msg: String,
        board: Option<BoardReport>,
    ) -> FrameRecord {
        FrameRecord {
            entry: e.clone(),
            blake3,
            joints: failed_joints(self.dataset, self.settings, &msg),
            error: Some(msg),
            board,
        }
    }

    /// Reads, decodes and measures frame `i`: its record, whether it was measured and whether
    /// its overlay was written.
    fn measure_entry(&self, i: usize, e: &FrameEntry) -> (FrameRecord, bool, bool) {
        let cam = &self.dataset.camera;
        match read_decode(&self.dataset.root, e) {
            Err((bytes, err)) => {
                let digest = bytes.map(|b| blake3_hex(&b)).unwrap_or_default();
                (
                    self.failed_record(e, digest, err.to_string(), None),
                    false,
                    false,
                )
            }
            Ok((bytes, frame))
                if frame.width() != cam.width_px || frame.height() != cam.height_px =>
            {
                let msg = MeasureError::Size {
                    width: frame.width(),
                    height: frame.height(),
                    cal_width: cam.width_px,
                    cal_height: cam.height_px,
                }
                .to_string();
                (
                    self.failed_record(e, blake3_hex(&bytes), msg, None),
                    false,
                    false,
                )
            }
            Ok((bytes, frame)) => {
                let digest = blake3_hex(&bytes);
                drop(bytes);
                match self.frame_board(&frame) {
                    Err(err) => (
                        self.failed_record(e, digest, err.to_string(), None),
                        false,
                        false,
                    ),
                    Ok(board) => self.measure_decoded(i, e, &frame, &board, digest),
                }
            }
        }
    }

    /// Measures a decoded frame of the calibration's size through `board`, drawing its overlay
    /// when it is one of those drawn now.
    fn measure_decoded(
        &self,
        i: usize,
        e: &FrameEntry,
        frame: &Frame,
        board: &BoardMap,
        digest: String,
    ) -> (FrameRecord, bool, bool) {
        let settings = self.settings;
        let setup = Setup {
            rig: self.dataset.rig.clone(),
            board: board.clone(),
            settings: settings.clone(),
        };
        let per_frame = settings.pattern_per_frame.then(|| board.report());
        match measure_frame(&setup, frame) {
            Ok(joints) => {
                let drawn = self.draw_now(i);
                let error = if drawn {
                    self.write_overlay(e, frame, board, &joints).err()
                } else {
                    None
                };
                let overlay = drawn && error.is_none();
                let record = FrameRecord {
                    entry: e.clone(),
                    blake3: digest,
                    joints,
                    error,
                    board: per_frame,
                };
                (record, true, overlay)
            }
            Err(err) => (
                self.failed_record(e, digest, err.to_string(), per_frame),
                false,
                false,
            ),
        }
    }

    /// Draws the overlays of frames measured beyond the first `k` by name in place of those
    /// among the first `k` that were not measured (decoding them again).
    fn redraw_missing_overlays(&self, records: &mut [(FrameRecord, bool, bool)], k: usize) {
        let mut by_rank: Vec<usize> = (0..records.len()).collect();
        by_rank.sort_by_key(|&i| self.overlay_rank[i]);
        let mut missing = by_rank.iter().take(k).filter(|&&i| !records[i].2).count();
        for &i in by_rank.iter().skip(k) {
            if missing == 0 {
                break;
            }
            let (r, measured, _) = &mut records[i];
            if !*measured {
                continue;
            }
            let drawn = read_decode(&self.dataset.root, &r.entry)
                .map_err(|(_, err)| format!("overlay not written: {err}"))
                .and_then(|(_, frame)| {
                    let board = self
                        .frame_board(&frame)
                        .map_err(|err| format!("overlay not written: {err}"))?;
                    self.write_overlay(&r.entry, &frame, &board, &r.joints)
                });
            match drawn {
                Ok(()) => missing -= 1,
                Err(err) => r.error = Some(err),
            }
        }
    }
}

/// Byte-identical frames: flags every later copy (a dataset problem, and a warning on each of
/// its joints).
fn flag_duplicates(dataset: &Dataset, records: &mut [FrameRecord], problems: &mut Vec<Problem>) {
    let mut first: HashMap<String, (String, usize)> = HashMap::new();
    for r in records.iter_mut() {
        if r.blake3.is_empty() {
            continue;
        }
        if let Some((f, line)) = first.get(&r.blake3) {
            let why = format!("duplicate frame: byte-identical to {f} (manifest line {line})");
            problems.push(Problem::new(
                Severity::Item,
                dataset.root.join("manifest.csv"),
                Some(r.entry.line),
                Some(&r.entry.frame),
                why.clone(),
            ));
            for j in &mut r.joints {
                j.arc.warn(&why);
            }
        } else {
            first.insert(r.blake3.clone(), (r.entry.frame.clone(), r.entry.line));
        }
    }
}

/// Fewest frames with both outer ends found for the order check.
const ORDER_MIN_FRAMES: usize = 3;
/// The order check's verdict needs the base joint's outer end to move this much (median
/// distance from its median position, mm)…
const ORDER_MIN_MOVE_MM: f64 = 0.5;
/// … and this many times as much as the tip joint's.
const ORDER_MOVE_RATIO: f64 = 3.0;

/// Flags every joint of every frame when rig.toml seems to list the joints tip to base: the
/// module's base is clamped, so across the folder the base joint's outer marker end stays put
/// and the tip joint's moves with the bend. When joint 1's outer end moves (median distance
/// from its median position, board mm, over the frames where both joints are ok) over
/// [`ORDER_MIN_MOVE_MM`] and [`ORDER_MOVE_RATIO`] times the last joint's, each
/// joint's angle belongs to another joint: a dataset problem, and a warning on every row.
/// Needs the pattern mapped once for the folder (one board frame) and at least
/// [`ORDER_MIN_FRAMES`] frames with both ends.
fn flag_reversed_order(
    dataset: &Dataset,
    records: &mut [FrameRecord],
    problems: &mut Vec<Problem>,
) {
    let n = dataset.rig.joints.len();
    if n < 2 {
        return;
    }
    let pairs: Vec<(Point2<f64>, Point2<f64>)> = records
        .iter()
        .filter_map(|r| {
            Some((
                r.joints.first()?.outer_end_mm?,
                r.joints.last()?.outer_end_mm?,
            ))
        })
        .collect();
    if pairs.len() < ORDER_MIN_FRAMES {
        return;
    }
    // Robust spread: the median distance from the coordinate-wise median, so that an end
    // misplaced in a frame or two (a marker cut short) does not decide.
    let median = |mut v: Vec<f64>| -> f64 {
        v.sort_by(f64::total_cmp);
        let m = v.len() / 2;
        if v.len() % 2 == 1 {
            v[m]
        } else {
            0.5 * (v[m - 1] + v[m])
        }
    };
    let spread = |pts: &[Point2<f64>]| -> f64 {
        let c = Point2::new(
            median(pts.iter().map(|p| p.x).collect()),
            median(pts.iter().map(|p| p.y).collect()),
        );
        median(pts.iter().map(|p| (p - c).norm()).collect())
    };
    let base: Vec<Point2<f64>> = pairs.iter().map(|p| p.0).collect();
    let tip: Vec<Point2<f64>> = pairs.iter().map(|p| p.1).collect();
    let (moved_base, moved_tip) = (spread(&base), spread(&tip));
    if !(moved_base > ORDER_MIN_MOVE_MM && moved_base > ORDER_MOVE_RATIO * moved_tip) {
        return;
    }
    let why = format!(
        "rig.toml seems to list the joints tip to base: across the frames joint 1's outer marker \
         end moves {moved_base:.1} mm (median), joint {n}'s only {moved_tip:.1} mm, but the base is \
         the end that stays; list the [[joint]] tables base first"
    );
    problems.push(Problem::new(
        Severity::Item,
        dataset.root.join("rig.toml"),
        None,
        None,
        why.clone(),
    ));
    for j in records.iter_mut().flat_map(|r| r.joints.iter_mut()) {
        j.arc.warn(&why);
    }
}

/// The run's outcome: the records with their counts of failed frames, failed and flagged
/// joints, and whether the run is partial.
fn tally_outcome(
    out: &OutDir,
    records: Vec<FrameRecord>,
    board: Option<BoardReport>,
    reference: Option<PatternReference>,
    problems: Vec<Problem>,
) -> RunOutcome {
    let failed_frames = records
        .iter()
        .filter(|r| r.error.is_some() && r.joints.iter().all(|j| j.arc.status == ArcStatus::Failed))
        .count();
    let failed_joints = records
        .iter()
        .flat_map(|r| &r.joints)
        .filter(|j| j.arc.status == ArcStatus::Failed)
        .count();
    let warning_joints = records
        .iter()
        .flat_map(|r| &r.joints)
        .filter(|j| j.arc.status == ArcStatus::Warning)
        .count();
    // Flagged joints (warnings) count too: a partly hidden marker must show in the exit code.
    let partial = failed_joints > 0
        || warning_joints > 0
        || !problems.is_empty()
        || records.iter().any(|r| r.error.is_some());
    RunOutcome {
        out_dir: out.dir(),
        frames: records.len(),
        failed_frames,
        failed_joints,
        warning_joints,
        board,
        pattern_reference: reference,
        problems,
        partial,
        records,
    }
}

/// Writes `angles.csv`, `summary.csv` and, last, `run.json`.
fn write_results(
    dataset: &Dataset,
    settings: &MeasureSettings,
    out: &OutDir,
    outcome: &RunOutcome,
    started: std::time::Instant,
) -> Result<(), MeasureError> {
    // run.json, written last, names the digest (BLAKE3) of every result beside it: a folder without it
    // holds no finished result, and a reader can check the set belongs together.
    let mut outputs = serde_json::Map::new();
    let records = &outcome.records;
    let angles = angles_csv(records, settings);
    let summary = summary_table(records, dataset.rig.joints.len()).render(Format::Csv);
    for (name, text) in [("angles.csv", &angles), ("summary.csv", &summary)] {
        out.write(name, text.as_bytes())?;
        outputs.insert(name.into(), blake3_hex(text.as_bytes()).into());
    }
    let json = run_record(
        dataset,
        settings,
        outcome,
        outputs,
        started.elapsed().as_secs_f64(),
    );
    out.write("run.json", json.as_bytes())?;
    Ok(())
}

/// angles.csv of `records` (the format: [`super::angles`]).
fn angles_csv(records: &[FrameRecord], settings: &MeasureSettings) -> String {
    let mut rows = Vec::new();
    for r in records {
        for j in &r.joints {
            let a = &j.arc;
            let reason = match (&r.error, a.reason.is_empty()) {
                (Some(e), true) => e.clone(),
                (Some(e), false) if !a.reason.contains(e.as_str()) => format!("{}; {e}", a.reason),
                _ => a.reason.clone(),
            };
            rows.push(AngleRow {
                frame: r.entry.frame.clone(),
                case: r.entry.case,
                tension_n: r.entry.tension_n,
                joint: j.joint,
                colour: j.colour.clone(),
                bend_deg: a.bend_deg,
                sector_deg: a.sector_deg,
                radius_mm: a.radius_mm,
                fit_rmse_mm: a.fit_rmse_mm,
                arc_length_mm: a.arc_length_mm,
                n_points: a.n_points,
                status: a.status.name().to_string(),
                reason,
                method: settings.method.name().to_string(),
                kasa_bend_deg: j.kasa_bend_deg,
                bend_sigma_deg: a.bend_sigma_deg,
                fit: j.fit.to_string(),
                diagnostic_bend_deg: a.diagnostic_bend_deg,
                gap_mm: j.gap_mm,
                washed_fraction: j.washed_fraction,
                // The direction is shown where it is significant: a bend of at least 2σ.
                bend_dir: if a.bend_deg >= 2.0 * a.bend_sigma_deg {
                    j.bend_dir
                } else {
                    f64::NAN
                },
                marker_bend_deg: j.marker_bend_deg,
                marker_sigma_deg: j.marker_sigma_deg,
                vertebrae_bend_deg: j.vertebrae_bend_deg,
                vertebrae_sigma_deg: j.vertebrae_sigma_deg,
                line: 0,
            });
        }
    }
    super::angles::to_csv(&rows)
}

fn run_record(
    dataset: &Dataset,
    settings: &MeasureSettings,
    outcome: &RunOutcome,
    outputs: serde_json::Map<String, serde_json::Value>,
    seconds: f64,
) -> String {
    let inputs: Vec<serde_json::Value> = dataset
        .inputs
        .iter()
        .map(|p| {
            let digest = std::fs::read(p).map(|b| blake3_hex(&b)).unwrap_or_default();
            serde_json::json!({ "path": p, "blake3": digest })
        })
        .collect();
    let frames: Vec<serde_json::Value> = outcome
        .records
        .iter()
        .map(|r| serde_json::json!({ "frame": r.entry.frame, "blake3": r.blake3, "error": r.error, "board": r.board }))
        .collect();
    let v = serde_json::json!({
        "tool": "tendon-bench",
        "version": env!("CARGO_PKG_VERSION"),
        "command": "measure",
        "dataset": dataset.root,
        "settings": settings,
        "rig": dataset.rig,
        "camera": dataset.camera,
        "inputs": inputs,
        "pattern": outcome.board,
        "pattern_reference": outcome.pattern_reference,
        "frames_total": outcome.frames,
        "frames_failed": outcome.failed_frames,
        "joints_failed": outcome.failed_joints,
        "joints_warning": outcome.warning_joints,
        "problems": outcome.problems.iter().map(|p| p.to_string()).collect::<Vec<_>>(),
        "partial": outcome.partial,
        "seconds": seconds,
        "frames": frames,
        "outputs": outputs,
        // The content hash of "inputs", "frames" and "outputs".
        "hash": "blake3",
    });
    serde_json::to_string_pretty(&v).unwrap_or_default()
}

/// The speed baseline of the benchmark: read and decode every frame (same library, same
/// parallelism as [`run`]) and nothing else. Returns (frames decoded, seconds).
pub fn decode_only(dataset: &Dataset, tick: &(dyn Fn() + Sync)) -> (usize, f64) {
    let t = std::time::Instant::now();
    let n = dataset
        .frames
        .par_iter()
        .map(|e| {
            let ok = read_decode(&dataset.root, e).is_ok() as usize;
            tick();
            ok
        })
        .sum();
    (n, t.elapsed().as_secs_f64())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blake3_hex_matches_the_reference_vectors() {
        // The BLAKE3 paper's test vectors (the empty input; "abc").
        assert_eq!(
            blake3_hex(b""),
            "af1349b9f5f9a1a6a0404dea36dcc9499bcb25c9adc112b7cc9a93cae41f3262"
        );
        assert_eq!(
            blake3_hex(b"abc"),
            "6437b3ac38465133ffb63b75273a8db548c558465d79db03fd359c6cd5bd9d85"
        );
    }
}
