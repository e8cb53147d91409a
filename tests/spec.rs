//! Experiment files: bad input gives one error naming the file and the key.

mod common;

use std::path::Path;

use qavoid::experiment::spec::{parse, Overrides};

fn error_for(edit: impl Fn(String) -> String) -> String {
    let text = edit(common::fig7_text());
    let err = parse(&text, Path::new("experiments/fig7.toml"), &Overrides::default()).expect_err("must fail");
    let msg = err.to_string();
    assert!(!msg.contains('\n'), "one line: {msg}");
    assert!(msg.starts_with("experiments/fig7.toml"), "names the file: {msg}");
    msg
}

#[test]
fn the_shipped_file_validates_as_the_paper_describes() {
    let plan = common::fig7(&Overrides::default());
    assert_eq!(plan.epochs, 300);
    assert!(plan.seeds >= 30);
    assert_eq!(plan.env.actions.len(), 7);
    assert_eq!(plan.env.sonar.headings.len(), 6);
    assert_eq!(plan.learner.nn().map(|n| n.hidden), Some(18));
    assert_eq!(plan.env.robot.wheel_base, 0.2);
    assert_eq!(plan.eval_epochs().first(), Some(&0));
    assert_eq!(plan.eval_epochs().last(), Some(&300));
    assert_eq!(plan.eval_epochs().len(), 31);
}

#[test]
fn overrides_apply() {
    let q = common::fig7(&Overrides { quick: true, seeds: None });
    assert_eq!((q.seeds, q.epochs), (4, 40));
    let s = common::fig7(&Overrides { quick: true, seeds: Some(9) });
    assert_eq!((s.seeds, s.epochs), (9, 40));
    assert_eq!(s.spec.run.seeds, 9, "the resolved config records the override");
}

#[test]
fn a_bad_value_names_its_key() {
    let msg = error_for(|t| t.replace("speed = 0.3", "speed = -0.3"));
    assert!(msg.contains("`robot.speed`") && msg.contains("> 0"), "{msg}");
    let msg = error_for(|t| t.replace("gamma = 0.7", "gamma = 1.5"));
    assert!(msg.contains("`learner.gamma`"), "{msg}");
    let msg = error_for(|t| t.replace("radius = 0.45", "radius = 0.0"));
    assert!(msg.contains("`obstacles[3].radius`"), "{msg}");
    let msg = error_for(|t| t.replace("activation = \"sigmoid\"", "activation = \"sigmod\""));
    assert!(msg.contains("`learner.activation`") && msg.contains("sigmod"), "{msg}");
    let msg = error_for(|t| t.replace("position = [7.0, 7.0]", "position = [9.0, 7.0]"));
    assert!(msg.contains("`target.position`") && msg.contains("outside the arena"), "{msg}");
}

#[test]
fn a_wrong_type_names_its_key() {
    let msg = error_for(|t| t.replacen("epochs = 300 ", "epochs = \"300\" ", 1));
    assert!(msg.contains("`run.epochs`"), "{msg}");
}

#[test]
fn unknown_and_missing_keys_are_refused() {
    let msg = error_for(|t| t.replace("substeps = 5", "substeps = 5\nsubstep = 5"));
    assert!(msg.contains("unknown field `substep`"), "{msg}");
    let msg = error_for(|t| t.replace("max_steps = 300\n", ""));
    assert!(msg.contains("max_steps"), "{msg}");
}

#[test]
fn a_syntax_error_gives_the_line() {
    let msg = error_for(|t| t.replace("width = 8.0", "width = = 8.0"));
    let line = common::fig7_text().lines().position(|l| l.starts_with("width")).unwrap() + 1;
    assert!(msg.starts_with(&format!("experiments/fig7.toml:{line}:")), "{msg}");
}

#[test]
fn a_start_inside_an_obstacle_is_refused() {
    let msg = error_for(|t| t.replace("position = [1.0, 1.0]", "position = [4.0, 4.0]"));
    assert!(msg.contains("`start.position`"), "{msg}");
}

fn fig8_error(edit: impl Fn(String) -> String) -> String {
    let text = edit(std::fs::read_to_string(common::root().join("experiments/fig8.toml")).unwrap());
    let err = parse(&text, &common::root().join("experiments/fig8.toml"), &Overrides::default())
        .expect_err("must fail");
    let msg = err.to_string();
    assert!(!msg.contains('\n'), "one line: {msg}");
    msg
}

