//! One writer per folder. Several runs started at once into one output folder: afterwards the
//! folder holds exactly one whole run (its files agree on the seeds), every run either wrote it
//! or said in one line why not (the folder is in use, by which pid), and nothing temporary is
//! left. A held lock is refused at once, naming its holder, and the folder is left untouched;
//! only a cache being cleaned up (pruned by a run that ends, or cleared) is waited for.

mod common;

use std::path::Path;
use std::process::{Command, Output, Stdio};

use qavoid::lock::FolderLock;

fn reproduce(out: &Path, cache: &Path, seeds: u32) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_qavoid"));
    c.current_dir(common::root())
        .args(["reproduce", "fig7", "--quick", "--threads", "1", "--seeds", &seeds.to_string(), "--out"])
        .arg(out)
        .arg("--cache")
        .arg(cache);
    c
}

/// The seeds a file of the folder speaks for.
fn seeds_in(out: &Path) -> (usize, usize, usize) {
    let json = |name: &str| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(out.join(name)).unwrap()).unwrap()
    };
    let manifest = json("manifest.json")["seeds"].as_array().expect("seeds").len();
    let summary = json("summary.json")["seeds"].as_u64().expect("seeds") as usize;
    let episodes = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    let distinct: std::collections::BTreeSet<&str> =
        episodes.lines().skip(1).map(|l| l.split(',').next().unwrap()).collect();
    (manifest, summary, distinct.len())
}

fn leftovers(parent: &Path) -> Vec<String> {
    std::fs::read_dir(parent)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp") || n.contains(".staging") || n.contains(".old"))
        .collect()
}

#[test]
fn runs_started_at_once_into_one_folder_leave_one_whole_run() {
    let dir = common::scratch("concurrent-runs");
    let (out, cache) = (dir.join("out"), dir.join("cache"));
    for round in 0..2 {
        let seeds = [3, 4, 5];
        let children: Vec<_> = seeds
            .iter()
            .map(|&n| {
                reproduce(&out, &cache, n)
                    .stdout(Stdio::piped())
                    .stderr(Stdio::piped())
                    .spawn()
                    .expect("starts")
            })
            .collect();
        let outputs: Vec<Output> = children.into_iter().map(|c| c.wait_with_output().unwrap()).collect();
        let mut winners = Vec::new();
        for (n, o) in seeds.iter().zip(&outputs) {
            let stderr = String::from_utf8_lossy(&o.stderr);
            if o.status.success() {
                winners.push(*n as usize);
            } else {
                assert_eq!(stderr.lines().count(), 1, "one line, round {round}: {stderr}");
                assert!(
                    stderr.starts_with(&format!(
                        "error: {} is in use by another qavoid run (pid ",
                        out.display()
                    )),
                    "says why, round {round}: {stderr}"
                );
            }
        }
        assert!(!winners.is_empty(), "some run must write the folder: {outputs:?}");
        let (manifest, summary, episodes) = seeds_in(&out);
        assert_eq!((manifest, summary), (episodes, episodes), "the files speak for different runs");
        assert!(winners.contains(&episodes), "{episodes} seeds, but the runs that wrote were {winners:?}");
        assert_eq!(leftovers(&dir), Vec::<String>::new());
        assert_eq!(leftovers(&out), Vec::<String>::new());
    }
}

#[test]
fn a_folder_in_use_is_refused_at_once_naming_the_holder_and_left_untouched() {
    let dir = common::scratch("held-folder");
    let (out, cache) = (dir.join("out"), dir.join("cache"));
    let o = reproduce(&out, &cache, 2).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let before = common::files(&out);

    let held = FolderLock::exclusive(&out, "test").expect("the test holds the folder");
    let o = reproduce(&out, &cache, 3).output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert_eq!(
        stderr.trim_end(),
        format!(
            "error: {} is in use by another qavoid run (pid {}): wait for it to finish, or write to another --out",
            out.display(),
            std::process::id()
        )
    );
    assert!(common::files(&out) == before, "the folder is left as it was");
    // A shard folder is owned the same way.
    let shard = dir.join("shard");
    let _shard_lock = FolderLock::exclusive(&shard, "test").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_qavoid"))
        .current_dir(common::root())
        .args(["reproduce", "fig7", "--quick", "--seeds", "2", "--shard", "1/2", "--out"])
        .arg(&shard)
        .output()
        .unwrap();
    assert!(
        !o.status.success() && String::from_utf8_lossy(&o.stderr).contains("is in use by another qavoid run")
    );
    assert!(!shard.exists(), "nothing written");

    // Released, the folder is written again.
    drop(held);
    let o = reproduce(&out, &cache, 3).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(seeds_in(&out), (3, 3, 3));
}

/// A run that starts while its cache is held exclusively (as another run holds it while pruning
/// it at its end, or `qavoid cache --clear`) waits for the cleanup and runs, instead of failing
/// for a cache that runs are meant to share.
#[test]
fn a_run_waits_for_its_cache_to_be_cleaned_up() {
    let dir = common::scratch("cache-cleanup");
    let (out, cache) = (dir.join("out"), dir.join("cache"));
    let cleanup = FolderLock::exclusive(&cache, "test").expect("the test holds the cache");
    let child = reproduce(&out, &cache, 2).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    std::thread::sleep(std::time::Duration::from_millis(500));
    drop(cleanup);
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(seeds_in(&out), (2, 2, 2));
}
