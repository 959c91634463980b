//! A campaign's report, written once its table is in place: `summary.json` computed from the
//! table, `trajectories.mcap`, `plots/`, `index.html`, and `summary.json` last. `run` and
//! `merge` share it, so a merged report is computed as a run's.

use super::plan::{self, Plan};
use super::statistics::{Statistics, summarize_source, summarize_table};
use super::summary::{self, PointSummary, RunInfo, Stages, Summary};
use super::{margins, record, resume, sobol};
use crate::config::LoadedConfig;
use crate::output::write_atomic;
use crate::report::recording::McapWriter;
use crate::table::{self, Identity};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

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

/// When a run started, and how long its setup and its trials took.
#[derive(Clone, Copy)]
pub(super) struct Timing {
    pub(super) started: Instant,
    pub(super) setup_s: f64,
    pub(super) trials_s: f64,
}

/// A campaign's config: as read, and as run (`config.toml`: with the command line's overrides).
pub(super) struct Config<'a> {
    pub(super) cfg: &'a LoadedConfig,
    pub(super) as_run: &'a str,
    /// The gain tuning's grid and the comparison at the best gains (`at_common_gain` is
    /// filled here, from this report's points).
    pub(super) tune: Option<crate::schema::summary::tune::TuneGain>,
    /// `[rare]`: every (point, law)'s estimate.
    pub(super) rare: Vec<super::rare::Entry>,
}

/// `law`'s gain where the config fixes it: its own, or the common constant gain.
fn common_gain(cfg: &LoadedConfig, law: crate::model::Law) -> Option<f64> {
    let sim = &cfg.config.sim;
    let p = sim.gains.get(law).or(sim.gain.constant())?;
    crate::keys::ParamRef::Real(p).fixed_value()
}

/// Where a campaign's trials ran, as its summary states it.
pub(super) struct RanOn {
    pub(super) backend: String,
    pub(super) adapter: Option<summary::Adapter>,
    /// With `backend = "auto"`, the rule that chose it.
    pub(super) auto_rule: Option<String>,
}

/// Makes a pending table durable and puts it in place; the table is then complete.
pub(super) fn table_done(pending: resume::Pending) -> anyhow::Result<()> {
    pending.complete()?;
    crate::output::fault("table");
    Ok(())
}

