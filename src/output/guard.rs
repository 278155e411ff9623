//! Guarded output folders: the one place that decides where tendon-bench may write and what it
//! may delete.
//!
//! Raw frames are a lab's experiment, so three rules hold for every folder a command writes:
//!
//! 1. **Resolved paths.** The output folder and every input are resolved as the operating system
//!    would resolve them ([`resolve`]: absolute, `.` and `..` applied component by component,
//!    symlinks of every existing prefix followed). The output may not lie inside an input, and
//!    no input may lie inside the output. Every file written is proven to lie inside the resolved
//!    output folder after its parent folder exists (a symlink inside the output that points
//!    elsewhere is refused).
//! 2. **Ownership.** Every file the tool writes into an output folder is listed in that folder's
//!    journal, [`JOURNAL`], *before* it is written (a header line naming the command that owns
//!    the folder, then one relative path per line, appended). Only files journaled by the same
//!    command — and, for `run`, the outputs listed in run records (`stage.json`) of earlier
//!    versions — are ever removed or replaced: a dataset rendered by `synth` is never cleared by
//!    `measure`, whatever the flags. A file the tool did not write is *foreign*: a command
//!    refuses a folder holding foreign files unless `--force` is given, and even then never
//!    removes one; it replaces one only when it writes a file of the same name, and says so.
//! 3. **No leftovers.** Writes are atomic (temporary file in the same folder, then rename). The
//!    temporary's final name is journaled first, so temporaries of a killed run are recognised
//!    as the tool's own and removed when the folder is next opened.
//!
//! What happens to the tool's own earlier files depends on the command ([`Policy`]): `run`
//! resumes (stages whose records are current are kept), `measure` starts afresh and needs
//! `--force` to replace earlier results, `undistort` and `calibrate` add files beside others.
//!
//! This module performs every deletion and rename the tool does; nothing else calls
//! `remove_file`, `remove_dir` or `rename`.

use super::OutputError;
use std::collections::BTreeSet;
use std::fs::{self, OpenOptions};
use std::io::{self, Write};
use std::path::{Component, Path, PathBuf};
use std::sync::{Arc, Mutex};
use thiserror::Error;

/// File name of an output folder's journal: the relative path of every file the tool wrote.
pub const JOURNAL: &str = ".tendon-bench-files";

/// Run records of the session pipeline, whose `outputs` count as the tool's own files.
const LEGACY_RECORD: &str = "stage.json";

/// The journal's first line: this prefix and the owning command.
const OWNER_PREFIX: &str = "#owner ";

/// The command whose run records ([`LEGACY_RECORD`]) are adopted.
const RUN_OWNER: &str = "run";

/// At most this many foreign files are named in an error.
const NAMED_FOREIGN: usize = 5;

