//! `reproduce baselines`: classic planners and the learned policy on the same scenarios, same
//! episodes and same metrics; validated input and deterministic output.

mod common;

use qavoid::experiment::baselines::{self, Contender};
use qavoid::experiment::spec::Overrides;

fn path() -> std::path::PathBuf {
    common::root().join("experiments/baselines.toml")
}

#[test]
fn the_shipped_file_names_every_planner_and_scenario() {
    let plan = baselines::load(&path(), &Overrides::default()).expect("validates");
    let ids: Vec<&str> = plan.scenarios.iter().map(|(id, _)| id.as_str()).collect();
    assert_eq!(ids, ["fig7", "fig8", "combined", "crossing", "generalise_fig7", "generalise_combined"]);
    let names: Vec<&str> = plan.controllers.iter().map(|(n, _)| n.as_str()).collect();
    for want in ["potential field", "VFH", "DWA", "DWA (continuous)"] {
        assert!(names.contains(&want), "{want} missing from {names:?}");
    }
    // The scenario's learner and its blind control.
    assert_eq!(plan.controllers.iter().filter(|(_, c)| matches!(c, Contender::Learned { .. })).count(), 2);
}

#[test]
fn a_bad_controller_names_its_key() {
    let text = std::fs::read_to_string(path()).unwrap();
    let dir = common::scratch("baselines-bad");
    let check = |edit: &str, from: &str, key: &str| {
        let file = dir.join("bad.toml");
        std::fs::write(&file, text.replacen(from, edit, 1)).unwrap();
        // Scenarios are found relative to the file.
        for s in ["fig7", "fig8", "combined", "crossing", "generalise_fig7", "generalise_combined"] {
            std::fs::copy(
                common::root().join(format!("experiments/{s}.toml")),
                dir.join(format!("{s}.toml")),
            )
            .unwrap();
        }
        let e = baselines::load(&file, &Overrides::default()).expect_err("must fail").to_string();
        assert!(!e.contains('\n') && e.contains("bad.toml") && e.contains(key), "{key}: {e}");
    };
    check("samples = 1", "samples = 21", "controllers[6].samples");
    check("window = -1.5", "window = 1.5", "controllers[5].window");
    check("threshold = 1.5", "threshold = 0.5", "controllers[5].threshold");
    check("name = \"VFH\"\nspeed = 2.0", "name = \"VFH\"", "controllers[5]");
    check("name = \"potential field\"", "name = \"potential field (continuous)\"", "controllers[4].name");
    check("kind = \"rrt\"", "kind = \"vfh\"", "controllers[5]");
    check("control = \"blind\"", "control = \"blind to the obstacles\"", "controllers[1].control");
    check(
        "\"DWA (cont)\"]",
        "\"NN-Q (trained, greedy)\", \"NN-Q blind to the obstacles (control)\", \"DWA\"]",
        "draws_figure[0]",
    );
}

/// A learned contender on a scenario that trains a table is refused: a trained seed keeps its
/// network for the baselines to run, not a table.
#[test]
fn a_learned_contender_on_a_tabular_scenario_is_refused() {
    let dir = common::scratch("baselines-tabular");
    for s in ["fig7", "fig8", "combined", "crossing", "generalise_fig7", "generalise_combined"] {
        let text = std::fs::read_to_string(common::root().join(format!("experiments/{s}.toml"))).unwrap();
        let text = if s == "fig8" {
            text.replacen("kind = \"nn\"", "kind = \"tabular\"\nbins = 6", 1)
        } else {
            text
        };
        std::fs::write(dir.join(format!("{s}.toml")), text).unwrap();
    }
    let file = dir.join("baselines.toml");
    std::fs::copy(path(), &file).unwrap();
    let e = baselines::load(&file, &Overrides::default()).expect_err("must fail").to_string();
    assert!(
        !e.contains('\n') && e.contains("controllers[0].kind") && e.contains("\"fig8\" trains a table"),
        "{e}"
    );
}

/// The learned contenders' units are their scenarios' own trained seeds, under the experiments'
/// keys: a run that computes one study's reuses them for the other.
#[test]
fn the_learned_contenders_units_are_the_scenarios_own() {
    use qavoid::work::Work;
    let plan = baselines::load(&path(), &Overrides::default()).unwrap();
    let theirs: std::collections::BTreeSet<_> = plan.scenarios.iter().flat_map(|(_, p)| p.units()).collect();
    let ours = plan.units();
    assert_eq!(ours.len(), 300, "30 seeds of each scenario's learner and of its blind control");
    assert!(ours.iter().all(|k| theirs.contains(k)));
}

/// Reduced (each scenario's `[quick]` section): same bytes twice and on 1 vs 2 threads, and the
/// planners' numbers are those of deterministic controllers on the scenario's episodes.
#[test]
fn a_reduced_run_is_deterministic_and_planners_are_measured_on_the_same_episodes() {
    let plan = baselines::load(&path(), &Overrides { quick: true, seeds: Some(2) }).unwrap();
    let write = |name: &str, threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let (outcomes, summary) = pool.install(|| {
            let o = baselines::run_all(&plan, &|| ());
            let s = baselines::summarize(&plan, &o);
            (o, s)
        });
        let dir = common::scratch(name);
        let study = qavoid::experiment::study::Study::from(plan.clone());
        let finished = qavoid::experiment::study::Finished::Baselines { outcomes, summary: summary.clone() };
        qavoid::output::write(&dir, &study, &finished, "qavoid reproduce baselines --quick", None).unwrap();
        (common::files(&dir), summary)
    };
    let (a, summary) = write("baselines-a", 1);
    let (b, _) = write("baselines-b", 2);
    assert_eq!(a.len(), b.len());
    for ((na, ba), (nb, bb)) in a.iter().zip(&b) {
        assert_eq!(na, nb);
        assert!(ba == bb, "{na} differs between 1 and 2 threads");
    }
    // Every controller has a row on every scenario, but the blind control where the scenario has
    // none (the generalise_* ones); a learned policy's units are its 2 seeds, a planner's are the
    // 30 episodes (or the 100 held-out layouts or encounters).
    assert_eq!(summary.rows.len(), plan.scenarios.len() * plan.controllers.len() - 2);
    for r in &summary.rows {
        let heldout = r.scenario.starts_with("generalise") || r.scenario == "crossing";
        let want = match (r.unit.as_str(), heldout) {
            ("seed", _) => 2,
            (_, true) => 100,
            (_, false) => 30,
        };
        assert_eq!(r.units, want, "{} / {}", r.scenario, r.controller);
    }
    // fig7 has no mover: every episode of a planner is the same, so its success is 0 or 1 and
    // its CI is a point.
    for r in summary.rows.iter().filter(|r| r.scenario == "fig7" && r.unit == "episode") {
        let m = &r.metrics[0];
        assert_eq!(m.name, "success");
        assert!(m.mean == Some(0.0) || m.mean == Some(1.0), "{:?}", m);
        assert_eq!(m.ci_lo, m.mean);
        assert_eq!(m.ci_hi, m.mean);
    }
    // The hand-made behaviours under a fixed arbitration solve fig7, fig8 and combined.
    for s in ["fig7", "fig8", "combined"] {
        let r = summary
            .rows
            .iter()
            .find(|r| r.scenario == s && r.controller == "behaviours, fixed arbitration")
            .unwrap();
        assert_eq!(r.metrics[0].mean, Some(1.0), "{s}");
    }
    assert_eq!(summary.answers.len(), plan.scenarios.len());
}
