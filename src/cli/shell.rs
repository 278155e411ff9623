//! `completions SHELL` (clap_complete) and `man --out DIR` (clap_mangen): generated from the
//! command-line definition itself, so they never drift from `--help`.

use super::{Cli, ExitStatus};
use anyhow::{Context, Result};
use clap::{Args, CommandFactory};
use std::path::PathBuf;
use tendon_bench::output::{OutDir, Policy};

/// Print a shell-completion script to stdout (e.g. `tendon-bench completions bash >
/// ~/.local/share/bash-completion/completions/tendon-bench`).
#[derive(Debug, Args)]
pub struct CompletionsArgs {
    /// bash, zsh, fish, elvish or powershell.
    pub shell: clap_complete::Shell,
}

pub fn completions(a: CompletionsArgs) -> Result<ExitStatus> {
    let mut cmd = Cli::command();
    clap_complete::generate(a.shell, &mut cmd, "tendon-bench", &mut std::io::stdout());
    Ok(ExitStatus::Success)
}

/// Write man pages (section 1): tendon-bench.1 and one tendon-bench-COMMAND.1 per subcommand.
#[derive(Debug, Args)]
pub struct ManArgs {
    /// Folder to write the pages into (e.g. ~/.local/share/man/man1).
    #[arg(long)]
    pub out: PathBuf,
    /// Replace pages this command wrote before.
    #[arg(long)]
    pub force: bool,
}

pub fn man(a: ManArgs) -> Result<ExitStatus> {
    let out = OutDir::open(&a.out, &[], "man", Policy::Add, a.force)?;
    let cmd = Cli::command();
    let mut pages = vec![("tendon-bench.1".to_string(), cmd.clone())];
    for sub in cmd.get_subcommands() {
        // clap wants a 'static name; the few page names live until the command ends.
        let name: &'static str =
            Box::leak(format!("tendon-bench-{}", sub.get_name()).into_boxed_str());
        pages.push((format!("{name}.1"), sub.clone().name(name)));
    }
    if !a.force {
        if let Some((file, _)) = pages.iter().find(|(f, _)| out.exists(f)) {
            anyhow::bail!(
                "{}: exists: pass --force to replace the man pages",
                a.out.join(file).display()
            );
        }
    }
    for (file, page) in pages {
        let mut bytes = Vec::new();
        clap_mangen::Man::new(page)
            .render(&mut bytes)
            .with_context(|| format!("rendering {file}"))?;
        out.write(&file, &bytes)?;
        println!("wrote {}", a.out.join(&file).display());
    }
    Ok(ExitStatus::Success)
}

/// The long `--version`: the crate version, the git commit of the source checkout it was run
/// from (when there is one) and the OpenCV version linked.
pub fn long_version() -> String {
    let dir = env!("CARGO_MANIFEST_DIR");
    let git = |args: &[&str]| {
        std::process::Command::new("git")
            .arg("-C")
            .arg(dir)
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let commit = match git(&["rev-parse", "--short=12", "HEAD"]) {
        Some(c) => {
            let dirty = git(&["status", "--porcelain", "--untracked-files=no"])
                .is_some_and(|s| !s.is_empty());
            format!(
                "{c}{}",
                if dirty {
                    " (with uncommitted changes)"
                } else {
                    ""
                }
            )
        }
        None => "unknown (not run from its source checkout)".into(),
    };
    format!(
        "{}\ncommit {commit}\nOpenCV {}",
        env!("CARGO_PKG_VERSION"),
        tendon_bench::cv::opencv_version()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn version_names_the_crate_the_commit_and_opencv() {
        let v = long_version();
        let lines: Vec<&str> = v.lines().collect();
        assert_eq!(lines[0], env!("CARGO_PKG_VERSION"));
        assert!(lines[1].starts_with("commit "), "{v}");
        // Debian's libopencv-dev 4.6.
        assert!(lines[2].starts_with("OpenCV 4."), "{v}");
    }

    #[test]
    fn completions_and_man_pages_cover_every_subcommand() {
        let mut cmd = Cli::command();
        let mut bash = Vec::new();
        clap_complete::generate(
            clap_complete::Shell::Bash,
            &mut cmd,
            "tendon-bench",
            &mut bash,
        );
        let bash = String::from_utf8(bash).unwrap();
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("man1");
        man(ManArgs {
            out: out.clone(),
            force: false,
        })
        .unwrap();
        for sub in Cli::command().get_subcommands() {
            let name = sub.get_name();
            assert!(bash.contains(name), "completion for {name}");
            let page = std::fs::read_to_string(out.join(format!("tendon-bench-{name}.1"))).unwrap();
            assert!(page.contains(".TH"), "{name}: a man page");
        }
        // A second run refuses to replace the pages without --force, and replaces them with it.
        assert!(man(ManArgs {
            out: out.clone(),
            force: false
        })
        .is_err());
        man(ManArgs { out, force: true }).unwrap();
    }
}
