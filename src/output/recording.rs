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
//!
//! The file's bytes are a function of the run alone, so that a rerun, or shards merged on a
//! cluster, can be compared with `diff` (they also depend on the SDK version and on the rustc and
//! LLVM versions the SDK was built with, which its store info records). That rules out the SDK's
//! `RecordingStream`: it stamps wall-clock row ids (the `SetStoreInfo` messages' too), gives the
//! blueprint a random store id, random view ids and a wall-clock `log_time` column, and cuts chunks
//! on a timer. The messages are built here instead and written with the SDK's own encoder:
//! - every row id and chunk id is a TUID from one counter ([`Ids`]), in logging order;
//! - the store ids are `qavoid`/`<recording_id>` and `qavoid`/`<recording_id>-blueprint`, with the
//!   store info the SDK's builder makes for them (there is no time in it);
//! - view and container ids are UUIDs from the recording id and the node's place in the layout;
//! - each entity's rows go into chunks of at most [`MAX_CHUNK_ROWS`], entities in logging order;
//! - the footer, which the encoder fills in `HashMap` order, is put in a canonical order.

use std::collections::HashMap;
use std::path::Path;

use crate::atomic::FileError;
use re_sdk::external::re_log_types::{BlueprintActivationCommand, SetStoreInfo, StoreInfo};
use re_sdk::log::{Chunk, ChunkId, LogMsg, RowId};
use re_sdk::{
    AsComponents, EntityPath, RecordingStreamBuilder, SerializedComponentBatch, TimeCell, TimePoint,
};
use re_sdk_types::archetypes::{Arrows2D, Ellipses2D, LineStrips2D, Points2D, Scalars, TextLog};
use re_sdk_types::blueprint::archetypes::{
    ContainerBlueprint, TimePanelBlueprint, ViewBlueprint, ViewContents, ViewportBlueprint,
};
use re_sdk_types::blueprint::components::{
    ContainerKind, IncludedContent, QueryExpression, RootContainer, TimelineName as PanelTimeline, ViewClass,
};
use re_sdk_types::components::{Color, Name};
use re_sdk_types::datatypes::Uuid;

use crate::experiment::log::{EpisodeKind, RunLog, TracedEpisode};
use crate::experiment::spec::Plan;
use crate::experiment::summary::Summary;
use crate::sim::env::action_name;
use crate::sim::geometry::{Shape, V2};

/// Why a recording could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The Rerun SDK refused (building a chunk, encoding, decoding): what was being done, with
    /// the SDK's error as the source.
    #[error("{what}")]
    Sdk {
        /// What was being done.
        what: String,
        /// The SDK's error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// An encoded stream that is not laid out as expected.
    #[error("{0}")]
    Format(String),
    /// Writing or opening the file failed.
    #[error(transparent)]
    File(#[from] FileError),
}

type Result<T> = std::result::Result<T, RecordingError>;

/// Names what an SDK call was doing when it failed.
trait Sdk<T> {
    fn sdk(self, what: impl FnOnce() -> String) -> Result<T>;
}

impl<T, E: std::error::Error + Send + Sync + 'static> Sdk<T> for std::result::Result<T, E> {
    fn sdk(self, what: impl FnOnce() -> String) -> Result<T> {
        self.map_err(|e| RecordingError::Sdk { what: what(), source: Box::new(e) })
    }
}

/// The application id both stores carry.
const APP: &str = "qavoid";

/// The most rows one chunk holds (a chunk is one entity's rows on one set of timelines).
const MAX_CHUNK_ROWS: usize = 1024;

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
            let (s, co) = crate::num::sin_cos(a);
            [(c.x + r * co) as f32, (c.y + r * s) as f32]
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

/// Row and chunk ids: TUIDs from a counter instead of the clock. A TUID's upper half reads as
/// nanoseconds since the Unix epoch; here it is the sequence number (the n-th id is "n ns after
/// 1970"), the lower half zero. The ids thus follow logging order, as the SDK's do, and sort before
/// any id made from the clock later (a layout edit in the viewer, say).
#[derive(Default)]
struct Ids(u64);

