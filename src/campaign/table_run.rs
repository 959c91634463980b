//! A campaign's run up to its table: the plan checked, the directory claimed, the trials run
//! part by part into `progress/` (see [`super::resume`]), and the parts assembled. What the
//! rest of a report (or a shard's manifest) is computed from.

use super::files::remove_leftovers;
use super::guard;
use super::plan::{self, Overrides, Plan};
use super::progress::{check_stop, progress_bar};
use super::sink::identity_of;
use super::start::{Start, resumable};
use super::write::Timing;
use super::{adaptive, resume, run};
use crate::config::{ConfigError, LoadedConfig};
use crate::engine::Engine;
use crate::table::{Format, Identity, Schema};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How a run gets its engine from the plan's backend: [`Engine::select`], or (for a program
/// other than the shipped one, e.g. a test's variant of a shader) any function like it.
pub type EngineFor<'a> = &'a dyn Fn(crate::config::Backend) -> Result<Engine, crate::gpu::GpuError>;

/// Checks everything that can be checked before any trial runs (see [`plan::plan`]).
pub fn prepare(
    cfg: &LoadedConfig,
    config_path: &Path,
    over: &Overrides,
) -> Result<(Plan, Schema), ConfigError> {
    let plan = plan::plan(cfg, config_path, over)?;
    let schema = run::schema(cfg, &plan);
    Ok((plan, schema))
}

/// A campaign's table, written: what the rest of its report (or a shard's manifest) is
/// computed from. Renamed into place, or `pending`: written in full, to be made durable.
pub(super) struct Ran {
    _lock: crate::output::DirectoryLock,
    pub(super) plan: Plan,
    pub(super) engine: Engine,
    /// With `backend = "auto"`, the rule that chose the engine.
    pub(super) auto_rule: Option<String>,
    pub(super) identity: Identity,
    pub(super) table_path: PathBuf,
    pub(super) pending: Option<resume::Pending>,
    pub(super) timing: Timing,
}

/// Runs the campaign (or its shard) and writes its table to the plan's directory: part by
/// part into `progress/` (see [`resume`]), then assembled and renamed into place. The summary,
/// page, recording, shard manifest and tables left from an earlier run are removed first, so
/// an interrupted run never leaves a report that looks complete. With `over.resume`, a run
/// that was killed goes on where it stopped.
pub(super) fn run_table(
    cfg: &LoadedConfig,
    config_path: &Path,
    over: &Overrides,
    quiet: bool,
    engine_for: EngineFor,
) -> anyhow::Result<Ran> {
    let started = Instant::now();
    let Checked {
        mut plan,
        schema,
        flag,
        engine,
        table_path,
        progress,
        start,
        rerun,
        auto_rule,
        cells,
        done,
    } = checked(cfg, config_path, over, engine_for)?;
    plan.quiet = quiet;
    if let (Some(note), false) = (&rerun, quiet) {
        eprintln!(
            "replacing the report of this campaign in {}, now on {note}",
            plan.out_dir.display()
        );
    }
    let dir = &plan.out_dir;
    let preparer = run::Preparer::new(cfg, &plan).map_err(located(config_path))?;
    let from =
        first_trials(&preparer, &plan, &schema, &cells, done).map_err(located(config_path))?;
    let setup_s = started.elapsed().as_secs_f64();
    let resumed = (over.resume && done > 0).then_some((dir.as_path(), done, cells.len()));
    announce(&engine, auto_rule.as_deref(), quiet, resumed);
    let lock = claim_directory(dir, flag, plan.table, &start, &progress)?;
    let identity = identity_of(cfg, &plan);
    // An adaptive campaign's plan of the trials that ran.
    let adapted = match from {
        Some(from) => {
            let job = Job {
                cfg,
                plan: &plan,
                preparer: &preparer,
                engine: &engine,
                schema: &schema,
                identity: &identity,
            };
            run_trials(&job, &cells[done..], done, from, quiet)?
        }
        None => None,
    };
    let identity = adapted
        .as_ref()
        .map_or(identity, |ran| identity_of(cfg, ran));
    let ran = adapted.as_ref().unwrap_or(&plan);
    let pending = assembled(&start, dir, ran, &schema, &identity, &table_path)?;
    let trials_s = started.elapsed().as_secs_f64() - setup_s;
    Ok(Ran {
        _lock: lock,
        plan: adapted.unwrap_or(plan),
        engine,
        auto_rule,
        identity,
        table_path,
        pending,
        timing: Timing {
            started,
            setup_s,
            trials_s,
        },
    })
}

