//! From a run to its plots: the learning curve (greedy success and training collisions over
//! epochs) and the trajectory map in the manner of the paper's Fig. 7.

use std::path::Path;

use super::plot::PlotError;

type Result<T> = std::result::Result<T, PlotError>;

use super::plot::{
    self, Band, ClosestApproach, HeatPanel, HeatValues, IntervalPlot, IntervalRow, LearningCurvePlot,
    MoverTrack, PathEnd, PathLine, PathStyle, ScatterGrid, ScatterPanel, Snapshot, TrajectoryPlot,
};
use crate::agent::explore::Exploration;
use crate::experiment::ablation::{AblationPlan, AblationSummary};
use crate::experiment::baselines::{BaselinesPlan, BaselinesSummary, Outcomes};
use crate::experiment::log::{EpisodeKind, EpisodeStats, QMap, RunLog, Trace, TracedEpisode};
use crate::experiment::spec::{Plan, Snapshots};
use crate::experiment::summary::{CurvePoint, Summary, LATE_WINDOW, TRAIN_WINDOW};
use crate::sim::crossing::Crossing;
use crate::sim::env::{EnvConfig, Outcome};
use crate::sim::geometry::{wrap_angle, Shape, V2};
use crate::sim::layout::Layout;
use crate::sim::mover::Mover;
use crate::sim::robot::Pose;

fn band(label: &str, points: &[CurvePoint]) -> Band {
    Band {
        label: label.to_owned(),
        x: points.iter().map(|p| f64::from(p.epoch)).collect(),
        mean: points.iter().map(|p| p.mean).collect(),
        lo: points.iter().map(|p| p.lo).collect(),
        hi: points.iter().map(|p| p.hi).collect(),
    }
}

/// `learning_curve.png` / `.svg`.
pub fn learning_curve(plan: &Plan, summary: &Summary, png: &Path, svg: &Path) -> Result<()> {
    let level = (plan.bootstrap.level * 100.0).round();
    let training = &summary.training;
    // The same colour order as the top panel: reaching the target first, collisions second.
    let how = exploring(plan);
    let mut bottom = vec![
        band(&format!("reaches target ({how})"), &training.goals),
        band(&format!("collision ({how})"), &training.collisions),
    ];
    if !training.moving.is_empty() {
        bottom.push(band("collision with the moving obstacle", &training.moving));
    }
    let spec = LearningCurvePlot {
        title: format!(
            "{}: learning over {} seeds{} (mean, {level:.0} % bootstrap CI)",
            plan.id,
            summary.seeds,
            match summary.diverged.len() {
                0 => String::new(),
                k => format!(", {k} more diverged"),
            }
        ),
        x_label: "training epoch".into(),
        top_y_label: "fraction of seeds".into(),
        top: vec![
            band("greedy evaluation reaches target", &summary.greedy_success_curve),
            band("greedy evaluation collides", &summary.greedy_collision_curve),
        ],
        bottom_y_label: format!("training episodes (last {TRAIN_WINDOW})"),
        bottom,
    };
    plot::draw_learning_curve(&spec, png, svg)
}

fn end(o: Outcome) -> PathEnd {
    match o {
        Outcome::Goal => PathEnd::Goal,
        Outcome::Collision => PathEnd::Collision,
        Outcome::Timeout => PathEnd::Timeout,
    }
}

fn line(t: &TracedEpisode, label: Option<String>, style: PathStyle) -> PathLine {
    PathLine { label, points: t.trace.path(), style, end: end(t.stats.outcome) }
}

/// How the training episodes choose, for the curve labels.
fn exploring(plan: &Plan) -> &'static str {
    match plan.exploration {
        Exploration::Boltzmann(_) => "Boltzmann",
        Exploration::EpsilonGreedy(_) => "ε-greedy",
    }
}

