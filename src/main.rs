//! The `qavoid` command line: parse the arguments, load the study, gather its units (computed,
//! or reused from the cache or from shards), summarise, write, print. Everything else is the
//! library's; `anyhow` is used here only.

mod cli;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{bail, Context, Result};
use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};

use cli::{Cli, Command, RunOpts};
use qavoid::experiment::catalog::Catalog;
use qavoid::experiment::study::Study;
use qavoid::lane::Kernel;
use qavoid::lock::FolderLock;
use qavoid::output::{self, report};
use qavoid::work::store::{self, merge_shards, run_shard, Reuse, Store};
use qavoid::work::{self, slurm, Shard, Work};

/// What to do when another run holds the output (or shard) folder.
const OUT_HINT: &str = "wait for it to finish, or write to another --out";
/// What to do when the cache is being cleared.
const CACHE_HINT: &str = "wait for it to finish, or use another --cache";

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
            let catalog = Catalog::new(&experiments);
            let command = cli::reproduce_command;
            // A group: `--out` is then the parent folder.
            if let Some(ids) = catalog.group(&id)? {
                if opts.shard.is_some() {
                    bail!("--shard takes one experiment id, not the group {id:?}");
                }
                let parent = opts.out.clone().unwrap_or_else(|| PathBuf::from("results"));
                let runs: Vec<(PathBuf, PathBuf, String)> = ids
                    .iter()
                    .map(|one| (catalog.file(one), parent.join(one), command(one, opts.quick, opts.seeds)))
                    .collect();
                return execute_group(&runs, &opts);
            }
            execute(&catalog.path(&id)?, &opts, &command(&id, opts.quick, opts.seeds))
        }
        Command::Run { file, opts } => {
            let command =
                format!("qavoid run {}{}", file.display(), cli::overrides_args(opts.quick, opts.seeds));
            execute(&file, &opts, &command)
        }
        Command::Merge { id, shards, plan, out, threads } => {
            let study = load(&Catalog::new(&plan.experiments).path(&id)?, plan.quick, plan.seeds)?;
            let out = out.unwrap_or_else(|| work::default_out(study.id()));
            qavoid::atomic::check_output_dir(&out)?;
            let lock = FolderLock::exclusive(&out, OUT_HINT)?;
            let build = build_fingerprint()?;
            // The command recorded is the unsharded one these outputs equal.
            let command = cli::reproduce_command(&id, plan.quick, plan.seeds);
            with_threads(threads, || -> Result<()> {
                let units = merge_shards(&study, study.id(), &shards, build)?;
                let gathered = Gathered { study, units, out, _lock: lock, command, lines: Vec::new() };
                finish(gathered)?.iter().for_each(|l| println!("{l}"));
                println!("  merged from {} shard folders", shards.len());
                Ok(())
            })?
        }
        Command::Slurm { id, shards, plan, out, slurm: opts } => {
            let study = load(&Catalog::new(&plan.experiments).path(&id)?, plan.quick, plan.seeds)?;
            let out = out.unwrap_or_else(|| work::default_out(study.id()));
            let cwd = std::env::current_dir().context("reading the current directory")?;
            let bin = match &opts.bin {
                Some(b) => b.clone(),
                None => std::env::current_exe().context("locating the qavoid executable")?,
            };
            let work_dir = opts.work.clone().unwrap_or_else(|| slurm::default_work(&id));
            let paths = slurm::Paths::resolve(&cwd, &bin, &plan.experiments, &out, &work_dir)?;
            let job =
                slurm::Job { id, shards, units: study.units().len(), quick: plan.quick, seeds: plan.seeds };
            let scripts = slurm::write(&job, &opts.resources(), &paths)?;
            scripts.lines(opts.submit).iter().for_each(|l| println!("{l}"));
            if opts.submit {
                let (array, merge) = slurm::submit(&scripts)?;
                println!("submitted array job {array}\nsubmitted merge job {merge}");
            }
            Ok(())
        }
        Command::List { experiments } => {
            let catalog = Catalog::new(&experiments);
            for id in catalog.ids()? {
                println!("{id}\t{}", load(&catalog.file(&id), false, None)?.title());
            }
            Ok(())
        }
        Command::Cache { cache, clear } => {
            if !cache.is_dir() {
                println!("{} holds no cache", cache.display());
                return Ok(());
            }
            let _lock = FolderLock::exclusive(&cache, CACHE_HINT)?;
            let store = Store::open(&cache, build_fingerprint()?)?;
            store.usage()?.lines(&cache).iter().for_each(|l| println!("{l}"));
            if clear {
                println!("cleared {}", store.clear()?);
            }
            Ok(())
        }
        Command::Report { results, doc } => {
            let updated = output::regenerate_doc(&results, &doc)?;
            let what = if updated.is_empty() { "nothing".into() } else { updated.join(", ") };
            println!("updated {what} in {}", doc.display());
            Ok(())
        }
    }
}

