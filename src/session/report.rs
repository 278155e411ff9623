//! The session report (`report.html`, `report.md`): built only from what the stages wrote to
//! disk — their CSV tables, plots and the model curves of `fit-modulus/curves.json` and
//! `validate/curves.json` ([`super::curves`]) — so a re-run that skips every stage reports the
//! same, and nothing is re-fitted here.

use super::curves::{CurvePoint, CurveSet, ModelCurve, OmittedCurve, CURVES_FILE};
use super::pipeline::SessionOutcome;
use super::record::StageStatus;
use crate::camera::read_calibration;
use crate::measure::angles::AngleRow;
use crate::output::{Cell, Table};
use crate::plot::{Chart, Series};
use crate::report::{AlertLevel, Block, Document, Section};
use crate::synth::truth::truth_errors;
use std::collections::BTreeMap;
use std::path::Path;

/// Reads a table file of a stage as a report table (every cell as text). `max_rows`
/// truncates, with a note.
pub fn csv_table(path: &Path, title: &str, max_rows: usize) -> Option<Table> {
    let file = crate::output::TableText::read(path)?;
    let h: Vec<&str> = file.header.iter().map(String::as_str).collect();
    let mut t = Table::new(title, &h);
    let n = file.rows.len();
    for rec in file.rows.into_iter().take(max_rows) {
        t.push(rec.into_iter().map(Cell::text).collect());
    }
    if n > max_rows {
        t.title = format!(
            "{title} (first {max_rows} of {n} rows; all in {})",
            path.display()
        );
    }
    Some(t)
}

/// Reads `angles.csv` through its owner; a missing or unreadable file reads as no rows (the
/// report shows what exists).
pub fn read_angles(path: &Path) -> Vec<AngleRow> {
    crate::measure::angles::read(path).unwrap_or_default()
}

/// True bend angle per (frame, joint) from a synthetic dataset's `truth.csv`, through its
/// owner; empty for a lab dataset.
pub fn read_truth(path: &Path) -> BTreeMap<(String, usize), f64> {
    crate::synth::truth::read(path)
        .map(|rows| crate::synth::truth::bend_by_frame_joint(&rows))
        .unwrap_or_default()
}

fn read_text(p: &Path) -> Option<String> {
    std::fs::read_to_string(p).ok()
}

/// A smaller copy of an overlay picture for the page (PNG, at most `max_w` wide).
fn thumbnail(path: &Path, max_w: u32) -> Option<Vec<u8>> {
    let img = image::open(path).ok()?.to_rgb8();
    let img = if img.width() > max_w {
        let h = (img.height() as f64 * max_w as f64 / img.width() as f64).round() as u32;
        image::imageops::resize(&img, max_w, h.max(1), image::imageops::FilterType::Triangle)
    } else {
        img
    };
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .ok()?;
    Some(png)
}

fn f(v: f64, d: usize) -> String {
    if v.is_finite() {
        format!("{v:.d$}")
    } else {
        "–".into()
    }
}

/// Builds the report document: one function per section, each reading what its stage wrote.
pub fn build_report(o: &SessionOutcome) -> Document {
    let title = o
        .spec
        .title
        .clone()
        .unwrap_or_else(|| format!("Bench session {}", o.session_dir.display()));
    let mut doc = Document::new(
        format!("tendon-bench report — {title}"),
        format!(
            "{} · session {} · outputs {}",
            super::record::tool_version(),
            o.session_dir.display(),
            o.out.display()
        ),
    );
    doc.sections.push(run_summary_section(o));
    let curves = StageCurves::read(o);
    let mut problems = problems_section(o);
    for p in &curves.problems {
        problems.alert(AlertLevel::Warning, p.clone());
    }
    problems_verdict(&mut problems, o);
    doc.sections.push(problems);
    doc.sections.push(inputs_section(o));
    calibration_section(&mut doc, o);
    let mut truth_table = Table::new(
        "Bend-angle error against ground truth (synthetic datasets; failed joints left out)",
        &[
            "dataset",
            "joint measurements",
            "RMS (°)",
            "bias (°)",
            "max |error| (°)",
            "kasa RMS (°)",
            "kasa bias (°)",
        ],
    );
    let mut datasets = Vec::new();
    for d in &o.datasets {
        datasets.push(dataset_section(o, d, &curves, &mut truth_table));
    }
    if !truth_table.rows.is_empty() {
        let mut s = Section::new("Measurement accuracy");
        accuracy_verdict(&mut s, &truth_table);
        s.text("Per dataset, the measured bend angles against the angles the frames were rendered with.");
        s.table(truth_table);
        doc.sections.push(s);
    }
    doc.sections.extend(datasets);
    modulus_sections(&mut doc, o, &curves);
    doc
}

/// The stages and what each did this run.
fn run_summary_section(o: &SessionOutcome) -> Section {
    let mut s = Section::new("Run summary");
    let ran = o.stages.iter().filter(|s| !s.skipped).count();
    let not_ok: Vec<String> = o
        .stages
        .iter()
        .filter(|s| s.status() != StageStatus::Ok)
        .map(|s| format!("{} {}", s.name, s.status().name()))
        .collect();
    if not_ok.is_empty() && o.problems.is_empty() {
        s.verdict(
            AlertLevel::Info,
            format!(
                "Run: all {} stages succeeded ({ran} ran, {} skipped as unchanged) — nothing to redo; the verdict opening each section says what its results support.",
                o.stages.len(),
                o.stages.len() - ran
            ),
        );
    } else {
        s.verdict(
            AlertLevel::Failure,
            format!(
                "Run: {} of {} stages did not succeed ({}){} — fix what Problems lists and run again: stages whose inputs and settings are unchanged are skipped.",
                not_ok.len(),
                o.stages.len(),
                if not_ok.is_empty() { "none".to_string() } else { not_ok.join(", ") },
                if o.problems.is_empty() {
                    String::new()
                } else {
                    format!(", {} session problems", o.problems.len())
                }
            ),
        );
    }
    s.text(format!(
        "{} stages: {} ran, {} skipped because their inputs and settings were unchanged (content hashes in each stage.json). {}",
        o.stages.len(),
        ran,
        o.stages.len() - ran,
        if o.partial() {
            "Some stages failed or flagged items: see Problems below."
        } else {
            "Every stage succeeded."
        }
    ));
    let mut t = Table::new(
        "Stages",
        &["stage", "status", "this run", "time (s)", "notes"],
    );
    for st in &o.stages {
        let r = &st.record;
        let note = match r.messages.len() {
            0 => String::new(),
            1 => r.messages[0].clone(),
            n => format!("{} (+{} more)", r.messages[0], n - 1),
        };
        t.push(vec![
            Cell::text(&st.name),
            Cell::text(r.status.name()),
            Cell::text(if st.skipped { "skipped" } else { "ran" }),
            Cell::num(r.seconds, 2),
            Cell::text(note),
        ]);
    }
    s.table(t);
    s
}

/// The session's problems, every stage's messages and every failed or flagged joint.
fn problems_section(o: &SessionOutcome) -> Section {
    let mut s = Section::new("Problems and flagged frames");
    for p in &o.problems {
        s.alert(AlertLevel::Failure, p.clone());
    }
    for st in &o.stages {
        let level = match st.status() {
            StageStatus::Ok => AlertLevel::Info,
            StageStatus::Partial => AlertLevel::Warning,
            StageStatus::Failed => AlertLevel::Failure,
        };
        for m in &st.record.messages {
            let what = if st.status() == StageStatus::Ok {
                "note"
            } else {
                st.status().name()
            };
            s.alert(level, format!("{} ({what}): {m}", st.name));
        }
    }
    let mut flagged = Table::new(
        "Every failed or flagged joint measurement",
        &["dataset", "frame", "joint", "status", "reason"],
    );
    for d in &o.datasets {
        for r in read_angles(&o.stages[d.stage].dir.join("angles.csv")) {
            if r.status != "ok" {
                flagged.push(vec![
                    Cell::text(&d.name),
                    Cell::text(&r.frame),
                    Cell::text(r.joint.to_string()),
                    Cell::text(&r.status),
                    Cell::text(&r.reason),
                ]);
            }
        }
    }
    if flagged.rows.is_empty() {
        s.text("No frame failed and no joint measurement was flagged.");
    } else {
        s.table(flagged);
    }
    if s.blocks.is_empty() {
        s.text("None.");
    }
    s
}

