//! The README's flag and subcommand tables are made from the same lists as
//! `gridtrace --help`, so the manual cannot drift from the program. After
//! changing a flag or a subcommand, `GRIDTRACE_UPDATE_README=1 cargo test
//! --release --test readme` rewrites the two tables.

use gridtrace::cli::args::flag_table;
use gridtrace::cli::subcommand_table;
use std::path::Path;

/// The text between `<!-- begin NAME ... -->` and `<!-- end NAME -->`.
fn section<'a>(text: &'a str, name: &str) -> (usize, usize, &'a str) {
    let begin = format!("<!-- begin {name}");
    let start = text
        .find(&begin)
        .unwrap_or_else(|| panic!("README has no `{begin}` marker"));
    let start = start + text[start..].find('\n').expect("a line after the marker") + 1;
    let end = start
        + text[start..]
            .find(&format!("<!-- end {name} -->"))
            .unwrap_or_else(|| panic!("README has no end marker for {name}"));
    (start, end, &text[start..end])
}

#[test]
fn readme_tables_are_the_programs_own() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md");
    let mut text = std::fs::read_to_string(&path).expect("README.md");
    let update = std::env::var_os("GRIDTRACE_UPDATE_README").is_some();
    for (name, table) in [("flags", flag_table()), ("subcommands", subcommand_table())] {
        let (start, end, found) = section(&text, name);
        if found != table {
            if update {
                text.replace_range(start..end, &table);
            } else {
                panic!(
                    "README's {name} table differs from the program's; run \
                     GRIDTRACE_UPDATE_README=1 cargo test --profile tests --test readme. Expected:\n{table}"
                );
            }
        }
    }
    if update {
        std::fs::write(&path, text).expect("README.md written");
    }
}

#[test]
fn help_lists_every_flag_and_subcommand() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_gridtrace"))
        .arg("--help")
        .output()
        .expect("gridtrace runs");
    let help = String::from_utf8_lossy(&out.stdout);
    for f in gridtrace::cli::args::FLAGS {
        assert!(help.contains(&format!("-{} ", f.name)), "--help lacks -{}", f.name);
    }
    for c in gridtrace::cli::SUBCOMMANDS {
        assert!(help.contains(c.usage), "--help lacks {}", c.usage);
    }
    assert!(help.contains("nested"), "--help names every structure");
    assert!(help.contains("exit codes"), "--help documents the exit codes");
}
