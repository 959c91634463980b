//! Campaigns on a Slurm cluster: `laservs slurm` writes a job array whose task `i` runs shard
//! `i` of `N` (`run --shard i/N --resume`, so a requeued or resubmitted task goes on where it
//! stopped) and a merge job that waits for the array (`--dependency=afterok`), as plain sbatch
//! scripts a user can read and edit; with `--submit` it submits both. `laservs status` says
//! which shards are complete, queued or running, interrupted or missing, from the shards'
//! manifests and progress and from `squeue` (accounting, and so `sacct`, may be off), and
//! `--resubmit` submits only the shards that are neither complete nor in the queue.
//!
//! Layout of the campaign directory `DIR`: `DIR/slurm/run.sbatch`, `DIR/slurm/merge.sbatch`,
//! `DIR/slurm/jobs.json` (what was submitted), `DIR/slurm/logs/`, `DIR/shards/<i>/` (each
//! shard's directory), and the merged report in `DIR` itself.

use crate::campaign::plan::Overrides;
use crate::config::edit::Edit;
use crate::config::{Backend, LoadedConfig};
use crate::output::write_atomic;
use crate::table::Format;
use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Slurm's default `MaxArraySize`: array indices are below it.
const DEFAULT_MAX_ARRAY_SIZE: u32 = 1001;

/// What `laservs slurm` is asked to write and submit.
#[derive(Clone, Debug, Default)]
pub struct Options {
    pub shards: u32,
    pub out: PathBuf,
    pub partition: Option<String>,
    pub time: Option<String>,
    pub gpus_per_task: Option<u32>,
    pub cpus_per_task: Option<u32>,
    pub account: Option<String>,
    /// At most this many array tasks at once (`--array=0-(N-1)%K`).
    pub max_running: Option<u32>,
    /// The campaign's overrides (`--trials`, `--seed`, `--backend`, `--table`), passed to
    /// every shard.
    pub trials: Option<u32>,
    pub seed: Option<u64>,
    pub backend: Option<Backend>,
    pub table: Option<Format>,
    /// `--set` and `--sweep`, passed to every shard in order.
    pub edits: Vec<Edit>,
}

/// `DIR/slurm/jobs.json`: the campaign the scripts run, and every submission.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Jobs {
    pub config: PathBuf,
    pub shards: u32,
    pub submissions: Vec<Submission>,
}

/// One `sbatch` of the array (or some of its tasks) and of the merge.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Submission {
    /// The array job's id, if any task was submitted.
    pub array: Option<String>,
    /// The tasks submitted (`0-7`, or `3,5`).
    pub tasks: String,
    pub merge: String,
}

pub fn slurm_dir(dir: &Path) -> PathBuf {
    dir.join("slurm")
}

pub fn shard_dir(dir: &Path, i: u32) -> PathBuf {
    dir.join("shards").join(i.to_string())
}

/// `s` as one word of a POSIX shell.
fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

fn path_word(p: &Path) -> String {
    quote(&p.display().to_string())
}