/// `trajectory.png` / `.svg`: the layout, seed 0's first training episode (exploring, untrained)
/// and its greedy path after the last epoch, over the final greedy paths of every other seed.
pub fn trajectory(plan: &Plan, log: &RunLog, png: &Path, svg: &Path) -> Result<()> {
    let env = &plan.env;
    let last = plan.epochs;
    let mut paths = Vec::new();
    let others = log.seeds.iter().skip(1).filter_map(|s| s.trace(EpisodeKind::Eval, last));
    let reached = others.clone().filter(|t| t.stats.outcome == Outcome::Goal).count();
    let n_others = others.clone().count();
    for (i, t) in others.enumerate() {
        let label =
            (i == 0).then(|| format!("greedy after {last} epochs, seeds 1–{n_others} ({reached} reach)"));
        paths.push(line(t, label, PathStyle::Faint));
    }
    let mut dynamics = Dynamics::default();
    if let Some(seed0) = log.seeds.first() {
        if let Some(t) = seed0.trace(EpisodeKind::Train, 1) {
            paths.push(line(
                t,
                Some(format!("seed 0, training epoch 1: {}", t.stats.outcome.as_str())),
                PathStyle::Early,
            ));
        }
        if let Some(t) = seed0.trace(EpisodeKind::Eval, last) {
            paths.push(line(
                t,
                Some(format!("seed 0, greedy after {last} epochs: {}", t.stats.outcome.as_str())),
                PathStyle::Learned,
            ));
            let radii = slot_radii(&env.movers, env.encounter);
            let label = |i: usize| {
                Some(match (&plan.crossing, t.trace.phases.get(i)) {
                    (None, Some(phase)) => format!("moving obstacle (seed 0, phase {phase:+.2} s)"),
                    _ => "moving obstacle (seed 0's encounter)".to_owned(),
                })
            };
            dynamics = moving_scene(&t.trace, &t.stats, &radii, label, plan.spec.plot.snapshots);
        }
    }
    let spec = TrajectoryPlot {
        paths,
        movers: dynamics.movers,
        snapshots: dynamics.snapshots,
        closest: dynamics.closest,
        ..map(
            format!("{}: paths before and after learning", plan.id),
            env,
            &env.world.obstacles,
            env.start,
            env.target,
        )
    };
    plot::draw_trajectory(&spec, png, svg)
}

/// An empty map of `env`'s arena with the given layout (obstacles, start pose, target).
fn map(title: String, env: &EnvConfig, obstacles: &[Shape], start: Pose, target: V2) -> TrajectoryPlot {
    TrajectoryPlot {
        title,
        width: env.world.arena.width,
        height: env.world.arena.height,
        obstacles: obstacles
            .iter()
            .map(|s| match *s {
                Shape::Circle { center, radius } => {
                    plot::Shape::Circle { x: center.x, y: center.y, r: radius }
                }
                Shape::Rect { min, max } => plot::Shape::Rect { x0: min.x, y0: min.y, x1: max.x, y1: max.y },
            })
            .collect(),
        start: (start.pos.x, start.pos.y),
        start_heading: start.heading,
        target: (target.x, target.y),
        goal_radius: env.goal_radius,
        paths: Vec::new(),
        robot_radius: env.robot.radius,
        movers: Vec::new(),
        snapshots: Vec::new(),
        closest: None,
    }
}

/// One map panel per traced episode: the episode's layout (the plan's own, or the held-out
/// layout it ran on), its path, its movers' tracks, and snapshots of the robot and the movers
/// around their closest approach.
fn episode_panel(
    plan: &Plan,
    title: String,
    trace: &Trace,
    stats: &EpisodeStats,
    layout: Option<&Layout>,
) -> TrajectoryPlot {
    let env = &plan.env;
    let (obstacles, start, target, radii) = match layout {
        Some(l) => (&l.obstacles[..], l.start, l.target, slot_radii(&l.movers, l.encounter)),
        None => (&env.world.obstacles[..], env.start, env.target, slot_radii(&env.movers, env.encounter)),
    };
    let dynamics = moving_scene(trace, stats, &radii, |_| None, Snapshots::Encounter);
    TrajectoryPlot {
        paths: vec![PathLine {
            label: None,
            points: trace.path(),
            style: PathStyle::Learned,
            end: end(stats.outcome),
        }],
        movers: dynamics.movers,
        snapshots: dynamics.snapshots,
        closest: dynamics.closest,
        ..map(title, env, obstacles, start, target)
    }
}

