//! The `qavoid` command line: reproduce an experiment by id, run an experiment file, list the
//! experiments, regenerate REPRODUCTION.md's tables. The only place besides `output` that touches
//! the disk, the terminal or the environment.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use qavoid::agent::batch::Kernel;
use qavoid::experiment::run::SeedLog;
use qavoid::experiment::spec::{self, Overrides, Plan};
use qavoid::experiment::summary::summarize;
use qavoid::experiment::units::{Shard, Work};
use qavoid::experiment::{ablation, baselines};
use qavoid::output::store::{self, merge_shards, run_shard, Reuse, Store};
use qavoid::output::{self, atomic, report, slurm};

#[derive(Parser)]
#[command(name = "qavoid", version, about = "Reproduce and extend the NN-Q obstacle-avoidance paper")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the experiment `experiments/<ID>.toml` and write its outputs to results/<ID>.
    Reproduce {
        /// Experiment id, e.g. fig7 (see `qavoid list`), or `ablations` (every ablation) or `all`.
        id: String,
        #[command(flatten)]
        opts: RunOpts,
        /// Folder holding the experiment files.
        #[arg(long, default_value = "experiments")]
        experiments: PathBuf,
    },
    /// Run an experiment file.
    Run {
        file: PathBuf,
        #[command(flatten)]
        opts: RunOpts,
    },
    /// Merge the shard folders of `reproduce <ID> --shard K/N` into the outputs of an unsharded
    /// run (the same bytes). Refuses a missing, duplicated or foreign shard and writes nothing.
    Merge {
        id: String,
        /// The shard folders.
        #[arg(required = true)]
        shards: Vec<PathBuf>,
        #[command(flatten)]
        plan: PlanOpts,
        /// Output folder [default: results/<id>].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads [default: all cores].
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Write (and with --submit, submit) a Slurm job array that runs `reproduce <ID>` as N
    /// shards, one array task each, and a merge job that runs when they all succeed.
    Slurm {
        id: String,
        /// Number of shards (array tasks).
        #[arg(long)]
        shards: u32,
        #[command(flatten)]
        plan: PlanOpts,
        /// Output folder of the merged run [default: results/<id>].
        #[arg(long)]
        out: Option<PathBuf>,
        #[command(flatten)]
        slurm: slurm::SlurmOpts,
    },
    /// List the experiments.
    List {
        #[arg(long, default_value = "experiments")]
        experiments: PathBuf,
    },
    /// Regenerate the claim tables in REPRODUCTION.md from results/<id>/summary.json.
    Report {
        #[arg(long, default_value = "results")]
        results: PathBuf,
        #[arg(long, default_value = "REPRODUCTION.md")]
        doc: PathBuf,
    },
}

/// What decides the plan: the experiment files and the overrides.
#[derive(Args, Clone, Debug, Default)]
struct PlanOpts {
    /// Number of seeds (overrides the file).
    #[arg(long)]
    seeds: Option<u32>,
    /// A reduced run for smoke tests (the file's [quick] section).
    #[arg(long)]
    quick: bool,
    /// Folder holding the experiment files.
    #[arg(long, default_value = "experiments")]
    experiments: PathBuf,
}

#[derive(Args, Clone)]
struct RunOpts {
    /// Number of seeds (overrides the file).
    #[arg(long)]
    seeds: Option<u32>,
    /// Output folder [default: results/<id>; with --shard, results/.shards/<id>/K-of-N].
    #[arg(long)]
    out: Option<PathBuf>,
    /// A reduced run for smoke tests (the file's [quick] section).
    #[arg(long)]
    quick: bool,
    /// Worker threads [default: all cores]. Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Recompute every seed instead of reusing the ones a previous run of the same
    /// configuration finished.
    #[arg(long)]
    fresh: bool,
    /// Folder of finished seeds that later runs reuse [default: .qavoid-cache beside the output
    /// folder].
    #[arg(long)]
    cache: Option<PathBuf>,
    /// Compute only shard K of N (0-based: 0/4 … 3/4) of the seeds, into the output folder, for
    /// `qavoid merge`.
    #[arg(long)]
    shard: Option<String>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // The batch kernels give the same bits at every level; QAVOID_KERNEL forces one (tests, and
    // a check on a new machine that it does).
    if let Ok(name) = std::env::var("QAVOID_KERNEL") {
        if let Err(e) = Kernel::parse(&name).and_then(Kernel::force) {
            eprintln!("error: QAVOID_KERNEL: {e}");
            return ExitCode::FAILURE;
        }
    }
    match dispatch(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One line: the error and its causes, no backtrace.
            let chain: Vec<String> = e.chain().map(|c| c.to_string()).collect();
            eprintln!("error: {}", chain.join(": "));
            ExitCode::FAILURE
        }
    }
}

