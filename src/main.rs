//! The `qavoid` command line: reproduce an experiment by id, run an experiment file, list the
//! experiments, regenerate REPRODUCTION.md's tables. The only place besides `output` that touches
//! the disk, the terminal or the environment.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use qavoid::experiment::run::run;
use qavoid::experiment::spec::{self, Overrides, Plan};
use qavoid::experiment::summary::{summarize, Summary};
use qavoid::experiment::{ablation, baselines};
use qavoid::output::{self, atomic, report};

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

#[derive(Args, Clone)]
struct RunOpts {
    /// Number of seeds (overrides the file).
    #[arg(long)]
    seeds: Option<u32>,
    /// Output folder [default: results/<id>].
    #[arg(long)]
    out: Option<PathBuf>,
    /// A reduced run for smoke tests (the file's [quick] section).
    #[arg(long)]
    quick: bool,
    /// Worker threads [default: all cores]. Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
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
                let parent = opts.out.clone().unwrap_or_else(|| PathBuf::from("results"));
                for one_id in ids {
                    let one = RunOpts { out: Some(parent.join(&one_id)), ..opts.clone() };
                    let command = invocation(Some((&id, &one_id)));
                    execute(&experiments.join(format!("{one_id}.toml")), &one, &command)?;
                }
                return Ok(());
            }
            let path = experiments.join(format!("{id}.toml"));
            if !path.is_file() {
                let known = list_ids(&experiments).unwrap_or_default();
                bail!(
                    "no experiment {id:?}: {} does not exist (known: {}, and the groups all, ablations)",
                    path.display(),
                    if known.is_empty() { "none".into() } else { known.join(", ") }
                );
            }
            execute(&path, &opts, &invocation(None))
        }
        Command::Run { file, opts } => execute(&file, &opts, &invocation(None)),
        Command::List { experiments } => {
            for id in list_ids(&experiments)? {
                let path = experiments.join(format!("{id}.toml"));
                let title = if ablation::is_ablation(&path) {
                    ablation::load(&path, &Overrides::default())?.title
                } else if baselines::is_baselines(&path) {
                    baselines::load(&path, &Overrides::default())?.title
                } else {
                    spec::load(&path, &Overrides::default())?.title
                };
                println!("{id}\t{title}");
            }
            Ok(())
        }
        Command::Report { results, doc } => regenerate_report(&results, &doc),
    }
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

/// The command line as recorded in outputs: the program name (not the path it was started by)
/// and the arguments, with a group id (`all`, `ablations`) replaced by the experiment it ran, so
/// that an experiment's files are the same however it was started.
fn invocation(group: Option<(&str, &str)>) -> String {
    let args = std::env::args().skip(1).map(|a| match group {
        Some((g, id)) if a == g => id.to_owned(),
        _ => a,
    });
    std::iter::once("qavoid".to_owned()).chain(args).collect::<Vec<_>>().join(" ")
}

fn execute(path: &Path, opts: &RunOpts, command: &str) -> Result<()> {
    if opts.seeds == Some(0) {
        bail!("--seeds must be ≥ 1");
    }
    if ablation::is_ablation(path) {
        return execute_ablation(path, opts, command);
    }
    if baselines::is_baselines(path) {
        return execute_baselines(path, opts, command);
    }
    let overrides = Overrides { quick: opts.quick, seeds: opts.seeds };
    let plan = spec::load(path, &overrides)?;
    let out = opts.out.clone().unwrap_or_else(|| PathBuf::from("results").join(&plan.id));

    let (log, summary) = with_threads(opts.threads, || compute(&plan))?;
    let written = output::write_run(&out, &plan, &log, &summary, command, git_revision())?;
    println!("wrote {} files to {}", written.len(), out.display());
    if !output::RECORDINGS {
        println!("  no Rerun recording written: this build has the `rerun` feature off");
    }
    for c in &summary.claims {
        println!("  {}", report::claim_line(c));
    }
    Ok(())
}

