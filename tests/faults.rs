//! Faults while writing: a file-size limit (`ulimit -f`, with SIGXFSZ ignored so that the write
//! fails with EFBIG instead of killing the process; no root needed) hit while writing the
//! outputs, the cache's units or a shard leaves the previous outputs whole and no temporary or
//! staging file anywhere, says so in one line, and a rerun without the limit completes.

mod common;

use std::path::Path;
use std::process::{Command, Output};

/// `qavoid <args>` under a file-size limit of `kib` KiB (bash's `ulimit -f` counts 1024-byte
/// blocks), SIGXFSZ ignored.
fn limited(kib: u32, args: &[&str]) -> Output {
    let script = format!("trap '' XFSZ; ulimit -f {kib}; exec \"$0\" \"$@\"");
    Command::new("bash")
        .current_dir(common::root())
        .args(["-c", &script, env!("CARGO_BIN_EXE_qavoid")])
        .args(args)
        .output()
        .expect("bash")
}

fn qavoid(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_qavoid")).current_dir(common::root()).args(args).output().unwrap()
}

/// Every name under `dir`, recursively, that a writer leaves only while it works.
fn temporaries(dir: &Path) -> Vec<String> {
    let mut found = Vec::new();
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.contains(".tmp") || name.contains(".staging") || name.contains(".old-") {
                found.push(e.path().display().to_string());
            }
            if e.path().is_dir() {
                found.extend(temporaries(&e.path()));
            }
        }
    }
    found
}

fn one_line_error(o: &Output, what: &str) {
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{what}: the limit must make the run fail");
    assert_eq!(stderr.lines().count(), 1, "{what}: one line: {stderr}");
    assert!(stderr.starts_with("error: ") && stderr.contains("File too large"), "{what}: {stderr}");
}

#[test]
fn a_file_size_limit_while_writing_leaves_the_previous_outputs_and_no_temporary() {
    let dir = common::scratch("faults-fsize");
    let (out, cache) = (dir.join("out"), dir.join("cache"));
    let (out_s, cache_s) = (out.to_str().unwrap(), cache.to_str().unwrap());
    let args = |seeds: &'static str| {
        ["reproduce", "fig7", "--quick", "--seeds", seeds, "--out", out_s, "--cache", cache_s]
    };
    let o = qavoid(&args("2"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let before = common::files(&out);

    // The outputs: the units of 3 seeds are in the cache, but a plot is larger than the limit.
    let o = qavoid(&args("3"));
    assert!(o.status.success());
    let o = qavoid(&args("2"));
    assert!(o.status.success());
    assert!(common::files(&out) == before, "the same run gives the same bytes");
    let o = limited(16, &args("3"));
    one_line_error(&o, "outputs");
    assert!(common::files(&out) == before, "the previous outputs are whole");
    assert_eq!(temporaries(&dir), Vec::<String>::new());

    // The cache: a fresh run of more seeds, whose unit files exceed a tiny limit.
    let o = limited(1, &args("4"));
    one_line_error(&o, "units");
    assert!(common::files(&out) == before, "the previous outputs are whole");
    assert_eq!(temporaries(&dir), Vec::<String>::new());

    // A shard folder.
    let shard = dir.join("shard");
    let o = limited(
        1,
        &["reproduce", "fig7", "--quick", "--seeds", "2", "--shard", "1/2", "--out", shard.to_str().unwrap()],
    );
    one_line_error(&o, "shard");
    assert_eq!(temporaries(&dir), Vec::<String>::new());

    // Without the limit, the rerun completes.
    let o = qavoid(&args("4"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["seeds"], 4);
    assert_eq!(temporaries(&dir), Vec::<String>::new());
}
