//! Run records (`stage.json`): the content hashes that decide whether a stage is skipped.

use crate::output::OutDir;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::Path;

/// File name of a stage's run record.
pub const RECORD_FILE: &str = "stage.json";

/// How a stage ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StageStatus {
    /// Everything worked.
    Ok,
    /// It ran, but some items failed or were flagged (listed in `messages`).
    Partial,
    /// It produced nothing usable (reason in `messages`).
    Failed,
}

impl StageStatus {
    /// The status as written in stage.json (`ok`, `partial`, `failed`).
    pub fn name(self) -> &'static str {
        match self {
            StageStatus::Ok => "ok",
            StageStatus::Partial => "partial",
            StageStatus::Failed => "failed",
        }
    }
}

/// The run record of one stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageRecord {
    /// The stage's name.
    pub stage: String,
    /// The tool that wrote the record (`tendon-bench <version>`).
    pub tool: String,
    /// The build of the tool that wrote the record ([`build_id`]): a rebuilt binary (a changed
    /// measurement or model) runs every stage again although its version number is the same.
    #[serde(default)]
    pub build: String,
    /// The settings that shape the outputs (any JSON value).
    pub settings: serde_json::Value,
    /// Input file (as given, or relative to the session) → SHA-256.
    pub inputs: BTreeMap<String, String>,
    /// Output file relative to the stage folder → SHA-256.
    pub outputs: BTreeMap<String, String>,
    /// How the stage ended.
    pub status: StageStatus,
    /// What the stage reports: problems, skipped inputs, failures.
    pub messages: Vec<String>,
    /// Wall-clock time of the run that produced the outputs (s).
    pub seconds: f64,
}

/// The tool's name and version, as recorded.
pub fn tool_version() -> String {
    format!("tendon-bench {}", env!("CARGO_PKG_VERSION"))
}

/// The build of the tool: the digest of the source it was compiled from (`src/`, Cargo.toml,
/// Cargo.lock; see build.rs) and the OpenCV library it runs with. Any change of the source or
/// of OpenCV changes it, so a stage is never skipped on the strength of outputs another build
/// wrote; the binary and the test harness built from one source agree.
pub fn build_id() -> String {
    format!(
        "source {} opencv {}",
        env!("TENDON_BENCH_SOURCE_DIGEST"),
        crate::cv::opencv_version()
    )
}

/// SHA-256 of a file, hex; `None` when unreadable.
pub fn file_sha256(path: &Path) -> Option<String> {
    let bytes = std::fs::read(path).ok()?;
    Some(hex(&Sha256::digest(&bytes)))
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

/// Every regular file under `dir` (recursively, hidden entries skipped), relative, `/`-separated,
/// sorted.
pub fn list_files(dir: &Path) -> Vec<String> {
    crate::input::walk::files(dir, crate::input::walk::Descend::All).unwrap_or_default()
}

/// SHA-256 of every file under `dir`, keyed `<prefix>/<relative path>`.
pub fn hash_tree(dir: &Path, prefix: &str) -> BTreeMap<String, String> {
    list_files(dir)
        .into_iter()
        .map(|rel| {
            let sha = file_sha256(&dir.join(&rel)).unwrap_or_default();
            (format!("{prefix}/{rel}"), sha)
        })
        .collect()
}

impl StageRecord {
    /// Reads `<dir>/stage.json`, if present and well-formed.
    pub fn load(dir: &Path) -> Option<StageRecord> {
        let text = std::fs::read_to_string(dir.join(RECORD_FILE)).ok()?;
        serde_json::from_str(&text).ok()
    }

    /// True when this record was made from the same inputs and settings by this tool version,
    /// and every output is still on disk with the recorded content.
    pub fn is_current(
        &self,
        dir: &Path,
        inputs: &BTreeMap<String, String>,
        settings: &serde_json::Value,
    ) -> bool {
        self.tool == tool_version()
            && self.build == build_id()
            && &self.inputs == inputs
            && &self.settings == settings
            && self
                .outputs
                .iter()
                .all(|(rel, sha)| file_sha256(&dir.join(rel)).as_deref() == Some(sha.as_str()))
    }

    /// Hashes the tool's outputs now in `dir` into the record and writes it (atomically, last).
    /// Files in `dir` that the tool did not write are not outputs.
    pub fn finish(&mut self, dir: &OutDir) -> Result<(), crate::output::OutputError> {
        let path = dir.dir();
        self.outputs = dir
            .own_files()
            .into_iter()
            .filter(|r| r != RECORD_FILE)
            .map(|r| {
                let sha = file_sha256(&path.join(&r)).unwrap_or_default();
                (r, sha)
            })
            .collect();
        let json = serde_json::to_string_pretty(self).unwrap_or_default();
        dir.write(RECORD_FILE, json.as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn current_only_while_inputs_settings_and_outputs_match() {
        let d = tempfile::tempdir().unwrap();
        let inputs: BTreeMap<String, String> = [("in".to_string(), "abc".to_string())].into();
        let settings = serde_json::json!({"k": 1});
        let mut r = StageRecord {
            stage: "t".into(),
            tool: tool_version(),
            build: build_id(),
            settings: settings.clone(),
            inputs: inputs.clone(),
            outputs: BTreeMap::new(),
            status: StageStatus::Ok,
            messages: vec![],
            seconds: 0.0,
        };
        let out = OutDir::open(d.path(), &[], "run", crate::output::Policy::Add, true).unwrap();
        out.write("a.csv", b"x\n1\n").unwrap();
        r.finish(&out).unwrap();
        let r = StageRecord::load(d.path()).unwrap();
        assert_eq!(r.outputs.len(), 1);
        assert!(r.is_current(d.path(), &inputs, &settings));
        assert!(!r.is_current(d.path(), &inputs, &serde_json::json!({"k": 2})));
        let other: BTreeMap<String, String> = [("in".to_string(), "abd".to_string())].into();
        assert!(!r.is_current(d.path(), &other, &settings));
        std::fs::write(d.path().join("a.csv"), "x\n2\n").unwrap();
        assert!(!r.is_current(d.path(), &inputs, &settings));
    }
}
