//! Importance sampling for small failure probabilities: `P(G(u) > 1)` for independent standard
//! normal inputs `u`, from draws of a Gaussian proposal N(μ, I) whose mean is fitted by
//! cross-entropy (Rubinstein & Kroese 2004): each round draws from the current proposal, takes
//! its `1 − p0` quantile of G as a threshold (at most 1), and moves μ to the weighted mean of
//! the draws above it; once the threshold is 1, a final sample from N(μ, I) makes the estimate.
//! Blocks of redrawn inputs (labels, `Space::redrawn`) keep their prior.
//!
//! The estimate is Σ w 1{G > 1} / N over the final sample, its variance the sample variance of
//! w 1{G > 1} over N; the failures' effective sample size (Σw)²/Σw² says whether few draws
//! carry it. A NaN G (a point outside the admissible set) counts as no failure: the estimate is
//! then P(fails and admissible), which the caller divides by P(admissible).

use super::subset::{
    FailureEstimate, Level, Space, Stream, SubsetError, SubsetSettings, lognormal_interval,
};

/// ln of the density ratio prior / proposal at `x`: −μ·x + |μ|²/2.
fn log_weight(mu: &[f64], x: &[f64]) -> f64 {
    mu.iter().zip(x).map(|(m, v)| -m * v + 0.5 * m * m).sum()
}

/// `n` draws of N(μ, I), their values of G and weights.
type Round = (Vec<Vec<f64>>, Vec<f64>, Vec<f64>);

fn round<E>(
    mu: &[f64],
    n: usize,
    g: &mut impl FnMut(&[Vec<f64>]) -> Result<Vec<f64>, E>,
    rng: &mut Stream,
) -> Result<Round, SubsetError<E>> {
    let xs: Vec<Vec<f64>> = (0..n)
        .map(|_| mu.iter().map(|m| m + rng.normal()).collect())
        .collect();
    let ys = g(&xs).map_err(SubsetError::Evaluate)?;
    let ws = xs.iter().map(|x| log_weight(mu, x).exp()).collect();
    Ok((xs, ys, ws))
}

/// The weighted mean of the draws above `threshold`, the redrawn blocks left at 0.
fn elite_mean(space: &Space, (xs, ys, ws): &Round, threshold: f64) -> Vec<f64> {
    let mut mu = vec![0.0; space.dim];
    let mut total = 0.0;
    for ((x, y), w) in xs.iter().zip(ys).zip(ws) {
        if *y >= threshold {
            total += w;
            for (m, v) in mu.iter_mut().zip(x) {
                *m += w * v;
            }
        }
    }
    for (j, m) in mu.iter_mut().enumerate() {
        let label = space.redrawn.iter().any(|b| b.contains(&j));
        *m = if label || total <= 0.0 {
            0.0
        } else {
            *m / total
        };
    }
    mu
}

/// The `1 − p0` quantile of the admissible values (NaN last).
fn upper_quantile(ys: &[f64], p0: f64) -> f64 {
    let mut v: Vec<f64> = ys.iter().copied().filter(|y| !y.is_nan()).collect();
    v.sort_by(|a, b| b.total_cmp(a));
    let k = ((p0 * v.len() as f64).ceil() as usize).clamp(1, v.len().max(1));
    v.get(k - 1).copied().unwrap_or(f64::NAN)
}

/// P(G > 1) by cross-entropy importance sampling; `s.per_level` draws per round,
/// `s.max_levels` rounds at most before the final sample.
pub fn importance_sampling<E>(
    space: &Space,
    mut g: impl FnMut(&[Vec<f64>]) -> Result<Vec<f64>, E>,
    s: SubsetSettings,
    seed: u64,
) -> Result<FailureEstimate, SubsetError<E>> {
    let n = s.per_level.max(2);
    let mut rng = Stream::new(seed, 1);
    let mut mu = vec![0.0; space.dim];
    let mut levels = Vec::new();
    let mut reached = false;
    for _ in 0..s.max_levels.max(1) {
        let r = round(&mu, n, &mut g, &mut rng)?;
        let threshold = upper_quantile(&r.1, s.p0).min(1.0);
        if threshold.is_nan() {
            return Err(SubsetError::Inadmissible { rounds: 1 });
        }
        let above = r.1.iter().filter(|&&y| y >= threshold).count();
        levels.push(Level {
            threshold,
            p: above as f64 / n as f64,
            gamma: 0.0,
            acceptance: 1.0,
            evaluations: n as u64,
        });
        mu = elite_mean(space, &r, threshold);
        if threshold >= 1.0 {
            reached = true;
            break;
        }
    }
    let last = round(&mu, n, &mut g, &mut rng)?;
    Ok(estimate(space, mu, levels, last, reached, n))
}

