//! From a run to its plots: the learning curve (greedy success and training collisions over
//! epochs) and the trajectory map in the manner of the paper's Fig. 7.

use std::path::Path;

use anyhow::Result;

use super::plot::{self, Band, LearningCurvePlot, PathEnd, PathLine, PathStyle, TrajectoryPlot};
use crate::experiment::run::{EpisodeKind, RunLog, TracedEpisode};
use crate::experiment::spec::Plan;
use crate::experiment::summary::{training_curve, CurvePoint, Summary, TRAIN_WINDOW};
use crate::sim::env::Outcome;
use crate::sim::geometry::Shape;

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
pub fn learning_curve(
    plan: &Plan,
    log: &RunLog,
    summary: &Summary,
    png: &Path,
    svg: &Path,
) -> Result<()> {
    let level = (plan.bootstrap.level * 100.0).round();
    let train_collisions = training_curve(plan, log, Outcome::Collision, 3_000_000);
    let train_goals = training_curve(plan, log, Outcome::Goal, 4_000_000);
    let spec = LearningCurvePlot {
        title: format!(
            "{}: learning over {} seeds (mean, {level:.0} % bootstrap CI)",
            plan.id, plan.seeds
        ),
        x_label: "training epoch".into(),
        top_y_label: "fraction of seeds".into(),
        top: vec![
            band(
                "greedy evaluation reaches target",
                &summary.greedy_success_curve,
            ),
            band(
                "greedy evaluation collides",
                &summary.greedy_collision_curve,
            ),
        ],
        bottom_y_label: format!("training episodes (last {TRAIN_WINDOW})"),
        bottom: vec![
            band("collision (Boltzmann)", &train_collisions),
            band("reaches target (Boltzmann)", &train_goals),
        ],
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
    PathLine {
        label,
        points: t.trace.path(),
        style,
        end: end(t.stats.outcome),
    }
}

/// `trajectory.png` / `.svg`: the layout, seed 0's first training episode (exploring, untrained)
/// and its greedy path after the last epoch, over the final greedy paths of every other seed.
pub fn trajectory(plan: &Plan, log: &RunLog, png: &Path, svg: &Path) -> Result<()> {
    let env = &plan.env;
    let last = plan.epochs;
    let mut paths = Vec::new();
    let others = log
        .seeds
        .iter()
        .skip(1)
        .filter_map(|s| s.trace(EpisodeKind::Eval, last));
    let reached = others
        .clone()
        .filter(|t| t.stats.outcome == Outcome::Goal)
        .count();
    let n_others = others.clone().count();
    for (i, t) in others.enumerate() {
        let label = (i == 0)
            .then(|| format!("greedy after {last} epochs, seeds 1–{n_others} ({reached} reach)"));
        paths.push(line(t, label, PathStyle::Faint));
    }
    if let Some(seed0) = log.seeds.first() {
        if let Some(t) = seed0.trace(EpisodeKind::Train, 1) {
            paths.push(line(
                t,
                Some(format!(
                    "seed 0, training epoch 1: {}",
                    t.stats.outcome.as_str()
                )),
                PathStyle::Early,
            ));
        }
        if let Some(t) = seed0.trace(EpisodeKind::Eval, last) {
            paths.push(line(
                t,
                Some(format!(
                    "seed 0, greedy after {last} epochs: {}",
                    t.stats.outcome.as_str()
                )),
                PathStyle::Learned,
            ));
        }
    }
    let spec = TrajectoryPlot {
        title: format!("{}: paths before and after learning", plan.id),
        width: env.world.arena.width,
        height: env.world.arena.height,
        obstacles: env
            .world
            .obstacles
            .iter()
            .map(|s| match *s {
                Shape::Circle { center, radius } => plot::Shape::Circle {
                    x: center.x,
                    y: center.y,
                    r: radius,
                },
                Shape::Rect { min, max } => plot::Shape::Rect {
                    x0: min.x,
                    y0: min.y,
                    x1: max.x,
                    y1: max.y,
                },
            })
            .collect(),
        start: (env.start.pos.x, env.start.pos.y),
        start_heading: env.start.heading,
        target: (env.target.x, env.target.y),
        goal_radius: env.goal_radius,
        paths,
        robot_radius: env.robot.radius,
    };
    plot::draw_trajectory(&spec, png, svg)
}