/// Why an output folder or path was refused.
#[derive(Debug, Error)]
pub enum GuardError {
    /// A path could not be resolved ([`resolve`]).
    #[error("{path}: cannot resolve the path: {source}")]
    Resolve {
        /// The path as given.
        path: PathBuf,
        /// The I/O error.
        source: io::Error,
    },
    /// The output lies inside (or is) an input.
    #[error(
        "output {out} {} {input} (resolved: {resolved}): tendon-bench never writes into its inputs — choose another output folder",
        inside(input)
    )]
    InsideInput {
        /// The output folder or file, as given.
        out: PathBuf,
        /// The input, as given.
        input: PathBuf,
        /// The output, resolved.
        resolved: PathBuf,
    },
    /// An input lies inside (or is) the output folder.
    #[error(
        "the input {input} lies inside the output folder {out}: a run could overwrite or remove it — choose an output folder outside the inputs"
    )]
    ContainsInput {
        /// The output folder, as given.
        out: PathBuf,
        /// The input, as given.
        input: PathBuf,
    },
    /// The output path exists and is not a folder.
    #[error("{path} exists and is not a folder")]
    NotAFolder {
        /// The output path.
        path: PathBuf,
    },
    /// `--out -` was given to a command that writes a folder.
    #[error(
        "--out -: this command writes a folder of files, which cannot go to stdout; name a folder"
    )]
    Stdout,
    /// The output folder holds files the tool did not write, and `--force` was not given.
    #[error(
        "{out} holds {count} file(s) that tendon-bench did not write ({examples}): refusing to write there without --force (even with --force they are never removed)"
    )]
    Foreign {
        /// The output folder.
        out: PathBuf,
        /// Number of foreign files.
        count: usize,
        /// The first few of them (at most 5, then "…"), comma-separated.
        examples: String,
    },
    /// The output folder holds the tool's own earlier results, and `--force` was not given.
    #[error(
        "{out} holds the results of an earlier run ({count} file(s), e.g. {examples}): pass --force to replace them, or choose another output folder"
    )]
    Existing {
        /// The output folder.
        out: PathBuf,
        /// Number of earlier result files.
        count: usize,
        /// The first few of them (at most 5, then "…"), comma-separated.
        examples: String,
    },
    /// An output name that is absolute or contains `..`.
    #[error("output name {name:?} is not a relative path of plain names (no '..', not absolute)")]
    BadName {
        /// The name given.
        name: String,
    },
    /// A file's resolved path lies outside the output folder (through a symlink).
    #[error("{path} resolves to {resolved}, outside the output folder {root}: refusing to write")]
    Escapes {
        /// The file, as shown to the user.
        path: PathBuf,
        /// Where it resolves to.
        resolved: PathBuf,
        /// The resolved output folder.
        root: PathBuf,
    },
    /// Writing would replace a file the tool did not write, and `--force` was not given.
    #[error("{path} was not written by tendon-bench: refusing to replace it without --force")]
    WouldReplaceForeign {
        /// The file.
        path: PathBuf,
    },
    /// Writing a file failed.
    #[error(transparent)]
    Output(#[from] OutputError),
}

impl From<GuardError> for OutputError {
    fn from(e: GuardError) -> OutputError {
        match e {
            GuardError::Output(o) => o,
            other => OutputError::Refused {
                message: other.to_string(),
            },
        }
    }
}

/// Resolves `path` as the operating system would when it is used: made absolute against the
/// current folder, then component by component — `.` dropped, `..` removing the previous
/// component of the path resolved so far, and every prefix that exists canonicalised (symlinks
/// followed). Unlike [`std::fs::canonicalize`] the path need not exist; unlike lexical
/// normalisation, `missing/../x` and `link/../x` resolve where the file system would put them.
pub fn resolve(path: &Path) -> Result<PathBuf, GuardError> {
    let err = |source| GuardError::Resolve {
        path: path.to_path_buf(),
        source,
    };
    let mut out = if path.is_absolute() {
        PathBuf::from("/")
    } else {
        std::env::current_dir()
            .and_then(fs::canonicalize)
            .map_err(err)?
    };
    // Once a prefix does not exist, nothing below it can be a symlink: later `..` are lexical.
    let mut exists = true;
    for c in path.components() {
        match c {
            Component::Prefix(_) | Component::RootDir | Component::CurDir => {}
            Component::ParentDir => {
                out.pop();
                exists = exists || out.exists();
            }
            Component::Normal(n) => {
                out.push(n);
                if exists {
                    match fs::symlink_metadata(&out) {
                        Ok(_) => out = fs::canonicalize(&out).unwrap_or(out),
                        Err(_) => exists = false,
                    }
                }
            }
        }
    }
    Ok(out)
}

/// True when `inner` is `outer` or lies inside it (both already resolved).
pub fn is_within(inner: &Path, outer: &Path) -> bool {
    inner.starts_with(outer)
}

/// What a command may do with the files an earlier run of the tool left in its output folder.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Policy {
    /// Keep them: the command decides what is current (`run` and its stage records).
    Resume,
    /// Results are replaced as a set: without `--force` an output folder holding earlier results
    /// is refused; with it, [`OutDir::clear`] removes them before the new ones are written.
    Fresh,
    /// Files are added beside whatever is there (foreign files too); replacing an existing file
    /// needs `--force` (`undistort`, `calibrate`).
    Add,
}

#[derive(Debug, Default)]
struct Journal {
    /// The command that owns the folder.
    owner: String,
    /// Relative paths (`/`-separated) of every file the tool wrote or is writing.
    files: BTreeSet<String>,
    /// Foreign files found when the folder was opened (relative paths).
    foreign: BTreeSet<String>,
    /// Foreign files replaced with --force.
    replaced_foreign: Vec<String>,
}

