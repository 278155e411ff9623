//! The stages of a session run, in order: (synth) → calibrate → measure every dataset →
//! fit-modulus → validate → reproduce → report. Each stage runs through [`run_stage`], which
//! skips it when its run record is current.

use super::curves::{self, CurveSet};
use super::default::{fingerprint, write_default_session, DefaultParams, DefaultScale};
use super::error::SessionError;
use super::record::{file_sha256, hash_tree, tool_version, StageRecord, StageStatus};
use super::spec::{DatasetEntry, SessionSpec};
use crate::camera::calibfile::to_opencv_yaml;
use crate::camera::{
    calibrate, detect_folder, plots, read_calibration, report as creport, BoardGeometry,
    CalibrationFile, CalibrationOptions, CameraModel,
};
use crate::dataset::{check, parse_rig, Rig};
use crate::measure::Settings;
use crate::mechanics::ModuleDimensions;
use crate::modulus::data::{
    average_cases, read_multi_noted, read_single, set_module, MultiJointTable, SinglePoint,
};
use crate::modulus::invert::ModuleSpec;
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
    pub out: PathBuf,
    pub default_scale: DefaultScale,
    /// Run every stage even when its record is current.
    pub force: bool,
}

/// Progress callbacks (the binary draws bars; the library draws nothing).
pub trait Progress: Sync {
    /// A stage starts (or is found current) with `total` items.
    fn begin(&self, _stage: &str, _total: u64) {}
    fn tick(&self) {}
    fn end(&self, _outcome: &StageOutcome) {}
}

/// No progress display.
pub struct Silent;
impl Progress for Silent {}

/// One stage's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct StageOutcome {
    pub name: String,
    /// The stage folder (resolved).
    pub dir: PathBuf,
    /// True when the stage's record was current and nothing ran.
    pub skipped: bool,
    pub record: StageRecord,
}

impl StageOutcome {
    pub fn status(&self) -> StageStatus {
        self.record.status
    }
}

/// One dataset of the session.
#[derive(Debug, Clone, Serialize)]
pub struct DatasetOutcome {
    pub name: String,
    pub dir: PathBuf,
    /// The rig, when rig.toml parsed.
    #[serde(skip)]
    pub rig: Option<Rig>,
    /// Index of its measure stage in [`SessionOutcome::stages`].
    pub stage: usize,
}

impl DatasetOutcome {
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
    pub session_dir: PathBuf,
    pub out: PathBuf,
    /// The guarded output folder (every file of the run is written through it).
    #[serde(skip)]
    pub out_dir: OutDir,
    pub synthetic_default: bool,
    #[serde(skip)]
    pub spec: SessionSpec,
    pub stages: Vec<StageOutcome>,
    pub datasets: Vec<DatasetOutcome>,
    /// Problems of the session itself (session.toml, folders).
    pub problems: Vec<String>,
    pub seconds: f64,
}

