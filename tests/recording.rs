//! Rerun recordings: decoded with the SDK's own decoder, they hold the documented entity paths and
//! one row per logged step; two runs record the same content.
#![cfg(feature = "rerun")]

mod common;

use qavoid::experiment::run::{run, EpisodeKind, RunLog};
use qavoid::experiment::spec::{self, Overrides, Plan};
use qavoid::experiment::summary::summarize;
use qavoid::output::{recording, write_run};

fn quick(id: &str, dir: &str) -> (Plan, RunLog, std::path::PathBuf) {
    let plan = spec::load(
        &common::root().join(format!("experiments/{id}.toml")),
        &Overrides { quick: true, seeds: Some(3) },
    )
    .unwrap();
    let log = run(&plan, &|| ());
    let summary = summarize(&plan, &log);
    let out = common::scratch(dir);
    write_run(&out, &plan, &log, &summary, "test", None).unwrap();
    (plan, log, out)
}

#[test]
fn the_recording_holds_every_episode_step_by_step() {
    let (plan, log, out) = quick("combined", "rrd-combined");
    let path = out.join("combined.rrd");
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[..4], b"RRF2", "an RRD file");
    let counts = recording::decode_row_counts(&path).unwrap();
    let rows = |entity: &str| counts.get(&format!("/{entity}")).copied().unwrap_or(0);
    for entity in ["world/arena", "world/obstacles", "world/target", "world/start"] {
        assert_eq!(rows(entity), 1, "{entity}: {counts:?}");
    }
    let last = plan.epochs;
    let episodes: Vec<(String, usize)> =
        std::iter::once(("seed_0/early".to_owned(), log.seeds[0].trace(EpisodeKind::Train, 1)))
            .chain(std::iter::once((
                "seed_0/learned".to_owned(),
                log.seeds[0].trace(EpisodeKind::Eval, last),
            )))
            .chain(
                log.seeds
                    .iter()
                    .map(|s| (format!("final/seed_{}", s.index), s.trace(EpisodeKind::Eval, last))),
            )
            .map(|(n, t)| (n, t.expect("traced").trace.steps.len()))
            .collect();
    assert_eq!(episodes.len(), 2 + 3);
    for (name, steps) in episodes {
        let e = |leaf: &str| rows(&format!("episodes/{name}/{leaf}"));
        // Poses before each action and the final one; per-action data once per action.
        assert_eq!(e("robot"), steps + 1, "{name}");
        assert_eq!(e("heading"), steps + 1, "{name}");
        assert_eq!(e("path"), steps + 1, "{name}");
        assert_eq!(e("movers"), steps + 1, "{name}");
        assert_eq!(e("sonar"), steps, "{name}");
        assert_eq!(e("action"), steps, "{name}");
        for action in ["forward", "left_10", "left_30", "left_50", "right_10", "right_30", "right_50"] {
            assert_eq!(e(&format!("q/{action}")), steps, "{name} q/{action}");
            assert_eq!(e(&format!("p/{action}")), steps, "{name} p/{action}");
        }
        for term in ["r_rt", "r_rd", "r_rs", "total"] {
            assert_eq!(e(&format!("reward/{term}")), steps, "{name} {term}");
        }
    }
    assert_eq!(rows("learning/greedy_success"), plan.eval_epochs().len());
    assert_eq!(rows("learning/greedy_collision"), plan.eval_epochs().len());
}

#[test]
fn two_runs_record_the_same_content() {
    let (_, _, a) = quick("fig8", "rrd-a");
    let (_, _, b) = quick("fig8", "rrd-b");
    let (ra, rb) = (
        recording::decode_rows(&a.join("fig8.rrd")).unwrap(),
        recording::decode_rows(&b.join("fig8.rrd")).unwrap(),
    );
    assert!(ra.len() > 1000, "{} rows", ra.len());
    if ra != rb {
        let only_a: Vec<&String> = ra.iter().filter(|r| !rb.contains(r)).take(3).collect();
        let only_b: Vec<&String> = rb.iter().filter(|r| !ra.contains(r)).take(3).collect();
        panic!("decoded recordings differ:\n{only_a:#?}\nvs\n{only_b:#?}");
    }
    // And the content is the run's: a different master seed changes it.
    assert!(ra.iter().any(|r| r.contains("/episodes/final/seed_2/robot")));
}
