//! A point's metric columns in one pass over its blocks, in memory bounded by the statistics'
//! budget: each controller's summary of each metric over its converged trials and the paired
//! signed-rank tests go through spilled sorts ([`crate::table::spill`]), which give the
//! in-memory numbers to the last digit; whether two laws agree, each law's worst trial and the
//! split of `not_converged` are running values.

use super::horizon::{Horizon, TrialHorizons};
use super::margins::Bits;
use super::record::Worst;
use super::sensitivity::Ranking;
use crate::model::{Failure, Metric};
use crate::schema::summary::{NotConvergedSplit, SettleAllTrials};
use crate::stats::{self, WilcoxonResult};
pub use crate::table::spill::Spill;
use crate::table::spill::{ByValue, SignedRanks, SpillSorter, summarize_spilled_over};
use crate::table::{Block, Schema, Source, Want};
use rayon::prelude::*;

/// The precision of a table's metrics: f64 from the CPU reference, f32 from the GPU.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Precision {
    F64,
    F32,
}

impl Precision {
    /// The precision of the metrics a backend (`cpu`, `gpu`) writes.
    pub fn of_backend(backend: &str) -> Precision {
        if backend == "gpu" {
            Precision::F32
        } else {
            Precision::F64
        }
    }

    /// Relative and absolute tolerances within which two laws' metrics count as one: the same
    /// law written two ways (standard and alternate) rounds differently. On the CPU (f64) one
    /// metric of one trial in 40 of a cone campaign differs by 7e-15 relative; on the GPU
    /// (f32, 1000 closed-loop steps) final errors differ by up to 1.2e-3 relative (2.3e-5 px)
    /// in 2000 trials of `configs/robustness.toml`. Real differences between laws are far
    /// larger, and show in outcomes and settle steps over many trials.
    pub fn identical_tolerances(self) -> (f64, f64) {
        match self {
            Precision::F64 => (1e-9, 1e-12),
            Precision::F32 => (1e-2, 1e-5),
        }
    }
}

/// Whether two metric columns agree within `precision`'s tolerances (NaN, "does not apply",
/// agrees only with NaN). On f32 tables only the trials in `converged` are compared: a failed
/// trial's closed loop runs on unconverged, often chaotic, and two ways of writing one law
/// part there by rounding alone (standard and alternate on the GPU, `robustness.toml` at 10^5
/// trials: in 4 of the 328 trials both failed, one failed `non_finite` or `left_fov` where the
/// other ran to `not_converged`, or their final errors differ twofold), while success agrees
/// on every trial. f64 tables compare every trial, and how each failed.
pub(super) fn same_column(a: &[f64], b: &[f64], precision: Precision, converged: &[bool]) -> bool {
    let (relative, absolute) = precision.identical_tolerances();
    a.len() == b.len()
        && a.iter().zip(b).zip(converged).all(|((x, y), ok)| {
            (precision == Precision::F32 && !ok)
                || (x.is_nan() && y.is_nan())
                || (x - y).abs() <= absolute + relative * x.abs().max(y.abs())
        })
}

/// One pair of controllers (a before b): McNemar's counts and the signed-rank tests.
struct Pair {
    a: usize,
    b: usize,
    counts: [u64; 4],
    /// Settle times over the trials both converged.
    settle: SignedRanks,
    /// Settle times over every trial, an unsettled one later than any settled one.
    all: SignedRanks,
    /// Final errors over the trials both finished.
    final_error: SignedRanks,
}

/// What the pass keeps of one controller.
struct Controller {
    outcomes: Outcomes,
    /// Per metric of the schema, its values over the converged trials.
    metrics: Vec<SpillSorter>,
    worst: Worst,
    split: NotConvergedSplit,
    /// The final error and settle time of each trial where defined, for the sensitivities'
    /// rankings.
    ranked: [SpillSorter<ByValue>; 2],
}

/// A pair's counts of trials both, only a, only b and neither converged, and its settle-time
/// tests over the trials both converged and over every trial.
pub type PairTests = ([u64; 4], [Option<WilcoxonResult>; 2]);

/// What the metric columns give the point's summary.
pub struct MetricStatistics {
    pub outcomes: Vec<Outcomes>,
    pub metrics: Vec<indexmap::IndexMap<Metric, Option<stats::Summary>>>,
    /// Per controller, its final error's then its settle time's ranking.
    pub ranks: Vec<Ranking>,
    /// Per pair, McNemar's counts and the settle-time tests (both converged, every trial), when
    /// the table has settle times.
    pub paired: Option<Vec<PairTests>>,
    /// Per pair, the final errors' test.
    pub final_error_tests: Vec<Option<WilcoxonResult>>,
    pub worst: Vec<Option<usize>>,
    pub settle_all: Vec<Option<SettleAllTrials>>,
    pub split: Vec<Option<NotConvergedSplit>>,
    pub same: Vec<Vec<bool>>,
}

