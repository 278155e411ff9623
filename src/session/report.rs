//! The session report (`report.html`, `report.md`): built only from what the stages wrote to
//! disk (so a re-run that skips every stage reports the same), plus model curves recomputed in
//! memory from the same measured inputs.

use super::pipeline::{load_multi, load_single, multi_inputs, single_inputs, SessionOutcome};
use super::record::StageStatus;
use crate::camera::read_calibration;
use crate::modulus::data::average_cases;
use crate::output::{Cell, Table};
use crate::plot::{Chart, Series};
use crate::report::{AlertLevel, Block, Document, Section};
use std::collections::BTreeMap;
use std::path::Path;

/// Reads a CSV file as a report table (every cell as text). `max_rows` truncates, with a note.
pub fn csv_table(path: &Path, title: &str, max_rows: usize) -> Option<Table> {
    let mut r = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .flexible(true)
        .from_path(path)
        .ok()?;
    let header: Vec<String> = r.headers().ok()?.iter().map(String::from).collect();
    let h: Vec<&str> = header.iter().map(String::as_str).collect();
    let mut t = Table::new(title, &h);
    let mut n = 0;
    for rec in r.records().flatten() {
        n += 1;
        if n <= max_rows {
            t.push(rec.iter().map(Cell::text).collect());
        }
    }
    if n > max_rows {
        t.title = format!(
            "{title} (first {max_rows} of {n} rows; all in {})",
            path.display()
        );
    }
    Some(t)
}

/// One row of a measured angles.csv.
#[derive(Debug, Clone)]
pub struct AngleRow {
    pub frame: String,
    pub case: u32,
    pub tension_n: f64,
    pub joint: usize,
    pub bend_deg: f64,
    pub kasa_bend_deg: f64,
    pub status: String,
    pub reason: String,
}

