//! The `tendon-bench` command line: a thin layer over the `tendon_bench` library.
//!
//! Maps each subcommand to library calls, prints the whole error chain on failure, and turns the
//! outcome into the exit code documented in `--help` (see [`cli::ExitStatus`]).

mod cli;

fn main() -> std::process::ExitCode {
    // Behave like other Unix tools when stdout is closed early (`tendon-bench … | head`): die
    // quietly by SIGPIPE instead of panicking on the failed write.
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    cli::main()
}
