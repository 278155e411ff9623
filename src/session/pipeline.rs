//! The stages of a session run, in order: (synth) → calibrate → measure every dataset →
//! fit-modulus → validate → reproduce → report. The main job is the list [`PLAN`]: each entry
//! plans its [`Stage`] values from what the stages before it wrote, and [`run_session`] runs
//! them through [`run_stage`], which skips a stage when its run record is current. A stage
//! reads other stages only through their folders (angles.csv, summary.csv, camera.yml,
//! curves.json); the report reads only those folders too.

use super::curves::{self, CurveSet, CURVES_FILE};
use super::default::{fingerprint, write_default_session, DefaultParams, DefaultScale};
use super::error::SessionError;
use super::record::{build_id, file_sha256, hash_tree, tool_version, StageRecord, StageStatus};
use super::spec::{DatasetEntry, SessionSpec};
use crate::camera::calibfile::to_opencv_yaml;
use crate::camera::{
    calibrate, detect_folder, plots, read_calibration, BoardGeometry, CalibrationOptions,
    CameraModel,
};
use crate::dataset::{check, parse_rig, Rig};
use crate::measure::MeasureSettings;
use crate::mechanics::ModuleDimensions;
use crate::modulus::data::{
    average_cases, read_multi_noted, read_single, set_module, MultiJointTable, SinglePoint,
};
use crate::modulus::invert::InversionModel;
use crate::output::{Format, OutDir, Policy};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What `tendon-bench run` was asked to do.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The session folder; `None` renders the default session into `<out>/session`.
    pub session: Option<PathBuf>,
    /// The output folder (`--out`).
    pub out: PathBuf,
    /// Which default session to render when no session folder is given.
    pub default_scale: DefaultScale,
    /// Run every stage even when its record is current.
    pub force: bool,
}

/// Progress callbacks (the binary draws bars; the library draws nothing).
pub trait Progress: Sync {
    /// A stage starts (or is found current) with `total` items.
    fn begin(&self, _stage: &str, _total: u64) {}
    /// One item of the current stage is done.
    fn tick(&self) {}
    /// The stage ended (or was skipped) with `_outcome`.
    fn end(&self, _outcome: &StageOutcome) {}
}

/// No progress display.
pub struct Silent;
impl Progress for Silent {}

/// One stage's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct StageOutcome {
    /// The stage's name (`calibrate`, `measure/<dataset>`, …).
    pub name: String,
    /// The stage folder (resolved).
    pub dir: PathBuf,
    /// True when the stage's record was current and nothing ran.
    pub skipped: bool,
    /// Its run record (status, messages, inputs, outputs, time).
    pub record: StageRecord,
}

impl StageOutcome {
    /// The stage's status from its record.
    pub fn status(&self) -> StageStatus {
        self.record.status
    }
}

/// One dataset of the session.
#[derive(Debug, Clone, Serialize)]
pub struct DatasetOutcome {
    /// The dataset's name (its folder under `measure/`).
    pub name: String,
    /// The dataset folder.
    pub dir: PathBuf,
    /// The rig, when rig.toml parsed.
    #[serde(skip)]
    pub rig: Option<Rig>,
    /// Index of its measure stage in [`SessionOutcome::stages`].
    pub stage: usize,
}

impl DatasetOutcome {
    /// Joints of its rig (0 when rig.toml did not parse).
    pub fn joints(&self) -> usize {
        self.rig.as_ref().map_or(0, |r| r.joints.len())
    }
    /// The joint length when every joint has the same one.
    pub fn length_mm(&self) -> Option<f64> {
        let r = self.rig.as_ref()?;
        let l = r.joints.first()?.length_mm;
        r.joints
            .iter()
            .all(|j| (j.length_mm - l).abs() < 1e-9)
            .then_some(l)
    }
}

/// Everything a run did.
#[derive(Debug, Clone, Serialize)]
pub struct SessionOutcome {
    /// The session folder (for the default session, `<out>/session`).
    pub session_dir: PathBuf,
    /// The output folder as given.
    pub out: PathBuf,
    /// The guarded output folder (every file of the run is written through it).
    #[serde(skip)]
    pub out_dir: OutDir,
    /// True when the session is the rendered default one.
    pub synthetic_default: bool,
    /// The session's parsed session.toml.
    #[serde(skip)]
    pub spec: SessionSpec,
    /// The stages in the order they ran.
    pub stages: Vec<StageOutcome>,
    /// The session's datasets, in session order.
    pub datasets: Vec<DatasetOutcome>,
    /// Problems of the session itself (session.toml, folders).
    pub problems: Vec<String>,
    /// Wall-clock time of the run (s).
    pub seconds: f64,
}

impl SessionOutcome {
    /// True when any stage failed or was partial, or the session had problems: exit code 3.
    pub fn partial(&self) -> bool {
        !self.problems.is_empty() || self.stages.iter().any(|s| s.status() != StageStatus::Ok)
    }
    /// The stage named `name`, if it ran.
    pub fn stage(&self, name: &str) -> Option<&StageOutcome> {
        self.stages.iter().find(|s| s.name == name)
    }
}