#[test]
fn values_that_would_break_the_run_are_refused() {
    // Tunnelling: 0.3 m/s × 0.5 s over one check is 0.15 m = the radius (fine); 3 m/s is not.
    let msg = error_for(|t| t.replace("speed = 0.3", "speed = 3.0"));
    assert!(msg.contains("`robot.substeps`") && msg.contains("raise substeps to at least 10"), "{msg}");
    let msg = error_for(|t| t.replace("init_range = 0.5", "init_range = 1e308"));
    assert!(msg.contains("`learner.init_range`"), "{msg}");
    let msg = error_for(|t| t.replace("hidden = 18", "hidden = 100000000000"));
    assert!(msg.contains("`learner.hidden`"), "{msg}");
    let msg = error_for(|t| t.replace("bootstrap_reps = 2000", "bootstrap_reps = 0"));
    assert!(msg.contains("`stats.bootstrap_reps`"), "{msg}");
    let msg = error_for(|t| t.replace("max = [6.2, 2.2]", "max = [9.2, 2.2]"));
    assert!(msg.contains("`obstacles[2].max`") && msg.contains("outside the arena"), "{msg}");
}

#[test]
fn moving_obstacles_are_validated() {
    let msg = fig8_error(|t| t.replace("motion = \"straight\"", "motion = \"teleport\""));
    assert!(msg.contains("`movers[0].motion`") && msg.contains("teleport"), "{msg}");
    let msg = fig8_error(|t| t.replace("start = [5.0, 2.0]\n", ""));
    assert!(msg.contains("`movers[0].start`") && msg.contains("required"), "{msg}");
    // Onto the robot's start.
    let msg = fig8_error(|t| t.replace("start = [5.0, 2.0]", "start = [1.0, 4.1]"));
    assert!(msg.contains("starts on the robot"), "{msg}");
    // A path through a static obstacle.
    let msg = fig8_error(|t| {
        t.replace(
            "# No static obstacles",
            "[[obstacles]]\nshape = \"circle\"\ncenter = [5.0, 6.0]\nradius = 0.3\n# No static obstacles",
        )
    });
    assert!(msg.contains("runs into obstacles[0]"), "{msg}");
    // Dynamic inputs without a mover.
    let msg =
        error_for(|t| t.replace("inputs = [\"sonar\", \"theta_rt\"]", "inputs = [\"sonar\", \"d_rd\"]"));
    assert!(msg.contains("`learner.inputs[1]`") && msg.contains("moving obstacle"), "{msg}");
}

#[test]
fn a_base_file_is_merged_key_by_key() {
    let nine =
        qavoid::experiment::spec::load(&common::root().join("experiments/fig9.toml"), &Overrides::default())
            .unwrap();
    assert_eq!(nine.id, "fig9");
    assert_eq!(nine.epochs, 1000);
    assert_eq!(nine.spec.movers.len(), 1);
    // The resolved config holds no `base` key: it stands alone.
    let text = qavoid::output::config_toml(&nine).unwrap();
    assert!(!text.lines().any(|l| l.starts_with("base")), "{text}");
    let again = parse(&text, Path::new("results/fig9/config.toml"), &Overrides::default()).unwrap();
    assert_eq!(again, nine);
    // A missing base names the file.
    let err =
        parse("base = \"nope.toml\"\n", &common::root().join("experiments/x.toml"), &Overrides::default())
            .unwrap_err()
            .to_string();
    assert!(err.contains("`base`") && err.contains("nope.toml"), "{err}");
}

#[test]
fn every_shipped_experiment_file_validates() {
    let mut n = 0;
    for dir in ["experiments", "experiments/tuning"] {
        for entry in std::fs::read_dir(common::root().join(dir)).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|x| x == "toml")
                && !qavoid::experiment::ablation::is_ablation(&path)
                && !qavoid::experiment::baselines::is_baselines(&path)
            {
                let plan = qavoid::experiment::spec::load(&path, &Overrides::default())
                    .unwrap_or_else(|e| panic!("{e}"));
                assert_eq!(
                    Some(plan.id.as_str()),
                    path.file_stem().and_then(|s| s.to_str()),
                    "id matches file name"
                );
                n += 1;
            }
        }
    }
    assert!(n >= 16, "{n} experiment files");
}

#[test]
fn behaviour_selection_is_validated() {
    let with = |body: &str| {
        let body = body.to_owned();
        move |t: String| format!("{t}\n[behaviours]\n{body}\n")
    };
    let ok = "choices = [\"obstacle_avoidance\", \"move_to_target\", \"wander\"]\navoid_range = 1.0\nwander_turn_probability = 0.3";
    let plan =
        parse(&with(ok)(common::fig7_text()), Path::new("experiments/fig7.toml"), &Overrides::default())
            .expect("validates");
    // Three outputs, one per behaviour, named for the outputs.
    assert_eq!(plan.n_choices(), 3);
    assert_eq!(plan.choice_names(), ["obstacle_avoidance", "move_to_target", "wander"]);
    let e = error_for(with(&ok.replace("\"wander\"", "\"dance\"")));
    assert!(e.contains("behaviours.choices[2]") && e.contains("unknown behaviour \"dance\""), "{e}");
    let e = error_for(with(&ok.replace("\"wander\"", "\"move_to_target\"")));
    assert!(e.contains("behaviours.choices[2]") && e.contains("twice"), "{e}");
    let e = error_for(with(&ok.replace("0.3", "1.5")));
    assert!(e.contains("behaviours.wander_turn_probability"), "{e}");
    let e = error_for(with(&ok.replace("avoid_range = 1.0", "avoid_range = 9.0")));
    assert!(e.contains("behaviours.avoid_range"), "{e}");
}

