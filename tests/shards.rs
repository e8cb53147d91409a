//! Sharded runs: `reproduce <id> --shard K/N` for every K, then `merge`, gives the same bytes in
//! every output file as one unsharded run, for any N; `merge` refuses a missing, duplicated or
//! foreign shard and then writes nothing.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn qavoid(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_qavoid"))
        .args(args)
        .current_dir(common::root())
        .env_remove("RUST_BACKTRACE")
        .output()
        .unwrap()
}

fn ok(args: &[&str]) -> String {
    let o = qavoid(args);
    assert!(o.status.success(), "qavoid {args:?} failed: {}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The single error line of a refused command.
fn refused(args: &[&str]) -> String {
    let o = qavoid(args);
    assert!(!o.status.success(), "qavoid {args:?} should fail");
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(e.lines().count(), 1, "one line: {e}");
    e
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Runs every shard of `id` into `dir/shard-K`, and returns the folders.
fn shards(id: &str, plan: &[&str], n: u32, dir: &Path) -> Vec<PathBuf> {
    (0..n)
        .map(|k| {
            let d = dir.join(format!("shard-{k}"));
            let shard = format!("{k}/{n}");
            let mut args = vec!["reproduce", id, "--shard", &shard, "--out", s(&d), "--threads", "1"];
            args.extend_from_slice(plan);
            ok(&args);
            d
        })
        .collect()
}

fn merge(id: &str, plan: &[&str], dirs: &[PathBuf], out: &Path) -> Output {
    let mut args = vec!["merge", id, "--out", s(out)];
    args.extend_from_slice(plan);
    args.extend(dirs.iter().map(|d| s(d)));
    qavoid(&args)
}

fn merged_equals_unsharded(id: &str, plan: &[&str], counts: &[u32]) {
    let dir = common::scratch(&format!("shards-{id}"));
    let reference = dir.join("reference");
    let mut args = vec!["reproduce", id, "--out", s(&reference)];
    args.extend_from_slice(plan);
    ok(&args);
    for &n in counts {
        let work = dir.join(format!("n{n}"));
        let dirs = shards(id, plan, n, &work);
        let out = work.join("merged");
        let o = merge(id, plan, &dirs, &out);
        assert!(o.status.success(), "merge of {n} shards: {}", String::from_utf8_lossy(&o.stderr));
        common::assert_same_files(&reference, &out);
    }
}

#[test]
fn fig7_merged_from_1_2_and_7_shards_equals_the_unsharded_run() {
    merged_equals_unsharded("fig7", &["--quick", "--seeds", "7"], &[1, 2, 7]);
}

#[test]
fn an_ablation_and_the_baselines_merge_to_the_unsharded_bytes() {
    merged_equals_unsharded("ablation_temperature", &["--quick", "--seeds", "3"], &[4]);
    merged_equals_unsharded("baselines", &["--quick", "--seeds", "2"], &[3]);
}

#[test]
fn merge_refuses_missing_duplicated_and_foreign_shards_and_writes_nothing() {
    let dir = common::scratch("shards-refuse");
    let plan = ["--quick", "--seeds", "4"];
    let dirs = shards("fig7", &plan, 3, &dir.join("a"));
    let out = dir.join("out");
    let check = |o: Output, what: &str, needle: &str| {
        assert!(!o.status.success(), "{what}: merge should fail");
        let e = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(e.lines().count(), 1, "{what}: one line: {e}");
        assert!(e.contains(needle), "{what}: {e}");
        assert!(!out.exists(), "{what}: wrote {}", out.display());
    };
    check(merge("fig7", &plan, &dirs[..2], &out), "missing", "missing shard 2/3");
    check(
        merge("fig7", &plan, &[dirs[0].clone(), dirs[1].clone(), dirs[1].clone(), dirs[2].clone()], &out),
        "duplicated",
        "appears twice",
    );
    // A shard of another configuration (another seed count) of the same experiment.
    let other = shards("fig7", &["--quick", "--seeds", "5"], 3, &dir.join("b"));
    check(
        merge("fig7", &plan, &[dirs[0].clone(), other[1].clone(), dirs[2].clone()], &out),
        "foreign",
        "another configuration",
    );
    // A shard of another experiment.
    let fig8 = shards("fig8", &plan, 3, &dir.join("c"));
    check(
        merge("fig7", &plan, &[dirs[0].clone(), dirs[1].clone(), fig8[2].clone()], &out),
        "other experiment",
        "experiment \"fig8\"",
    );
    // A shard cut another way (of 2, not 3).
    let halves = shards("fig7", &plan, 2, &dir.join("d"));
    check(
        merge("fig7", &plan, &[dirs[0].clone(), halves[1].clone(), dirs[2].clone()], &out),
        "other split",
        "shard 1/2",
    );
    // A folder that is no shard.
    check(
        merge("fig7", &plan, &[dirs[0].clone(), dir.clone(), dirs[2].clone()], &out),
        "no shard",
        "is not a shard folder",
    );
    // An unfinished shard: its manifest is there, one of its units is not.
    let unit = std::fs::read_dir(&dirs[1])
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|x| x == "unit"))
        .unwrap();
    std::fs::remove_file(&unit).unwrap();
    check(merge("fig7", &plan, &dirs, &out), "unfinished", "lacks unit");
    // And the whole thing still merges once the shard is rerun (it recomputes only that unit: the
    // shard holds 4 of the 12 units, 4 seeds each of the run, its confirmation run and control).
    let again = ok(&["reproduce", "fig7", "--shard", "1/3", "--out", s(&dirs[1]), "--quick", "--seeds", "4"]);
    assert!(again.contains("reused 3 of 4"), "one of its units was gone: {again}");
    assert!(merge("fig7", &plan, &dirs, &out).status.success());
}

#[test]
fn slurm_scripts_run_every_shard_then_the_merge() {
    let dir = common::scratch("shards-slurm");
    let work = dir.join("work");
    let out = ok(&[
        "slurm",
        "fig7",
        "--shards",
        "4",
        "--quick",
        "--seeds",
        "4",
        "--out",
        s(&dir.join("out")),
        "--work",
        s(&work),
        "--partition",
        "short",
        "--time",
        "00:10:00",
        "--mem",
        "1G",
    ]);
    assert!(out.contains("array.sbatch"), "{out}");
    let array = std::fs::read_to_string(work.join("array.sbatch")).unwrap();
    let merge = std::fs::read_to_string(work.join("merge.sbatch")).unwrap();
    assert!(array.starts_with("#!/bin/bash\n"));
    for line in [
        "#SBATCH --array=0-3\n",
        "#SBATCH --partition=short\n",
        "#SBATCH --time=00:10:00\n",
        "#SBATCH --mem=1G\n",
    ] {
        assert!(array.contains(line), "{line} in {array}");
    }
    assert!(
        array.contains("reproduce fig7") && array.contains("--shard \"${SLURM_ARRAY_TASK_ID}/4\""),
        "{array}"
    );
    assert!(
        merge.contains(" merge fig7 ") && merge.contains(&format!("{}/shards/3", work.display())),
        "{merge}"
    );
    assert!(!merge.contains("--array"));
    // Bad input is refused in one line.
    refused(&["slurm", "fig7", "--shards", "0", "--work", s(&work)]);
    refused(&["reproduce", "fig7", "--quick", "--shard", "4/4", "--out", s(&dir.join("x"))]);
    refused(&["reproduce", "all", "--quick", "--shard", "0/2", "--out", s(&dir.join("x"))]);
}
