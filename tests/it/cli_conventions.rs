//! The command-line conventions, checked over every subcommand by one table: what each
//! command writes (`--out` a file or a folder), reads (`-` for stdin) and prints (`--format
//! json`). For every row that writes: a second run without `--force` is refused (exit code 1,
//! a message naming `--force`), with `--force` it succeeds; `--out -` goes to stdout or is
//! refused with a message — never a file named `-`; `--format json` parses as JSON. A command
//! the table leaves out fails the test; exceptions carry their reason in the row.

use crate::calib_fixtures::{small_views, write_views};
use crate::util::{run, run_with};
use std::path::{Path, PathBuf};

/// What `--out` names for a row.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Writes {
    /// A single file (this extension): refused when it exists, `-` is stdout.
    File(&'static str),
    /// A file of images or a calibration set: refused when it exists, `-` refused.
    FileNoStdout(&'static str),
    /// A folder: earlier results refused, `--out -` refused.
    Folder,
    /// Nothing written through `--out` (the reason).
    Nothing(&'static str),
}

/// One subcommand variant and its conventions.
struct Row {
    /// The top-level subcommand it covers.
    command: &'static str,
    args: Vec<String>,
    writes: Writes,
    /// Prints a table: `--format json` parses as JSON (`None`: why not).
    json: Result<(), &'static str>,
}

fn row(command: &'static str, args: &[&str], writes: Writes, json: bool) -> Row {
    Row {
        command,
        args: args.iter().map(|s| s.to_string()).collect(),
        writes,
        json: if json { Ok(()) } else { Err("prints no table") },
    }
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn ok(code: i32) -> bool {
    code == 0 || code == 3
}

/// The subcommands `--help` lists.
fn subcommands() -> Vec<String> {
    let (_, help, _) = run(&["--help"]);
    help.lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .map(String::from)
        .collect()
}

#[test]
fn every_subcommand_follows_the_conventions() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    // Fixtures: calibration views (320 × 240), a one-frame dataset (480 × 270), a print-model
    // measurement file.
    let views = d.join("views");
    write_views(&views, &small_views(6, 5));
    let dataset = d.join("dataset");
    let synth_args = [
        "synth",
        "--width-px",
        "480",
        "--height-px",
        "270",
        "--angles-deg",
        "12",
        "--cases",
        "1",
    ];
    let mut a: Vec<&str> = synth_args.to_vec();
    a.extend(["--out", s(&dataset)]);
    let (code, _, err) = run(&a);
    assert_eq!(code, 0, "synth: {err}");
    let parts = d.join("parts.csv");
    let (code, _, err) = run(&["print-model", "simulate", "--out", s(&parts)]);
    assert_eq!(code, 0, "simulate: {err}");
    let cam = d.join("cam.yml");
    let calibrate = [
        "calibrate",
        s(&views),
        "--board",
        "7x5",
        "--square-mm",
        "20",
        "--no-holdout",
    ];
    let mut a: Vec<&str> = calibrate.to_vec();
    a.extend(["--out", s(&cam)]);
    let (code, _, err) = run(&a);
    assert!(ok(code), "calibrate: {err}");
    let image = views.join("view00.png");

    let rows = vec![
        Row {
            command: "run",
            args: vec![],
            writes: Writes::Nothing(
                "resumes: a stage whose record is current is kept, --force runs it again (run_session tests)",
            ),
            json: Err("prints a one-screen summary; report.md and the stage records are the results"),
        },
        row("model", &["model", "moment", "--theta-deg", "0:30:10"], Writes::File("csv"), true),
        row("model", &["model", "vw", "--tension-n", "1,2"], Writes::File("csv"), true),
        row("fit-modulus", &["fit-modulus"], Writes::Folder, true),
        row("validate", &["validate", "--bootstrap", "0"], Writes::Folder, true),
        row("reproduce", &["reproduce"], Writes::Folder, true),
        row("print-model", &["print-model", "predict", "--all"], Writes::File("csv"), true),
        row("print-model", &["print-model", "fit", s(&parts)], Writes::Folder, true),
        row("print-model", &["print-model", "check"], Writes::Nothing("reads only"), true),
        Row {
            json: Err("writes a measurement CSV (the input format of fit), not a table"),
            ..row("print-model", &["print-model", "simulate", "--duplicates", "1"], Writes::File("csv"), false)
        },
        row("kinematics", &["kinematics", "fk", "--motion", "A"], Writes::File("csv"), true),
        row("kinematics", &["kinematics", "ik", "--motion", "A"], Writes::File("csv"), true),
        row("kinematics", &["kinematics", "jacobian"], Writes::File("csv"), true),
        row(
            "kinematics",
            &["kinematics", "grid", "--elevations", "2", "--azimuths", "2"],
            Writes::Folder,
            true,
        ),
        row("kinematics", &["kinematics", "draw", "--motion", "A"], Writes::File("svg"), false),
        row("pose-error", &["pose-error"], Writes::File("csv"), true),
        row("design-opt", &["design-opt", "--bounds", "relaxed"], Writes::File("csv"), true),
        Row {
            json: Err("prints the calibration report (Markdown); <stem>.views.csv holds its table"),
            ..row("calibrate", &calibrate, Writes::FileNoStdout("yml"), false)
        },
        row(
            "undistort",
            &["undistort", "--calib", s(&cam), s(&image)],
            Writes::FileNoStdout("png"),
            true,
        ),
        Row {
            json: Err("prints one problem a line (none here)"),
            ..row("dataset", &["dataset", "check", s(&dataset)], Writes::Nothing("reads only"), false)
        },
        row("measure", &["measure", s(&dataset)], Writes::Folder, false),
        row("synth", &synth_args, Writes::Folder, false),
        row(
            "init",
            &[],
            Writes::Nothing("never overwrites: a second run keeps every file (checked below)"),
            false,
        ),
        row(
            "capture",
            &[],
            Writes::Nothing("needs a camera or video source (tests/it/capture.rs)"),
            false,
        ),
        row("completions", &["completions", "bash"], Writes::Nothing("stdout only"), false),
        row("man", &["man"], Writes::Folder, false),
    ];

    // Every subcommand has a row.
    for c in subcommands() {
        assert!(
            rows.iter().any(|r| r.command == c),
            "no conventions row for `{c}`"
        );
    }

    for (i, r) in rows.iter().enumerate() {
        if r.args.is_empty() {
            continue;
        }
        let args: Vec<&str> = r.args.iter().map(String::as_str).collect();
        let work = d.join(format!("row{i}"));
        std::fs::create_dir_all(&work).unwrap();
        let out: PathBuf = match r.writes {
            Writes::File(ext) | Writes::FileNoStdout(ext) => work.join(format!("out.{ext}")),
            _ => work.join("out"),
        };
        let with = |extra: &[&str]| -> Vec<String> {
            args.iter().chain(extra).map(|s| s.to_string()).collect()
        };
        let go = |a: Vec<String>| {
            let a: Vec<&str> = a.iter().map(String::as_str).collect();
            run_with(&a, b"", &work)
        };
        // --format json parses as JSON (written elsewhere than the checks below).
        if r.json.is_ok() {
            let json_out = match r.writes {
                Writes::Nothing(_) => vec![],
                _ => vec![
                    "--out".to_string(),
                    format!("json-{}", s(out.file_name().unwrap().as_ref())),
                ],
            };
            let mut a = with(&["--format", "json"]);
            a.extend(json_out);
            let (code, stdout, err) = go(a);
            assert!(ok(code), "{args:?} --format json: exit {code}: {err}");
            let v: Result<serde_json::Value, _> = serde_json::from_str(&stdout);
            assert!(v.is_ok(), "{args:?} --format json is not JSON: {stdout}");
        }
        if let Writes::Nothing(_) = r.writes {
            let (code, stdout, err) = go(with(&[]));
            assert!(ok(code), "{args:?}: exit {code}: {err}");
            assert!(
                !stdout.is_empty() || r.command == "dataset",
                "{args:?}: no output"
            );
            continue;
        }
        // Written once; a second run without --force is refused; with it, replaced.
        let (code, _, err) = go(with(&["--out", s(&out)]));
        assert!(ok(code), "{args:?} --out: exit {code}: {err}");
        assert!(out.exists(), "{args:?}: {} not written", out.display());
        let (code, _, err) = go(with(&["--out", s(&out)]));
        assert_eq!(
            code, 1,
            "{args:?}: a second run without --force must be refused: {err}"
        );
        assert!(
            err.contains("--force"),
            "{args:?}: the refusal names --force: {err}"
        );
        let (code, _, err) = go(with(&["--out", s(&out), "--force"]));
        assert!(ok(code), "{args:?} --force: exit {code}: {err}");
        // `--out -`: stdout, or refused with a message; never a file named "-".
        let (code, stdout, err) = go(with(&["--out", "-"]));
        match r.writes {
            Writes::File(_) => {
                assert!(ok(code), "{args:?} --out -: exit {code}: {err}");
                assert!(!stdout.is_empty(), "{args:?} --out -: nothing on stdout");
            }
            _ => {
                assert_eq!(code, 1, "{args:?} --out - must be refused: {err}");
                assert!(!err.is_empty(), "{args:?} --out -: no message");
            }
        }
        assert!(!work.join("-").exists(), "{args:?}: wrote a file named '-'");
    }

    // init never overwrites: the second run keeps every file.
    let session = d.join("session");
    let (code, _, err) = run(&["init", s(&session)]);
    assert_eq!(code, 0, "init: {err}");
    std::fs::write(session.join("session.toml"), "# edited\n").unwrap();
    let (code, stdout, err) = run(&["init", s(&session)]);
    assert_eq!(code, 0, "second init: {err}");
    assert!(stdout.contains("kept"), "{stdout}");
    assert_eq!(
        std::fs::read_to_string(session.join("session.toml")).unwrap(),
        "# edited\n"
    );
}

/// `-` reads stdin where a single file is read: the same results as from the file.
#[test]
fn dash_reads_stdin() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    // fit-modulus: the bundled Table 4.1 from a file and from stdin.
    let table = root.join("datasets/paper/table-4.1-reconstructed.csv");
    let text = std::fs::read(&table).unwrap();
    let (code, _, err) = run_with(&["fit-modulus", s(&table), "--out", "a"], b"", d);
    assert!(ok(code), "{err}");
    let (code, _, err) = run_with(&["fit-modulus", "-", "--out", "b"], &text, d);
    assert!(ok(code), "fit-modulus -: {err}");
    let stats = |o: &str| std::fs::read_to_string(d.join(o).join("fit-statistics.csv")).unwrap();
    assert_eq!(stats("a"), stats("b"));
    // print-model fit: a simulated measurement file from stdin.
    let (code, csv, err) = run(&["print-model", "simulate", "--duplicates", "1"]);
    assert_eq!(code, 0, "{err}");
    std::fs::write(d.join("parts.csv"), &csv).unwrap();
    let (code, from_file, err) = run_with(&["print-model", "fit", "parts.csv"], b"", d);
    assert!(ok(code), "{err}");
    let (code, from_stdin, err) = run_with(&["print-model", "fit", "-"], csv.as_bytes(), d);
    assert!(ok(code), "print-model fit -: {err}");
    let body = |s: &str| s.lines().skip(1).collect::<Vec<_>>().join("\n");
    assert_eq!(body(&from_file), body(&from_stdin));
    // kinematics: the robot description from stdin.
    let robot = std::fs::read(root.join("datasets/robot/adejokun-table-3-1.toml")).unwrap();
    let (_, bundled, _) = run_with(&["kinematics", "fk", "--format", "csv"], b"", d);
    let (code, piped, err) = run_with(
        &["kinematics", "fk", "--robot", "-", "--format", "csv"],
        &robot,
        d,
    );
    assert!(ok(code), "{err}");
    assert_eq!(bundled, piped);
    assert!(!d.join("-").exists());
}

/// `--version`: the crate version, the git commit it was built from and the OpenCV version.
#[test]
fn version_names_the_crate_the_commit_and_opencv() {
    let (code, out, _) = run(&["--version"]);
    assert_eq!(code, 0);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(
        lines[0],
        format!("tendon-bench {}", env!("CARGO_PKG_VERSION")),
        "{out}"
    );
    let commit = lines[1].strip_prefix("commit ").expect("a commit line");
    let head = std::process::Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string());
    match head {
        Some(h) => assert_eq!(commit, h, "{out}"),
        None => assert_eq!(commit, "unknown", "{out}"),
    }
    // Debian's libopencv-dev 4.6.
    assert!(lines[2].starts_with("OpenCV 4."), "{out}");
}

/// Completions cover every subcommand; `man` writes one page per subcommand.
#[test]
fn completions_and_man_pages_cover_every_subcommand() {
    let (code, bash, _) = run(&["completions", "bash"]);
    assert_eq!(code, 0);
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("man1");
    let (code, _, err) = run(&["man", "--out", s(&out)]);
    assert_eq!(code, 0, "{err}");
    for c in subcommands() {
        assert!(bash.contains(&c), "completion for {c}");
        let page = std::fs::read_to_string(out.join(format!("tendon-bench-{c}.1"))).unwrap();
        assert!(page.contains(".TH"), "{c}: a man page");
    }
}
