//! Running a campaign: each sweep point's trials prepared from the config and the seed, every
//! controller run on each, rows streamed to `trials.csv`, and the columns the statistics need
//! kept in memory for one point at a time.

use super::plan::{Plan, Point};
use crate::config::{ConfigError, LoadedConfig, PathKind, TaskKind};
use crate::cpu::metrics::Metrics;
use crate::cpu::rng::NoiseKey;
use crate::cpu::trial::{Recorder, run_trial};
use crate::engine::Engine;
use crate::gpu::layout::Trial;
use crate::model::{Failure, Law};
use crate::resolve::{self, Calibration};
use crate::sampler::{Drawn, Sampler};
use crate::scenario::Scenario;
use rayon::prelude::*;
use std::collections::{HashMap, VecDeque};
use std::io::Write;
use std::sync::Mutex;

/// Trials prepared and run together on the CPU; bounds memory and keeps every core busy.
const CHUNK: u32 = 4096;
/// Trials per GPU dispatch, at most (fewer where the device's limits say so).
const GPU_BATCH: u32 = 1 << 16;

/// The metric columns of `trials.csv` and `summary.json`, in order.
pub const METRICS: [&str; 6] = [
    "settle_time_s",
    "final_error_px",
    "final_error_mm",
    "straightness_px",
    "t90_s",
    "rate",
];
pub const TRACKING_METRICS: [&str; 2] = ["tracking_rms_px", "tracking_max_px"];
/// Indices into [`metric_values`] (and [`METRICS`]).
pub const SETTLE_TIME_S: usize = 0;
pub const FINAL_ERROR_PX: usize = 1;

/// The metrics of one trial as numbers (`NaN` where a metric does not apply), in the order of
/// [`METRICS`] then [`TRACKING_METRICS`].
pub fn metric_values(m: &Metrics) -> [f64; 8] {
    [
        m.settle_time_s,
        m.final_error_px,
        m.final_error_mm,
        m.straightness_px,
        m.t90_s,
        m.rate,
        m.tracking_rms_px,
        m.tracking_max_px,
    ]
    .map(|v| v.unwrap_or(f64::NAN))
}

/// The names under which a trial's draws are recorded, in column order: every key given as a
/// distribution or swept (per camera for the camera perturbations), the surface kind when it
/// is a choice, and the components of beams drawn on cones.
pub fn draw_columns(cfg: &LoadedConfig) -> Vec<String> {
    let c = &cfg.config;
    let swept = |key: &str| c.sweeps.iter().any(|s| s.key == key);
    let mut cols = Vec::new();
    if matches!(c.surface.kind, crate::param::Choice::Choice(_)) {
        cols.push("surface.kind".to_string());
    }
    let per_camera = [
        "perturb.camera_rotation_deg",
        "perturb.camera_center_mm",
        "perturb.focal_scale",
        "perturb.principal_point_px",
    ];
    for k in super::plan::numeric_keys(c) {
        if k.fixed && !swept(k.key) {
            continue;
        }
        if per_camera.contains(&k.key) {
            cols.extend((0..c.cameras.len()).map(|i| format!("{}[{i}]", k.key)));
        } else {
            cols.push(k.key.to_string());
        }
    }
    let beam = |name: &str| ["x", "y", "z"].map(|a| format!("{name}.{a}"));
    if c.scenario.start_cone_deg.is_some() {
        cols.extend(beam("task.start"));
    }
    if c.scenario.target_cone_deg.is_some() {
        let circle = c.task.kind == TaskKind::Tracking && c.task.path == Some(PathKind::Circle);
        cols.extend(beam(if circle { "task.center" } else { "task.target" }));
    }
    cols
}

/// Trial `trial` of sweep point `point`: its scenario (as the controllers see it) and draws.
pub fn prepare_trial(
    cfg: &LoadedConfig,
    plan: &Plan,
    point: &Point,
    trial: u32,
) -> Result<(Scenario, Vec<(String, Drawn)>), ConfigError> {
    let mut sampler = Sampler::new(
        NoiseKey {
            seed: plan.seed,
            trial,
        },
        point,
    );
    let sc = resolve::scenario(cfg, &mut sampler, Calibration::Perturbed)?;
    Ok((sc, sampler.draws))
}

