//! Slurm job arrays: `qavoid slurm <id> --shards N` writes two batch scripts, an array with one
//! task per shard (`reproduce <id> --shard K/N`) and a merge job (`merge <id>`) that runs when
//! every task has succeeded, and with `--submit` hands them to `sbatch`. The scripts name every
//! path absolutely, so they run the same from any node that sees the same filesystem.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::atomic::{self, FileError};

/// Why writing or submitting a job failed.
#[derive(Debug, thiserror::Error)]
pub enum SlurmError {
    /// An option out of range (named in the message).
    #[error("{0}")]
    Option(String),
    /// A path that cannot be made absolute.
    #[error("resolving {}", path.display())]
    Resolve {
        /// The path as given.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// Writing a script failed.
    #[error(transparent)]
    File(#[from] FileError),
    /// `sbatch` could not be run.
    #[error("running sbatch (is this a Slurm submit host?)")]
    Spawn(#[source] std::io::Error),
    /// `sbatch` ran and refused, or printed no job id.
    #[error("sbatch {}: {message}", script.display())]
    Sbatch {
        /// The script submitted.
        script: PathBuf,
        /// What went wrong.
        message: String,
    },
}

/// The resources of every task and of the merge.
#[derive(Clone, Debug)]
pub struct Resources {
    /// Partition to run in (`None`: the cluster's default).
    pub partition: Option<String>,
    /// Wall-clock limit of each task and of the merge (Slurm's `--time`).
    pub time: String,
    /// CPUs per task; each shard runs that many worker threads.
    pub cpus_per_task: u32,
    /// Memory per task (Slurm's `--mem`).
    pub mem: String,
    /// Most array tasks running at once (`None`: no limit).
    pub max_parallel: Option<u32>,
}

/// What to run.
#[derive(Clone, Debug)]
pub struct Job {
    /// The study's id.
    pub id: String,
    /// Number of shards (array tasks).
    pub shards: u32,
    /// Work units in the plan (only to warn about idle shards).
    pub units: usize,
    /// Whether the tasks run `--quick`.
    pub quick: bool,
    /// The `--seeds` override, if any.
    pub seeds: Option<u32>,
}

/// `p` made absolute against `cwd` (without requiring it to exist).
fn absolute(cwd: &Path, p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_owned()
    } else {
        cwd.join(p)
    }
}

/// Single-quoted for the shell.
fn quote(p: &Path) -> String {
    format!("'{}'", p.display().to_string().replace('\'', r"'\''"))
}

/// The absolute paths the scripts name, so that they run the same from any node that sees the
/// same filesystem.
#[derive(Clone, Debug)]
pub struct Paths {
    /// The qavoid executable the jobs run.
    pub bin: PathBuf,
    /// The folder of experiment files.
    pub experiments: PathBuf,
    /// The merged outputs' folder.
    pub out: PathBuf,
    /// The folder for the scripts, the shard folders and the job logs.
    pub work: PathBuf,
    /// The folder the jobs run in.
    pub cwd: PathBuf,
}

impl Paths {
    /// Resolves every path against `cwd` (the caller's current folder). `bin` is the executable
    /// the jobs run (`--bin`, or the caller's own); it must be a file.
    pub fn resolve(
        cwd: &Path,
        bin: &Path,
        experiments: &Path,
        out: &Path,
        work: &Path,
    ) -> Result<Paths, SlurmError> {
        let bin = absolute(cwd, bin);
        if !bin.is_file() {
            return Err(SlurmError::Option(format!("--bin {} is not a file", bin.display())));
        }
        Ok(Paths {
            bin,
            experiments: absolute(cwd, experiments),
            out: absolute(cwd, out),
            work: absolute(cwd, work),
            cwd: cwd.to_owned(),
        })
    }
}

/// The scripts' folder of study `id` unless `--work` names one: `results/.slurm/<id>`.
pub fn default_work(id: &str) -> PathBuf {
    PathBuf::from("results/.slurm").join(id)
}

fn header(opts: &Resources, p: &Paths, name: &str, log: &str) -> String {
    let mut s = format!(
        "#!/bin/bash\n#SBATCH --job-name={name}\n#SBATCH --cpus-per-task={}\n#SBATCH --mem={}\n#SBATCH --time={}\n",
        opts.cpus_per_task, opts.mem, opts.time
    );
    if let Some(part) = &opts.partition {
        s.push_str(&format!("#SBATCH --partition={part}\n"));
    }
    s.push_str(&format!(
        "#SBATCH --chdir={}\n#SBATCH --output={}\n",
        p.cwd.display(),
        p.work.join("logs").join(log).display()
    ));
    s
}

fn plan_args(job: &Job, p: &Paths) -> String {
    let mut s = format!("--experiments {}", quote(&p.experiments));
    if job.quick {
        s.push_str(" --quick");
    }
    if let Some(n) = job.seeds {
        s.push_str(&format!(" --seeds {n}"));
    }
    s
}

/// The array script: task K computes shard K/N into `<work>/shards/K`.
fn array_script(job: &Job, opts: &Resources, p: &Paths) -> String {
    let mut s = header(opts, p, &format!("qavoid-{}", job.id), "shard-%a.out");
    let limit = opts.max_parallel.map_or(String::new(), |m| format!("%{m}"));
    s.push_str(&format!("#SBATCH --array=0-{}{limit}\n", job.shards - 1));
    s.push_str(&format!(
        "set -euo pipefail\n# Shard K of {n} of `qavoid reproduce {id}`; `qavoid merge` puts them together.\n\
         exec {bin} reproduce {id} {args} --shard \"${{SLURM_ARRAY_TASK_ID}}/{n}\" \\\n    \
         --out {shards}/\"${{SLURM_ARRAY_TASK_ID}}\" --threads \"${{SLURM_CPUS_PER_TASK:-1}}\"\n",
        n = job.shards,
        id = job.id,
        bin = quote(&p.bin),
        args = plan_args(job, p),
        shards = quote(&p.work.join("shards")),
    ));
    s
}

/// The merge script: every shard folder into the outputs of an unsharded run.
fn merge_script(job: &Job, opts: &Resources, p: &Paths) -> String {
    let mut s = header(opts, p, &format!("qavoid-{}-merge", job.id), "merge.out");
    let dirs: Vec<String> =
        (0..job.shards).map(|k| quote(&p.work.join("shards").join(k.to_string()))).collect();
    s.push_str(&format!(
        "set -euo pipefail\nexec {bin} merge {id} {args} --out {out} --threads \"${{SLURM_CPUS_PER_TASK:-1}}\" \\\n    {dirs}\n",
        bin = quote(&p.bin),
        id = job.id,
        args = plan_args(job, p),
        out = quote(&p.out),
        dirs = dirs.join(" "),
    ));
    s
}

/// The two scripts, written.
#[derive(Clone, Debug)]
pub struct Scripts {
    /// `<work>/array.sbatch`: task K computes shard K/N.
    pub array: PathBuf,
    /// `<work>/merge.sbatch`: the shards into the outputs of an unsharded run.
    pub merge: PathBuf,
    /// Shards that will have nothing to do (more shards than units).
    pub idle: usize,
}

impl Scripts {
    /// What was written, as lines for the terminal (with the command that submits them).
    pub fn lines(&self, submitted: bool) -> Vec<String> {
        let mut lines = vec![format!("wrote {} and {}", self.array.display(), self.merge.display())];
        if self.idle > 0 {
            lines.push(format!(
                "  note: {} shards will have nothing to do (more shards than work units)",
                self.idle
            ));
        }
        if !submitted {
            lines.push(format!(
                "  submit with: jid=$(sbatch --parsable {}) && sbatch --dependency=afterok:$jid {}",
                self.array.display(),
                self.merge.display()
            ));
        }
        lines
    }
}

/// Writes `<work>/array.sbatch` and `<work>/merge.sbatch` (atomically).
pub fn write(job: &Job, resources: &Resources, paths: &Paths) -> Result<Scripts, SlurmError> {
    if job.shards == 0 {
        return Err(SlurmError::Option("--shards must be ≥ 1".into()));
    }
    if resources.cpus_per_task == 0 {
        return Err(SlurmError::Option("--cpus-per-task must be ≥ 1".into()));
    }
    let logs = paths.work.join("logs");
    std::fs::create_dir_all(&logs).map_err(FileError::io("creating", &logs))?;
    let array = paths.work.join("array.sbatch");
    let merge = paths.work.join("merge.sbatch");
    atomic::write(&array, array_script(job, resources, paths).as_bytes())?;
    atomic::write(&merge, merge_script(job, resources, paths).as_bytes())?;
    Ok(Scripts { array, merge, idle: (job.shards as usize).saturating_sub(job.units) })
}

/// Submits the array, then the merge with `--dependency=afterok:<array>`; returns both job ids.
pub fn submit(scripts: &Scripts) -> Result<(String, String), SlurmError> {
    let array_id = sbatch(&[], &scripts.array)?;
    let merge_id = sbatch(&[format!("--dependency=afterok:{array_id}")], &scripts.merge)?;
    Ok((array_id, merge_id))
}

/// `sbatch --parsable [args] script`, returning the job id.
fn sbatch(args: &[String], script: &Path) -> Result<String, SlurmError> {
    let out = Command::new("sbatch")
        .arg("--parsable")
        .args(args)
        .arg(script)
        .output()
        .map_err(SlurmError::Spawn)?;
    let fail = |message: String| SlurmError::Sbatch { script: script.to_owned(), message };
    if !out.status.success() {
        return Err(fail(format!("failed: {}", String::from_utf8_lossy(&out.stderr).trim())));
    }
    // `--parsable` prints `id` or `id;cluster`.
    let text = String::from_utf8_lossy(&out.stdout);
    let id = text.trim().split(';').next().unwrap_or("").to_owned();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        return Err(fail(format!("printed no job id: {text:?}")));
    }
    Ok(id)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scripts_name_every_shard_and_depend_on_nothing_relative() {
        let job = Job { id: "fig7".into(), shards: 3, units: 10, quick: true, seeds: Some(10) };
        let opts = Resources {
            partition: Some("short".into()),
            time: "00:30:00".into(),
            cpus_per_task: 2,
            mem: "1G".into(),
            max_parallel: Some(2),
        };
        let p = Paths {
            bin: "/opt/q/qavoid".into(),
            experiments: "/r/experiments".into(),
            out: "/r/results/fig7".into(),
            work: "/r/w it's".into(),
            cwd: "/r".into(),
        };
        let a = array_script(&job, &opts, &p);
        assert!(a.contains("#SBATCH --array=0-2%2\n"), "{a}");
        assert!(a.contains("#SBATCH --partition=short\n"));
        assert!(a.contains("#SBATCH --cpus-per-task=2\n"));
        assert!(a.contains("--shard \"${SLURM_ARRAY_TASK_ID}/3\""));
        assert!(a.contains("--quick --seeds 10"));
        assert!(a.contains(r"'/r/w it'\''s/shards'/"), "{a}");
        let m = merge_script(&job, &opts, &p);
        for k in 0..3 {
            assert!(m.contains(&format!(r"'/r/w it'\''s/shards/{k}'")), "{m}");
        }
        assert!(
            m.contains(
                "merge fig7 --experiments '/r/experiments' --quick --seeds 10 --out '/r/results/fig7'"
            ),
            "{m}"
        );
        assert!(!m.contains("--array"));
    }
}