/// Runs one stage in `dir`, or skips it when its record is current. `body` writes the outputs
/// into `dir` and returns the status with messages, or the reason it failed. Before it runs, the
/// files an earlier run of the tool wrote into `dir` are removed (only those: see
/// [`crate::output::guard`]).
#[allow(clippy::too_many_arguments)]
pub fn run_stage(
    name: &str,
    dir: &OutDir,
    inputs: BTreeMap<String, String>,
    settings: serde_json::Value,
    force: bool,
    progress: &dyn Progress,
    total: u64,
    body: impl FnOnce(&OutDir) -> Result<(StageStatus, Vec<String>), SessionError>,
) -> StageOutcome {
    progress.begin(name, total);
    let path = dir.dir();
    if !force {
        if let Some(r) = StageRecord::load(&path) {
            if r.is_current(&path, &inputs, &settings) {
                let out = StageOutcome {
                    name: name.into(),
                    dir: path,
                    skipped: true,
                    record: r,
                };
                progress.end(&out);
                return out;
            }
        }
    }
    let started = Instant::now();
    dir.clear();
    let (status, messages) = match body(dir) {
        Ok(x) => x,
        Err(e) => (StageStatus::Failed, vec![e.to_string()]),
    };
    let mut record = StageRecord {
        stage: name.into(),
        tool: tool_version(),
        build: build_id(),
        settings,
        inputs,
        outputs: BTreeMap::new(),
        status,
        messages,
        seconds: started.elapsed().as_secs_f64(),
    };
    if let Err(e) = record.finish(dir) {
        record.status = StageStatus::Failed;
        record.messages.push(format!("run record not written: {e}"));
    }
    let out = StageOutcome {
        name: name.into(),
        dir: path,
        skipped: false,
        record,
    };
    progress.end(&out);
    out
}

