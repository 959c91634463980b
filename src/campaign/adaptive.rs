//! Adaptive sample size (`[campaign] until = { success_ci_halfwidth, max_trials, block }`).
//!
//! Trials are added block by block, at every point at once: round r runs trials
//! `[(r − 1)·block, r·block)` of every point (the last round stops at `max_trials`), then the
//! campaign stops as soon as every law's Wilson 95 % half-width at every point is at most the
//! target, or when `max_trials` trials have run. The number of trials is global, so every point
//! has the same trials, and since a trial depends only on the seed and its index the table is
//! the one the fixed-size campaign of that many trials writes (with `row_group_trials =
//! block`, which an adaptive campaign uses: each round's trials are one row group per point).
//! Intervals computed after a data-dependent stop are approximate: the stopping rule looks at
//! the very counts the intervals are made of.

use super::plan::Plan;
use super::run::{Preparer, run_points};
use crate::config::LoadedConfig;
use crate::engine::{Engine, Prepared};
use crate::model::Failure;
use crate::stats::{Z95, wilson_interval};
use crate::table::{Block, Schema};
use serde::{Deserialize, Serialize};

/// The stopping rule, as the config gives it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Until {
    /// The largest Wilson 95 % half-width accepted, for every law at every point.
    pub success_ci_halfwidth: f64,
    /// Trials per point at most.
    pub max_trials: u32,
    /// Trials added per round, at every point.
    pub block: u32,
}

/// Why the campaign stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reason {
    /// Every half-width met the target.
    TargetMet,
    /// `max_trials` ran first.
    MaxTrials,
}

/// The widest interval when the campaign stopped.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Widest {
    pub point: usize,
    pub controller: crate::model::Law,
    pub halfwidth: f64,
}

/// What an adaptive campaign did, for the summary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stopped {
    pub rule: Until,
    /// Trials per point it ran (the summary's `trials`).
    pub trials: u32,
    pub rounds: u32,
    pub reason: Reason,
    pub widest: Widest,
}

/// Successes and trials per point and law, counted as blocks go by.
struct Counts {
    counts: Vec<Vec<(u64, u64)>>,
}

impl Counts {
    fn add(&mut self, b: &Block) {
        let row = &mut self.counts[b.point as usize];
        for (c, o) in b.outcomes.iter().enumerate() {
            row[c].0 += o.failure.iter().filter(|f| **f == Failure::None).count() as u64;
            row[c].1 += o.failure.len() as u64;
        }
    }

    /// The widest Wilson half-width, and where.
    fn widest(&self, plan: &Plan) -> Widest {
        let mut widest = Widest {
            point: 0,
            controller: plan.controllers[0],
            halfwidth: f64::NEG_INFINITY,
        };
        for (p, row) in self.counts.iter().enumerate() {
            for (c, &(k, n)) in row.iter().enumerate() {
                let (lo, hi) = wilson_interval(k, n, Z95);
                let h = (hi - lo) / 2.0;
                if h > widest.halfwidth {
                    widest = Widest {
                        point: p,
                        controller: plan.controllers[c],
                        halfwidth: h,
                    };
                }
            }
        }
        widest
    }
}

/// Runs `plan`'s rounds (its `trials` is `max_trials`) until the rule holds, each block to
/// `sink`; `first` is the first round's first block, prepared before any file was touched.
/// Returns the plan of the trials that ran, with what happened in `stopped`.
#[allow(clippy::too_many_arguments)]
pub fn run(
    cfg: &LoadedConfig,
    plan: &Plan,
    until: Until,
    engine: &Engine,
    schema: &Schema,
    mut first: Option<(Prepared, Block)>,
    sink: &mut dyn FnMut(Block) -> anyhow::Result<()>,
    progress: &(dyn Fn(u64) + Sync),
) -> anyhow::Result<Plan> {
    let mut counts = Counts {
        counts: vec![vec![(0, 0); plan.controllers.len()]; plan.points.len()],
    };
    let (mut n, mut rounds) = (0u32, 0u32);
    loop {
        let next = n.saturating_add(until.block).min(until.max_trials);
        let round = Plan {
            trials: next,
            window: Some(n..next),
            ..plan.clone()
        };
        let preparer = Preparer::new(cfg, &round).map_err(|e| anyhow::anyhow!("{e}"))?;
        run_points(
            &preparer,
            engine,
            schema,
            (0, n),
            first.take(),
            &mut |b| {
                counts.add(&b);
                sink(b)
            },
            progress,
        )?;
        n = next;
        rounds += 1;
        let widest = counts.widest(plan);
        let reason = if widest.halfwidth <= until.success_ci_halfwidth {
            Reason::TargetMet
        } else if n >= until.max_trials {
            Reason::MaxTrials
        } else {
            continue;
        };
        return Ok(Plan {
            trials: n,
            window: None,
            stopped: Some(Stopped {
                rule: until,
                trials: n,
                rounds,
                reason,
                widest,
            }),
            ..plan.clone()
        });
    }
}
