//! Monte Carlo campaigns: many trials per controller and sweep point, each with its own draws,
//! summarised with statistics. Results depend only on the config and the seed.

pub mod adaptive;
pub mod horizon;
pub mod identity;
pub mod margins;
pub mod odds;
pub mod plan;
pub mod record;
pub mod replay;
pub mod resume;
pub mod run;
pub mod shard;
pub mod sobol;
pub mod summary;
pub mod verdict;

use crate::config::{ConfigError, LoadedConfig};
use crate::engine::Engine;
use crate::output::write_atomic;
use crate::table::{self, Format, Identity, Schema};
use plan::{Overrides, Plan};
use sha2::{Digest, Sha256};
use std::io::{BufWriter, IsTerminal};
use std::path::{Path, PathBuf};
use std::time::Instant;
use summary::{PointSummary, RunInfo, Stages, Summary};

/// What a finished campaign wrote and printed.
pub struct Report {
    pub plan: Plan,
    pub summary: Summary,
    pub tables: Vec<String>,
    /// `trials.parquet` or `trials.csv`.
    pub table: PathBuf,
    pub summary_json: PathBuf,
    pub report: crate::report::Built,
}

/// SHA-256 of the config text, hex.
pub fn config_hash(source: &str) -> String {
    hex(&Sha256::digest(source.as_bytes()))
}

/// Bytes as lowercase hex.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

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

/// The table's identity, as stored in its metadata.
pub fn identity_of(cfg: &LoadedConfig, plan: &Plan) -> Identity {
    Identity {
        version: env!("CARGO_PKG_VERSION").into(),
        config_hash: config_hash(&cfg.source),
        seed: plan.seed,
        trials: plan.trials,
        points: plan.points.len() as u32,
    }
}

/// A sink of `format` writing to `file`.
pub fn sink(
    plan: &Plan,
    file: std::fs::File,
    schema: &Schema,
    identity: &Identity,
) -> anyhow::Result<Box<dyn table::Sink>> {
    Ok(match plan.table {
        Format::Parquet => Box::new(table::parquet::ParquetSink::with_row_groups(
            file,
            schema,
            identity,
            plan.row_group_trials,
        )?),
        Format::Csv => Box::new(SyncedCsv(table::csv::CsvSink::new(
            BufWriter::with_capacity(1 << 20, file),
            schema,
        )?)),
    })
}

/// The CSV sink, synced to disk when finished.
struct SyncedCsv(table::csv::CsvSink<BufWriter<std::fs::File>>);

impl table::Sink for SyncedCsv {
    fn write(&mut self, block: &table::Block) -> anyhow::Result<()> {
        self.0.write(block)
    }

    fn finish(self: Box<Self>) -> anyhow::Result<()> {
        let file = self
            .0
            .into_inner()
            .into_inner()
            .map_err(|e| e.into_error())?;
        file.sync_all()?;
        Ok(())
    }
}

/// Removes what an earlier run or merge left in `dir` that would make it look complete: the
/// summary, shard manifest, page, Foxglove layout, recording, and the table of the other
/// format than `table`
/// (a table of `table`'s format is replaced when the new one is renamed into place).
fn remove_earlier_report(dir: &Path, table: Format) -> std::io::Result<()> {
    let files = [
        crate::report::SUMMARY,
        shard::MANIFEST,
        crate::report::PAGE,
        crate::report::foxglove::LAYOUT_FILE,
        crate::report::recording::FILE,
    ];
    let other_tables = Format::ALL
        .into_iter()
        .filter(|f| *f != table)
        .map(Format::file);
    for name in files.into_iter().chain(other_tables) {
        remove_if_present(&dir.join(name))?;
    }
    Ok(())
}

fn remove_if_present(path: &Path) -> std::io::Result<()> {
    match std::fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            Err(crate::output::at_path("remove the stale", path, e))
        }
        _ => Ok(()),
    }
}

/// A campaign's table, written: what the rest of its report (or a shard's manifest) is
/// computed from. Renamed into place, or `pending`: written in full, to be made durable.
struct Ran {
    _lock: crate::output::DirectoryLock,
    plan: Plan,
    engine: Engine,
    identity: Identity,
    table_path: PathBuf,
    pending: Option<resume::Pending>,
    timing: Timing,
}

/// Makes a pending table durable and puts it in place; the table is then complete.
fn table_done(pending: resume::Pending) -> anyhow::Result<()> {
    pending.complete()?;
    crate::output::fault("table");
    Ok(())
}

/// When a run started, and how long its setup and its trials took.
#[derive(Clone, Copy)]
struct Timing {
    started: Instant,
    setup_s: f64,
    trials_s: f64,
}