/// The report of a campaign whose table is in place (or pending: then made durable while the
/// statistics read it): `summary.json` computed from the table,
/// `trajectories.mcap` (its trials recorded by `record`), `plots/`, `index.html`, `config.toml`
/// (`as_run`, the config as run) and `summary.json` last.
pub(super) fn write_report(
    config: Config,
    plan: &Plan,
    identity: &Identity,
    on: RanOn,
    timing: Timing,
    (table_path, pending): (PathBuf, Option<resume::Pending>),
    record: impl FnOnce(&[record::Selected], &mut McapWriter) -> anyhow::Result<()>,
) -> anyhow::Result<Report> {
    let Timing {
        started,
        setup_s,
        trials_s,
    } = timing;
    let Config {
        cfg,
        as_run,
        tune,
        rare,
    } = config;
    let dir = &plan.out_dir;
    let summary_json = dir.join(crate::report::SUMMARY);
    let precision = summary::Precision::of_backend(&on.backend);
    let rule = on.auto_rule.clone();
    let spilled = crate::table::spill::spilled_bytes();
    let (mut points, selected, margins) = table_statistics(dir, plan, precision, pending)?;
    let spilled_mb = (crate::table::spill::spilled_bytes() - spilled) as f64 / 1e6;
    for (point, c) in points
        .iter_mut()
        .zip(super::conditioned::with_realised(cfg, plan, dir)?)
    {
        point.conditioned = c;
    }
    for (point, r) in points
        .iter_mut()
        .zip(super::rare::by_point(cfg, plan, &rare))
    {
        point.rare = r;
    }
    crate::output::fault("statistics");
    let statistics_s = started.elapsed().as_secs_f64() - setup_s - trials_s;
    let tables = points.iter().map(summary::point_table).collect();
    let run = RunInfo {
        elapsed_s: started.elapsed().as_secs_f64(),
        threads: rayon::current_num_threads(),
        stages: Stages {
            setup_s,
            trials_s,
            statistics_s,
        },
        spilled_mb,
    };
    let mut summary = summary_of(plan, identity, on, run, points, &selected, margins);
    summary.edits = cfg.edits.iter().map(ToString::to_string).collect();
    summary.config_inline = cfg.inline;
    summary.backend_rule = rule;
    summary.tune_gain = tune.map(|mut t| {
        t.at_common_gain = super::tune::at_gains(".", &summary, |law| common_gain(cfg, law));
        t
    });
    let summary_text = serde_json::to_string_pretty(&summary)?;
    write_recording(cfg, plan, &summary, &summary_text, &selected, record)?;
    let report = crate::report::build(dir, &summary, plan.memory_mb)?;
    crate::output::fault("plots");
    write_atomic(&dir.join(super::as_run::FILE), as_run.as_bytes())?;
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

/// The statistics of the table in `dir`, or of the `pending` one. A pending table is read at
/// its temporary path (opened before it is renamed) while it is synced and renamed into
/// place: the sync waits on the disk, the statistics on the cores.
fn table_statistics(
    dir: &Path,
    plan: &Plan,
    precision: summary::Precision,
    pending: Option<resume::Pending>,
) -> anyhow::Result<Statistics> {
    let Some(pending) = pending else {
        return summarize_table(dir, plan, precision);
    };
    let source = table::parquet::ParquetSource::open(pending.path())?;
    std::thread::scope(|s| {
        let durable = s.spawn(|| table_done(pending));
        let stats = summarize_source(Box::new(source), dir, plan, precision);
        let durable = durable
            .join()
            .unwrap_or_else(|p| std::panic::resume_unwind(p));
        durable.and(stats)
    })
}

/// The campaign's summary: its identity, where and how long it ran, and its statistics.
fn summary_of(
    plan: &Plan,
    identity: &Identity,
    on: RanOn,
    run: RunInfo,
    points: Vec<PointSummary>,
    selected: &[record::Selected],
    margins: Option<margins::Margins>,
) -> Summary {
    Summary {
        name: plan.name.clone(),
        version: identity.version.clone(),
        config_hash: identity.config_hash.clone(),
        seed: plan.seed,
        edits: Vec::new(),
        config_inline: false,
        conditions: identity.conditions.clone(),
        trials: plan.statistic_trials(),
        backend: on.backend.clone(),
        backend_rule: None,
        adapter: on.adapter,
        controllers: plan.controllers.clone(),
        run,
        record: plan.record,
        recorded: record::recorded(selected),
        trajectory_backend: on.backend,
        margins,
        sobol: plan.design.as_ref().map(sobol::Design::summary),
        until: plan.stopped.clone(),
        tune_gain: None,
        points,
    }
}

/// `trajectories.mcap`: the trials `selected`, recorded by `record`, with the config and the
/// summary attached.
fn write_recording(
    cfg: &LoadedConfig,
    plan: &Plan,
    summary: &Summary,
    summary_text: &str,
    selected: &[record::Selected],
    record: impl FnOnce(&[record::Selected], &mut McapWriter) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let mut mcap = McapWriter::create(
        &plan.out_dir.join(crate::report::recording::FILE),
        &identity_metadata(cfg, plan, summary),
        &camera_infos(cfg),
    )
    .map_err(anyhow::Error::msg)?;
    record(selected, &mut mcap)?;
    mcap.finish(&[
        ("config.toml", "application/toml", cfg.source.as_bytes()),
        ("summary.json", "application/json", summary_text.as_bytes()),
    ])
    .map_err(anyhow::Error::msg)?;
    crate::output::fault("recording");
    Ok(())
}

/// The rig's cameras as the recording's Foxglove topics describe them.
pub fn camera_infos(cfg: &LoadedConfig) -> Vec<crate::report::foxglove::CameraInfo> {
    cfg.config
        .cameras
        .iter()
        .map(crate::report::foxglove::CameraInfo::of_config)
        .collect()
}

/// The `laservs` metadata record of `trajectories.mcap`: the campaign's identity, and what a
/// report needs that is not in the summary (the image sizes).
fn identity_metadata(
    cfg: &LoadedConfig,
    plan: &Plan,
    summary: &Summary,
) -> BTreeMap<String, String> {
    let json = summary.to_json();
    let text = |v: &serde_json::Value| v.as_str().map_or_else(|| v.to_string(), str::to_string);
    let mut m: BTreeMap<String, String> = [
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
    let sizes: Vec<[u32; 2]> = (cfg.config.cameras.iter())
        .map(|c| c.resolution.unwrap_or_default())
        .collect();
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
