//! What each test measures, from a campaign's summary and trial table or from the nominal
//! run's trajectories. Every function returns a [`Measured`]; the decision is
//! [`super::criterion::outcome`]'s.

use super::criterion::{
    At, GPU_IDENTICAL_RELATIVE, Measured, PairedOn, Statistic, identical_within,
};
use crate::cpu::metrics::distance_to_segment;
use crate::cpu::trial::StepRecord;
use crate::model::Law;
use crate::schema::summary::{PointSummary, Summary};
use crate::table::{Outcomes, Want};
use anyhow::{anyhow, bail};
use std::path::Path;

/// The index of the one point of `summary` whose sweep values include every `(key, value)` of
/// `at` (an empty `at` names the only point of an unswept campaign).
pub fn point_index(summary: &Summary, at: &At) -> anyhow::Result<usize> {
    let matches = |p: &PointSummary| {
        at.iter()
            .all(|(k, v)| p.sweep.get(k).is_some_and(|x| x == v))
    };
    let found: Vec<usize> = (0..summary.points.len())
        .filter(|&i| matches(&summary.points[i]))
        .collect();
    match found.as_slice() {
        [i] => Ok(*i),
        [] => bail!("{}: no sweep point has {at:?}", summary.name),
        _ => bail!(
            "{}: {} sweep points have {at:?}; name one",
            summary.name,
            found.len()
        ),
    }
}

/// Reads `law`'s outcomes and every metric at point `p` of the table in `dir`.
fn outcomes(dir: &Path, p: usize, law: Law) -> anyhow::Result<Outcomes> {
    let mut source = crate::table::open(dir)?;
    let schema = source.schema().clone();
    let c = schema
        .controller_index(law.name())
        .ok_or_else(|| anyhow!("{}: the table has no controller {law}", dir.display()))?;
    let want = Want {
        outcomes: true,
        metrics: schema.metrics(),
        ..Default::default()
    };
    let mut block = source.read(p as u32, &want)?;
    Ok(block.outcomes.swap_remove(c))
}

/// The trials whose rows differ between `a` and `b`: outcome, failure, or any metric, bitwise
/// (`relative = 0`) or within `relative`.
pub fn changed_rows(a: &Outcomes, b: &Outcomes, relative: f64) -> u64 {
    let n = a.converged.len().min(b.converged.len());
    (0..n)
        .filter(|&i| {
            a.converged[i] != b.converged[i]
                || a.failure[i] != b.failure[i]
                || a.metrics
                    .iter()
                    .zip(&b.metrics)
                    .any(|(x, y)| !identical_within(x[i], y[i], relative))
        })
        .count() as u64
}

/// The rounding within which a backend's rows count as identical.
pub fn identity_tolerance(backend: &str) -> f64 {
    if backend == "cpu" {
        0.0
    } else {
        GPU_IDENTICAL_RELATIVE
    }
}

pub fn identical(
    dir: &Path,
    summary: &Summary,
    law: Law,
    from: &At,
    to: &At,
) -> anyhow::Result<Measured> {
    let a = outcomes(dir, point_index(summary, from)?, law)?;
    let b = outcomes(dir, point_index(summary, to)?, law)?;
    anyhow::ensure!(
        a.converged.len() == b.converged.len(),
        "{}: the two points have different trial counts",
        summary.name
    );
    Ok(Measured {
        trials: Some(a.converged.len() as u64),
        changed: Some(changed_rows(&a, &b, identity_tolerance(&summary.backend))),
        ..Default::default()
    })
}

/// A campaign's report as the tests read it: its directory (the table) and its summary.
#[derive(Clone, Copy)]
pub struct Results<'a> {
    pub dir: &'a Path,
    pub summary: &'a Summary,
}