/// Reads `angles.csv` as written by `measure`.
pub fn read_angles(path: &Path) -> Vec<AngleRow> {
    let Ok(mut r) = csv::Reader::from_path(path) else {
        return vec![];
    };
    let Ok(h) = r.headers().cloned() else {
        return vec![];
    };
    let col = |n: &str| h.iter().position(|c| c == n);
    let (Some(cf), Some(cc), Some(ct), Some(cj), Some(cb), Some(cs), Some(cr)) = (
        col("frame"),
        col("case"),
        col("tension_n"),
        col("joint"),
        col("bend_deg"),
        col("status"),
        col("reason"),
    ) else {
        return vec![];
    };
    let ck = col("kasa_bend_deg");
    let num = |s: Option<&str>| {
        s.and_then(|v| v.trim().parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    r.records()
        .flatten()
        .map(|rec| AngleRow {
            frame: rec.get(cf).unwrap_or("").into(),
            case: rec.get(cc).and_then(|v| v.parse().ok()).unwrap_or(0),
            tension_n: num(rec.get(ct)),
            joint: rec.get(cj).and_then(|v| v.parse().ok()).unwrap_or(0),
            bend_deg: num(rec.get(cb)),
            kasa_bend_deg: ck.map_or(f64::NAN, |c| num(rec.get(c))),
            status: rec.get(cs).unwrap_or("").into(),
            reason: rec.get(cr).unwrap_or("").into(),
        })
        .collect()
}

/// True bend angle per (frame, joint) from a synthetic dataset's `truth.csv`.
pub fn read_truth(path: &Path) -> BTreeMap<(String, usize), f64> {
    let mut out = BTreeMap::new();
    let Ok(mut r) = csv::Reader::from_path(path) else {
        return out;
    };
    let Ok(h) = r.headers().cloned() else {
        return out;
    };
    let col = |n: &str| h.iter().position(|c| c == n);
    let (Some(cf), Some(cj), Some(cb)) = (col("frame"), col("joint"), col("bend_deg")) else {
        return out;
    };
    for rec in r.records().flatten() {
        if let (Some(f), Some(j), Some(b)) = (
            rec.get(cf),
            rec.get(cj).and_then(|v| v.parse::<usize>().ok()),
            rec.get(cb).and_then(|v| v.parse::<f64>().ok()),
        ) {
            out.insert((f.to_string(), j), b);
        }
    }
    out
}

/// Error statistics against ground truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthErrors {
    pub n: usize,
    pub rms_deg: f64,
    pub bias_deg: f64,
    pub max_abs_deg: f64,
}

/// Errors of the measured (non-failed) angles against truth: overall, and per joint.
pub fn truth_errors(
    rows: &[AngleRow],
    truth: &BTreeMap<(String, usize), f64>,
    kasa: bool,
) -> Option<TruthErrors> {
    let e: Vec<f64> = rows
        .iter()
        .filter(|r| r.status != "failed")
        .filter_map(|r| {
            let m = if kasa { r.kasa_bend_deg } else { r.bend_deg };
            let t = truth.get(&(r.frame.clone(), r.joint))?;
            m.is_finite().then_some(m - t)
        })
        .collect();
    if e.is_empty() {
        return None;
    }
    let n = e.len() as f64;
    Some(TruthErrors {
        n: e.len(),
        rms_deg: (e.iter().map(|x| x * x).sum::<f64>() / n).sqrt(),
        bias_deg: e.iter().sum::<f64>() / n,
        max_abs_deg: e.iter().fold(0.0, |a, x| a.max(x.abs())),
    })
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

/// Builds the report document.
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
    // Summary of the stages.
    let mut s = Section::new("Run summary");
    let ran = o.stages.iter().filter(|s| !s.skipped).count();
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
    doc.sections.push(s);
    // Problems.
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
    doc.sections.push(s);
    // Inputs.
    let mut s = Section::new("Inputs");
    let cal_dir = o.spec.calibration_dir(&o.session_dir);
    let photos = crate::dataset::list_images(&cal_dir).len();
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
    doc.sections.push(s);
    calibration_section(&mut doc, o);
    // Model curves, recomputed from the measured inputs.
    let singles = single_inputs(o);
    let multis = multi_inputs(o);
    let mspec = super::pipeline::module_spec(&singles.iter().chain(&multis).collect::<Vec<_>>());
    let fitted = load_single(&singles).ok().and_then(|(pts, _)| {
        crate::modulus::report::fit_modulus(
            &average_cases(&pts),
            &o.spec.fit.exclude_length_mm,
            None,
            &mspec,
        )
        .ok()
    });
    let validated = match (&fitted, load_single(&singles), load_multi(&multis)) {
        (Some(_), Ok((pts, _)), Ok((tables, _))) if !tables.is_empty() => {
            crate::validation::report::validate(
                &average_cases(&pts),
                &o.spec.fit.exclude_length_mm,
                &tables,
                &mspec,
                0,
                o.spec.validate.seed,
            )
            .ok()
            .map(|v| (v, tables))
        }
        _ => None,
    };
    // Per dataset.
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
    for d in &o.datasets {
        let st = &o.stages[d.stage];
        let mut s = Section::new(format!("Dataset {}", d.name));
        if st.status() == StageStatus::Failed {
            s.alert(
                AlertLevel::Failure,
                format!("not measured: {}", st.record.messages.join("; ")),
            );
            doc.sections.push(s);
            continue;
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
        let n = d.joints().max(1);
        let mut chart = Chart::new(
            format!("{}: bend angle vs tension", d.name),
            "tendon tension T (N)",
            "bend angle θ (°)",
        );
        for j in 1..=n {
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.joint == j && r.status != "failed" && r.bend_deg.is_finite())
                .map(|r| (r.tension_n, r.bend_deg))
                .collect();
            chart = chart.with(Series::points(format!("joint {j} measured"), pts, j - 1));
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
                let tp: Vec<(f64, f64)> =
                    by_t.values().map(|(t, s, n)| (*t, s / *n as f64)).collect();
                chart = chart.with(Series::dashed(
                    format!("joint {j} truth (case mean)"),
                    tp,
                    j - 1,
                ));
            }
        }
        if n == 1 {
            if let (Some(fit), Some(l)) = (&fitted, d.length_mm()) {
                let theta_max = rows
                    .iter()
                    .map(|r| r.bend_deg)
                    .filter(|v| v.is_finite())
                    .fold(0.0_f64, f64::max)
                    * 1.1;
                let curve: Vec<(f64, f64)> = (1..=40)
                    .filter_map(|k| {
                        let th = (theta_max * k as f64 / 40.0).to_radians();
                        let mu = fit.fit.predict(l, th);
                        let t = mspec.model(l, mu).ok()?.tension_n(th).ok()?;
                        (mu > 0.0 && t.is_finite()).then_some((t, th.to_degrees()))
                    })
                    .collect();
                if !curve.is_empty() {
                    chart = chart.with(Series::line(
                        "quasi-static model, fitted μ(L, θ) (Eqs 3.22–3.23, 4.5)",
                        curve,
                        5,
                    ));
                }
            }
        } else if let Some((v, tables)) = &validated {
            if let (Some(ti), Some(best)) = (
                tables.iter().position(|t| t.name == d.name),
                v.identified.get(v.best),
            ) {
                if let Some(Ok(pred)) =
                    crate::validation::identify::predictions(best, tables).get(ti)
                {
                    for j in 0..n {
                        let c: Vec<(f64, f64)> = tables[ti]
                            .rows
                            .iter()
                            .zip(pred)
                            .filter_map(|(r, p)| Some((r.tension_n, *p.get(j)?)))
                            .collect();
                        chart = chart.with(Series::line(
                            format!("joint {} virtual work ({})", j + 1, best.variant.name),
                            c,
                            j,
                        ));
                    }
                }
            }
        }
        match chart.to_svg() {
            Ok(svg) => {
                s.push(Block::Svg {
                    svg,
                    caption: format!(
                        "{}: measured bend angle per frame{}, with the model curve.",
                        d.name,
                        if truth.is_empty() {
                            ""
                        } else {
                            " and the rendered truth"
                        }
                    ),
                    file: None,
                });
            }
            Err(e) => {
                s.alert(AlertLevel::Warning, format!("plot not drawn: {e}"));
            }
        }
        if !truth.is_empty() {
            let g = truth_errors(&rows, &truth, false);
            let k = truth_errors(&rows, &truth, true);
            if let Some(g) = g {
                s.text(format!(
                    "Against ground truth: RMS {:.3}°, bias {:+.3}°, max |error| {:.3}° over {} joint measurements (Kåsa fit, Eqs 4.1–4.4, on the same centre lines: RMS {}°).",
                    g.rms_deg, g.bias_deg, g.max_abs_deg, g.n,
                    k.map_or("–".into(), |k| f(k.rms_deg, 3))
                ));
                truth_table.push(vec![
                    Cell::text(&d.name),
                    Cell::text(g.n.to_string()),
                    Cell::num(g.rms_deg, 3),
                    Cell::num(g.bias_deg, 3),
                    Cell::num(g.max_abs_deg, 3),
                    Cell::text(k.map_or("–".into(), |k| f(k.rms_deg, 3))),
                    Cell::text(k.map_or("–".into(), |k| f(k.bias_deg, 3))),
                ]);
            }
        }
        // One example overlay per dataset.
        let mut overlays: Vec<String> = std::fs::read_dir(st.dir.join("overlays"))
            .map(|rd| {
                rd.flatten()
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .filter(|n| n.ends_with(".png") && !n.starts_with('.'))
                    .collect()
            })
            .unwrap_or_default();
        overlays.sort();
        if let Some(first) = overlays.first() {
            if let Some(png) = thumbnail(&st.dir.join("overlays").join(first), 640) {
                s.push(Block::Png {
                    png,
                    caption: format!(
                        "{}: overlay of {first} (centre line, fitted arcs, angles)",
                        d.name
                    ),
                    file: Some(format!("measure/{}/overlays/{first}", d.name)),
                });
            }
        }
        doc.sections.push(s);
    }
    if !truth_table.rows.is_empty() {
        let mut s = Section::new("Measurement accuracy");
        s.text("Per dataset, the measured bend angles against the angles the frames were rendered with.");
        s.table(truth_table);
        // Insert before the per-dataset sections.
        let at = doc
            .sections
            .iter()
            .position(|x| x.title.starts_with("Dataset "))
            .unwrap_or(doc.sections.len());
        doc.sections.insert(at, s);
    }
    modulus_sections(&mut doc, o);
    doc
}