/// Where a run starts: afresh, after the parts an earlier run wrote, or (its table complete)
/// at the report's stages.
enum Start {
    Fresh,
    Parts(resume::State),
    Table(Option<resume::State>),
}

/// With `--resume`, where the run in `dir` stands: its progress, checked, or a complete report
/// of this campaign (its table is reused), or nothing (a fresh start). Another campaign's
/// progress or report is refused. Nothing is changed here.
fn resumable(
    dir: &Path,
    expected: &resume::Progress,
    plan: &Plan,
    table_path: &Path,
) -> anyhow::Result<Start> {
    if let Some(state) = resume::load(dir, expected, plan)? {
        return Ok(if state.table {
            Start::Table(Some(state))
        } else {
            Start::Parts(state)
        });
    }
    let refuse = |what: &str| {
        anyhow::anyhow!(
            "{} holds the report of another campaign (its {what} differ): nothing was changed; run without --resume to replace it, or choose another --out",
            dir.display()
        )
    };
    let c = &expected.campaign;
    if let Some(shard) = plan.shard
        && dir.join(shard::MANIFEST).is_file()
    {
        let m = shard::manifest(dir)?;
        let mut differ = c.differences(&m.campaign);
        if m.shard != shard {
            differ.push("shard");
        }
        if !differ.is_empty() {
            return Err(refuse(&differ.join(", ")));
        }
        anyhow::ensure!(
            shard::sha256_of(table_path).ok().as_deref() == Some(&m.table_sha256),
            "{}: missing, or its checksum is not the one {} records: nothing was changed; run without --resume to start over",
            table_path.display(),
            shard::MANIFEST
        );
        return Ok(Start::Table(None));
    }
    let summary_path = dir.join(crate::report::SUMMARY);
    if plan.shard.is_none() && summary_path.is_file() {
        let text = std::fs::read_to_string(&summary_path)
            .map_err(|e| crate::output::at_path("read", &summary_path, e))?;
        let s: Summary = serde_json::from_str(&text)
            .map_err(|e| anyhow::anyhow!("{}: {e}", summary_path.display()))?;
        // The summary's campaign; what it does not record (the overrides as given, the table
        // format) is taken as this run's: the resolved trials and seed, and the table file,
        // stand for them.
        let found = shard::Campaign {
            version: s.version,
            config_hash: s.config_hash,
            seed: s.seed,
            overrides: c.overrides.clone(),
            trials: s.trials,
            points: s.points.len() as u32,
            backend: s.backend,
            adapter: s.adapter,
            table: c.table,
        };
        let differ = c.differences(&found);
        if !differ.is_empty() {
            return Err(refuse(&differ.join(", ")));
        }
        if table_path.is_file() {
            return Ok(Start::Table(None));
        }
    }
    Ok(Start::Fresh)
}

