//! Running a campaign: each sweep point's trials prepared from the config and the seed, block
//! by block on every core, every controller run on each on the campaign's engine, and the
//! blocks streamed to the table's sink on a thread of its own.

use super::plan::{Plan, Point};
use crate::config::{ConfigError, LoadedConfig, PathKind, TaskKind};
use crate::cpu::metrics::Metrics;
use crate::cpu::rng::NoiseKey;
use crate::cpu::trial::{Recorder, run_trial};
use crate::engine::Engine;
use crate::model::Law;
use crate::resolve::{self, Calibration};
use crate::sampler::{Drawn, Sampler};
use crate::scenario::Scenario;
use crate::table::{Block, DrawColumn, DrawKind, DrawValues, NO_NAME, Schema, Sink};
use rayon::prelude::*;
use std::collections::HashMap;
use std::ops::Range;

/// The names under which a trial's draws are recorded, in column order: every key given as a
/// distribution or swept (per camera for the camera perturbations), the surface kind when it
/// is a choice, and the components of beams drawn on cones.
pub fn draw_columns(cfg: &LoadedConfig) -> Vec<DrawColumn> {
    let number = |name: String| DrawColumn {
        name,
        kind: DrawKind::Number,
    };
    let mut columns = vec![];
    if matches!(cfg.config.surface.kind, crate::param::Choice::Choice(_)) {
        columns.push(DrawColumn {
            name: "surface.kind".into(),
            kind: DrawKind::Name,
        });
    }
    columns.extend(number_columns(cfg).into_iter().map(number));
    columns
}

