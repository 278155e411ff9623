//! `tendon-bench run` end to end on the reduced default session (`--default-scale quick`): the
//! report renders in headless Chromium, a re-run skips every stage with byte-identical CSVs,
//! bad inputs are reported while the rest runs, a killed run resumes, and report.md equals its
//! reviewed snapshot.

use crate::browser;
use crate::util;

use browser::{test_output_dir, Browser, CHECK_FIGURES_JS};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Duration;

/// The quick default session, run once for the tests of this file: (out folder, exit code,
/// stdout).
fn quick_run() -> &'static (PathBuf, i32, String) {
    static RUN: OnceLock<(PathBuf, i32, String)> = OnceLock::new();
    RUN.get_or_init(|| {
        let out = test_output_dir("run_session").join("quick");
        let _ = std::fs::remove_dir_all(&out);
        let (code, stdout, stderr) = util::run(&[
            "run",
            "--default-scale",
            "quick",
            "--out",
            out.to_str().unwrap(),
        ]);
        eprintln!("{stderr}");
        (out, code, stdout)
    })
}

fn files(dir: &Path, ext: &str) -> BTreeMap<String, Vec<u8>> {
    fn walk(base: &Path, d: &Path, ext: &str, out: &mut BTreeMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(base, &p, ext, out);
            } else if p.extension().is_some_and(|x| x == ext) {
                let rel = p.strip_prefix(base).unwrap().to_string_lossy().into_owned();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, ext, &mut out);
    out
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let p = e.path();
        let t = to.join(e.file_name());
        if p.is_dir() {
            copy_dir(&p, &t);
        } else {
            std::fs::copy(&p, &t).unwrap();
        }
    }
}

fn run_json(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap()
}