fn dispatch(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Reproduce { id, opts, experiments } => {
            // Several experiments at once: `--out` is then the parent folder.
            let group: Option<Vec<String>> = match id.as_str() {
                "all" => Some(list_ids(&experiments)?),
                "ablations" => {
                    Some(list_ids(&experiments)?.into_iter().filter(|i| i.starts_with("ablation_")).collect())
                }
                _ => None,
            };
            if let Some(ids) = group {
                if ids.is_empty() {
                    bail!("no experiments in {}", experiments.display());
                }
                if opts.shard.is_some() {
                    bail!("--shard takes one experiment id, not the group {id:?}");
                }
                let parent = opts.out.clone().unwrap_or_else(|| PathBuf::from("results"));
                for one_id in ids {
                    let one = RunOpts { out: Some(parent.join(&one_id)), ..opts.clone() };
                    execute(
                        &experiments.join(format!("{one_id}.toml")),
                        &one,
                        &reproduce_command(&one_id, &opts),
                    )?;
                }
                return Ok(());
            }
            let path = experiment_path(&experiments, &id)?;
            execute(&path, &opts, &reproduce_command(&id, &opts))
        }
        Command::Run { file, opts } => {
            let command = format!("qavoid run {}{}", file.display(), overrides_args(opts.quick, opts.seeds));
            execute(&file, &opts, &command)
        }
        Command::Merge { id, shards, plan, out, threads } => {
            let path = experiment_path(&plan.experiments, &id)?;
            let loaded = Loaded::load(&path, &Overrides { quick: plan.quick, seeds: plan.seeds })?;
            let out = out.unwrap_or_else(|| PathBuf::from("results").join(loaded.id()));
            atomic::check_output_dir(&out)?;
            let build = store::build_fingerprint()?;
            // The command recorded is the unsharded one these outputs equal.
            let command = format!("qavoid reproduce {id}{}", overrides_args(plan.quick, plan.seeds));
            with_threads(threads, || {
                let finished = match &loaded {
                    Loaded::Experiment(p) => {
                        finish_experiment(p, merge_shards(p.as_ref(), &p.id, &shards, build)?, &out, &command)
                    }
                    Loaded::Ablation(p) => {
                        finish_ablation(p, merge_shards(p, &p.id, &shards, build)?, &out, &command)
                    }
                    Loaded::Baselines(p) => {
                        finish_baselines(p, merge_shards(p, &p.id, &shards, build)?, &out, &command)
                    }
                };
                finished.map(|()| println!("  merged from {} shard folders", shards.len()))
            })?
        }
        Command::Slurm { id, shards, plan, out, slurm } => {
            let path = experiment_path(&plan.experiments, &id)?;
            let loaded = Loaded::load(&path, &Overrides { quick: plan.quick, seeds: plan.seeds })?;
            let out = out.unwrap_or_else(|| PathBuf::from("results").join(loaded.id()));
            let job = slurm::Job {
                id: id.clone(),
                shards,
                units: loaded.units(),
                experiments: plan.experiments.clone(),
                quick: plan.quick,
                seeds: plan.seeds,
                out,
            };
            slurm::write_and_submit(&job, &slurm)
        }
        Command::List { experiments } => {
            for id in list_ids(&experiments)? {
                let path = experiments.join(format!("{id}.toml"));
                println!("{id}\t{}", Loaded::load(&path, &Overrides::default())?.title());
            }
            Ok(())
        }
        Command::Report { results, doc } => regenerate_report(&results, &doc),
    }
}

fn experiment_path(experiments: &Path, id: &str) -> Result<PathBuf> {
    let path = experiments.join(format!("{id}.toml"));
    if !path.is_file() {
        let known = list_ids(experiments).unwrap_or_default();
        bail!(
            "no experiment {id:?}: {} does not exist (known: {}, and the groups all, ablations)",
            path.display(),
            if known.is_empty() { "none".into() } else { known.join(", ") }
        );
    }
    Ok(path)
}

/// ` --quick` and ` --seeds N`, as given.
fn overrides_args(quick: bool, seeds: Option<u32>) -> String {
    let mut s = String::new();
    if quick {
        s.push_str(" --quick");
    }
    if let Some(n) = seeds {
        s.push_str(&format!(" --seeds {n}"));
    }
    s
}