/// `better` (in `a`) against `worse` (in `b`, the same campaign or one with the same trials) at
/// the point `at` of each.
pub fn paired(
    a: Results,
    b: Results,
    at: &At,
    better: Law,
    worse: Law,
    on: PairedOn,
) -> anyhow::Result<Measured> {
    let (pa, pb) = (point_index(a.summary, at)?, point_index(b.summary, at)?);
    let same = std::ptr::eq(a.summary, b.summary);
    match on {
        PairedOn::Success if same => {
            let point = &a.summary.points[pa];
            let pair = point
                .paired
                .iter()
                .find(|q| (q.a, q.b) == (better, worse) || (q.a, q.b) == (worse, better))
                .ok_or_else(|| anyhow!("{}: no pair {better}, {worse}", a.summary.name))?;
            // The pair stores a − b.
            let flip = pair.a != better;
            let n = pair.both + pair.only_a + pair.only_b + pair.neither;
            Ok(Measured {
                trials: Some(n),
                value: Some(
                    if flip {
                        -pair.difference
                    } else {
                        pair.difference
                    } + 0.0,
                ),
                ci95: pair
                    .difference_ci95
                    .map(|[lo, hi]| if flip { [-hi, -lo] } else { [lo, hi] }),
                p: Some(pair.mcnemar_p),
                identical: Some(pair.identical),
                ..Default::default()
            })
        }
        PairedOn::Success => {
            // Across campaigns: the discordant trials from the two tables.
            let x = outcomes(a.dir, pa, better)?.converged;
            let y = outcomes(b.dir, pb, worse)?.converged;
            anyhow::ensure!(
                x.len() == y.len(),
                "the two campaigns have different trial counts"
            );
            let only_a = x.iter().zip(&y).filter(|(u, v)| **u && !**v).count() as u64;
            let only_b = x.iter().zip(&y).filter(|(u, v)| !**u && **v).count() as u64;
            let n = x.len() as u64;
            Ok(Measured {
                trials: Some(n),
                value: Some((only_a as f64 - only_b as f64) / n as f64),
                ci95: crate::stats::tango_interval(only_a, only_b, n, crate::stats::Z95),
                p: Some(crate::stats::mcnemar_exact(only_a, only_b)),
                identical: Some(x == y),
                ..Default::default()
            })
        }
        PairedOn::Metric {
            metric,
            lower_is_better,
        } => {
            let column = |r: Results, p: usize, law: Law| -> anyhow::Result<Vec<f64>> {
                let schema = crate::table::open(r.dir)?.schema().clone();
                Ok(outcomes(r.dir, p, law)?.metric(&schema, metric).to_vec())
            };
            let (x, y) = (column(a, pa, better)?, column(b, pb, worse)?);
            anyhow::ensure!(
                x.len() == y.len(),
                "the two campaigns have different trial counts"
            );
            let diffs: Vec<f64> = x
                .iter()
                .zip(&y)
                .filter(|(u, v)| u.is_finite() && v.is_finite())
                .map(|(u, v)| u - v)
                .collect();
            let w = crate::stats::wilcoxon_signed_rank(&diffs);
            let median = w.as_ref().map_or(0.0, |w| w.median_diff);
            Ok(Measured {
                trials: Some(diffs.len() as u64),
                value: Some(if lower_is_better { -median } else { median } + 0.0),
                p: w.map(|w| w.p),
                ..Default::default()
            })
        }
    }
}

/// `law`'s operations over `than`'s ([`super::operations`]).
pub fn operation_ratio(
    counts: &std::collections::HashMap<Law, u64>,
    law: Law,
    than: Law,
) -> anyhow::Result<Measured> {
    let (a, b) = (counts[&law], counts[&than]);
    Ok(Measured {
        value: Some(a as f64 / b as f64),
        operations: Some([a, b]),
        ..Default::default()
    })
}

pub fn success_rate(summary: &Summary, at: &At, law: Law) -> anyhow::Result<Measured> {
    let p = point_index(summary, at)?;
    let c = summary.points[p]
        .controllers
        .get(&law)
        .ok_or_else(|| anyhow!("{}: no controller {law}", summary.name))?;
    Ok(Measured {
        trials: Some(c.n),
        value: Some(c.success_rate),
        ci95: Some(c.success_ci95),
        ..Default::default()
    })
}

/// The least-squares line of ln e_k against t_k over the decay: the steps until the error
/// first reaches `tolerance_px` (that step included), or every step of the run. Returns
/// (−slope, R²); `None` with fewer than three steps.
pub fn decay_fit(steps: &[StepRecord], tolerance_px: f64) -> Option<(f64, f64)> {
    let end = steps
        .iter()
        .position(|s| s.error_px <= tolerance_px)
        .map_or(steps.len(), |k| k + 1);
    let points: Vec<(f64, f64)> = steps[..end]
        .iter()
        .filter(|s| s.error_px > 0.0)
        .map(|s| (s.t, s.error_px.ln()))
        .collect();
    if points.len() < 3 {
        return None;
    }
    let n = points.len() as f64;
    let (mt, my) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), (t, y)| (a + t / n, b + y / n));
    let (mut stt, mut sty, mut syy) = (0.0, 0.0, 0.0);
    for (t, y) in &points {
        stt += (t - mt) * (t - mt);
        sty += (t - mt) * (y - my);
        syy += (y - my) * (y - my);
    }
    let slope = sty / stt;
    let r2 = if syy > 0.0 {
        sty * sty / (stt * syy)
    } else {
        1.0
    };
    Some((-slope, r2))
}

/// The largest distance of camera `camera`'s true spot from the segment joining its first
/// pixel to its given target; `None` when the run failed (a failed run has no straightness, as
/// the metric) or the camera does not see every step.
pub fn straightness(steps: &[StepRecord], camera: usize, failed: bool) -> Option<f64> {
    if failed {
        return None;
    }
    let first = steps.first()?;
    let (a, b) = (first.p_true[camera]?, first.p_target[camera]?);
    steps.iter().try_fold(0.0_f64, |worst, s| {
        let p = s.p_true[camera]?;
        Some(worst.max(distance_to_segment(p, a, b)))
    })
}