/// The session folder, the calibration photos and the datasets.
fn inputs_section(o: &SessionOutcome) -> Section {
    let mut s = Section::new("Inputs");
    let cal_dir = o.spec.calibration_dir(&o.session_dir);
    // Counted as calibrate lists them: the image files directly in the folder.
    let photos = crate::camera::images::list_photos(&cal_dir).map_or(0, |(v, _)| v.len());
    inputs_verdict(&mut s, o, photos);
    s.text(format!(
        "Session folder {}{}. Calibration photos: {} in {}{}.",
        o.session_dir.display(),
        if o.synthetic_default {
            " — the bundled default session, rendered by `synth` (synthetic frames with ground truth: single modules with the reconstructed Table 4.1 angles, multi-joint modules with the angles of Tables 4.3–4.5)"
        } else {
            ""
        },
        photos,
        cal_dir.display(),
        match &o.spec.calibration {
            Some(c) => format!(" (board {} inner corners, {} mm squares)", c.board, c.square_mm),
            None => " (no [calibration] in session.toml)".into(),
        }
    ));
    let mut t = Table::new(
        "Datasets",
        &[
            "dataset",
            "joints",
            "joint lengths (mm)",
            "colours",
            "frames",
            "measure",
        ],
    );
    for d in &o.datasets {
        let st = &o.stages[d.stage];
        let (lengths, colours) = match &d.rig {
            Some(r) => (
                r.joints
                    .iter()
                    .map(|j| format!("{}", j.length_mm))
                    .collect::<Vec<_>>()
                    .join(", "),
                r.joints
                    .iter()
                    .map(|j| j.colour.label())
                    .collect::<Vec<_>>()
                    .join(", "),
            ),
            None => ("–".into(), "rig.toml missing or invalid".into()),
        };
        let frames = read_text(&d.dir.join("manifest.csv"))
            .map(|t| t.lines().skip(1).filter(|l| !l.trim().is_empty()).count())
            .unwrap_or(0);
        t.push(vec![
            Cell::text(&d.name),
            Cell::text(d.joints().to_string()),
            Cell::text(lengths),
            Cell::text(colours),
            Cell::text(frames.to_string()),
            Cell::text(st.status().name()),
        ]);
    }
    s.table(t);
    s
}

/// The model curves the fit-modulus and validate stages wrote (`curves.json`), or why there
/// are none.
struct StageCurves {
    sets: Vec<CurveSet>,
    problems: Vec<String>,
}

impl StageCurves {
    fn read(o: &SessionOutcome) -> StageCurves {
        let mut c = StageCurves {
            sets: Vec::new(),
            problems: Vec::new(),
        };
        for stage in ["fit-modulus", "validate"] {
            let Some(st) = o.stage(stage) else { continue };
            if st.status() == StageStatus::Failed {
                continue;
            }
            match CurveSet::read(&st.dir.join(CURVES_FILE)) {
                Ok(set) => c.sets.push(set),
                Err(e) => c.problems.push(format!("model curves not drawn: {e}")),
            }
        }
        c
    }
}

/// A model curve's series tagged for the page's checks: `data-kind` (`model` for the part
/// inside the domain, `extrapolated` beyond), the dataset, the joint and the curve's domain
/// (`data-tension-min-n`, `data-tension-max-n`, `data-bend-min-deg`, `data-bend-max-deg`).
fn tag_curve(s: Series, kind: &str, c: &ModelCurve) -> Series {
    let d = &c.domain;
    s.with_data("kind", kind)
        .with_data("dataset", &c.dataset)
        .with_data("joint", c.joint.to_string())
        .with_data("tension-min-n", d.tension_min_n.to_string())
        .with_data("tension-max-n", d.tension_max_n.to_string())
        .with_data("bend-min-deg", d.bend_min_deg.to_string())
        .with_data("bend-max-deg", d.bend_max_deg.to_string())
}

/// How a model curve is labelled and coloured in a chart.
type CurveStyle<'a> = &'a dyn Fn(&ModelCurve) -> (String, usize);

/// The dataset charts' style: per joint (label "joint j model", the joint's colour) for a
/// multi-joint dataset, the model's name in brown for a single module.
fn dataset_curve_style(multi: bool) -> impl Fn(&ModelCurve) -> (String, usize) {
    move |c: &ModelCurve| {
        if multi {
            (format!("joint {} {}", c.joint, c.model), c.joint - 1)
        } else {
            (c.model.clone(), 5)
        }
    }
}

/// True when a model curve of `dataset` is for a joint other than the first.
fn has_multi_joint_curves(dataset: &str, curves: &StageCurves) -> bool {
    curves
        .sets
        .iter()
        .flat_map(|s| s.of(dataset).0)
        .any(|c| c.joint > 1)
}

/// What became of one model curve in a chart, for its caption.
enum CurveNote<'a> {
    /// Drawn: solid over its domain, dashed beyond where extrapolated.
    Drawn(&'a ModelCurve),
    /// Not drawn, with the reason.
    Omitted(&'a OmittedCurve),
}

impl CurveNote<'_> {
    /// The caption's sentence; `joint` names the joint (multi-joint datasets).
    fn sentence(&self, joint: bool) -> String {
        let who = |j: usize| {
            if joint && j > 0 {
                format!("joint {j}: ")
            } else {
                String::new()
            }
        };
        match self {
            CurveNote::Drawn(c) => format!(
                "{}{} drawn solid over {:.2}–{:.2} N ({:.1}–{:.1}°), where its parameters were identified and the data lie{}.",
                who(c.joint),
                c.model,
                c.domain.tension_min_n,
                c.domain.tension_max_n,
                c.domain.bend_min_deg,
                c.domain.bend_max_deg,
                if c.extrapolated_below.len() + c.extrapolated_above.len() >= 2 {
                    "; dashed beyond: extrapolated"
                } else {
                    ""
                }
            ),
            CurveNote::Omitted(m) => format!(
                "{}{} not drawn: {}.",
                who(if m.joint > 1 { m.joint } else { 0 }),
                m.model,
                m.reason
            ),
        }
    }

    /// A short form naming only the ranges (the caption names the model once).
    fn short(&self, what: &str) -> String {
        match self {
            CurveNote::Drawn(c) => format!(
                "{what}: solid over {:.2}–{:.2} N ({:.1}–{:.1}°){}.",
                c.domain.tension_min_n,
                c.domain.tension_max_n,
                c.domain.bend_min_deg,
                c.domain.bend_max_deg,
                if c.extrapolated_below.len() + c.extrapolated_above.len() >= 2 {
                    ", dashed beyond"
                } else {
                    ""
                }
            ),
            CurveNote::Omitted(m) => format!("{what}: not drawn — {}.", m.reason),
        }
    }
}

/// Adds the model curves of `dataset` to `chart` (solid inside their domain, dashed and
/// labelled "extrapolated" beyond), labelled and coloured by `style`, and returns what became
/// of each curve, for the caption.
fn add_model_curves<'a>(
    chart: &mut Chart,
    dataset: &'a str,
    curves: &'a StageCurves,
    style: CurveStyle,
) -> Vec<CurveNote<'a>> {
    let mut notes = Vec::new();
    for set in &curves.sets {
        let (drawn, omitted) = set.of(dataset);
        for c in drawn {
            let (label, colour) = style(c);
            let xy = |v: &[CurvePoint]| -> Vec<(f64, f64)> {
                v.iter().map(|p| (p.tension_n, p.bend_deg)).collect()
            };
            chart.series.push(tag_curve(
                Series::line(label.clone(), xy(&c.points), colour),
                "model",
                c,
            ));
            for (part, side) in [
                (&c.extrapolated_below, "below"),
                (&c.extrapolated_above, "above"),
            ] {
                if part.len() >= 2 {
                    chart.series.push(
                        tag_curve(
                            Series::dashed(format!("{label}, extrapolated"), xy(part), colour),
                            "extrapolated",
                            c,
                        )
                        .with_data("side", side),
                    );
                }
            }
            notes.push(CurveNote::Drawn(c));
        }
        notes.extend(omitted.map(CurveNote::Omitted));
    }
    notes
}

