//! The `tendon-bench` command line: a thin layer over the `tendon_bench` library.
//!
//! Maps each subcommand to library calls, prints the whole error chain on failure, and turns the
//! outcome into the exit code documented in `--help` (see [`cli::ExitStatus`]).

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
