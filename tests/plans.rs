//! A plan that validates runs to the end. Every numeric key of fig7 (and of a moving-obstacle
//! experiment), set in turn to values drawn across its whole type — zero, negatives, the
//! smallest and largest floats, infinities and NaN, integers up to `i64::MAX`, and seeded random
//! bit patterns — is either refused up front with one error line naming the file, or runs a
//! `--quick` run (one seed, a few epochs) to the end and writes every file, within a time limit.
//! Each case runs the binary in its own process, so a panic, an abort on a huge allocation or a
//! run that never ends is caught as a failure, not as a crashed test; the cases run on every core.
//!
//! About 600 cases per experiment: of fig7's every sixth with `QAVOID_SLOW` set (CI), every
//! eleventh without, and half as many of fig8's.

mod common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A run of this size that takes longer than this has a setting validation should have bounded.
const LIMIT: Duration = Duration::from_secs(60);

/// Float values across the whole type.
fn floats(rng: &mut ChaCha8Rng) -> Vec<f64> {
    let mut v = vec![
        0.0,
        -0.0,
        -1.0,
        f64::MIN_POSITIVE,
        5e-324,
        1e-9,
        0.5,
        3.0,
        1e3,
        1e6,
        1e12,
        1e308,
        f64::MAX,
        -1e308,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
    ];
    // Random bit patterns: every exponent is as likely as any other.
    v.extend((0..3).map(|_| f64::from_bits(rng.random::<u64>())));
    v
}

/// Integer values across the whole (TOML) type.
fn integers(rng: &mut ChaCha8Rng) -> Vec<i64> {
    let mut v = vec![0, 1, 2, -1, 255, 65_536, i64::from(i32::MAX), 1 << 32, 1 << 53, i64::MAX, i64::MIN];
    v.extend((0..3).map(|_| rng.random::<i64>()));
    v
}

/// Every numeric leaf of `value`, as a path of keys and array indices.
fn leaves(value: &toml::Value, path: &mut Vec<String>, out: &mut Vec<(Vec<String>, bool)>) {
    match value {
        toml::Value::Table(t) => {
            for (k, v) in t {
                path.push(k.clone());
                leaves(v, path, out);
                path.pop();
            }
        }
        toml::Value::Array(a) => {
            // The first element stands for the rest.
            if let Some(v) = a.first() {
                path.push("0".into());
                leaves(v, path, out);
                path.pop();
            }
        }
        toml::Value::Integer(_) => out.push((path.clone(), true)),
        toml::Value::Float(_) => out.push((path.clone(), false)),
        _ => {}
    }
}

fn set(value: &mut toml::Value, path: &[String], new: toml::Value) {
    let slot = path.iter().fold(value, |v, k| match v {
        toml::Value::Table(t) => t.get_mut(k).expect("a key"),
        toml::Value::Array(a) => &mut a[k.parse::<usize>().expect("an index")],
        _ => unreachable!("a leaf has no children"),
    });
    *slot = new;
}

