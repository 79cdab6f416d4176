//! The fuzzers' committed corpora replayed as tests (fuzz/corpus/TARGET,
//! minimised by fuzz/run.sh): every input the fuzzers kept, crashes they
//! found included, must pass the same checks the fuzz targets make
//! (gridtrace::selfcheck), so CI runs a fuzz smoke without libFuzzer.

use std::path::Path;

fn replay(target: &str, check: fn(&[u8])) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus").join(target);
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(files.len() >= 10, "{}: only {} inputs", dir.display(), files.len());
    for f in &files {
        let data = std::fs::read(f).unwrap();
        let outcome = std::panic::catch_unwind(|| check(&data));
        assert!(outcome.is_ok(), "{} fails its check", f.display());
    }
}

#[test]
fn scene_corpus_parses_or_errors() {
    replay("scene", gridtrace::selfcheck::scene);
}

#[test]
fn mesh_corpus_reads_or_errors() {
    replay("mesh", gridtrace::selfcheck::mesh);
}

#[test]
fn render_corpus_matches_brute_force() {
    replay("render", gridtrace::selfcheck::render_all);
}