/// A statistic of the nominal run of one law.
pub fn nominal(
    statistic: Statistic,
    steps: &[StepRecord],
    failed: bool,
    tolerance_px: f64,
) -> anyhow::Result<Measured> {
    let value = match statistic {
        Statistic::DecayRatePerS => decay_fit(steps, tolerance_px).map(|f| f.0),
        Statistic::DecayR2 => decay_fit(steps, tolerance_px).map(|f| f.1),
        Statistic::StraightnessPx { camera } => straightness(steps, camera, failed),
        Statistic::SuccessRate | Statistic::OperationRatio { .. } => {
            bail!("the nominal run has no {statistic:?}")
        }
    };
    Ok(Measured {
        trials: Some(1),
        value: Some(value.unwrap_or(f64::NAN)),
        ..Default::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Failure;
    use nalgebra::{Vector2, Vector3};

    fn step(k: u32, t: f64, e: f64, p0: [f64; 2], target: [f64; 2]) -> StepRecord {
        StepRecord {
            k,
            t,
            error_px: e,
            error_mm: 0.0,
            p_true: [Some(Vector2::new(p0[0], p0[1])), None],
            p_meas: [None, None],
            p_target: [Some(Vector2::new(target[0], target[1])), None],
            z: Vector3::z(),
            omega: None,
        }
    }

    #[test]
    fn an_exact_exponential_fits_with_its_rate_and_r2_one() {
        // e = 100 exp(-7 t), sampled every 10 ms until it is under 0.5 px (t = ln 200 / 7 =
        // 0.757 s): the first sample under it closes the window.
        let steps: Vec<StepRecord> = (0..200)
            .map(|k| {
                let t = 0.01 * f64::from(k);
                step(k, t, 100.0 * (-7.0 * t).exp(), [0.0, 0.0], [1.0, 0.0])
            })
            .collect();
        let (rate, r2) = decay_fit(&steps, 0.5).unwrap();
        assert!((rate - 7.0).abs() < 1e-9, "{rate}");
        assert!((r2 - 1.0).abs() < 1e-12, "{r2}");
        // A growing error has a negative rate.
        let growing: Vec<StepRecord> = (0..50)
            .map(|k| {
                let t = 0.01 * f64::from(k);
                step(k, t, (3.0 * t).exp(), [0.0, 0.0], [1.0, 0.0])
            })
            .collect();
        assert!((decay_fit(&growing, 0.5).unwrap().0 + 3.0).abs() < 1e-9);
        // An error that halves once and stays: a poor line. By hand, ln e is a step at t = 5
        // over t = 0 … 9: Σ(t − 4.5)(I − 0.5) = 12.5, Σ(t − 4.5)² = 82.5, Σ(I − 0.5)² = 2.5,
        // so R² = 12.5² / (82.5 · 2.5) = 25/33.
        let stepwise: Vec<StepRecord> = (0..10)
            .map(|k| {
                step(
                    k,
                    f64::from(k),
                    if k < 5 { 100.0 } else { 50.0 },
                    [0.0; 2],
                    [1.0, 0.0],
                )
            })
            .collect();
        let (_, r2) = decay_fit(&stepwise, 0.5).unwrap();
        assert!((r2 - 25.0 / 33.0).abs() < 1e-12, "{r2}");
    }

    #[test]
    fn straightness_is_the_largest_distance_from_the_segment() {
        // From (0, 0) to the target (10, 0); the path passes (5, 0.3) and (12, 0) (beyond
        // the target: 2 px from its end).
        let steps = vec![
            step(0, 0.0, 10.0, [0.0, 0.0], [10.0, 0.0]),
            step(1, 0.1, 5.0, [5.0, 0.3], [10.0, 0.0]),
            step(2, 0.2, 2.0, [12.0, 0.0], [10.0, 0.0]),
        ];
        assert!((straightness(&steps, 0, false).unwrap() - 2.0).abs() < 1e-12);
        assert_eq!(straightness(&steps[..2], 0, true), None);
        assert!((straightness(&steps[..2], 0, false).unwrap() - 0.3).abs() < 1e-12);
        assert_eq!(straightness(&steps, 1, false), None, "camera 1 absent");
    }

    #[test]
    fn one_changed_bit_in_one_metric_makes_a_changed_row() {
        let rows = Outcomes {
            converged: vec![true, false],
            failure: vec![Failure::None, Failure::NotConverged],
            metrics: vec![vec![0.25, 1.5], vec![f64::NAN, 3.0]],
        };
        assert_eq!(changed_rows(&rows, &rows.clone(), 0.0), 0);
        let mut other = rows.clone();
        other.metrics[1][1] = f64::from_bits(3.0f64.to_bits() + 1);
        assert_eq!(changed_rows(&rows, &other, 0.0), 1);
        assert_eq!(changed_rows(&rows, &other, GPU_IDENTICAL_RELATIVE), 0);
        let mut failed = rows.clone();
        failed.failure[1] = Failure::Diverged;
        assert_eq!(changed_rows(&rows, &failed, GPU_IDENTICAL_RELATIVE), 1);
        let mut appeared = rows.clone();
        appeared.metrics[1][0] = 0.0;
        assert_eq!(changed_rows(&rows, &appeared, GPU_IDENTICAL_RELATIVE), 1);
    }
}