/// The caption's sentences about the curves of a dataset chart.
fn curve_sentences(notes: &[CurveNote], joint: bool) -> String {
    notes
        .iter()
        .map(|n| n.sentence(joint))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The model's angle at tension `t` (linear between the curve's points, the extrapolated parts
/// included) and whether `t` is inside the curve's domain; `None` beyond the curve's ends.
fn model_at(c: &ModelCurve, t: f64) -> Option<(f64, bool)> {
    let below = c.extrapolated_below.split_last().map_or(&[][..], |x| x.1);
    let above = c.extrapolated_above.split_first().map_or(&[][..], |x| x.1);
    let all: Vec<&CurvePoint> = below.iter().chain(&c.points).chain(above).collect();
    let inside = t >= c.domain.tension_min_n && t <= c.domain.tension_max_n;
    let w = all
        .windows(2)
        .find(|w| t >= w[0].tension_n && t <= w[1].tension_n)?;
    let f = (t - w[0].tension_n) / (w[1].tension_n - w[0].tension_n);
    Some((w[0].bend_deg + f * (w[1].bend_deg - w[0].bend_deg), inside))
}

/// The rows with `bend_deg` signed as summary.csv counts it (a joint bending the other way
/// from the base joint negative), for the charts of measured angles.
fn signed_rows(rows: &[AngleRow]) -> Vec<AngleRow> {
    let signed = crate::measure::angles::signed_bend_deg(rows);
    rows.iter()
        .zip(signed)
        .map(|(r, deg)| AngleRow {
            bend_deg: deg,
            ..r.clone()
        })
        .collect()
}

/// The joint's measured rows (not failed, with a finite angle).
fn measured_rows(rows: &[AngleRow], joint: usize) -> Vec<&AngleRow> {
    rows.iter()
        .filter(|r| r.joint == joint && r.status != "failed" && r.bend_deg.is_finite())
        .collect()
}

/// ±1σ of a measured angle (zero when the row has none: a bar of zero length).
fn sigma(r: &AngleRow) -> f64 {
    if r.bend_sigma_deg.is_finite() {
        r.bend_sigma_deg
    } else {
        0.0
    }
}

/// The measured angles of one joint with their ±1σ bars, tagged `data-kind="measured"`.
fn measured_series(label: String, rows: &[&AngleRow], joint: usize, colour: usize) -> Series {
    let pts = rows.iter().map(|r| (r.tension_n, r.bend_deg)).collect();
    let bars = rows
        .iter()
        .map(|r| (r.bend_deg - sigma(r), r.bend_deg + sigma(r)))
        .collect();
    Series::error_bars(label, pts, bars, colour)
        .with_data("kind", "measured")
        .with_data("joint", joint.to_string())
}

/// "1 frame", "3 frames".
fn frames(n: usize) -> String {
    if n == 1 {
        "1 frame".into()
    } else {
        format!("{n} frames")
    }
}

/// Points or error-bar ranges of a series.
type Points = Vec<(f64, f64)>;

/// Residuals of one dataset: model − measured per measured frame against tension, for every
/// joint with a model curve (filled inside the curve's domain, open where the model is
/// extrapolated), with the caption's summary; `None` without a model curve.
fn residual_chart(name: &str, rows: &[AngleRow], curves: &StageCurves) -> Option<(Chart, String)> {
    let drawn: Vec<&ModelCurve> = curves.sets.iter().flat_map(|s| s.of(name).0).collect();
    if drawn.is_empty() {
        return None;
    }
    let multi = has_multi_joint_curves(name, curves);
    let mut chart = Chart::new(
        format!("{name}: residual, model − measured"),
        "tendon tension T (N)",
        "model − measured θ (°)",
    );
    let (mut tmin, mut tmax) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut notes = Vec::new();
    for c in &drawn {
        let colour = if multi { c.joint - 1 } else { 5 };
        let who = if multi {
            format!("joint {} ", c.joint)
        } else {
            String::new()
        };
        let Residuals {
            inside,
            beyond,
            none,
        } = Residuals::of(c, rows);
        for r in measured_rows(rows, c.joint) {
            tmin = tmin.min(r.tension_n);
            tmax = tmax.max(r.tension_n);
        }
        let series = |v: &[(&AngleRow, f64)]| -> (Points, Points) {
            (
                v.iter().map(|(r, e)| (r.tension_n, *e)).collect(),
                v.iter()
                    .map(|(r, e)| (e - sigma(r), e + sigma(r)))
                    .collect(),
            )
        };
        if !inside.is_empty() {
            let (p, b) = series(&inside);
            chart.series.push(
                Series::error_bars(
                    format!("{who}residual (±1σ of the measurement)"),
                    p,
                    b,
                    colour,
                )
                .with_data("kind", "measured")
                .with_data("joint", c.joint.to_string()),
            );
        }
        if !beyond.is_empty() {
            let (p, b) = series(&beyond);
            chart.series.push(
                Series::open_error_bars(
                    format!("{who}residual, model extrapolated (±1σ)"),
                    p,
                    b,
                    colour,
                )
                .with_data("kind", "measured")
                .with_data("joint", c.joint.to_string()),
            );
        }
        let rms = rms_of;
        let max = |v: &[(&AngleRow, f64)]| v.iter().map(|(_, e)| e.abs()).fold(0.0, f64::max);
        notes.push(format!(
            "{who}{}: {}{}{}.",
            c.model,
            if inside.is_empty() {
                "no measured frame inside the curve's domain".to_string()
            } else {
                format!(
                    "RMS {:.2}°, max |residual| {:.2}° over the {} inside the curve's domain",
                    rms(&inside),
                    max(&inside),
                    frames(inside.len())
                )
            },
            if beyond.is_empty() {
                String::new()
            } else {
                format!(
                    "; {} where the model is extrapolated (open circles, RMS {:.2}°)",
                    frames(beyond.len()),
                    rms(&beyond)
                )
            },
            if none > 0 {
                format!("; {} beyond the model's curve, no residual", frames(none))
            } else {
                String::new()
            }
        ));
    }
    if !tmin.is_finite() {
        return None;
    }
    chart.series.push(
        Series::line("zero: model = measured", vec![(tmin, 0.0), (tmax, 0.0)], 7)
            .with_data("kind", "reference"),
    );
    Some((chart, notes.join(" ")))
}

/// Fig 4.5: the single modules' measured bend angles (±1σ) and their quasi-static curves, one
/// colour per joint length; `None` without a single-module dataset.
fn fig_4_5(o: &SessionOutcome, curves: &StageCurves) -> Option<Block> {
    let singles: Vec<&super::pipeline::DatasetOutcome> =
        o.datasets.iter().filter(|d| d.joints() == 1).collect();
    if singles.is_empty() {
        return None;
    }
    let mut chart = Chart::new(
        "Fig 4.5: single modules, measured and quasi-static model",
        "tendon tension T (N)",
        "bend angle θ (°)",
    )
    .with_data("figure", "4.5");
    chart.height_px = 600;
    let mut notes = Vec::new();
    for (i, d) in singles.iter().enumerate() {
        let len = d
            .length_mm()
            .map_or_else(|| d.name.clone(), |l| format!("{l} mm"));
        let rows = read_angles(&o.stages[d.stage].dir.join("angles.csv"));
        let m = measured_rows(&rows, 1);
        if !m.is_empty() {
            chart
                .series
                .push(measured_series(format!("{len} measured (±1σ)"), &m, 1, i));
        }
        let style = |_: &ModelCurve| (format!("{len} quasi-static"), i);
        for n in add_model_curves(&mut chart, &d.name, curves, &style) {
            notes.push(n.short(&format!("{} ({len})", d.name)));
        }
    }
    let svg = chart.to_svg().ok()?;
    Some(Block::Svg {
        svg,
        caption: format!(
            "Fig 4.5 — bend angle against tendon tension of every single module: measured per frame with ±1σ error bars, and the quasi-static model (Eqs 3.22–3.23) with the fitted μ(L, θ) of Eq 4.5, solid over the range the data cover and dashed beyond (extrapolated). {}",
            notes.join(" ")
        )
        .trim_end()
        .to_string(),
        file: None,
    })
}

/// Fig 4.7: a multi-joint dataset's measured joint angles (±1σ) and the virtual-work model's
/// joint angles, one colour per joint; `None` for a single module.
fn fig_4_7(
    o: &SessionOutcome,
    d: &super::pipeline::DatasetOutcome,
    curves: &StageCurves,
) -> Option<Block> {
    if d.joints() < 2 {
        return None;
    }
    let mut chart = Chart::new(
        format!("Fig 4.7: {}, measured and virtual-work model", d.name),
        "tendon tension T (N)",
        "joint bend angle θ (°)",
    )
    .with_data("figure", "4.7")
    .with_data("dataset", &d.name);
    let rows = signed_rows(&read_angles(&o.stages[d.stage].dir.join("angles.csv")));
    for j in 1..=d.joints() {
        let m = measured_rows(&rows, j);
        if !m.is_empty() {
            chart.series.push(measured_series(
                format!("joint {j} measured (±1σ)"),
                &m,
                j,
                j - 1,
            ));
        }
    }
    let style = |c: &ModelCurve| (format!("joint {} virtual work", c.joint), c.joint - 1);
    let notes = add_model_curves(&mut chart, &d.name, curves, &style);
    let model = notes.iter().find_map(|n| match n {
        CurveNote::Drawn(c) => Some(c.model.clone()),
        CurveNote::Omitted(_) => None,
    });
    let notes: Vec<String> = notes
        .iter()
        .map(|n| match n {
            CurveNote::Drawn(c) => n.short(&format!("joint {}", c.joint)),
            CurveNote::Omitted(_) => n.sentence(true),
        })
        .collect();
    let svg = chart.to_svg().ok()?;
    Some(Block::Svg {
        svg,
        caption: format!(
            "Fig 4.7 — {}: each joint's bend angle against tendon tension, measured per frame with ±1σ error bars, and the identified virtual-work model (Section 3.3{}), evaluated at the measured tensions only. {}",
            d.name,
            model.map(|m| format!("; {m}")).unwrap_or_default(),
            notes.join(" ")
        )
        .trim_end()
        .to_string(),
        file: None,
    })
}

/// One dataset: its summary table, the measured angles with the truth and the model curves,
/// the error against truth, and one overlay.
fn dataset_section(
    o: &SessionOutcome,
    d: &super::pipeline::DatasetOutcome,
    curves: &StageCurves,
    truth_table: &mut Table,
) -> Section {
    let st = &o.stages[d.stage];
    let mut s = Section::new(format!("Dataset {}", d.name));
    if st.status() == StageStatus::Failed {
        s.verdict(
            AlertLevel::Failure,
            format!(
                "{}: not measured — fix what the message below names (rig.toml, manifest.csv or the frames) and run again.",
                d.name
            ),
        );
        s.alert(
            AlertLevel::Failure,
            format!("not measured: {}", st.record.messages.join("; ")),
        );
        return s;
    }
    let rows = read_angles(&st.dir.join("angles.csv"));
    let truth = read_truth(&d.dir.join("truth.csv"));
    if let Some(t) = csv_table(
        &st.dir.join("summary.csv"),
        "Tension–bend angle (summary.csv)",
        40,
    ) {
        s.table(t);
    }
    let mut chart = measured_chart(&d.name, d.joints().max(1), &rows, &truth);
    let style = dataset_curve_style(has_multi_joint_curves(&d.name, curves));
    let notes = curve_sentences(
        &add_model_curves(&mut chart, &d.name, curves, &style),
        has_multi_joint_curves(&d.name, curves),
    );
    match chart.to_svg() {
        Ok(svg) => {
            s.push(Block::Svg {
                svg,
                caption: format!(
                    "{}: measured bend angle per frame with ±1σ error bars (bend_sigma_deg){}, with the model curves. {}",
                    d.name,
                    if truth.is_empty() {
                        ""
                    } else {
                        " and the rendered truth"
                    },
                    notes
                )
                .trim_end()
                .to_string(),
                file: None,
            });
        }
        Err(e) => {
            s.alert(AlertLevel::Warning, format!("plot not drawn: {e}"));
        }
    }
    dataset_verdict(&mut s, &d.name, &rows, curves);
    if let Some((chart, summary)) = residual_chart(&d.name, &rows, curves) {
        match chart.to_svg() {
            Ok(svg) => {
                s.push(Block::Svg {
                    svg,
                    caption: format!(
                        "{}: residual of each model curve, model − measured bend angle per frame against tension, with ±1σ of the measurement. {summary}",
                        d.name
                    ),
                    file: None,
                });
            }
            Err(e) => {
                s.alert(AlertLevel::Warning, format!("residual plot not drawn: {e}"));
            }
        }
    }
    if !truth.is_empty() {
        truth_paragraph(&mut s, &d.name, &rows, &truth, truth_table);
    }
    if let Some(b) = first_overlay(&st.dir, &d.name) {
        s.push(b);
    }
    s
}

/// The measured angles of every joint (non-failed rows) and, for synthetic datasets, the
/// rendered truth's mean per tension.
fn measured_chart(
    name: &str,
    joints: usize,
    rows: &[AngleRow],
    truth: &BTreeMap<(String, usize), f64>,
) -> Chart {
    let mut chart = Chart::new(
        format!("{name}: bend angle vs tension"),
        "tendon tension T (N)",
        "bend angle θ (°)",
    );
    // Signed as summary.csv: a joint bending the other way from the base joint is negative.
    let signed = signed_rows(rows);
    for j in 1..=joints {
        // ±1σ bars from bend_sigma_deg (a row without one gets a bar of zero length).
        chart = chart.with(measured_series(
            format!("joint {j} measured (±1σ)"),
            &measured_rows(&signed, j),
            j,
            j - 1,
        ));
        if !truth.is_empty() {
            // Mean of the rendered angles per tension (over the cases).
            let mut by_t: BTreeMap<i64, (f64, f64, usize)> = BTreeMap::new();
            for r in rows.iter().filter(|r| r.joint == j) {
                if let Some(t) = truth.get(&(r.frame.clone(), j)) {
                    let e = by_t.entry((r.tension_n * 1e6).round() as i64).or_insert((
                        r.tension_n,
                        0.0,
                        0,
                    ));
                    e.1 += t;
                    e.2 += 1;
                }
            }
            let tp: Vec<(f64, f64)> = by_t.values().map(|(t, s, n)| (*t, s / *n as f64)).collect();
            chart = chart.with(
                Series::dotted(format!("joint {j} truth (case mean)"), tp, j - 1)
                    .with_data("kind", "truth"),
            );
        }
    }
    chart
}

/// The error against ground truth, as a sentence and as a row of the accuracy table.
fn truth_paragraph(
    s: &mut Section,
    name: &str,
    rows: &[AngleRow],
    truth: &BTreeMap<(String, usize), f64>,
    truth_table: &mut Table,
) {
    let k = truth_errors(rows, truth, true);
    let Some(g) = truth_errors(rows, truth, false) else {
        return;
    };
    s.text(format!(
        "Against ground truth: RMS {:.3}°, bias {:+.3}°, max |error| {:.3}° over {} joint measurements (Kåsa fit, Eqs 4.1–4.4, on the same centre lines: RMS {}°).",
        g.rms_deg, g.bias_deg, g.max_abs_deg, g.n,
        k.map_or("–".into(), |k| f(k.rms_deg, 3))
    ));
    truth_table.push(vec![
        Cell::text(name),
        Cell::text(g.n.to_string()),
        Cell::num(g.rms_deg, 3),
        Cell::num(g.bias_deg, 3),
        Cell::num(g.max_abs_deg, 3),
        Cell::text(k.map_or("–".into(), |k| f(k.rms_deg, 3))),
        Cell::text(k.map_or("–".into(), |k| f(k.bias_deg, 3))),
    ]);
}

/// The first overlay picture of a measured dataset, as a thumbnail.
fn first_overlay(stage_dir: &Path, name: &str) -> Option<Block> {
    let mut overlays: Vec<String> = std::fs::read_dir(stage_dir.join("overlays"))
        .map(|rd| {
            rd.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.ends_with(".png") && !n.starts_with('.'))
                .collect()
        })
        .unwrap_or_default();
    overlays.sort();
    let first = overlays.first()?;
    let png = thumbnail(&stage_dir.join("overlays").join(first), 640)?;
    Some(Block::Png {
        png,
        caption: format!("{name}: overlay of {first} (centre line, fitted arcs, angles)"),
        file: Some(format!("measure/{name}/overlays/{first}")),
    })
}