/// A config error, located in the config file at `config_path`.
fn located(config_path: &Path) -> impl Fn(ConfigError) -> anyhow::Error + '_ {
    move |e| e.in_file(config_path)
}

/// What a run has resolved and checked before it prepares any trial.
struct Checked {
    plan: Plan,
    schema: Schema,
    /// Where the directory came from, for an error that can be acted on.
    flag: &'static str,
    engine: Engine,
    table_path: PathBuf,
    progress: resume::Progress,
    start: Start,
    /// What differs from the report of this campaign that the run replaces, if anything.
    rerun: Option<String>,
    /// With `backend = "auto"`, the rule that chose the engine.
    auto_rule: Option<String>,
    /// The table's parts, and how many of them are complete.
    cells: Vec<(u32, Range<u32>)>,
    done: usize,
}

/// The plan and the directory checked, the engine selected, and (with `--resume`) where the
/// run starts. Nothing is changed here.
fn checked(
    cfg: &LoadedConfig,
    config_path: &Path,
    over: &Overrides,
    engine_for: EngineFor,
) -> anyhow::Result<Checked> {
    let (plan, schema) = prepare(cfg, config_path, over).map_err(located(config_path))?;
    let pilots = super::conditioned::pilot(cfg, &plan).map_err(located(config_path))?;
    super::conditioned::check(cfg, &pilots).map_err(located(config_path))?;
    let dir = &plan.out_dir;
    let flag = if over.out.is_some() {
        "--out"
    } else {
        "from campaign.name; --out sets another"
    };
    crate::output::check_directory(dir, flag)?;
    let auto =
        (plan.backend == crate::config::Backend::Auto).then(|| Engine::auto_for(plan.runs()));
    let backend = auto.as_ref().map_or(plan.backend, |a| a.backend);
    let engine = engine_for(backend).map_err(anyhow::Error::msg)?;
    let table_path = dir.join(plan.table.file());
    let progress = resume::progress_of(cfg, &plan, over, &engine);
    let (start, rerun) = if over.resume {
        (resumable(dir, &progress, &plan, &table_path)?, None)
    } else {
        let adaptive = plan.until.is_some();
        let rerun = guard::may_write(dir, &plan.name, &progress.campaign, adaptive, over.force)?;
        (Start::Fresh, rerun)
    };
    let cells = resume::cells(&plan);
    let done = start.done(cells.len());
    Ok(Checked {
        plan,
        schema,
        flag,
        engine,
        table_path,
        progress,
        start,
        rerun,
        auto_rule: auto.map(|a| a.rule),
        cells,
        done,
    })
}

/// The first trials to run, (point, trial), after the first `done` of `cells`: `None` when
/// every part is complete. They are prepared before any file is touched (and again when their
/// block runs: a chunk's worth, against a block's), so that a config whose draws are
/// inadmissible from the first trial on fails before any work. A later inadmissible trial
/// stops the run at its block, with the key and the trial named.
fn first_trials(
    preparer: &run::Preparer,
    plan: &Plan,
    schema: &Schema,
    cells: &[(u32, Range<u32>)],
    done: usize,
) -> Result<Option<(usize, u32)>, ConfigError> {
    let from = cells.get(done).map(|(p, r)| (*p as usize, r.start));
    if let Some((p, t)) = from {
        let n = run::CHUNK.min(plan.trial_range().end - t);
        preparer.block(schema, p, t..t + n)?;
    }
    Ok(from)
}

