//! The one folder walker: the regular files under a folder, as `/`-separated paths relative to
//! it, sorted, with a filter deciding which sub-folders are entered. Hidden entries (a name
//! starting with `.`) are skipped at every level. Links are followed — a frames folder may be a
//! link — but a folder already entered (by its canonical path) is not entered again, so a link
//! loop ends.
//!
//! Users: the dataset's frame list (every image below the dataset folder but its calibration
//! views), the run records' input hashes (every file), and the calibration's image list (the
//! files directly in the folder).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// Which sub-folders a walk enters.
#[derive(Clone, Copy)]
pub enum Descend<'a> {
    /// None: only the files directly in the folder.
    No,
    /// Every sub-folder.
    All,
    /// Every sub-folder but those with these names directly in the top folder.
    AllBut(&'a [&'a str]),
}

/// The regular files under `dir` (relative, `/`-separated, sorted). An unreadable sub-folder is
/// skipped; an unreadable `dir` is an error.
pub fn files(dir: &Path, descend: Descend) -> std::io::Result<Vec<String>> {
    let mut out = Vec::new();
    let mut seen = BTreeSet::new();
    let rd = std::fs::read_dir(dir)?;
    seen.insert(std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf()));
    walk(dir, rd, "", descend, &mut seen, &mut out);
    out.sort();
    Ok(out)
}

fn walk(
    dir: &Path,
    rd: std::fs::ReadDir,
    prefix: &str,
    descend: Descend,
    seen: &mut BTreeSet<PathBuf>,
    out: &mut Vec<String>,
) {
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') {
            continue;
        }
        let p = dir.join(&name);
        let rel = format!("{prefix}{name}");
        if p.is_dir() {
            let enter = match descend {
                Descend::No => false,
                Descend::All => true,
                Descend::AllBut(skip) => !(prefix.is_empty() && skip.contains(&name.as_str())),
            };
            let canonical = std::fs::canonicalize(&p).unwrap_or_else(|_| p.clone());
            if enter && seen.insert(canonical) {
                if let Ok(sub) = std::fs::read_dir(&p) {
                    walk(&p, sub, &format!("{rel}/"), descend, seen, out);
                }
            }
        } else if p.is_file() {
            out.push(rel);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn walks_with_the_filter_skips_hidden_and_ends_link_loops() {
        let d = tempfile::tempdir().unwrap();
        let root = d.path();
        for f in [
            "a.png",
            "sub/b.png",
            "sub/deep/c.txt",
            "calibration/v.png",
            ".hidden/x.png",
            ".h.png",
        ] {
            let p = root.join(f);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(p, b"x").unwrap();
        }
        #[cfg(unix)]
        std::os::unix::fs::symlink(root, root.join("sub/loop")).unwrap();
        assert_eq!(files(root, Descend::No).unwrap(), ["a.png"]);
        let all = files(root, Descend::All).unwrap();
        assert_eq!(
            all,
            ["a.png", "calibration/v.png", "sub/b.png", "sub/deep/c.txt"]
        );
        assert_eq!(
            files(root, Descend::AllBut(&["calibration"])).unwrap(),
            ["a.png", "sub/b.png", "sub/deep/c.txt"]
        );
        assert!(files(&root.join("missing"), Descend::All).is_err());
    }
}