/// The largest array Slurm accepts here: `MaxArraySize` from `scontrol`, or Slurm's default
/// where `scontrol` cannot say.
fn max_array_size() -> u32 {
    Command::new("scontrol")
        .args(["show", "config"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .and_then(|o| {
            String::from_utf8_lossy(&o.stdout)
                .lines()
                .find(|l| l.trim_start().starts_with("MaxArraySize"))
                .and_then(|l| l.split('=').nth(1))
                .and_then(|v| v.trim().parse().ok())
        })
        .unwrap_or(DEFAULT_MAX_ARRAY_SIZE)
}

/// The scripts `laservs slurm` writes, as text.
pub struct Scripts {
    pub run: String,
    pub merge: String,
}

/// The job array and the merge job of the campaign in `config`, split into `opts.shards`
/// shards. The config is checked as `run` checks it (nothing is written for a campaign that
/// cannot run); paths in the scripts are absolute.
pub fn scripts(config: &Path, opts: &Options) -> anyhow::Result<Scripts> {
    let n = opts.shards;
    anyhow::ensure!(n >= 1, "--shards: at least 1");
    let max = max_array_size();
    anyhow::ensure!(
        n <= max,
        "--shards {n}: this cluster's MaxArraySize is {max} (array indices 0..{}); use at most {max} shards, or ask the administrators to raise MaxArraySize",
        max - 1
    );
    let cfg = LoadedConfig::read_with(config, &opts.edits)?;
    // Checked as a shard's run checks it (a shard of an adaptive campaign is refused there).
    let over = Overrides {
        shard: Some(crate::campaign::plan::Shard { index: 0, count: n }),
        ..overrides(opts)
    };
    crate::campaign::prepare(&cfg, config, &over).map_err(|e| e.in_file(config))?;
    let exe = std::env::current_exe().context("cannot find the laservs binary")?;
    let config = config
        .canonicalize()
        .with_context(|| format!("cannot read {}", config.display()))?;
    let dir = absolute(&opts.out)?;
    let logs = slurm_dir(&dir).join("logs");
    let name = dir
        .file_name()
        .map_or_else(|| "campaign".into(), |n| n.to_string_lossy().into_owned());
    let mut common = String::new();
    let mut directive = |k: &str, v: &str| common += &format!("#SBATCH --{k}={v}\n");
    if let Some(p) = &opts.partition {
        directive("partition", p);
    }
    if let Some(t) = &opts.time {
        directive("time", t);
    }
    if let Some(a) = &opts.account {
        directive("account", a);
    }
    if let Some(c) = opts.cpus_per_task {
        directive("cpus-per-task", &c.to_string());
    }
    let mut flags = String::new();
    if let Some(t) = opts.trials {
        flags += &format!(" --trials {t}");
    }
    if let Some(s) = opts.seed {
        flags += &format!(" --seed {s}");
    }
    if let Some(b) = opts.backend {
        flags += &format!(" --backend {}", b.name());
    }
    if let Some(t) = opts.table {
        flags += &format!(" --table {}", t.name());
    }
    for edit in &opts.edits {
        flags += &match edit {
            Edit::Set(s) => format!(" --set {}", quote(s)),
            Edit::Sweep(s) => format!(" --sweep {}", quote(s)),
        };
    }
    let array = match opts.max_running {
        Some(k) => format!("0-{}%{k}", n - 1),
        None => format!("0-{}", n - 1),
    };
    let gpus = opts
        .gpus_per_task
        .map_or(String::new(), |g| format!("#SBATCH --gpus-per-task={g}\n"));
    let shards_dir = path_word(&dir.join("shards"));
    let run = format!(
        "#!/bin/bash\n\
         # Shard $SLURM_ARRAY_TASK_ID of {n} of the laservs campaign {config}, into\n\
         # {dir}/shards/<task>/. Written by `laservs slurm`; edit freely. A task that is\n\
         # requeued or resubmitted goes on where it stopped (--resume).\n\
         #SBATCH --job-name=laservs-{name}\n\
         #SBATCH --array={array}\n\
         #SBATCH --output={logs}/run-%A_%a.out\n\
         {common}{gpus}\n\
         set -euo pipefail\n\
         exec {exe} run {cfg} --shard \"$SLURM_ARRAY_TASK_ID/{n}\" \\\n    --out {shards_dir}/\"$SLURM_ARRAY_TASK_ID\" --resume --quiet{flags}\n",
        config = config.display(),
        dir = dir.display(),
        logs = logs.display(),
        exe = path_word(&exe),
        cfg = path_word(&config),
    );
    let merge = format!(
        "#!/bin/bash\n\
         # The merge of the {n} shards of the laservs campaign {config} into {dir}; runs no\n\
         # trial (needs no GPU). Submitted after the array (--dependency=afterok:<array>).\n\
         #SBATCH --job-name=laservs-{name}-merge\n\
         #SBATCH --output={logs}/merge-%j.out\n\
         {common}\n\
         set -euo pipefail\n\
         exec {exe} merge {out} {shards_dir}/{{0..{last}}}\n",
        config = config.display(),
        dir = dir.display(),
        logs = logs.display(),
        exe = path_word(&exe),
        out = path_word(&dir),
        last = n - 1,
    );
    Ok(Scripts { run, merge })
}

fn absolute(p: &Path) -> anyhow::Result<PathBuf> {
    Ok(if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir()?.join(p)
    })
}

/// The overrides a shard runs with (as the run script passes them).
fn overrides(opts: &Options) -> Overrides {
    Overrides {
        trials: opts.trials,
        seed: opts.seed,
        backend: opts.backend,
        table: opts.table,
        ..Overrides::default()
    }
}

/// Writes the scripts, `DIR/slurm/logs/`, and `jobs.json` (when absent).
pub fn write(config: &Path, opts: &Options) -> anyhow::Result<Scripts> {
    let s = scripts(config, opts)?;
    let dir = slurm_dir(&opts.out);
    let config = config.canonicalize()?;
    if dir.join("jobs.json").exists() {
        // One campaign per directory: its shards' directories are numbered for its N.
        let jobs = jobs(&opts.out)?;
        anyhow::ensure!(
            jobs.config == config && jobs.shards == opts.shards,
            "{} (--out) holds the campaign of {} in {} shards; choose another --out for {} in {}",
            opts.out.display(),
            jobs.config.display(),
            jobs.shards,
            config.display(),
            opts.shards
        );
    } else {
        let jobs = Jobs {
            config,
            shards: opts.shards,
            submissions: Vec::new(),
        };
        std::fs::create_dir_all(dir.join("logs"))
            .with_context(|| format!("cannot create {} (--out)", dir.display()))?;
        save_jobs(&opts.out, &jobs)?;
    }
    write_atomic(&dir.join("run.sbatch"), s.run.as_bytes())?;
    write_atomic(&dir.join("merge.sbatch"), s.merge.as_bytes())?;
    Ok(s)
}

pub fn jobs(dir: &Path) -> anyhow::Result<Jobs> {
    let path = slurm_dir(dir).join("jobs.json");
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "{}: no slurm/jobs.json: not a campaign that `laservs slurm` wrote",
            dir.display()
        )
    })?;
    serde_json::from_str(&text).with_context(|| format!("{} is not jobs.json", path.display()))
}