impl Ids {
    fn next(&mut self) -> u128 {
        self.0 += 1;
        u128::from(self.0) << 64
    }

    fn row(&mut self) -> RowId {
        RowId::from_u128(self.next())
    }

    fn chunk(&mut self) -> ChunkId {
        ChunkId::from_u128(self.next())
    }
}

/// One logged row: its id, its time (empty for static data) and its components.
struct Row {
    id: RowId,
    time: TimePoint,
    components: Vec<SerializedComponentBatch>,
}

/// The rows of one store (the recording or its blueprint), logged the way a `RecordingStream` is
/// (a current time per timeline, `log`, `log_static`) but with ids from [`Ids`] and no clock.
struct Writer {
    ids: Ids,
    time: TimePoint,
    /// Rows per entity, entities in the order they were first logged.
    entities: Vec<(EntityPath, Vec<Row>)>,
    /// Entity → its place in `entities` (for look-up only, never iterated).
    index: HashMap<EntityPath, usize>,
}

impl Writer {
    fn new(ids: Ids) -> Self {
        Writer { ids, time: TimePoint::default(), entities: Vec::new(), index: HashMap::new() }
    }

    fn set_time_sequence(&mut self, timeline: &'static str, sequence: i64) {
        self.time.insert_cell(timeline, TimeCell::from_sequence(sequence));
    }

    /// Seconds on a duration timeline, converted as the SDK's `set_duration_secs` converts them.
    fn set_duration_secs(&mut self, timeline: &'static str, secs: f64) -> Result<()> {
        let duration = std::time::Duration::try_from_secs_f64(secs)
            .sdk(|| format!("{timeline} = {secs} s is not a duration"))?;
        self.time.insert_cell(timeline, TimeCell::from(duration));
        Ok(())
    }

    fn reset_time(&mut self) {
        self.time = TimePoint::default();
    }

    /// Logs `archetype` at the current time.
    fn log(&mut self, entity: impl Into<EntityPath>, archetype: &dyn AsComponents) {
        let time = self.time.clone();
        self.push(entity.into(), time, archetype);
    }

    /// Logs `archetype` as static data (on no timeline, shadowing every time).
    fn log_static(&mut self, entity: impl Into<EntityPath>, archetype: &dyn AsComponents) {
        self.push(entity.into(), TimePoint::default(), archetype);
    }

    fn push(&mut self, entity: EntityPath, time: TimePoint, archetype: &dyn AsComponents) {
        let components = archetype.as_serialized_batches();
        // As in the SDK, a row with no component is not logged.
        if components.is_empty() {
            return;
        }
        let id = self.ids.row();
        let entities = &mut self.entities;
        let i = *self.index.entry(entity.clone()).or_insert_with(|| {
            entities.push((entity, Vec::new()));
            entities.len() - 1
        });
        self.entities[i].1.push(Row { id, time, components });
    }

    /// The chunks: entity by entity in logging order, each entity's rows cut into runs on the same
    /// timelines of at most [`MAX_CHUNK_ROWS`]. Chunk ids follow every row id. Returns the counter,
    /// for the next store to go on from.
    fn into_chunks(mut self) -> Result<(Vec<Chunk>, Ids)> {
        let mut chunks = Vec::new();
        for (entity, rows) in &self.entities {
            let same_timelines = |a: &Row, b: &Row| a.time.timeline_names().eq(b.time.timeline_names());
            for run in rows.chunk_by(same_timelines) {
                for part in run.chunks(MAX_CHUNK_ROWS) {
                    let chunk = part
                        .iter()
                        .fold(Chunk::builder_with_id(self.ids.chunk(), entity.clone()), |b, r| {
                            b.with_serialized_batches(r.id, r.time.clone(), r.components.iter().cloned())
                        })
                        .build()
                        .sdk(|| format!("building a chunk of {entity}"))?;
                    chunks.push(chunk);
                }
            }
        }
        Ok((chunks, self.ids))
    }
}

