//! The command line as a user meets it: `reproduce fig7 --quick` writes every file, and bad input
//! gives one clear error line, exit status ≠ 0 and no output.

mod common;

use std::process::Command;

fn qavoid() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_qavoid"));
    c.current_dir(common::root());
    c
}

/// Every file a run writes, and nothing else (in particular no temporary file).
const FILES: [&str; 13] = [
    "config.toml",
    "episodes.csv",
    "eval.csv",
    "summary.json",
    "report.md",
    "learning_curve.png",
    "learning_curve.svg",
    "trajectory.png",
    "trajectory.svg",
    "qmap.png",
    "qmap.svg",
    "variants.csv",
    "manifest.json",
];

#[test]
fn reproduce_quick_writes_every_file() {
    let out = common::scratch("cli-quick");
    let o = qavoid().args(["reproduce", "fig7", "--quick", "--out"]).arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains(&out.display().to_string()), "says where it wrote: {stdout}");
    let names: Vec<String> = common::files(&out).into_iter().map(|(n, _)| n).collect();
    let mut sorted = FILES.to_vec();
    if cfg!(feature = "rerun") {
        sorted.push("fig7.rrd");
    } else {
        assert!(stdout.contains("no Rerun recording written"), "{stdout}");
    }
    sorted.sort();
    assert_eq!(names, sorted);
    for (name, bytes) in common::files(&out) {
        assert!(!bytes.is_empty(), "{name} is empty");
    }
    let eval = std::fs::read_to_string(out.join("eval.csv")).unwrap();
    assert!(eval.starts_with("seed,epoch,success,collision,steps,return,outcome,collision_with,path_length,min_clearance,min_moving_distance\n"));
    let episodes = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    assert!(episodes.starts_with(
        "seed,epoch,steps,return,outcome,collision_with,path_length,min_clearance,min_moving_distance\n"
    ));
    // 4 seeds × 40 epochs (the quick section), plus the header.
    assert_eq!(episodes.lines().count(), 4 * 40 + 1);
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["claims"][0]["id"], "final_greedy_success");
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["seeds"].as_array().unwrap().len(), 4);
    assert!(manifest["command"].as_str().unwrap().starts_with("qavoid reproduce fig7 --quick"));
}

#[test]
fn a_bad_config_fails_with_one_line_and_writes_nothing() {
    let dir = common::scratch("cli-bad");
    let exps = dir.join("experiments");
    std::fs::create_dir_all(&exps).unwrap();
    std::fs::write(exps.join("fig7.toml"), common::fig7_text().replace("gamma = 0.7", "gamma = 0")).unwrap();
    let out = dir.join("out");
    let o = qavoid()
        .args(["reproduce", "fig7", "--experiments"])
        .arg(&exps)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(stderr.lines().count(), 1, "one line: {stderr}");
    assert!(
        stderr.starts_with("error: ") && stderr.contains("fig7.toml") && stderr.contains("`learner.gamma`"),
        "{stderr}"
    );
    assert!(!out.exists(), "no output for a bad config");
}

#[test]
fn an_unknown_experiment_lists_the_known_ones() {
    let o = qavoid().args(["reproduce", "fig99"]).output().unwrap();
    assert!(!o.status.success());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("fig99") && stderr.contains("known: ") && stderr.contains("fig7"), "{stderr}");
}

#[test]
fn zero_seeds_is_refused() {
    let o = qavoid()
        .args(["reproduce", "fig7", "--seeds", "0", "--out", "target/test-scratch/never"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--seeds"));
}

/// The cache stays bounded: a run prunes what its build can never read (units of other builds,
/// temporaries of killed runs) and keeps what it reuses; `qavoid cache` shows it and `--clear`
/// empties it.
#[test]
fn a_run_prunes_the_cache_of_other_builds_and_cache_shows_and_clears_it() {
    let dir = common::scratch("cli-cache");
    let (out, cache) = (dir.join("out"), dir.join("cache"));
    std::fs::create_dir_all(&cache).unwrap();
    // A unit of another build (the magic, then a build fingerprint no build has), and a
    // killed run's temporary.
    let mut other = b"QAVOIDU1".to_vec();
    other.extend_from_slice(&0x0123_4567_89ab_cdef_u64.to_le_bytes());
    other.extend_from_slice(&[0; 64]);
    std::fs::write(cache.join("00000000000000aa-00000.unit"), &other).unwrap();
    std::fs::write(cache.join(".00000000000000aa-00001.tmp-99.unit"), b"half").unwrap();
    let run = || {
        qavoid()
            .args(["reproduce", "fig7", "--quick", "--seeds", "2", "--out"])
            .arg(&out)
            .arg("--cache")
            .arg(&cache)
            .output()
            .unwrap()
    };
    let o = run();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("pruned 2 files, "), "{stdout}");
    let names: Vec<String> = common::files(&cache).into_iter().map(|(n, _)| n).collect();
    assert!(
        !names.is_empty() && names.iter().all(|n| n.ends_with(".unit") && !n.starts_with("00000000000000aa")),
        "{names:?}"
    );
    // The rerun reuses every unit: nothing was pruned that this build reads.
    let o = run();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains(&format!("reused {0} of {0} finished seeds", names.len()))
            && !stdout.contains("pruned"),
        "{stdout}"
    );
    let show = qavoid().args(["cache", "--cache"]).arg(&cache).output().unwrap();
    let text = String::from_utf8_lossy(&show.stdout);
    assert!(show.status.success(), "{}", String::from_utf8_lossy(&show.stderr));
    assert!(
        text.contains(&format!("units of this build (reused by its runs): {} files", names.len())),
        "{text}"
    );
    assert!(text.contains("units of other builds (never read by this one): 0 files"), "{text}");
    let clear = qavoid().args(["cache", "--clear", "--cache"]).arg(&cache).output().unwrap();
    assert!(
        clear.status.success()
            && String::from_utf8_lossy(&clear.stdout).contains(&format!("cleared {} files", names.len()))
    );
    assert!(common::files(&cache).is_empty());
}
