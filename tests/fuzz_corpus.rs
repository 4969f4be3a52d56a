//! Every input the fuzzers kept (the minimised corpus) and every input that once crashed a
//! reader (fuzz/crashes) goes through the same reader as in its harness (fuzz/src/bin), so
//! `cargo test` guards what the fuzzing found without AFL. A reader must return its value or
//! its error, never panic.

use std::path::{Path, PathBuf};

#[path = "../fuzz/src/readers.rs"]
mod readers;

fn inputs(target: &str) -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz");
    let mut files = Vec::new();
    for dir in ["corpus", "crashes"] {
        let Ok(entries) = std::fs::read_dir(root.join(dir).join(target)) else {
            continue;
        };
        files.extend(entries.map(|e| e.unwrap().path()).filter(|p| p.is_file()));
    }
    files.sort();
    files
}

/// Runs `read` on every kept input of `target`; the corpus must not be empty.
fn replay(target: &str, read: impl Fn(&[u8])) {
    let files = inputs(target);
    assert!(!files.is_empty(), "no corpus for {target}");
    for f in &files {
        let data = std::fs::read(f).unwrap();
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| read(&data)));
        assert!(outcome.is_ok(), "{target}: {} panics", f.display());
    }
}

#[test]
fn world_reader_survives_its_corpus() {
    replay("world", readers::world);
}

#[test]
fn urdf_reader_survives_its_corpus() {
    replay("urdf", readers::urdf);
}

#[test]
fn recording_reader_survives_its_corpus() {
    replay("recording", readers::recording);
}

#[test]
fn plan_readers_survive_their_corpus() {
    let plans = readers::PlanReaders::new();
    replay("plan", |data| plans.read(data));
}
