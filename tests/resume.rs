//! Interrupted runs: a real run killed midway (SIGINT or SIGKILL) leaves the previous complete
//! outputs or none, never a part; the rerun reuses the seeds it had finished (same configuration
//! and build) and ends with the same bytes as an uninterrupted run; `--fresh` recomputes.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn qavoid(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_qavoid"));
    c.args(args).current_dir(common::root()).env_remove("RUST_BACKTRACE");
    c
}

fn ok(out: Output) -> String {
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(out.status.success(), "qavoid failed: {}{}", text, String::from_utf8_lossy(&out.stderr));
    text
}

/// fig7 (without its confirmation run and control, so that a unit is a seed) with many more
/// epochs, so that one seed takes a while and a run can be caught midway.
fn long_experiment(dir: &Path) -> PathBuf {
    let text = common::fig7_text_without_variants().replace("epochs = 300 ", "epochs = 1500 ");
    assert!(text.contains("epochs = 1500"));
    let p = dir.join("long.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn units_in(cache: &Path) -> usize {
    std::fs::read_dir(cache)
        .map(|d| {
            d.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                // Not the hidden temporary a unit is written to before its rename.
                .filter(|n| n.ends_with(".unit") && !n.starts_with('.'))
                .count()
        })
        .unwrap_or(0)
}

/// Starts `run`, waits until it has cached at least one more finished seed than the `before`
/// already there, then sends `signal`.
fn interrupt(mut run: Command, cache: &Path, before: usize, signal: &str) {
    use std::os::unix::process::CommandExt;
    // A shell without job control starts background jobs with SIGINT ignored, and an ignored
    // signal stays ignored across exec: the run would then finish despite the kill. The child
    // gets the default disposition back, as a terminal's Ctrl-C finds it.
    // SAFETY: `signal` is async-signal-safe, as a pre_exec hook requires.
    unsafe {
        run.pre_exec(|| {
            libc::signal(libc::SIGINT, libc::SIG_DFL);
            Ok(())
        });
    }
    let mut child: Child = run.stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    let deadline = Instant::now() + Duration::from_secs(300);
    while units_in(cache) == before {
        assert!(child.try_wait().unwrap().is_none(), "the run finished before it could be interrupted");
        assert!(Instant::now() < deadline, "no seed finished within 300 s");
        std::thread::sleep(Duration::from_millis(5));
    }
    let status = Command::new("kill").args([signal, &child.id().to_string()]).status().unwrap();
    assert!(status.success());
    let ended = child.wait().unwrap();
    assert!(!ended.success(), "killed with {signal}, the run must not report success");
}

/// No temporary or staging leftovers, and nothing but the run's own files.
fn assert_clean_parent(parent: &Path) {
    for e in std::fs::read_dir(parent).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(
            !name.contains(".tmp") && !name.contains(".staging") && !name.contains(".old-"),
            "leftover {name} in {}",
            parent.display()
        );
    }
}

fn interrupted_run_resumes(signal: &str, name: &str) {
    let dir = common::scratch(name);
    let file = long_experiment(&dir);
    let file = file.to_str().unwrap();
    let out = dir.join("out");
    let cache = dir.join("cache");
    let (out_s, cache_s) = (out.to_str().unwrap(), cache.to_str().unwrap());
    // Nine seeds on one thread train as two calls of lanes (five and four seeds,
    // `work::batches`), each call's seeds saved when it ends: the kill after the first save
    // leaves the second call unfinished.
    let args = ["run", file, "--seeds", "9", "--threads", "1", "--out", out_s, "--cache", cache_s];

    // A previous complete result in the same folder (a quick run of the same file).
    ok(qavoid(&["run", file, "--quick", "--seeds", "2", "--out", out_s, "--cache", cache_s])
        .output()
        .unwrap());
    let previous = common::files(&out);
    let cached_before = units_in(&cache);

    // Interrupted midway: the previous outputs are exactly as they were.
    interrupt(qavoid(&args), &cache, cached_before, signal);
    assert_eq!(common::files(&out), previous, "the killed run changed the previous outputs");
    let finished = units_in(&cache) - cached_before;
    assert!((1..9).contains(&finished), "{finished} of 9 seeds finished before the kill");
    assert_clean_parent(&dir);

    // The rerun reuses what was finished and ends as an uninterrupted run does.
    let stdout = ok(qavoid(&args).output().unwrap());
    assert!(stdout.contains(&format!("reused {finished} of 9 finished seeds")), "{stdout}");
    let fresh_out = dir.join("fresh");
    let fresh_cache = dir.join("fresh-cache");
    let stdout = ok(qavoid(&[
        "run",
        file,
        "--seeds",
        "9",
        "--threads",
        "1",
        "--out",
        fresh_out.to_str().unwrap(),
        "--cache",
        fresh_cache.to_str().unwrap(),
    ])
    .output()
    .unwrap());
    assert!(!stdout.contains("reused"), "{stdout}");
    common::assert_same_files(&out, &fresh_out);
    assert_clean_parent(&dir);
}

#[test]
fn a_run_killed_by_sigkill_resumes_to_the_same_bytes() {
    interrupted_run_resumes("-KILL", "resume-kill");
}

#[test]
fn a_run_interrupted_by_sigint_resumes_to_the_same_bytes() {
    interrupted_run_resumes("-INT", "resume-int");
}