/// The numeric draw columns, in order.
fn number_columns(cfg: &LoadedConfig) -> Vec<String> {
    let c = &cfg.config;
    let swept = |key: &str| c.sweeps.iter().any(|s| s.key == key);
    let mut cols = Vec::new();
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

/// The table's columns for this campaign.
pub fn schema(cfg: &LoadedConfig, plan: &Plan) -> Schema {
    Schema {
        draws: draw_columns(cfg),
        controllers: plan.controllers.clone(),
        tracking: cfg.config.task.kind == TaskKind::Tracking,
    }
}

pub fn run_prepared(sc: &Scenario, laws: &[Law], recorder: &mut impl Recorder) -> Vec<Metrics> {
    laws.iter()
        .map(|law| run_trial(sc, *law, recorder))
        .collect()
}

/// Trials `range` of point `p` prepared in parallel: their scenarios, and a block holding
/// their draws (its outcomes still empty). An inadmissible draw is an error naming the key and
/// the trial (and the point, where there are several).
pub fn prepare_block(
    cfg: &LoadedConfig,
    plan: &Plan,
    schema: &Schema,
    index: &HashMap<String, usize>,
    p: usize,
    range: Range<u32>,
) -> Result<(Vec<Scenario>, Block), ConfigError> {
    let point = &plan.points[p];
    let prepared = range
        .clone()
        .into_par_iter()
        .map(|trial| prepare_trial(cfg, plan, point, trial))
        .collect::<Result<Vec<_>, ConfigError>>()
        .map_err(|mut e| {
            if plan.points.len() > 1 {
                e.message = format!("{} (sweep point {p})", e.message);
            }
            e
        })?;
    let mut block = schema.block(p as u32, range.start, 0);
    block.len = prepared.len();
    let mut scenarios = Vec::with_capacity(prepared.len());
    for (sc, draws) in prepared {
        let mut seen = vec![false; schema.draws.len()];
        for (name, v) in draws {
            let Some(&i) = index.get(&name) else {
                return Err(ConfigError {
                    key: name,
                    line: None,
                    message: "internal error: a draw without a column".into(),
                });
            };
            seen[i] = true;
            match (&mut block.draws[i], v) {
                (DrawValues::Number(col), Drawn::Number(x)) => col.push(x),
                (DrawValues::Name { codes, names }, Drawn::Name(n)) => {
                    codes.push(DrawValues::code(names, n))
                }
                _ => {
                    return Err(ConfigError {
                        key: name,
                        line: None,
                        message: "internal error: a draw of the wrong kind".into(),
                    });
                }
            }
        }
        for (i, seen) in seen.into_iter().enumerate() {
            if !seen {
                match &mut block.draws[i] {
                    DrawValues::Number(col) => col.push(f64::NAN),
                    DrawValues::Name { codes, .. } => codes.push(NO_NAME),
                }
            }
        }
        scenarios.push(sc);
    }
    Ok((scenarios, block))
}

/// Fills the outcomes of `block` from its trials' metrics (trial-major, law-minor).
pub fn fill_outcomes(schema: &Schema, block: &mut Block, metrics: &[Metrics]) {
    let nc = schema.controllers.len();
    let columns = schema.metrics();
    for (r, m) in metrics.iter().enumerate() {
        let o = &mut block.outcomes[r % nc];
        o.converged.push(m.converged);
        o.failure.push(m.failure);
        for (k, metric) in columns.iter().enumerate() {
            o.metrics[k].push(m.get(*metric).unwrap_or(f64::NAN));
        }
    }
}

/// Runs every point of the campaign on `engine` into `sink`, calling `progress` with the
/// number of trials done. `first` is point 0's first block, prepared before any file was
/// touched (so that an inadmissible draw there is an error before any work).
pub fn run_points(
    cfg: &LoadedConfig,
    plan: &Plan,
    engine: &Engine,
    schema: &Schema,
    first: Option<(Vec<Scenario>, Block)>,
    sink: &mut dyn FnMut(Block) -> anyhow::Result<()>,
    progress: &(dyn Fn(u64) + Sync),
) -> anyhow::Result<()> {
    let index: HashMap<String, usize> = schema.draw_indices();
    let laws = &plan.controllers;
    let block = engine.block_size(laws.len());
    let first = std::sync::Mutex::new(first);
    for p in 0..plan.points.len() {
        let mut failure: Option<anyhow::Error> = None;
        let result = engine.run_stream(
            plan.trials,
            laws,
            block,
            |range| {
                if p == 0 && range.start == 0 {
                    if let Some(ready) = first.lock().unwrap_or_else(|e| e.into_inner()).take() {
                        if ready.0.len() == range.len() {
                            return Ok(ready);
                        }
                    }
                }
                prepare_block(cfg, plan, schema, &index, p, range).map_err(|e| e.to_string())
            },
            |range, mut b, metrics| {
                fill_outcomes(schema, &mut b, &metrics);
                progress(range.len() as u64);
                sink(b).map_err(|e| {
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
    Ok(())
}

/// Streams blocks to `sink` on a thread of its own: `send` hands it a block (waiting while two
/// are queued), `finish` waits for it and returns the sink's result.
pub struct Writer {
    tx: Option<std::sync::mpsc::SyncSender<Block>>,
    handle: Option<std::thread::JoinHandle<anyhow::Result<()>>>,
}

impl Writer {
    pub fn spawn(mut sink: Box<dyn Sink>) -> Writer {
        let (tx, rx) = std::sync::mpsc::sync_channel::<Block>(2);
        let handle = std::thread::spawn(move || -> anyhow::Result<()> {
            for block in rx {
                sink.write(&block)?;
            }
            sink.finish()
        });
        Writer {
            tx: Some(tx),
            handle: Some(handle),
        }
    }

    pub fn send(&mut self, block: Block) -> anyhow::Result<()> {
        let sent = self.tx.as_ref().map(|tx| tx.send(block));
        match sent {
            Some(Ok(())) => Ok(()),
            // The writer stopped: its error says why.
            _ => Err(self
                .join()
                .err()
                .unwrap_or_else(|| anyhow::anyhow!("the table writer stopped"))),
        }
    }

    fn join(&mut self) -> anyhow::Result<()> {
        self.tx = None;
        match self.handle.take() {
            Some(h) => h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)),
            None => Err(anyhow::anyhow!("the table writer stopped")),
        }
    }

    pub fn finish(mut self) -> anyhow::Result<()> {
        self.join()
    }
}