/// The command recorded in an experiment's outputs: the `reproduce` call that computes them,
/// with only the options that change the numbers (not where files go, the thread count, the
/// cache or the sharding), so that the outputs are the same bytes however they were made.
fn reproduce_command(id: &str, opts: &RunOpts) -> String {
    format!("qavoid reproduce {id}{}", overrides_args(opts.quick, opts.seeds))
}

/// A validated experiment file of any kind.
enum Loaded {
    /// Boxed: a plan is much larger than the other variants' headers.
    Experiment(Box<Plan>),
    Ablation(ablation::AblationPlan),
    Baselines(baselines::BaselinesPlan),
}

impl Loaded {
    fn load(path: &Path, overrides: &Overrides) -> Result<Loaded> {
        if overrides.seeds == Some(0) {
            bail!("--seeds must be ≥ 1");
        }
        Ok(if ablation::is_ablation(path) {
            Loaded::Ablation(ablation::load(path, overrides)?)
        } else if baselines::is_baselines(path) {
            Loaded::Baselines(baselines::load(path, overrides)?)
        } else {
            Loaded::Experiment(Box::new(spec::load(path, overrides)?))
        })
    }
    fn id(&self) -> &str {
        match self {
            Loaded::Experiment(p) => &p.id,
            Loaded::Ablation(p) => &p.id,
            Loaded::Baselines(p) => &p.id,
        }
    }
    fn title(&self) -> &str {
        match self {
            Loaded::Experiment(p) => &p.title,
            Loaded::Ablation(p) => &p.title,
            Loaded::Baselines(p) => &p.title,
        }
    }
    fn units(&self) -> usize {
        match self {
            Loaded::Experiment(p) => p.units().len(),
            Loaded::Ablation(p) => p.units().len(),
            Loaded::Baselines(p) => p.units().len(),
        }
    }
}

fn execute(path: &Path, opts: &RunOpts, command: &str) -> Result<()> {
    let loaded = Loaded::load(path, &Overrides { quick: opts.quick, seeds: opts.seeds })?;
    let id = loaded.id().to_owned();
    let build = store::build_fingerprint()?;
    if let Some(shard) = &opts.shard {
        let shard = Shard::parse(shard).map_err(anyhow::Error::msg)?;
        let out = opts.out.clone().unwrap_or_else(|| {
            PathBuf::from("results")
                .join(".shards")
                .join(&id)
                .join(format!("{}-of-{}", shard.index, shard.count))
        });
        let bar = progress_bar(&id);
        let start = |r: &Reuse| announce(r, "unit", &out, &bar);
        let progress = || bar.inc(1);
        let store = Store::open(&out, build)?;
        let m = with_threads(opts.threads, || match &loaded {
            Loaded::Experiment(p) => run_shard(p.as_ref(), &id, shard, &store, opts.fresh, &start, &progress),
            Loaded::Ablation(p) => run_shard(p, &id, shard, &store, opts.fresh, &start, &progress),
            Loaded::Baselines(p) => run_shard(p, &id, shard, &store, opts.fresh, &start, &progress),
        })??;
        bar.finish_and_clear();
        println!(
            "wrote shard {}/{} of {id} ({} of its units) to {}",
            m.shard,
            m.shards,
            m.units.len(),
            out.display()
        );
        return Ok(());
    }
    let out = opts.out.clone().unwrap_or_else(|| PathBuf::from("results").join(&id));
    // Refuse an unusable output folder before any work.
    atomic::check_output_dir(&out)?;
    let cache = opts.cache.clone().unwrap_or_else(|| default_cache(&out));
    let store = Store::open(&cache, build)?;
    with_threads(opts.threads, || match &loaded {
        Loaded::Experiment(p) => {
            finish_experiment(p, gather_all(p.as_ref(), &store, opts.fresh)?, &out, command)
        }
        Loaded::Ablation(p) => finish_ablation(p, gather_all(p, &store, opts.fresh)?, &out, command),
        Loaded::Baselines(p) => finish_baselines(p, gather_all(p, &store, opts.fresh)?, &out, command),
    })?
}

/// `.qavoid-cache` in the output folder's parent: shared by the experiments written there.
fn default_cache(out: &Path) -> PathBuf {
    out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new(".")).join(".qavoid-cache")
}

/// Every unit of `work`: reused from the cache, or computed (and cached) with a progress bar.
fn gather_all<W: Work>(work: &W, store: &Store, fresh: bool) -> Result<Vec<W::Unit>> {
    let all: Vec<usize> = (0..work.units().len()).collect();
    let bar = progress_bar("");
    let start = |r: &Reuse| announce(r, "seed", &store.dir, &bar);
    let units = store::gather(work, &all, store, fresh, &start, &|| bar.inc(1))?;
    bar.finish_and_clear();
    Ok(units)
}

