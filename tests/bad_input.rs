//! A battery of bad inputs through the command line: each gets one error line that names the
//! file and the key (or the argument), a non-zero exit status, no backtrace even with
//! `RUST_BACKTRACE` set, and no file created or changed in the output directory.

mod common;

use std::path::Path;
use std::process::{Command, Output};

fn qavoid(args: &[&str], exps: &Path, out: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_qavoid"))
        .current_dir(common::root())
        .env("RUST_BACKTRACE", "full")
        .args(args)
        .arg("--experiments")
        .arg(exps)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

/// The one line of a failed run, checked for the common promises.
fn failure(o: &Output, case: &str) -> String {
    assert!(!o.status.success(), "{case}: must fail");
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(stderr.lines().count(), 1, "{case}: one line, got {stderr:?}");
    assert!(stderr.starts_with("error: "), "{case}: {stderr}");
    assert!(!stderr.contains("backtrace") && !stderr.contains("panicked"), "{case}: {stderr}");
    stderr
}

/// Each case edits fig7.toml (`from` → `to`, which must occur) and names what the error must say.
const CASES: &[(&str, &str, &str, &[&str])] = &[
    ("malformed TOML", "[run]", "[run", &["fig7.toml:6:", "unclosed table"]),
    ("unknown key", "eval_every = 10", "eval_every = 10\ncolour = 3", &["fig7.toml", "colour"]),
    ("missing key", "eval_every = 10\n", "", &["fig7.toml", "eval_every"]),
    ("wrong type", "seeds = 30", "seeds = \"many\"", &["fig7.toml", "run.seeds"]),
    ("zero epochs", "epochs = 300", "epochs = 0", &["fig7.toml", "run.epochs"]),
    ("negative seeds", "seeds = 30", "seeds = -3", &["fig7.toml", "run.seeds"]),
    ("zero temperature", "start = 1.0", "start = 0.0", &["fig7.toml", "exploration.start"]),
    ("negative temperature", "start = 1.0", "start = -1.0", &["fig7.toml", "exploration.start"]),
    ("γ above 1", "gamma = 0.7", "gamma = 1.5", &["fig7.toml", "learner.gamma"]),
    ("γ below 0", "gamma = 0.7", "gamma = -0.1", &["fig7.toml", "learner.gamma"]),
    ("α below 0", "learning_rate = 0.1", "learning_rate = -0.1", &["fig7.toml", "learner.learning_rate"]),
    ("NaN", "gamma = 0.7", "gamma = nan", &["fig7.toml", "learner.gamma"]),
    ("infinity", "speed = 0.3", "speed = inf", &["fig7.toml", "robot.speed"]),
    (
        "obstacle outside the arena",
        "center = [4.0, 4.0]",
        "center = [40.0, 4.0]",
        &["fig7.toml", "obstacles[0]"],
    ),
    ("start inside an obstacle", "position = [1.0, 1.0]", "position = [4.0, 4.0]", &["fig7.toml", "start"]),
    ("target inside an obstacle", "position = [7.0, 7.0]", "position = [5.8, 5.6]", &["fig7.toml", "target"]),
];

#[test]
fn every_bad_experiment_file_gets_one_line_naming_file_and_key_and_writes_nothing() {
    let text = common::fig7_text();
    for (i, (case, from, to, wants)) in CASES.iter().enumerate() {
        assert!(text.contains(from), "{case}: {from:?} not in fig7.toml");
        let dir = common::scratch(&format!("bad-input-{i}"));
        let exps = dir.join("experiments");
        std::fs::create_dir_all(&exps).unwrap();
        std::fs::write(exps.join("fig7.toml"), text.replacen(from, to, 1)).unwrap();
        let out = dir.join("out");
        let e = failure(&qavoid(&["reproduce", "fig7"], &exps, &out), case);
        for w in *wants {
            assert!(e.contains(w), "{case}: {w:?} missing from {e}");
        }
        assert!(!out.exists(), "{case}: created {}", out.display());
    }
}

#[test]
fn bad_arguments_get_one_line_and_touch_nothing() {
    let dir = common::scratch("bad-args");
    let exps = common::root().join("experiments");
    // An unknown experiment id.
    let out = dir.join("out-unknown");
    let e = failure(&qavoid(&["reproduce", "fig99"], &exps, &out), "unknown id");
    assert!(e.contains("fig99") && e.contains("known:"), "{e}");
    assert!(!out.exists());
    // `--out` is a file: refused, and the file is unchanged.
    let file = dir.join("a-file");
    std::fs::write(&file, b"keep me").unwrap();
    let e = failure(&qavoid(&["reproduce", "fig7", "--quick"], &exps, &file), "--out is a file");
    assert!(e.contains("a-file"), "{e}");
    assert_eq!(std::fs::read(&file).unwrap(), b"keep me");
    // `--out` cannot be created (even root cannot create a folder in /proc).
    let e = failure(
        &qavoid(&["reproduce", "fig7", "--quick"], &exps, Path::new("/proc/qavoid-out")),
        "unwritable",
    );
    assert!(e.contains("/proc/qavoid-out"), "{e}");
    // An ablation whose base does not exist.
    let adir = dir.join("experiments");
    std::fs::create_dir_all(&adir).unwrap();
    std::fs::write(
        adir.join("ablation_x.toml"),
        "id = \"ablation_x\"\ntitle = \"x\"\nablation_of = \"missing.toml\"\nquestion = \"?\"\nreference = \"a\"\n\
         [[conditions]]\nname = \"a\"\n[[conditions]]\nname = \"b\"\n",
    )
    .unwrap();
    let out = dir.join("out-ablation");
    let e = failure(&qavoid(&["reproduce", "ablation_x"], &adir, &out), "missing base");
    assert!(e.contains("missing.toml"), "{e}");
    assert!(!out.exists());
}