#[test]
fn held_out_layouts_never_overlap_the_training_layouts() {
    let text = std::fs::read_to_string(common::root().join("experiments/generalise_fig7.toml")).unwrap();
    let file = common::root().join("experiments/generalise_fig7.toml");
    let plan = parse(&text, &file, &Overrides::default()).expect("validates");
    let g = plan.generalisation.as_ref().unwrap();
    assert_eq!(g.train.len(), 1000);
    assert_eq!(g.heldout.len(), 100);
    assert!(g.heldout.iter().all(|(k, _)| *k >= 1000), "held-out seeds start after the training seeds");
    // The same seed is the same layout (the generator is a pure function of the seed) ...
    let again = parse(&text, &file, &Overrides::default()).unwrap();
    assert_eq!(again.generalisation, plan.generalisation);
    // ... and no held-out layout is one of the training layouts.
    assert!(g
        .heldout
        .iter()
        .all(|(_, h)| g.train.iter().all(|t| t.start != h.start || t.obstacles != h.obstacles)));
    let bad = text.replace("heldout_first = 1000000", "heldout_first = 999");
    let e = parse(&bad, &file, &Overrides::default()).expect_err("overlap").to_string();
    assert!(e.contains("generalisation.heldout_first") && e.contains("overlap"), "{e}");
    let bad = text.replace("train = \"generated\"", "train = \"some\"");
    let e = parse(&bad, &file, &Overrides::default()).expect_err("unknown").to_string();
    assert!(e.contains("generalisation.train"), "{e}");
    let bad = text.replace("min_start_target = 4.0", "min_start_target = 40.0");
    let e = parse(&bad, &file, &Overrides::default()).expect_err("unsatisfiable").to_string();
    assert!(e.contains("generalisation") && e.contains("no solvable layout"), "{e}");
}

/// The crossing family's file, edited, gives one line naming the file and the key.
fn crossing_error(edit: impl Fn(String) -> String) -> String {
    let path = common::root().join("experiments/crossing.toml");
    let text = edit(std::fs::read_to_string(&path).unwrap());
    let err = parse(&text, &path, &Overrides::default()).expect_err("must fail");
    let msg = err.to_string();
    assert!(!msg.contains('\n') && msg.contains("crossing.toml"), "{msg}");
    msg
}

#[test]
fn a_bad_crossing_family_names_its_key() {
    let msg = crossing_error(|t| t.replace("timing = 0.8", "timing = 1.2"));
    assert!(msg.contains("`crossing.timing`"), "{msg}");
    let msg = crossing_error(|t| t.replace("angle_deg = [45.0, 135.0]", "angle_deg = [135.0, 45.0]"));
    assert!(msg.contains("`crossing.angle_deg`"), "{msg}");
    let msg = crossing_error(|t| t.replace("appear_s = [3.0, 12.0]", "appear_s = [3.0, 40.0]"));
    assert!(msg.contains("`crossing.lead_s`") && msg.contains("arrive before"), "{msg}");
    let msg = crossing_error(|t| t.replace("appear_s = [3.0, 12.0]\n", ""));
    assert!(msg.contains("`crossing.appear_s`") && msg.contains("required by aim"), "{msg}");
    let msg = crossing_error(|t| t.replace("aim = \"course\"", "aim = \"zigzag\""));
    assert!(msg.contains("crossing.aim"), "{msg}");
    let mover = "[[movers]]\nradius = 0.15\nspeed = 0.1\nmotion = \"straight\"\nstart = [5.0, 2.0]\nheading_deg = 90.0\nphase_jitter = 0.0\n";
    let msg = crossing_error(|t| t.replace("movers = []\n", mover));
    assert!(msg.contains("`crossing`") && msg.contains("replaces [[movers]]"), "{msg}");
    // A straight aim is timed against a robot that faces the target.
    let msg = crossing_error(|t| {
        t.replace("aim = \"course\"", "aim = \"straight\"")
            + "\n[start]\nposition = [1.0, 4.0]\nheading_deg = 10.0\n"
    });
    assert!(msg.contains("`start.heading_deg`") && msg.contains("face"), "{msg}");
}

