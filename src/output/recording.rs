//! Rerun recordings (`<id>.rrd`), written from a run's recorded data after the run: the world,
//! a representative seed's early and learned episodes, every seed's final greedy episode, and the
//! learning curve on its own timeline. Also a decoder used by the tests.
//!
//! Entity paths:
//! - `world/arena`, `world/obstacles`, `world/target`, `world/start`: the layout (static);
//! - `episodes/<name>/…` per recorded episode, where `<name>` is `seed_0/early` (training epoch 1),
//!   `seed_0/learned` (the greedy episode after the last epoch) or `final/seed_<i>` (every seed's
//!   greedy episode after the last epoch):
//!   `robot` (the disc), `heading`, `path` (so far), `sonar` (the six cones cut at their ranges),
//!   `movers` (moving obstacles), `q/<action>` and `p/<action>` (each action's Q-value and selection
//!   probability), `action` (the chosen action, as text), `reward/r_rt`, `reward/r_rd`,
//!   `reward/r_rs`, `reward/total`;
//! - `learning/greedy_success`, `learning/greedy_collision`: the fraction of seeds, per evaluated
//!   epoch.
//!
//! Timelines: `step` (control step within an episode), `sim_time` (simulated seconds) and `epoch`
//! (the episode's training epoch; the learning curve lives on it alone). A blueprint stored with
//! the recording lays the viewer out: arena views beside time series.

use std::path::Path;

use anyhow::{Context, Result};
use re_sdk::RecordingStream;
use re_sdk_types::archetypes::{Arrows2D, Ellipses2D, LineStrips2D, Points2D, Scalars, TextLog};
use re_sdk_types::components::Color;

use crate::experiment::run::{EpisodeKind, RunLog, TracedEpisode};
use crate::experiment::spec::Plan;
use crate::experiment::summary::Summary;
use crate::sim::env::action_name;
use crate::sim::geometry::{Shape, V2};

// The plots' colours.
fn robot_colour() -> Color {
    Color::from_rgb(31, 90, 200)
}
fn obstacle_colour() -> Color {
    Color::from_rgb(110, 110, 110)
}
fn mover_colour() -> Color {
    Color::from_rgb(128, 60, 170)
}
fn goal_colour() -> Color {
    Color::from_rgb(30, 150, 60)
}
fn sonar_colour() -> Color {
    Color::from_rgb(240, 150, 30)
}

/// Points of a circle outline.
fn circle(c: V2, r: f64) -> Vec<[f32; 2]> {
    (0..=48)
        .map(|k| {
            let a = f64::from(k) / 48.0 * std::f64::consts::TAU;
            [(c.x + r * a.cos()) as f32, (c.y + r * a.sin()) as f32]
        })
        .collect()
}

fn pt(v: V2) -> [f32; 2] {
    [v.x as f32, v.y as f32]
}

/// The episodes a recording holds, with their entity names.
pub fn recorded_episodes<'a>(plan: &Plan, log: &'a RunLog) -> Vec<(String, &'a TracedEpisode)> {
    let last = plan.epochs;
    let mut out = Vec::new();
    if let Some(s0) = log.seeds.first() {
        if let Some(t) = s0.trace(EpisodeKind::Train, 1) {
            out.push(("seed_0/early".to_owned(), t));
        }
        if let Some(t) = s0.trace(EpisodeKind::Eval, last) {
            out.push(("seed_0/learned".to_owned(), t));
        }
    }
    for s in &log.seeds {
        if let Some(t) = s.trace(EpisodeKind::Eval, last) {
            out.push((format!("final/seed_{}", s.index), t));
        }
    }
    out
}

fn log_world(rec: &RecordingStream, plan: &Plan) -> Result<()> {
    let env = &plan.env;
    let a = env.world.arena;
    let (w, h) = (a.width as f32, a.height as f32);
    rec.log_static(
        "world/arena",
        &LineStrips2D::new([[[0.0, 0.0], [w, 0.0], [w, h], [0.0, h], [0.0, 0.0]]])
            .with_colors([Color::BLACK]),
    )?;
    let outlines: Vec<Vec<[f32; 2]>> = env
        .world
        .obstacles
        .iter()
        .map(|s| match *s {
            Shape::Circle { center, radius } => circle(center, radius),
            Shape::Rect { min, max } => {
                vec![pt(min), [max.x as f32, min.y as f32], pt(max), [min.x as f32, max.y as f32], pt(min)]
            }
        })
        .collect();
    if !outlines.is_empty() {
        rec.log_static("world/obstacles", &LineStrips2D::new(outlines).with_colors([obstacle_colour()]))?;
    }
    rec.log_static(
        "world/target",
        &Ellipses2D::from_centers_and_half_sizes([pt(env.target)], [[env.goal_radius as f32; 2]])
            .with_colors([goal_colour()])
            .with_labels(["target"]),
    )?;
    let d = V2::from_angle(env.start.heading) * (3.0 * env.robot.radius);
    rec.log_static(
        "world/start",
        &Arrows2D::from_vectors([pt(d)]).with_origins([pt(env.start.pos)]).with_labels(["start"]),
    )?;
    Ok(())
}

