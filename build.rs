//! Build script: the git commit of the source checkout, for `tendon-bench --version`
//! (`unknown` when built outside a git checkout or without git), and a digest of the source
//! (`src/`, `Cargo.toml`, `Cargo.lock`) that `run`'s records compare, so that a stage is run
//! again by any build from changed source and by no build from the same source.

use std::path::Path;
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let o = Command::new("git").args(args).output().ok()?;
    o.status
        .success()
        .then(|| String::from_utf8_lossy(&o.stdout).trim().to_string())
}

/// FNV-1a (64 bit) over `bytes`, continuing from `h`: deterministic on every platform and
/// compiler, which the standard library's hasher does not promise.
fn fnv1a(mut h: u64, bytes: &[u8]) -> u64 {
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x100_0000_01b3);
    }
    h
}

/// Every file under `dir`, recursively, sorted.
fn files_under(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            files_under(&p, out);
        } else {
            out.push(p);
        }
    }
}

/// The digest of the source the crate is built from: each file's path and bytes.
fn source_digest() -> String {
    let mut files = Vec::new();
    files_under(Path::new("src"), &mut files);
    files.push("Cargo.toml".into());
    files.push("Cargo.lock".into());
    files.sort();
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for f in &files {
        h = fnv1a(h, f.to_string_lossy().as_bytes());
        h = fnv1a(h, &std::fs::read(f).unwrap_or_default());
    }
    format!("{h:016x}")
}

fn main() {
    println!(
        "cargo:rustc-env=TENDON_BENCH_SOURCE_DIGEST={}",
        source_digest()
    );
    for p in ["src", "Cargo.toml", "Cargo.lock"] {
        println!("cargo:rerun-if-changed={p}");
    }
    let commit = git(&["rev-parse", "--short=12", "HEAD"]).unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=TENDON_BENCH_GIT_COMMIT={commit}");
    println!("cargo:rerun-if-changed=build.rs");
    // Run again when HEAD moves: the HEAD file, the branch it names, the packed refs (only the
    // files that exist: a missing one would make every build run this script again).
    let mut files = vec!["HEAD".to_string(), "packed-refs".to_string()];
    files.extend(git(&["symbolic-ref", "-q", "HEAD"]));
    for f in files {
        if let Some(p) = git(&["rev-parse", "--git-path", &f]).filter(|p| Path::new(p).exists()) {
            println!("cargo:rerun-if-changed={p}");
        }
    }
}
