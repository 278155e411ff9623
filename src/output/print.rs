//! The command line's printing and single-file rules: stdout (a closed pipe ends quietly),
//! tables with their notes, several tables as one document, and single output files (`-` is
//! stdout; an existing file is replaced only with `force`).

use super::{write_atomic, Format, OutputError, Table};
use std::io::Write;
use std::path::Path;

/// The path `-`: standard output where a file is written.
pub fn is_stdio(p: &Path) -> bool {
    p == Path::new(crate::input::STDIO)
}

fn stdout_err(source: std::io::Error) -> OutputError {
    OutputError::Io {
        path: crate::input::STDIO.into(),
        source,
    }
}

/// Writes `bytes` to stdout; a closed pipe (`| head`) ends the output quietly.
pub fn print_bytes(bytes: &[u8]) -> Result<(), OutputError> {
    match std::io::stdout().lock().write_all(bytes) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        r => r.map_err(stdout_err),
    }
}

/// Writes `text` to stdout (see [`print_bytes`]).
pub fn print_out(text: &str) -> Result<(), OutputError> {
    print_bytes(text.as_bytes())
}

/// Prints a table and its notes: on stdout after the table for text and markdown, on stderr
/// for CSV and JSON (so stdout stays machine-readable).
pub fn print_table(format: Format, table: &Table, notes: &[String]) -> Result<(), OutputError> {
    print_tables(format, &[table], notes)
}

/// Prints tables and their notes (see [`print_table`]): one after the other, separated by a
/// blank line; for JSON one document, the table itself or `{"tables": [...]}` for several.
pub fn print_tables(
    format: Format,
    tables: &[&Table],
    notes: &[String],
) -> Result<(), OutputError> {
    match (format, tables) {
        (Format::Json, [_, _, ..]) => {
            let all: Vec<_> = tables.iter().map(|t| t.to_json()).collect();
            let doc = serde_json::json!({ "tables": all });
            print_out(&format!(
                "{}\n",
                serde_json::to_string_pretty(&doc).unwrap_or_default()
            ))?;
        }
        _ => {
            let parts: Vec<String> = tables.iter().map(|t| t.render(format)).collect();
            print_out(&parts.join("\n"))?;
        }
    }
    match format {
        Format::Csv | Format::Json => notes.iter().for_each(|n| eprintln!("note: {n}")),
        _ if notes.is_empty() => {}
        _ => {
            let text: Vec<String> = notes.iter().map(|n| format!("note: {n}\n")).collect();
            print_out(&format!("\n{}", text.concat()))?;
        }
    }
    Ok(())
}

/// Prints `table` in `format` with its notes (see [`print_table`]) and writes it as CSV to
/// `out` (atomically; an existing file is replaced only with `force`); `out` = `-` prints the
/// CSV instead of the formatted table, with the notes on stderr.
pub fn emit_table(
    format: Format,
    table: &Table,
    notes: &[String],
    out: Option<&Path>,
    force: bool,
) -> Result<(), OutputError> {
    if let Some(p) = out {
        check_file(p, force)?;
    }
    if out.is_some_and(is_stdio) {
        notes.iter().for_each(|n| eprintln!("note: {n}"));
    } else {
        print_table(format, table, notes)?;
    }
    if let Some(p) = out {
        write_file(p, table.render(Format::Csv).as_bytes(), force)?;
    }
    Ok(())
}

/// Refuses a single output file that exists (without `force`) or is a folder; `-` passes.
pub fn check_file(path: &Path, force: bool) -> Result<(), OutputError> {
    if is_stdio(path) {
        return Ok(());
    }
    if path.is_dir() {
        return Err(OutputError::Refused {
            message: format!("{}: is a folder; give a file name", path.display()),
        });
    }
    if !force && path.exists() {
        return Err(OutputError::Exists {
            path: path.to_path_buf(),
        });
    }
    Ok(())
}

/// Writes one output file atomically and says so on stderr (`-`: stdout); an existing file is
/// replaced only with `force`.
pub fn write_file(path: &Path, bytes: &[u8], force: bool) -> Result<(), OutputError> {
    check_file(path, force)?;
    if is_stdio(path) {
        return print_bytes(bytes);
    }
    write_atomic(path, bytes)?;
    eprintln!("wrote {}", path.display());
    Ok(())
}

/// A progress bar on a terminal, hidden otherwise.
pub fn progress_bar(len: u64, template: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len);
    if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        bar.set_style(
            indicatif::ProgressStyle::with_template(template)
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
    } else {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    bar
}