#[test]
fn default_session_runs_end_to_end_and_the_report_renders_in_chromium() {
    let (out, code, stdout) = quick_run();
    assert_eq!(*code, 0, "{stdout}");
    let run = run_json(out);
    let stages = run["stages"].as_array().unwrap();
    let names: Vec<&str> = stages
        .iter()
        .map(|s| s["stage"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "synth",
            "calibrate",
            "measure/single-3mm",
            "measure/single-6mm",
            "measure/single-9mm",
            "measure/single-12mm",
            "measure/two-joint-6mm",
            "fit-modulus",
            "validate",
            "reproduce"
        ]
    );
    for s in stages {
        assert_eq!(s["status"], "ok", "{s}");
        let dir = out.join(if s["stage"] == "synth" {
            "session"
        } else {
            s["stage"].as_str().unwrap()
        });
        assert!(dir.join("stage.json").is_file(), "{}", dir.display());
    }
    // Calibration against the rendering camera: fx, fy within 0.5 % (the calibration's acceptance tolerance).
    let cal = std::fs::read_to_string(out.join("calibrate/camera.yml")).unwrap();
    let truth = std::fs::read_to_string(out.join("session/single-3mm/camera.yml")).unwrap();
    let fx = |yml: &str| -> f64 {
        let i = yml.find("data: [").unwrap() + 7;
        yml[i..].split(',').next().unwrap().trim().parse().unwrap()
    };
    assert!(
        (fx(&cal) / fx(&truth) - 1.0).abs() < 0.005,
        "fx {} vs {}",
        fx(&cal),
        fx(&truth)
    );
    // Measured angles against ground truth: RMS ≤ 0.3° per dataset (the moderate-conditions bound).
    for ds in [
        "single-3mm",
        "single-6mm",
        "single-9mm",
        "single-12mm",
        "two-joint-6mm",
    ] {
        let (_, a) = util::csv_rows(
            &std::fs::read_to_string(out.join(format!("measure/{ds}/angles.csv"))).unwrap(),
        );
        let (th, t) = util::csv_rows(
            &std::fs::read_to_string(out.join(format!("session/{ds}/truth.csv"))).unwrap(),
        );
        let tb = th.iter().position(|h| h == "bend_deg").unwrap();
        let e: Vec<f64> = a
            .iter()
            .map(|r| {
                let truth = t
                    .iter()
                    .find(|x| x[0] == r[0] && x[3] == r[3])
                    .map(|x| x[tb].parse::<f64>().unwrap())
                    .unwrap();
                r[5].parse::<f64>().unwrap() - truth
            })
            .collect();
        let rms = (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt();
        assert!(rms <= 0.3, "{ds}: RMS {rms}° against truth");
    }
    // The page in headless Chromium.
    let html = out.join("report.html");
    let mut b = Browser::launch().expect("chromium");
    b.open(&html).unwrap();
    let figs = b.eval(CHECK_FIGURES_JS).unwrap();
    let figs = figs.as_array().unwrap().clone();
    // 4 calibration plots (per-view RMS, coverage, residual vectors, projection uncertainty),
    // a chart and an overlay per dataset (5), a residual chart per dataset with a model curve
    // (at most 4: 12 mm has none, and a length whose fitted surface folds the model's curve
    // back none either), the μ surface, Fig 4.5 and Fig 4.7 (the two-joint module).
    let qs = tendon_bench::session::curves::CurveSet::read(&out.join("fit-modulus/curves.json"))
        .unwrap();
    let vw =
        tendon_bench::session::curves::CurveSet::read(&out.join("validate/curves.json")).unwrap();
    let mut with_curve: Vec<&str> = qs
        .curves
        .iter()
        .chain(&vw.curves)
        .map(|c| c.dataset.as_str())
        .collect();
    with_curve.sort();
    with_curve.dedup();
    assert!(with_curve.len() >= 3, "{with_curve:?}");
    assert_eq!(
        figs.len(),
        4 + 2 * 5 + with_curve.len() + 3,
        "{with_curve:?}: {figs:?}"
    );
    for f in &figs {
        assert!(
            f["shapes"].as_u64().unwrap() > 0 && f["width"].as_f64().unwrap() > 100.0,
            "figure without drawn content: {f}"
        );
    }
    let shot = b.screenshot().unwrap();
    let shot_path = test_output_dir("run_session").join("report.png");
    std::fs::write(&shot_path, &shot).unwrap();
    assert!(shot.len() > 10_000, "screenshot {} bytes", shot.len());
    check_charts_at_1280(&mut b, out);
    // The whole report at 1400 px, for a person to look at.
    let wide = b.full_page_screenshot(1400).unwrap();
    std::fs::write(
        test_output_dir("run_session").join("report-1400.png"),
        &wide,
    )
    .unwrap();
    assert!(wide.len() > 10_000, "screenshot {} bytes", wide.len());
    // The print layout: print media applies the print stylesheet (a white page, wide tables
    // wrapped, not scrolled) and the page prints to a PDF (written beside the screenshot).
    b.call(
        "Emulation.setEmulatedMedia",
        serde_json::json!({ "media": "print" }),
    )
    .unwrap();
    let style = b
        .eval(
            "(() => { const w = document.querySelector('.tablewrap'); \
             return [getComputedStyle(document.body).backgroundColor, \
             w ? getComputedStyle(w).overflowX : 'visible']; })()",
        )
        .unwrap();
    assert_eq!(
        style,
        serde_json::json!(["rgb(255, 255, 255)", "visible"]),
        "print style"
    );
    let pdf = b
        .call(
            "Page.printToPDF",
            serde_json::json!({ "printBackground": true }),
        )
        .unwrap();
    let pdf = {
        use base64::Engine as _;
        base64::engine::general_purpose::STANDARD
            .decode(pdf["data"].as_str().unwrap_or(""))
            .unwrap()
    };
    std::fs::write(test_output_dir("run_session").join("report.pdf"), &pdf).unwrap();
    assert!(
        pdf.starts_with(b"%PDF") && pdf.len() > 50_000,
        "PDF of {} bytes",
        pdf.len()
    );
    assert!(b.problems().is_empty(), "{:?}", b.problems());
    // In the page too: the element after each section's heading is its verdict.
    let verdicts = b
        .eval(
            "[...document.querySelectorAll('main > section')].map(s => \
             (s.children[1] && s.children[1].classList.contains('verdict')) ? 1 : 0)",
        )
        .unwrap();
    assert!(
        verdicts.as_array().unwrap().iter().all(|v| v == 1),
        "a section without its verdict: {verdicts}"
    );
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    for needle in [
        "## Camera calibration",
        "## Measurement accuracy",
        "## Dataset two-joint-6mm",
        "## Equivalent shear modulus",
        "## Models against the measurements",
        "## Reproduction of the dissertation's figures",
    ] {
        assert!(md.contains(needle), "report.md lacks {needle}");
    }
    // Every section opens with its verdict, one bold sentence; the calibration's names the
    // hold-out difference and its threshold.
    for section in md.split("\n## ").skip(1) {
        let first = section
            .lines()
            .skip(1)
            .find(|l| !l.trim().is_empty())
            .unwrap_or("");
        assert!(
            first.starts_with("**") && first.ends_with(".**"),
            "section {:?} does not open with its verdict: {first}",
            section.lines().next()
        );
    }
    assert!(
        md.contains("**Calibration: hold-out projection difference")
            && md.contains("px max inside the observed region — above the 1 px threshold"),
        "calibration verdict"
    );
}

/// The chart checks of the report at a 1280 px wide viewport, written to
/// `chart-checks.json` beside the screenshots:
/// - every point of every solid model curve (`data-points`, and the drawn polyline mapped back
///   through the plot frame) lies inside the curve's declared domain (tolerances
///   `browser::DOMAIN_TOL_REL`, `browser::DRAWN_TOL_PX`); every dashed part is labelled
///   "extrapolated" and lies outside the domain but for the point joining the solid part; every
///   curve of `fit-modulus/curves.json` and `validate/curves.json` is drawn;
/// - every measured point has its error bar element;
/// - no two text boxes of a figure (SVG texts and the caption) overlap by more than
///   `browser::TEXT_OVERLAP_PX` in both directions (the report's charts and the pictures the
///   calibrate stage draws alike);
/// - the page does not scroll sideways: `scrollWidth` ≤ 1280 and no element outside a
///   scrolling box reaches beyond 1280 px.
fn check_charts_at_1280(b: &mut Browser, out: &Path) {
    use tendon_bench::session::curves::CurveSet;
    b.set_viewport(1280, 2000).unwrap();
    let charts = b.eval(&browser::check_charts_js()).unwrap();
    std::fs::write(
        test_output_dir("run_session").join("chart-checks.json"),
        serde_json::to_string_pretty(&charts).unwrap(),
    )
    .unwrap();
    let charts = charts.as_array().unwrap();
    let (mut curves, mut curve_points, mut drawn_points, mut dashed) = (0, 0, 0, 0);
    let (mut measured, mut measured_points, mut texts) = (0, 0, 0);
    for c in charts {
        for m in c["models"].as_array().unwrap() {
            assert!(
                m["outside"].as_array().unwrap().is_empty()
                    && m["drawnOutside"].as_array().unwrap().is_empty(),
                "model curve point outside its domain in figure {}: {m}",
                c["index"]
            );
            assert_eq!(m["dashed"], false, "solid model curve drawn dashed: {m}");
            assert!(m["points"].as_u64().unwrap() >= 2, "{m}");
            curves += 1;
            curve_points += m["points"].as_u64().unwrap();
            drawn_points += m["drawn"].as_u64().unwrap();
        }
        for e in c["extrapolated"].as_array().unwrap() {
            assert!(
                e["inside"].as_array().unwrap().is_empty()
                    && e["dashed"] == true
                    && e["labelled"] == true,
                "extrapolated part inside its domain, solid or unlabelled: {e}"
            );
            dashed += 1;
        }
        for m in c["measured"].as_array().unwrap() {
            let n = m["points"].as_u64().unwrap();
            assert!(
                m["missing"].as_array().unwrap().is_empty()
                    && m["bars"].as_u64() == Some(n)
                    && m["dots"].as_u64() == Some(n)
                    && m["empty"] == 0,
                "measured points without their error bar in figure {}: {m}",
                c["index"]
            );
            measured += 1;
            measured_points += n;
        }
        let overlaps = c["overlaps"].as_array().unwrap();
        texts += c["texts"].as_u64().unwrap();
        assert!(
            overlaps.is_empty(),
            "overlapping text in figure {} ({} {}): {overlaps:?}",
            c["index"],
            c["file"],
            c["caption"]
        );
    }
    // Every curve the model stages wrote is drawn, in some chart, inside its domain.
    for stage in ["fit-modulus", "validate"] {
        let set = CurveSet::read(&out.join(stage).join("curves.json")).unwrap();
        for k in &set.curves {
            assert!(
                charts.iter().any(|c| c["models"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .any(|m| m["dataset"] == k.dataset.as_str() && m["joint"] == k.joint)),
                "{stage}: curve of {} joint {} not drawn",
                k.dataset,
                k.joint
            );
        }
    }
    assert!(
        curves >= 5 && measured >= 6 && dashed >= 1,
        "{curves} curves, {measured} measured series, {dashed} dashed"
    );
    // Figs 4.5 (every single module) and 4.7 (the two-joint module) inline, with error bars and
    // model curves (their domains checked above), dashed beyond the data where extrapolated.
    let fig = |n: &str| -> &serde_json::Value {
        let found: Vec<_> = charts.iter().filter(|c| c["figure"] == n).collect();
        assert_eq!(found.len(), 1, "Fig {n} once in report.html: {found:?}");
        found[0]
    };
    let f45 = fig("4.5");
    let f47 = fig("4.7");
    // 3, 6 and 9 mm, but a length whose fitted surface folds the model back (omitted in
    // curves.json with that reason).
    let single_curves = CurveSet::read(&out.join("fit-modulus/curves.json"))
        .unwrap()
        .curves
        .len();
    assert!(single_curves >= 2);
    assert_eq!(
        f45["models"].as_array().unwrap().len(),
        single_curves,
        "3, 6, 9 mm: {f45}"
    );
    assert!(!f45["extrapolated"].as_array().unwrap().is_empty(), "{f45}");
    assert_eq!(
        f45["measured"].as_array().unwrap().len(),
        4,
        "every length: {f45}"
    );
    assert!(f45["caption"].as_str().unwrap().starts_with("Fig 4.5"));
    assert_eq!(
        f47["models"].as_array().unwrap().len(),
        2,
        "per joint: {f47}"
    );
    assert_eq!(
        f47["measured"].as_array().unwrap().len(),
        2,
        "per joint: {f47}"
    );
    for f in [f45, f47] {
        assert!(
            f["measured"]
                .as_array()
                .unwrap()
                .iter()
                .all(|m| m["bars"].as_u64().unwrap() > 0),
            "{f}"
        );
    }
    let overflow = b
        .eval(&browser::OVERFLOW_JS.replace("{width}", "1280"))
        .unwrap();
    eprintln!(
        "chart checks at 1280 px: {curves} model curves ({curve_points} points, {drawn_points} drawn vertices) inside their domains, {dashed} extrapolated parts, {measured} measured series with {measured_points} points each with its error bar, {texts} text boxes without overlap; page {overflow}"
    );
    assert!(
        overflow["scrollWidth"].as_f64().unwrap() <= 1280.0
            && overflow["wide"].as_array().unwrap().is_empty(),
        "the page scrolls sideways at 1280 px: {overflow}"
    );
}

/// report.md of the quick default session, its paths replaced by `<OUT>` and the stage times by
/// `<s>`, against the
/// reviewed snapshot `tests/snapshots/quick-report.md`: any change to the report's text or
/// numbers shows in review as a change to that file. To accept an intended change, run this
/// test with `UPDATE_SNAPSHOTS=1` and review the snapshot's diff. (The numbers are those of
/// this machine's build; another CPU's OpenCV code paths may move a last digit.)
#[test]
fn report_md_equals_its_snapshot() {
    let (out, code, _) = quick_run();
    assert_eq!(*code, 0);
    let mut md = std::fs::read_to_string(out.join("report.md")).unwrap();
    for p in [out.canonicalize().unwrap(), out.clone()] {
        md = md.replace(p.to_str().unwrap(), "<OUT>");
    }
    // The stages' times (the 4th cell of the stage table's rows) vary from run to run.
    let md: String = md
        .lines()
        .map(|l| {
            let mut c: Vec<&str> = l.split(" | ").collect();
            if l.starts_with("| ") && c.len() == 5 && (c[2] == "ran" || c[2] == "skipped") {
                c[3] = "<s>";
            }
            c.join(" | ") + "\n"
        })
        .collect();
    let snap = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots/quick-report.md");
    if std::env::var_os("UPDATE_SNAPSHOTS").is_some() {
        std::fs::write(&snap, &md).unwrap();
        return;
    }
    let want = std::fs::read_to_string(&snap).unwrap_or_default();
    if md != want {
        let new = test_output_dir("run_session").join("quick-report.md.new");
        std::fs::write(&new, &md).unwrap();
        let line = md
            .lines()
            .zip(want.lines())
            .position(|(a, b)| a != b)
            .unwrap_or_else(|| md.lines().count().min(want.lines().count()));
        panic!(
            "report.md differs from {} from line {} on (new text in {}); if the change is \
             intended, run with UPDATE_SNAPSHOTS=1 and review the diff",
            snap.display(),
            line + 1,
            new.display()
        );
    }
}

#[test]
fn rerun_on_unchanged_inputs_skips_every_stage_with_identical_csvs() {
    let (out, code, _) = quick_run();
    assert_eq!(*code, 0);
    // A copy, so the other tests keep reading the original.
    let copy = test_output_dir("run_session").join("rerun");
    let _ = std::fs::remove_dir_all(&copy);
    copy_dir(out, &copy);
    let before = files(&copy, "csv");
    assert!(before.len() > 20, "{} CSV files", before.len());
    let (code, stdout, stderr) = util::run(&[
        "run",
        "--default-scale",
        "quick",
        "--out",
        copy.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    let run = run_json(&copy);
    for s in run["stages"].as_array().unwrap() {
        assert_eq!(s["skipped"], true, "not skipped: {s}");
    }
    assert!(stdout.contains("0 ran"), "{stdout}");
    let after = files(&copy, "csv");
    assert_eq!(
        before.keys().collect::<Vec<_>>(),
        after.keys().collect::<Vec<_>>()
    );
    for (k, v) in &before {
        assert!(after[k] == *v, "{k} changed on the re-run");
    }
    // A changed setting re-runs only what depends on it.
    let toml = copy.join("session/session.toml");
    let t = std::fs::read_to_string(&toml).unwrap();
    std::fs::write(&toml, t.replace("bootstrap = 200", "bootstrap = 20")).unwrap();
    let (code, _, _) = util::run(&[
        "run",
        "--default-scale",
        "quick",
        "--out",
        copy.to_str().unwrap(),
    ]);
    // The synth stage notices its output changed and renders the session again; everything
    // downstream of unchanged content is skipped.
    assert_eq!(code, 0);
    let run = run_json(&copy);
    let ran: Vec<&str> = run["stages"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["skipped"] == false)
        .map(|s| s["stage"].as_str().unwrap())
        .collect();
    assert_eq!(ran, ["synth"], "stages that ran: {ran:?}");
}

/// The Markdown from `## Equivalent shear modulus` on: what the model stages' results give.
fn model_part(md: &str) -> &str {
    &md[md
        .find("## Equivalent shear modulus")
        .expect("modulus section")..]
}

#[test]
fn the_report_reads_the_stage_results_only_and_draws_curves_within_their_domain() {
    use tendon_bench::session::{curves::CurveSet, report::write_report, RunOptions};
    let (out, code, _) = quick_run();
    assert_eq!(*code, 0);
    let copy = test_output_dir("run_session").join("report-only");
    let _ = std::fs::remove_dir_all(&copy);
    copy_dir(out, &copy);
    let opts = RunOptions {
        session: None,
        out: copy.clone(),
        default_scale: tendon_bench::session::default::DefaultScale::Quick,
        force: false,
    };
    let outcome =
        tendon_bench::session::run_session(&opts, &tendon_bench::session::pipeline::Silent)
            .unwrap();
    assert!(outcome.stages.iter().all(|s| s.skipped));
    let before = std::fs::read_to_string(copy.join("report.md")).unwrap();
    // The curves the model stages wrote: every point inside its declared domain, tension
    // increasing (checked on reading); 12 mm is outside the surface's fitted lengths (session
    // [fit] excludes it), so its quasi-static curve is omitted with the reason, not drawn.
    let qs = CurveSet::read(&copy.join("fit-modulus/curves.json")).unwrap();
    let vw = CurveSet::read(&copy.join("validate/curves.json")).unwrap();
    // A length whose fitted μ(L, θ) makes the model's tension fold back (the quick session's
    // 12-term surface on 15 points is barely determined) is omitted with that reason too.
    let drawn: Vec<&str> = qs.curves.iter().map(|c| c.dataset.as_str()).collect();
    let folded: Vec<&str> = qs
        .omitted
        .iter()
        .filter(|o| o.reason.contains("would fold back"))
        .map(|o| o.dataset.as_str())
        .collect();
    let mut all: Vec<&str> = drawn.iter().chain(&folded).copied().collect();
    all.sort();
    assert_eq!(all, ["single-3mm", "single-6mm", "single-9mm"], "{qs:?}");
    assert!(drawn.len() >= 2, "{qs:?}");
    assert_eq!(qs.omitted.len(), 1 + folded.len(), "{:?}", qs.omitted);
    let outside: Vec<_> = qs
        .omitted
        .iter()
        .filter(|o| o.dataset == "single-12mm")
        .collect();
    assert_eq!(outside.len(), 1, "{:?}", qs.omitted);
    assert!(outside[0].reason.contains("outside the joint lengths"));
    assert_eq!(vw.curves.len(), 2, "two joints of two-joint-6mm: {vw:?}");
    assert!(before.contains("single-12mm: measured bend angle per frame"));
    assert!(before.contains("not drawn: L = 12 mm is outside the joint lengths"));
    assert!(before.contains("joint 2: virtual work ("));
    // Delete every input of the model stages (the measured angles and summaries): the report
    // still renders, and its model sections are unchanged — nothing is re-fitted from them.
    for d in std::fs::read_dir(copy.join("measure")).unwrap().flatten() {
        for f in ["angles.csv", "summary.csv"] {
            let _ = std::fs::remove_file(d.path().join(f));
        }
    }
    write_report(&outcome).unwrap();
    let after = std::fs::read_to_string(copy.join("report.md")).unwrap();
    assert_eq!(model_part(&after), model_part(&before));
    assert!(
        after.contains("joint 2: virtual work ("),
        "model curves still drawn"
    );
}

#[test]
fn bad_inputs_are_reported_and_the_other_datasets_still_run() {
    let (out, code, _) = quick_run();
    assert_eq!(*code, 0);
    let root = test_output_dir("run_session").join("bad");
    let _ = std::fs::remove_dir_all(&root);
    let session = root.join("session");
    std::fs::create_dir_all(&session).unwrap();
    // No calibration photos: the configured folder does not exist.
    std::fs::write(
        session.join("session.toml"),
        "[calibration]\nfolder = \"photos\"\nboard = \"9x6\"\nsquare_mm = 2.2\n",
    )
    .unwrap();
    copy_dir(&out.join("session/single-6mm"), &session.join("good"));
    std::fs::create_dir_all(session.join("empty")).unwrap();
    copy_dir(&out.join("session/single-3mm"), &session.join("bad-rig"));
    // Every joint of this one fails (its rig names a colour the marker is not): the fit goes
    // on with the good dataset and says which was left out.
    copy_dir(&out.join("session/single-9mm"), &session.join("no-marker"));
    let rig = session.join("no-marker/rig.toml");
    let t = std::fs::read_to_string(&rig).unwrap();
    std::fs::write(&rig, t.replace("colour = \"red\"", "colour = \"blue\"")).unwrap();
    let rig = session.join("bad-rig/rig.toml");
    let t = std::fs::read_to_string(&rig).unwrap();
    std::fs::write(
        &rig,
        t.replace("square_mm = 2", "square_mm = 2\nsquare_size = 2"),
    )
    .unwrap();
    let before = files(&session, "csv");
    let o = root.join("out");
    let (code, stdout, stderr) = util::run(&[
        "run",
        "--session",
        session.to_str().unwrap(),
        "--out",
        o.to_str().unwrap(),
    ]);
    assert_eq!(code, 3, "{stdout}\n{stderr}");
    // Nothing was written into the session folder.
    assert_eq!(files(&session, "csv").len(), before.len());
    assert!(!session.join("good/angles.csv").exists());
    let run = run_json(&o);
    let status = |name: &str| -> String {
        run["stages"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["stage"] == name)
            .map(|s| s["status"].as_str().unwrap().to_string())
            .unwrap_or_else(|| panic!("no stage {name}"))
    };
    assert_eq!(status("calibrate"), "failed");
    // The session asked for a calibration that failed: the good dataset is measured with its
    // rig's own file, and says so.
    assert_eq!(status("measure/good"), "partial");
    let good = std::fs::read_to_string(o.join("measure/good/stage.json")).unwrap();
    assert!(
        good.contains("the session's calibration failed")
            && good.contains("rig.toml names instead"),
        "{good}"
    );
    assert_eq!(status("measure/empty"), "failed");
    assert_eq!(status("measure/bad-rig"), "failed");
    assert_eq!(status("measure/no-marker"), "partial");
    assert_eq!(status("fit-modulus"), "partial");
    let fit = std::fs::read_to_string(o.join("fit-modulus/stage.json")).unwrap();
    assert!(
        fit.contains("dataset no-marker left out") && fit.contains("no usable data rows"),
        "{fit}"
    );
    assert!(o.join("fit-modulus/module-geometry.csv").is_file());
    // The fit names the datasets it used, not the one left out.
    let md = std::fs::read_to_string(o.join("fit-modulus/fit-modulus.md")).unwrap();
    let input = md.lines().find(|l| l.starts_with("Input: ")).unwrap();
    assert!(
        input.contains("good") && !input.contains("no-marker"),
        "{input}"
    );
    assert!(o.join("measure/good/angles.csv").is_file());
    let md = std::fs::read_to_string(o.join("report.md")).unwrap();
    assert!(md.contains("no calibration photos"), "{md}");
    assert!(md.contains("empty dataset"), "{md}");
    assert!(
        md.contains("bad-rig/rig.toml") && md.contains("square_size"),
        "the rig error names the file and key"
    );
    assert!(stdout.contains("FAILED"), "{stdout}");
    // --out inside the session folder is refused.
    let (code, _, stderr) = util::run(&[
        "run",
        "--session",
        session.to_str().unwrap(),
        "--out",
        session.join("out").to_str().unwrap(),
    ]);
    assert_eq!(code, 1);
    assert!(stderr.contains("inside the session folder"), "{stderr}");
}

#[test]
fn a_killed_run_leaves_no_partial_file_and_resumes() {
    let out = test_output_dir("run_session").join("killed");
    let _ = std::fs::remove_dir_all(&out);
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_tendon-bench"))
        .args([
            "run",
            "--default-scale",
            "quick",
            "--out",
            out.to_str().unwrap(),
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Kill at a point the test proves the run reached: the calibrate stage's record exists
    // (synth and calibrate are finished, their records written last) while the run is still
    // going (the measure stages follow).
    let record = out.join("calibrate/stage.json");
    let t0 = std::time::Instant::now();
    while !record.is_file()
        && child.try_wait().unwrap().is_none()
        && t0.elapsed() < Duration::from_secs(300)
    {
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(record.is_file(), "the calibrate stage never finished");
    assert!(
        child.try_wait().unwrap().is_none(),
        "the run ended before it could be killed"
    );
    let _ = child.kill();
    let _ = child.wait();
    let (code, stdout, stderr) = util::run(&[
        "run",
        "--default-scale",
        "quick",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    // The re-run resumes: at least the two stages finished before the kill are skipped.
    let summary = format!("{stdout}\n{stderr}");
    let skipped: usize = summary
        .split(" ran, ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no stage summary in:\n{summary}"));
    assert!(skipped >= 2, "{skipped} stages skipped:\n{summary}");
    fn temporaries(d: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                temporaries(&p, out);
            } else if e.file_name().to_string_lossy().contains(".tmp-") {
                out.push(p);
            }
        }
    }
    let mut tmp = Vec::new();
    temporaries(&out, &mut tmp);
    assert!(tmp.is_empty(), "temporary files left: {tmp:?}");
    assert!(out.join("report.html").is_file());
}

#[test]
fn a_malformed_session_toml_or_missing_session_is_named() {
    let (code, _, stderr) = util::run(&[
        "run",
        "--session",
        "/nonexistent/session",
        "--out",
        test_output_dir("run_session")
            .join("none")
            .to_str()
            .unwrap(),
    ]);
    assert_eq!(code, 1);
    assert!(
        stderr.contains("/nonexistent/session: no such session folder"),
        "{stderr}"
    );
    let root = test_output_dir("run_session").join("malformed");
    let _ = std::fs::remove_dir_all(&root);
    let session = root.join("session");
    std::fs::create_dir_all(&session).unwrap();
    std::fs::write(
        session.join("session.toml"),
        "[calibration]\nboard = \"9x6\"\nsquare_mm = 25\n[measure]\nmethod = \"kasa\"\noverlay = 2\n",
    )
    .unwrap();
    let o = root.join("out");
    let (code, stdout, stderr) = util::run(&[
        "run",
        "--session",
        session.to_str().unwrap(),
        "--out",
        o.to_str().unwrap(),
    ]);
    assert_eq!(code, 3, "{stdout}\n{stderr}");
    let md = std::fs::read_to_string(o.join("report.md")).unwrap();
    assert!(
        md.contains("session.toml") && md.contains("overlay") && md.contains("line 6"),
        "the problem names the file, key and line: {md}"
    );
    assert!(md.contains("no dataset folder"), "{md}");
}

/// One truncated JPEG in the two-joint dataset and a single-module dataset whose rig.toml gives
/// another module (4 mm vertebrae, 1.2 mm tendon offset): the run completes every stage (ok or
/// partial) with exit 3 and names the frame; validate still compares the virtual-work model with
/// what was measured; the changed dataset is modelled with its rig's geometry (μ_exp equal to
/// the quasi-static model inverted directly with that geometry, to the 1e-4 N/mm² the CSV's
/// rounding allows).
#[test]
fn one_bad_frame_and_a_rig_of_its_own_geometry_complete_the_chain() {
    use tendon_bench::mechanics::ModuleDimensions;
    use tendon_bench::modulus::invert::InversionModel;
    let (out, code, _) = quick_run();
    assert_eq!(*code, 0);
    let root = test_output_dir("run_session").join("bad-frame");
    let _ = std::fs::remove_dir_all(&root);
    let session = root.join("session");
    copy_dir(&out.join("session"), &session);
    let _ = std::fs::remove_file(session.join("stage.json"));
    let _ = std::fs::remove_file(session.join(".tendon-bench-files"));
    let frame = session.join("two-joint-6mm/frames/f0003.jpg");
    let bytes = std::fs::read(&frame).unwrap();
    std::fs::write(&frame, &bytes[..bytes.len() / 2]).unwrap();
    let rig = session.join("single-9mm/rig.toml");
    let t = std::fs::read_to_string(&rig).unwrap();
    let t = t
        .replace("vertebra_length_mm = 5", "vertebra_length_mm = 4")
        .replace("tendon_offset_mm = 1\n", "tendon_offset_mm = 1.2\n");
    assert!(t.contains("vertebra_length_mm = 4") && t.contains("tendon_offset_mm = 1.2"));
    std::fs::write(&rig, t).unwrap();
    let o = root.join("out");
    let (code, stdout, stderr) = util::run(&[
        "run",
        "--session",
        session.to_str().unwrap(),
        "--out",
        o.to_str().unwrap(),
    ]);
    assert_eq!(code, 3, "{stdout}\n{stderr}");
    let run = run_json(&o);
    for s in run["stages"].as_array().unwrap() {
        let status = s["status"].as_str().unwrap();
        assert!(
            status == "ok" || status == "partial" || status == "skipped",
            "stage {} is {status}",
            s["stage"]
        );
    }
    let md = std::fs::read_to_string(o.join("report.md")).unwrap();
    assert!(md.contains("f0003.jpg"), "the report names the bad frame");
    // Validate compared the virtual-work model with the two-joint module's other frames.
    let vw = std::fs::read_to_string(o.join("validate/vw-assumed.csv")).unwrap();
    let row = vw
        .lines()
        .find(|l| l.starts_with("two-joint-6mm,"))
        .unwrap_or_else(|| panic!("{vw}"));
    let rms: f64 = row.split(',').nth(3).unwrap().parse().unwrap();
    assert!(rms.is_finite() && rms > 0.0, "{row}");
    // The 9 mm module's geometry is its rig's.
    let geometry = std::fs::read_to_string(o.join("fit-modulus/module-geometry.csv")).unwrap();
    assert!(
        geometry
            .lines()
            .any(|l| l.contains("4.000,3.000,4.000,1.200")),
        "{geometry}"
    );
    let points = std::fs::read_to_string(o.join("fit-modulus/points.csv")).unwrap();
    let rig_module = ModuleDimensions {
        vertebra_length_mm: 4.0,
        tendon_offset_mm: 1.2,
        ..ModuleDimensions::default()
    };
    let spec = InversionModel::default();
    let mut checked = 0;
    for line in points.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let length_mm: f64 = f[0].parse().unwrap();
        if length_mm != 9.0 || f[3].is_empty() {
            continue;
        }
        let (tension_n, bend_deg, mu_exp): (f64, f64, f64) = (
            f[1].parse().unwrap(),
            f[2].parse().unwrap(),
            f[3].parse().unwrap(),
        );
        let direct = spec.invert(&rig_module, 9.0, tension_n, bend_deg).unwrap();
        let nominal = spec
            .invert(&ModuleDimensions::default(), 9.0, tension_n, bend_deg)
            .unwrap();
        assert!((mu_exp - direct).abs() < 1e-4, "{line}: direct {direct}");
        assert!((nominal - direct).abs() > 1e-3, "the geometry matters here");
        checked += 1;
    }
    assert!(checked >= 3, "{points}");
}

/// What the model stages and the measurement depend on beyond the dataset folders' files is an
/// input of their run records: a calibration file rig.toml names outside the dataset folder
/// (one file shared by a lab's datasets), and rig.toml's `[module]` geometry the models use.
/// Before, a changed shared calibration left every stage skipped with the old angles (0.05°
/// against truth kept where a fresh run gave 0.27°), and an edited tube diameter left
/// fit-modulus's μ of the old geometry (25 % off) with status ok.
#[test]
fn a_shared_calibration_or_an_edited_module_geometry_runs_its_stages_again() {
    let (out, code, _) = quick_run();
    assert_eq!(*code, 0);
    let root = test_output_dir("run_session").join("stale");
    let _ = std::fs::remove_dir_all(&root);
    let session = root.join("session");
    std::fs::create_dir_all(&session).unwrap();
    // No [calibration]: each dataset is measured with its rig's own file, here one file beside
    // the datasets.
    std::fs::write(session.join("session.toml"), "title = \"stale\"\n").unwrap();
    for d in ["single-3mm", "single-6mm"] {
        copy_dir(&out.join("session").join(d), &session.join(d));
        std::fs::remove_file(session.join(d).join("camera.yml")).unwrap();
        let rig = session.join(d).join("rig.toml");
        let t = std::fs::read_to_string(&rig).unwrap();
        std::fs::write(
            &rig,
            t.replace(
                "calibration = \"camera.yml\"",
                "calibration = \"../camera.yml\"",
            ),
        )
        .unwrap();
    }
    let cam = session.join("camera.yml");
    std::fs::copy(out.join("session/single-3mm/camera.yml"), &cam).unwrap();
    let o = root.join("out");
    let run = || {
        let (code, stdout, stderr) = util::run(&[
            "run",
            "--session",
            session.to_str().unwrap(),
            "--out",
            o.to_str().unwrap(),
        ]);
        assert!(code == 0 || code == 3, "{stdout}\n{stderr}");
        let mut ran: Vec<String> = run_json(&o)["stages"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|s| s["skipped"] == false)
            .map(|s| s["stage"].as_str().unwrap().to_string())
            .collect();
        ran.sort();
        ran
    };
    run();
    assert_eq!(
        run(),
        Vec::<String>::new(),
        "unchanged: every stage skipped"
    );
    // The shared calibration's focal length changes: both measurements and what follows run.
    let t = std::fs::read_to_string(&cam).unwrap();
    assert!(t.contains("[ 1152., 0.,"), "{t}");
    std::fs::write(&cam, t.replace("[ 1152., 0.,", "[ 1150., 0.,")).unwrap();
    let ran = run();
    for s in [
        "measure/single-3mm",
        "measure/single-6mm",
        "fit-modulus",
        "validate",
    ] {
        assert!(ran.iter().any(|r| r == s), "{s} did not run: {ran:?}");
    }
    // The 6 mm module's tube is thicker: its measurement is unchanged (the rig file changed,
    // so it runs, with the same angles) and the model stages run with the new geometry.
    let before = std::fs::read(o.join("measure/single-6mm/angles.csv")).unwrap();
    let rig = session.join("single-6mm/rig.toml");
    let t = std::fs::read_to_string(&rig).unwrap();
    std::fs::write(
        &rig,
        t.replace("tube_outer_diameter_mm = 4", "tube_outer_diameter_mm = 4.4"),
    )
    .unwrap();
    let ran = run();
    for s in ["fit-modulus", "validate"] {
        assert!(ran.iter().any(|r| r == s), "{s} did not run: {ran:?}");
    }
    assert_eq!(
        std::fs::read(o.join("measure/single-6mm/angles.csv")).unwrap(),
        before
    );
    let geometry = std::fs::read_to_string(o.join("fit-modulus/module-geometry.csv")).unwrap();
    assert!(geometry.contains("4.400"), "{geometry}");
    // A dataset taken out of the session: its earlier results (the tool's files) leave the
    // output folder.
    std::fs::write(
        session.join("session.toml"),
        "title = \"stale\"\ndatasets = [\"single-6mm\"]\n",
    )
    .unwrap();
    run();
    assert!(!o.join("measure/single-3mm").exists());
    assert!(o.join("measure/single-6mm/angles.csv").is_file());
}

/// A dataset whose own calibration (the file its rig.toml names) is not the camera the session
/// calibrated is flagged: its frames are measured with the session's calibration, which a
/// k₁ off by 0.04 made biased by up to 7σ with status ok.
#[test]
fn a_dataset_with_another_cameras_calibration_is_flagged() {
    let (out, code, _) = quick_run();
    assert_eq!(*code, 0);
    let root = test_output_dir("run_session").join("own-camera");
    let _ = std::fs::remove_dir_all(&root);
    let session = root.join("session");
    std::fs::create_dir_all(&session).unwrap();
    std::fs::copy(
        out.join("session/session.toml"),
        session.join("session.toml"),
    )
    .unwrap();
    copy_dir(
        &out.join("session/calibration"),
        &session.join("calibration"),
    );
    for d in ["single-6mm", "single-9mm"] {
        copy_dir(&out.join("session").join(d), &session.join(d));
    }
    let cam = session.join("single-9mm/camera.yml");
    let t = std::fs::read_to_string(&cam).unwrap();
    assert!(t.contains("[ -8.0000000000000002e-02,"), "{t}");
    std::fs::write(
        &cam,
        t.replace("[ -8.0000000000000002e-02,", "[ -4.0000000000000001e-02,"),
    )
    .unwrap();
    let o = root.join("out");
    let (code, stdout, stderr) = util::run(&[
        "run",
        "--session",
        session.to_str().unwrap(),
        "--out",
        o.to_str().unwrap(),
    ]);
    assert_eq!(code, 3, "{stdout}\n{stderr}");
    let run = run_json(&o);
    let stage = |name: &str| {
        run["stages"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["stage"] == name)
            .unwrap_or_else(|| panic!("no stage {name}"))
            .clone()
    };
    assert_eq!(stage("measure/single-6mm")["status"], "ok");
    let s9 = stage("measure/single-9mm");
    assert_eq!(s9["status"], "partial", "{s9}");
    let record = std::fs::read_to_string(o.join("measure/single-9mm/stage.json")).unwrap();
    assert!(
        record.contains("single-9mm/camera.yml differs from the session's by up to")
            && record.contains("calibrate/camera.yml"),
        "{record}"
    );
}
