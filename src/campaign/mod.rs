//! Monte Carlo campaigns: many trials per controller and sweep point, each with its own draws,
//! summarised with statistics. Results depend only on the config and the seed.

pub mod adaptive;
pub mod as_run;
mod checks;
pub mod conditioned;
pub mod conditions;
mod files;
pub mod guard;
mod hash;
pub mod horizon;
pub mod identity;
mod manifest;
pub mod margins;
pub mod metric_pass;
pub mod odds;
pub mod plan;
pub mod progress;
pub mod rare;
pub mod record;
pub mod replay;
pub mod resume;
pub mod run;
pub mod sensitivity;
pub mod shard;
mod sink;
pub mod sobol;
mod start;
mod statistics;
pub mod summary;
mod table_run;
pub mod tune;
pub mod verdict;
mod write;

pub use checks::{Checks, checks};
pub use hash::{campaign_config_hash, config_hash, hex};
pub use progress::progress_bar;
pub use sink::{identity_of, sink};
pub use statistics::{Statistics, summarize_table};
pub use table_run::{EngineFor, prepare};
pub use write::{Report, camera_infos};

use crate::config::LoadedConfig;
use crate::engine::Engine;
use plan::Overrides;
use std::path::Path;
use table_run::run_table;
use write::{RanOn, write_report};

/// Runs the campaign and writes the table (`trials.parquet` or `trials.csv`),
/// `trajectories.mcap`, `plots/`, `index.html`, `config.toml` (the config as run) and
/// `summary.json` to the plan's directory.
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

/// `[campaign] tune_gain`: the grid on the tuning seed, then the campaign at each law's best
/// gain as the report `tuned/` inside this one (replaced if there is one).
fn tune_gains(
    cfg: &LoadedConfig,
    config_path: &Path,
    over: &Overrides,
    engine_for: EngineFor,
    (plan, engine): (&plan::Plan, &Engine),
    t: &crate::config::settings::TuneGain,
) -> anyhow::Result<crate::schema::summary::tune::TuneGain> {
    let (seed, controllers) = tune::measure(cfg, plan, engine, t)?;
    let source = tune::at_best_gains(cfg, &controllers)?;
    let dir = config_path.parent().unwrap_or(Path::new(""));
    let tuned = LoadedConfig::parse_in(&source, dir)
        .map_err(|e| anyhow::anyhow!("the config at the best gains: {e}"))?;
    let tuned_over = Overrides {
        out: Some(plan.out_dir.join(tune::TUNED_DIR)),
        force: true,
        shard: None,
        resume: false,
        ..over.clone()
    };
    let at_best = run_on(&tuned, config_path, &tuned_over, true, engine_for)?;
    let best = |law| controllers.get(&law).map(|c| c.best_gain);
    Ok(crate::schema::summary::tune::TuneGain {
        range: t.range,
        points: t.points,
        seed,
        trials: plan.trials,
        at_best_gain: tune::at_gains(tune::TUNED_DIR, &at_best.summary, best),
        // Filled from this report's own points when they are summarised.
        at_common_gain: crate::schema::summary::tune::AtGains {
            report: ".".into(),
            points: Vec::new(),
        },
        controllers,
    })
}

/// [`run()`] on the engine that `engine_for` gives for the plan's backend.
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
    let as_run = as_run::of_config(cfg, &identity::ShardOverrides::of(cfg, over))?;
    let mut ran = run_table(cfg, config_path, over, quiet, engine_for)?;
    let pending = ran.pending.take();
    let engine = &ran.engine;
    let tune_gain = cfg.config.campaign.as_ref().and_then(|c| c.tune_gain);
    let tune = match tune_gain {
        Some(t) => Some(tune_gains(
            cfg,
            config_path,
            over,
            engine_for,
            (&ran.plan, engine),
            &t,
        )?),
        None => None,
    };
    let pairs = rare::pairs(&ran.plan, None);
    let rare = rare::estimate(cfg, &ran.plan, engine, &pairs, quiet)?;
    let on = RanOn {
        backend: engine.name().into(),
        adapter: engine.adapter(),
        auto_rule: ran.auto_rule.clone(),
    };
    let config = write::Config {
        cfg,
        as_run: &as_run,
        tune,
        rare,
    };
    write_report(
        config,
        &ran.plan,
        &ran.identity,
        on,
        ran.timing,
        (ran.table_path.clone(), pending),
        |selected, mcap| record::record(cfg, &ran.plan, engine, selected, mcap),
    )
}