fn log_world(rec: &mut Writer, plan: &Plan) {
    let env = &plan.env;
    let a = env.world.arena;
    let (w, h) = (a.width as f32, a.height as f32);
    rec.log_static(
        "world/arena",
        &LineStrips2D::new([[[0.0, 0.0], [w, 0.0], [w, h], [0.0, h], [0.0, 0.0]]])
            .with_colors([Color::BLACK]),
    );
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
        rec.log_static("world/obstacles", &LineStrips2D::new(outlines).with_colors([obstacle_colour()]));
    }
    rec.log_static(
        "world/target",
        &Ellipses2D::from_centers_and_half_sizes([pt(env.target)], [[env.goal_radius as f32; 2]])
            .with_colors([goal_colour()])
            .with_labels(["target"]),
    );
    let d = V2::from_angle(env.start.heading) * (3.0 * env.robot.radius);
    rec.log_static(
        "world/start",
        &Arrows2D::from_vectors([pt(d)]).with_origins([pt(env.start.pos)]).with_labels(["start"]),
    );
}

/// One episode, step by step: the state each action was chosen in (step k holds the pose before
/// action k, its sonar, Q and probabilities, and the reward it earned), then the final pose.
fn log_episode(rec: &mut Writer, plan: &Plan, name: &str, ep: &TracedEpisode) -> Result<()> {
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
        rec.set_duration_secs("sim_time", time)?;
        if k > 0 {
            path.push(pt(pose.pos));
        }
        rec.log(
            format!("{base}/robot"),
            &Points2D::new([pt(pose.pos)])
                .with_radii([env.robot.radius as f32])
                .with_colors([robot_colour()]),
        );
        let heading = V2::from_angle(pose.heading) * (2.0 * env.robot.radius);
        rec.log(
            format!("{base}/heading"),
            &Arrows2D::from_vectors([pt(heading)]).with_origins([pt(pose.pos)]).with_colors([robot_colour()]),
        );
        rec.log(format!("{base}/path"), &LineStrips2D::new([path.clone()]).with_colors([robot_colour()]));
        // The movers in view (a crossing encounter's is NaN until it comes into view).
        // (A crossing plan's own layout holds its nominal encounter, so every slot has a radius.)
        let seen: Vec<(V2, f32)> = movers
            .iter()
            .zip(&env.movers)
            .filter(|(m, _)| m.x.is_finite() && m.y.is_finite())
            .map(|(&m, d)| (m, d.radius as f32))
            .collect();
        if !movers.is_empty() {
            rec.log(
                format!("{base}/movers"),
                &Points2D::new(seen.iter().map(|&(m, _)| pt(m)))
                    .with_radii(seen.iter().map(|&(_, r)| r))
                    .with_colors([mover_colour()]),
            );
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
        );
        for (i, action) in names.iter().enumerate() {
            rec.log(format!("{base}/q/{action}"), &Scalars::new([step.q[i]]));
            rec.log(format!("{base}/p/{action}"), &Scalars::new([step.probs[i]]));
        }
        if plan.behaviours.is_some() {
            rec.log(format!("{base}/behaviour"), &TextLog::new(names[step.choice].clone()));
        }
        rec.log(format!("{base}/action"), &TextLog::new(action_names[step.action].clone()));
        let t = &step.terms;
        rec.log(format!("{base}/reward/r_rt"), &Scalars::new([t.rt]));
        rec.log(format!("{base}/reward/r_rd"), &Scalars::new([t.rd]));
        rec.log(format!("{base}/reward/r_rs"), &Scalars::new([t.rs]));
        rec.log(format!("{base}/reward/total"), &Scalars::new([t.total()]));
    }
    rec.reset_time();
    Ok(())
}

/// The learning curve, on the `epoch` timeline; also on `step` (step = epoch there), the timeline
/// the recording opens on, so that its view is not empty when the recording opens (the viewer
/// draws every view on one timeline).
fn log_learning(rec: &mut Writer, summary: &Summary) {
    for (entity, curve) in [
        ("learning/greedy_success", &summary.greedy_success_curve),
        ("learning/greedy_collision", &summary.greedy_collision_curve),
    ] {
        for p in curve {
            rec.set_time_sequence("epoch", i64::from(p.epoch));
            rec.set_time_sequence("step", i64::from(p.epoch));
            rec.log(entity, &Scalars::new([p.mean]));
        }
    }
    rec.reset_time();
}

