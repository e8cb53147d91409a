//! Output writers: every file a run produces. Only this module and `main.rs` touch the disk, and
//! every file is written atomically (temporary sibling, then rename).

pub mod atomic;
pub mod figures;
pub mod plot;
#[cfg(feature = "rerun")]
pub mod recording;
pub mod report;
pub mod slurm;
pub mod store;
pub mod tables;

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use serde::Serialize;

use crate::experiment::ablation::{AblationPlan, AblationSummary};
use crate::experiment::baselines::{BaselinesPlan, BaselinesSummary, Outcomes};
use crate::experiment::run::RunLog;
use crate::experiment::spec::Plan;
use crate::experiment::summary::Summary;

/// Provenance of a run, written as `manifest.json`. No wall-clock time: two runs of the same
/// command on the same revision give the same bytes.
#[derive(Clone, Debug, Serialize)]
pub struct Manifest {
    pub crate_name: String,
    pub crate_version: String,
    /// `git describe`-style revision of the working tree, when it is a git checkout.
    pub git_revision: Option<String>,
    pub experiment: String,
    pub master_seed: u64,
    pub seeds: Vec<u32>,
    pub epochs: u32,
    /// FNV-1a 64 of the resolved `config.toml` bytes.
    pub config_hash: String,
    pub command: String,
    /// The files written, in order.
    pub files: Vec<String>,
}

/// Whether this build writes Rerun recordings (the `rerun` cargo feature).
pub const RECORDINGS: bool = cfg!(feature = "rerun");

pub use crate::experiment::units::fnv1a64;

/// The resolved configuration, as `config.toml` holds it.
pub fn config_toml(plan: &Plan) -> Result<String> {
    toml::to_string(&plan.spec).context("serialising the resolved configuration")
}

fn json<T: Serialize>(v: &T) -> Result<Vec<u8>> {
    let mut b = serde_json::to_vec_pretty(v)?;
    b.push(b'\n');
    Ok(b)
}

/// One output folder, assembled whole in a staging sibling: files are written into it
/// atomically and recorded in order, and `finish` writes the manifest that lists them, then puts
/// the folder in place of the previous outputs in one step (`atomic::replace_dir`). A run that
/// stops before then leaves the previous outputs as they were.
struct Folder {
    dir: PathBuf,
    staging: PathBuf,
    written: Vec<String>,
}

impl Folder {
    fn create(dir: &Path) -> Result<Self> {
        atomic::check_output_dir(dir)?;
        let staging = atomic::staging_dir(dir);
        std::fs::create_dir_all(&staging).with_context(|| format!("creating {}", staging.display()))?;
        Ok(Folder { dir: dir.to_owned(), staging, written: Vec::new() })
    }

    fn put(&mut self, name: &str, bytes: &[u8]) -> Result<()> {
        atomic::write(&self.path(name), bytes)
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

/// Writes every output of a run into `dir` (created if missing) and returns the paths written.
pub fn write_run(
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
    figures::learning_curve(plan, log, summary, &png, &svg)?;
    let (png, svg) = (out.path("trajectory.png"), out.path("trajectory.svg"));
    figures::trajectory(plan, log, &png, &svg)?;
    if log.seeds.first().is_some_and(|s| !s.q_maps.is_empty()) {
        let (png, svg) = (out.path("qmap.png"), out.path("qmap.svg"));
        figures::q_maps(plan, log, &png, &svg)?;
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
pub fn write_ablation(
    dir: &Path,
    plan: &AblationPlan,
    logs: &[RunLog],
    summary: &AblationSummary,
    command: &str,
    git_revision: Option<String>,
) -> Result<Vec<PathBuf>> {
    let mut out = Folder::create(dir)?;
    let config = toml::to_string(&plan.resolved()).context("serialising the resolved ablation")?;
    out.put("config.toml", config.as_bytes())?;
    let named: Vec<(&str, &RunLog)> = plan.conditions.iter().map(|(n, _)| n.as_str()).zip(logs).collect();
    out.put("long.csv", &tables::long_csv(&named)?)?;
    if let Some(seeds) = heldout_seeds(&plan.conditions[plan.reference].1) {
        out.put("heldout.csv", &tables::heldout_csv(&seeds, &named, true)?)?;
    }
    out.put("summary.json", &json(summary)?)?;
    out.put("report.md", report::ablation_report(summary, command).as_bytes())?;
    let (png, svg) = (out.path("learning_curve.png"), out.path("learning_curve.svg"));
    figures::ablation_curves(plan, logs, summary, &png, &svg)?;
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
pub fn write_baselines(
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
    let config = toml::to_string(&resolved).context("serialising the resolved baselines")?;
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
