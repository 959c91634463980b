//! Adaptive sample size (`[campaign] until = { success_ci_halfwidth, max_trials, block }`, or
//! for a Saltelli design `{ sobol_ci_width, max_trials, block }`).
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
//!
//! A Saltelli design counts `max_trials` and `block` in base samples (each d + 2 runs). With
//! `success_ci_halfwidth` its rule looks at the A runs (the ones its success rates come
//! from); with `sobol_ci_width` (OpenTURNS' rule) it stops when every first-order and total
//! index of every law's settle time (censored at the horizon), at every point, has a 95 %
//! interval at most that wide (an output whose indices are undefined, a constant one, is
//! passed over). The success indices are not part of the rule: with rare failures a few base
//! samples carry them, and in a bootstrap resample where A and B hold one failure or none and
//! the AB runs some, the variance they are divided by is nearly zero, so their intervals stay
//! wide (up to 10^17 in `configs/sobol.toml` at 400 base samples) long after the settle time's
//! are narrow. The intervals it looks at are the summary's: the same bootstrap, keyed alike.

use super::plan::Plan;
use super::run::{Preparer, run_points};
use crate::config::LoadedConfig;
pub use crate::config::settings::Until;
use crate::engine::Engine;
use crate::model::Failure;
pub use crate::schema::summary::stopping::{Reason, Stopped, Widest};
use crate::stats::{Z95, wilson_interval};
use crate::table::{Block, Schema};

/// Successes and trials per point and law, counted as blocks go by.
struct Counts {
    counts: Vec<Vec<(u64, u64)>>,
    /// Runs per base sample (1 without a Saltelli design): only A runs are counted.
    step: u32,
}

impl Counts {
    fn add(&mut self, b: &Block) {
        let row = &mut self.counts[b.point as usize];
        let step = self.step;
        for (c, o) in b.outcomes.iter().enumerate() {
            for (i, f) in o.failure.iter().enumerate() {
                if (b.first + i as u32).is_multiple_of(step) {
                    row[c].0 += u64::from(*f == Failure::None);
                    row[c].1 += 1;
                }
            }
        }
    }

    /// The widest Wilson half-width, and where.
    fn widest(&self, plan: &Plan) -> Widest {
        let mut widest = Widest {
            point: 0,
            controller: plan.controllers[0],
            index: None,
            value: f64::NEG_INFINITY,
        };
        for (p, row) in self.counts.iter().enumerate() {
            for (c, &(k, n)) in row.iter().enumerate() {
                let (lo, hi) = wilson_interval(k, n, Z95);
                let h = (hi - lo) / 2.0;
                if h > widest.value {
                    widest = Widest {
                        point: p,
                        controller: plan.controllers[c],
                        index: None,
                        value: h,
                    };
                }
            }
        }
        widest
    }
}

/// Every run's outputs per point and law, in run order, for the Sobol' rule.
struct Outputs {
    /// Per point, per law: (success, settle time censored at the horizon).
    y: Vec<Vec<[Vec<f64>; 2]>>,
    settle_at: usize,
}

impl Outputs {
    fn add(&mut self, plan: &Plan, schema: &Schema, b: &Block) {
        let p = b.point as usize;
        let h = super::horizon::TrialHorizons::of_block(schema, b, &plan.horizons[p]);
        let horizon = |i: usize| h.of(i).1;
        for (c, o) in b.outcomes.iter().enumerate() {
            let [success, settle] =
                super::sobol::outputs_of(&o.failure, &o.metrics[self.settle_at], horizon);
            self.y[p][c][0].extend(success);
            self.y[p][c][1].extend(settle);
        }
    }

    /// The widest 95 % interval of any index, and where.
    fn widest(&self, plan: &Plan, design: &super::sobol::Design) -> Widest {
        let mut widest = Widest {
            point: 0,
            controller: plan.controllers[0],
            index: None,
            value: 0.0,
        };
        for (p, laws) in self.y.iter().enumerate() {
            for (c, outputs) in laws.iter().enumerate() {
                // The settle time only: see the module documentation.
                for (o, (y, name)) in outputs
                    .iter()
                    .zip(["success", "settle_time_s"])
                    .enumerate()
                    .skip(1)
                {
                    // The summary's analysis k of this output (see `sobol::point`).
                    let k = (2 * c + o + 1) as u64;
                    let out = super::sobol::analyze_output(y, design, plan.seed, p as u32, k);
                    for e in &out.indices {
                        for (which, ci) in [("S", e.index.first_ci95), ("T", e.index.total_ci95)] {
                            let w = ci[1] - ci[0];
                            if w > widest.value || w.is_nan() {
                                widest = Widest {
                                    point: p,
                                    controller: plan.controllers[c],
                                    index: Some(format!("{which} of {} for {name}", e.input)),
                                    value: if w.is_nan() { f64::INFINITY } else { w },
                                };
                            }
                        }
                    }
                }
            }
        }
        widest
    }
}

/// Runs `plan`'s rounds (its `trials` is `max_trials`) until the rule holds, each block to
/// `sink`.
/// Returns the plan of the trials that ran, with what happened in `stopped`.
#[allow(clippy::too_many_arguments)]
pub fn run(
    cfg: &LoadedConfig,
    plan: &Plan,
    until: Until,
    engine: &Engine,
    schema: &Schema,
    sink: &mut dyn FnMut(Block) -> anyhow::Result<()>,
    progress: &(dyn Fn(u64) + Sync),
) -> anyhow::Result<Plan> {
    let step = plan.design.as_ref().map_or(1, |d| d.step());
    let mut counts = Counts {
        counts: vec![vec![(0, 0); plan.controllers.len()]; plan.points.len()],
        step,
    };
    let settle_at = schema
        .metrics()
        .iter()
        .position(|m| *m == crate::model::Metric::SettleTimeS)
        .expect("a settle-time column");
    let mut outputs = Outputs {
        y: vec![vec![[Vec::new(), Vec::new()]; plan.controllers.len()]; plan.points.len()],
        settle_at,
    };
    let sobol_rule = until.sobol_ci_width.zip(plan.design.as_ref());
    // n counts base samples (trials without a design); a round runs their runs.
    let (mut n, mut rounds) = (0u32, 0u32);
    loop {
        let next = n.saturating_add(until.block).min(until.max_trials);
        let round = Plan {
            trials: next * step,
            window: Some(n * step..next * step),
            design: plan.design.clone().map(|mut d| {
                d.base = next;
                d
            }),
            ..plan.clone()
        };
        let preparer = Preparer::new(cfg, &round).map_err(|e| anyhow::anyhow!("{e}"))?;
        run_points(
            &preparer,
            engine,
            schema,
            (0, n * step),
            &mut |b| {
                counts.add(&b);
                if sobol_rule.is_some() {
                    outputs.add(plan, schema, &b);
                }
                sink(b)
            },
            progress,
        )?;
        n = next;
        rounds += 1;
        let (widest, target) = match sobol_rule {
            Some((width, design)) => {
                let design = super::sobol::Design {
                    base: n,
                    ..design.clone()
                };
                (outputs.widest(plan, &design), width)
            }
            None => (
                counts.widest(plan),
                until
                    .success_ci_halfwidth
                    .expect("a rule, checked by the plan"),
            ),
        };
        let reason = if widest.value <= target {
            Reason::TargetMet
        } else if n >= until.max_trials {
            Reason::MaxTrials
        } else {
            continue;
        };
        return Ok(Plan {
            trials: n * step,
            window: None,
            design: round.design,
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
