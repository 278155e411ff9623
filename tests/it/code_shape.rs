//! The shape of the library's code, kept by the test suite: no function longer than
//! [`MAX_FUNCTION_LINES`] outside test code, and the command line (`src/cli/`) under
//! [`MAX_CLI_LINES`] lines — a long function is split into named steps, a command's logic
//! belongs in the library. (`scripts/long_functions.py N` lists the longest functions.)
//!
//! A function is counted from its `fn` line to its closing brace (braces in strings, character
//! literals and `//` comments ignored); a file is read up to its first `#[cfg(test)]`.

use std::path::{Path, PathBuf};

/// The longest function allowed outside tests (lines).
const MAX_FUNCTION_LINES: usize = 120;
/// The command line's size limit (lines of `src/cli/*.rs`).
const MAX_CLI_LINES: usize = 2500;

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// A line without its string and character literals and its `//` comment.
fn code_of(line: &str) -> String {
    let mut out = String::new();
    let mut chars = line.chars().peekable();
    let mut in_str = false;
    while let Some(c) = chars.next() {
        if in_str {
            match c {
                '\\' => {
                    chars.next();
                }
                '"' => in_str = false,
                _ => {}
            }
            continue;
        }
        match c {
            '"' => in_str = true,
            '/' if chars.peek() == Some(&'/') => break,
            '\'' => {
                // A character literal 'x' or '\x' (a lifetime has no closing quote).
                let rest: String = chars.clone().take(3).collect();
                let mut r = rest.chars();
                match (r.next(), r.next(), r.next()) {
                    (Some('\\'), Some(_), Some('\'')) => {
                        chars.nth(2);
                    }
                    (Some(_), Some('\''), _) => {
                        chars.nth(1);
                    }
                    _ => out.push(c),
                }
            }
            _ => out.push(c),
        }
    }
    out
}

/// True for a line that starts a function item.
fn starts_fn(line: &str) -> Option<String> {
    let mut words = line.split_whitespace().peekable();
    while let Some(w) = words.peek() {
        if w.starts_with("pub") || *w == "const" || *w == "async" || *w == "unsafe" {
            words.next();
        } else {
            break;
        }
    }
    if words.next()? != "fn" {
        return None;
    }
    let name: String = words
        .next()?
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect();
    (!name.is_empty()).then_some(name)
}

/// (lines, file, function, first line) of every function over `limit` lines.
fn long_functions(root: &Path, limit: usize) -> Vec<(usize, String, String, usize)> {
    let mut files = Vec::new();
    rust_files(&root.join("src"), &mut files);
    let mut found = Vec::new();
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        let mut i = 0;
        while i < lines.len() {
            if lines[i].trim_start().starts_with("#[cfg(test)]") {
                break;
            }
            let Some(name) = starts_fn(lines[i]) else {
                i += 1;
                continue;
            };
            let (mut depth, mut started, mut j) = (0i32, false, i);
            while j < lines.len() {
                let code = code_of(lines[j]);
                for c in code.chars() {
                    match c {
                        '{' => {
                            depth += 1;
                            started = true;
                        }
                        '}' => depth -= 1,
                        _ => {}
                    }
                }
                if (started && depth == 0) || (!started && code.trim_end().ends_with(';')) {
                    break;
                }
                j += 1;
            }
            let n = j - i + 1;
            if started && n > limit {
                let rel = f.strip_prefix(root).unwrap_or(&f).display().to_string();
                found.push((n, rel, name, i + 1));
            }
            i = if started { j + 1 } else { i + 1 };
        }
    }
    found.sort();
    found
}

#[test]
fn no_function_is_longer_than_the_limit_and_the_command_line_stays_thin() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let long = long_functions(root, MAX_FUNCTION_LINES);
    assert!(
        long.is_empty(),
        "functions over {MAX_FUNCTION_LINES} lines (split them into named steps): {long:?}"
    );
    let mut cli = Vec::new();
    rust_files(&root.join("src/cli"), &mut cli);
    let cli_lines: usize = cli
        .iter()
        .map(|f| std::fs::read_to_string(f).unwrap().lines().count())
        .sum();
    assert!(
        cli_lines < MAX_CLI_LINES,
        "src/cli/ has {cli_lines} lines (limit {MAX_CLI_LINES}): move the logic into the library"
    );
}

#[test]
fn the_counter_counts_a_function_to_its_closing_brace() {
    // The counter itself, on a known shape: 5 lines, braces in a string and a char ignored.
    let d = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(d.path().join("src")).unwrap();
    std::fs::write(
        d.path().join("src/a.rs"),
        "pub fn five<'a>(x: &'a str) -> usize {\n    let s = \"{{{\";\n    let c = '{';\n    x.len() + s.len() + c.len_utf8()\n}\nfn one() {}\n#[cfg(test)]\nfn ignored() {\n\n\n}\n",
    )
    .unwrap();
    assert_eq!(
        long_functions(d.path(), 4),
        vec![(5, "src/a.rs".to_string(), "five".to_string(), 1)]
    );
    assert!(long_functions(d.path(), 5).is_empty());
}
