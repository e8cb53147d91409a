//! Rerun recordings: decoded with the SDK's own decoder, they hold the documented entity paths and
//! one row per logged step; the same run writes the same bytes (from another process, from several
//! threads at once), a different run different bytes; no id comes from the clock or a random
//! generator; the stored blueprint lays out every view; the footer indexes every chunk.
#![cfg(feature = "rerun")]

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use re_sdk::log::{Chunk, LogMsg};
use re_sdk::StoreKind;

use qavoid::experiment::log::{EpisodeKind, RunLog};
use qavoid::experiment::run::run;
use qavoid::experiment::spec::{self, Overrides, Plan};
use qavoid::experiment::study::{Finished, Study};
use qavoid::experiment::summary::summarize;
use qavoid::output::{self, recording};

fn quick(id: &str, dir: &str) -> (Plan, RunLog, std::path::PathBuf) {
    let plan = spec::load(
        &common::root().join(format!("experiments/{id}.toml")),
        &Overrides { quick: true, seeds: Some(3) },
    )
    .unwrap();
    let log = run(&plan, &|| ());
    let summary = summarize(&plan, &log);
    let out = common::scratch(dir);
    let finished = Finished::Experiment { log, summary: Box::new(summary) };
    output::write(&out, &Study::from(plan.clone()), &finished, "test", None).unwrap();
    let Finished::Experiment { log, .. } = finished else { unreachable!("built as an experiment") };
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

/// Every message of an `.rrd` file, in order.
fn messages(path: &Path) -> Vec<LogMsg> {
    let file = std::fs::File::open(path).unwrap();
    re_log_encoding::DecoderApp::decode_lazy(std::io::BufReader::new(file)).map(|m| m.unwrap()).collect()
}

/// The chunks of one store, in file order.
fn chunks(msgs: &[LogMsg], kind: StoreKind) -> Vec<Chunk> {
    msgs.iter()
        .filter_map(|m| match m {
            LogMsg::ArrowMsg(store, arrow) if store.kind() == kind => {
                Some(Chunk::from_arrow_msg(arrow).unwrap())
            }
            _ => None,
        })
        .collect()
}

/// Where the decoded contents of two recordings differ, for a failure message.
fn content_diff(a: &Path, b: &Path) -> String {
    let (ra, rb) = (recording::decode_rows(a).unwrap(), recording::decode_rows(b).unwrap());
    let only_a: Vec<&String> = ra.iter().filter(|r| !rb.contains(r)).take(3).collect();
    let only_b: Vec<&String> = rb.iter().filter(|r| !ra.contains(r)).take(3).collect();
    format!("decoded rows only in {}: {only_a:#?}\nonly in {}: {only_b:#?}", a.display(), b.display())
}

#[test]
fn two_runs_write_the_same_bytes() {
    // One run in this process, the other through the CLI in another process, on one thread.
    let (_, _, a) = quick("fig8", "rrd-a");
    let b = common::scratch("rrd-b");
    let o = Command::new(env!("CARGO_BIN_EXE_qavoid"))
        .current_dir(common::root())
        .args(["reproduce", "fig8", "--quick", "--seeds", "3", "--threads", "1", "--out"])
        .arg(&b)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (a, b) = (a.join("fig8.rrd"), b.join("fig8.rrd"));
    let rows = recording::decode_rows(&a).unwrap();
    assert!(rows.len() > 1000, "{} rows", rows.len());
    assert!(rows.iter().any(|r| r.contains("/episodes/final/seed_2/robot")));
    assert!(std::fs::read(&a).unwrap() == std::fs::read(&b).unwrap(), "{}", content_diff(&a, &b));
}

#[test]
fn the_same_run_writes_the_same_bytes_from_several_threads_at_once() {
    let plan = spec::load(
        &common::root().join("experiments/combined.toml"),
        &Overrides { quick: true, seeds: Some(2) },
    )
    .unwrap();
    let log = run(&plan, &|| ());
    let summary = summarize(&plan, &log);
    let dir = common::scratch("rrd-threads");
    let paths: Vec<PathBuf> = (0..4).map(|i| dir.join(format!("{i}.rrd"))).collect();
    std::thread::scope(|s| {
        for p in &paths {
            s.spawn(|| recording::write(p, &plan, &log, &summary, "qavoid-combined-test").unwrap());
        }
    });
    let first = std::fs::read(&paths[0]).unwrap();
    for p in &paths[1..] {
        assert!(std::fs::read(p).unwrap() == first, "{}", content_diff(&paths[0], p));
    }
    // The recording id is the store id: another id, other bytes (and the same rows).
    let other = dir.join("other.rrd");
    recording::write(&other, &plan, &log, &summary, "qavoid-combined-other").unwrap();
    assert_ne!(std::fs::read(&other).unwrap(), first);
    assert_eq!(recording::decode_rows(&other).unwrap(), recording::decode_rows(&paths[0]).unwrap());
}

#[test]
fn a_different_run_writes_different_bytes() {
    let plan = |seeds| {
        spec::load(
            &common::root().join("experiments/fig8.toml"),
            &Overrides { quick: true, seeds: Some(seeds) },
        )
        .unwrap()
    };
    let dir = common::scratch("rrd-different");
    let write = |plan: &Plan, name: &str| {
        let log = run(plan, &|| ());
        let path = dir.join(name);
        // The same recording id for both, so that only the data can tell them apart.
        recording::write(&path, plan, &log, &summarize(plan, &log), "qavoid-fig8-same-id").unwrap();
        path
    };
    let (two, three) = (write(&plan(2), "two.rrd"), write(&plan(3), "three.rrd"));
    assert_ne!(std::fs::read(&two).unwrap(), std::fs::read(&three).unwrap());
    assert_ne!(recording::decode_rows(&two).unwrap(), recording::decode_rows(&three).unwrap());
}

#[test]
fn no_id_comes_from_the_clock_or_a_random_generator() {
    let (plan, _, out) = quick("fig8", "rrd-ids");
    let msgs = messages(&out.join("fig8.rrd"));
    // Row ids, chunk ids and the store infos' row ids: TUIDs counted from 1 ns after 1970, each once.
    let mut ids = Vec::new();
    for m in &msgs {
        match m {
            LogMsg::SetStoreInfo(info) => ids.push(info.row_id.as_u128()),
            LogMsg::ArrowMsg(_, arrow) => {
                let chunk = Chunk::from_arrow_msg(arrow).unwrap();
                ids.push(chunk.id().as_tuid().as_u128());
                ids.extend(chunk.row_ids().map(|r| r.as_tuid().as_u128()));
                assert!(
                    chunk.timelines().keys().all(|t| !["log_time", "log_tick"].contains(&t.as_str())),
                    "{}: {:?}",
                    chunk.entity_path(),
                    chunk.timelines().keys().collect::<Vec<_>>()
                );
            }
            LogMsg::BlueprintActivationCommand(_) => {}
        }
    }
    let n = ids.len() as u128;
    assert!(
        ids.iter().all(|&id| id & u128::from(u64::MAX) == 0 && (1..=n).contains(&(id >> 64))),
        "{ids:x?}"
    );
    ids.sort_unstable();
    ids.dedup();
    assert_eq!(ids.len() as u128, n, "every id once");
    // The store ids: the recording id, and the blueprint's from it.
    let stores: Vec<String> = msgs
        .iter()
        .filter_map(|m| match m {
            LogMsg::SetStoreInfo(info) => Some(info.info.store_id.recording_id().to_string()),
            _ => None,
        })
        .collect();
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("manifest.json")).unwrap()).unwrap();
    let id = format!("qavoid-{}-{}", plan.id, manifest["config_hash"].as_str().unwrap());
    assert_eq!(stores, [id.clone(), format!("{id}-blueprint")]);
}