/// An output folder whose paths are all proven to lie inside it. Cheap to clone; clones and
/// sub-folders share one journal.
#[derive(Debug, Clone)]
pub struct OutDir {
    /// The resolved root of the output folder.
    root: PathBuf,
    /// The root as the user gave it (for messages).
    shown: PathBuf,
    /// This folder relative to the root (empty for the root).
    prefix: PathBuf,
    force: bool,
    policy: Policy,
    journal: Arc<Mutex<Journal>>,
}

/// Every file and symlink under `dir`, relative, `/`-separated, sorted (symlinked folders are
/// listed, not followed).
pub fn walk_files(dir: &Path) -> Vec<String> {
    fn walk(base: &Path, dir: &Path, out: &mut Vec<String>) {
        let Ok(rd) = fs::read_dir(dir) else {
            return;
        };
        for e in rd.flatten() {
            let p = e.path();
            match e.file_type() {
                Ok(t) if t.is_dir() => walk(base, &p, out),
                Ok(_) => {
                    if let Ok(rel) = p.strip_prefix(base) {
                        out.push(rel.to_string_lossy().replace('\\', "/"));
                    }
                }
                Err(_) => {}
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

/// For a temporary file name `.NAME.tmp-PID`, the name it was to become.
fn temporary_target(rel: &str) -> Option<String> {
    let (dir, name) = match rel.rsplit_once('/') {
        Some((d, n)) => (Some(d), n),
        None => (None, rel),
    };
    let inner = name.strip_prefix('.')?;
    let (target, pid) = inner.rsplit_once(".tmp-")?;
    if target.is_empty() || pid.is_empty() || !pid.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    Some(match dir {
        Some(d) => format!("{d}/{target}"),
        None => target.to_string(),
    })
}

/// Outputs listed by run records (`stage.json`) under `root`, relative to `root`, with the
/// records themselves.
fn legacy_outputs(root: &Path, files: &[String]) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for rel in files {
        let Some(dir) = rel.strip_suffix(LEGACY_RECORD) else {
            continue;
        };
        if !(dir.is_empty() || dir.ends_with('/')) {
            continue;
        }
        let Ok(text) = fs::read_to_string(root.join(rel)) else {
            continue;
        };
        let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else {
            continue;
        };
        let (Some(outputs), Some(_)) =
            (v.get("outputs").and_then(|o| o.as_object()), v.get("tool"))
        else {
            continue;
        };
        out.insert(rel.clone());
        for k in outputs.keys() {
            if plain_relative(k).is_some() {
                out.insert(format!("{dir}{k}"));
            }
        }
    }
    out
}

/// `name` as a relative path of plain components, `/`-separated; `None` otherwise.
fn plain_relative(name: &str) -> Option<String> {
    let p = Path::new(name);
    let mut parts = Vec::new();
    for c in p.components() {
        match c {
            Component::Normal(n) => parts.push(n.to_str()?.to_string()),
            _ => return None,
        }
    }
    (!parts.is_empty()).then(|| parts.join("/"))
}

fn examples(list: &[&String]) -> String {
    let mut s = list
        .iter()
        .take(NAMED_FOREIGN)
        .map(|x| x.as_str())
        .collect::<Vec<_>>()
        .join(", ");
    if list.len() > NAMED_FOREIGN {
        s.push_str(", …");
    }
    s
}

impl OutDir {
    /// Opens the output folder `out` for a command that reads `inputs` (files or folders):
    /// resolves every path, refuses overlaps, creates the folder, reads its journal, removes the
    /// temporaries a killed run of the tool left, and applies `policy` (see [`Policy`]).
    /// `owner` names the command (`run`, `measure`, `synth`, …): only files journaled by the same
    /// command count as its own.
    pub fn open(
        out: &Path,
        inputs: &[&Path],
        owner: &str,
        policy: Policy,
        force: bool,
    ) -> Result<OutDir, GuardError> {
        if out == Path::new(crate::input::STDIO) {
            return Err(GuardError::Stdout);
        }
        let root = resolve(out)?;
        check_overlap(out, &root, inputs)?;
        if root.exists() && !root.is_dir() {
            return Err(GuardError::NotAFolder {
                path: out.to_path_buf(),
            });
        }
        fs::create_dir_all(&root).map_err(|source| OutputError::Io {
            path: out.to_path_buf(),
            source,
        })?;
        // The folder exists now: resolve again (a racing symlink) and check once more.
        let root = fs::canonicalize(&root).map_err(|source| GuardError::Resolve {
            path: out.to_path_buf(),
            source,
        })?;
        check_overlap(out, &root, inputs)?;
        let on_disk = walk_files(&root);
        let mut journal = Journal {
            owner: owner.to_string(),
            ..Journal::default()
        };
        let mut other_owner = false;
        if let Ok(text) = fs::read_to_string(root.join(JOURNAL)) {
            let mut lines = text.lines();
            let header = lines.next().and_then(|l| l.strip_prefix(OWNER_PREFIX));
            if header == Some(owner) {
                journal.files = lines.filter_map(plain_relative).collect();
            } else {
                other_owner = true;
            }
        }
        if owner == RUN_OWNER {
            journal.files.extend(legacy_outputs(&root, &on_disk));
        }
        let dir = OutDir {
            root,
            shown: out.to_path_buf(),
            prefix: PathBuf::new(),
            force,
            policy,
            journal: Arc::new(Mutex::new(journal)),
        };
        dir.remove_temporaries(&on_disk);
        let on_disk = walk_files(&dir.root);
        let (foreign, own): (Vec<&String>, Vec<&String>) = {
            let j = dir.lock();
            on_disk
                .iter()
                .filter(|r| r.as_str() != JOURNAL)
                .partition(|r| !j.files.contains(r.as_str()))
        };
        let refuse_foreign = matches!(policy, Policy::Resume | Policy::Fresh);
        if refuse_foreign && !foreign.is_empty() && !force {
            return Err(GuardError::Foreign {
                out: out.to_path_buf(),
                count: foreign.len(),
                examples: examples(&foreign),
            });
        }
        if policy == Policy::Fresh && !own.is_empty() && !force {
            return Err(GuardError::Existing {
                out: out.to_path_buf(),
                count: own.len(),
                examples: examples(&own),
            });
        }
        dir.lock().foreign = foreign.into_iter().cloned().collect();
        if other_owner {
            // A folder of another command's (with --force, or adding files): its files stay
            // foreign to this one; the journal now lists this command's files.
            dir.rewrite_journal()?;
        }
        Ok(dir)
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Journal> {
        self.journal.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Removes `.NAME.tmp-PID` files whose NAME is journaled (the tool's own, from a killed run).
    fn remove_temporaries(&self, on_disk: &[String]) {
        let j = self.lock();
        for rel in on_disk {
            if let Some(target) = temporary_target(rel) {
                if j.files.contains(&target) || target == JOURNAL {
                    let _ = self.remove_inside(rel);
                }
            }
        }
    }

    /// Removes one file given relative to the root, after proving its folder lies inside it.
    fn remove_inside(&self, rel: &str) -> io::Result<bool> {
        let p = self.root.join(rel);
        let parent = p.parent().unwrap_or(&self.root);
        match fs::canonicalize(parent) {
            Ok(c) if is_within(&c, &self.root) => {}
            _ => return Ok(false),
        }
        match fs::symlink_metadata(&p) {
            Ok(m) if !m.is_dir() => fs::remove_file(&p).map(|_| true),
            _ => Ok(false),
        }
    }

    /// The folder as the user named it, joined with this sub-folder (for messages).
    pub fn shown(&self) -> PathBuf {
        self.shown.join(&self.prefix)
    }

    /// The resolved absolute path of this folder.
    pub fn dir(&self) -> PathBuf {
        self.root.join(&self.prefix)
    }

    /// True when `--force` was given.
    pub fn force(&self) -> bool {
        self.force
    }

    /// A sub-folder sharing this folder's journal (`rel`: plain relative names only).
    pub fn sub(&self, rel: &str) -> Result<OutDir, GuardError> {
        let rel_path = self.relative(rel)?;
        let mut d = self.clone();
        d.prefix = PathBuf::from(rel_path);
        Ok(d)
    }

    /// `rel` relative to the root, validated.
    fn relative(&self, rel: &str) -> Result<String, GuardError> {
        let r = plain_relative(rel).ok_or_else(|| GuardError::BadName { name: rel.into() })?;
        let p = self.prefix.to_string_lossy().replace('\\', "/");
        Ok(if p.is_empty() { r } else { format!("{p}/{r}") })
    }

    /// The absolute path of `rel` in this folder, its parent folder created and proven to lie
    /// inside the output folder; the file is journaled as the tool's (before it is written).
    pub fn path(&self, rel: &str) -> Result<PathBuf, GuardError> {
        let rel = self.relative(rel)?;
        let p = self.root.join(&rel);
        let parent = p.parent().unwrap_or(&self.root).to_path_buf();
        fs::create_dir_all(&parent).map_err(|source| OutputError::Io {
            path: parent.clone(),
            source,
        })?;
        let resolved_parent = fs::canonicalize(&parent).map_err(|source| GuardError::Resolve {
            path: parent.clone(),
            source,
        })?;
        if !is_within(&resolved_parent, &self.root) {
            return Err(GuardError::Escapes {
                path: self.shown.join(&rel),
                resolved: resolved_parent,
                root: self.root.clone(),
            });
        }
        if let Ok(m) = fs::symlink_metadata(&p) {
            if m.file_type().is_symlink() || m.is_dir() {
                return Err(GuardError::Escapes {
                    path: self.shown.join(&rel),
                    resolved: fs::canonicalize(&p).unwrap_or(p.clone()),
                    root: self.root.clone(),
                });
            }
        }
        let mut j = self.lock();
        if j.foreign.contains(&rel) {
            if !self.force {
                return Err(GuardError::WouldReplaceForeign {
                    path: self.shown.join(&rel),
                });
            }
            j.foreign.remove(&rel);
            j.replaced_foreign.push(rel.clone());
        }
        if j.files.insert(rel.clone()) {
            let owner = j.owner.clone();
            let append = OpenOptions::new()
                .create(true)
                .append(true)
                .open(self.root.join(JOURNAL))
                .and_then(|mut f| {
                    if f.metadata()?.len() == 0 {
                        writeln!(f, "{OWNER_PREFIX}{owner}")?;
                    }
                    writeln!(f, "{rel}")
                });
            if let Err(source) = append {
                j.files.remove(&rel);
                return Err(OutputError::Io {
                    path: self.root.join(JOURNAL),
                    source,
                }
                .into());
            }
        }
        Ok(p)
    }

    /// Writes `bytes` to `rel` in this folder atomically (journaled, then temporary + rename).
    pub fn write(&self, rel: &str, bytes: &[u8]) -> Result<(), OutputError> {
        let p = self.path(rel)?;
        super::write_atomic(&p, bytes)
    }

    /// Writes `files` (name, bytes) atomically, after removing the earlier results first when
    /// `--force` was given ([`OutDir::clear`]).
    pub fn replace_files<N: AsRef<str>, B: AsRef<[u8]>>(
        &self,
        files: impl IntoIterator<Item = (N, B)>,
    ) -> Result<(), OutputError> {
        if self.force {
            self.clear();
        }
        for (name, bytes) in files {
            self.write(name.as_ref(), bytes.as_ref())?;
        }
        Ok(())
    }

    /// True when `rel` in this folder exists.
    pub fn exists(&self, rel: &str) -> bool {
        self.relative(rel)
            .map(|r| fs::symlink_metadata(self.root.join(r)).is_ok())
            .unwrap_or(false)
    }

    /// [`OutDir::clear`], then this folder itself when nothing is left in it (a foreign file
    /// keeps it); never the output root. For results that no longer belong to the run (a
    /// dataset taken out of a session).
    pub fn retire(&self) -> Vec<String> {
        let removed = self.clear();
        if !self.prefix.as_os_str().is_empty() {
            // Fails, and so keeps the folder, unless it is empty.
            let _ = fs::remove_dir(self.dir());
        }
        removed
    }

    /// Removes every file of this folder (and its sub-folders) that the tool wrote — the
    /// journal's and the old run records' — and the folders that leaves empty. Foreign files
    /// stay. Returns the relative paths removed.
    pub fn clear(&self) -> Vec<String> {
        let prefix = self.prefix.to_string_lossy().replace('\\', "/");
        let under = |r: &str| {
            prefix.is_empty()
                || r == prefix
                || r.strip_prefix(&prefix).is_some_and(|x| x.starts_with('/'))
        };
        let mut removed = Vec::new();
        let own: Vec<String> = self
            .lock()
            .files
            .iter()
            .filter(|r| under(r))
            .cloned()
            .collect();
        for rel in own {
            if let Ok(true) = self.remove_inside(&rel) {
                removed.push(rel);
            }
        }
        // Temporaries of the tool's files, then empty folders, deepest first.
        let on_disk = walk_files(&self.dir());
        let base = if prefix.is_empty() {
            String::new()
        } else {
            format!("{prefix}/")
        };
        self.remove_temporaries(
            &on_disk
                .iter()
                .map(|r| format!("{base}{r}"))
                .collect::<Vec<_>>(),
        );
        self.remove_empty_folders(&self.dir());
        removed
    }

    fn remove_empty_folders(&self, dir: &Path) {
        let Ok(rd) = fs::read_dir(dir) else {
            return;
        };
        for e in rd.flatten() {
            if e.file_type().map(|t| t.is_dir()).unwrap_or(false) {
                let p = e.path();
                self.remove_empty_folders(&p);
                if let Ok(c) = fs::canonicalize(&p) {
                    if is_within(&c, &self.root) && c != self.root {
                        let _ = fs::remove_dir(&p);
                    }
                }
            }
        }
    }

    /// Removes one file of this folder that the tool wrote (journaled); `Ok(false)` when the
    /// file is not the tool's or not there.
    pub fn remove_own(&self, rel: &str) -> Result<bool, GuardError> {
        let rel = self.relative(rel)?;
        if !self.lock().files.contains(&rel) {
            return Ok(false);
        }
        self.remove_inside(&rel).map_err(|source| {
            GuardError::Output(OutputError::Io {
                path: self.shown.join(&rel),
                source,
            })
        })
    }

    /// Removes the journaled files of this folder that `keep` rejects (relative to this folder).
    pub fn remove_own_where(&self, keep: impl Fn(&str) -> bool) -> Vec<String> {
        let prefix = self.prefix.to_string_lossy().replace('\\', "/");
        let base = if prefix.is_empty() {
            String::new()
        } else {
            format!("{prefix}/")
        };
        let own: Vec<String> = self
            .lock()
            .files
            .iter()
            .filter_map(|r| r.strip_prefix(&base).map(|x| (r.clone(), x.to_string())))
            .filter(|(_, local)| !keep(local))
            .map(|(r, _)| r)
            .collect();
        own.into_iter()
            .filter(|r| matches!(self.remove_inside(r), Ok(true)))
            .collect()
    }

    /// The files of this folder (and its sub-folders) that the tool wrote and that are on disk,
    /// relative to this folder, sorted; the journal itself excluded.
    pub fn own_files(&self) -> Vec<String> {
        let prefix = self.prefix.to_string_lossy().replace('\\', "/");
        let base = if prefix.is_empty() {
            String::new()
        } else {
            format!("{prefix}/")
        };
        let j = self.lock();
        walk_files(&self.dir())
            .into_iter()
            .filter(|r| j.files.contains(&format!("{base}{r}")) && r != JOURNAL)
            .collect()
    }

    /// Foreign files replaced (with --force), relative to the root.
    pub fn replaced_foreign(&self) -> Vec<String> {
        self.lock().replaced_foreign.clone()
    }

    /// Foreign files present (kept), relative to the root.
    pub fn foreign(&self) -> Vec<String> {
        self.lock().foreign.iter().cloned().collect()
    }

    /// The policy the folder was opened with.
    pub fn policy(&self) -> Policy {
        self.policy
    }

    /// Rewrites the journal to list only the journaled files still on disk (atomically).
    pub fn compact(&self) -> Result<(), OutputError> {
        {
            let mut j = self.lock();
            let root = self.root.clone();
            j.files
                .retain(|r| fs::symlink_metadata(root.join(r)).is_ok());
        }
        self.rewrite_journal()
    }

    fn rewrite_journal(&self) -> Result<(), OutputError> {
        let text: String = {
            let j = self.lock();
            let mut t = format!("{OWNER_PREFIX}{}\n", j.owner);
            for r in &j.files {
                t.push_str(r);
                t.push('\n');
            }
            t
        };
        super::write_atomic(&self.root.join(JOURNAL), text.as_bytes())
    }
}

/// Refuses `root` (the resolved `out`) inside an input, or an input inside it.
fn check_overlap(out: &Path, root: &Path, inputs: &[&Path]) -> Result<(), GuardError> {
    for input in inputs {
        let r = resolve(input)?;
        if is_within(root, &r) {
            return Err(GuardError::InsideInput {
                out: out.to_path_buf(),
                input: input.to_path_buf(),
                resolved: root.to_path_buf(),
            });
        }
        if is_within(&r, root) {
            return Err(GuardError::ContainsInput {
                out: out.to_path_buf(),
                input: input.to_path_buf(),
            });
        }
    }
    Ok(())
}

/// How an output relates to the input it is refused for: a file input is the output itself.
fn inside(input: &Path) -> &'static str {
    if input.is_file() {
        "is the input file"
    } else {
        "lies inside the input folder"
    }
}

/// Refuses a single output file `out` that is, or lies inside, one of `inputs` (resolved).
pub fn check_file_output(out: &Path, inputs: &[&Path]) -> Result<PathBuf, GuardError> {
    let r = resolve(out)?;
    for input in inputs {
        let i = resolve(input)?;
        if is_within(&r, &i) {
            return Err(GuardError::InsideInput {
                out: out.to_path_buf(),
                input: input.to_path_buf(),
                resolved: r,
            });
        }
    }
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tree(files: &[&str], root: &Path) {
        for f in files {
            let p = root.join(f);
            fs::create_dir_all(p.parent().unwrap()).unwrap();
            fs::write(&p, f.as_bytes()).unwrap();
        }
    }

    #[test]
    fn resolve_applies_dotdot_through_missing_and_symlinked_folders() {
        let d = tempfile::tempdir().unwrap();
        let base = fs::canonicalize(d.path()).unwrap();
        fs::create_dir_all(base.join("ds")).unwrap();
        // missing/.. cancels: the OS would create `missing`, then go back up.
        let r = resolve(&base.join("missing/../ds/bypass")).unwrap();
        assert_eq!(r, base.join("ds/bypass"));
        assert!(is_within(&r, &base.join("ds")));
        // link/.. goes to the link target's parent, not lexically back.
        fs::create_dir_all(base.join("a/b")).unwrap();
        std::os::unix::fs::symlink(base.join("a/b"), base.join("l")).unwrap();
        assert_eq!(resolve(&base.join("l/../x")).unwrap(), base.join("a/x"));
        assert_eq!(resolve(&base.join("./a/./b")).unwrap(), base.join("a/b"));
    }

    #[test]
    fn an_output_inside_an_input_or_around_one_is_refused() {
        let d = tempfile::tempdir().unwrap();
        let ds = d.path().join("ds");
        fs::create_dir_all(&ds).unwrap();
        let e = OutDir::open(
            &d.path().join("nonexist/../ds/bypass"),
            &[&ds],
            "t",
            Policy::Fresh,
            true,
        )
        .unwrap_err();
        assert!(matches!(e, GuardError::InsideInput { .. }), "{e}");
        assert!(!ds.join("bypass").exists(), "nothing created in the input");
        let e = OutDir::open(d.path(), &[&ds], "t", Policy::Fresh, true).unwrap_err();
        assert!(matches!(e, GuardError::ContainsInput { .. }), "{e}");
        let e = check_file_output(&ds.join("x/../y.yml"), &[&ds]).unwrap_err();
        assert!(e.to_string().contains("inside the input"), "{e}");
    }

    #[test]
    fn foreign_files_refuse_without_force_and_survive_with_it() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("proj");
        tree(&["validate/my.py"], &out);
        let e = OutDir::open(&out, &[], "t", Policy::Resume, false).unwrap_err();
        assert!(e.to_string().contains("validate/my.py"), "{e}");
        let o = OutDir::open(&out, &[], "t", Policy::Resume, true).unwrap();
        let v = o.sub("validate").unwrap();
        v.write("report.md", b"r").unwrap();
        assert_eq!(v.clear(), vec!["validate/report.md".to_string()]);
        assert!(out.join("validate/my.py").is_file(), "foreign file kept");
        // A foreign name is never replaced without force.
        let o = OutDir::open(&out, &[], "t", Policy::Add, false).unwrap();
        let e = o.write("validate/my.py", b"x").unwrap_err();
        assert!(e.to_string().contains("not written by tendon-bench"), "{e}");
        assert_eq!(
            fs::read(out.join("validate/my.py")).unwrap(),
            b"validate/my.py"
        );
    }

    #[test]
    fn fresh_needs_force_for_earlier_results_and_clear_removes_only_them() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("m");
        let o = OutDir::open(&out, &[], "t", Policy::Fresh, false).unwrap();
        o.write("angles.csv", b"a").unwrap();
        o.write("overlays/f1.png", b"p").unwrap();
        o.write("overlays/f2.png", b"p").unwrap();
        let e = OutDir::open(&out, &[], "t", Policy::Fresh, false).unwrap_err();
        assert!(e.to_string().contains("--force"), "{e}");
        fs::write(out.join("notes.txt"), "mine").unwrap();
        let o = OutDir::open(&out, &[], "t", Policy::Fresh, true).unwrap();
        let mut removed = o.clear();
        removed.sort();
        assert_eq!(
            removed,
            ["angles.csv", "overlays/f1.png", "overlays/f2.png"]
        );
        assert!(!out.join("overlays").exists(), "emptied folder removed");
        assert!(out.join("notes.txt").is_file());
        o.compact().unwrap();
        assert_eq!(fs::read_to_string(out.join(JOURNAL)).unwrap(), "#owner t\n");
        // Another command sees them as foreign: never cleared, refused without force.
        o.write("angles.csv", b"a").unwrap();
        let e = OutDir::open(&out, &[], "synth", Policy::Fresh, false).unwrap_err();
        assert!(matches!(e, GuardError::Foreign { .. }), "{e}");
        let other = OutDir::open(&out, &[], "synth", Policy::Fresh, true).unwrap();
        assert!(other.clear().is_empty());
        assert!(out.join("angles.csv").is_file());
    }

    #[test]
    fn temporaries_of_the_tool_are_removed_on_open_others_kept() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("m");
        let o = OutDir::open(&out, &[], "t", Policy::Resume, false).unwrap();
        let p = o.path("overlays/f0005.png").unwrap();
        // A killed write leaves its temporary.
        fs::write(p.with_file_name(".f0005.png.tmp-4242"), "half").unwrap();
        drop(o);
        fs::write(out.join(".user.tmp-1"), "not ours").unwrap();
        let e = OutDir::open(&out, &[], "t", Policy::Resume, false).unwrap_err();
        assert!(e.to_string().contains(".user.tmp-1"), "{e}");
        fs::remove_file(out.join(".user.tmp-1")).unwrap();
        OutDir::open(&out, &[], "t", Policy::Resume, false).unwrap();
        assert!(!out.join("overlays/.f0005.png.tmp-4242").exists());
    }

    #[test]
    fn names_and_symlinks_cannot_leave_the_folder() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("o");
        let elsewhere = d.path().join("elsewhere");
        fs::create_dir_all(&elsewhere).unwrap();
        let o = OutDir::open(&out, &[], "t", Policy::Resume, false).unwrap();
        for bad in ["../x", "/etc/x", "a/../../x", ""] {
            assert!(o.write(bad, b"x").is_err(), "{bad}");
        }
        std::os::unix::fs::symlink(&elsewhere, out.join("link")).unwrap();
        let o = OutDir::open(&out, &[], "t", Policy::Add, false).unwrap();
        let e = o.write("link/f.csv", b"x").unwrap_err();
        assert!(e.to_string().contains("outside the output folder"), "{e}");
        assert_eq!(fs::read_dir(&elsewhere).unwrap().count(), 0);
    }

    #[test]
    fn outputs_of_old_run_records_count_as_own() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("o");
        tree(&["measure/a/angles.csv"], &out);
        fs::write(
            out.join("measure/a/stage.json"),
            r#"{"tool":"tendon-bench 0.1.0","outputs":{"angles.csv":"x","../../evil":"y"}}"#,
        )
        .unwrap();
        let o = OutDir::open(&out, &[], "run", Policy::Resume, false).unwrap();
        let mut r = o.sub("measure/a").unwrap().clear();
        r.sort();
        assert_eq!(r, ["measure/a/angles.csv", "measure/a/stage.json"]);
    }
}