fn estimate(
    space: &Space,
    mu: Vec<f64>,
    mut levels: Vec<Level>,
    (xs, ys, ws): Round,
    reached: bool,
    n: usize,
) -> FailureEstimate {
    let terms: Vec<f64> = (ys.iter().zip(&ws))
        .map(|(y, w)| if *y > 1.0 { *w } else { 0.0 })
        .collect();
    let nf = n as f64;
    let p = terms.iter().sum::<f64>() / nf;
    let var = terms.iter().map(|t| (t - p).powi(2)).sum::<f64>() / (nf - 1.0) / nf;
    let cov = if p > 0.0 {
        var.sqrt() / p
    } else {
        f64::INFINITY
    };
    let fails: Vec<usize> = (0..n).filter(|&i| ys[i] > 1.0).collect();
    let (sw, sw2) = fails
        .iter()
        .fold((0.0, 0.0), |(a, b), &i| (a + ws[i], b + ws[i] * ws[i]));
    levels.push(Level {
        threshold: 1.0,
        p: fails.len() as f64 / n as f64,
        gamma: 0.0,
        acceptance: 1.0,
        evaluations: n as u64,
    });
    let design_point = space.nearest(fails.iter().map(|&i| &xs[i]));
    FailureEstimate {
        p,
        cov,
        ci95: lognormal_interval(p, cov),
        evaluations: levels.iter().map(|l| l.evaluations).sum(),
        levels,
        shift: Some(mu),
        ess: Some(if sw2 > 0.0 { sw * sw / sw2 } else { 0.0 }),
        design_point,
        weights: fails.iter().map(|&i| ws[i]).collect(),
        failures: fails.iter().map(|&i| xs[i].clone()).collect(),
        reached,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::special::normal_cdf;
    use crate::stats::test_util::linear;
    use rayon::prelude::*;

    #[test]
    fn a_linear_limit_state_is_covered_and_its_shift_is_the_design_point() {
        let settings = SubsetSettings {
            p0: 0.1,
            per_level: 2000,
            max_levels: 10,
        };
        for beta in [3.0, 4.0, 5.0] {
            let exact = normal_cdf(-beta);
            let g = linear(10, beta);
            let space = Space {
                dim: 10,
                redrawn: Vec::new(),
            };
            let runs: Vec<FailureEstimate> = (0..200u64)
                .into_par_iter()
                .map(|s| {
                    let batch = |xs: &[Vec<f64>]| Ok::<_, ()>(xs.iter().map(|x| g(x)).collect());
                    importance_sampling(&space, batch, settings, 77 + s).expect("runs")
                })
                .collect();
            let covered = runs
                .iter()
                .filter(|r| r.ci95[0] <= exact && exact <= r.ci95[1])
                .count();
            assert!(covered >= 180, "β = {beta}: {covered} of 200 cover");
            // The optimal mean shift of a linear limit state is near β a (every coordinate
            // β/√10), a little beyond it: the mean of the normal tail beyond β.
            let along = runs[0].shift.as_ref().unwrap().iter().sum::<f64>() / 10f64.sqrt();
            assert!(
                along > beta && along < beta + 0.6,
                "β = {beta}: shift {along}"
            );
            let ess = runs[0].ess.unwrap();
            assert!(ess > 100.0, "β = {beta}: ESS {ess}");
        }
    }
}