/// The pass over one point's metric columns.
pub struct MetricPass<'a> {
    schema: &'a Schema,
    spill: Spill,
    metrics: Vec<Metric>,
    horizon: &'a Horizon,
    precision: Precision,
    controllers: Vec<Controller>,
    pairs: Vec<Pair>,
    same: Vec<Vec<bool>>,
    trials: u64,
}

impl<'a> MetricPass<'a> {
    /// A pass whose sorts share `spill`'s budget.
    pub fn new(
        schema: &'a Schema,
        horizon: &'a Horizon,
        precision: Precision,
        spill: &Spill,
    ) -> Self {
        let metrics = schema.metrics();
        let n = schema.controllers.len();
        let pairs = n * n.saturating_sub(1) / 2;
        // Every sort gets an equal share: a test holds two.
        let sorts = (n * (metrics.len() + 2) + 6 * pairs).max(1);
        // The pass's sorts hold half the budget, the rankings made from them the other half.
        let share = spill.bytes / 2 / sorts;
        let dir = &spill.dir;
        let controllers = (0..n)
            .map(|_| Controller {
                outcomes: Outcomes::default(),
                metrics: metrics
                    .iter()
                    .map(|_| SpillSorter::new(dir, share))
                    .collect(),
                worst: Worst::default(),
                split: NotConvergedSplit::default(),
                ranked: [(); 2].map(|_| SpillSorter::new(dir, share)),
            })
            .collect();
        let pairs = (0..n)
            .flat_map(|a| (a + 1..n).map(move |b| (a, b)))
            .map(|(a, b)| Pair {
                a,
                b,
                counts: [0; 4],
                settle: SignedRanks::new(dir, 2 * share),
                all: SignedRanks::new(dir, 2 * share),
                final_error: SignedRanks::new(dir, 2 * share),
            })
            .collect();
        MetricPass {
            schema,
            spill: spill.clone(),
            metrics,
            horizon,
            precision,
            controllers,
            pairs,
            same: vec![vec![true; n]; n],
            trials: 0,
        }
    }

    /// The columns a block must hold: outcomes, metrics and the drawn horizon settings.
    pub fn want(&self) -> Want {
        let mut draws = Vec::new();
        for s in [
            &self.horizon.dt,
            &self.horizon.steps,
            &self.horizon.tolerance_px,
        ] {
            if let super::horizon::Setting::Drawn(name) = s
                && let Some(i) = self.schema.draw_index(name)
            {
                draws.push(i);
            }
        }
        Want {
            draws,
            outcomes: true,
            metrics: self.metrics.clone(),
        }
    }

    fn index(&self, m: Metric) -> Option<usize> {
        self.metrics.iter().position(|x| *x == m)
    }

    /// Takes the next trials of the point (the first block must start at trial 0).
    pub fn push(&mut self, block: &Block) -> anyhow::Result<()> {
        anyhow::ensure!(
            self.trials > 0 || block.first == 0,
            "point {} of the table starts at trial {}: a shard's table (`laservs merge` joins the shards)",
            block.point,
            block.first
        );
        let converged: Vec<Vec<bool>> = block
            .outcomes
            .iter()
            .map(|o| o.failure.iter().map(|f| *f == Failure::None).collect())
            .collect();
        let first = self.trials as usize;
        let horizons = TrialHorizons::of_block(self.schema, block, self.horizon);
        let (final_error, settle, tail) = (
            self.index(Metric::FinalErrorPx),
            self.index(Metric::SettleTimeS),
            self.index(Metric::TailRatePerS),
        );
        for (c, law) in self.controllers.iter_mut().enumerate() {
            let o = &block.outcomes[c];
            law.outcomes.push(&o.failure);
            law.push(o, &converged[c], [final_error, settle], first as u32)?;
            if let Some(e) = final_error {
                law.worst.push_all(first, &o.failure, &o.metrics[e]);
                if let Some(t) = tail {
                    count_split(
                        &mut law.split,
                        &o.failure,
                        &o.metrics[e],
                        &o.metrics[t],
                        &horizons,
                    );
                }
            }
        }
        self.push_same(block, &converged);
        for pair in self.pairs.iter_mut() {
            pair.push(block, &converged, settle, final_error)?;
        }
        self.trials += block.len as u64;
        Ok(())
    }