fn save_jobs(dir: &Path, jobs: &Jobs) -> anyhow::Result<()> {
    let path = slurm_dir(dir).join("jobs.json");
    write_atomic(&path, serde_json::to_string_pretty(jobs)?.as_bytes())?;
    Ok(())
}

/// Runs `sbatch --parsable` with `args` and returns the job id.
fn sbatch(args: &[String]) -> anyhow::Result<String> {
    let out = Command::new("sbatch")
        .arg("--parsable")
        .args(args)
        .output()
        .context("cannot run sbatch (is Slurm installed here?)")?;
    if !out.status.success() {
        bail!(
            "sbatch {} failed: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    // `--parsable` prints `id` or `id;cluster`.
    let text = String::from_utf8_lossy(&out.stdout);
    let id = text.trim().split(';').next().unwrap_or("").to_string();
    anyhow::ensure!(!id.is_empty(), "sbatch printed no job id");
    Ok(id)
}

/// Where a shard stands.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ShardState {
    /// Its manifest is written.
    Complete,
    /// In the queue: `PENDING`, `RUNNING`, ... (Slurm's word), with its job id.
    Queued { job: String, state: String },
    /// Killed or cancelled part way: parts done of all.
    Interrupted { parts: usize, of: usize },
    /// Neither written nor queued.
    Missing,
}

impl ShardState {
    pub fn describe(&self) -> String {
        match self {
            ShardState::Complete => "complete".into(),
            ShardState::Queued { job, state } => format!("{} ({job})", state.to_lowercase()),
            ShardState::Interrupted { parts, of } => {
                format!("interrupted: {parts} of {of} parts; not queued")
            }
            ShardState::Missing => "missing: not run, not queued".into(),
        }
    }

    /// Whether `--resubmit` submits it again.
    pub fn needs_submission(&self) -> bool {
        matches!(self, ShardState::Interrupted { .. } | ShardState::Missing)
    }
}

/// The campaign's state: each shard's, and the merge's.
pub struct Status {
    pub shards: Vec<ShardState>,
    /// `merged`, or the merge job's queue state, or `not queued`.
    pub merge: String,
    /// The merge job in the queue, if any.
    pub merge_job: Option<String>,
}

/// A job of the campaign in Slurm's queue.
struct Queued {
    /// The array job's id (the job's own, for the merge).
    array: String,
    /// The array task's index (none for the merge).
    task: Option<u32>,
    /// `PENDING`, `RUNNING`, ...
    state: String,
    /// The job's id as squeue prints it (`12_3`).
    job: String,
}

/// Slurm's queue, for the jobs of `jobs`.
fn queue(jobs: &Jobs) -> anyhow::Result<Vec<Queued>> {
    let ids: Vec<&str> = jobs
        .submissions
        .iter()
        .flat_map(|s| s.array.iter().map(String::as_str).chain([s.merge.as_str()]))
        .collect();
    if ids.is_empty() {
        return Ok(Vec::new());
    }
    // Every job, not `-j`: squeue refuses a job it has forgotten.
    let out = Command::new("squeue")
        .args(["-h", "-r", "-o", "%F|%K|%T|%i"])
        .output()
        .context("cannot run squeue (is Slurm installed here?)")?;
    if !out.status.success() {
        bail!(
            "squeue failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    Ok(String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| {
            let f: Vec<&str> = l.trim().split('|').collect();
            if f.len() != 4 || !ids.contains(&f[0]) {
                return None;
            }
            Some(Queued {
                array: f[0].to_string(),
                task: f[1].parse().ok(),
                state: f[2].to_string(),
                job: f[3].to_string(),
            })
        })
        .collect())
}

