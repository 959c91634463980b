//! `summary.json`, typed: written and read by the same structs. Each point's statistics are
//! computed from the trial table ([`crate::table::Source`]), a few columns at a time: success
//! rates with Wilson intervals, metric quantiles over converged trials, paired tests between
//! controllers (McNemar on success, Wilcoxon on settle time), Spearman sensitivities to each
//! drawn parameter, and the trials to record (each controller's worst).

use super::horizon::{Horizon, TrialHorizons, draw_column};
use super::record::{Selected, worst_trial};
use crate::model::{Failure, Law, Metric};
pub use crate::schema::summary::{
    Adapter, Censored, ControllerSummary, NotConvergedSplit, Paired, PointSummary, RecordedTrial,
    RunInfo, SLOW_WITHIN_HORIZONS, Sensitivity, SettleAllTrials, Stages, Summary,
};
use crate::stats::{
    self, WilcoxonResult, Z95, mcnemar_exact, summarize, wilcoxon_signed_rank, wilson_interval,
};
use crate::table::{Schema, Source, Want};
use indexmap::IndexMap;

impl NotConvergedSplit {
    /// Whether a trial with final error `e_px` and tail rate `rate` (1/s) is slow, for
    /// tolerance `tol_px` and horizon `horizon_s`.
    pub fn is_slow(e_px: f64, rate: f64, tol_px: f64, horizon_s: f64) -> bool {
        rate > 0.0 && (e_px / tol_px).ln() / rate <= SLOW_WITHIN_HORIZONS * horizon_s
    }
}

impl SettleAllTrials {
    /// From the settle times of the converged trials, sorted, and the number of trials: the
    /// others sort after every one of them (Hyndman & Fan 7, as the other quantiles).
    pub fn of(settled_sorted: &[f64], n: usize) -> SettleAllTrials {
        let mut all = settled_sorted.to_vec();
        all.resize(n, f64::INFINITY);
        let q = |q: f64| match stats::quantile_sorted(&all, q) {
            Some(v) if v.is_finite() => Censored {
                value: Some(v),
                beyond_horizon: false,
            },
            Some(_) => Censored {
                value: None,
                beyond_horizon: true,
            },
            None => Censored {
                value: None,
                beyond_horizon: false,
            },
        };
        SettleAllTrials {
            n: n as u64,
            settled: settled_sorted.len() as u64,
            p50: q(0.5),
            p90: q(0.9),
            p99: q(0.99),
        }
    }
}

impl Summary {
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("a summary serialises")
    }
}

fn finite(v: Option<f64>) -> Option<f64> {
    v.filter(|x| x.is_finite())
}

/// McNemar's and Wilcoxon's tests for every pair of controllers (a before b), on the trials
/// of one point: success from `converged`, settle times from `settle`.
fn paired_tests(laws: &[Law], converged: &[Vec<bool>], settle: &[Vec<f64>]) -> Vec<Paired> {
    let mut paired = Vec::new();
    for a in 0..laws.len() {
        for b in a + 1..laws.len() {
            let (mut both, mut only_a, mut only_b, mut neither) = (0u64, 0u64, 0u64, 0u64);
            let mut diffs = Vec::new();
            // Over every trial: an unsettled one is later than any settled one.
            let mut all = Vec::with_capacity(converged[a].len());
            for (i, (ca, cb)) in converged[a].iter().zip(&converged[b]).enumerate() {
                match (ca, cb) {
                    (true, true) => {
                        both += 1;
                        diffs.push(settle[a][i] - settle[b][i]);
                        all.push(settle[a][i] - settle[b][i]);
                    }
                    (true, false) => {
                        only_a += 1;
                        all.push(f64::NEG_INFINITY);
                    }
                    (false, true) => {
                        only_b += 1;
                        all.push(f64::INFINITY);
                    }
                    (false, false) => neither += 1,
                }
            }
            let w = wilcoxon_signed_rank(&diffs);
            let w_all = wilcoxon_signed_rank(&all);
            let settle_all_later = w_all.as_ref().and_then(|w| higher(w, laws[a], laws[b]));
            paired.push(Paired {
                a: laws[a],
                b: laws[b],
                both,
                only_a,
                only_b,
                neither,
                mcnemar_p: mcnemar_exact(only_a, only_b),
                difference: (only_a as f64 - only_b as f64)
                    / ((both + only_a + only_b + neither).max(1)) as f64,
                difference_ci95: stats::tango_interval(
                    only_a,
                    only_b,
                    both + only_a + only_b + neither,
                    Z95,
                ),
                wilcoxon_p: finite(w.as_ref().map(|w| w.p)),
                median_diff_settle_s: finite(w.as_ref().map(|w| w.median_diff)),
                mcnemar_p_holm: f64::NAN,
                wilcoxon_p_holm: None,
                wilcoxon_all_p: w_all.map(|w| w.p).filter(|p| p.is_finite()),
                wilcoxon_all_p_holm: None,
                settle_all_later,
                wilcoxon_final_error_p: None,
                wilcoxon_final_error_p_holm: None,
                median_diff_final_error_px: None,
                final_error_larger: None,
                identical: false,
            });
        }
    }
    let holm = stats::holm(&paired.iter().map(|q| q.mcnemar_p).collect::<Vec<_>>());
    let wilcoxon = stats::holm_defined(&paired.iter().map(|q| q.wilcoxon_p).collect::<Vec<_>>());
    let all = stats::holm_defined(&paired.iter().map(|q| q.wilcoxon_all_p).collect::<Vec<_>>());
    for (q, ((h, w), a)) in paired
        .iter_mut()
        .zip(holm.into_iter().zip(wilcoxon).zip(all))
    {
        q.mcnemar_p_holm = h;
        q.wilcoxon_p_holm = w;
        q.wilcoxon_all_p_holm = a;
    }
    paired
}