/// A CSV as a report table with a leading "#" column numbering its rows from 1.
fn numbered_table(path: &Path, title: &str) -> Option<Table> {
    let (h, rows) = read_csv(path);
    if h.is_empty() {
        return None;
    }
    let mut names: Vec<(&String, &usize)> = h.iter().collect();
    names.sort_by_key(|(_, i)| **i);
    let header: Vec<&str> = std::iter::once("#")
        .chain(names.iter().map(|(n, _)| n.as_str()))
        .collect();
    let mut t = Table::new(title, &header);
    for (i, r) in rows.iter().enumerate() {
        t.push(
            std::iter::once(Cell::text((i + 1).to_string()))
                .chain(r.iter().map(Cell::text))
                .collect(),
        );
    }
    Some(t)
}

/// The per-view RMS reprojection error from `calibrate/views.csv`, views numbered as the rows
/// of the Views table (which names each file in full): kept views filled, the others open, and
/// the overall RMS of `camera.yml`.
fn per_view_chart(dir: &Path) -> Option<Block> {
    let (h, rows) = read_csv(&dir.join("views.csv"));
    let (&ri, &ki) = (h.get("rms_px")?, h.get("kept")?);
    let mut chart = Chart::new(
        "Per-view RMS reprojection error",
        "view (# in the Views table)",
        "RMS reprojection error (px)",
    );
    let (mut kept, mut other) = (Vec::new(), Vec::new());
    for (i, r) in rows.iter().enumerate() {
        let Some(rms) = r.get(ri).and_then(|v| v.parse::<f64>().ok()) else {
            continue;
        };
        let p = ((i + 1) as f64, rms);
        if r.get(ki).is_some_and(|k| k == "yes") {
            kept.push(p);
        } else {
            other.push(p);
        }
    }
    if kept.is_empty() && other.is_empty() {
        return None;
    }
    let n = rows.len();
    let every = n.div_ceil(30).max(1);
    chart.x_ticks = Some(
        (1..=n)
            .filter(|i| (i - 1) % every == 0)
            .map(|i| (i as f64, i.to_string()))
            .collect(),
    );
    chart.height_px = 360;
    chart = chart
        .with(Series::points("kept", kept, 0))
        .with(Series::open_points(
            "not kept (dropped or unusable)",
            other,
            3,
        ));
    if let Some(rms) = read_calibration(&dir.join("camera.yml"))
        .ok()
        .and_then(|f| f.rms_px)
    {
        chart = chart.with(Series::line(
            format!("overall RMS {rms:.3} px"),
            vec![(1.0, rms), (n as f64, rms)],
            7,
        ));
    }
    Some(Block::Svg {
        svg: chart.to_svg().ok()?,
        caption: "Per-view RMS reprojection error (calibrate/views.csv): each view by its number in the Views table below, which gives its file name and status.".into(),
        file: None,
    })
}

