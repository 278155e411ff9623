//! `completions SHELL` (clap_complete) and `man --out DIR` (clap_mangen): generated from the
//! command-line definition itself, so they never drift from `--help`.

use super::ExitStatus;
use anyhow::{Context, Result};
use clap::Args;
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
    let mut cmd = super::command();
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
    let cmd = super::command();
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

/// The long `--version`: the crate version, the git commit it was built from (build.rs;
/// `unknown` outside a git checkout) and the OpenCV version linked.
pub fn long_version() -> String {
    format!(
        "{}\ncommit {}\nOpenCV {}",
        env!("CARGO_PKG_VERSION"),
        env!("TENDON_BENCH_GIT_COMMIT"),
        tendon_bench::cv::opencv_version()
    )
}