/// The law whose values the signed ranks put higher: `a` where W⁺ (the ranks of a − b > 0)
/// is above its mean n(n + 1)/4, `b` below it, neither at it.
fn higher(w: &WilcoxonResult, a: Law, b: Law) -> Option<Law> {
    let mean = (w.n * (w.n + 1)) as f64 / 4.0;
    match w.w_plus.total_cmp(&mean) {
        std::cmp::Ordering::Greater => Some(a),
        std::cmp::Ordering::Less => Some(b),
        std::cmp::Ordering::Equal => None,
    }
}

/// The Wilcoxon test of each pair's final errors (a before b, as [`paired_tests`] orders the
/// pairs), over the trials both laws finish.
fn final_error_tests(columns: &[Vec<f64>]) -> Vec<Option<WilcoxonResult>> {
    let mut out = Vec::new();
    for a in 0..columns.len() {
        for b in a + 1..columns.len() {
            let diffs: Vec<f64> = columns[a]
                .iter()
                .zip(&columns[b])
                .filter(|(x, y)| !x.is_nan() && !y.is_nan())
                .map(|(x, y)| x - y)
                .collect();
            out.push(wilcoxon_signed_rank(&diffs));
        }
    }
    out
}

/// `paired` with the final-error tests written in, Holm-adjusted over the pairs that have one.
fn with_final_error(
    mut paired: Vec<Paired>,
    mut tests: Vec<Option<WilcoxonResult>>,
) -> Vec<Paired> {
    // A table without a final-error column has no tests: none for every pair.
    tests.resize_with(paired.len(), || None);
    let p: Vec<Option<f64>> = tests
        .iter()
        .map(|t| finite(t.as_ref().map(|w| w.p)))
        .collect();
    let holm = stats::holm_defined(&p);
    for ((q, t), (p, h)) in paired.iter_mut().zip(&tests).zip(p.into_iter().zip(holm)) {
        q.wilcoxon_final_error_p = p;
        q.wilcoxon_final_error_p_holm = h;
        q.median_diff_final_error_px = finite(t.as_ref().map(|w| w.median_diff));
        q.final_error_larger = t.as_ref().and_then(|w| higher(w, q.a, q.b));
    }
    paired
}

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
fn same_column(a: &[f64], b: &[f64], precision: Precision, converged: &[bool]) -> bool {
    let (relative, absolute) = precision.identical_tolerances();
    a.len() == b.len()
        && a.iter().zip(b).zip(converged).all(|((x, y), ok)| {
            (precision == Precision::F32 && !ok)
                || (x.is_nan() && y.is_nan())
                || (x - y).abs() <= absolute + relative * x.abs().max(y.abs())
        })
}