fn calibration_section(doc: &mut Document, o: &SessionOutcome) {
    let mut s = Section::new("Camera calibration");
    let Some(st) = o.stage("calibrate") else {
        return;
    };
    if st.status() == StageStatus::Failed {
        s.verdict(
            AlertLevel::Failure,
            "Calibration: failed (below) — no camera was calibrated in this run; the datasets are measured with their rigs' own calibration files, so fix the photos or [calibration] before relying on this session's camera.",
        );
        s.alert(AlertLevel::Failure, st.record.messages.join("; "));
        doc.sections.push(s);
        return;
    }
    match read_calibration(&st.dir.join("camera.yml")) {
        Ok(file) => {
            let c = &file.camera;
            let d = &c.distortion;
            let mut t = Table::new(
                "Recovered camera (calibrate/camera.yml)",
                &["quantity", "value"],
            );
            let rows = [
                (
                    "overall RMS reprojection error (px)",
                    file.rms_px.unwrap_or(f64::NAN),
                    4,
                ),
                ("fx (px)", c.fx_px, 3),
                ("fy (px)", c.fy_px, 3),
                ("cx (px)", c.cx_px, 3),
                ("cy (px)", c.cy_px, 3),
                ("k1", d.k1, 5),
                ("k2", d.k2, 5),
                ("p1", d.p1, 6),
                ("p2", d.p2, 6),
                ("k3", d.k3, 5),
            ];
            for (n, v, dec) in rows {
                t.push(vec![Cell::text(n), Cell::num(v, dec)]);
            }
            t.push(vec![
                Cell::text("views used"),
                Cell::text(file.per_view_rms_px.len().to_string()),
            ]);
            s.table(t);
            // Synthetic sessions: compare with the camera the frames were rendered through.
            if let Some(truth) = o
                .datasets
                .iter()
                .find(|d| d.dir.join("truth.csv").exists())
                .and_then(|d| read_calibration(&d.dir.join("camera.yml")).ok())
            {
                let tc = &truth.camera;
                let diff = crate::camera::projection_difference(tc, c, 32, 18, true);
                s.text(format!(
                    "Against the camera the synthetic frames were rendered through: fx {:+.3} % , fy {:+.3} %, cx {:+.2} px, cy {:+.2} px; projection difference over the image {} px RMS (after the best-fitting rotation, which absorbs what a principal-point shift and a pose trade).",
                    100.0 * (c.fx_px / tc.fx_px - 1.0),
                    100.0 * (c.fy_px / tc.fy_px - 1.0),
                    c.cx_px - tc.cx_px,
                    c.cy_px - tc.cy_px,
                    diff.map_or("–".into(), |d| format!("{:.3}", d.rms_px))
                ));
            }
        }
        Err(e) => {
            s.alert(AlertLevel::Failure, e.to_string());
        }
    }
    if let Some(b) = per_view_chart(&st.dir) {
        s.push(b);
    }
    for (file, caption) in [
        (
            "coverage.svg",
            "Coverage of the image by the detected corners",
        ),
        (
            "plots/residuals.svg",
            "Reprojection residuals of every view (vectors, one magnification)",
        ),
        (
            "plots/uncertainty.svg",
            "1σ projection uncertainty over the image, from the covariance of every calibrated parameter",
        ),
    ] {
        if let Some(svg) = read_text(&st.dir.join(file)) {
            s.push(Block::Svg {
                svg,
                caption: caption.into(),
                file: Some(format!("calibrate/{file}")),
            });
        }
    }
    if let Some(t) = numbered_table(
        &st.dir.join("views.csv"),
        "Views (# is the view's number in the per-view chart)",
    ) {
        s.table(t);
    }
    calibration_verdict(&mut s, &st.dir);
    doc.sections.push(s);
}