fn calibration_section(doc: &mut Document, o: &SessionOutcome) {
    let mut s = Section::new("Camera calibration");
    let Some(st) = o.stage("calibrate") else {
        return;
    };
    if st.status() == StageStatus::Failed {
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
    for (file, caption) in [
        ("per-view.svg", "Per-view RMS reprojection error"),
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
    if let Some(t) = csv_table(&st.dir.join("views.csv"), "Views", 100) {
        s.table(t);
    }
    doc.sections.push(s);
}

fn modulus_sections(doc: &mut Document, o: &SessionOutcome) {
    if let Some(st) = o.stage("fit-modulus") {
        let mut s = Section::new("Equivalent shear modulus μ(L, θ) (Eq 4.5)");
        if st.status() == StageStatus::Failed {
            s.alert(AlertLevel::Failure, st.record.messages.join("; "));
        } else {
            if let Some(svg) = read_text(&st.dir.join("mu-surface.svg")) {
                s.push(Block::Svg {
                    svg,
                    caption: "μ_exp per point (quasi-static inversion, Eqs 3.22–3.23) and the fitted Eq 4.5 surface".into(),
                    file: Some("fit-modulus/mu-surface.svg".into()),
                });
            }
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
        if st.status() == StageStatus::Failed {
            s.alert(AlertLevel::Failure, st.record.messages.join("; "));
        } else {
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