/// Reads `n` items from `source` one after the other and hands each to `work` while the next
/// is read (decoding a column and computing on the last one take turns on the cores).
fn overlapped<T: Send>(
    source: &mut dyn Source,
    n: usize,
    read: impl Fn(&mut dyn Source, usize) -> anyhow::Result<T> + Sync,
    mut work: impl FnMut(usize, T) + Send,
) -> anyhow::Result<()> {
    if n == 0 {
        return Ok(());
    }
    let mut next = Some(read(source, 0)?);
    for i in 0..n {
        let item = next.take().expect("read ahead");
        let (_, ahead) = rayon::join(
            || work(i, item),
            || (i + 1 < n).then(|| read(&mut *source, i + 1)),
        );
        next = ahead.transpose()?;
    }
    Ok(())
}

/// A metric column's sort, done where it is read: its order (the columns the sensitivities
/// rank), or the summary of its converged values.
enum Sorted {
    Order(stats::Order),
    Summary(Option<stats::Summary>),
}

/// What [`point_summary`] gives: the point's statistics, the trials it records (the first
/// `record` and each controller's worst, in trial then controller order), and each
/// controller's successes (for the swept keys' margins, which pool the points).
pub struct PointResult {
    pub summary: PointSummary,
    pub selected: Vec<Selected>,
    pub successes: Vec<super::margins::Bits>,
}

/// The statistics of point `p` from the table.
pub fn point_summary(
    source: &mut dyn Source,
    p: u32,
    sweep: &[(crate::keys::SweepKey, f64)],
    record: u32,
    precision: Precision,
    analysis: &crate::config::settings::Settings,
    horizon: &Horizon,
) -> anyhow::Result<PointResult> {
    let schema: Schema = source.schema().clone();
    let laws = schema.controllers.clone();
    let outcomes = read_outcomes(source, p)?;
    let converged: Vec<Vec<bool>> = outcomes
        .outcomes
        .iter()
        .map(|o| o.failure.iter().map(|f| *f == Failure::None).collect())
        .collect();
    let failures: Vec<&[Failure]> = outcomes.outcomes.iter().map(|o| &o.failure[..]).collect();
    let point = Point {
        p,
        laws: &laws,
        converged: &converged,
        failures: &failures,
    };
    let horizons = TrialHorizons::read(source, p, horizon)?;
    let same = same_outcomes(&point, &outcomes, precision);
    let mut by_metric = metric_columns(source, &point, &schema, &horizons, precision, same)?;
    let paired = paired_and_identity(
        std::mem::take(&mut by_metric.paired),
        &laws,
        &by_metric.same,
    );
    let paired = with_final_error(paired, std::mem::take(&mut by_metric.final_error_tests));
    let controllers = controllers(&point, &mut by_metric);
    let selected = recorded(&point, record, &by_metric.worst);
    let drawn = drawn_columns(source, &point, &schema, analysis, by_metric.ranks)?;
    let success_sensitivity = success_odds(&schema, drawn.key_columns, &laws, &converged);

    Ok(PointResult {
        summary: PointSummary {
            sweep: sweep.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
            conditioned: Vec::new(),
            verdict: Some(super::verdict::verdict(&controllers, &paired)),
            controllers,
            paired,
            sensitivity: drawn.sensitivity,
            margins: drawn.margins,
            success_sensitivity,
            sobol: None,
            calibration: drawn.calibration,
            rare: None,
        },
        selected,
        successes: converged
            .iter()
            .map(|c| super::margins::Bits::of(c))
            .collect(),
    })
}

/// What every pass over a point's columns reads: the point, its controllers, and which of
/// each controller's trials converged and how each failed.
struct Point<'a> {
    p: u32,
    laws: &'a [Law],
    converged: &'a [Vec<bool>],
    failures: &'a [&'a [Failure]],
}

/// The outcomes of point `p`, every trial of it: a shard's table, which starts past trial 0,
/// is refused.
fn read_outcomes(source: &mut dyn Source, p: u32) -> anyhow::Result<crate::table::Block> {
    let outcomes = source.read(
        p,
        &Want {
            outcomes: true,
            ..Default::default()
        },
    )?;
    anyhow::ensure!(
        outcomes.first == 0,
        "point {p} of the table starts at trial {}: a shard's table (`laservs merge` joins the shards)",
        outcomes.first
    );
    Ok(outcomes)
}