/// A node of the viewer layout: a container of nodes, or a view (whose origin is always `/`).
enum Layout {
    Container(ContainerKind, Vec<Layout>),
    View { class: &'static str, name: &'static str, contents: Vec<String> },
}

/// The viewer layout stored with the recording: the arena views (seed 0 learned, seed 0 early when
/// it is recorded, every seed's final path) beside the learned episode's Q-values, probabilities
/// and rewards and the learning curve.
fn layout(early: bool) -> Layout {
    let arena = |name, episodes: &str| Layout::View {
        class: "2D",
        name,
        contents: vec!["+ /world/**".to_owned(), format!("+ /episodes/{episodes}/**")],
    };
    let series =
        |name, query: &str| Layout::View { class: "TimeSeries", name, contents: vec![format!("+ {query}")] };
    Layout::Container(
        ContainerKind::Horizontal,
        vec![
            Layout::Container(
                ContainerKind::Tabs,
                [
                    Some(arena("seed 0 after learning", "seed_0/learned")),
                    early.then(|| arena("seed 0 at epoch 1", "seed_0/early")),
                    Some(arena("every seed after learning", "final")),
                ]
                .into_iter()
                .flatten()
                .collect(),
            ),
            Layout::Container(
                ContainerKind::Vertical,
                vec![
                    series("Q-values (seed 0, learned)", "/episodes/seed_0/learned/q/**"),
                    series("probabilities (seed 0, learned)", "/episodes/seed_0/learned/p/**"),
                    series("rewards (seed 0, learned)", "/episodes/seed_0/learned/reward/**"),
                    series("learning curve (x: training epoch)", "/learning/**"),
                ],
            ),
        ],
    )
}

/// View and container ids: version-8 ("custom") UUIDs from a hash of the recording id and the
/// node's place in the layout (depth first), where the SDK would draw random ones.
struct LayoutIds {
    seed: u64,
    next: u64,
}

impl LayoutIds {
    fn next(&mut self) -> Uuid {
        self.next += 1;
        let mut bytes = [0; 16];
        bytes[..8].copy_from_slice(&self.seed.to_be_bytes());
        bytes[8..].copy_from_slice(&self.next.to_be_bytes());
        bytes[6] = (bytes[6] & 0x0f) | 0x80; // version 8
        bytes[8] = (bytes[8] & 0x3f) | 0x80; // the RFC 9562 variant
        Uuid { bytes }
    }
}

/// Logs a layout node the way the SDK's blueprint API does (a container after its children, a
/// view's contents before the view) and returns its blueprint path and id.
fn log_layout(bp: &mut Writer, node: &Layout, ids: &mut LayoutIds) -> (EntityPath, Uuid) {
    let id = ids.next();
    match node {
        Layout::View { class, name, contents } => {
            let path = EntityPath::from(format!("view/{id}"));
            bp.log(
                format!("{path}/ViewContents"),
                &ViewContents::new(contents.iter().map(|q| QueryExpression(q.as_str().into()))),
            );
            bp.log(
                path.clone(),
                &ViewBlueprint::new(ViewClass((*class).into()))
                    .with_display_name(Name((*name).into()))
                    .with_space_origin("/".to_owned()),
            );
            (path, id)
        }
        Layout::Container(kind, children) => {
            let mut contents = Vec::new();
            for child in children {
                let (child_path, _) = log_layout(bp, child, ids);
                contents.push(IncludedContent(child_path.to_string().into()));
            }
            let path = EntityPath::from(format!("container/{id}"));
            bp.log(path.clone(), &ContainerBlueprint::new(*kind).with_contents(contents));
            (path, id)
        }
    }
}

/// The blueprint store's rows: the layout, the viewport on its root, and the time panel opening on
/// the per-step timeline, where the episodes play; all at `blueprint` = 0, as the SDK logs them.
fn log_blueprint(bp: &mut Writer, recording_id: &str, early: bool) {
    bp.set_time_sequence("blueprint", 0);
    let mut ids = LayoutIds { seed: super::fnv1a64(recording_id.as_bytes()), next: 0 };
    let (_, root) = log_layout(bp, &layout(early), &mut ids);
    bp.log("viewport", &ViewportBlueprint::new().with_root_container(RootContainer(root)));
    bp.log("time_panel", &TimePanelBlueprint::new().with_timeline(PanelTimeline("step".into())));
    bp.reset_time();
}