    /// Whether each pair still agrees, on this block's outcomes and metrics. On f32 tables how
    /// a failed trial failed is not compared, for the reason its metrics are not
    /// ([`same_column`]).
    fn push_same(&mut self, block: &Block, converged: &[Vec<bool>]) {
        for pair in &self.pairs {
            let (a, b) = (pair.a, pair.b);
            let (oa, ob) = (&block.outcomes[a], &block.outcomes[b]);
            let same = &mut self.same[a][b];
            *same = *same
                && converged[a] == converged[b]
                && oa.converged == ob.converged
                && (self.precision == Precision::F32 || oa.failure == ob.failure);
            for k in 0..self.metrics.len() {
                *same = *same
                    && same_column(
                        &block.outcomes[a].metrics[k],
                        &block.outcomes[b].metrics[k],
                        self.precision,
                        &converged[a],
                    );
            }
        }
    }

    /// Every statistic of the pass, the sorts finished in parallel.
    pub fn finish(self) -> anyhow::Result<MetricStatistics> {
        let settle = self.index(Metric::SettleTimeS);
        let has_tail = self.index(Metric::TailRatePerS).is_some();
        let has_final = self.index(Metric::FinalErrorPx).is_some();
        let share = self.spill.bytes / 2 / (2 * self.controllers.len()).max(1);
        let MetricPass {
            spill,
            metrics,
            controllers,
            pairs,
            same,
            trials,
            ..
        } = self;
        // One stage after the other, each in its share: the tests, the summaries, the
        // rankings.
        let tests: Vec<([u64; 4], [Option<WilcoxonResult>; 3])> = pairs
            .into_par_iter()
            .map(|p| {
                let tests = [p.settle.finish()?, p.all.finish()?, p.final_error.finish()?];
                Ok((p.counts, tests))
            })
            .collect::<anyhow::Result<_>>()?;
        let laws: Vec<Finished> = controllers
            .into_par_iter()
            .map(|c| c.finish(&metrics, settle, trials, (&spill, share)))
            .collect::<anyhow::Result<_>>()?;
        let mut out = MetricStatistics {
            outcomes: Vec::new(),
            metrics: Vec::new(),
            ranks: Vec::new(),
            paired: settle.map(|_| Vec::new()),
            final_error_tests: Vec::new(),
            worst: Vec::new(),
            settle_all: Vec::new(),
            split: Vec::new(),
            same,
        };
        for (counts, [settle, all, final_error]) in tests {
            if let Some(p) = out.paired.as_mut() {
                p.push((counts, [settle, all]));
            }
            if has_final {
                out.final_error_tests.push(final_error);
            }
        }
        for law in laws {
            let mut outcomes = law.outcomes;
            outcomes.converged.shrink_to_fit();
            out.outcomes.push(outcomes);
            out.metrics.push(law.metrics);
            out.ranks.extend(law.ranks);
            out.settle_all.push(law.settle_all);
            out.worst.push(law.worst.filter(|_| has_final));
            out.split.push(has_tail.then_some(law.split));
        }
        Ok(out)
    }
}

/// A controller's outcomes over the point: its trials, which converged, how each failed.
#[derive(Clone, Debug, Default)]
pub struct Outcomes {
    /// Which trials converged (taken out by the point's summary, which keeps them).
    pub converged: Bits,
    /// Trials per failure, in [`Failure::ALL`] order.
    pub failures: [u64; Failure::ALL.len()],
    trials: u64,
}

impl Outcomes {
    pub fn trials(&self) -> u64 {
        self.trials
    }

    fn push(&mut self, failures: &[Failure]) {
        self.trials += failures.len() as u64;
        for f in failures {
            self.converged.push(*f == Failure::None);
            let k = Failure::ALL.iter().position(|x| x == f).expect("a failure");
            self.failures[k] += 1;
        }
    }
}

/// What a controller's sorts give.
struct Finished {
    outcomes: Outcomes,
    metrics: indexmap::IndexMap<Metric, Option<stats::Summary>>,
    ranks: Vec<Ranking>,
    settle_all: Option<SettleAllTrials>,
    worst: Option<usize>,
    split: NotConvergedSplit,
}

impl Controller {
    /// Takes one block's trials of this controller (`converged` per trial); `ranked`: where
    /// the final error and the settle time are among the metrics.
    fn push(
        &mut self,
        o: &crate::table::Outcomes,
        converged: &[bool],
        ranked: [Option<usize>; 2],
        first: u32,
    ) -> anyhow::Result<()> {
        for (sorter, column) in self.metrics.iter_mut().zip(&o.metrics) {
            for (v, ok) in column.iter().zip(converged) {
                if *ok && !v.is_nan() {
                    sorter.push(*v)?;
                }
            }
        }
        for (kept, k) in self.ranked.iter_mut().zip(ranked) {
            let Some(k) = k else { continue };
            for (i, v) in o.metrics[k].iter().enumerate() {
                if !v.is_nan() {
                    kept.push(ByValue {
                        value: *v,
                        trial: first + i as u32,
                    })?;
                }
            }
        }
        Ok(())
    }