/// `same[a][b]`: controllers a and b agree on every trial's outcome, the start of the
/// comparison each metric column then continues. On f32 tables how a failed trial failed is
/// not compared, for the reason its metrics are not ([`same_column`]).
fn same_outcomes(
    point: &Point,
    outcomes: &crate::table::Block,
    precision: Precision,
) -> Vec<Vec<bool>> {
    let (converged, failures) = (point.converged, point.failures);
    (0..point.laws.len())
        .map(|a| {
            (0..point.laws.len())
                .map(|b| {
                    converged[a] == converged[b]
                        && outcomes.outcomes[a].converged == outcomes.outcomes[b].converged
                        && (precision == Precision::F32 || failures[a] == failures[b])
                })
                .collect()
        })
        .collect()
}

/// The columns the sensitivities rank, sorted once for both.
fn ranked(m: Metric) -> bool {
    matches!(m, Metric::FinalErrorPx | Metric::SettleTimeS)
}

/// What the paired tests, the worst trials and the sensitivities need of the metrics, taken
/// as each column goes by: no metric column is kept.
struct ByMetric {
    metrics: Vec<IndexMap<Metric, Option<stats::Summary>>>,
    /// Per controller, the ranks of its final error and of its settle time.
    ranks: Vec<[Option<stats::DefinedRanks>; 2]>,
    paired: Vec<Paired>,
    /// Per pair, the Wilcoxon test of the final errors (read before the settle times).
    final_error_tests: Vec<Option<WilcoxonResult>>,
    worst: Vec<Option<usize>>,
    settle_all: Vec<Option<SettleAllTrials>>,
    /// The slow/stalled split: the final error of each `not_converged` trial (taken with the
    /// final-error column), classified when the tail-rate column goes by.
    unconverged: Vec<Vec<(usize, f64)>>,
    split: Vec<Option<NotConvergedSplit>>,
    /// `same[a][b]`: controllers a and b agree on every trial so far ([`same_outcomes`]).
    same: Vec<Vec<bool>>,
}

/// Reads the point's metric columns one after the other, each column's work overlapping the
/// next one's reading.
fn metric_columns(
    source: &mut dyn Source,
    point: &Point,
    schema: &Schema,
    horizons: &TrialHorizons,
    precision: Precision,
    same: Vec<Vec<bool>>,
) -> anyhow::Result<ByMetric> {
    let n = point.laws.len();
    let mut by_metric = ByMetric {
        metrics: vec![IndexMap::new(); n],
        ranks: (0..n).map(|_| [None, None]).collect(),
        paired: Vec::new(),
        final_error_tests: Vec::new(),
        worst: vec![None; n],
        settle_all: vec![None; n],
        unconverged: vec![Vec::new(); n],
        split: vec![None; n],
        same,
    };
    let metric_list = schema.metrics();
    overlapped(
        source,
        metric_list.len(),
        |source, k| sorted_metric(source, point.p, &metric_list, k, point.converged),
        |k, read| by_metric.take(metric_list[k], read, point, horizons, precision),
    )?;
    Ok(by_metric)
}

/// Metric column `k` of every controller, sorted where it is read (alongside the work on the
/// one before): a ranked column's order, another's converged values summarised.
fn sorted_metric(
    source: &mut dyn Source,
    p: u32,
    metric_list: &[Metric],
    k: usize,
    converged: &[Vec<bool>],
) -> anyhow::Result<Vec<(Vec<f64>, Sorted)>> {
    let block = source.read(
        p,
        &Want {
            metrics: vec![metric_list[k]],
            ..Default::default()
        },
    )?;
    Ok(block
        .outcomes
        .into_iter()
        .zip(converged)
        .map(|(o, converged)| {
            let column = o.metrics.into_iter().nth(k).expect("requested");
            let sorted = if ranked(metric_list[k]) {
                Sorted::Order(stats::Order::of(&column))
            } else {
                let mut values: Vec<f64> = column
                    .iter()
                    .zip(converged)
                    .filter(|(v, ok)| **ok && !v.is_nan())
                    .map(|(v, _)| *v)
                    .collect();
                Sorted::Summary(summarize(&mut values))
            };
            (column, sorted)
        })
        .collect())
}

impl ByMetric {
    /// Takes what is needed of metric `m`'s columns, one per controller.
    fn take(
        &mut self,
        m: Metric,
        read: Vec<(Vec<f64>, Sorted)>,
        point: &Point,
        horizons: &TrialHorizons,
        precision: Precision,
    ) {
        let (columns, sorted): (Vec<Vec<f64>>, Vec<Sorted>) = read.into_iter().unzip();
        for ((c, column), sorted) in columns.iter().enumerate().zip(sorted) {
            self.summarise(c, m, column, sorted, &point.converged[c]);
        }
        let n = point.laws.len();
        for a in 0..n {
            for b in a + 1..n {
                self.same[a][b] = self.same[a][b]
                    && same_column(&columns[a], &columns[b], precision, &point.converged[a]);
            }
        }
        match m {
            Metric::SettleTimeS => {
                self.paired = paired_tests(point.laws, point.converged, &columns);
            }
            Metric::FinalErrorPx => self.final_errors(&columns, point),
            Metric::TailRatePerS => self.not_converged_split(&columns, horizons),
            _ => {}
        }
    }