/// One episode, step by step: the state each action was chosen in (step k holds the pose before
/// action k, its sonar, Q and probabilities, and the reward it earned), then the final pose.
fn log_episode(rec: &RecordingStream, plan: &Plan, name: &str, ep: &TracedEpisode) -> Result<()> {
    let env = &plan.env;
    let base = format!("episodes/{name}");
    let names = plan.choice_names();
    let action_names: Vec<String> = env.actions.iter().map(|&t| action_name(t)).collect();
    let trace = &ep.trace;
    let n = trace.steps.len();
    let mut path: Vec<[f32; 2]> = vec![pt(trace.start.pos)];
    for k in 0..=n {
        // The pose and movers before action k (after the last action at k = n).
        let (pose, movers, time) = if k == 0 {
            (trace.start, trace.start_movers.clone(), 0.0)
        } else {
            let s = &trace.steps[k - 1];
            (s.pose, s.movers.clone(), s.time)
        };
        rec.set_time_sequence("epoch", i64::from(ep.epoch));
        rec.set_time_sequence("step", k as i64);
        rec.set_duration_secs("sim_time", time);
        if k > 0 {
            path.push(pt(pose.pos));
        }
        rec.log(
            format!("{base}/robot"),
            &Points2D::new([pt(pose.pos)])
                .with_radii([env.robot.radius as f32])
                .with_colors([robot_colour()]),
        )?;
        let heading = V2::from_angle(pose.heading) * (2.0 * env.robot.radius);
        rec.log(
            format!("{base}/heading"),
            &Arrows2D::from_vectors([pt(heading)]).with_origins([pt(pose.pos)]).with_colors([robot_colour()]),
        )?;
        rec.log(format!("{base}/path"), &LineStrips2D::new([path.clone()]).with_colors([robot_colour()]))?;
        if !movers.is_empty() {
            let radii: Vec<f32> = env.movers.iter().map(|m| m.radius as f32).collect();
            rec.log(
                format!("{base}/movers"),
                &Points2D::new(movers.iter().map(|&m| pt(m))).with_radii(radii).with_colors([mover_colour()]),
            )?;
        }
        let Some(step) = trace.steps.get(k) else { break };
        // The six cones, each cut at its reading.
        let cones: Vec<Vec<[f32; 2]>> = env
            .sonar
            .headings
            .iter()
            .zip(&step.sonar)
            .map(|(&h, &r)| {
                let axis = pose.heading + h;
                let apex = pose.pos + V2::from_angle(axis) * env.sonar.mount_radius;
                let half = env.sonar.half_width;
                let mut strip = vec![pt(apex)];
                strip.extend((0..=8).map(|j| {
                    let a = axis - half + 2.0 * half * f64::from(j) / 8.0;
                    pt(apex + V2::from_angle(a) * r)
                }));
                strip.push(pt(apex));
                strip
            })
            .collect();
        let labels: Vec<String> = step.sonar.iter().map(|r| format!("{r:.2} m")).collect();
        rec.log(
            format!("{base}/sonar"),
            &LineStrips2D::new(cones).with_colors([sonar_colour()]).with_labels(labels),
        )?;
        for (i, action) in names.iter().enumerate() {
            rec.log(format!("{base}/q/{action}"), &Scalars::new([step.q[i]]))?;
            rec.log(format!("{base}/p/{action}"), &Scalars::new([step.probs[i]]))?;
        }
        if plan.behaviours.is_some() {
            rec.log(format!("{base}/behaviour"), &TextLog::new(names[step.choice].clone()))?;
        }
        rec.log(format!("{base}/action"), &TextLog::new(action_names[step.action].clone()))?;
        let t = &step.terms;
        rec.log(format!("{base}/reward/r_rt"), &Scalars::new([t.rt]))?;
        rec.log(format!("{base}/reward/r_rd"), &Scalars::new([t.rd]))?;
        rec.log(format!("{base}/reward/r_rs"), &Scalars::new([t.rs]))?;
        rec.log(format!("{base}/reward/total"), &Scalars::new([t.total()]))?;
    }
    rec.reset_time();
    Ok(())
}

fn log_learning(rec: &RecordingStream, summary: &Summary) -> Result<()> {
    for (entity, curve) in [
        ("learning/greedy_success", &summary.greedy_success_curve),
        ("learning/greedy_collision", &summary.greedy_collision_curve),
    ] {
        for p in curve {
            rec.set_time_sequence("epoch", i64::from(p.epoch));
            rec.log(entity, &Scalars::new([p.mean]))?;
        }
    }
    rec.reset_time();
    Ok(())
}