/// Says the backend (unless `quiet`), and that the run is resumed: `resumed` is its directory,
/// the parts complete and the parts in all.
fn announce(
    engine: &Engine,
    auto_rule: Option<&str>,
    quiet: bool,
    resumed: Option<(&Path, usize, usize)>,
) {
    if !quiet {
        match auto_rule {
            Some(rule) => eprintln!("backend: {} ({rule})", engine.describe()),
            None => eprintln!("backend: {}", engine.describe()),
        }
    }
    // Said even with --quiet (which only hides the progress bar): a resumed run's log should
    // say that it was one.
    if let Some((dir, done, parts)) = resumed {
        eprintln!(
            "resuming {}: {done} of {parts} parts of the table are complete",
            dir.display()
        );
    }
}

/// Claims `dir` for this run, its lock held until the report is written (one run per
/// directory); checks that no other run changed its progress while this one prepared; removes
/// what an earlier run left; and starts a fresh run's progress.
fn claim_directory(
    dir: &Path,
    flag: &str,
    table: Format,
    start: &Start,
    progress: &resume::Progress,
) -> anyhow::Result<crate::output::DirectoryLock> {
    let lock = crate::output::lock_directory(dir, flag)?;
    if let Start::Parts(s) | Start::Table(Some(s)) = start {
        anyhow::ensure!(
            resume::unchanged(dir, s),
            "{} was changed by another run while this one prepared; run again",
            dir.display()
        );
    }
    remove_leftovers(dir, flag, table)?;
    if matches!(start, Start::Fresh) {
        resume::start(dir, progress)?;
    }
    Ok(lock)
}

/// What the trials of a run are run with, and the identity its parts store.
struct Job<'a> {
    cfg: &'a LoadedConfig,
    plan: &'a Plan,
    preparer: &'a run::Preparer<'a>,
    engine: &'a Engine,
    schema: &'a Schema,
    identity: &'a Identity,
}

/// Runs the trials of the parts `rest` (those after the first `done`), from `from` on, into
/// the parts' files, with a progress bar unless `quiet`. Returns an adaptive campaign's plan of
/// the trials that ran.
fn run_trials(
    job: &Job,
    rest: &[(u32, Range<u32>)],
    done: usize,
    from: (usize, u32),
    quiet: bool,
) -> anyhow::Result<Option<Plan>> {
    let plan = job.plan;
    // Trials left to run.
    let left: u64 = rest.iter().map(|(_, r)| r.len() as u64).sum();
    let bar = progress_bar(left, quiet);
    let watch = plan.watch.as_deref();
    if let Some(w) = watch {
        w.begin_trials(left);
    }
    let inc = |n| {
        bar.inc(n);
        if let Some(w) = watch {
            w.advance(n);
        }
    };
    let sink = resume::PartsSink::new(&plan.out_dir, plan, job.schema, job.identity, done);
    let mut writer = run::Writer::spawn(Box::new(sink));
    // A stopped run keeps the block just run and ends as a killed one would, resumable.
    let mut send = |b| {
        writer.send(b)?;
        check_stop(watch, &plan.out_dir)
    };
    let ran = match plan.until {
        // An adaptive campaign: rounds until the rule holds, then the plan of what ran.
        Some(until) => adaptive::run(
            job.cfg, plan, until, job.engine, job.schema, &mut send, &inc,
        )
        .map(Some),
        None => run::run_points(job.preparer, job.engine, job.schema, from, &mut send, &inc)
            .map(|()| None),
    };
    // The writer is joined either way, so that its files are closed; after an error or a stop
    // its rows short of a whole part are not written as one. A sink's error (a full disk, say)
    // names the file it could not write.
    let finished = if ran.is_ok() {
        writer.finish()
    } else {
        writer.abandon()
    };
    bar.finish_and_clear();
    let ran = ran?;
    finished?;
    Ok(ran)
}

/// The table assembled from its parts in `dir` (of the plan `ran`), pending where it is yet to
/// be made durable (see [`resume::assemble`]); nothing to assemble where the run started at a
/// complete table.
fn assembled(
    start: &Start,
    dir: &Path,
    ran: &Plan,
    schema: &Schema,
    identity: &Identity,
    table_path: &Path,
) -> anyhow::Result<Option<resume::Pending>> {
    let pending = match start {
        Start::Table(_) => None,
        _ => resume::assemble(dir, ran, schema, identity, table_path)?,
    };
    if pending.is_none() {
        crate::output::fault("table");
    }
    Ok(pending)
}