    /// Controller `c`'s quantiles of metric `m` over its converged trials; of a ranked
    /// column, its ranks too (and of the settle time, its quantiles over all trials).
    fn summarise(&mut self, c: usize, m: Metric, column: &[f64], sorted: Sorted, ok: &[bool]) {
        match sorted {
            Sorted::Order(order) => {
                let ordered = stats::Ordered::with_order(column, order);
                let keep: Vec<bool> = column
                    .iter()
                    .zip(ok)
                    .map(|(v, ok)| *ok && !v.is_nan())
                    .collect();
                let sorted = ordered.sorted_within(&keep);
                if m == Metric::SettleTimeS {
                    self.settle_all[c] = Some(SettleAllTrials::of(&sorted, column.len()));
                }
                self.metrics[c].insert(m, stats::summarize_sorted(&sorted));
                self.ranks[c][usize::from(m == Metric::SettleTimeS)] =
                    Some(stats::DefinedRanks::of(&ordered));
            }
            Sorted::Summary(summary) => {
                self.metrics[c].insert(m, summary);
            }
        }
    }

    /// Each controller's worst trial, and the final error of each of its `not_converged`
    /// trials (for the split the tail rate decides).
    fn final_errors(&mut self, columns: &[Vec<f64>], point: &Point) {
        self.final_error_tests = final_error_tests(columns);
        let failures = point.failures;
        self.worst = (0..point.laws.len())
            .map(|c| worst_trial(failures[c], &columns[c]))
            .collect();
        for (c, column) in columns.iter().enumerate() {
            self.unconverged[c] = failures[c]
                .iter()
                .enumerate()
                .filter(|(_, f)| **f == Failure::NotConverged)
                .map(|(i, _)| (i, column[i]))
                .collect();
        }
    }

    /// Each controller's `not_converged` trials split into slow and stalled by their tail
    /// rates (`columns`).
    fn not_converged_split(&mut self, columns: &[Vec<f64>], horizons: &TrialHorizons) {
        for (c, column) in columns.iter().enumerate() {
            let mut s = NotConvergedSplit::default();
            for &(i, e) in &self.unconverged[c] {
                let (tol, horizon_s) = horizons.of(i);
                if NotConvergedSplit::is_slow(e, column[i], tol, horizon_s) {
                    s.slow += 1;
                } else {
                    s.stalled += 1;
                }
            }
            self.split[c] = Some(s);
        }
    }
}

/// The paired tests, each marked with whether its two controllers agree on every trial.
fn paired_and_identity(mut paired: Vec<Paired>, laws: &[Law], same: &[Vec<bool>]) -> Vec<Paired> {
    for q in paired.iter_mut() {
        let index = |l: Law| {
            laws.iter()
                .position(|x| *x == l)
                .expect("a law of the point")
        };
        q.identical = same[index(q.a)][index(q.b)];
    }
    paired
}

/// Each controller's summary: its success rate and failures, with what the metric columns
/// gave of it (taken out of `by_metric`).
fn controllers(point: &Point, by_metric: &mut ByMetric) -> IndexMap<Law, ControllerSummary> {
    let mut controllers = IndexMap::new();
    for (c, law) in point.laws.iter().enumerate() {
        let failures = point.failures[c];
        let n = failures.len() as u64;
        let ok = point.converged[c].iter().filter(|x| **x).count() as u64;
        let (lo, hi) = wilson_interval(ok, n, Z95);
        let mut counts = IndexMap::new();
        for f in Failure::ALL.iter().filter(|f| **f != Failure::None) {
            let count = failures.iter().filter(|x| *x == f).count() as u64;
            if count > 0 {
                counts.insert(*f, count);
            }
        }
        controllers.insert(
            *law,
            ControllerSummary {
                n,
                converged: ok,
                success_rate: if n > 0 { ok as f64 / n as f64 } else { 0.0 },
                success_ci95: [lo, hi],
                failures: counts,
                metrics: std::mem::take(&mut by_metric.metrics[c]),
                settle_all_trials: by_metric.settle_all[c].take(),
                not_converged_split: by_metric.split[c].take(),
            },
        );
    }
    controllers
}