/// Runs the campaign (or its shard) and writes its table to the plan's directory: part by
/// part into `progress/` (see [`resume`]), then assembled and renamed into place. The summary,
/// page, recording, shard manifest and tables left from an earlier run are removed first, so
/// an interrupted run never leaves a report that looks complete. With `over.resume`, a run
/// that was killed goes on where it stopped.
fn run_table(
    cfg: &LoadedConfig,
    config_path: &Path,
    over: &Overrides,
    quiet: bool,
    engine_for: EngineFor,
) -> anyhow::Result<Ran> {
    let started = Instant::now();
    let located = |e: ConfigError| anyhow::anyhow!("{}: {e}", config_path.display());
    let (plan, schema) = prepare(cfg, config_path, over).map_err(located)?;
    let dir = &plan.out_dir;
    // Where the directory came from, for an error that can be acted on.
    let flag = if over.out.is_some() {
        "--out"
    } else {
        "from campaign.name; --out sets another"
    };
    crate::output::check_directory(dir, flag)?;
    let engine = engine_for(plan.backend).map_err(anyhow::Error::msg)?;
    let table_path = dir.join(plan.table.file());
    let progress = resume::progress_of(cfg, &plan, over, &engine);
    let start = if over.resume {
        resumable(dir, &progress, &plan, &table_path)?
    } else {
        Start::Fresh
    };
    let cells = resume::cells(&plan);
    let done = match &start {
        Start::Fresh => 0,
        Start::Parts(s) => s.parts,
        Start::Table(_) => cells.len(),
    };
    // The first trials to run are prepared before any file is touched (and again when their
    // block runs: a chunk's worth, against a block's), so that a config whose draws are
    // inadmissible from the first trial on fails before any work. A later inadmissible trial
    // stops the run at its block, with the key and the trial named.
    let preparer = run::Preparer::new(cfg, &plan).map_err(located)?;
    let from = cells.get(done).map(|(p, r)| (*p as usize, r.start));
    if let Some((p, t)) = from {
        let n = run::CHUNK.min(plan.trial_range().end - t);
        preparer.block(&schema, p, t..t + n).map_err(located)?;
    }
    let setup_s = started.elapsed().as_secs_f64();
    if !quiet {
        eprintln!("backend: {}", engine.describe());
    }
    // Said even with --quiet (which only hides the progress bar): a resumed run's log should
    // say that it was one.
    if over.resume && done > 0 {
        eprintln!(
            "resuming {}: {done} of {} parts of the table are complete",
            dir.display(),
            cells.len()
        );
    }
    // Held until the report is written: one run per directory.
    let lock = crate::output::lock_directory(dir, flag)?;
    if let Start::Parts(s) | Start::Table(Some(s)) = &start {
        anyhow::ensure!(
            resume::unchanged(dir, s),
            "{} was changed by another run while this one prepared; run again",
            dir.display()
        );
    }
    crate::output::remove_temporaries(dir, flag)?;
    resume::remove_temporaries(dir)?;
    remove_earlier_report(dir, plan.table)?;
    if matches!(start, Start::Fresh) {
        resume::start(dir, &progress)?;
    }
    let mut identity = identity_of(cfg, &plan);
    // An adaptive campaign's plan of the trials that ran.
    let mut adapted: Option<Plan> = None;
    if let Some(from) = from {
        // Trials left to run.
        let left: u64 = cells[done..].iter().map(|(_, r)| r.len() as u64).sum();
        let bar = progress_bar(left, quiet);
        let sink = resume::PartsSink::new(dir, &plan, &schema, &identity, done);
        let mut writer = run::Writer::spawn(Box::new(sink));
        let ran = match plan.until {
            // An adaptive campaign: rounds until the rule holds, then the plan of what ran.
            Some(until) => adaptive::run(
                cfg,
                &plan,
                until,
                &engine,
                &schema,
                &mut |b| writer.send(b),
                &|n| bar.inc(n),
            )
            .map(Some),
            None => run::run_points(
                &preparer,
                &engine,
                &schema,
                from,
                &mut |b| writer.send(b),
                &|n| bar.inc(n),
            )
            .map(|()| None),
        };
        // The writer is joined either way, so that its files are closed. A sink's error (a
        // full disk, say) names the file it could not write.
        let finished = writer.finish();
        bar.finish_and_clear();
        let ran = ran?;
        finished?;
        if let Some(ran) = ran {
            identity = identity_of(cfg, &ran);
            adapted = Some(ran);
        }
    }
    let pending = match start {
        Start::Table(_) => None,
        _ => {
            let ran = adapted.as_ref().unwrap_or(&plan);
            resume::assemble(dir, ran, &schema, &identity, &table_path)?
        }
    };
    if pending.is_none() {
        crate::output::fault("table");
    }
    let trials_s = started.elapsed().as_secs_f64() - setup_s;
    Ok(Ran {
        _lock: lock,
        plan: adapted.unwrap_or(plan),
        engine,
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

/// Runs the campaign and writes the table (`trials.parquet` or `trials.csv`),
/// `trajectories.mcap`, `plots/`, `index.html` and `summary.json` to the plan's directory.
/// Every file is written to a temporary name and renamed when complete, `summary.json` last, so
/// an interrupted run never leaves a report that looks complete. A shard (`over.shard`) is run
/// by [`shard::run`] instead.
pub fn run(
    cfg: &LoadedConfig,
    config_path: &Path,
    over: &Overrides,
    quiet: bool,
) -> anyhow::Result<Report> {
    run_on(cfg, config_path, over, quiet, &Engine::select)
}

/// How a run gets its engine from the plan's backend: [`Engine::select`], or (for a program
/// other than the shipped one, e.g. a test's variant of a shader) any function like it.
pub type EngineFor<'a> = &'a dyn Fn(crate::config::Backend) -> Result<Engine, crate::gpu::GpuError>;

/// [`run`] on the engine that `engine_for` gives for the plan's backend.
pub fn run_on(
    cfg: &LoadedConfig,
    config_path: &Path,
    over: &Overrides,
    quiet: bool,
    engine_for: EngineFor,
) -> anyhow::Result<Report> {
    anyhow::ensure!(
        over.shard.is_none(),
        "a shard is run by campaign::shard::run"
    );
    let mut ran = run_table(cfg, config_path, over, quiet, engine_for)?;
    let pending = ran.pending.take();
    let engine = &ran.engine;
    let on = RanOn {
        backend: engine.name().into(),
        adapter: engine.adapter(),
    };
    write_report(
        cfg,
        &ran.plan,
        &ran.identity,
        on,
        ran.timing,
        (ran.table_path.clone(), pending),
        |selected, mcap| record::record(cfg, &ran.plan, engine, selected, mcap),
    )
}

/// Where a campaign's trials ran, as its summary states it.
struct RanOn {
    backend: String,
    adapter: Option<summary::Adapter>,
}

/// The report of a campaign whose table is in place (or pending: then made durable while the
/// statistics read it): `summary.json` computed from the table,
/// `trajectories.mcap` (its trials recorded by `record`), `plots/`, `index.html`, and
/// `summary.json` last. `run` and `merge` share it, so a merged report is computed as a run's.
fn write_report(
    cfg: &LoadedConfig,
    plan: &Plan,
    identity: &Identity,
    on: RanOn,
    timing: Timing,
    (table_path, pending): (PathBuf, Option<resume::Pending>),
    record: impl FnOnce(
        &[record::Selected],
        &mut crate::report::recording::McapWriter,
    ) -> anyhow::Result<()>,
) -> anyhow::Result<Report> {
    let Timing {
        started,
        setup_s,
        trials_s,
    } = timing;
    let dir = &plan.out_dir;
    let summary_json = dir.join(crate::report::SUMMARY);
    let precision = summary::Precision::of_backend(&on.backend);
    let (points, selected, margins) = match pending {
        None => summarize_table(dir, plan, precision)?,
        // The table is read at its temporary path (opened before it is renamed) while it is
        // synced and renamed into place: the sync waits on the disk, the statistics on the
        // cores.
        Some(pending) => {
            let source = table::parquet::ParquetSource::open(pending.path())?;
            std::thread::scope(|s| {
                let durable = s.spawn(|| table_done(pending));
                let stats = summarize_source(Box::new(source), dir, plan, precision);
                let durable = durable
                    .join()
                    .unwrap_or_else(|p| std::panic::resume_unwind(p));
                durable.and(stats)
            })?
        }
    };
    crate::output::fault("statistics");
    let statistics_s = started.elapsed().as_secs_f64() - setup_s - trials_s;
    let tables = points.iter().map(summary::point_table).collect();
    let summary = Summary {
        name: plan.name.clone(),
        version: identity.version.clone(),
        config_hash: identity.config_hash.clone(),
        seed: plan.seed,
        trials: plan.statistic_trials(),
        backend: on.backend.clone(),
        adapter: on.adapter,
        controllers: plan.controllers.clone(),
        run: RunInfo {
            elapsed_s: started.elapsed().as_secs_f64(),
            threads: rayon::current_num_threads(),
            stages: Stages {
                setup_s,
                trials_s,
                statistics_s,
            },
        },
        record: plan.record,
        recorded: record::recorded(&selected),
        trajectory_backend: on.backend,
        margins,
        sobol: plan.design.as_ref().map(sobol::Design::summary),
        until: plan.stopped.clone(),
        points,
    };
    let summary_text = serde_json::to_string_pretty(&summary)?;
    let mut mcap = crate::report::recording::McapWriter::create(
        &dir.join(crate::report::recording::FILE),
        &identity_metadata(cfg, plan, &summary),
        &camera_infos(cfg),
    )
    .map_err(anyhow::Error::msg)?;
    record(&selected, &mut mcap)?;
    mcap.finish(&[
        ("config.toml", "application/toml", cfg.source.as_bytes()),
        ("summary.json", "application/json", summary_text.as_bytes()),
    ])
    .map_err(anyhow::Error::msg)?;
    crate::output::fault("recording");
    let report = crate::report::build(dir, &summary)?;
    crate::output::fault("plots");
    write_atomic(&summary_json, summary_text.as_bytes())?;
    // The report is complete: what a resumed run would need is not.
    resume::remove(dir)?;
    Ok(Report {
        plan: plan.clone(),
        summary,
        tables,
        table: table_path,
        summary_json,
        report,
    })
}

/// The rig's cameras as the recording's Foxglove topics describe them.
pub fn camera_infos(cfg: &LoadedConfig) -> Vec<crate::report::foxglove::CameraInfo> {
    cfg.config
        .cameras
        .iter()
        .map(crate::report::foxglove::CameraInfo::of_config)
        .collect()
}

/// Every point's statistics, the trials to record, and the swept keys' margins.
pub type Statistics = (
    Vec<PointSummary>,
    Vec<record::Selected>,
    Option<margins::Margins>,
);

/// Every point's statistics from the table in `dir`, and the trials to record.
pub fn summarize_table(
    dir: &Path,
    plan: &Plan,
    precision: summary::Precision,
) -> anyhow::Result<Statistics> {
    summarize_source(table::open(dir)?, dir, plan, precision)
}

/// [`summarize_table`] of the table `source` of the campaign in `dir`.
fn summarize_source(
    mut source: Box<dyn table::Source>,
    dir: &Path,
    plan: &Plan,
    precision: summary::Precision,
) -> anyhow::Result<Statistics> {
    if source.points() as usize != plan.points.len() {
        return Err(anyhow::anyhow!(
            "{}: the table has {} points, the campaign {}",
            dir.display(),
            source.points(),
            plan.points.len()
        ));
    }
    let mut points = Vec::new();
    let mut selected = Vec::new();
    let mut successes = Vec::new();
    for (p, sweep) in plan.points.iter().enumerate() {
        // A Saltelli design's usual statistics come from its A runs, its indices from all.
        let step = plan.design.as_ref().map_or(1, |d| d.step());
        let mut a_runs;
        let usual: &mut dyn table::Source = if step > 1 {
            a_runs = sobol::ARuns {
                inner: &mut *source,
                step: step as usize,
            };
            &mut a_runs
        } else {
            &mut *source
        };
        let mut result = summary::point_summary(
            usual,
            p as u32,
            sweep,
            plan.record,
            precision,
            &plan.analysis,
            &plan.horizons[p],
        )?;
        if let Some(d) = &plan.design {
            // The trials to record are named by their run in the table.
            for s in result.selected.iter_mut() {
                s.trial *= step;
            }
            result.summary.sobol = Some(sobol::point(
                &mut *source,
                p as u32,
                d,
                &plan.horizons[p],
                plan.seed,
            )?);
        }
        if let Some((law, c)) = result
            .summary
            .controllers
            .iter()
            .find(|(_, c)| c.n != u64::from(plan.statistic_trials()))
        {
            return Err(anyhow::anyhow!(
                "{}: {} trials of {law} at point {p}, the campaign has {}",
                dir.display(),
                c.n,
                plan.statistic_trials()
            ));
        }
        points.push(result.summary);
        selected.extend(result.selected);
        successes.push(result.successes);
    }
    let keys: Vec<String> = plan
        .points
        .first()
        .map(|p| p.iter().map(|(k, _)| k.clone()).collect())
        .unwrap_or_default();
    let values: Vec<Vec<f64>> = plan
        .points
        .iter()
        .map(|p| p.iter().map(|(_, v)| *v).collect())
        .collect();
    // The table's controllers, in the order of each point's successes.
    let laws: Vec<crate::model::Law> = points
        .first()
        .map(|p| p.controllers.keys().copied().collect())
        .unwrap_or_default();
    let margins = margins::Margins {
        settings: plan.analysis,
        bound_method: "fieller".into(),
        swept: margins::swept(&plan.analysis, &keys, &values, &laws, &successes),
    };
    Ok((points, selected, Some(margins)))
}

/// The `laservs` metadata record of `trajectories.mcap`: the campaign's identity, and what a
/// report needs that is not in the summary (the image sizes).
fn identity_metadata(
    cfg: &LoadedConfig,
    plan: &Plan,
    summary: &Summary,
) -> std::collections::BTreeMap<String, String> {
    let json = summary.to_json();
    let text = |v: &serde_json::Value| v.as_str().map_or_else(|| v.to_string(), str::to_string);
    let mut m: std::collections::BTreeMap<String, String> = [
        "version",
        "config_hash",
        "seed",
        "trials",
        "backend",
        "adapter",
        "trajectory_backend",
    ]
    .into_iter()
    .map(|k| (k.to_string(), text(&json[k])))
    .collect();
    let sizes: Vec<[u32; 2]> = cfg.config.cameras.iter().map(|c| c.resolution).collect();
    m.insert("image_sizes".into(), serde_json::json!(sizes).to_string());
    // Each point's settling tolerance where it is one number (`null` where it is drawn), for
    // the tolerance line of the error plots.
    let tolerances: Vec<Option<f64>> = plan
        .horizons
        .iter()
        .map(|h| match h.tolerance_px {
            plan::Setting::Fixed(v) => Some(v),
            plan::Setting::Drawn(_) => None,
        })
        .collect();
    m.insert(
        "tolerance_px".into(),
        serde_json::json!(tolerances).to_string(),
    );
    m
}

pub fn progress_bar(total: u64, quiet: bool) -> indicatif::ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(total);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} trials  {elapsed} (eta {eta})",
        )
        .expect("the template is valid"),
    );
    bar
}