/// Writes a renderer's files into the stage folder.
fn write_files(out: &OutDir, files: &[(String, Vec<u8>)]) -> Result<(), SessionError> {
    for (n, b) in files {
        out.write(n, b).map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// Ok without messages, partial with them.
fn ok_unless(msgs: Vec<String>) -> (StageStatus, Vec<String>) {
    let status = if msgs.is_empty() {
        StageStatus::Ok
    } else {
        StageStatus::Partial
    };
    (status, msgs)
}

fn json<T: Serialize>(v: &T) -> serde_json::Value {
    serde_json::to_value(v).unwrap_or(serde_json::Value::Null)
}

/// The calibrate stage's body: detection, calibration, the calibration file and its pictures.
fn calibrate_body(
    cal_dir: &Path,
    board: BoardGeometry,
    max_rms_px: Option<f64>,
    out: &OutDir,
) -> Result<(StageStatus, Vec<String>), SessionError> {
    let mut opts = CalibrationOptions::new(board);
    if let Some(v) = max_rms_px {
        opts.max_rms_px = v;
    }
    let set = detect_folder(cal_dir, &opts).map_err(|e| e.to_string())?;
    let mut messages: Vec<String> = set
        .failures()
        .map(|v| {
            format!(
                "{}: {} — {}",
                v.name,
                v.status.label(),
                v.status.detail(&board)
            )
        })
        .collect();
    let unusable = messages.len();
    let cal = calibrate(&set, &opts).map_err(|e| e.to_string())?;
    // Outlier views dropped by the rejection rule are notes, not failures.
    for d in &cal.dropped {
        messages.push(format!(
            "{}: dropped as an outlier view ({:.3} px > threshold {:.3} px, round {})",
            d.name, d.rms_px, d.threshold_px, d.round
        ));
    }
    let source = cal_dir.display().to_string();
    let o = crate::camera::outputs::OutputSet::new(&cal, &set, &opts, &source, None)
        .map_err(|e| e.to_string())?;
    let files: Vec<(&str, String)> = vec![
        ("camera.yml", to_opencv_yaml(&o.file)),
        ("report.md", o.report_md),
        ("views.csv", o.views_csv),
        ("per-view.svg", o.per_view_svg),
        ("coverage.svg", o.coverage_svg),
        (
            crate::camera::report::FINDINGS_FILE,
            crate::camera::report::Findings::of(&cal).to_json(),
        ),
    ];
    for (name, text) in &files {
        out.write(name, text.as_bytes())
            .map_err(|e| e.to_string())?;
    }
    // The residual picture of every view and the projection-uncertainty map.
    let (pictures, no_map) = plots::picture_files(&cal, &set).map_err(|e| e.to_string())?;
    for (name, text) in &pictures {
        out.write(&format!("plots/{name}"), text.as_bytes())
            .map_err(|e| e.to_string())?;
    }
    if let Some(why) = no_map {
        messages.push(format!("no projection-uncertainty map: {why}"));
    }
    // What `calibrate` warns about (a sub-pixel window wider than half the corner spacing, an
    // uncertain focal length, halves that disagree) is listed with the stage; the measurement
    // checks each frame's pattern fit against the calibration on its own, so only unusable
    // views make the stage partial.
    messages.extend(cal.warnings.iter().map(|w| format!("warning: {w}")));
    messages.push(cal.summary_line());
    Ok((
        if unusable == 0 {
            StageStatus::Ok
        } else {
            StageStatus::Partial
        },
        messages,
    ))
}

/// The measure stage's body for one dataset.
fn measure_body(
    ds_dir: &Path,
    camera: Option<(&CameraModel, &Path)>,
    settings: &MeasureSettings,
    keep_overlays: usize,
    out: &OutDir,
    progress: &dyn Progress,
) -> Result<(StageStatus, Vec<String>), SessionError> {
    let read = |p: &Path| -> Result<CameraModel, String> {
        match camera {
            Some((c, _)) => Ok(*c),
            None => read_calibration(p)
                .map(|f| f.camera)
                .map_err(|e| e.to_string()),
        }
    };
    let (ds, problems) = check(ds_dir, read);
    let mut messages: Vec<String> = problems.iter().map(|p| p.to_string()).collect();
    let mut own_differs = false;
    let ds = ds.map(|mut ds| {
        if let Some((session_camera, session_file)) = camera {
            if let Some(m) = own_calibration_differs(&ds, session_camera, session_file) {
                messages.push(m);
                own_differs = true;
            }
            // Messages about the calibration name the file the frames are measured with.
            ds.rig.calibration = session_file.to_path_buf();
        }
        ds
    });
    let Some(ds) = ds else {
        if messages.is_empty() {
            messages.push(format!("{}: dataset cannot be measured", ds_dir.display()));
        }
        return Err(messages.join("; ").into());
    };
    if ds.frames.is_empty() {
        messages.push(format!(
            "{}: empty dataset: no frame to measure",
            ds_dir.display()
        ));
        return Err(messages.join("; ").into());
    }
    let tick = || progress.tick();
    let outcome = crate::measure::run_keeping_overlays(
        &ds,
        &problems,
        settings,
        out,
        &tick,
        Some(keep_overlays),
    )
    .map_err(|e| format!("{}: {e}", ds_dir.display()))?;
    for p in outcome.problems.iter().skip(problems.len()) {
        messages.push(p.to_string());
    }
    if outcome.failed_frames > 0 || outcome.failed_joints > 0 || outcome.warning_joints > 0 {
        messages.push(format!(
            "{} of {} frames failed, {} joint(s) failed, {} flagged (angles.csv lists each with its reason)",
            outcome.failed_frames, outcome.frames, outcome.failed_joints, outcome.warning_joints
        ));
    }
    Ok((
        if outcome.partial || own_differs {
            StageStatus::Partial
        } else {
            StageStatus::Ok
        },
        messages,
    ))
}

/// Largest difference (px, after the best small rotation, which a pattern's pose absorbs)
/// between a dataset's own calibration and the session's over the central
/// [`CENTRAL_SHARE`] of the image before the dataset is flagged as measured with another
/// camera's calibration. Over the quick default session, calibrations of its camera from five
/// of its six photos differ from the six-photo one by 0.04–0.47 px there (by up to 3.4 px in
/// the image's corners, where the distortion is extrapolated); a k₁ off by 0.04 gives 1.6 px
/// and biased a 6 mm joint's angle by up to 0.09° (7σ).
const OWN_CALIBRATION_LIMIT_PX: f64 = 1.0;

/// The share of the image's width and height (centred) over which a dataset's own calibration
/// is compared with the session's.
const CENTRAL_SHARE: f64 = 0.7;

/// A warning when the calibration file `ds`'s rig.toml names can be read and differs from the
/// session's by more than [`OWN_CALIBRATION_LIMIT_PX`]: the dataset is measured with the
/// session's, which may not be its camera.
fn own_calibration_differs(
    ds: &crate::dataset::Dataset,
    session: &CameraModel,
    session_file: &Path,
) -> Option<String> {
    let own = read_calibration(&ds.rig.calibration).ok()?.camera;
    let size_differs = (own.width_px, own.height_px) != (session.width_px, session.height_px);
    // The central part of the image, where a bench's pattern and module lie: the corners are
    // where two calibrations of one camera differ most (distortion extrapolated beyond the
    // views), by several pixels, without a consequence for the measurement.
    let (w, h) = (session.width_px as f64, session.height_px as f64);
    let central = |p: nalgebra::Point2<f64>| {
        (p.x - 0.5 * w).abs() <= 0.5 * CENTRAL_SHARE * w
            && (p.y - 0.5 * h).abs() <= 0.5 * CENTRAL_SHARE * h
    };
    let d = crate::camera::compare::projection_difference_split(&own, session, 32, 18, &central);
    let max_px = d.as_ref().map_or(f64::INFINITY, |d| d.0.max_px);

    if !size_differs && max_px <= OWN_CALIBRATION_LIMIT_PX {
        return None;
    }
    let how = if size_differs {
        format!(
            "is for {}×{} px, the session's for {}×{} px",
            own.width_px, own.height_px, session.width_px, session.height_px
        )
    } else {
        format!(
            "differs from the session's by up to {max_px:.2} px over the central {:.0} % of the image",
            100.0 * CENTRAL_SHARE
        )
    };
    Some(format!(
        "{}: camera.calibration {} {how} ({}); the frames are measured with the session's — if this dataset was photographed with another camera, lens or zoom, measure it on its own (`tendon-bench measure`) or give it a session of its own",
        ds.root.join("rig.toml").display(),
        ds.rig.calibration.display(),
        session_file.display()
    ))
}

/// Keeps the first `keep` overlay pictures (by name) and removes the rest: a few examples are
/// what a report needs, and a full set of 1280×720 PNGs is ~1 MB per frame.
fn keep_first_overlays(out: &OutDir, keep: usize) {
    let Ok(dir) = out.sub("overlays") else {
        return;
    };
    let mut names = crate::output::guard::walk_files(&dir.dir());
    names.sort_by_key(|a| super::spec::natural_key(a));
    let kept: std::collections::BTreeSet<String> = names.into_iter().take(keep).collect();
    dir.remove_own_where(|name| kept.contains(name));
}

/// One measured dataset's result file as the input of a model stage.
#[derive(Debug, Clone, PartialEq)]
pub struct StageInput {
    /// The dataset's name in the session.
    pub name: String,
    /// Its angles.csv (single modules) or summary.csv (multi-joint modules).
    pub path: PathBuf,
    /// The dataset's joint length (mm).
    pub length_mm: f64,
    /// The module geometry of its rig.toml (`[module]`): the geometry measured is the one
    /// modelled.
    pub module: ModuleDimensions,
}

fn stage_inputs(o: &SessionOutcome, single: bool) -> Vec<StageInput> {
    o.datasets
        .iter()
        .filter(|d| (d.joints() == 1) == single && d.joints() >= 1)
        .filter(|d| o.stages[d.stage].status() != StageStatus::Failed)
        .filter_map(|d| {
            let length_mm = d.length_mm()?;
            let file = if single { "angles.csv" } else { "summary.csv" };
            Some(StageInput {
                name: d.name.clone(),
                path: o.stages[d.stage].dir.join(file),
                length_mm,
                module: d
                    .rig
                    .as_ref()
                    .map(|r| ModuleDimensions::from(&r.module))
                    .unwrap_or_default(),
            })
        })
        .collect()
}

/// Single-module points from the measured datasets (joints = 1).
pub fn single_inputs(o: &SessionOutcome) -> Vec<StageInput> {
    stage_inputs(o, true)
}

/// Multi-joint summaries from the measured datasets (joints ≥ 2, one joint length).
pub fn multi_inputs(o: &SessionOutcome) -> Vec<StageInput> {
    stage_inputs(o, false)
}

/// The inversion settings for `inputs`: their module when they all share one, else Table 2.2's
/// (each point and table carries its own geometry either way).
pub fn module_spec(inputs: &[&StageInput]) -> InversionModel {
    match inputs.first() {
        Some(first) if inputs.iter().all(|i| i.module == first.module) => {
            InversionModel::with_module(first.module)
        }
        _ => InversionModel::default(),
    }
}

/// The `inputs` not left out (see [`load_single`] and [`load_multi`]'s notes).
fn used_inputs<'a>(inputs: &'a [StageInput], notes: &[String]) -> Vec<&'a StageInput> {
    inputs
        .iter()
        .filter(|i| {
            let left_out = format!("dataset {} left out: ", i.name);
            !notes.iter().any(|m| m.starts_with(&left_out))
        })
        .collect()
}

