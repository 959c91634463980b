//! `summary.json`, typed: written and read by the same structs. Each point's statistics are
//! computed from the trial table ([`crate::table::Source`]), a few columns at a time: success
//! rates with Wilson intervals, metric quantiles over converged trials, paired tests between
//! controllers (McNemar on success, Wilcoxon on settle time), Spearman sensitivities to each
//! drawn parameter, and the trials to record (each controller's worst).

use super::horizon::Horizon;
use super::margins::Bits;
pub use super::metric_pass::Precision;
use super::metric_pass::{MetricPass, MetricStatistics, Outcomes, Spill};
use super::record::Selected;
use super::sensitivity::Ranking;
use crate::model::{Failure, Law, Metric};
pub use crate::schema::summary::{
    Adapter, Censored, ControllerSummary, NotConvergedSplit, Paired, PointSummary, RecordedTrial,
    RunInfo, SLOW_WITHIN_HORIZONS, Sensitivity, SettleAllTrials, Stages, Summary,
};
use crate::stats::{self, WilcoxonResult, Z95, mcnemar_exact, wilson_interval};
use crate::table::spill::Tape;
use crate::table::{Schema, Source};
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
        let q = |q: f64| stats::quantile_sorted(&all, q).unwrap_or(f64::NAN);
        let over = (n > 0).then(|| [q(0.5), q(0.9), q(0.99)]);
        SettleAllTrials::of_quantiles(n as u64, settled_sorted.len() as u64, over)
    }

    /// From the 0.5, 0.9 and 0.99 quantiles over all `n` trials (`None` for no trial), of which
    /// `settled` converged: an infinite quantile lies beyond the horizon.
    pub fn of_quantiles(n: u64, settled: u64, over: Option<[f64; 3]>) -> SettleAllTrials {
        let q = |i: usize| match over.map(|o| o[i]) {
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
            n,
            settled,
            p50: q(0),
            p90: q(1),
            p99: q(2),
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

/// McNemar's and Wilcoxon's tests for every pair of controllers (a before b), from the metric
/// pass's counts (both, only a, only b, neither converged) and settle-time tests (over the
/// trials both converged, over every trial).
fn paired_tests(laws: &[Law], tests: Vec<super::metric_pass::PairTests>) -> Vec<Paired> {
    let pairs = (0..laws.len()).flat_map(|a| (a + 1..laws.len()).map(move |b| (a, b)));
    let mut paired = Vec::new();
    for ((a, b), (counts, [w, w_all])) in pairs.zip(tests) {
        let [both, only_a, only_b, neither] = counts;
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

/// What [`point_summary`] gives: the point's statistics, the trials it records (the first
/// `record` and each controller's worst, in trial then controller order), and each
/// controller's successes (for the swept keys' margins, which pool the points).
pub struct PointResult {
    pub summary: PointSummary,
    pub selected: Vec<Selected>,
    pub successes: Vec<super::margins::Bits>,
}

/// What a point's statistics are computed with, besides its table.
pub struct Context<'a> {
    /// The first trials of each controller to record.
    pub record: u32,
    pub precision: Precision,
    pub analysis: &'a crate::config::settings::Settings,
    pub horizon: &'a Horizon,
    pub spill: &'a Spill,
    /// The statistics' stages, one step each.
    pub progress: &'a indicatif::ProgressBar,
}

/// The statistics of point `p` (at `sweep`) from the table.
pub fn point_summary(
    source: &mut dyn Source,
    p: u32,
    sweep: &[(crate::keys::SweepKey, f64)],
    context: &Context,
) -> anyhow::Result<PointResult> {
    let Context {
        record,
        precision,
        analysis,
        horizon,
        spill,
        progress,
    } = *context;
    progress.set_message(format!("point {p}: the metrics"));
    let schema: Schema = source.schema().clone();
    let laws = schema.controllers.clone();
    let pass = MetricPass::new(&schema, horizon, precision, spill);
    let mut by_metric = super::metric_pass::metric_statistics(source, p, pass)?;
    let mut outcomes = std::mem::take(&mut by_metric.outcomes);
    // One copy of the successes: taken out of the outcomes, which still count the trials.
    let converged: Vec<Bits> = outcomes
        .iter_mut()
        .map(|o| std::mem::take(&mut o.converged))
        .collect();
    let point = Point {
        p,
        laws: &laws,
        converged: &converged,
        outcomes: &outcomes,
    };
    let tests = by_metric.paired.take().unwrap_or_default();
    let paired = paired_and_identity(paired_tests(&laws, tests), &laws, &by_metric.same);
    let paired = with_final_error(paired, std::mem::take(&mut by_metric.final_error_tests));
    let controllers = controllers(&point, &mut by_metric);
    let selected = recorded(&point, record, &by_metric.worst);
    let rankings = std::mem::take(&mut by_metric.ranks);
    progress.inc(1);
    let drawn = drawn_columns(
        source,
        &point,
        &schema,
        analysis,
        rankings,
        (spill, progress),
    )?;
    progress.set_message(format!("point {p}: the regression of success"));
    let success_sensitivity =
        super::odds::success_sensitivity(drawn.key_columns, &laws, &converged, spill)?;
    progress.inc(1);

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
        successes: converged,
    })
}

/// What every pass over a point's columns reads: the point, its controllers, and which of
/// each controller's trials converged and how each failed.
struct Point<'a> {
    p: u32,
    laws: &'a [Law],
    converged: &'a [Bits],
    outcomes: &'a [Outcomes],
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
fn controllers(
    point: &Point,
    by_metric: &mut MetricStatistics,
) -> IndexMap<Law, ControllerSummary> {
    let mut controllers = IndexMap::new();
    for (c, law) in point.laws.iter().enumerate() {
        let outcomes = &point.outcomes[c];
        let n = outcomes.trials();
        let ok = point.converged[c].count();
        let (lo, hi) = wilson_interval(ok, n, Z95);
        let mut counts = IndexMap::new();
        for (f, count) in Failure::ALL.iter().zip(outcomes.failures) {
            if *f != Failure::None && count > 0 {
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
        for trial in 0..record.min(point.outcomes[c].trials() as u32) {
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
    key_columns: Vec<super::odds::KeyColumn>,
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

/// The point's draw columns one after the other: an input's sensitivities (from the
/// metrics' `rankings`) and fits, a diagnostic's summary; the key columns' values, for the
/// regression of success.
fn drawn_columns(
    source: &mut dyn Source,
    point: &Point,
    schema: &Schema,
    analysis: &crate::config::settings::Settings,
    mut rankings: Vec<Ranking>,
    (spill, progress): (&Spill, &indicatif::ProgressBar),
) -> anyhow::Result<Drawn> {
    let mut drawn = Drawn::new(point.laws);
    let fitted = |d: &crate::table::DrawColumn| {
        analysis.drawn_fits
            && d.kind != crate::table::DrawKind::Output
            && super::margins::key_of_column(&d.name).is_some()
    };
    // The budget: a quarter for the column's sort with the rankings, a quarter for its fits,
    // an eighth for the rankings' tapes and an eighth for the key columns' values.
    let keys = schema.draws.iter().filter(|d| fitted(d)).count().max(1);
    for (i, d) in schema.draws.iter().enumerate() {
        let name = &d.name;
        progress.set_message(format!("point {}: {name}", point.p));
        progress.inc(1);
        if d.kind == crate::table::DrawKind::Output {
            // An output of the trial's preparation, never an input of a fit.
            if let Some(q) = defined_summary(source, point.p, i, spill)? {
                drawn.calibration.insert(name.to_owned(), q);
            }
            continue;
        }
        let share = spill.bytes / 8 / if fitted(d) { keys } else { 1 };
        let mut values = Tape::new(&spill.dir, share);
        let fits = fitted(d).then_some(analysis);
        let (rho, margins) = column(source, point, i, &mut rankings, &mut values, fits, spill)?;
        let Some(rho) = rho else {
            // Not defined in any trial.
            continue;
        };
        for (c, law) in point.laws.iter().enumerate() {
            drawn.sensitivity[law].insert(
                name.to_owned(),
                Sensitivity {
                    final_error_px: finite(rho[2 * c]),
                    settle_time_s: finite(rho[2 * c + 1]),
                },
            );
        }
        if fitted(d) {
            drawn.margins.extend(margins);
            drawn.key_columns.push(super::odds::KeyColumn {
                name: name.to_owned(),
                values,
            });
        }
    }
    Ok(drawn)
}

/// An input column's ρ per ranking (`None` when it is defined in no trial) and its margins.
type ColumnResult = (Option<Vec<Option<f64>>>, Option<super::margins::KeyMargins>);

/// Draw column `i` read once: its values onto `values`, sorted with the `rankings` for the
/// sensitivities, and, given the `fits` settings, with each trial's successes for its
/// margins; the sort and the fits then run side by side.
fn column(
    source: &mut dyn Source,
    point: &Point,
    i: usize,
    rankings: &mut [Ranking],
    values: &mut Tape<f64>,
    fits: Option<&crate::config::settings::Settings>,
    spill: &Spill,
) -> anyhow::Result<ColumnResult> {
    let name = source.schema().draws[i].name.clone();
    let n: Vec<u64> = rankings.iter().map(Ranking::len).collect();
    let quarter = Spill {
        dir: spill.dir.clone(),
        bytes: spill.bytes / 4,
    };
    let mut margins = fits.and_then(|a| super::margins::DrawnColumn::new(a, &name, &quarter));
    let mut sort = super::sensitivity::column_sort(rankings, spill, spill.bytes / 4)?;
    let want = crate::table::Want {
        draws: vec![i],
        ..Default::default()
    };
    source.for_each_block(point.p, &want, &mut |block| {
        for (j, x) in block.draws[i].numbers().into_iter().enumerate() {
            sort.push(x)?;
            values.push(x)?;
            if let Some(m) = margins.as_mut() {
                let t = block.first as usize + j;
                let successes = point
                    .converged
                    .iter()
                    .enumerate()
                    .fold(0u8, |bits, (c, s)| bits | u8::from(s.get(t)) << c);
                m.push(x, successes)?;
            }
        }
        Ok(())
    })?;
    let (sums, fitted) = rayon::join(
        || sort.finish(&n),
        || {
            let (Some(m), Some(a)) = (margins, fits) else {
                return Ok(None);
            };
            m.margins(a, &name, point.laws, point.converged, &quarter)
        },
    );
    let Some(sums) = sums? else {
        return Ok((None, None));
    };
    let rho = super::sensitivity::rhos(sums, rankings, values, spill)?;
    Ok((Some(rho), fitted?))
}

/// Draw column `i`'s mean and quantiles over the trials of point `p` where it is defined.
fn defined_summary(
    source: &mut dyn Source,
    p: u32,
    i: usize,
    spill: &Spill,
) -> anyhow::Result<Option<stats::Summary>> {
    let mut sorter = crate::table::spill::SpillSorter::new(&spill.dir, spill.bytes);
    let want = crate::table::Want {
        draws: vec![i],
        ..Default::default()
    };
    source.for_each_block(p, &want, &mut |block| {
        for v in block.draws[i].numbers() {
            if !v.is_nan() {
                sorter.push(v)?;
            }
        }
        Ok(())
    })?;
    crate::table::spill::summarize_spilled(sorter)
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
    use super::super::metric_pass::{Precision, same_column};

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
    use crate::stats::wilcoxon_signed_rank;

    #[test]
    fn final_errors_pair_the_trials_both_finish_and_say_which_is_larger() {
        // Trial 2 failed for a, trial 3 for b: the test sees trials 0, 1 and 4, a − b =
        // 1, 2, −0.5. Ranks of |d|: 0.5 → 1, 1 → 2, 2 → 3; W⁺ = 5 > n(n + 1)/4 = 3: a larger.
        let a = vec![1.0, 2.5, f64::NAN, 4.0, 0.5];
        let b = vec![0.0, 0.5, 3.0, f64::NAN, 1.0];
        let tests = |a: &[f64], b: &[f64]| {
            let diffs: Vec<f64> = super::super::metric_pass::final_error_diffs(a, b).collect();
            wilcoxon_signed_rank(&diffs)
        };
        let w = tests(&a, &b);
        let w = w.as_ref().unwrap();
        assert_eq!((w.n, w.w_plus), (3, 5.0));
        assert_eq!(higher(w, Law::Standard, Law::Epipolar), Some(Law::Standard));
        let swapped = tests(&b, &a);
        let w = swapped.as_ref().unwrap();
        assert_eq!(higher(w, Law::Standard, Law::Epipolar), Some(Law::Epipolar));
        // Balanced ranks say neither: d = 1, −1.
        let w = wilcoxon_signed_rank(&[1.0, -1.0]).unwrap();
        assert_eq!(higher(&w, Law::Standard, Law::Epipolar), None);
    }
}