/// The store info the SDK's builder makes for a store id (its source is the Rust SDK with the
/// compiler versions it was built by; no time, nothing random once the id is given).
fn store_info(builder: RecordingStreamBuilder) -> StoreInfo {
    let (_, info, ..) = builder.enabled(true).into_args();
    info
}

/// Writes the recording of a run to `path` (atomically: a temporary sibling, then a rename). The
/// messages are in the order the SDK sends them: both stores' infos, the blueprint and its
/// activation, then the recording's chunks.
pub fn write(path: &Path, plan: &Plan, log: &RunLog, summary: &Summary, recording_id: &str) -> Result<()> {
    let recording = store_info(RecordingStreamBuilder::new(APP).recording_id(recording_id));
    let blueprint = store_info(
        RecordingStreamBuilder::new(APP).recording_id(format!("{recording_id}-blueprint")).blueprint(),
    );

    let mut ids = Ids::default();
    let mut messages = Vec::new();
    for info in [&recording, &blueprint] {
        messages.push(LogMsg::SetStoreInfo(SetStoreInfo { row_id: ids.row().as_tuid(), info: info.clone() }));
    }

    let episodes = recorded_episodes(plan, log);
    let early = episodes.iter().any(|(name, _)| name == "seed_0/early");
    let mut bp = Writer::new(ids);
    log_blueprint(&mut bp, recording_id, early);
    let (chunks, ids) = bp.into_chunks()?;
    for chunk in chunks {
        messages.push(LogMsg::ArrowMsg(
            blueprint.store_id.clone(),
            chunk.to_arrow_msg().sdk(|| "encoding a chunk".into())?,
        ));
    }
    messages.push(LogMsg::BlueprintActivationCommand(BlueprintActivationCommand {
        blueprint_id: blueprint.store_id.clone(),
        make_active: true,
        make_default: true,
    }));

    let mut rec = Writer::new(ids);
    log_world(&mut rec, plan);
    for (name, ep) in episodes {
        log_episode(&mut rec, plan, &name, ep)?;
    }
    log_learning(&mut rec, summary);
    let (chunks, _) = rec.into_chunks()?;
    for chunk in chunks {
        messages.push(LogMsg::ArrowMsg(
            recording.store_id.clone(),
            chunk.to_arrow_msg().sdk(|| "encoding a chunk".into())?,
        ));
    }

    let bytes = encode(&messages).sdk(|| format!("encoding {}", path.display()))?;
    Ok(crate::atomic::write(path, &bytes)?)
}

/// An `.rrd` stream of `messages`, with the header, framing, compression and footer of the SDK's
/// file sink (its encoder: the `encoder` feature of `re_log_encoding`, which `re_sdk` turns on).
fn encode(messages: &[LogMsg]) -> Result<Vec<u8>> {
    use re_log_encoding::{CrateVersion, Encoder, EncodingOptions};
    let mut encoder =
        Encoder::new_eager(CrateVersion::LOCAL, EncodingOptions::PROTOBUF_COMPRESSED, Vec::new())
            .sdk(|| "starting an .rrd stream".into())?;
    for msg in messages {
        encoder.append(msg).sdk(|| "encoding a message".into())?;
    }
    encoder.finish().sdk(|| "finishing the stream".into())?;
    sort_footer(encoder.into_inner().sdk(|| "finishing the stream".into())?)
}