/// The names of `inputs` not left out.
fn used_names<'a>(inputs: &'a [StageInput], notes: &[String]) -> Vec<&'a str> {
    used_inputs(inputs, notes)
        .into_iter()
        .map(|i| i.name.as_str())
        .collect()
}

/// Reads the single-module points of `inputs` (failed rows skipped and listed), each with its
/// dataset's module geometry. A dataset whose table cannot be used (every joint failed) is left
/// out with a note, so that one bad dataset does not stop the fit of the others; an error only
/// when no dataset gives a point.
pub fn load_single(inputs: &[StageInput]) -> Result<(Vec<SinglePoint>, Vec<String>), SessionError> {
    let mut pts = Vec::new();
    let mut skipped = Vec::new();
    let mut errors = Vec::new();
    for i in inputs {
        match read_single(&i.path, Some(i.length_mm)) {
            Ok((mut v, s)) => {
                set_module(&mut v, i.module);
                pts.extend(v);
                skipped.extend(s);
            }
            Err(e) => errors.push(format!("dataset {} left out: {e}", i.name)),
        }
    }
    if pts.is_empty() && !errors.is_empty() {
        return Err(errors.join("; ").into());
    }
    skipped.extend(errors);
    Ok((pts, skipped))
}

/// Reads the multi-joint tables of `inputs`, named after their datasets, each with its dataset's
/// module geometry. Missing cells (a case whose frames failed) are skipped, each with a note.
pub fn load_multi(
    inputs: &[StageInput],
) -> Result<(Vec<MultiJointTable>, Vec<String>), SessionError> {
    let mut tables = Vec::new();
    let mut notes = Vec::new();
    for i in inputs {
        // A table with no complete row (every frame of a case failed) is left out with a note.
        match read_multi_noted(&i.path, Some(i.length_mm)) {
            Ok((mut t, n)) => {
                t.name = i.name.clone();
                tables.push(t.with_module(i.module));
                notes.extend(n);
            }
            Err(e) => notes.push(format!("dataset {} left out: {e}", i.name)),
        }
    }
    Ok((tables, notes))
}

/// The inputs of a model stage: each dataset's result file (by content) and what its rig.toml
/// says the models need besides the angles (the joint length and the `[module]` geometry), so
/// that editing rig.toml's geometry runs fit-modulus and validate again.
fn inputs_of(files: &[StageInput]) -> BTreeMap<String, String> {
    let mut inputs = BTreeMap::new();
    for i in files {
        let key = format!(
            "{}/{}",
            i.name,
            i.path
                .file_name()
                .map(|f| f.to_string_lossy())
                .unwrap_or_default()
        );
        inputs.insert(key, file_sha256(&i.path).unwrap_or_default());
        inputs.insert(
            format!("{}/rig.toml: length and [module]", i.name),
            format!("length_mm {:?}, {:?}", i.length_mm, i.module),
        );
    }
    inputs
}

/// Opens `--out` through the output guard, with the session folder (and, once known, its
/// datasets) as inputs.
fn open_out(opts: &RunOptions, inputs: &[&Path]) -> Result<OutDir, SessionError> {
    OutDir::open(&opts.out, inputs, "run", Policy::Resume, opts.force).map_err(|e| {
        match (&e, &opts.session) {
            (crate::output::GuardError::InsideInput { input, .. }, Some(s)) if input == s => {
                SessionError::Input {
                    path: opts.out.clone(),
                    message: format!(
                        "--out lies inside the session folder {}: tendon-bench never writes into its inputs",
                        s.display()
                    ),
                }
            }
            _ => e.into(),
        }
    })
}