fn execute_baselines(path: &Path, opts: &RunOpts, command: &str) -> Result<()> {
    let overrides = Overrides { quick: opts.quick, seeds: opts.seeds };
    let plan = baselines::load(path, &overrides)?;
    let out = opts.out.clone().unwrap_or_else(|| PathBuf::from("results").join(&plan.id));
    let learned = plan.controllers.iter().filter(|(_, c)| matches!(c, baselines::Contender::Learned)).count();
    let total: u64 =
        plan.scenarios.iter().map(|(_, p)| u64::from(p.seeds) * u64::from(p.epochs)).sum::<u64>()
            * learned as u64;
    let bar = progress_bar(total, &plan.id);
    let (outcomes, summary) = with_threads(opts.threads, || {
        let outcomes = baselines::run_all(&plan, &|| bar.inc(1));
        let summary = baselines::summarize(&plan, &outcomes);
        (outcomes, summary)
    })?;
    bar.finish_and_clear();
    let written = output::write_baselines(&out, &plan, &outcomes, &summary, command, git_revision())?;
    println!("wrote {} files to {}", written.len(), out.display());
    for a in &summary.answers {
        println!("  {a}");
    }
    Ok(())
}

fn execute_ablation(path: &Path, opts: &RunOpts, command: &str) -> Result<()> {
    let overrides = Overrides { quick: opts.quick, seeds: opts.seeds };
    let plan = ablation::load(path, &overrides)?;
    let out = opts.out.clone().unwrap_or_else(|| PathBuf::from("results").join(&plan.id));
    let total: u64 = plan.conditions.iter().map(|(_, p)| u64::from(p.seeds) * u64::from(p.epochs)).sum();
    let bar = progress_bar(total, &plan.id);
    let (logs, summary) = with_threads(opts.threads, || {
        let logs = ablation::run_all(&plan, &|| bar.inc(1));
        let summary = ablation::summarize(&plan, &logs);
        (logs, summary)
    })?;
    bar.finish_and_clear();
    let written = output::write_ablation(&out, &plan, &logs, &summary, command, git_revision())?;
    println!("wrote {} files to {}", written.len(), out.display());
    for c in &summary.conditions {
        println!("  {}: IQM {}", c.name, report::num(c.iqm.point));
    }
    println!("  {}", summary.answer);
    Ok(())
}

fn progress_bar(total: u64, prefix: &str) -> ProgressBar {
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:40}] {pos}/{len} episodes, eta {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_prefix(prefix.to_owned());
    bar
}

fn compute(plan: &Plan) -> (qavoid::experiment::run::RunLog, Summary) {
    let bar = progress_bar(u64::from(plan.seeds) * u64::from(plan.epochs), &plan.id);
    let log = run(plan, &|| bar.inc(1));
    bar.finish_and_clear();
    let summary = summarize(plan, &log);
    (log, summary)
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
    let mut text = std::fs::read_to_string(doc).with_context(|| format!("reading {}", doc.display()))?;
    let mut updated = Vec::new();
    for entry in std::fs::read_dir(results).with_context(|| format!("reading {}", results.display()))? {
        let dir = entry?.path();
        let summary_path = dir.join("summary.json");
        let Some(id) = dir.file_name().map(|n| n.to_string_lossy().into_owned()) else {
            continue;
        };
        if !summary_path.is_file() {
            continue;
        }
        let json = std::fs::read_to_string(&summary_path)?;
        let (_, table) =
            report::block_from_json(&json).with_context(|| format!("parsing {}", summary_path.display()))?;
        if let Some(t) = report::splice(&text, &id, &table) {
            text = t;
            updated.push(id);
        }
    }
    atomic::write(doc, text.as_bytes())?;
    println!(
        "updated {} in {}",
        if updated.is_empty() { "nothing".into() } else { updated.join(", ") },
        doc.display()
    );
    Ok(())
}