/// Rewrites the end of an encoded stream so that its footer depends on the content alone. The
/// footer holds one manifest per store, each with the Sorbet schema of its store; the encoder lists
/// the manifests in the order of a `HashMap`, and the schemas' fields in the order of another, both
/// of which change from run to run. Here the fields are sorted as the SDK sorts them to hash the
/// schema, and the manifests by their bytes. The stream ends with a message header (`End`), the
/// footer, and a fixed-size stream footer that points back at the footer and holds its checksum.
fn sort_footer(mut bytes: Vec<u8>) -> Result<Vec<u8>> {
    use re_log_encoding::{
        Decodable as _, Encodable as _, MessageHeader, MessageKind, RrdFooter, StreamFooter,
        ToApplication as _, ToTransport,
    };
    type Footer = <RrdFooter as ToTransport>::Output;

    let tail = bytes
        .len()
        .checked_sub(StreamFooter::ENCODED_SIZE_BYTES)
        .ok_or_else(|| RecordingError::Format("no stream footer".into()))?;
    let stream_footer =
        StreamFooter::from_rrd_bytes(&bytes[tail..]).sdk(|| "reading the stream footer".into())?;
    let [entry] = stream_footer.entries[..] else {
        return Err(RecordingError::Format(format!("{} footers, expected one", stream_footer.entries.len())));
    };
    let span = entry.rrd_footer_byte_span_from_start_excluding_header;
    let start = usize::try_from(span.start).sdk(|| "the footer's offset".into())?;
    let header = start
        .checked_sub(MessageHeader::ENCODED_SIZE_BYTES)
        .ok_or_else(|| RecordingError::Format("footer without a header".into()))?;
    if start.checked_add(usize::try_from(span.len).sdk(|| "the footer's length".into())?) != Some(tail) {
        return Err(RecordingError::Format("the footer does not end where the stream footer starts".into()));
    }

    let mut footer = Footer::from_rrd_bytes(&bytes[start..tail]).sdk(|| "reading the footer".into())?;
    let mut keyed = Vec::new();
    for manifest in &footer.manifests {
        let mut manifest = manifest.to_application(()).sdk(|| "reading a manifest".into())?;
        let mut fields = manifest.sorbet_schema.fields().to_vec();
        fields.sort();
        manifest.sorbet_schema = re_sdk::external::arrow::datatypes::Schema::new_with_metadata(
            fields,
            manifest.sorbet_schema.metadata,
        );
        let manifest = manifest.to_transport(()).sdk(|| "writing a manifest".into())?;
        let mut key = Vec::new();
        manifest.to_rrd_bytes(&mut key).sdk(|| "writing a manifest".into())?;
        keyed.push((key, manifest));
    }
    keyed.sort_by(|a, b| a.0.cmp(&b.0));
    footer.manifests = keyed.into_iter().map(|(_, manifest)| manifest).collect();

    let mut payload = Vec::new();
    footer.to_rrd_bytes(&mut payload).sdk(|| "writing the footer".into())?;
    bytes.truncate(header);
    MessageHeader { kind: MessageKind::End, len: payload.len() as u64 }
        .to_rrd_bytes(&mut bytes)
        .sdk(|| "writing the footer's header".into())?;
    let offset = bytes.len() as u64;
    bytes.extend_from_slice(&payload);
    StreamFooter::from_rrd_footer_bytes(offset, &payload)
        .to_rrd_bytes(&mut bytes)
        .sdk(|| "writing the stream footer".into())?;
    Ok(bytes)
}

/// The recording-store chunks of an `.rrd` file, decoded with the SDK's own decoder. The
/// blueprint (the viewer layout) is left out: it is not the run's data.
fn recording_chunks(path: &Path) -> Result<Vec<re_sdk::log::Chunk>> {
    let file = std::fs::File::open(path).map_err(FileError::io("opening", path))?;
    let mut chunks = Vec::new();
    for msg in re_log_encoding::DecoderApp::decode_lazy(std::io::BufReader::new(file)) {
        let msg = msg.sdk(|| format!("decoding {}", path.display()))?;
        let re_sdk::log::LogMsg::ArrowMsg(store, arrow) = msg else { continue };
        if store.kind() == re_sdk::StoreKind::Recording {
            chunks.push(
                re_sdk::log::Chunk::from_arrow_msg(&arrow).sdk(|| format!("decoding {}", path.display()))?,
            );
        }
    }
    Ok(chunks)
}

/// The rows of a recording as sorted text lines `entity | timepoint | component = value`, so that
/// two recordings can be compared by content: row ids and chunking are left out, which also lets a
/// recording written by the SDK's `RecordingStream` (wall-clock ids, timer-cut chunks) compare.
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