#[test]
fn the_cache_is_reused_only_for_the_same_configuration_and_fresh_ignores_it() {
    let dir = common::scratch("resume-cache");
    let out = dir.join("fig7");
    let out_s = out.to_str().unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec!["reproduce", "fig7", "--quick", "--out", out_s];
        args.extend_from_slice(extra);
        ok(qavoid(&args).output().unwrap())
    };
    let first = run(&["--seeds", "3"]);
    assert!(!first.contains("reused"), "{first}");
    // The default cache sits beside the output folder; it holds 3 seeds each of the run, its
    // confirmation run and its control.
    let cache = dir.join(".qavoid-cache");
    assert_eq!(units_in(&cache), 9);
    let before = common::files(&out);
    // The same configuration: every seed reused, the same bytes.
    assert!(run(&["--seeds", "3"]).contains("reused 9 of 9 finished seeds"));
    assert_eq!(common::files(&out), before);
    // Fewer seeds: a seed's result does not depend on how many others run, so they are reused.
    assert!(run(&["--seeds", "2"]).contains("reused 6 of 6 finished seeds"));
    // --fresh recomputes, to the same bytes.
    let fresh = run(&["--seeds", "3", "--fresh"]);
    assert!(!fresh.contains("reused"), "{fresh}");
    assert_eq!(common::files(&out), before);
    // A damaged unit is recomputed, not trusted.
    let unit = std::fs::read_dir(&cache).unwrap().next().unwrap().unwrap().path();
    let mut bytes = std::fs::read(&unit).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0xff;
    std::fs::write(&unit, bytes).unwrap();
    let stdout = run(&["--seeds", "3"]);
    assert!(stdout.contains("reused 8 of 9 finished seeds"), "{stdout}");
    assert!(stdout.contains("1 cached seed was damaged: computing again"), "{stdout}");
    assert_eq!(common::files(&out), before);
    // Another build of qavoid (here the same program with one byte appended) trusts none of them.
    let other_build = dir.join("qavoid-other-build");
    let mut exe = std::fs::read(env!("CARGO_BIN_EXE_qavoid")).unwrap();
    exe.push(0);
    std::fs::write(&other_build, exe).unwrap();
    std::fs::set_permissions(&other_build, std::os::unix::fs::PermissionsExt::from_mode(0o755)).unwrap();
    let o = Command::new(&other_build)
        .args(["reproduce", "fig7", "--quick", "--seeds", "3", "--out", out_s])
        .current_dir(common::root())
        .output()
        .unwrap();
    let stdout = ok(o);
    assert!(stdout.contains("9 cached seeds were computed by another build of qavoid"), "{stdout}");
    assert!(!stdout.contains("reused"), "{stdout}");
    assert_eq!(common::files(&out), before, "and computes the same bytes again");
    // Another configuration (another γ) shares nothing.
    let text = common::fig7_text().replace("gamma = 0.7", "gamma = 0.8");
    let other = dir.join("other.toml");
    std::fs::write(&other, text).unwrap();
    let stdout = ok(qavoid(&[
        "run",
        other.to_str().unwrap(),
        "--quick",
        "--seeds",
        "3",
        "--out",
        dir.join("other").to_str().unwrap(),
    ])
    .output()
    .unwrap());
    assert!(!stdout.contains("reused"), "{stdout}");
    // And this build prunes the 9 units the other build wrote (it can never read them): the
    // cache holds this configuration's 9 units only.
    assert!(stdout.contains("pruned 9 files, "), "{stdout}");
    assert_eq!(units_in(&cache), 9);
}

#[test]
fn an_output_folder_of_other_files_is_refused_before_any_work() {
    let dir = common::scratch("resume-refuse");
    let out = dir.join("mine");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("notes.txt"), "keep me").unwrap();
    let o = qavoid(&["reproduce", "fig7", "--quick", "--out", out.to_str().unwrap()]).output().unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("refusing to replace"), "{err}");
    assert_eq!(std::fs::read_to_string(out.join("notes.txt")).unwrap(), "keep me");
    assert!(!dir.join(".qavoid-cache").exists(), "no work was done");
}

/// A unit's key leaves out only what no unit depends on (the id, the title, the plot): fig9,
/// fig8's run drawn at the arrival, asks for fig8's units, which a run that has them reuses,
/// while a number that changes the training (fig8's γ) changes every key.
#[test]
fn fig9_asks_for_fig8s_units_and_a_number_that_matters_changes_them() {
    use qavoid::experiment::spec::{self, Overrides};
    use qavoid::work::Work;
    let load = |path: &Path| spec::load(path, &Overrides::default()).unwrap();
    let fig8 = load(&common::root().join("experiments/fig8.toml"));
    assert_eq!(fig8.units(), load(&common::root().join("experiments/fig9.toml")).units());
    let dir = common::scratch("resume-keys");
    let other = dir.join("fig8.toml");
    let text = std::fs::read_to_string(common::root().join("experiments/fig8.toml")).unwrap();
    assert!(text.contains("gamma = 0.7"));
    std::fs::write(&other, text.replace("gamma = 0.7", "gamma = 0.8")).unwrap();
    let (a, b) = (fig8.units(), load(&other).units());
    assert_eq!(a.len(), b.len());
    assert!(a.iter().all(|k| !b.contains(k)));
}