/// Says what a store held (and why a unit file was left aside), and sizes the progress bar.
/// `what` is the unit's name, singular ("seed").
fn announce(r: &Reuse, what: &str, dir: &Path, bar: &ProgressBar) {
    let plural =
        |n: usize| if n == 1 { format!("{n} cached {what} was") } else { format!("{n} cached {what}s were") };
    if r.reused > 0 {
        println!("reused {} of {} finished {what}s from {}", r.reused, r.wanted, dir.display());
    }
    if r.other_build > 0 {
        println!("  {} computed by another build of qavoid: computing again", plural(r.other_build));
    }
    if r.damaged > 0 {
        println!("  {} damaged: computing again", plural(r.damaged));
    }
    bar.set_length(r.episodes);
}

fn finish_experiment(plan: &Plan, seeds: Vec<SeedLog>, out: &Path, command: &str) -> Result<()> {
    let log = plan.log(seeds);
    let summary = summarize(plan, &log);
    let written = output::write_run(out, plan, &log, &summary, command, git_revision())?;
    println!("wrote {} files to {}", written.len(), out.display());
    if !output::RECORDINGS {
        println!("  no Rerun recording written: this build has the `rerun` feature off");
    }
    if !summary.diverged.is_empty() {
        println!(
            "  {} seed(s) diverged and are left out of the statistics: {:?}",
            summary.diverged.len(),
            summary.diverged
        );
    }
    for c in &summary.claims {
        println!("  {}", report::claim_line(c));
    }
    for v in &summary.variants {
        println!("  {}", report::variant_line(&summary.claims, v));
    }
    Ok(())
}

fn finish_ablation(
    plan: &ablation::AblationPlan,
    units: Vec<SeedLog>,
    out: &Path,
    command: &str,
) -> Result<()> {
    let logs = plan.logs(units);
    let summary = ablation::summarize(plan, &logs);
    let written = output::write_ablation(out, plan, &logs, &summary, command, git_revision())?;
    println!("wrote {} files to {}", written.len(), out.display());
    for c in &summary.conditions {
        println!("  {}: IQM {}", c.name, report::num(c.iqm.point));
    }
    println!("  {}", summary.answer);
    Ok(())
}

fn finish_baselines(
    plan: &baselines::BaselinesPlan,
    learned: Vec<baselines::LearnedSeed>,
    out: &Path,
    command: &str,
) -> Result<()> {
    let outcomes = plan.assemble(&learned);
    let summary = baselines::summarize(plan, &outcomes);
    let written = output::write_baselines(out, plan, &outcomes, &summary, command, git_revision())?;
    println!("wrote {} files to {}", written.len(), out.display());
    for a in &summary.answers {
        println!("  {a}");
    }
    Ok(())
}

fn list_ids(dir: &Path) -> Result<Vec<String>> {
    let mut ids: Vec<String> = std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .filter_map(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .collect();
    ids.sort();
    Ok(ids)
}

fn progress_bar(prefix: &str) -> ProgressBar {
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:40}] {pos}/{len} episodes, eta {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_prefix(prefix.to_owned());
    bar
}

fn with_threads<T: Send>(threads: Option<usize>, f: impl FnOnce() -> T + Send) -> Result<T> {
    match threads {
        None => Ok(f()),
        Some(0) => bail!("--threads must be ≥ 1"),
        Some(n) => {
            let pool =
                rayon::ThreadPoolBuilder::new().num_threads(n).build().context("building the thread pool")?;
            Ok(pool.install(f))
        }
    }
}

/// `git rev-parse --short HEAD`, with `-dirty` when the tree has changes; `None` outside git.
fn git_revision() -> Option<String> {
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

fn regenerate_report(results: &Path, doc: &Path) -> Result<()> {
    let text = std::fs::read_to_string(doc).with_context(|| format!("reading {}", doc.display()))?;
    let mut jsons = Vec::new();
    for entry in std::fs::read_dir(results).with_context(|| format!("reading {}", results.display()))? {
        let dir = entry?.path();
        let summary_path = dir.join("summary.json");
        let Some(id) = dir.file_name().map(|n| n.to_string_lossy().into_owned()) else {
            continue;
        };
        if summary_path.is_file() {
            jsons.push((id, std::fs::read_to_string(&summary_path)?));
        }
    }
    jsons.sort();
    let (text, updated) = report::regenerate(&text, &jsons)?;
    atomic::write(doc, text.as_bytes())?;
    println!(
        "updated {} in {}",
        if updated.is_empty() { "nothing".into() } else { updated.join(", ") },
        doc.display()
    );
    Ok(())
}