/// Everything one trial produced, for the table and the statistics.
pub struct TrialOutput {
    pub draws: Vec<(String, Drawn)>,
    pub metrics: Vec<Metrics>,
}

pub fn run_prepared(sc: &Scenario, laws: &[Law], recorder: &mut impl Recorder) -> Vec<Metrics> {
    laws.iter()
        .map(|law| run_trial(sc, *law, recorder))
        .collect()
}

/// The columns of one sweep point that the statistics need.
pub struct PointData {
    /// Per draw column, its numeric value per trial (`NaN` where absent or not a number).
    pub draws: Vec<Vec<f64>>,
    /// Per controller, per trial.
    pub failures: Vec<Vec<Failure>>,
    /// Per controller, per metric (the order of [`metric_values`]), per trial.
    pub metrics: Vec<[Vec<f64>; 8]>,
}

impl PointData {
    fn new(columns: usize, controllers: usize, trials: usize) -> Self {
        Self {
            draws: vec![Vec::with_capacity(trials); columns],
            failures: vec![Vec::with_capacity(trials); controllers],
            metrics: (0..controllers)
                .map(|_| std::array::from_fn(|_| Vec::with_capacity(trials)))
                .collect(),
        }
    }
}

/// Writes `trials.csv` rows.
pub struct TrialTable<W: Write> {
    writer: csv::Writer<W>,
    columns: Vec<String>,
    index: HashMap<String, usize>,
    tracking: bool,
}

impl<W: Write> TrialTable<W> {
    pub fn new(out: W, columns: Vec<String>, tracking: bool) -> csv::Result<Self> {
        let mut writer = csv::Writer::from_writer(out);
        let mut header: Vec<&str> = vec!["point", "trial", "controller"];
        header.extend(columns.iter().map(String::as_str));
        header.extend(["converged", "failure"]);
        header.extend(METRICS);
        if tracking {
            header.extend(TRACKING_METRICS);
        }
        writer.write_record(&header)?;
        let index = columns
            .iter()
            .enumerate()
            .map(|(i, c)| (c.clone(), i))
            .collect();
        Ok(Self {
            writer,
            columns,
            index,
            tracking,
        })
    }

    /// The trial's draws laid out in column order (empty where the trial did not draw it).
    pub fn draw_cells<'d>(&self, draws: &'d [(String, Drawn)]) -> Vec<Option<&'d Drawn>> {
        let mut cells = vec![None; self.columns.len()];
        for (name, v) in draws {
            let i = self.index[name];
            cells[i] = Some(v);
        }
        cells
    }

    pub fn write(
        &mut self,
        point: usize,
        trial: u32,
        laws: &[Law],
        out: &TrialOutput,
    ) -> csv::Result<()> {
        let draws: Vec<String> = self
            .draw_cells(&out.draws)
            .iter()
            .map(|d| d.map_or(String::new(), |d| d.to_string()))
            .collect();
        for (law, m) in laws.iter().zip(&out.metrics) {
            let mut row = vec![point.to_string(), trial.to_string(), law.name().to_string()];
            row.extend(draws.iter().cloned());
            row.push(m.converged.to_string());
            row.push(m.failure.name().to_string());
            let values = metric_values(m);
            let n = if self.tracking { 8 } else { 6 };
            row.extend(values[..n].iter().map(|v| {
                if v.is_nan() {
                    String::new()
                } else {
                    v.to_string()
                }
            }));
            self.writer.write_record(&row)?;
        }
        Ok(())
    }

    pub fn finish(self) -> std::io::Result<W> {
        self.writer
            .into_inner()
            .map_err(|e| std::io::Error::other(e.to_string()))
    }
}