/// `qmap.png` / `.svg`: seed 0's final network over the arena, at four headings (the start
/// heading and quarter turns from it): the greedy choice (top row) and max_a Q (bottom row), with
/// seed 0's final greedy path and, with movers, each mover frozen where it was when that path came
/// closest to it.
pub fn q_maps(plan: &Plan, log: &RunLog, summary: &Summary, png: &Path, svg: &Path) -> Result<()> {
    let Some(seed0) = log.seeds.first() else { return Ok(()) };
    if seed0.q_maps.is_empty() {
        return Ok(());
    }
    let env = &plan.env;
    let last = seed0.trace(EpisodeKind::Eval, plan.epochs);
    let frozen: Vec<(f64, f64)> = summary.q_map_movers.iter().map(|p| (p.x, p.y)).collect();
    let overlay = |title: String| TrajectoryPlot {
        paths: last.map(|t| line(t, None, PathStyle::Learned)).into_iter().collect(),
        movers: env
            .movers
            .iter()
            .enumerate()
            .map(|(i, m)| MoverTrack {
                label: Some(String::new()),
                points: vec![frozen[i]],
                radius: m.radius,
            })
            .collect(),
        snapshots: if frozen.is_empty() {
            Vec::new()
        } else {
            vec![Snapshot { time: f64::NAN, robot: (f64::NAN, f64::NAN), movers: frozen.clone() }]
        },
        ..map(title, env, &env.world.obstacles, env.start, env.target)
    };
    let deg = |h: f64| (h - env.start.heading).to_degrees().round();
    let heading = |m: &QMap| format!("{:.0}°", wrap_angle(m.heading).to_degrees());
    let mut panels: Vec<HeatPanel> = seed0
        .q_maps
        .iter()
        .map(|m| HeatPanel {
            title: format!("greedy choice, heading {} (start {:+.0}°)", heading(m), deg(m.heading)),
            map: overlay(String::new()),
            nx: m.nx,
            ny: m.ny,
            values: m.greedy.clone(),
            kind: HeatValues::Categorical { labels: plan.choice_names() },
        })
        .collect();
    panels.extend(seed0.q_maps.iter().map(|m| HeatPanel {
        title: format!("max Q, heading {}", heading(m)),
        map: overlay(String::new()),
        nx: m.nx,
        ny: m.ny,
        values: m.max_q.clone(),
        kind: HeatValues::Continuous { label: "max_a Q(s, a)".into() },
    }));
    let title = format!("{}: seed 0's network after {} epochs over the arena", plan.id, plan.epochs);
    plot::draw_heat_grid(&title, &panels, seed0.q_maps.len(), png, svg)
}

/// `heldout.png` / `.svg`: seed 0's final greedy policy on the first held-out layouts.
pub fn heldout_paths(plan: &Plan, log: &RunLog, png: &Path, svg: &Path) -> Result<()> {
    let Some(g) = &plan.generalisation else { return Ok(()) };
    let what = if plan.crossing.is_some() { "encounter" } else { "layout" };
    let Some(seed0) = log.seeds.first() else { return Ok(()) };
    let panels: Vec<TrajectoryPlot> = seed0
        .heldout_traces
        .iter()
        .zip(&seed0.heldout)
        .zip(&g.heldout)
        .map(|((t, e), (k, l))| {
            episode_panel(plan, format!("{what} {k}: {}", e.outcome.as_str()), t, e, Some(l))
        })
        .collect();
    let title = format!("{}: seed 0's final greedy policy on held-out {what}s", plan.id);
    plot::draw_trajectory_grid(&title, &panels, 3, png, svg)
}