    /// Each metric's summary over the converged trials (the settle time's over all `trials`
    /// too) and the ranks.
    fn finish(
        self,
        metrics: &[Metric],
        settle: Option<usize>,
        trials: u64,
        (spill, share): (&Spill, usize),
    ) -> anyhow::Result<Finished> {
        let summaries: Vec<(Option<stats::Summary>, Option<SettleAllTrials>)> = self
            .metrics
            .into_par_iter()
            .enumerate()
            .map(|(k, sorter)| {
                if Some(k) != settle {
                    return Ok((crate::table::spill::summarize_spilled(sorter)?, None));
                }
                let settled = sorter.len();
                let (summary, over) = summarize_spilled_over(sorter, trials)?;
                let all = SettleAllTrials::of_quantiles(trials, settled, over);
                Ok((summary, Some(all)))
            })
            .collect::<anyhow::Result<_>>()?;
        let ranks = Vec::from(self.ranked)
            .into_par_iter()
            .map(|values| Ranking::of(values, trials, spill, share))
            .collect::<anyhow::Result<Vec<_>>>()?;
        let mut out = Finished {
            outcomes: self.outcomes,
            metrics: indexmap::IndexMap::new(),
            ranks,
            settle_all: None,
            worst: self.worst.trial(),
            split: self.split,
        };
        for (m, (summary, all)) in metrics.iter().zip(summaries) {
            out.metrics.insert(*m, summary);
            out.settle_all = out.settle_all.or(all);
        }
        Ok(out)
    }
}

impl Pair {
    /// Takes one block's trials of the pair.
    fn push(
        &mut self,
        block: &Block,
        converged: &[Vec<bool>],
        settle: Option<usize>,
        final_error: Option<usize>,
    ) -> anyhow::Result<()> {
        let (oa, ob) = (&block.outcomes[self.a], &block.outcomes[self.b]);
        let (ca, cb) = (&converged[self.a], &converged[self.b]);
        if let Some(s) = settle {
            let (sa, sb) = (&oa.metrics[s], &ob.metrics[s]);
            for i in 0..block.len {
                match (ca[i], cb[i]) {
                    (true, true) => {
                        self.counts[0] += 1;
                        self.settle.push(sa[i] - sb[i])?;
                        self.all.push(sa[i] - sb[i])?;
                    }
                    (true, false) => {
                        self.counts[1] += 1;
                        self.all.push(f64::NEG_INFINITY)?;
                    }
                    (false, true) => {
                        self.counts[2] += 1;
                        self.all.push(f64::INFINITY)?;
                    }
                    (false, false) => self.counts[3] += 1,
                }
            }
        }
        if let Some(e) = final_error {
            for d in final_error_diffs(&oa.metrics[e], &ob.metrics[e]) {
                self.final_error.push(d)?;
            }
        }
        Ok(())
    }
}

/// The differences a − b of two laws' final errors over the trials both finished (a failure
/// that stopped early has none).
pub(super) fn final_error_diffs<'a>(a: &'a [f64], b: &'a [f64]) -> impl Iterator<Item = f64> + 'a {
    a.iter()
        .zip(b)
        .filter(|(x, y)| !x.is_nan() && !y.is_nan())
        .map(|(x, y)| x - y)
}

/// Adds a block's `not_converged` trials to `split`, slow or stalled by their final errors,
/// tail rates and horizons.
fn count_split(
    split: &mut NotConvergedSplit,
    failures: &[Failure],
    final_error: &[f64],
    tail: &[f64],
    horizons: &TrialHorizons,
) {
    for (i, f) in failures.iter().enumerate() {
        if *f != Failure::NotConverged {
            continue;
        }
        let (tol, horizon_s) = horizons.of(i);
        if NotConvergedSplit::is_slow(final_error[i], tail[i], tol, horizon_s) {
            split.slow += 1;
        } else {
            split.stalled += 1;
        }
    }
}

/// The metric statistics of point `p`, its blocks read one ahead of the work on the last.
pub fn metric_statistics(
    source: &mut dyn Source,
    p: u32,
    pass: MetricPass,
) -> anyhow::Result<MetricStatistics> {
    let want = pass.want();
    let mut pass = pass;
    source.for_each_block(p, &want, &mut |block| pass.push(block))?;
    pass.finish()
}