/// The default session, rendered into `<out>/session` (stage `synth`).
fn default_session(
    opts: &RunOptions,
    out: &OutDir,
    progress: &dyn Progress,
    stages: &mut Vec<StageOutcome>,
) -> Result<PathBuf, SessionError> {
    let p = DefaultParams::new(opts.default_scale);
    let dir = out.sub("session")?;
    let fp = fingerprint(&p)?;
    let n_parts = 1 + super::default::default_datasets(&p)?.len() as u64;
    let st = run_stage(
        "synth",
        &dir,
        BTreeMap::new(),
        serde_json::json!({ "params": json(&p), "fingerprint": fp }),
        opts.force,
        progress,
        n_parts,
        |d| {
            write_default_session(&p, d, &|_| progress.tick())?;
            Ok((StageStatus::Ok, vec![]))
        },
    );
    if st.status() == StageStatus::Failed {
        let msg = st.record.messages.join("; ");
        return Err(format!("rendering the default session failed: {msg}").into());
    }
    stages.push(st);
    Ok(dir.dir())
}

/// The session's datasets. With `out` (the resolved output folder), entries whose folder
/// overlaps it are refused (named with their line) — a run never writes into its inputs.
fn usable_datasets(
    spec: &SessionSpec,
    session_dir: &Path,
    out: Option<&Path>,
    problems: &mut Vec<String>,
) -> Vec<DatasetEntry> {
    let (entries, refused) = match spec.dataset_dirs(session_dir) {
        Ok(x) => x,
        Err(e) => {
            problems.push(e.to_string());
            return vec![];
        }
    };
    problems.extend(refused.iter().map(|e| e.to_string()));
    let Some(root) = out else {
        return entries;
    };
    entries
        .into_iter()
        .filter(|e| {
            let r = crate::output::guard::resolve(&e.dir).unwrap_or_else(|_| e.dir.clone());
            let overlaps = r.starts_with(root) || root.starts_with(&r);
            if overlaps {
                problems.push(format!(
                    "{}{}: invalid parameter datasets = {:?}: its folder {} overlaps the output folder {}; tendon-bench never writes into its inputs",
                    spec.source.as_deref().unwrap_or(Path::new(super::spec::SESSION_FILE)).display(),
                    e.line.map(|l| format!(":{l}")).unwrap_or_default(),
                    e.name,
                    r.display(),
                    root.display()
                ));
            }
            !overlaps
        })
        .collect()
}

/// One stage of the main job as a value: its name, the folder it writes, the inputs and
/// settings its run record is checked against, the outputs it promises and the function that
/// writes them. [`run_session`] plans each stage from what the stages before it wrote
/// ([`PLAN`]) and runs it through [`run_stage`].
pub struct Stage<'a> {
    /// The stage's name (`calibrate`, `measure/<dataset>`, …).
    pub name: String,
    /// The folder it writes.
    pub dir: OutDir,
    /// Its inputs: file key → SHA-256.
    pub inputs: BTreeMap<String, String>,
    /// Its settings, recorded and compared on a re-run.
    pub settings: serde_json::Value,
    /// The files a successful (ok) run has written; a missing one fails the stage.
    pub outputs: &'static [&'static str],
    /// Items for the progress bar.
    pub parts: u64,
    /// Writes the outputs into the folder; returns the status with messages, or why it failed.
    pub run: StageBody<'a>,
}

/// A stage's run function.
pub type StageBody<'a> =
    Box<dyn FnOnce(&OutDir) -> Result<(StageStatus, Vec<String>), SessionError> + 'a>;

/// Plans the stages of one step from the session so far (the stages before it have run).
pub type Planner =
    for<'a> fn(&'a SessionOutcome, &'a dyn Progress) -> Result<Vec<Stage<'a>>, SessionError>;

/// The main job after the session is resolved, in order. Each step reads only what the steps
/// before it wrote into their stage folders.
pub const PLAN: [(&str, Planner); 5] = [
    ("calibrate", calibrate_stage),
    ("measure", measure_stages),
    ("fit-modulus", fit_modulus_stage),
    ("validate", validate_stage),
    ("reproduce", reproduce_stage),
];

impl Stage<'_> {
    /// Runs the stage (or skips it when its record is current), then checks its promised
    /// outputs.
    pub fn execute(self, force: bool, progress: &dyn Progress) -> StageOutcome {
        let outputs = self.outputs;
        let run = self.run;
        run_stage(
            &self.name,
            &self.dir,
            self.inputs,
            self.settings,
            force,
            progress,
            self.parts,
            move |d| {
                let (status, messages) = run(d)?;
                if status == StageStatus::Ok {
                    if let Some(f) = outputs.iter().find(|f| !d.dir().join(f).is_file()) {
                        return Err(format!(
                            "{}: the stage did not write {f}",
                            d.shown().display()
                        )
                        .into());
                    }
                }
                Ok((status, messages))
            },
        )
    }
}

/// Runs a whole session. `Err` only for problems that stop everything (an unusable --out or
/// session folder); everything else is reported in the outcome.
pub fn run_session(
    opts: &RunOptions,
    progress: &dyn Progress,
) -> Result<SessionOutcome, SessionError> {
    let started = Instant::now();
    let mut outcome = resolve_session(opts, progress)?;
    remove_stale_measurements(&outcome);
    for (_, plan) in PLAN {
        let done: Vec<StageOutcome> = plan(&outcome, progress)?
            .into_iter()
            .map(|s| s.execute(opts.force, progress))
            .collect();
        for st in done {
            if let Some(d) = outcome
                .datasets
                .iter_mut()
                .find(|d| st.name == format!("measure/{}", d.name))
            {
                d.stage = outcome.stages.len();
            }
            outcome.stages.push(st);
        }
    }
    outcome.seconds = started.elapsed().as_secs_f64();
    Ok(outcome)
}