/// Runs `qavoid run file --quick --seeds 1` with a time limit; `Err` says what went wrong.
fn run(file: &Path, out: &Path) -> Result<(), String> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_qavoid"))
        .current_dir(common::root())
        .args([
            "run",
            file.to_str().unwrap(),
            "--quick",
            "--seeds",
            "1",
            "--threads",
            "1",
            "--fresh",
            "--out",
        ])
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut stderr = String::new();
            std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut stderr).unwrap();
            if status.success() {
                return if out.join("manifest.json").is_file() && out.join("summary.json").is_file() {
                    Ok(())
                } else {
                    Err("succeeded without writing its files".into())
                };
            }
            if status.code() != Some(1) {
                return Err(format!("ended by {status}: {stderr}"));
            }
            // Refused: one line, naming the file, nothing written.
            if stderr.lines().count() != 1 || !stderr.contains(file.to_str().unwrap()) {
                return Err(format!("refused, but not in one line naming the file: {stderr}"));
            }
            if out.join("manifest.json").exists() {
                return Err(format!("refused after writing outputs: {stderr}"));
            }
            return Err(format!("refused: {}", stderr.trim_end()));
        }
        if start.elapsed() > LIMIT {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!("still running after {LIMIT:?}"));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn sweep(id: &str, text: &str, stride: usize) {
    let dir = common::scratch(&format!("plans-{id}"));
    let base: toml::Value = toml::from_str(text).unwrap();
    let mut keys = Vec::new();
    leaves(&base, &mut Vec::new(), &mut keys);
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    // Every case first (the values drawn in one order), then run on every core, one process each.
    let mut cases = Vec::new();
    let mut case = 0usize;
    for (path, integer) in &keys {
        let values: Vec<toml::Value> = if *integer {
            integers(&mut rng).into_iter().map(toml::Value::Integer).collect()
        } else {
            floats(&mut rng).into_iter().map(toml::Value::Float).collect()
        };
        for value in values {
            case += 1;
            if case % stride == 0 {
                cases.push((case, path, value));
            }
        }
    }
    let next = std::sync::atomic::AtomicUsize::new(0);
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut outcomes: Vec<(usize, Result<(), String>)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                scope.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some((case, path, value)) = cases.get(i) else { return done };
                        let mut doc = base.clone();
                        set(&mut doc, path, value.clone());
                        let file = dir.join(format!("case-{case}.toml"));
                        std::fs::write(&file, toml::to_string(&doc).unwrap()).unwrap();
                        let out = dir.join(format!("out-{case}"));
                        let outcome = run(&file, &out);
                        let _ = std::fs::remove_dir_all(&out);
                        done.push((i, outcome));
                    }
                })
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    outcomes.sort_by_key(|(i, _)| *i);
    let (mut ran, mut refused) = (0, 0);
    let mut failures = Vec::new();
    for (i, outcome) in outcomes {
        let (_, path, value) = &cases[i];
        match outcome {
            Ok(()) => ran += 1,
            Err(e) if e.starts_with("refused: ") => refused += 1,
            Err(e) => failures.push(format!("{} = {value}: {e}", path.join("."))),
        }
    }
    eprintln!("{id}: {ran} ran to the end, {refused} refused up front, {} failed", failures.len());
    assert!(ran > 0 && refused > 0, "{id}: the sweep must see both kinds");
    assert!(
        failures.is_empty(),
        "{id}: {} plans validated and then failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// An experiment without its variants, and with its quick run cut to one seed and 3 epochs.
fn small(text: &str) -> String {
    let text = text.split("\n# A control that should fail").next().unwrap().to_owned();
    let mut in_quick = false;
    let mut out = String::new();
    for line in text.lines().filter(|l| !l.starts_with("confirmation_seed")) {
        if line.starts_with('[') {
            in_quick = line == "[quick]";
        }
        let line = match (in_quick, line.split(" = ").next()) {
            (true, Some("seeds")) => "seeds = 1",
            (true, Some("epochs")) => "epochs = 3",
            _ => line,
        };
        out.push_str(line);
        out.push('\n');
    }
    assert!(out.contains("[quick]\nseeds = 1\nepochs = 3\n"), "the [quick] section moved");
    out
}

#[test]
fn every_plan_that_validates_runs_to_the_end_or_is_refused_up_front() {
    let stride = if std::env::var_os("QAVOID_SLOW").is_some() { 6 } else { 11 };
    sweep("fig7", &small(&common::fig7_text()), stride);
    // A moving obstacle: its speed, radius, track and phases, and the dynamic reward.
    let fig8 = std::fs::read_to_string(common::root().join("experiments/fig8.toml")).unwrap();
    sweep("fig8", &small(&fig8), stride * 2);
}

/// The plans the issue found failing late: an arena of 1e308 m (the Q map's grid had no cell),
/// and 2^31 − 1 substeps (an episode that never ends) are refused up front.
#[test]
fn plans_that_once_failed_late_are_refused_up_front() {
    let dir = common::scratch("plans-late");
    let text = small(&common::fig7_text());
    for (what, edits) in [
        ("arena.width", &[("width = 8.0", "width = 1e308")][..]),
        ("arena.height", &[("height = 8.0", "height = 1000.0")][..]),
        ("robot.substeps", &[("substeps = 5", "substeps = 2147483647")][..]),
        (
            "robot.max_steps",
            &[("substeps = 5", "substeps = 50"), ("max_steps = 300", "max_steps = 1000000")][..],
        ),
    ] {
        let changed = edits.iter().fold(text.clone(), |t, (from, to)| t.replacen(from, to, 1));
        assert_ne!(changed, text);
        let file = dir.join("late.toml");
        std::fs::write(&file, changed).unwrap();
        let err = run(&file, &dir.join("out")).expect_err("refused");
        assert!(err.starts_with("refused: ") && err.contains(what), "{what}: {err}");
    }
}