/// The trials to record: each controller's first `record` and its worst, in trial then
/// controller order, each with the reasons it was chosen.
/// `worst` holds one entry per controller.
fn recorded(point: &Point, record: u32, worst: &[Option<usize>]) -> Vec<Selected> {
    let mut chosen: std::collections::BTreeMap<(u32, usize), Vec<&'static str>> =
        Default::default();
    for (c, worst) in worst.iter().enumerate() {
        for trial in 0..record.min(point.failures[c].len() as u32) {
            chosen.entry((trial, c)).or_default().push("first");
        }
        if let Some(w) = *worst {
            chosen.entry((w as u32, c)).or_default().push("worst");
        }
    }
    chosen
        .into_iter()
        .map(|((trial, c), reasons)| Selected {
            point: point.p as usize,
            trial,
            law: point.laws[c],
            reasons,
        })
        .collect()
}

/// What the draw columns give: the sensitivities, the drawn keys' margins, the key columns
/// (kept for the multivariable regression of success) and the calibration diagnostics.
struct Drawn {
    sensitivity: IndexMap<Law, IndexMap<String, Sensitivity>>,
    margins: Vec<super::margins::KeyMargins>,
    key_columns: Vec<(usize, Vec<f64>)>,
    calibration: IndexMap<String, stats::Summary>,
}

impl Drawn {
    fn new(laws: &[Law]) -> Self {
        Drawn {
            sensitivity: laws.iter().map(|l| (*l, IndexMap::new())).collect(),
            margins: Vec::new(),
            key_columns: Vec::new(),
            calibration: IndexMap::new(),
        }
    }
}

/// Reads the point's draw columns one after the other, each column's work overlapping the
/// next one's reading; `ranks` are the metric ranks of [`ByMetric`].
fn drawn_columns(
    source: &mut dyn Source,
    point: &Point,
    schema: &Schema,
    analysis: &crate::config::settings::Settings,
    ranks: Vec<[Option<stats::DefinedRanks>; 2]>,
) -> anyhow::Result<Drawn> {
    let mut drawn = Drawn::new(point.laws);
    // Every column is sorted once; each correlation then ranks its pairs in one pass, and a
    // ranking within the same pairs is reused (a metric's is the same for every draw column
    // that is defined in every trial).
    let mut metric_ranks: Vec<[stats::DefinedRanks; 2]> = ranks
        .into_iter()
        .map(|[f, s]| [f.expect("final error ranked"), s.expect("settle ranked")])
        .collect();
    // A draw column an input of the fits is sorted where it is read (alongside the work on
    // the one before).
    let input = |i: usize| schema.draws[i].kind != crate::table::DrawKind::Output;
    overlapped(
        source,
        schema.draws.len(),
        |source, i| {
            let values = draw_column(source, point.p, i)?;
            let order =
                (input(i) && !values.iter().all(|v| v.is_nan())).then(|| stats::Order::of(&values));
            Ok((values, order))
        },
        |i, (values, order)| {
            let name = &schema.draws[i].name;
            if !input(i) {
                // An output of the trial's preparation, never an input of a fit.
                calibration_diagnostics(&mut drawn.calibration, name, values);
                return;
            }
            let Some(order) = order else {
                // Not defined in any trial.
                return;
            };
            let x = stats::Ordered::with_order(&values, order);
            sensitivities(
                &mut drawn.sensitivity,
                name,
                &x,
                &mut metric_ranks,
                point.laws,
            );
            if !analysis.drawn_fits {
                return;
            }
            drawn.margins.extend(super::margins::drawn(
                analysis,
                name,
                &x,
                point.laws,
                point.converged,
            ));
            if super::margins::key_of_column(name).is_some() {
                drawn.key_columns.push((i, values));
            }
        },
    )?;
    Ok(drawn)
}

/// A diagnostic column's mean and quantiles over the trials where it is defined.
fn calibration_diagnostics(
    calibration: &mut IndexMap<String, stats::Summary>,
    name: &str,
    values: Vec<f64>,
) {
    let mut defined: Vec<f64> = values.into_iter().filter(|v| !v.is_nan()).collect();
    if let Some(q) = stats::summarize(&mut defined) {
        calibration.insert(name.to_owned(), q);
    }
}