impl SessionOutcome {
    /// True when any stage failed or was partial, or the session had problems: exit code 3.
    pub fn partial(&self) -> bool {
        !self.problems.is_empty() || self.stages.iter().any(|s| s.status() != StageStatus::Ok)
    }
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
    body: impl FnOnce(&OutDir) -> Result<(StageStatus, Vec<String>), String>,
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
        Err(e) => (StageStatus::Failed, vec![e]),
    };
    let mut record = StageRecord {
        stage: name.into(),
        tool: tool_version(),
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
fn write_files(out: &OutDir, files: &[(String, Vec<u8>)]) -> Result<(), String> {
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
    out: &OutDir,
) -> Result<(StageStatus, Vec<String>), String> {
    let opts = CalibrationOptions::new(board);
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
    let file = CalibrationFile::from_calibration(&cal, &opts);
    let source = cal_dir.display().to_string();
    let files: Vec<(&str, String)> = vec![
        ("camera.yml", to_opencv_yaml(&file)),
        ("report.md", creport::report_markdown(&cal, &set, &source)),
        (
            "views.csv",
            creport::views_table(Some(&cal), &set).render(Format::Csv),
        ),
        (
            "per-view.svg",
            plots::per_view_chart_svg(&cal, &set).map_err(|e| e.to_string())?,
        ),
        (
            "coverage.svg",
            plots::coverage_map_svg(&cal, &set).map_err(|e| e.to_string())?,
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
    camera: Option<&CameraModel>,
    settings: &Settings,
    keep_overlays: usize,
    out: &OutDir,
    progress: &dyn Progress,
) -> Result<(StageStatus, Vec<String>), String> {
    let read = |p: &Path| -> Result<CameraModel, String> {
        match camera {
            Some(c) => Ok(*c),
            None => read_calibration(p)
                .map(|f| f.camera)
                .map_err(|e| e.to_string()),
        }
    };
    let (ds, problems) = check(ds_dir, read);
    let mut messages: Vec<String> = problems.iter().map(|p| p.to_string()).collect();
    let Some(ds) = ds else {
        if messages.is_empty() {
            messages.push(format!("{}: dataset cannot be measured", ds_dir.display()));
        }
        return Err(messages.join("; "));
    };
    if ds.frames.is_empty() {
        messages.push(format!(
            "{}: empty dataset: no frame to measure",
            ds_dir.display()
        ));
        return Err(messages.join("; "));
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
        if outcome.partial {
            StageStatus::Partial
        } else {
            StageStatus::Ok
        },
        messages,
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
pub fn module_spec(inputs: &[&StageInput]) -> ModuleSpec {
    match inputs.first() {
        Some(first) if inputs.iter().all(|i| i.module == first.module) => {
            ModuleSpec::with_module(first.module)
        }
        _ => ModuleSpec::default(),
    }
}

/// Reads the single-module points of `inputs` (failed rows skipped and listed), each with its
/// dataset's module geometry.
pub fn load_single(inputs: &[StageInput]) -> Result<(Vec<SinglePoint>, Vec<String>), String> {
    let mut pts = Vec::new();
    let mut skipped = Vec::new();
    for i in inputs {
        let (mut v, s) = read_single(&i.path, Some(i.length_mm)).map_err(|e| e.to_string())?;
        set_module(&mut v, i.module);
        pts.extend(v);
        skipped.extend(s);
    }
    Ok((pts, skipped))
}

/// Reads the multi-joint tables of `inputs`, named after their datasets, each with its dataset's
/// module geometry. Missing cells (a case whose frames failed) are skipped, each with a note.
pub fn load_multi(inputs: &[StageInput]) -> Result<(Vec<MultiJointTable>, Vec<String>), String> {
    let mut tables = Vec::new();
    let mut notes = Vec::new();
    for i in inputs {
        let (mut t, n) = read_multi_noted(&i.path, Some(i.length_mm)).map_err(|e| e.to_string())?;
        t.name = i.name.clone();
        tables.push(t.with_module(i.module));
        notes.extend(n);
    }
    Ok((tables, notes))
}

fn inputs_of(files: &[StageInput]) -> BTreeMap<String, String> {
    files
        .iter()
        .map(|i| {
            let key = format!(
                "{}/{}",
                i.name,
                i.path
                    .file_name()
                    .map(|f| f.to_string_lossy())
                    .unwrap_or_default()
            );
            (key, file_sha256(&i.path).unwrap_or_default())
        })
        .collect()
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

/// Runs a whole session. `Err` only for problems that stop everything (an unusable --out or
/// session folder); everything else is reported in the outcome.
pub fn run_session(
    opts: &RunOptions,
    progress: &dyn Progress,
) -> Result<SessionOutcome, SessionError> {
    let started = Instant::now();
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
    let cal_dir = spec.calibration_dir(&session_dir);
    // calibrate
    let cal_stage = run_stage(
        "calibrate",
        &out.sub("calibrate").map_err(|e| e.to_string())?,
        hash_tree(&cal_dir, "calibration"),
        json(&spec.calibration),
        opts.force,
        progress,
        1,
        |out| {
            let Some(c) = &spec.calibration else {
                return Err(format!(
                    "{}: no [calibration] section (board, square_mm): each dataset is measured with its rig's own calibration file",
                    session_dir.join(super::spec::SESSION_FILE).display()
                ));
            };
            if !cal_dir.is_dir() {
                return Err(format!(
                    "{}: no calibration photos (folder missing): each dataset is measured with its rig's own calibration file",
                    cal_dir.display()
                ));
            }
            let board = BoardGeometry::parse(&c.board, c.square_mm).map_err(|e| e.to_string())?;
            let r = calibrate_body(&cal_dir, board, out);
            progress.tick();
            r.map_err(|e| {
                format!("{e}: each dataset is measured with its rig's own calibration file")
            })
        },
    );
    let camera_file = cal_stage.dir.join("camera.yml");
    let camera = if cal_stage.status() != StageStatus::Failed {
        read_calibration(&camera_file).ok().map(|f| f.camera)
    } else {
        None
    };
    stages.push(cal_stage);
    // measure
    let mut datasets = Vec::new();
    if dirs.is_empty() {
        problems.push(format!("{}: no dataset folder", session_dir.display()));
    }
    let settings = Settings {
        method: spec.measure.method,
        overlays: spec.measure.overlays > 0,
        ..Settings::default()
    };
    for DatasetEntry { name, dir, .. } in dirs {
        let rig = std::fs::read_to_string(dir.join("rig.toml"))
            .ok()
            .and_then(|t| parse_rig(&dir.join("rig.toml"), &t).0);
        let frames = std::fs::read_to_string(dir.join("manifest.csv"))
            .map(|t| t.lines().count().saturating_sub(1) as u64)
            .unwrap_or(0);
        let mut inputs = hash_tree(&dir, &name);
        if camera.is_some() {
            inputs.insert(
                "calibrate/camera.yml".into(),
                file_sha256(&camera_file).unwrap_or_default(),
            );
        }
        let stage_dir = out
            .sub(&format!("measure/{name}"))
            .map_err(|e| e.to_string())?;
        let st = run_stage(
            &format!("measure/{name}"),
            &stage_dir,
            inputs,
            serde_json::json!({
                "method": settings.method.name(),
                "overlays": spec.measure.overlays,
                "pattern_per_frame": settings.pattern_per_frame,
                "denoise_sigma_px": settings.denoise_sigma_px,
                "camera": if camera.is_some() { "session calibration" } else { "rig.toml calibration file" },
            }),
            opts.force,
            progress,
            frames,
            |out| {
                if !dir.is_dir() {
                    return Err(format!("{}: no such dataset folder", dir.display()));
                }
                if crate::dataset::list_images(&dir).is_empty()
                    && !dir.join("rig.toml").exists()
                    && !dir.join("manifest.csv").exists()
                {
                    return Err(format!(
                        "{}: empty dataset (no rig.toml, manifest.csv or frames)",
                        dir.display()
                    ));
                }
                // Only the overlays kept are drawn (`keep_first_overlays` then finds nothing
                // more to remove).
                let r = measure_body(
                    &dir,
                    camera.as_ref(),
                    &settings,
                    spec.measure.overlays,
                    out,
                    progress,
                );
                keep_first_overlays(out, spec.measure.overlays);
                r
            },
        );
        datasets.push(DatasetOutcome {
            name,
            dir,
            rig,
            stage: stages.len(),
        });
        stages.push(st);
    }
    let mut outcome = SessionOutcome {
        session_dir: session_dir.clone(),
        out: opts.out.clone(),
        out_dir: out.clone(),
        synthetic_default,
        spec: spec.clone(),
        stages,
        datasets,
        problems,
        seconds: 0.0,
    };
    let st = fit_modulus_stage(&outcome, opts, progress)?;
    outcome.stages.push(st);
    let st = validate_stage(&outcome, opts, progress)?;
    outcome.stages.push(st);
    let st = reproduce_stage(&out, opts, progress)?;
    outcome.stages.push(st);
    outcome.seconds = started.elapsed().as_secs_f64();
    Ok(outcome)
}

/// The fit-modulus stage: the Eq 4.5 surface from the single-module datasets.
fn fit_modulus_stage(
    outcome: &SessionOutcome,
    opts: &RunOptions,
    progress: &dyn Progress,
) -> Result<StageOutcome, SessionError> {
    let spec = &outcome.spec;
    let singles = single_inputs(outcome);
    let mspec = module_spec(&singles.iter().collect::<Vec<_>>());
    Ok(run_stage(
        "fit-modulus",
        &outcome
            .out_dir
            .sub("fit-modulus")
            .map_err(|e| e.to_string())?,
        inputs_of(&singles),
        json(&spec.fit),
        opts.force,
        progress,
        1,
        |out| {
            if singles.is_empty() {
                return Err("no single-module dataset was measured: nothing to fit".into());
            }
            let (pts, skipped) = load_single(&singles)?;
            let r = crate::modulus::report::fit_modulus(
                &average_cases(&pts),
                &spec.fit.exclude_length_mm,
                None,
                &mspec,
            )
            .map_err(|e| e.to_string())?;
            let names: Vec<&str> = singles.iter().map(|s| s.name.as_str()).collect();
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
            msgs.extend(skipped);
            Ok(ok_unless(msgs))
        },
    ))
}

/// The quasi-static curve of every single-module dataset with the fitted surface (written to
/// `fit-modulus/curves.json` for the report).
fn quasi_static_curves(
    singles: &[StageInput],
    r: &crate::modulus::report::FitModulusReport,
    mspec: &ModuleSpec,
) -> Result<CurveSet, String> {
    let mut set = CurveSet::default();
    for input in singles {
        let (pts, _) = load_single(std::slice::from_ref(input))?;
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
fn validate_stage(
    outcome: &SessionOutcome,
    opts: &RunOptions,
    progress: &dyn Progress,
) -> Result<StageOutcome, SessionError> {
    let spec = &outcome.spec;
    let singles = single_inputs(outcome);
    let multis = multi_inputs(outcome);
    let mspec = module_spec(&singles.iter().chain(&multis).collect::<Vec<_>>());
    let mut vin = inputs_of(&singles);
    vin.extend(inputs_of(&multis));
    Ok(run_stage(
        "validate",
        &outcome.out_dir.sub("validate").map_err(|e| e.to_string())?,
        vin,
        json(&(&spec.fit, &spec.validate)),
        opts.force,
        progress,
        1,
        |out| {
            if singles.is_empty() {
                return Err("no single-module dataset was measured: no modulus to validate".into());
            }
            let (pts, mut skipped) = load_single(&singles)?;
            let (tables, notes) = load_multi(&multis)?;
            skipped.extend(notes);
            let r = crate::validation::report::validate(
                &average_cases(&pts),
                &spec.fit.exclude_length_mm,
                &tables,
                &mspec,
                spec.validate.bootstrap,
                spec.validate.seed,
            )
            .map_err(|e| e.to_string())?;
            let names: Vec<&str> = singles
                .iter()
                .chain(&multis)
                .map(|s| s.name.as_str())
                .collect();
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
                msgs.push(
                    "no multi-joint dataset was measured: the virtual-work model is not compared"
                        .into(),
                );
            }
            Ok(ok_unless(msgs))
        },
    ))
}

/// The reproduce stage: the dissertation's figures recomputed.
fn reproduce_stage(
    out: &OutDir,
    opts: &RunOptions,
    progress: &dyn Progress,
) -> Result<StageOutcome, SessionError> {
    Ok(run_stage(
        "reproduce",
        &out.sub("reproduce").map_err(|e| e.to_string())?,
        BTreeMap::new(),
        serde_json::json!({}),
        opts.force,
        progress,
        1,
        |out| {
            let rows = crate::reproduce::all_rows().map_err(|e| e.to_string())?;
            let t = crate::reproduce::table(&rows);
            out.write("reproduce.csv", t.render(Format::Csv).as_bytes())
                .map_err(|e| e.to_string())?;
            out.write("reproduce.md", t.render(Format::Markdown).as_bytes())
                .map_err(|e| e.to_string())?;
            progress.tick();
            Ok((StageStatus::Ok, vec![]))
        },
    ))
}