/// The study at `path`, with the overrides.
fn load(path: &Path, quick: bool, seeds: Option<u32>) -> Result<Study> {
    if seeds == Some(0) {
        bail!("--seeds must be ≥ 1");
    }
    Ok(Study::load(path, &cli::overrides(quick, seeds))?)
}

/// Runs the study at `path`: every unit (reused from the cache, or computed), or with `--shard`
/// one shard's units into the shard's folder.
fn execute(path: &Path, opts: &RunOpts, command: &str) -> Result<()> {
    if let Some(shard) = &opts.shard {
        let study = load(path, opts.quick, opts.seeds)?;
        let id = study.id().to_owned();
        if let Some(training) = study.training() {
            println!("{id}: {training}");
        }
        let shard = Shard::parse(shard)?;
        let out = opts.out.clone().unwrap_or_else(|| work::default_shard_out(&id, shard));
        let _lock = FolderLock::exclusive(&out, OUT_HINT)?;
        let bar = progress_bar(&id);
        let start = |r: &Reuse| announce(r, "unit", &out, &bar, &mut |l| println!("{l}"));
        let store = Store::open(&out, build_fingerprint()?)?;
        let m = with_threads(opts.threads, || {
            run_shard(&study, &id, shard, &store, opts.fresh, &start, &|| bar.inc(1))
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
    let study = load(path, opts.quick, opts.seeds)?;
    let out = opts.out.clone().unwrap_or_else(|| work::default_out(study.id()));
    // Refuse an unusable output folder before any work.
    qavoid::atomic::check_output_dir(&out)?;
    let cache = Cache::open(opts.cache.clone().unwrap_or_else(|| work::default_cache(&out)))?;
    with_threads(opts.threads, || -> Result<()> {
        let gathered = gather(study, &out, opts, command, &cache.store, &mut |l| println!("{l}"))?;
        finish(gathered)?.iter().for_each(|l| println!("{l}"));
        Ok(())
    })??;
    cache.prune()
}

/// Runs the studies `runs` (file, output folder, command) of a group one after another, as
/// `execute` runs each, but summarising and writing each study while the next one's units are
/// gathered, on the same worker threads: the cores that a study's last units leave idle take
/// the one before's summary. What a study prints comes out as one block, in the group's order,
/// once it is written. Every study is loaded and every output folder checked before any work;
/// a later error stops the group after the studies before it are written.
fn execute_group(runs: &[(PathBuf, PathBuf, String)], opts: &RunOpts) -> Result<()> {
    let mut studies = Vec::with_capacity(runs.len());
    for (path, out, _) in runs {
        studies.push(load(path, opts.quick, opts.seeds)?);
        qavoid::atomic::check_output_dir(out)?;
    }
    let Some((_, first_out, _)) = runs.first() else { return Ok(()) };
    let cache = Cache::open(opts.cache.clone().unwrap_or_else(|| work::default_cache(first_out)))?;
    with_threads(opts.threads, || -> Result<()> {
        let mut previous: Option<Gathered> = None;
        for (study, (_, out, command)) in studies.into_iter().zip(runs) {
            let mut lines = Vec::new();
            let (next, written) = rayon::join(
                || gather(study, out, opts, command, &cache.store, &mut |l| lines.push(l)),
                || previous.take().map(finish).transpose(),
            );
            written?.iter().flatten().for_each(|l| println!("{l}"));
            previous = Some(Gathered { lines, ..next? });
        }
        previous.map(finish).transpose()?.iter().flatten().for_each(|l| println!("{l}"));
        Ok(())
    })??;
    cache.prune()
}

/// The seed cache of a run, shared with other runs until it ends.
struct Cache {
    dir: PathBuf,
    store: Store,
    lock: FolderLock,
}

impl Cache {
    fn open(dir: PathBuf) -> Result<Cache> {
        let lock = FolderLock::shared_after_cleanup(&dir, CACHE_HINT, qavoid::lock::CLEANUP_WAIT)?;
        let store = Store::open(&dir, build_fingerprint()?)?;
        Ok(Cache { dir, store, lock })
    }

    /// Prunes what this build can never read, if no other run is using the cache right now.
    fn prune(self) -> Result<()> {
        drop(self.lock);
        if let Ok(_exclusive) = FolderLock::exclusive(&self.dir, CACHE_HINT) {
            let pruned = self.store.prune()?;
            if pruned.files > 0 {
                println!(
                    "  pruned {pruned} from {} (units of other builds, temporaries)",
                    self.dir.display()
                );
            }
        }
        Ok(())
    }
}

/// A study whose units are gathered, to be summarised and written into `out`, whose lock it
/// holds; `lines` is what it has said so far.
struct Gathered {
    study: Study,
    units: Vec<qavoid::experiment::log::SeedLog>,
    out: PathBuf,
    _lock: FolderLock,
    command: String,
    lines: Vec<String>,
}

/// Takes the study's output folder `out` (refusing an unusable one before any work), and
/// gathers every unit from `store` or computes it; `say` gets each line to print.
fn gather(
    study: Study,
    out: &Path,
    opts: &RunOpts,
    command: &str,
    store: &Store,
    say: &mut dyn FnMut(String),
) -> Result<Gathered> {
    if let Some(training) = study.training() {
        say(format!("{}: {training}", study.id()));
    }
    qavoid::atomic::check_output_dir(out)?;
    let lock = FolderLock::exclusive(out, OUT_HINT)?;
    let all: Vec<usize> = (0..study.units().len()).collect();
    let bar = progress_bar(study.id());
    let say = std::cell::RefCell::new(say);
    let start = |r: &Reuse| announce(r, "seed", &store.dir, &bar, &mut **say.borrow_mut());
    let units = store::gather(&study, &all, store, opts.fresh, &start, &|| bar.inc(1))?;
    bar.finish_and_clear();
    Ok(Gathered {
        study,
        units,
        out: out.to_owned(),
        _lock: lock,
        command: command.to_owned(),
        lines: Vec::new(),
    })
}

/// Summarises the units, writes the outputs, and returns what the study says: its lines so far,
/// then what was written and what the summary says.
fn finish(g: Gathered) -> Result<Vec<String>> {
    let Gathered { study, units, out, command, mut lines, .. } = g;
    let finished = study.finish(units);
    let written = output::write(&out, &study, &finished, &command, output::git_revision())?;
    lines.push(format!("wrote {} files to {}", written.len(), out.display()));
    if !output::RECORDINGS && matches!(study, Study::Experiment(_)) {
        lines.push("  no Rerun recording written: this build has the `rerun` feature off".into());
    }
    lines.extend(report::terminal_lines(&finished.summary()).iter().map(|l| format!("  {l}")));
    Ok(lines)
}

/// The fingerprint of this executable (units of other builds are never reused), read once per
/// process: `reproduce all` asks for it once per experiment.
fn build_fingerprint() -> Result<u64> {
    static BUILD: std::sync::OnceLock<u64> = std::sync::OnceLock::new();
    if let Some(&b) = BUILD.get() {
        return Ok(b);
    }
    let exe = std::env::current_exe().context("locating the qavoid executable")?;
    let build = store::build_fingerprint(&exe)?;
    Ok(*BUILD.get_or_init(|| build))
}

/// Says what a store held (and why a unit file was left aside), and sizes the progress bar.
fn announce(r: &Reuse, what: &str, dir: &Path, bar: &ProgressBar, say: &mut dyn FnMut(String)) {
    r.lines(what, dir).into_iter().for_each(say);
    bar.set_length(r.episodes);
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