/// Each controller's Spearman's ρ of its final error and settle time with draw column `x`.
fn sensitivities(
    sensitivity: &mut IndexMap<Law, IndexMap<String, Sensitivity>>,
    name: &str,
    x: &stats::Ordered,
    metric_ranks: &mut [[stats::DefinedRanks; 2]],
    laws: &[Law],
) {
    let values = x.values();
    let mut x_ranks = stats::RankCache::new(x);
    for (c, law) in laws.iter().enumerate() {
        let mut rho = |m: usize| {
            let y = &mut metric_ranks[c][m];
            let keep = y.defined_with(values);
            let rx = x_ranks.within(&keep);
            finite(stats::spearman_of_ranks(rx, y.within(&keep), &keep))
        };
        let final_error_px = rho(0);
        let settle_time_s = rho(1);
        sensitivity[law].insert(
            name.to_owned(),
            Sensitivity {
                final_error_px,
                settle_time_s,
            },
        );
    }
}

/// Each law's logistic regression of success on the key columns.
fn success_odds(
    schema: &Schema,
    key_columns: Vec<(usize, Vec<f64>)>,
    laws: &[Law],
    converged: &[Vec<bool>],
) -> Option<super::odds::SuccessSensitivity> {
    let columns: Vec<super::odds::Column<'_>> = key_columns
        .into_iter()
        .map(|(i, values)| super::odds::Column {
            name: &schema.draws[i].name,
            values,
        })
        .collect();
    super::odds::success_sensitivity(&columns, laws, converged)
}

fn cell(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "-".into(), |x| format!("{x:.digits$}"))
}

/// A censored quantile as printed: its value, or `> horizon` where it lies beyond; `-` where
/// there is none (a tracking task has no settle time).
fn censored_cell(q: Option<Censored>) -> String {
    match q {
        Some(Censored {
            beyond_horizon: true,
            ..
        }) => "> horizon".into(),
        Some(q) => cell(q.value, 4),
        None => "-".into(),
    }
}

/// What the printed table's all-trial columns are, said under it.
pub const ALL_TRIALS_NOTE: &str = "settle_*_all_s: over every trial, one that did not converge counting as later than the horizon";

/// One controller's row of the printed table; `all`: its settle times over every trial.
fn controller_row(law: Law, c: &ControllerSummary, all: bool) -> Vec<String> {
    let settle = c.metrics.get(&Metric::SettleTimeS).copied().flatten();
    let (p50, p99) = match (&c.settle_all_trials, all) {
        (Some(s), true) => (censored_cell(Some(s.p50)), censored_cell(Some(s.p99))),
        (None, true) => ("-".into(), "-".into()),
        (_, false) => (
            cell(settle.map(|s| s.p50), 4),
            cell(settle.map(|s| s.p99), 4),
        ),
    };
    let final_error = c.metrics.get(&Metric::FinalErrorPx).copied().flatten();
    // The last of the most frequent failures, in failure order (as `max_by_key` picks).
    let top = c
        .failures
        .iter()
        .fold(None::<(&Failure, &u64)>, |best, (f, n)| match best {
            Some((_, m)) if m > n => best,
            _ => Some((f, n)),
        })
        .map_or("-".to_string(), |(k, n)| format!("{} ({n})", k.name()));
    vec![
        law.name().to_string(),
        format!("{}/{}", c.converged, c.n),
        format!(
            "[{}, {}]",
            cell(Some(c.success_ci95[0]), 4),
            cell(Some(c.success_ci95[1]), 4)
        ),
        p50,
        p99,
        cell(final_error.map(|s| s.p99), 4),
        top,
    ]
}

/// The table printed for one point: success rate with its interval, settle time p50 and p99
/// over every trial (as the page shows them: no survivorship bias), p99 final error over the
/// converged trials and the most frequent failure.
pub fn point_table(point: &PointSummary) -> String {
    let sweep = point
        .sweep
        .iter()
        .map(|(k, v)| format!("{k} = {}", serde_json::json!(v)))
        .collect::<Vec<_>>()
        .join(", ");
    let mut out = String::new();
    if !sweep.is_empty() {
        out += &format!("{sweep}\n");
    }
    // Over every trial where the summary has it; a tracking task's settle time is the
    // converged trials' only.
    let all = point
        .controllers
        .values()
        .any(|c| c.settle_all_trials.is_some());
    let (p50, p99) = if all {
        ("settle_p50_all_s", "settle_p99_all_s")
    } else {
        ("settle_p50_s", "settle_p99_s")
    };
    let header = [
        "controller",
        "success",
        "ci95",
        p50,
        p99,
        "final_p99_px",
        "top_failure",
    ];
    let rows: Vec<Vec<String>> = point
        .controllers
        .iter()
        .map(|(law, c)| controller_row(*law, c, all))
        .collect();
    out += &crate::output::text_table(&header, &rows);
    if all {
        out += &format!("{ALL_TRIALS_NOTE}\n");
    }
    out
}