/// `paths_<scenario>.png` / `.svg`: every controller on the scenario's first evaluation episode.
pub fn baselines_paths(
    plan: &BaselinesPlan,
    scenario: &Plan,
    id: &str,
    outcomes: &[Outcomes],
    png: &Path,
    svg: &Path,
) -> Result<()> {
    let layout = scenario.generalisation.as_ref().and_then(|g| g.heldout.first().map(|(_, l)| l));
    let panels: Vec<TrajectoryPlot> = outcomes
        .iter()
        .map(|o| {
            let name = &plan.controllers[o.controller].0;
            let e = o.units.first().and_then(|u| u.first()).copied();
            let outcome = e.map_or(Outcome::Timeout, |e| e.outcome);
            let stats = e.unwrap_or(EpisodeStats {
                steps: 0,
                ret: 0.0,
                outcome,
                collided_with: None,
                path_length: 0.0,
                min_clearance: 0.0,
                min_moving_gap: f64::INFINITY,
                closest_moving: None,
            });
            episode_panel(scenario, format!("{name}: {}", outcome.as_str()), &o.first_trace, &stats, layout)
        })
        .collect();
    let which = if layout.is_some() { "the first held-out layout" } else { "its first evaluation episode" };
    plot::draw_trajectory_grid(&format!("{id}: every controller on {which}"), &panels, 3, png, svg)
}

/// `draws_<scenario>.png` / `.svg`: each listed controller's success on every held-out crossing
/// encounter of `scenario`, against when the obstacle comes into view and its arrival offset.
pub fn baselines_draws(summary: &BaselinesSummary, scenario: &str, png: &Path, svg: &Path) -> Result<()> {
    let panels = summary
        .draws
        .iter()
        .filter(|d| d.scenario == scenario)
        .map(|d| ScatterPanel { title: d.controller.clone(), points: d.points.clone() })
        .collect();
    let spec = ScatterGrid {
        title: format!("{scenario}: success on each held-out encounter"),
        x_label: "obstacle comes into view at (s)".into(),
        y_label: "arrival offset (× collision window)".into(),
        value_label: "success: fraction of seeds (a planner: 0 or 1)".into(),
        panels,
    };
    plot::draw_scatter_grid(&spec, png, svg)
}

/// `success.png` / `.svg`: every (scenario, controller)'s success with its CI.
pub fn baselines_intervals(summary: &BaselinesSummary, png: &Path, svg: &Path) -> Result<()> {
    let rows = summary
        .rows
        .iter()
        .map(|r| {
            let m = r.metrics.iter().find(|m| m.name == "success");
            IntervalRow {
                label: format!("{}: {}", r.scenario, r.controller),
                point: m.and_then(|m| m.mean).unwrap_or(f64::NAN),
                lo: m.and_then(|m| m.ci_lo).unwrap_or(f64::NAN),
                hi: m.and_then(|m| m.ci_hi).unwrap_or(f64::NAN),
                highlight: r.unit == "seed",
            }
        })
        .collect();
    let spec = IntervalPlot {
        title: format!(
            "{}: success, {:.0} % CI (learned policy highlighted)",
            summary.id,
            summary.ci_level * 100.0
        ),
        x_label: "fraction of evaluation episodes that reach the target without collision".into(),
        rows,
        reference: None,
        // A little room beyond 0 and 1, so that markers there are drawn whole.
        x_range: Some((-0.03, 1.03)),
    };
    plot::draw_intervals(&spec, png, svg)
}

/// The moving obstacles' part of a trajectory plot.
#[derive(Default)]
struct Dynamics {
    movers: Vec<MoverTrack>,
    snapshots: Vec<Snapshot>,
    closest: Option<ClosestApproach>,
}

/// Snapshots are this far apart around the encounter (s).
const SNAPSHOT_SPACING: f64 = 2.0;