#[test]
fn the_blueprint_lays_out_every_view() {
    use re_sdk::external::arrow::array::{ArrayRef, AsArray as _};
    use re_sdk::external::arrow::datatypes::UInt8Type;
    let (_, _, out) = quick("fig8", "rrd-blueprint");
    let msgs = messages(&out.join("fig8.rrd"));
    let bp = chunks(&msgs, StoreKind::Blueprint);
    // A blueprint entity's one value of a component.
    let value = |entity: &str, component: &str| -> ArrayRef {
        let c =
            bp.iter().find(|c| c.entity_path().to_string() == entity).unwrap_or_else(|| panic!("{entity}"));
        let (_, col) = c.components().iter().find(|(id, _)| id.as_str() == component).expect(component);
        col.list_array.value(0)
    };
    let strings = |entity: &str, component: &str| -> Vec<String> {
        value(entity, component).as_string::<i32>().iter().map(|x| x.unwrap().to_owned()).collect()
    };
    let paths: Vec<String> = bp.iter().map(|c| c.entity_path().to_string()).collect();
    let views: Vec<&String> =
        paths.iter().filter(|p| p.starts_with("/view/") && !p.ends_with("ViewContents")).collect();
    let containers: Vec<&String> = paths.iter().filter(|p| p.starts_with("/container/")).collect();
    assert_eq!((views.len(), containers.len()), (7, 3), "{paths:#?}");
    let mut names: Vec<(String, String)> = views
        .iter()
        .map(|v| {
            (
                strings(v, "ViewBlueprint:class_identifier").concat(),
                strings(v, "ViewBlueprint:display_name").concat(),
            )
        })
        .collect();
    names.sort();
    assert_eq!(
        names.iter().map(|(c, n)| format!("{c}: {n}")).collect::<Vec<_>>(),
        [
            "2D: every seed after learning",
            "2D: seed 0 after learning",
            "2D: seed 0 at epoch 1",
            "TimeSeries: Q-values (seed 0, learned)",
            "TimeSeries: learning curve (x: training epoch)",
            "TimeSeries: probabilities (seed 0, learned)",
            "TimeSeries: rewards (seed 0, learned)",
        ]
    );
    for v in &views {
        assert!(paths.contains(&format!("{v}/ViewContents")), "{v} has contents");
    }
    // Every child a container names is logged, every view and container but the root is some
    // container's child once, and the viewport's root is the remaining container.
    let mut children: Vec<String> =
        containers.iter().flat_map(|c| strings(c, "ContainerBlueprint:contents")).collect();
    children.sort();
    let mut expected: Vec<String> = views.iter().map(|v| v.to_string()).collect();
    let root: Vec<&&String> = containers.iter().filter(|c| !children.contains(c)).collect();
    assert_eq!(root.len(), 1, "one root: {children:#?}");
    expected.extend(containers.iter().filter(|c| !root.contains(c)).map(|c| c.to_string()));
    expected.sort();
    assert_eq!(children, expected);
    let root_value = value("/viewport", "ViewportBlueprint:root_container");
    let bytes = root_value.as_fixed_size_list().value(0).as_primitive::<UInt8Type>().values().to_vec();
    let root_id = re_sdk_types::datatypes::Uuid { bytes: bytes.try_into().unwrap() };
    assert_eq!(root, [&&format!("/container/{root_id}")]);
    assert_eq!(strings("/time_panel", "TimePanelBlueprint:timeline"), ["step"]);
    // And the blueprint is activated once it is complete.
    let activation =
        msgs.iter().position(|m| matches!(m, LogMsg::BlueprintActivationCommand(c) if c.make_active));
    let last_bp =
        msgs.iter().rposition(|m| matches!(m, LogMsg::ArrowMsg(s, _) if s.kind() == StoreKind::Blueprint));
    assert!(activation > last_bp, "{activation:?} after {last_bp:?}");
}

