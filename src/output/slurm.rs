//! Slurm job arrays: `qavoid slurm <id> --shards N` writes two batch scripts, an array with one
//! task per shard (`reproduce <id> --shard K/N`) and a merge job (`merge <id>`) that runs when
//! every task has succeeded, and with `--submit` hands them to `sbatch`. The scripts name every
//! path absolutely, so they run the same from any node that sees the same filesystem.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{bail, Context, Result};

use super::atomic;

/// The job's resources and where its files go.
#[derive(clap::Args, Clone, Debug)]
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

/// What to run.
#[derive(Clone, Debug)]
pub struct Job {
    pub id: String,
    pub shards: u32,
    /// Work units in the plan (only to warn about idle shards).
    pub units: usize,
    pub experiments: PathBuf,
    pub quick: bool,
    pub seeds: Option<u32>,
    /// The merged outputs' folder.
    pub out: PathBuf,
}

/// `p` made absolute against the current directory (without requiring it to exist).
fn absolute(p: &Path) -> Result<PathBuf> {
    std::path::absolute(p).with_context(|| format!("resolving {}", p.display()))
}

/// Single-quoted for the shell.
fn quote(p: &Path) -> String {
    format!("'{}'", p.display().to_string().replace('\'', r"'\''"))
}

/// The resolved paths the scripts use.
struct Paths {
    bin: PathBuf,
    experiments: PathBuf,
    out: PathBuf,
    work: PathBuf,
    cwd: PathBuf,
}

fn header(opts: &SlurmOpts, p: &Paths, name: &str, log: &str) -> String {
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
fn array_script(job: &Job, opts: &SlurmOpts, p: &Paths) -> String {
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
fn merge_script(job: &Job, opts: &SlurmOpts, p: &Paths) -> String {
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

/// Writes `<work>/array.sbatch` and `<work>/merge.sbatch`; with `submit`, submits the array and
/// then the merge with `--dependency=afterok:<array>`, and prints both job ids.
pub fn write_and_submit(job: &Job, opts: &SlurmOpts) -> Result<()> {
    if job.shards == 0 {
        bail!("--shards must be ≥ 1");
    }
    if opts.cpus_per_task == 0 {
        bail!("--cpus-per-task must be ≥ 1");
    }
    let bin = match &opts.bin {
        Some(b) => absolute(b)?,
        None => std::env::current_exe().context("locating the qavoid executable")?,
    };
    if !bin.is_file() {
        bail!("--bin {} is not a file", bin.display());
    }
    let work = absolute(&opts.work.clone().unwrap_or_else(|| PathBuf::from("results/.slurm").join(&job.id)))?;
    let p = Paths {
        bin,
        experiments: absolute(&job.experiments)?,
        out: absolute(&job.out)?,
        cwd: std::env::current_dir().context("reading the current directory")?,
        work,
    };
    std::fs::create_dir_all(p.work.join("logs")).with_context(|| format!("creating {}", p.work.display()))?;
    let array = p.work.join("array.sbatch");
    let merge = p.work.join("merge.sbatch");
    atomic::write(&array, array_script(job, opts, &p).as_bytes())?;
    atomic::write(&merge, merge_script(job, opts, &p).as_bytes())?;
    println!("wrote {} and {}", array.display(), merge.display());
    if job.shards as usize > job.units {
        println!(
            "  note: {} shards for {} work units: {} shards will have nothing to do",
            job.shards,
            job.units,
            job.shards as usize - job.units
        );
    }
    if !opts.submit {
        println!(
            "  submit with: jid=$(sbatch --parsable {}) && sbatch --dependency=afterok:$jid {}",
            array.display(),
            merge.display()
        );
        return Ok(());
    }
    let array_id = sbatch(&[], &array)?;
    println!("submitted array job {array_id}");
    let merge_id = sbatch(&[format!("--dependency=afterok:{array_id}")], &merge)?;
    println!("submitted merge job {merge_id}");
    Ok(())
}

/// `sbatch --parsable [args] script`, returning the job id.
fn sbatch(args: &[String], script: &Path) -> Result<String> {
    let out = Command::new("sbatch")
        .arg("--parsable")
        .args(args)
        .arg(script)
        .output()
        .context("running sbatch (is this a Slurm submit host?)")?;
    if !out.status.success() {
        bail!("sbatch {} failed: {}", script.display(), String::from_utf8_lossy(&out.stderr).trim());
    }
    // `--parsable` prints `id` or `id;cluster`.
    let text = String::from_utf8_lossy(&out.stdout);
    let id = text.trim().split(';').next().unwrap_or("").to_owned();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        bail!("sbatch {} printed no job id: {text:?}", script.display());
    }
    Ok(id)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scripts_name_every_shard_and_depend_on_nothing_relative() {
        let job = Job {
            id: "fig7".into(),
            shards: 3,
            units: 10,
            experiments: "experiments".into(),
            quick: true,
            seeds: Some(10),
            out: "results/fig7".into(),
        };
        let opts = SlurmOpts {
            partition: Some("short".into()),
            time: "00:30:00".into(),
            cpus_per_task: 2,
            mem: "1G".into(),
            max_parallel: Some(2),
            bin: None,
            work: None,
            submit: false,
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
