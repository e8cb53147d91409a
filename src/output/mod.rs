//! Output writers: every file a run produces. Only this module and `main.rs` touch the disk, and
//! every file is written atomically (temporary sibling, then rename).

pub mod atomic;
pub mod figures;
pub mod plot;
#[cfg(feature = "rerun")]
pub mod recording;
pub mod report;
pub mod tables;

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use serde::Serialize;

use crate::experiment::ablation::{AblationPlan, AblationSummary};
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

/// FNV-1a 64-bit: a stable, dependency-free fingerprint of the resolved configuration.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes
        .iter()
        .fold(0xcbf2_9ce4_8422_2325_u64, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3))
}

/// The resolved configuration, as `config.toml` holds it.
pub fn config_toml(plan: &Plan) -> Result<String> {
    toml::to_string(&plan.spec).context("serialising the resolved configuration")
}

fn json<T: Serialize>(v: &T) -> Result<Vec<u8>> {
    let mut b = serde_json::to_vec_pretty(v)?;
    b.push(b'\n');
    Ok(b)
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
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut written = Vec::new();
    let mut put = |name: &str, bytes: &[u8]| -> Result<()> {
        let p = dir.join(name);
        atomic::write(&p, bytes)?;
        written.push(p);
        Ok(())
    };
    let config = config_toml(plan)?;
    put("config.toml", config.as_bytes())?;
    put("episodes.csv", &tables::episodes_csv(log)?)?;
    put("eval.csv", &tables::eval_csv(log)?)?;
    put("summary.json", &json(summary)?)?;
    put("report.md", report::report(summary, command).as_bytes())?;
    let (lc_png, lc_svg) = (dir.join("learning_curve.png"), dir.join("learning_curve.svg"));
    figures::learning_curve(plan, log, summary, &lc_png, &lc_svg)?;
    let (tr_png, tr_svg) = (dir.join("trajectory.png"), dir.join("trajectory.svg"));
    figures::trajectory(plan, log, &tr_png, &tr_svg)?;
    written.extend([lc_png, lc_svg, tr_png, tr_svg]);
    let config_hash = format!("{:016x}", fnv1a64(config.as_bytes()));
    #[cfg(feature = "rerun")]
    {
        let p = dir.join(format!("{}.rrd", plan.id));
        recording::write(&p, plan, log, summary, &format!("qavoid-{}-{config_hash}", plan.id))?;
        written.push(p);
    }

    let mut files: Vec<String> =
        written.iter().filter_map(|p| p.file_name()).map(|n| n.to_string_lossy().into_owned()).collect();
    files.push("manifest.json".into());
    let manifest = Manifest {
        crate_name: env!("CARGO_PKG_NAME").into(),
        crate_version: env!("CARGO_PKG_VERSION").into(),
        git_revision,
        experiment: plan.id.clone(),
        master_seed: plan.master_seed,
        seeds: (0..plan.seeds).collect(),
        epochs: plan.epochs,
        config_hash,
        command: command.to_owned(),
        files,
    };
    let p = dir.join("manifest.json");
    atomic::write(&p, &json(&manifest)?)?;
    written.push(p);
    Ok(written)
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
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut written = Vec::new();
    let mut put = |name: &str, bytes: &[u8]| -> Result<()> {
        let p = dir.join(name);
        atomic::write(&p, bytes)?;
        written.push(p);
        Ok(())
    };
    let config = toml::to_string(&plan.resolved()).context("serialising the resolved ablation")?;
    put("config.toml", config.as_bytes())?;
    let named: Vec<(&str, &RunLog)> = plan.conditions.iter().map(|(n, _)| n.as_str()).zip(logs).collect();
    put("long.csv", &tables::long_csv(&named)?)?;
    put("summary.json", &json(summary)?)?;
    put("report.md", report::ablation_report(summary, command).as_bytes())?;
    let (lc_png, lc_svg) = (dir.join("learning_curve.png"), dir.join("learning_curve.svg"));
    figures::ablation_curves(plan, logs, summary, &lc_png, &lc_svg)?;
    let (iv_png, iv_svg) = (dir.join("intervals.png"), dir.join("intervals.svg"));
    figures::ablation_intervals(summary, &iv_png, &iv_svg)?;
    written.extend([lc_png, lc_svg, iv_png, iv_svg]);
    let mut files: Vec<String> =
        written.iter().filter_map(|p| p.file_name()).map(|n| n.to_string_lossy().into_owned()).collect();
    files.push("manifest.json".into());
    let reference = &plan.conditions[plan.reference].1;
    let manifest = Manifest {
        crate_name: env!("CARGO_PKG_NAME").into(),
        crate_version: env!("CARGO_PKG_VERSION").into(),
        git_revision,
        experiment: plan.id.clone(),
        master_seed: reference.master_seed,
        seeds: (0..reference.seeds).collect(),
        epochs: reference.epochs,
        config_hash: format!("{:016x}", fnv1a64(config.as_bytes())),
        command: command.to_owned(),
        files,
    };
    let p = dir.join("manifest.json");
    atomic::write(&p, &json(&manifest)?)?;
    written.push(p);
    Ok(written)
}