#[test]
fn the_footer_indexes_every_chunk() {
    use re_log_encoding::{
        Decodable as _, MessageHeader, MessageKind, RawRrdManifest, RrdFooter, StreamFooter,
        ToApplication as _, ToTransport,
    };
    let (_, _, out) = quick("fig8", "rrd-footer");
    let path = out.join("fig8.rrd");
    let bytes = std::fs::read(&path).unwrap();
    let stream_footer =
        StreamFooter::from_rrd_bytes(&bytes[bytes.len() - StreamFooter::ENCODED_SIZE_BYTES..]).unwrap();
    let span = stream_footer.entries[0].rrd_footer_byte_span_from_start_excluding_header;
    let payload = &bytes[span.start as usize..(span.start + span.len) as usize];
    assert_eq!(StreamFooter::compute_crc(payload), stream_footer.entries[0].crc_excluding_header);
    let header = MessageHeader::from_rrd_bytes(
        &bytes[span.start as usize - MessageHeader::ENCODED_SIZE_BYTES..span.start as usize],
    )
    .unwrap();
    assert_eq!((header.kind, header.len), (MessageKind::End, span.len));
    let footer = <RrdFooter as ToTransport>::Output::from_rrd_bytes(payload).unwrap();
    let manifests: Vec<RawRrdManifest> =
        footer.manifests.iter().map(|m| m.to_application(()).unwrap()).collect();
    let msgs = messages(&path);
    assert_eq!(manifests.len(), 2, "the recording's and the blueprint's");
    for m in &manifests {
        m.sanity_check_heavy().unwrap();
        // The manifest lists the store's chunks, in file order, each at an ArrowMsg frame of its size.
        let ids: Vec<_> = m.col_chunk_id().unwrap().collect();
        let expected: Vec<_> = chunks(&msgs, m.store_id.kind()).iter().map(|c| c.id()).collect();
        assert_eq!(ids, expected, "{:?}", m.store_id);
        for (offset, size) in m.col_chunk_byte_offset().unwrap().zip(m.col_chunk_byte_size().unwrap()) {
            let at = offset as usize - MessageHeader::ENCODED_SIZE_BYTES;
            let h = MessageHeader::from_rrd_bytes(&bytes[at..offset as usize]).unwrap();
            assert_eq!((h.kind, h.len), (MessageKind::ArrowMsg, size));
        }
    }
}
