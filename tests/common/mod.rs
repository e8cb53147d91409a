//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use qavoid::experiment::spec::{self, Overrides, Plan};

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn fig7_path() -> PathBuf {
    root().join("experiments/fig7.toml")
}

pub fn fig7_text() -> String {
    std::fs::read_to_string(fig7_path()).expect("experiments/fig7.toml")
}

/// fig7's file without its confirmation run and controls: one unit per seed.
pub fn fig7_text_without_variants() -> String {
    let text = fig7_text();
    let text = text.split("\n# A control that should fail").next().expect("some text").to_owned() + "\n";
    let text: String =
        text.lines().filter(|l| !l.starts_with("confirmation_seed")).map(|l| format!("{l}\n")).collect();
    assert!(!text.contains("controls") && !text.contains("confirmation"), "fig7.toml's variants moved");
    text
}

/// The fig7 plan with overrides.
pub fn fig7(overrides: &Overrides) -> Plan {
    spec::load(&fig7_path(), overrides).expect("fig7 validates")
}

/// A fresh, empty temporary folder under the target directory (removed first if it exists).
pub fn scratch(name: &str) -> PathBuf {
    let dir = root().join("target").join("test-scratch").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// The bytes of every file in `dir`, sorted by name, for comparing runs (Rerun recordings
/// included: their ids are derived, not drawn from the clock, so they are byte-reproducible).
pub fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .expect("read dir")
        .map(|e| e.expect("entry").path())
        .map(|p| (p.file_name().unwrap().to_string_lossy().into_owned(), content(&p)))
        .collect();
    v.sort();
    v
}

pub fn content(p: &Path) -> Vec<u8> {
    std::fs::read(p).expect("read")
}

/// The two folders hold the same files with the same bytes.
pub fn assert_same_files(a: &Path, b: &Path) {
    let (fa, fb) = (files(a), files(b));
    let names = |f: &[(String, Vec<u8>)]| f.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
    assert_eq!(names(&fa), names(&fb));
    for ((n, x), (_, y)) in fa.iter().zip(&fb) {
        assert!(x == y, "{n} differs between {} and {}", a.display(), b.display());
    }
}

/// The folder of fresh runs made by `.ci/fresh-results.sh`, from `QAVOID_FRESH_RESULTS`, for the
/// tests that compare them with what is committed; `None` when the variable is not set.
pub fn fresh_results() -> Option<PathBuf> {
    let dir = PathBuf::from(std::env::var_os("QAVOID_FRESH_RESULTS")?);
    assert!(dir.is_dir(), "QAVOID_FRESH_RESULTS={} is not a folder", dir.display());
    Some(dir)
}