/// The mover tracks, snapshots and closest approach of one traced episode: the movers' radii
/// by slot (the configured movers, then a crossing encounter's), each track's legend label, and
/// where the snapshots go.
fn moving_scene(
    trace: &Trace,
    stats: &EpisodeStats,
    radii: &[f64],
    label: impl Fn(usize) -> Option<String>,
    snapshots: Snapshots,
) -> Dynamics {
    if radii.is_empty() {
        return Dynamics::default();
    }
    let tracks = (0..radii.len().min(trace.start_movers.len()))
        .map(|i| MoverTrack { label: label(i), points: trace.mover_path(i), radius: radii[i] })
        .collect();
    let Some((t_close, robot_c, mover_c)) = stats.closest_moving else {
        return Dynamics { movers: tracks, ..Dynamics::default() };
    };
    let gap = stats.min_moving_gap;
    // The recorded state at step index `i` (`None` = the start) and its time.
    let at = |i: Option<usize>| match i {
        None => (0.0, trace.start.pos, trace.start_movers.clone()),
        Some(i) => (trace.steps[i].time, trace.steps[i].pose.pos, trace.steps[i].movers.clone()),
    };
    let t_end = trace.steps.last().map_or(0.0, |s| s.time);
    let times: Vec<f64> = match snapshots {
        Snapshots::Encounter => (-2..=2).map(|j| t_close + f64::from(j) * SNAPSHOT_SPACING).collect(),
        Snapshots::Arrival => vec![t_close, 0.5 * (t_close + t_end), t_end],
    };
    // The recorded step nearest to each time, without repeats.
    let mut picked: Vec<Option<usize>> = Vec::new();
    for time in times.into_iter().filter(|&x| (0.0..=t_end).contains(&x)) {
        let nearest = std::iter::once(None)
            .chain((0..trace.steps.len()).map(Some))
            .min_by(|&a, &b| (at(a).0 - time).abs().total_cmp(&(at(b).0 - time).abs()));
        if let Some(n) = nearest {
            if !picked.contains(&n) {
                picked.push(n);
            }
        }
    }
    let snapshots = picked
        .into_iter()
        .map(|i| {
            let (time, robot, ms) = at(i);
            Snapshot { time, robot: (robot.x, robot.y), movers: ms.iter().map(|m| (m.x, m.y)).collect() }
        })
        .collect();
    Dynamics {
        movers: tracks,
        snapshots,
        closest: Some(ClosestApproach { robot: (robot_c.x, robot_c.y), mover: (mover_c.x, mover_c.y), gap }),
    }
}

/// The radii of a layout's mover slots: its movers', then its crossing encounter's.
fn slot_radii(movers: &[Mover], encounter: Option<Crossing>) -> Vec<f64> {
    movers.iter().map(|m| m.radius).chain(encounter.map(|c| c.radius)).collect()
}

/// An ablation's `learning_curve.png` / `.svg`: each condition's greedy success (top) and
/// training collisions (bottom).
pub fn ablation_curves(plan: &AblationPlan, summary: &AblationSummary, png: &Path, svg: &Path) -> Result<()> {
    let level = (summary.ci_level * 100.0).round();
    let top = plan.conditions.iter().zip(&summary.curves).map(|((name, _), c)| band(name, c)).collect();
    let bottom = plan
        .conditions
        .iter()
        .zip(&summary.training_collision_curves)
        .map(|((name, _), c)| band(name, c))
        .collect();
    let spec = LearningCurvePlot {
        title: format!(
            "{}: {} seeds per condition (mean, {level:.0} % bootstrap CI)",
            plan.id, summary.seeds
        ),
        x_label: "training epoch".into(),
        top_y_label: "greedy evaluation reaches target".into(),
        top,
        bottom_y_label: format!("training collisions (last {TRAIN_WINDOW})"),
        bottom,
    };
    plot::draw_learning_curve(&spec, png, svg)
}

/// An ablation's `intervals.png` / `.svg`: each condition's IQM with its CI.
pub fn ablation_intervals(summary: &AblationSummary, png: &Path, svg: &Path) -> Result<()> {
    let rows = summary
        .conditions
        .iter()
        .map(|c| IntervalRow {
            label: c.name.clone(),
            point: c.iqm.point.unwrap_or(f64::NAN),
            lo: c.iqm.lo.unwrap_or(f64::NAN),
            hi: c.iqm.hi.unwrap_or(f64::INFINITY),
            highlight: c.reference,
        })
        .collect();
    let reference = summary.conditions.iter().find(|c| c.reference).and_then(|c| c.iqm.point);
    let spec = IntervalPlot {
        title: format!("{}: IQM of the per-seed score, {:.0} % CI", summary.id, summary.ci_level * 100.0),
        x_label: if summary.conditions.iter().any(|c| c.heldout.is_some()) {
            "held-out success (fraction of the held-out layouts reached)".into()
        } else {
            format!("late greedy success (fraction of evaluations in the last {LATE_WINDOW} epochs)")
        },
        rows,
        reference,
        x_range: Some((-0.03, 1.03)),
    };
    plot::draw_intervals(&spec, png, svg)
}