/// Removes what earlier runs wrote under `measure/<name>` for a dataset that is no longer in
/// the session (only the files the tool wrote, by the output folder's journal; a foreign file
/// and its folder stay), so that the output folder holds only this session's results.
fn remove_stale_measurements(o: &SessionOutcome) {
    let measure = o.out_dir.dir().join("measure");
    let Ok(entries) = std::fs::read_dir(&measure) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let current = o.datasets.iter().any(|d| d.name == name);
        if current || !e.path().is_dir() {
            continue;
        }
        if let Ok(dir) = o.out_dir.sub(&format!("measure/{name}")) {
            dir.retire();
        }
    }
}

/// The session folder, its spec and datasets, and the output folder: the given session, or the
/// default one rendered into `<out>/session` (stage `synth`, which must run before the session
/// can be read). Nothing of the main job has run yet.
fn resolve_session(
    opts: &RunOptions,
    progress: &dyn Progress,
) -> Result<SessionOutcome, SessionError> {
    if let Some(s) = &opts.session {
        if !s.is_dir() {
            return Err(SessionError::Input {
                path: s.clone(),
                message: "no such session folder".into(),
            });
        }
    }
    let mut stages = Vec::new();
    let mut problems = Vec::new();
    let read_spec = |dir: &Path, problems: &mut Vec<String>| match SessionSpec::read(dir) {
        Ok(s) => s,
        Err(e) => {
            problems.push(e.to_string());
            SessionSpec::default()
        }
    };
    let (out, session_dir, synthetic_default, spec, dirs) = match &opts.session {
        Some(session_dir) => {
            let spec = read_spec(session_dir, &mut problems);
            let root = crate::output::guard::resolve(&opts.out)?;
            let dirs = usable_datasets(&spec, session_dir, Some(&root), &mut problems);
            let cal_dir = spec.calibration_dir(session_dir);
            // The calibration folder and the datasets may lie outside the session: inputs too.
            let mut inputs: Vec<&Path> = vec![session_dir, &cal_dir];
            inputs.extend(dirs.iter().map(|d| d.dir.as_path()));
            let out = open_out(opts, &inputs)?;
            (out, session_dir.clone(), false, spec, dirs)
        }
        None => {
            let out = open_out(opts, &[])?;
            let dir = default_session(opts, &out, progress, &mut stages)?;
            let spec = read_spec(&dir, &mut problems);
            let dirs = usable_datasets(&spec, &dir, None, &mut problems);
            (out, dir, true, spec, dirs)
        }
    };
    if dirs.is_empty() {
        problems.push(format!("{}: no dataset folder", session_dir.display()));
    }
    // Each dataset's measure stage index is set when that stage has run.
    let datasets = dirs
        .into_iter()
        .map(|DatasetEntry { name, dir, .. }| {
            let rig = std::fs::read_to_string(dir.join("rig.toml"))
                .ok()
                .and_then(|t| parse_rig(&dir.join("rig.toml"), &t).0);
            DatasetOutcome {
                name,
                dir,
                rig,
                stage: usize::MAX,
            }
        })
        .collect();
    Ok(SessionOutcome {
        session_dir,
        out: opts.out.clone(),
        out_dir: out,
        synthetic_default,
        spec,
        stages,
        datasets,
        problems,
        seconds: 0.0,
    })
}

/// The calibrate stage: the session's calibration photos → camera.yml and its report.
fn calibrate_stage<'a>(
    o: &'a SessionOutcome,
    progress: &'a dyn Progress,
) -> Result<Vec<Stage<'a>>, SessionError> {
    let spec = &o.spec;
    let session_dir = &o.session_dir;
    let cal_dir = spec.calibration_dir(session_dir);
    Ok(vec![Stage {
        name: "calibrate".into(),
        dir: o.out_dir.sub("calibrate")?,
        inputs: hash_tree(&cal_dir, "calibration"),
        settings: json(&spec.calibration),
        outputs: &["camera.yml"],
        parts: 1,
        run: Box::new(move |out| {
            let Some(c) = &spec.calibration else {
                return Err(format!(
                    "{}: no [calibration] section (board, square_mm): each dataset is measured with its rig's own calibration file",
                    session_dir.join(super::spec::SESSION_FILE).display()
                ).into());
            };
            if !cal_dir.is_dir() {
                return Err(format!(
                    "{}: no calibration photos (folder missing): each dataset is measured with its rig's own calibration file",
                    cal_dir.display()
                ).into());
            }
            let board = BoardGeometry::parse(&c.board, c.square_mm).map_err(|e| e.to_string())?;
            let r = calibrate_body(&cal_dir, board, c.max_rms_px, out);
            progress.tick();
            r.map_err(|e| {
                format!("{e}: each dataset is measured with its rig's own calibration file").into()
            })
        }),
    }])
}