#[cfg(test)]
mod identity_tests {
    use super::{Precision, same_column};

    #[test]
    fn f32_tables_compare_the_converged_trials_only() {
        let a = [0.5, 1.0, f64::NAN];
        let b = [0.5, 1.0, 315.5];
        // The third trial failed: on an f32 table its metrics may part by rounding.
        assert!(same_column(&a, &b, Precision::F32, &[true, true, false]));
        assert!(!same_column(&a, &b, Precision::F64, &[true, true, false]));
        // A converged trial must agree in either precision (1e-2 relative on f32).
        let c = [0.5, 1.1, f64::NAN];
        assert!(!same_column(&a, &c, Precision::F32, &[true, true, false]));
        assert!(same_column(
            &a,
            &[0.5, 1.005, 2.0],
            Precision::F32,
            &[true, true, false]
        ));
    }
}

#[cfg(test)]
mod settle_tests {
    use super::{Censored, SettleAllTrials};

    fn value(v: f64) -> Censored {
        Censored {
            value: Some(v),
            beyond_horizon: false,
        }
    }

    const BEYOND: Censored = Censored {
        value: None,
        beyond_horizon: true,
    };

    #[test]
    fn quantiles_over_all_trials_by_hand() {
        // Five trials, three settled: [0.2, 0.4, 0.6, >H, >H]. Definition 7: h = 4q; the median
        // is the third value, 0.6; p90 (h = 3.6) lies between two unsettled trials.
        let s = SettleAllTrials::of(&[0.2, 0.4, 0.6], 5);
        assert_eq!((s.n, s.settled), (5, 3));
        assert_eq!(s.p50, value(0.6));
        assert_eq!((s.p90, s.p99), (BEYOND, BEYOND));
        // Six trials, three settled: h = 2.5 for the median interpolates 0.6 with >H.
        assert_eq!(SettleAllTrials::of(&[0.2, 0.4, 0.6], 6).p50, BEYOND);
        // All settled: p90 at h = 1.8 is 0.4 + 0.8 × (0.6 − 0.4) = 0.56.
        let all = SettleAllTrials::of(&[0.2, 0.4, 0.6], 3);
        assert!((all.p90.value.unwrap() - 0.56).abs() < 1e-15);
        // No trial: no quantile, and none beyond the horizon.
        let none = SettleAllTrials::of(&[], 0);
        assert_eq!(
            none.p50,
            Censored {
                value: None,
                beyond_horizon: false
            }
        );
    }
}

#[cfg(test)]
mod final_error_tests {
    use super::*;

    #[test]
    fn final_errors_pair_the_trials_both_finish_and_say_which_is_larger() {
        // Trial 2 failed for a, trial 3 for b: the test sees trials 0, 1 and 4, a − b =
        // 1, 2, −0.5. Ranks of |d|: 0.5 → 1, 1 → 2, 2 → 3; W⁺ = 5 > n(n + 1)/4 = 3: a larger.
        let a = vec![1.0, 2.5, f64::NAN, 4.0, 0.5];
        let b = vec![0.0, 0.5, 3.0, f64::NAN, 1.0];
        let tests = final_error_tests(&[a.clone(), b.clone()]);
        let w = tests[0].as_ref().unwrap();
        assert_eq!((w.n, w.w_plus), (3, 5.0));
        assert_eq!(higher(w, Law::Standard, Law::Epipolar), Some(Law::Standard));
        let swapped = final_error_tests(&[b, a]);
        let w = swapped[0].as_ref().unwrap();
        assert_eq!(higher(w, Law::Standard, Law::Epipolar), Some(Law::Epipolar));
        // Balanced ranks say neither: d = 1, −1.
        let w = wilcoxon_signed_rank(&[1.0, -1.0]).unwrap();
        assert_eq!(higher(&w, Law::Standard, Law::Epipolar), None);
    }
}
