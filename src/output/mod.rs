//! Output writers: every file a study produces, from the data and the summary the study
//! computed (this module computes no statistic and runs nothing). Every file is written
//! atomically, and a study's folder is assembled whole beside the old one and then put in its
//! place ([`crate::atomic`]).

pub mod figures;
pub mod plot;
#[cfg(feature = "rerun")]
pub mod recording;
pub mod report;
pub mod tables;

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::atomic::{self, FileError};
use crate::experiment::ablation::AblationPlan;
use crate::experiment::baselines::{BaselinesPlan, BaselinesSummary, Outcomes};
use crate::experiment::log::RunLog;
use crate::experiment::spec::Plan;
use crate::experiment::study::{Finished, Study};
use crate::experiment::summary::Summary;
use crate::work::fnv1a64;

/// Why a study's outputs could not be written. Whatever fails, the previous outputs stay.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A file operation failed.
    #[error(transparent)]
    File(#[from] FileError),
    /// A plot could not be drawn or written.
    #[error(transparent)]
    Plot(#[from] plot::PlotError),
    /// A CSV table could not be written.
    #[error("writing a CSV table")]
    Csv(#[from] csv::Error),
    /// The resolved configuration could not be serialised.
    #[error("serialising the resolved configuration")]
    Config(#[from] toml::ser::Error),
    /// The summary or the manifest could not be serialised.
    #[error("serialising JSON")]
    Json(#[from] serde_json::Error),
    /// The Rerun recording could not be written.
    #[cfg(feature = "rerun")]
    #[error(transparent)]
    Recording(#[from] recording::RecordingError),
    /// A committed `summary.json` that parses as no kind of summary.
    #[error(transparent)]
    Summary(#[from] report::BadSummary),
    /// The results do not belong to the study (another kind).
    #[error("the results of a {0} study passed with another kind of study")]
    Mismatch(&'static str),
}

type Result<T> = std::result::Result<T, OutputError>;

/// Provenance of a run, written as `manifest.json`. No wall-clock time: two runs of the same
/// command on the same revision give the same bytes.
#[derive(Clone, Debug, Serialize)]
pub struct Manifest {
    /// `qavoid`.
    pub crate_name: String,
    /// The crate's version.
    pub crate_version: String,
    /// `git describe`-style revision of the working tree, when it is a git checkout.
    pub git_revision: Option<String>,
    /// The study's id.
    pub experiment: String,
    /// The (reference) plan's master seed.
    pub master_seed: u64,
    /// The seed indices run.
    pub seeds: Vec<u32>,
    /// Training epochs per seed.
    pub epochs: u32,
    /// FNV-1a 64 of the resolved `config.toml` bytes.
    pub config_hash: String,
    /// The command that computes these outputs.
    pub command: String,
    /// The files written, in order.
    pub files: Vec<String>,
}

/// Whether this build writes Rerun recordings (the `rerun` cargo feature).
pub const RECORDINGS: bool = cfg!(feature = "rerun");

/// The resolved configuration, as `config.toml` holds it.
pub fn config_toml(plan: &Plan) -> std::result::Result<String, toml::ser::Error> {
    toml::to_string(&plan.spec)
}

fn json<T: Serialize>(v: &T) -> Result<Vec<u8>> {
    let mut b = serde_json::to_vec_pretty(v)?;
    b.push(b'\n');
    Ok(b)
}

/// `git rev-parse --short=12 HEAD` of the current folder, with `-dirty` when the tree has changes
/// outside `results/`; `None` outside git (or without git).
pub fn git_revision() -> Option<String> {
    let out = std::process::Command::new("git").args(["rev-parse", "--short=12", "HEAD"]).output().ok()?;
    if !out.status.success() {
        return None;
    }
    let rev = String::from_utf8(out.stdout).ok()?.trim().to_owned();
    let dirty = std::process::Command::new("git")
        // Committed results are regenerated after the code is committed: they do not make the
        // code's revision dirty.
        .args(["status", "--porcelain", "--untracked-files=no", "--", ".", ":(exclude)results"])
        .output()
        .ok()
        .is_some_and(|o| !o.stdout.is_empty());
    Some(if dirty { format!("{rev}-dirty") } else { rev })
}

/// Regenerates the tables of `doc` (REPRODUCTION.md) from every `<results>/<id>/summary.json`
/// and writes it (atomically); returns the blocks updated.
pub fn regenerate_doc(results: &Path, doc: &Path) -> Result<Vec<String>> {
    let text = std::fs::read_to_string(doc).map_err(FileError::io("reading", doc))?;
    let mut jsons = Vec::new();
    for entry in std::fs::read_dir(results).map_err(FileError::io("reading", results))? {
        let dir = entry.map_err(FileError::io("reading", results))?.path();
        let summary_path = dir.join("summary.json");
        let Some(id) = dir.file_name().map(|n| n.to_string_lossy().into_owned()) else {
            continue;
        };
        if summary_path.is_file() {
            jsons.push((
                id,
                std::fs::read_to_string(&summary_path).map_err(FileError::io("reading", &summary_path))?,
            ));
        }
    }
    jsons.sort();
    let (text, updated) = report::regenerate(&text, &jsons)?;
    atomic::write(doc, text.as_bytes())?;
    Ok(updated)
}

/// One output folder, assembled whole in a staging sibling: files are written into it
/// atomically and recorded in order, and `finish` writes the manifest that lists them, then puts
/// the folder in place of the previous outputs in one step (`atomic::replace_dir`). A run that
/// stops before then leaves the previous outputs as they were.
struct Folder {
    dir: PathBuf,
    staging: PathBuf,
    written: Vec<String>,
    /// Put in place: nothing is left to clean up.
    placed: bool,
}

impl Drop for Folder {
    /// A write that failed midway (a full disk, a file too large) leaves no staging folder: the
    /// previous outputs stay as they were, and nothing else remains.
    fn drop(&mut self) {
        if !self.placed {
            let _ = std::fs::remove_dir_all(&self.staging);
        }
    }
}

impl Folder {
    fn create(dir: &Path) -> Result<Self> {
        atomic::check_output_dir(dir)?;
        // The writer of `dir` holds its lock (the binary takes it): what other staging folders
        // lie beside it are those of killed runs.
        atomic::remove_leftovers(dir);
        let staging = atomic::staging_dir(dir);
        std::fs::create_dir_all(&staging).map_err(FileError::io("creating", &staging))?;
        Ok(Folder { dir: dir.to_owned(), staging, written: Vec::new(), placed: false })
    }

    fn put(&mut self, name: &str, bytes: &[u8]) -> Result<()> {
        Ok(atomic::write(&self.path(name), bytes)?)
    }

    /// The path for a file that another writer (a plot, a recording) puts there itself.
    fn path(&mut self, name: &str) -> PathBuf {
        self.written.push(name.to_owned());
        self.staging.join(name)
    }

    /// Writes `manifest.json`, puts the folder in place and returns every path written.
    fn finish(mut self, mut manifest: Manifest) -> Result<Vec<PathBuf>> {
        manifest.files =
            self.written.iter().cloned().chain(std::iter::once("manifest.json".to_owned())).collect();
        self.put("manifest.json", &json(&manifest)?)?;
        atomic::replace_dir(&self.staging, &self.dir)?;
        self.placed = true;
        Ok(self.written.iter().map(|n| self.dir.join(n)).collect())
    }
}

impl Manifest {
    fn new(
        experiment: &str,
        reference: &Plan,
        config: &str,
        command: &str,
        git_revision: Option<String>,
    ) -> Self {
        Manifest {
            crate_name: env!("CARGO_PKG_NAME").into(),
            crate_version: env!("CARGO_PKG_VERSION").into(),
            git_revision,
            experiment: experiment.to_owned(),
            master_seed: reference.master_seed,
            seeds: (0..reference.seeds).collect(),
            epochs: reference.epochs,
            config_hash: format!("{:016x}", fnv1a64(config.as_bytes())),
            command: command.to_owned(),
            files: Vec::new(),
        }
    }
}

/// The held-out layout seeds of a plan with generalisation.
fn heldout_seeds(plan: &Plan) -> Option<Vec<u64>> {
    plan.generalisation.as_ref().map(|g| g.heldout.iter().map(|(k, _)| *k).collect())
}

/// Writes every output of a finished study into `dir` (created if missing; a previous run's
/// outputs there are replaced whole) and returns the paths written. `command` is the command
/// recorded as computing them; `git_revision` the code's revision, if known.
pub fn write(
    dir: &Path,
    study: &Study,
    finished: &Finished,
    command: &str,
    git_revision: Option<String>,
) -> Result<Vec<PathBuf>> {
    match (study, finished) {
        (Study::Experiment(plan), Finished::Experiment { log, summary }) => {
            write_run(dir, plan, log, summary, command, git_revision)
        }
        (Study::Ablation(plan), Finished::Ablation { logs, summary }) => {
            write_ablation(dir, plan, logs, summary, command, git_revision)
        }
        (Study::Baselines(plan), Finished::Baselines { outcomes, summary }) => {
            write_baselines(dir, plan, outcomes, summary, command, git_revision)
        }
        (Study::Experiment(_), _) => Err(OutputError::Mismatch("experiment")),
        (Study::Ablation(_), _) => Err(OutputError::Mismatch("ablation")),
        (Study::Baselines(_), _) => Err(OutputError::Mismatch("baselines")),
    }
}

/// Writes every output of a run into `dir`.
fn write_run(
    dir: &Path,
    plan: &Plan,
    log: &RunLog,
    summary: &Summary,
    command: &str,
    git_revision: Option<String>,
) -> Result<Vec<PathBuf>> {
    let mut out = Folder::create(dir)?;
    let config = config_toml(plan)?;
    out.put("config.toml", config.as_bytes())?;
    out.put("episodes.csv", &tables::episodes_csv(log)?)?;
    out.put("eval.csv", &tables::eval_csv(log)?)?;
    if let Some(seeds) = heldout_seeds(plan) {
        out.put("heldout.csv", &tables::heldout_csv(&seeds, &[("", log)], false)?)?;
        if plan.counterfactuals() {
            out.put("counterfactuals.csv", &tables::counterfactuals_csv(&seeds, log)?)?;
        }
    }
    if !plan.variants.is_empty() {
        // The confirmation run's and the controls' data, as an ablation's: condition first.
        let named: Vec<(&str, &RunLog)> =
            plan.variants.iter().map(|v| v.name.as_str()).zip(&log.variants).collect();
        out.put("variants.csv", &tables::long_csv(&named)?)?;
        if let Some(seeds) = heldout_seeds(plan) {
            out.put("variants_heldout.csv", &tables::heldout_csv(&seeds, &named, true)?)?;
        }
    }
    out.put("summary.json", &json(summary)?)?;
    out.put("report.md", report::report(summary, command).as_bytes())?;
    let (png, svg) = (out.path("learning_curve.png"), out.path("learning_curve.svg"));
    figures::learning_curve(plan, summary, &png, &svg)?;
    let (png, svg) = (out.path("trajectory.png"), out.path("trajectory.svg"));
    figures::trajectory(plan, log, &png, &svg)?;
    if log.seeds.first().is_some_and(|s| !s.q_maps.is_empty()) {
        let (png, svg) = (out.path("qmap.png"), out.path("qmap.svg"));
        figures::q_maps(plan, log, summary, &png, &svg)?;
    }
    if plan.generalisation.is_some() {
        let (png, svg) = (out.path("heldout.png"), out.path("heldout.svg"));
        figures::heldout_paths(plan, log, &png, &svg)?;
    }
    let manifest = Manifest::new(&plan.id, plan, &config, command, git_revision);
    #[cfg(feature = "rerun")]
    {
        let p = out.path(&format!("{}.rrd", plan.id));
        recording::write(&p, plan, log, summary, &format!("qavoid-{}-{}", plan.id, manifest.config_hash))?;
    }
    out.finish(manifest)
}

/// Writes every output of an ablation into `dir` and returns the paths written: `config.toml`
/// (every condition's resolved experiment), `long.csv`, `summary.json`, `report.md`, the learning
/// curves, the interval plot and `manifest.json`.
fn write_ablation(
    dir: &Path,
    plan: &AblationPlan,
    logs: &[RunLog],
    summary: &crate::experiment::ablation::AblationSummary,
    command: &str,
    git_revision: Option<String>,
) -> Result<Vec<PathBuf>> {
    let mut out = Folder::create(dir)?;
    let config = toml::to_string(&plan.resolved())?;
    out.put("config.toml", config.as_bytes())?;
    let named: Vec<(&str, &RunLog)> = plan.conditions.iter().map(|(n, _)| n.as_str()).zip(logs).collect();
    out.put("long.csv", &tables::long_csv(&named)?)?;
    if let Some(seeds) = heldout_seeds(&plan.conditions[plan.reference].1) {
        out.put("heldout.csv", &tables::heldout_csv(&seeds, &named, true)?)?;
    }
    out.put("summary.json", &json(summary)?)?;
    out.put("report.md", report::ablation_report(summary, command).as_bytes())?;
    let (png, svg) = (out.path("learning_curve.png"), out.path("learning_curve.svg"));
    figures::ablation_curves(plan, summary, &png, &svg)?;
    let (png, svg) = (out.path("intervals.png"), out.path("intervals.svg"));
    figures::ablation_intervals(summary, &png, &svg)?;
    let reference = &plan.conditions[plan.reference].1;
    out.finish(Manifest::new(&plan.id, reference, &config, command, git_revision))
}

/// The resolved baselines file, as `config.toml` holds it: the file and every scenario's
/// resolved experiment.
#[derive(Serialize)]
struct ResolvedBaselines<'a> {
    baselines: &'a crate::experiment::baselines::BaselinesSpec,
    scenarios: Vec<&'a crate::experiment::spec::ExperimentSpec>,
}

/// Writes every output of `reproduce baselines` into `dir` and returns the paths written:
/// `config.toml`, `episodes.csv`, `summary.json`, `report.md`, the success interval plot, the
/// paths of every controller on each scenario's first evaluation episode, and `manifest.json`.
fn write_baselines(
    dir: &Path,
    plan: &BaselinesPlan,
    outcomes: &[Vec<Outcomes>],
    summary: &BaselinesSummary,
    command: &str,
    git_revision: Option<String>,
) -> Result<Vec<PathBuf>> {
    let mut out = Folder::create(dir)?;
    let resolved = ResolvedBaselines {
        baselines: &plan.spec,
        scenarios: plan.scenarios.iter().map(|(_, p)| &p.spec).collect(),
    };
    let config = toml::to_string(&resolved)?;
    out.put("config.toml", config.as_bytes())?;
    out.put("episodes.csv", &tables::baselines_csv(plan, outcomes)?)?;
    out.put("summary.json", &json(summary)?)?;
    out.put("report.md", report::baselines_report(summary, command).as_bytes())?;
    let (png, svg) = (out.path("success.png"), out.path("success.svg"));
    figures::baselines_intervals(summary, &png, &svg)?;
    for ((id, p), per_controller) in plan.scenarios.iter().zip(outcomes) {
        let (png, svg) = (out.path(&format!("paths_{id}.png")), out.path(&format!("paths_{id}.svg")));
        figures::baselines_paths(plan, p, id, per_controller, &png, &svg)?;
        if summary.draws.iter().any(|d| &d.scenario == id) {
            let (png, svg) = (out.path(&format!("draws_{id}.png")), out.path(&format!("draws_{id}.svg")));
            figures::baselines_draws(summary, id, &png, &svg)?;
        }
    }
    let reference = &plan.scenarios[0].1;
    out.finish(Manifest::new(&plan.id, reference, &config, command, git_revision))
}
