//! Helpers shared by the integration tests.
#![allow(dead_code)]

use assert_cmd::Command;

/// The real `tendon-bench` binary.
pub fn bin() -> Command {
    Command::cargo_bin("tendon-bench").expect("binary built")
}

/// Runs the binary and returns (exit code, stdout, stderr).
pub fn run(args: &[&str]) -> (i32, String, String) {
    let out = bin().args(args).output().expect("binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Parses CSV text into a header and rows of strings.
pub fn csv_rows(text: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_reader(text.as_bytes());
    let header = r
        .headers()
        .expect("header")
        .iter()
        .map(String::from)
        .collect();
    let rows = r
        .records()
        .map(|x| x.expect("row").iter().map(String::from).collect())
        .collect();
    (header, rows)
}

/// Runs `args`, expects a usage error (2) or a refusal (1) whose message names the flag, the
/// value given and the bound.
pub fn assert_refused(args: &[&str], flag: &str, value: &str, bound: &str) {
    let (code, _, err) = run(args);
    assert!(code == 1 || code == 2, "{args:?}: exit {code}, {err}");
    for part in [flag, value, bound] {
        assert!(err.contains(part), "{args:?}: '{part}' not in: {err}");
    }
}

/// Runs the binary in `cwd` with `stdin` fed in; returns (exit code, stdout, stderr).
pub fn run_with(args: &[&str], stdin: &[u8], cwd: &std::path::Path) -> (i32, String, String) {
    let out = bin()
        .args(args)
        .current_dir(cwd)
        .write_stdin(stdin.to_vec())
        .output()
        .expect("binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}