fn modulus_sections(doc: &mut Document, o: &SessionOutcome, curves: &StageCurves) {
    if let Some(st) = o.stage("fit-modulus") {
        let mut s = Section::new("Equivalent shear modulus μ(L, θ) (Eq 4.5)");
        if st.status() == StageStatus::Failed {
            s.verdict(
                AlertLevel::Failure,
                "μ(L, θ): the fit-modulus stage failed (below) — no surface was fitted, so no quasi-static curve is drawn.",
            );
            s.alert(AlertLevel::Failure, st.record.messages.join("; "));
        } else {
            if let Some(svg) = read_text(&st.dir.join("mu-surface.svg")) {
                s.push(Block::Svg {
                    svg,
                    caption: "μ_exp per point (quasi-static inversion, Eqs 3.22–3.23) and the fitted Eq 4.5 surface".into(),
                    file: Some("fit-modulus/mu-surface.svg".into()),
                });
            }
            modulus_verdict(&mut s, &st.dir, &st.record.messages);
            for (file, title) in [
                ("fit-statistics.csv", "Fit statistics"),
                ("coefficients.csv", "Coefficients"),
                ("lengths.csv", "Per joint length"),
                (
                    "surfaces.csv",
                    "Candidate surfaces (which the data support)",
                ),
            ] {
                if let Some(t) = csv_table(&st.dir.join(file), title, 40) {
                    s.table(t);
                }
            }
        }
        doc.sections.push(s);
    }
    if let Some(st) = o.stage("validate") {
        let mut s = Section::new("Models against the measurements");
        if let Some(b) = fig_4_5(o, curves) {
            s.push(b);
        }
        for d in &o.datasets {
            if let Some(b) = fig_4_7(o, d, curves) {
                s.push(b);
            }
        }
        if st.status() == StageStatus::Failed {
            s.verdict(
                AlertLevel::Failure,
                "Models: the validate stage failed (below) — no model was compared with the measurements.",
            );
            s.alert(AlertLevel::Failure, st.record.messages.join("; "));
        } else {
            models_verdict(&mut s, &st.dir);
            for (file, title) in [
                (
                    "qs-validation.csv",
                    "Quasi-static model: tension error per joint length",
                ),
                (
                    "model-comparison.csv",
                    "Virtual-work model variants (identified parameters)",
                ),
                (
                    "identified-parameters.csv",
                    "Identified parameters with confidence intervals",
                ),
                (
                    "vw-assumed.csv",
                    "Virtual-work model at the dissertation's assumed parameters",
                ),
            ] {
                if let Some(t) = csv_table(&st.dir.join(file), title, 60) {
                    s.table(t);
                }
            }
        }
        doc.sections.push(s);
    }
    if let Some(st) = o.stage("reproduce") {
        let mut s = Section::new("Reproduction of the dissertation's figures");
        if st.status() == StageStatus::Failed {
            s.verdict(
                AlertLevel::Failure,
                "Reproduction: the reproduce stage failed (below) — nothing was recomputed.",
            );
            s.alert(AlertLevel::Failure, st.record.messages.join("; "));
        } else if let Some(t) = csv_table(
            &st.dir.join("reproduce.csv"),
            "Published vs recomputed",
            500,
        ) {
            let status_col = t.header.iter().position(|h| h == "status");
            if let Some(c) = status_col {
                let mut counts: BTreeMap<String, usize> = BTreeMap::new();
                for r in &t.rows {
                    if let Some(Cell::Text(v)) = r.get(c) {
                        *counts.entry(v.clone()).or_default() += 1;
                    }
                }
                reproduction_verdict(&mut s, &counts, t.rows.len());
                s.text(format!(
                    "{} figures: {}.",
                    t.rows.len(),
                    counts
                        .iter()
                        .map(|(k, v)| format!("{v} {k}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
            }
            s.table(t);
        }
        doc.sections.push(s);
    }
}

/// The end-to-end bound on the bend-angle error against ground truth (RMS per dataset) for the
/// moderate conditions the default session renders: below it the measurement is not what
/// limits a model comparison.
pub const TRUTH_RMS_BOUND_DEG: f64 = 0.3;

/// A model agrees with a dataset when its residual RMS inside the curve's domain is at most
/// this many times the measurement's median σ.
pub const RESIDUAL_SIGMA_FACTOR: f64 = 2.0;

/// A fitted surface generalises when its leave-one-out RMSE is at most this many times its fit
/// RMSE.
pub const LOO_RMSE_FACTOR: f64 = 2.0;

/// The calibrate stage's findings ([`crate::camera::report::Findings`]) in the shape the
/// verdict uses.
#[derive(Debug, Default, PartialEq)]
struct CalibrationFindings {
    /// Largest hold-out difference inside the observed region (px), its limit (px), and
    /// whether the halves agree.
    holdout: Option<(f64, f64, bool)>,
    /// Why the hold-out check was not made, when it was not.
    holdout_note: Option<String>,
    /// Share of the coverage cells with a corner (%) and the grid ("8×5").
    coverage: Option<(f64, String)>,
}

fn read_calibration_findings(dir: &Path) -> CalibrationFindings {
    let Some(f) =
        crate::camera::report::Findings::read(&dir.join(crate::camera::report::FINDINGS_FILE))
    else {
        return CalibrationFindings::default();
    };
    CalibrationFindings {
        holdout: match (f.holdout_max_px, f.holdout_limit_px, f.holdout_agrees) {
            (Some(m), Some(l), Some(a)) => Some((m, l, a)),
            _ => None,
        },
        holdout_note: f.holdout_note,
        coverage: (!f.coverage_cells.is_empty()).then_some((f.coverage_percent, f.coverage_cells)),
    }
}

/// "Calibration: …": the hold-out check against its threshold, with the RMS and coverage.
fn calibration_verdict(s: &mut Section, dir: &Path) {
    use crate::camera::calibrate::{HOLDOUT_LIMIT_PX, MIN_VIEWS};
    let Ok(file) = read_calibration(&dir.join("camera.yml")) else {
        s.verdict(
            AlertLevel::Failure,
            "Calibration: calibrate/camera.yml cannot be read (below) — calibrate again before trusting this session's camera.",
        );
        return;
    };
    let f = read_calibration_findings(dir);
    let rms = format!(
        "RMS reprojection error {} px over {} views",
        file.rms_px.map_or("–".into(), |r| format!("{r:.3}")),
        file.per_view_rms_px.len()
    );
    let coverage = f
        .coverage
        .as_ref()
        .map(|(pct, cells)| format!("the corners reach {pct:.0} % of the {cells} image cells"))
        .unwrap_or_default();
    match f.holdout {
        Some((max, limit, false)) => s.verdict(
            AlertLevel::Warning,
            format!(
                "Calibration: hold-out projection difference {max:.2} px max inside the observed region — above the {limit} px threshold: take more views, tilted and reaching the image corners{}; {rms}.",
                if coverage.is_empty() { String::new() } else { format!(" ({coverage})") }
            ),
        ),
        Some((max, limit, true)) => s.verdict(
            AlertLevel::Info,
            format!(
                "Calibration: usable — hold-out projection difference {max:.2} px max inside the observed region, below the {limit} px threshold; {rms}{}.",
                if coverage.is_empty() { String::new() } else { format!("; {coverage}") }
            ),
        ),
        None => s.verdict(
            AlertLevel::Warning,
            format!(
                "Calibration: not cross-checked{} — take at least {} views so that two hold-out halves of {MIN_VIEWS} can be compared (threshold {HOLDOUT_LIMIT_PX} px); {rms}.",
                f.holdout_note.map(|n| format!(" ({n})")).unwrap_or_default(),
                2 * MIN_VIEWS
            ),
        ),
    };
}

/// "Problems: …": how many stage messages, failures and flagged joints there are.
fn problems_verdict(s: &mut Section, o: &SessionOutcome) {
    let alerts = |level: AlertLevel| {
        s.blocks
            .iter()
            .filter(|b| matches!(b, Block::Alert { level: l, .. } if *l == level))
            .count()
    };
    let (failures, warnings) = (alerts(AlertLevel::Failure), alerts(AlertLevel::Warning));
    let (mut failed, mut flagged) = (0, 0);
    for d in &o.datasets {
        for r in read_angles(&o.stages[d.stage].dir.join("angles.csv")) {
            if r.failed() {
                failed += 1;
            } else if r.status != "ok" {
                flagged += 1;
            }
        }
    }
    if failures + warnings + failed + flagged == 0 {
        s.verdict(
            AlertLevel::Info,
            "Problems: none — no stage failed or warned, no frame failed and no joint measurement was flagged.",
        );
    } else {
        s.verdict(
            if failures + failed > 0 {
                AlertLevel::Failure
            } else {
                AlertLevel::Warning
            },
            format!(
                "Problems: {failures} failures and {warnings} warnings from the stages, {failed} failed and {flagged} flagged joint measurements — work through the list below: fix the named files or re-shoot the frames, then run again.",
            ),
        );
    }
}

/// "Inputs: …": datasets, frames and calibration photos against the calibration's minimum.
fn inputs_verdict(s: &mut Section, o: &SessionOutcome, photos: usize) {
    use crate::camera::calibrate::MIN_VIEWS;
    let frames: usize = o
        .datasets
        .iter()
        .map(|d| {
            read_text(&d.dir.join("manifest.csv"))
                .map(|t| t.lines().skip(1).filter(|l| !l.trim().is_empty()).count())
                .unwrap_or(0)
        })
        .sum();
    let unreadable = o.datasets.iter().filter(|d| d.rig.is_none()).count();
    let enough = photos >= 2 * MIN_VIEWS || o.spec.calibration.is_none();
    s.verdict(
        if enough && unreadable == 0 {
            AlertLevel::Info
        } else {
            AlertLevel::Warning
        },
        format!(
            "Inputs: {} datasets with {frames} frames{} and {photos} calibration photos — {}.",
            o.datasets.len(),
            if unreadable > 0 {
                format!(" ({unreadable} without a readable rig.toml: fix it to measure them)")
            } else {
                String::new()
            },
            if o.spec.calibration.is_none() {
                "no [calibration] in session.toml: the rigs' own camera files are used".to_string()
            } else if photos < MIN_VIEWS {
                format!("fewer than the {MIN_VIEWS} a calibration needs: add photos of the board")
            } else if photos < 2 * MIN_VIEWS {
                format!(
                    "enough to calibrate but fewer than the {} a hold-out check needs: add photos",
                    2 * MIN_VIEWS
                )
            } else {
                format!(
                    "enough for a calibration with a hold-out check (at least {})",
                    2 * MIN_VIEWS
                )
            }
        ),
    );
}

/// "Measurement: …": the worst RMS against ground truth against [`TRUTH_RMS_BOUND_DEG`].
fn accuracy_verdict(s: &mut Section, truth_table: &Table) {
    let rms: Vec<(String, f64)> = truth_table
        .rows
        .iter()
        .filter_map(|r| match (r.first(), r.get(2)) {
            (Some(Cell::Text(n)), Some(Cell::Num { value, .. })) => Some((n.clone(), *value)),
            _ => None,
        })
        .collect();
    let Some((worst, w)) = rms
        .iter()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(n, v)| (n.clone(), *v))
    else {
        return;
    };
    let above: Vec<&str> = rms
        .iter()
        .filter(|(_, v)| *v > TRUTH_RMS_BOUND_DEG)
        .map(|(n, _)| n.as_str())
        .collect();
    if above.is_empty() {
        s.verdict(
            AlertLevel::Info,
            format!(
                "Measurement: bend-angle error against ground truth at most {w:.3}° RMS ({worst}) — within the {TRUTH_RMS_BOUND_DEG}° bound: the measurement is not what limits the model comparisons below."
            ),
        );
    } else {
        s.verdict(
            AlertLevel::Warning,
            format!(
                "Measurement: bend-angle error against ground truth above the {TRUTH_RMS_BOUND_DEG}° bound in {} (worst {w:.3}° RMS, {worst}) — check those datasets' overlays and flagged frames before comparing models with them.",
                above.join(", ")
            ),
        );
    }
}

/// Model − measured residuals of one curve: inside its domain, where it is extrapolated, and
/// the count of frames beyond the curve.
struct Residuals<'a> {
    inside: Vec<(&'a AngleRow, f64)>,
    beyond: Vec<(&'a AngleRow, f64)>,
    none: usize,
}

impl<'a> Residuals<'a> {
    fn of(c: &ModelCurve, rows: &'a [AngleRow]) -> Residuals<'a> {
        let mut r = Residuals {
            inside: Vec::new(),
            beyond: Vec::new(),
            none: 0,
        };
        for row in measured_rows(rows, c.joint) {
            match model_at(c, row.tension_n) {
                Some((m, true)) => r.inside.push((row, m - row.bend_deg)),
                Some((m, false)) => r.beyond.push((row, m - row.bend_deg)),
                None => r.none += 1,
            }
        }
        r
    }
}

/// RMS of residuals.
fn rms_of(v: &[(&AngleRow, f64)]) -> f64 {
    (v.iter().map(|(_, e)| e * e).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

/// Median of the finite σ of `rows` (NaN without one).
fn median_sigma(rows: &[&AngleRow]) -> f64 {
    let mut v: Vec<f64> = rows
        .iter()
        .map(|r| r.bend_sigma_deg)
        .filter(|s| s.is_finite())
        .collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// "<dataset>: …": the joint measurements, and the worst model curve's residual against
/// [`RESIDUAL_SIGMA_FACTOR`] × the measurement's median σ.
fn dataset_verdict(s: &mut Section, name: &str, rows: &[AngleRow], curves: &StageCurves) {
    let failed = rows.iter().filter(|r| r.failed()).count();
    let flagged = rows
        .iter()
        .filter(|r| !r.failed() && r.status != "ok")
        .count();
    let mut level = if failed > 0 {
        AlertLevel::Warning
    } else {
        AlertLevel::Info
    };
    let measured = if failed + flagged == 0 {
        format!("all {} joint measurements ok", rows.len())
    } else {
        format!(
            "{failed} of {} joint measurements failed and {flagged} flagged (listed under Problems: re-shoot or leave those frames out)",
            rows.len()
        )
    };
    let multi = has_multi_joint_curves(name, curves);
    // (joint, model, residual RMS, σ) of the worst-fitting curve (largest RMS / σ).
    let mut worst: Option<(usize, String, f64, f64, usize)> = None;
    let mut omitted = Vec::new();
    for set in &curves.sets {
        let (drawn, om) = set.of(name);
        for c in drawn {
            let r = Residuals::of(c, rows);
            if r.inside.is_empty() {
                continue;
            }
            let rms = rms_of(&r.inside);
            let sigma = median_sigma(&measured_rows(rows, c.joint));
            let ratio = |x: &(usize, String, f64, f64, usize)| x.2 / x.3.max(1e-12);
            let cand = (c.joint, c.model.clone(), rms, sigma, r.inside.len());
            if worst.as_ref().is_none_or(|w| ratio(&cand) > ratio(w)) {
                worst = Some(cand);
            }
        }
        omitted.extend(om.map(|m| m.reason.clone()));
    }
    let model = match worst {
        None if omitted.is_empty() => "no model curve to compare with".to_string(),
        None => format!("no model curve: {}", omitted[0]),
        Some((joint, model, rms, sigma, n)) => {
            let who = if multi {
                format!("joint {joint}: ")
            } else {
                String::new()
            };
            if !sigma.is_finite() || sigma <= 0.0 {
                format!("{who}{model} off by RMS {rms:.2}° over {} inside its domain (the measurement gives no σ to judge it by)", frames(n))
            } else if rms <= RESIDUAL_SIGMA_FACTOR * sigma {
                format!(
                    "{who}{model} within RMS {rms:.2}° of the measurement inside its domain, at most {RESIDUAL_SIGMA_FACTOR}× the measurement's median σ {sigma:.2}°: model and measurement agree"
                )
            } else {
                level = AlertLevel::Warning;
                format!(
                    "{who}{model} off by RMS {rms:.2}° inside its domain, {:.0}× the measurement's median σ {sigma:.2}° (threshold {RESIDUAL_SIGMA_FACTOR}×): the model, not the measurement, limits the agreement — look at its fit, not at the frames",
                    rms / sigma
                )
            }
        }
    };
    s.verdict(level, format!("{name}: {measured}; {model}."));
}

/// A stage's table file as header → column index and rows of text (empty when the file is
/// missing), read through the table format's owner ([`crate::output::TableText`]).
fn read_csv(path: &Path) -> (BTreeMap<String, usize>, Vec<Vec<String>>) {
    let file = crate::output::TableText::read(path).unwrap_or_default();
    let header = file
        .header
        .iter()
        .enumerate()
        .map(|(i, c)| (c.clone(), i))
        .collect();
    (header, file.rows)
}

/// "μ(L, θ): …": the fitted surface's leave-one-out RMSE against [`LOO_RMSE_FACTOR`] × its fit
/// RMSE, and the candidate that predicts left-out points best.
fn modulus_verdict(s: &mut Section, dir: &Path, messages: &[String]) {
    // A length an order of magnitude from the others is a data problem first: said before,
    // and the surface is not called general.
    let outliers: Vec<&String> = messages
        .iter()
        .filter(|m| m.starts_with(crate::modulus::report::LENGTH_OUTLIER_PREFIX))
        .collect();
    for m in &outliers {
        s.verdict(AlertLevel::Warning, format!("μ(L, θ): {m}"));
    }
    let (h, rows) = read_csv(&dir.join("fit-statistics.csv"));
    let value = |name: &str| -> Option<String> {
        let (si, vi) = (*h.get("statistic")?, *h.get("tendon_bench_value")?);
        rows.iter()
            .find(|r| r.get(si).is_some_and(|x| x == name))
            .and_then(|r| r.get(vi).cloned())
    };
    let num = |name: &str| value(name).and_then(|v| v.trim().parse::<f64>().ok());
    let (Some(rmse), Some(loo)) = (num("RMSE"), num("leave-one-out RMSE")) else {
        s.verdict(
            AlertLevel::Warning,
            "μ(L, θ): no fit statistics (fit-modulus/fit-statistics.csv) — the surface cannot be judged; see the stage's messages.",
        );
        return;
    };
    // "15 / 12" → "12 terms on 15 points".
    let size = value("points / terms")
        .and_then(|v| {
            let (p, t) = v.split_once('/')?;
            Some(format!("{} terms on {} points", t.trim(), p.trim()))
        })
        .unwrap_or_else(|| "as fitted".into());
    let (ch, cands) = read_csv(&dir.join("surfaces.csv"));
    let best = match (
        ch.get("surface"),
        ch.get("terms"),
        ch.get("loo_rmse_n_per_mm2"),
    ) {
        (Some(&si), Some(&ti), Some(&li)) => cands
            .iter()
            .filter_map(|r| {
                Some((
                    r.get(si)?.clone(),
                    r.get(ti)?.clone(),
                    r.get(li)?.parse::<f64>().ok()?,
                ))
            })
            .min_by(|a, b| a.2.total_cmp(&b.2)),
        _ => None,
    };
    if loo <= LOO_RMSE_FACTOR * rmse && outliers.is_empty() {
        s.verdict(
            AlertLevel::Info,
            format!(
                "μ(L, θ): the fitted surface ({size}) predicts left-out points with RMSE {loo:.4} N/mm², within {LOO_RMSE_FACTOR}× its fit RMSE {rmse:.4} N/mm²: it generalises over the fitted lengths and angles."
            ),
        );
    } else {
        s.verdict(
            AlertLevel::Warning,
            format!(
                "μ(L, θ): the fitted surface ({size}) predicts left-out points with RMSE {loo:.4} N/mm², {:.0}× its fit RMSE {rmse:.4} N/mm² (threshold {LOO_RMSE_FACTOR}×): overfitted — {}measure more angles per length before relying on its coefficients.",
                loo / rmse,
                best.map(|(n, t, l)| format!(
                    "the {n} surface ({t} terms) predicts them with {l:.4} N/mm² (Candidate surfaces); "
                ))
                .unwrap_or_default()
            ),
        );
    }
}

/// "Models: …": the quasi-static tension error against the dissertation's, and the virtual-work
/// variant with the lowest AIC against the printed model as stated.
fn models_verdict(s: &mut Section, dir: &Path) {
    let mut parts = Vec::new();
    let mut level = AlertLevel::Info;
    let (h, rows) = read_csv(&dir.join("qs-validation.csv"));
    if let (Some(&li), Some(&ei), Some(&di), Some(&fi)) = (
        h.get("length_mm"),
        h.get("max_abs_tension_error_fitted_mu_n"),
        h.get("dissertation_max_abs_tension_error_n"),
        h.get("in_fit"),
    ) {
        let worst = rows
            .iter()
            .filter(|r| r.get(fi).is_some_and(|v| v == "yes"))
            .filter_map(|r| {
                Some((
                    r.get(li)?.clone(),
                    r.get(ei)?.parse::<f64>().ok()?,
                    r.get(di).and_then(|d| d.parse::<f64>().ok()),
                ))
            })
            .max_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((l, e, d)) = worst {
            let larger = d.is_some_and(|d| e > d);
            if larger {
                level = AlertLevel::Warning;
            }
            parts.push(format!(
                "the quasi-static model with the fitted μ(L, θ) is within {e:.2} N of the measured tensions (worst at {l} mm{})",
                match d {
                    Some(d) if larger => format!(", above the dissertation's {d:.2} N there: check that length's points"),
                    Some(d) => format!(", the dissertation's {d:.2} N or better"),
                    None => String::new(),
                }
            ));
        }
    }
    let (h, rows) = read_csv(&dir.join("model-comparison.csv"));
    if let (Some(&vi), Some(&ri), Some(&ai)) = (
        h.get("variant"),
        h.get("rms_angle_error_deg"),
        h.get("delta_aic"),
    ) {
        let get = |r: &Vec<String>, i: usize| r.get(i).cloned().unwrap_or_default();
        let best = rows
            .iter()
            .filter(|r| r.get(ai).and_then(|v| v.parse::<f64>().ok()) == Some(0.0))
            .min_by(|a, b| {
                get(a, ri)
                    .parse::<f64>()
                    .unwrap_or(f64::INFINITY)
                    .total_cmp(&get(b, ri).parse::<f64>().unwrap_or(f64::INFINITY))
            });
        let stated = rows.iter().find(|r| get(r, vi).contains("as stated"));
        if let Some(b) = best {
            parts.push(format!(
                "of the virtual-work variants, \"{}\" fits the multi-joint modules best (lowest AIC, RMS {}°{}) — use it for them",
                get(b, vi),
                get(b, ri),
                stated
                    .map(|st| format!(" against {}° for \"{}\"", get(st, ri), get(st, vi)))
                    .unwrap_or_default()
            ));
        }
    }
    if parts.is_empty() {
        s.verdict(
            AlertLevel::Warning,
            "Models: no comparison table was written (qs-validation.csv, model-comparison.csv) — see the stage's messages.",
        );
    } else {
        s.verdict(level, format!("Models: {}.", parts.join("; ")));
    }
}

/// "Reproduction: …": how many published values were reproduced.
fn reproduction_verdict(s: &mut Section, counts: &BTreeMap<String, usize>, n: usize) {
    let c = |k: &str| counts.get(k).copied().unwrap_or(0);
    let off = c("differs") + c("not reproducible") + c("reproduced, claim fails");
    s.verdict(
        if off > 0 {
            AlertLevel::Warning
        } else {
            AlertLevel::Info
        },
        format!(
            "Reproduction: {} of {n} published values reproduced within the tolerance each row's note states ({} more consistent by construction); {} differ, {} cannot be reproduced and {} are reproduced but the claim made with them fails — read the note of those rows before citing the figures.",
            c("reproduced"),
            c("consistent by construction"),
            c("differs"),
            c("not reproducible"),
            c("reproduced, claim fails")
        ),
    );
}

/// Writes `report.html`, `report.md` and `run.json` into the output folder.
pub fn write_report(o: &SessionOutcome) -> Result<Document, crate::output::OutputError> {
    let doc = build_report(o);
    o.out_dir.write("report.html", doc.to_html().as_bytes())?;
    o.out_dir.write("report.md", doc.to_markdown().as_bytes())?;
    let run = serde_json::json!({
        "tool": super::record::tool_version(),
        "session": o.session_dir,
        "partial": o.partial(),
        "seconds": o.seconds,
        "problems": o.problems,
        "stages": o.stages.iter().map(|s| serde_json::json!({
            "stage": s.name,
            "status": s.status().name(),
            "skipped": s.skipped,
            "seconds_this_run": if s.skipped { 0.0 } else { s.record.seconds },
            "messages": s.record.messages,
        })).collect::<Vec<_>>(),
    });
    o.out_dir.write(
        "run.json",
        serde_json::to_string_pretty(&run)
            .unwrap_or_default()
            .as_bytes(),
    )?;
    o.out_dir.compact()?;
    Ok(doc)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_model_is_read_between_its_points_and_not_beyond_its_ends() {
        let p = |t: f64, b: f64| CurvePoint {
            tension_n: t,
            bend_deg: b,
        };
        let c = ModelCurve {
            dataset: "d".into(),
            joint: 1,
            model: "m".into(),
            domain: super::super::curves::Domain {
                tension_min_n: 1.0,
                tension_max_n: 2.0,
                bend_min_deg: 10.0,
                bend_max_deg: 20.0,
            },
            points: vec![p(1.0, 10.0), p(2.0, 20.0)],
            extrapolated_below: vec![p(0.5, 4.0), p(1.0, 10.0)],
            extrapolated_above: vec![],
        };
        assert_eq!(model_at(&c, 1.5), Some((15.0, true)));
        assert_eq!(model_at(&c, 0.75), Some((7.0, false)));
        assert_eq!(model_at(&c, 2.5), None);
    }
}