/// The viewer layout stored with the recording: the arena views (seed 0 learned, seed 0 early,
/// every seed's final path) beside the learned episode's Q-values, probabilities and rewards and
/// the learning curve.
fn blueprint() -> re_sdk::blueprint::Blueprint {
    use re_sdk::blueprint::{
        Blueprint, Horizontal, Spatial2DView, Tabs, TimePanel, TimeSeriesView, Vertical,
    };
    let arena = |name: &str, episodes: &str| {
        Spatial2DView::new(name)
            .with_origin("/")
            .with_contents(["+ /world/**".to_owned(), format!("+ /episodes/{episodes}/**")])
    };
    let series = |name: &str, query: &str| TimeSeriesView::new(name).with_contents([format!("+ {query}")]);
    Blueprint::new(Horizontal::new([
        Tabs::new([
            arena("seed 0 after learning", "seed_0/learned").into(),
            arena("seed 0 at epoch 1", "seed_0/early").into(),
            arena("every seed after learning", "final").into(),
        ])
        .into(),
        Vertical::new([
            series("Q-values (seed 0, learned)", "/episodes/seed_0/learned/q/**").into(),
            series("probabilities (seed 0, learned)", "/episodes/seed_0/learned/p/**").into(),
            series("rewards (seed 0, learned)", "/episodes/seed_0/learned/reward/**").into(),
            series("learning curve (timeline: epoch)", "/learning/**").into(),
        ])
        .into(),
    ]))
    // Open on the per-step timeline, where the episodes play.
    .with_time_panel(TimePanel::new().with_timeline("step"))
}

/// Writes the recording of a run to `path` (atomically: a temporary sibling, then a rename).
pub fn write(path: &Path, plan: &Plan, log: &RunLog, summary: &Summary, recording_id: &str) -> Result<()> {
    super::atomic::write_with(path, |tmp| {
        let rec = re_sdk::RecordingStreamBuilder::new("qavoid")
            .recording_id(recording_id)
            .enabled(true)
            .with_blueprint(blueprint())
            .save(tmp)
            .with_context(|| format!("creating {}", tmp.display()))?;
        // No wall-clock timeline: the recording's times are the run's own.
        rec.set_log_time_enabled(false);
        rec.set_log_tick_enabled(false);
        log_world(&rec, plan)?;
        for (name, ep) in recorded_episodes(plan, log) {
            log_episode(&rec, plan, &name, ep)?;
        }
        log_learning(&rec, summary)?;
        rec.flush_blocking().map_err(|e| anyhow::anyhow!("writing {}: {e}", tmp.display()))?;
        drop(rec);
        Ok(())
    })
}

/// The recording-store chunks of an `.rrd` file, decoded with the SDK's own decoder. The
/// blueprint (the viewer layout, with random view ids) is left out: it is not the run's data.
fn recording_chunks(path: &Path) -> Result<Vec<re_sdk::log::Chunk>> {
    let file = std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
    let mut chunks = Vec::new();
    for msg in re_log_encoding::DecoderApp::decode_lazy(std::io::BufReader::new(file)) {
        let msg = msg.with_context(|| format!("decoding {}", path.display()))?;
        let re_sdk::log::LogMsg::ArrowMsg(store, arrow) = msg else { continue };
        if store.kind() == re_sdk::StoreKind::Recording {
            chunks.push(re_sdk::log::Chunk::from_arrow_msg(&arrow)?);
        }
    }
    Ok(chunks)
}

/// The rows of a recording as sorted text lines `entity | timepoint | component = value` (row
/// ids, which hold wall-clock time, left out), so that two recordings can be compared by content.
pub fn decode_rows(path: &Path) -> Result<Vec<String>> {
    use re_sdk::external::arrow::array::Array as _;
    let mut rows = Vec::new();
    for chunk in recording_chunks(path)? {
        let mut timelines: Vec<_> = chunk.timelines().iter().collect();
        timelines.sort_by(|a, b| a.0.as_str().cmp(b.0.as_str()));
        for i in 0..chunk.num_rows() {
            let time: Vec<String> = timelines
                .iter()
                .map(|(name, col)| format!("{}={}", name.as_str(), col.times_raw()[i]))
                .collect();
            for (id, column) in chunk.components().iter() {
                let list = &column.list_array;
                if list.is_null(i) {
                    continue;
                }
                rows.push(format!(
                    "{} | {} | {} = {:?}",
                    chunk.entity_path(),
                    time.join(","),
                    id.as_str(),
                    list.value(i)
                ));
            }
        }
    }
    rows.sort();
    Ok(rows)
}

/// Entity path → number of rows logged to it, from a decoded recording.
pub fn decode_row_counts(path: &Path) -> Result<std::collections::BTreeMap<String, usize>> {
    let mut counts = std::collections::BTreeMap::new();
    for chunk in recording_chunks(path)? {
        *counts.entry(chunk.entity_path().to_string()).or_insert(0) += chunk.num_rows();
    }
    Ok(counts)
}