/// Checks that every trial of every point can be prepared, before any trial runs. Reports the
/// first failing trial in trial order.
pub fn preflight(cfg: &LoadedConfig, plan: &Plan, columns: &[String]) -> Result<(), ConfigError> {
    for (p, point) in plan.points.iter().enumerate() {
        let failed = (0..plan.trials).into_par_iter().find_map_first(|trial| {
            match prepare_trial(cfg, plan, point, trial) {
                Err(e) => Some(e),
                Ok((_, draws)) => draws
                    .iter()
                    .find(|(n, _)| !columns.contains(n))
                    .map(|(n, _)| ConfigError {
                        key: n.clone(),
                        line: None,
                        message: "internal error: a draw without a column".into(),
                    }),
            }
        });
        if let Some(mut e) = failed {
            if plan.points.len() > 1 {
                e.message = format!("{} (sweep point {p})", e.message);
            }
            return Err(e);
        }
    }
    Ok(())
}

/// Runs one sweep point on `engine`, streaming rows into `table` and calling `progress` with
/// the number of trials done.
pub fn run_point<W: Write>(
    cfg: &LoadedConfig,
    plan: &Plan,
    p: usize,
    engine: &Engine,
    table: &mut TrialTable<W>,
    progress: &(dyn Fn(u64) + Sync),
) -> anyhow::Result<PointData> {
    let point = &plan.points[p];
    let laws = &plan.controllers;
    let mut data = PointData::new(table.columns.len(), laws.len(), plan.trials as usize);
    let mut sink = |first: u32, outputs: &[TrialOutput]| -> anyhow::Result<()> {
        for (i, out) in outputs.iter().enumerate() {
            table.write(p, first + i as u32, laws, out)?;
            let cells = table.draw_cells(&out.draws);
            for (column, cell) in data.draws.iter_mut().zip(cells) {
                column.push(cell.and_then(Drawn::as_f64).unwrap_or(f64::NAN));
            }
            for (c, m) in out.metrics.iter().enumerate() {
                data.failures[c].push(m.failure);
                for (column, v) in data.metrics[c].iter_mut().zip(metric_values(m)) {
                    column.push(v);
                }
            }
        }
        Ok(())
    };
    match engine {
        Engine::Cpu => {
            let mut first = 0;
            while first < plan.trials {
                let last = first.saturating_add(CHUNK).min(plan.trials);
                let outputs: Vec<TrialOutput> = (first..last)
                    .into_par_iter()
                    .map(|trial| {
                        let (sc, draws) = prepare_trial(cfg, plan, point, trial)?;
                        let metrics = run_prepared(&sc, laws, &mut ());
                        progress(1);
                        Ok(TrialOutput { draws, metrics })
                    })
                    .collect::<Result<_, ConfigError>>()
                    .map_err(|e| anyhow::anyhow!("{e}"))?;
                sink(first, &outputs)?;
                first = last;
            }
        }
        Engine::Gpu(runner) => {
            // `prepare` and `consume` are called batch by batch, in order: the draws wait in a
            // queue for their results.
            let draws_queue = Mutex::new(VecDeque::new());
            let batch = runner.batch_capacity(laws.len() as u32).min(GPU_BATCH);
            let mut failure: Option<anyhow::Error> = None;
            let result = runner.run_streamed(
                plan.trials,
                laws,
                1.0,
                batch,
                |range| {
                    let prepared = range
                        .into_par_iter()
                        .map(|trial| prepare_trial(cfg, plan, point, trial))
                        .collect::<Result<Vec<_>, ConfigError>>()
                        .map_err(|e| e.to_string())?;
                    let trials = prepared.par_iter().map(|(sc, _)| Trial::pack(sc)).collect();
                    let draws: Vec<_> = prepared.into_iter().map(|(_, d)| d).collect();
                    draws_queue
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .push_back(draws);
                    Ok(trials)
                },
                |range, results| {
                    let draws = draws_queue
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .pop_front()
                        .ok_or("results without their draws")?;
                    let outputs: Vec<TrialOutput> = draws
                        .into_iter()
                        .zip(results.chunks(laws.len()))
                        .map(|(draws, r)| TrialOutput {
                            draws,
                            metrics: r.iter().map(|r| r.metrics()).collect(),
                        })
                        .collect();
                    progress(range.len() as u64);
                    sink(range.start, &outputs).map_err(|e| {
                        let message = e.to_string();
                        failure = Some(e);
                        message
                    })
                },
            );
            if let Some(e) = failure {
                return Err(e);
            }
            result.map_err(anyhow::Error::msg)?;
        }
    }
    Ok(data)
}