#[test]
fn a_bad_variant_names_its_key() {
    let msg = error_for(|t| t.replace("confirmation_seed = 2007", "confirmation_seed = 7"));
    assert!(msg.contains("`run.confirmation_seed`") && msg.contains("differ"), "{msg}");
    let msg = error_for(|t| t.replace("obstacle_percepts = \"constant\"", "obstacle_percepts = \"dim\""));
    assert!(msg.contains("controls[0] (blind to the obstacles): learner.obstacle_percepts"), "{msg}");
    let msg = error_for(|t| t.replace("[controls.set.learner]", "[controls.set.lerner]"));
    assert!(msg.contains("controls[0] (blind to the obstacles)") && msg.contains("lerner"), "{msg}");
}

#[test]
fn variants_are_declared_by_each_file_and_not_inherited() {
    let plan = common::fig7(&Overrides { quick: true, seeds: Some(2) });
    let names: Vec<&str> = plan.variants.iter().map(|v| v.name.as_str()).collect();
    assert_eq!(names, ["confirmation", "blind to the obstacles"]);
    assert_eq!(plan.variants[0].plan.master_seed, 2007);
    assert!(plan.variants.iter().all(|v| v.plan.variants.is_empty() && v.plan.seeds == 2));
    assert_eq!(plan.variants[1].plan.env.perception, qavoid::sim::env::Perception::Constant);
    // generalise_fig7 starts from fig7 and declares none.
    let g = qavoid::experiment::spec::load(
        &common::root().join("experiments/generalise_fig7.toml"),
        &Overrides::default(),
    )
    .unwrap();
    assert!(g.variants.is_empty());
}

#[test]
fn an_unknown_choice_names_its_key_and_the_known_ones() {
    let cases: [(&str, &str, &str, &str); 4] = [
        ("kind = \"nn\"", "kind = \"nm\"", "`learner.kind`", "tabular"),
        ("[\"sonar\", \"theta_rt\"]", "[\"sonar\", \"theta\"]", "`learner.inputs[1]`", "theta_rt"),
        ("schedule = \"exponential\"", "schedule = \"geometric\"", "`exploration.schedule`", "linear"),
        ("kind = \"boltzmann\"", "kind = \"softmax\"", "`exploration.kind`", "epsilon_greedy"),
    ];
    for (from, to, key, known) in cases {
        let msg = error_for(|t| t.replacen(from, to, 1));
        assert!(msg.contains(key) && msg.contains(known), "{to}: {msg}");
    }
}

#[test]
fn the_learners_optional_parts_are_all_or_nothing() {
    let learner = |extra: &'static str| {
        move |t: String| t.replacen("init_range = 0.5\n", &format!("init_range = 0.5\n{extra}\n"), 1)
    };
    let msg = error_for(learner("replay_capacity = 100"));
    assert!(msg.contains("`learner.replay_batch`") && msg.contains("required"), "{msg}");
    let msg = error_for(learner("replay_batch = 4"));
    assert!(msg.contains("`learner.replay_capacity`") && msg.contains("required"), "{msg}");
    let msg = error_for(learner("replay_capacity = 0\nreplay_batch = 4"));
    assert!(msg.contains("`learner.replay_capacity`") && msg.contains("1..="), "{msg}");
    let msg = error_for(learner("target_sync = 0"));
    assert!(msg.contains("`learner.target_sync`") && msg.contains("leave it out"), "{msg}");
    let msg = error_for(learner("double = true"));
    assert!(msg.contains("`learner.double`") && msg.contains("target network"), "{msg}");
    let text = learner("replay_capacity = 100\nreplay_batch = 4\ntarget_sync = 50\ndouble = true")(
        common::fig7_text(),
    );
    let plan = parse(&text, Path::new("experiments/fig7.toml"), &Overrides::default()).unwrap();
    let nn = plan.learner.nn().expect("a network");
    assert_eq!(nn.replay.map(|r| (r.capacity.get(), r.batch.get())), Some((100, 4)));
    assert_eq!(nn.target.map(|t| (t.sync.get(), t.double)), Some((50, true)));
}

#[test]
fn an_unreadable_file_keeps_the_reason_as_its_source() {
    let err =
        qavoid::experiment::spec::load(Path::new("experiments/no_such_file.toml"), &Overrides::default())
            .expect_err("must fail");
    assert_eq!(err.to_string(), "experiments/no_such_file.toml: cannot read");
    let source = std::error::Error::source(&err).expect("the io::Error");
    assert!(source.downcast_ref::<std::io::Error>().is_some(), "{source}");
}
