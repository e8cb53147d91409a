//! The command line as written: clap's structures, and the options that decide a plan. `main.rs`
//! turns them into library calls.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

use qavoid::experiment::spec::Overrides;
use qavoid::work::slurm::Resources;

#[derive(Parser)]
#[command(name = "qavoid", version, about = "Reproduce and extend the NN-Q obstacle-avoidance paper")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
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
        slurm: SlurmOpts,
    },
    /// List the experiments.
    List {
        #[arg(long, default_value = "experiments")]
        experiments: PathBuf,
    },
    /// Show what the seed cache holds (units of this build, which runs reuse, and files this
    /// build can never read), or clear it. Every run prunes the unreadable ones when it ends.
    Cache {
        /// The cache folder.
        #[arg(long, default_value = "results/.qavoid-cache")]
        cache: PathBuf,
        /// Remove every file of the cache (later runs compute their seeds again).
        #[arg(long)]
        clear: bool,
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
pub struct PlanOpts {
    /// Number of seeds (overrides the file).
    #[arg(long)]
    pub seeds: Option<u32>,
    /// A reduced run for smoke tests (the file's [quick] section).
    #[arg(long)]
    pub quick: bool,
    /// Folder holding the experiment files.
    #[arg(long, default_value = "experiments")]
    pub experiments: PathBuf,
}

#[derive(Args, Clone)]
pub struct RunOpts {
    /// Number of seeds (overrides the file).
    #[arg(long)]
    pub seeds: Option<u32>,
    /// Output folder [default: results/<id>; with --shard, results/.shards/<id>/K-of-N].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// A reduced run for smoke tests (the file's [quick] section).
    #[arg(long)]
    pub quick: bool,
    /// Worker threads [default: all cores]. Results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Recompute every seed instead of reusing the ones a previous run of the same
    /// configuration finished (a seed that this run computed already, for an earlier study of
    /// `reproduce all`, is still reused: the same configuration, seed and build).
    #[arg(long)]
    pub fresh: bool,
    /// Folder of finished seeds that later runs reuse [default: .qavoid-cache beside the output
    /// folder].
    #[arg(long)]
    pub cache: Option<PathBuf>,
    /// Compute only shard K of N (0-based: 0/4 … 3/4) of the seeds, into the output folder, for
    /// `qavoid merge`.
    #[arg(long)]
    pub shard: Option<String>,
}

/// The job's resources and where its files go.
#[derive(Args, Clone, Debug)]
pub struct SlurmOpts {
    /// Partition to run in [default: the cluster's default partition].
    #[arg(long)]
    pub partition: Option<String>,
    /// Wall-clock limit of each task and of the merge (Slurm's --time).
    #[arg(long, default_value = "04:00:00")]
    pub time: String,
    /// CPUs per task; each shard runs that many worker threads.
    #[arg(long, default_value_t = 1)]
    pub cpus_per_task: u32,
    /// Memory per task (Slurm's --mem).
    #[arg(long, default_value = "2G")]
    pub mem: String,
    /// Most array tasks running at once [default: no limit].
    #[arg(long)]
    pub max_parallel: Option<u32>,
    /// The qavoid executable the jobs run [default: this one].
    #[arg(long)]
    pub bin: Option<PathBuf>,
    /// Folder for the scripts, the shard folders and the job logs [default:
    /// results/.slurm/<id>].
    #[arg(long)]
    pub work: Option<PathBuf>,
    /// Submit the array and the merge job with sbatch.
    #[arg(long)]
    pub submit: bool,
}

impl SlurmOpts {
    /// The resources every task asks for.
    pub fn resources(&self) -> Resources {
        Resources {
            partition: self.partition.clone(),
            time: self.time.clone(),
            cpus_per_task: self.cpus_per_task,
            mem: self.mem.clone(),
            max_parallel: self.max_parallel,
        }
    }
}

/// The overrides of a plan, and the command recorded in its outputs: the `reproduce` call that
/// computes them, with only the options that change the numbers (not where files go, the thread
/// count, the cache or the sharding), so that the outputs are the same bytes however they were
/// made.
pub fn overrides(quick: bool, seeds: Option<u32>) -> Overrides {
    Overrides { quick, seeds }
}

/// `qavoid reproduce <id>` with ` --quick` and ` --seeds N`, as given.
pub fn reproduce_command(id: &str, quick: bool, seeds: Option<u32>) -> String {
    format!("qavoid reproduce {id}{}", overrides_args(quick, seeds))
}

/// ` --quick` and ` --seeds N`, as given.
pub fn overrides_args(quick: bool, seeds: Option<u32>) -> String {
    let mut s = String::new();
    if quick {
        s.push_str(" --quick");
    }
    if let Some(n) = seeds {
        s.push_str(&format!(" --seeds {n}"));
    }
    s
}
