//! Monte Carlo campaigns: many trials per controller and sweep point, each with its own draws,
//! summarised with statistics. Results depend only on the config and the seed.

pub mod plan;
pub mod record;
pub mod replay;
pub mod run;
pub mod summary;

use crate::config::{ConfigError, LoadedConfig};
use crate::engine::Engine;
use crate::output::write_atomic;
use plan::{Overrides, Plan};
use serde_json::{Value, json};
use sha2::{Digest, Sha256};
use std::io::{BufWriter, IsTerminal};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What a finished campaign wrote and printed.
pub struct Report {
    pub plan: Plan,
    pub summary: Value,
    pub tables: Vec<String>,
    pub trials_csv: PathBuf,
    pub summary_json: PathBuf,
    pub report: crate::report::Built,
}

/// SHA-256 of the config text, hex.
pub fn config_hash(source: &str) -> String {
    Sha256::digest(source.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Checks everything that can be checked before any trial runs.
pub fn prepare(
    cfg: &LoadedConfig,
    config_path: &Path,
    over: &Overrides,
) -> Result<(Plan, Vec<String>), ConfigError> {
    let plan = plan::plan(cfg, config_path, over)?;
    let columns = run::draw_columns(cfg);
    run::preflight(cfg, &plan, &columns)?;
    Ok((plan, columns))
}

/// Runs the campaign and writes `trials.csv`, `trajectories.mcap`, `plots/`, `index.html` and
/// `summary.json` to the plan's directory. Every file is written to a temporary name and
/// renamed when complete, `summary.json` last; the summary and page left from an earlier run
/// are removed first, so an interrupted run never leaves a report that looks complete.
pub fn run(
    cfg: &LoadedConfig,
    config_path: &Path,
    over: &Overrides,
    quiet: bool,
) -> anyhow::Result<Report> {
    let started = Instant::now();
    let (plan, columns) = prepare(cfg, config_path, over)
        .map_err(|e| anyhow::anyhow!("{}: {e}", config_path.display()))?;
    let engine = Engine::select(plan.backend).map_err(anyhow::Error::msg)?;
    if !quiet {
        eprintln!("backend: {}", engine.describe());
    }
    let dir = &plan.out_dir;
    std::fs::create_dir_all(dir)?;
    let trials_csv = dir.join(crate::report::TRIALS);
    let summary_json = dir.join(crate::report::SUMMARY);
    for stale in [
        summary_json.clone(),
        dir.join(crate::report::PAGE),
        dir.join(crate::report::recording::FILE),
    ] {
        match std::fs::remove_file(&stale) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(e.into()),
            _ => {}
        }
    }
    let tmp_csv = crate::output::temp_path(&trials_csv, "tmp")?;
    let tracking = cfg.config.task.kind == crate::config::TaskKind::Tracking;
    let total = u64::from(plan.trials) * plan.points.len() as u64;
    let bar = progress_bar(total, quiet);

    type Ran = (Vec<Value>, Vec<String>, Vec<record::Selected>);
    let result = (|| -> anyhow::Result<Ran> {
        let file = BufWriter::new(std::fs::File::create(&tmp_csv)?);
        let mut table = run::TrialTable::new(file, columns.clone(), tracking)?;
        let mut points = Vec::new();
        let mut tables = Vec::new();
        let mut selected = Vec::new();
        for p in 0..plan.points.len() {
            let data = run::run_point(cfg, &plan, p, &engine, &mut table, &|n| bar.inc(n))?;
            let point = summary::point_summary(&plan, p, &columns, &data, tracking);
            tables.push(summary::point_table(&point));
            points.push(point);
            selected.extend(record::select(&plan, p, &data));
        }
        table
            .finish()?
            .into_inner()
            .map_err(|e| e.into_error())?
            .sync_all()?;
        Ok((points, tables, selected))
    })();
    bar.finish_and_clear();
    let (points, tables, selected) = match result {
        Ok(r) => r,
        Err(e) => {
            let _ = std::fs::remove_file(&tmp_csv);
            return Err(e);
        }
    };
    let summary = json!({
        "name": plan.name,
        "version": env!("CARGO_PKG_VERSION"),
        "config_hash": config_hash(&cfg.source),
        "seed": plan.seed,
        "trials": plan.trials,
        "backend": engine.name(),
        "adapter": engine.adapter_json(),
        "controllers": plan.controllers.iter().map(|l| l.name()).collect::<Vec<_>>(),
        "run": {"elapsed_s": started.elapsed().as_secs_f64(), "threads": rayon::current_num_threads()},
        "record": plan.record,
        "recorded": record::selected_json(&selected),
        "trajectory_backend": engine.name(),
        "points": points,
    });
    let summary_text = serde_json::to_string_pretty(&summary)?;
    if let Err(e) = std::fs::rename(&tmp_csv, &trials_csv) {
        let _ = std::fs::remove_file(&tmp_csv);
        return Err(anyhow::anyhow!(
            "cannot write {}: {e}",
            trials_csv.display()
        ));
    }
    let mut mcap = crate::report::recording::McapWriter::create(
        &dir.join(crate::report::recording::FILE),
        &identity(cfg, &summary),
    )
    .map_err(anyhow::Error::msg)?;
    record::record(cfg, &plan, &engine, &selected, &mut mcap)?;
    mcap.finish(&[
        ("config.toml", "application/toml", cfg.source.as_bytes()),
        ("summary.json", "application/json", summary_text.as_bytes()),
    ])
    .map_err(anyhow::Error::msg)?;
    let report = crate::report::build(dir, &summary)?;
    write_atomic(&summary_json, summary_text.as_bytes())?;
    Ok(Report {
        plan,
        summary,
        tables,
        trials_csv,
        summary_json,
        report,
    })
}

/// The `laservs` metadata record of `trajectories.mcap`: the campaign's identity, and what a
/// report needs that is not in the summary (the image sizes).
fn identity(cfg: &LoadedConfig, summary: &Value) -> std::collections::BTreeMap<String, String> {
    let text = |v: &Value| v.as_str().map_or_else(|| v.to_string(), str::to_string);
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
    .map(|k| (k.to_string(), text(&summary[k])))
    .collect();
    let sizes: Vec<[u32; 2]> = cfg.config.cameras.iter().map(|c| c.resolution).collect();
    m.insert("image_sizes".into(), json!(sizes).to_string());
    m
}

fn progress_bar(total: u64, quiet: bool) -> indicatif::ProgressBar {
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
