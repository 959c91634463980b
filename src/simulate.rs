//! `laservs simulate`: the configured scenario once per controller, without perturbation.

use crate::config::{ConfigError, LoadedConfig};
use crate::cpu::metrics::Metrics;
use crate::cpu::trial::StepRecord;
use crate::engine::{Engine, EngineError};
use crate::model::Law;
pub use crate::report::step::trajectory_json;
use crate::resolve::{self, Calibration};
use crate::scenario::Scenario;
use serde_json::{Value, json};

/// One controller's run.
#[derive(Clone, Debug)]
pub struct Run {
    pub law: Law,
    pub metrics: Metrics,
    pub trajectory: Vec<StepRecord>,
}

/// The configured scenario with exact calibration, and the controllers: trial 0 of `seed`,
/// which matters only for the draws of distributions and sensor noise.
pub fn prepare(cfg: &LoadedConfig, seed: u64) -> Result<(Scenario, Vec<Law>), ConfigError> {
    // The checks every command makes, the sweep's included, though simulate runs no sweep.
    let (laws, _) = crate::campaign::plan::validate(cfg)?;
    Ok((resolve::single(cfg, seed, Calibration::Exact)?, laws))
}

/// Runs every law on `sc` on `engine`; trajectories (from the same engine) are kept when
/// `record` is set.
pub fn run(
    sc: &Scenario,
    laws: &[Law],
    engine: &Engine,
    record: bool,
) -> Result<Vec<Run>, EngineError> {
    if record {
        laws.iter()
            .map(|&law| {
                let (metrics, trajectory) = engine
                    .record(std::slice::from_ref(sc), law)?
                    .pop()
                    .ok_or(EngineError::NothingRecorded)?;
                Ok(Run {
                    law,
                    metrics,
                    trajectory,
                })
            })
            .collect()
    } else {
        let metrics = engine.run(std::slice::from_ref(sc), laws)?;
        Ok(laws
            .iter()
            .zip(&metrics[0])
            .map(|(&law, &metrics)| Run {
                law,
                metrics,
                trajectory: Vec::new(),
            })
            .collect())
    }
}

/// [`prepare`] and [`run`] on the CPU reference.
pub fn simulate(cfg: &LoadedConfig, seed: u64, record: bool) -> Result<Vec<Run>, ConfigError> {
    let (sc, laws) = prepare(cfg, seed)?;
    Ok(run(&sc, &laws, &Engine::Cpu, record).expect("the CPU reference does not fail"))
}

/// A simulation on the engine of a backend: what `laservs simulate` prints and writes.
pub struct Simulated {
    pub runs: Vec<Run>,
    pub cameras: usize,
    pub engine: Engine,
}

/// [`prepare`] and [`run`] on the engine `backend` selects; config errors name `config_path`.
pub fn on_backend(
    cfg: &LoadedConfig,
    config_path: &std::path::Path,
    seed: u64,
    backend: crate::config::Backend,
    record: bool,
) -> anyhow::Result<Simulated> {
    let (sc, laws) = prepare(cfg, seed).map_err(|e| e.in_file(config_path))?;
    let engine = Engine::select(backend).map_err(anyhow::Error::msg)?;
    let runs = run(&sc, &laws, &engine, record)
        .map_err(|e| anyhow::anyhow!("{}: {e}", config_path.display()))?;
    Ok(Simulated {
        runs,
        cameras: sc.cameras.len(),
        engine,
    })
}

/// `{"backend": ..., "controllers": {"<law>": {"metrics": {...}, "trajectory": [...]}}}`.
pub fn to_json(runs: &[Run], n_cams: usize, backend: &str) -> Value {
    let controllers = runs
        .iter()
        .map(|r| {
            let trajectory = trajectory_json(&r.trajectory, n_cams, r.metrics.failure);
            (
                r.law.name().to_string(),
                json!({"metrics": r.metrics, "trajectory": trajectory}),
            )
        })
        .collect::<serde_json::Map<_, _>>();
    json!({ "backend": backend, "controllers": controllers })
}

fn cell(v: Option<f64>) -> String {
    v.map_or_else(|| "-".to_string(), |x| format!("{x:.4}"))
}

/// The metrics table printed by `simulate`.
pub fn table(runs: &[Run]) -> String {
    let header = [
        "controller",
        "converged",
        "failure",
        "settle_s",
        "final_px",
        "final_mm",
        "straight_px",
        "t90_s",
        "rate",
    ];
    let rows: Vec<Vec<String>> = runs
        .iter()
        .map(|r| {
            let m = &r.metrics;
            vec![
                r.law.name().to_string(),
                m.converged.to_string(),
                m.failure.name().to_string(),
                cell(m.settle_time_s),
                cell(m.final_error_px),
                cell(m.final_error_mm),
                cell(m.straightness_px),
                cell(m.t90_s),
                cell(m.rate),
            ]
        })
        .collect();
    crate::output::text_table(&header, &rows)
}