/// One measure stage per dataset, with the session's camera when calibrate succeeded.
fn measure_stages<'a>(
    o: &'a SessionOutcome,
    progress: &'a dyn Progress,
) -> Result<Vec<Stage<'a>>, SessionError> {
    let spec = &o.spec;
    let camera_file = o
        .stage("calibrate")
        .map(|s| s.dir.join("camera.yml"))
        .unwrap_or_default();
    let camera: Option<CameraModel> = match o.stage("calibrate") {
        Some(s) if s.status() != StageStatus::Failed => {
            read_calibration(&camera_file).ok().map(|f| f.camera)
        }
        _ => None,
    };
    // A session that asked for a calibration ([calibration] given) whose calibrate stage
    // failed: each dataset falls back to its rig's own file, and says so.
    let fallback: Option<String> = match o.stage("calibrate") {
        Some(s) if s.status() == StageStatus::Failed && spec.calibration.is_some() => Some(format!(
            "the session's calibration failed ({}): measured with the calibration file rig.toml names instead",
            s.record.messages.first().map(String::as_str).unwrap_or("see the calibrate stage")
        )),
        _ => None,
    };
    let settings = MeasureSettings {
        method: spec.measure.method,
        overlays: spec.measure.overlays > 0,
        vertebrae: spec.measure.vertebrae,
        ..MeasureSettings::default()
    };
    let camera_input = camera
        .as_ref()
        .map(|_| file_sha256(&camera_file).unwrap_or_default());
    let mut stages = Vec::new();
    for d in &o.datasets {
        let (name, dir) = (&d.name, &d.dir);
        let frames = std::fs::read_to_string(dir.join("manifest.csv"))
            .map(|t| t.lines().count().saturating_sub(1) as u64)
            .unwrap_or(0);
        let mut inputs = hash_tree(dir, name);
        if let Some(h) = &camera_input {
            inputs.insert("calibrate/camera.yml".into(), h.clone());
        }
        // The calibration file rig.toml names may lie outside the dataset folder (one file
        // shared by a lab's datasets): its content is an input wherever it is.
        if let Some(cal) = d.rig.as_ref().map(|r| &r.calibration) {
            // Keyed without the path, which moves with a copied session; the content is what
            // the angles depend on.
            inputs.insert(
                format!("{name}/rig.toml: camera.calibration"),
                file_sha256(cal).unwrap_or_default(),
            );
        }
        let settings = settings.clone();
        let camera_file = camera_file.clone();
        let fallback = fallback.clone();
        stages.push(Stage {
            name: format!("measure/{name}"),
            dir: o.out_dir.sub(&format!("measure/{name}"))?,
            inputs,
            settings: serde_json::json!({
                "method": settings.method.name(),
                "overlays": spec.measure.overlays,
                "vertebrae": settings.vertebrae,
                "pattern_per_frame": settings.pattern_per_frame,
                "denoise_sigma_px": settings.denoise_sigma_px,
                "camera": if camera.is_some() { "session calibration" } else { "rig.toml calibration file" },
            }),
            outputs: &["angles.csv", "summary.csv"],
            parts: frames,
            run: Box::new(move |out| {
                if !dir.is_dir() {
                    return Err(format!("{}: no such dataset folder", dir.display()).into());
                }
                if crate::dataset::list_frames(dir).is_empty()
                    && !dir.join("rig.toml").exists()
                    && !dir.join("manifest.csv").exists()
                {
                    return Err(format!(
                        "{}: empty dataset (no rig.toml, manifest.csv or frames)",
                        dir.display()
                    ).into());
                }
                // Only the overlays kept are drawn (`keep_first_overlays` then finds nothing
                // more to remove).
                let r = measure_body(
                    dir,
                    camera.as_ref().map(|c| (c, camera_file.as_path())),
                    &settings,
                    spec.measure.overlays,
                    out,
                    progress,
                )
                .map(|(status, mut messages)| match &fallback {
                    Some(note) => {
                        messages.insert(0, note.clone());
                        (StageStatus::Partial, messages)
                    }
                    None => (status, messages),
                });
                keep_first_overlays(out, spec.measure.overlays);
                r
            }),
        });
    }
    Ok(stages)
}

/// The fit-modulus stage: the Eq 4.5 surface from the single-module datasets.
fn fit_modulus_stage<'a>(
    outcome: &'a SessionOutcome,
    progress: &'a dyn Progress,
) -> Result<Vec<Stage<'a>>, SessionError> {
    let spec = &outcome.spec;
    let singles = single_inputs(outcome);

    Ok(vec![Stage {
        name: "fit-modulus".into(),
        dir: outcome.out_dir.sub("fit-modulus")?,
        inputs: inputs_of(&singles),
        settings: json(&spec.fit),
        outputs: &[CURVES_FILE],
        parts: 1,
        run: Box::new(move |out| {
            if singles.is_empty() {
                return Err("no single-module dataset was measured: nothing to fit".into());
            }
            let (pts, skipped) = load_single(&singles)?;
            // The shared model of the datasets used (one left out has no say in it).
            let mspec = module_spec(&used_inputs(&singles, &skipped));
            let r = crate::modulus::report::fit_modulus(
                &average_cases(&pts),
                &spec.fit.exclude_length_mm,
                None,
                &mspec,
            )
            .map_err(|e| e.to_string())?;
            let names = used_names(&singles, &skipped);
            let rendered =
                crate::modulus::report::render(&r, &names.join(", "), &skipped, Format::Markdown);
            write_files(out, &rendered.files)?;
            quasi_static_curves(&singles, &r, &mspec)?
                .write(out)
                .map_err(|e| e.to_string())?;
            progress.tick();
            let mut msgs: Vec<String> = r
                .unexplained
                .iter()
                .map(|u| {
                    format!(
                        "L = {} mm, {} N, {}°: {}",
                        u.length_mm, u.tension_n, u.bend_deg, u.reason
                    )
                })
                .collect();
            msgs.extend(r.length_notes.iter().cloned());
            msgs.extend(skipped);
            Ok(ok_unless(msgs))
        }),
    }])
}