/// Where the campaign in `dir` stands.
pub fn status(dir: &Path) -> anyhow::Result<Status> {
    let jobs = jobs(dir)?;
    let queued = queue(&jobs)?;
    let arrays: Vec<&str> = jobs
        .submissions
        .iter()
        .filter_map(|s| s.array.as_deref())
        .collect();
    let shards = (0..jobs.shards)
        .map(|i| {
            let d = shard_dir(dir, i);
            if crate::campaign::shard::manifest(&d).is_ok() {
                return ShardState::Complete;
            }
            if let Some(q) = queued
                .iter()
                .find(|q| arrays.contains(&q.array.as_str()) && q.task == Some(i))
            {
                return ShardState::Queued {
                    job: q.job.clone(),
                    state: q.state.clone(),
                };
            }
            match crate::campaign::resume::parts_done(&d) {
                Some((parts, of)) => ShardState::Interrupted { parts, of },
                None => ShardState::Missing,
            }
        })
        .collect();
    let merges: Vec<&str> = jobs.submissions.iter().map(|s| s.merge.as_str()).collect();
    let merge_job = queued
        .iter()
        .find(|q| merges.contains(&q.array.as_str()))
        .map(|q| (q.array.clone(), q.state.clone()));
    let merged = dir.join(crate::report::SUMMARY).is_file();
    Ok(Status {
        shards,
        merge: match (&merge_job, merged) {
            (Some((job, state)), _) => format!("{} ({job})", state.to_lowercase()),
            (None, true) => "merged".into(),
            (None, false) => "not queued".into(),
        },
        merge_job: merge_job.map(|(j, _)| j),
    })
}

/// Array task ids as sbatch's `--array` takes them: `0-3,5`.
fn task_list(tasks: &[u32]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < tasks.len() {
        let mut j = i;
        while j + 1 < tasks.len() && tasks[j + 1] == tasks[j] + 1 {
            j += 1;
        }
        out.push(if i == j {
            tasks[i].to_string()
        } else {
            format!("{}-{}", tasks[i], tasks[j])
        });
        i = j + 1;
    }
    out.join(",")
}

/// Submits the array (all of it, or the shards `--resubmit` finds neither complete nor
/// queued) and the merge after it, and records both in `jobs.json`.
pub fn submit(opts: &Options, resubmit: bool) -> anyhow::Result<Submission> {
    let dir = &opts.out;
    let sdir = slurm_dir(dir);
    let mut jobs = jobs(dir)?;
    let (tasks, waits): (Vec<u32>, Vec<String>) = if resubmit && !jobs.submissions.is_empty() {
        let st = status(dir)?;
        if st.merge == "merged" && st.shards.iter().all(|s| *s == ShardState::Complete) {
            bail!(
                "{} is complete and merged: nothing to resubmit",
                dir.display()
            );
        }
        // A merge still waiting on a task that will never succeed is replaced.
        if let Some(job) = &st.merge_job {
            let _ = Command::new("scancel").arg(job).status();
        }
        let tasks = (0..jobs.shards)
            .filter(|i| st.shards[*i as usize].needs_submission())
            .collect();
        let waits = st
            .shards
            .iter()
            .filter_map(|s| match s {
                ShardState::Queued { job, .. } => Some(job.clone()),
                _ => None,
            })
            .collect();
        (tasks, waits)
    } else {
        ((0..jobs.shards).collect(), Vec::new())
    };
    let run = sdir.join("run.sbatch").display().to_string();
    let array = if tasks.is_empty() {
        None
    } else {
        let mut args = Vec::new();
        if resubmit {
            let mut list = task_list(&tasks);
            if let Some(k) = opts.max_running {
                list += &format!("%{k}");
            }
            args.push(format!("--array={list}"));
        }
        args.push(run);
        Some(sbatch(&args)?)
    };
    let after: Vec<String> = array.iter().cloned().chain(waits).collect();
    let mut args = Vec::new();
    if !after.is_empty() {
        args.push(format!("--dependency=afterok:{}", after.join(":")));
    }
    args.push(sdir.join("merge.sbatch").display().to_string());
    let merge = sbatch(&args)?;
    let s = Submission {
        array,
        tasks: task_list(&tasks),
        merge,
    };
    jobs.submissions.push(s.clone());
    save_jobs(dir, &jobs)?;
    Ok(s)
}