/// The quasi-static curve of every single-module dataset with the fitted surface (written to
/// `fit-modulus/curves.json` for the report).
fn quasi_static_curves(
    singles: &[StageInput],
    r: &crate::modulus::report::FitModulusReport,
    mspec: &InversionModel,
) -> Result<CurveSet, SessionError> {
    let mut set = CurveSet::default();
    for input in singles {
        // A dataset left out of the fit (no usable row) gets no curve.
        let Ok((pts, _)) = load_single(std::slice::from_ref(input)) else {
            continue;
        };
        let measured = pts
            .iter()
            .map(|p| p.bend_deg)
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        set.push(curves::quasi_static_curve(
            &input.name,
            input.length_mm,
            &input.module,
            measured,
            r,
            mspec,
        ));
    }
    Ok(set)
}

/// The identified virtual-work model's joint angles at each multi-joint dataset's measured
/// tensions (written to `validate/curves.json` for the report).
fn virtual_work_curves(
    r: &crate::validation::report::ValidateReport,
    tables: &[MultiJointTable],
) -> CurveSet {
    let mut set = CurveSet::default();
    let Some(best) = r.identified.get(r.best) else {
        for t in tables {
            set.omitted.push(curves::OmittedCurve {
                dataset: t.name.clone(),
                joint: 0,
                model: "virtual-work model".into(),
                reason: "no virtual-work variant was identified".into(),
            });
        }
        return set;
    };
    let model = format!("virtual work ({})", best.variant.name);
    let predictions = crate::validation::identify::predictions(best, tables);
    for (t, pred) in tables.iter().zip(predictions) {
        match pred {
            Ok(p) => {
                let tensions: Vec<f64> = t.rows.iter().map(|r| r.tension_n).collect();
                for c in curves::virtual_work_curves(&t.name, &model, &tensions, &p, t.joints) {
                    set.push(c);
                }
            }
            Err(e) => set.omitted.push(curves::OmittedCurve {
                dataset: t.name.clone(),
                joint: 0,
                model: model.clone(),
                reason: format!("the model gave no prediction: {e}"),
            }),
        }
    }
    set
}

/// The validate stage: both models against the measured datasets.
fn validate_stage<'a>(
    outcome: &'a SessionOutcome,
    progress: &'a dyn Progress,
) -> Result<Vec<Stage<'a>>, SessionError> {
    let spec = &outcome.spec;
    let singles = single_inputs(outcome);
    let multis = multi_inputs(outcome);

    let mut vin = inputs_of(&singles);
    vin.extend(inputs_of(&multis));
    Ok(vec![Stage {
        name: "validate".into(),
        dir: outcome.out_dir.sub("validate")?,
        inputs: vin,
        settings: json(&(&spec.fit, &spec.validate)),
        outputs: &[CURVES_FILE],
        parts: 1,
        run: Box::new(move |out| {
            if singles.is_empty() {
                return Err("no single-module dataset was measured: no modulus to validate".into());
            }
            let (pts, mut skipped) = load_single(&singles)?;
            let (tables, notes) = load_multi(&multis)?;
            skipped.extend(notes);
            let mut used = used_inputs(&singles, &skipped);
            used.extend(used_inputs(&multis, &skipped));
            let mspec = module_spec(&used);
            let r = crate::validation::report::validate(
                &average_cases(&pts),
                &spec.fit.exclude_length_mm,
                &tables,
                &mspec,
                spec.validate.bootstrap,
                spec.validate.seed,
            )
            .map_err(|e| e.to_string())?;
            let mut names = used_names(&singles, &skipped);
            names.extend(used_names(&multis, &skipped));
            let rendered =
                crate::validation::report::render(&r, &names.join(", "), Format::Markdown);
            write_files(out, &rendered.files)?;
            virtual_work_curves(&r, &tables)
                .write(out)
                .map_err(|e| e.to_string())?;
            progress.tick();
            let mut msgs = r.failures.clone();
            msgs.extend(skipped);
            if tables.is_empty() {
                msgs.push(if multis.is_empty() {
                    "no multi-joint dataset was measured: the virtual-work model is not compared"
                        .into()
                } else {
                    "no multi-joint table was usable (each left out, as noted): the virtual-work model is not compared".into()
                });
            }
            Ok(ok_unless(msgs))
        }),
    }])
}

/// The reproduce stage: the dissertation's figures recomputed.
fn reproduce_stage<'a>(
    outcome: &'a SessionOutcome,
    progress: &'a dyn Progress,
) -> Result<Vec<Stage<'a>>, SessionError> {
    Ok(vec![Stage {
        name: "reproduce".into(),
        dir: outcome.out_dir.sub("reproduce")?,
        inputs: BTreeMap::new(),
        settings: serde_json::json!({}),
        outputs: &["reproduce.csv", "reproduce.md"],
        parts: 1,
        run: Box::new(move |out| {
            let rows = crate::reproduce::all_rows().map_err(|e| e.to_string())?;
            let t = crate::reproduce::table(&rows);
            out.write("reproduce.csv", t.render(Format::Csv).as_bytes())
                .map_err(|e| e.to_string())?;
            out.write("reproduce.md", t.render(Format::Markdown).as_bytes())
                .map_err(|e| e.to_string())?;
            progress.tick();
            Ok((StageStatus::Ok, vec![]))
        }),
    }])
}
