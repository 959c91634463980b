//! Variance-based sensitivity: first-order and total Sobol' indices from a Saltelli design
//! without second order (Saltelli et al. 2010, "Variance based sensitivity analysis of model
//! output. Design and estimator for the total sensitivity index", CPC 181).
//!
//! The outputs come in SALib's order: for base sample j, the d + 2 runs
//! `A_j, AB_j^1, …, AB_j^d, B_j`, where `AB^i` is `A` with input i taken from `B`. With
//! `y` centred by the mean of all N(d + 2) outputs (as SALib's `sobol.analyze` standardises
//! them; the scale cancels) and `V` the population variance of the 2N outputs of A and B:
//!
//! - first order (Saltelli 2010, table 2 (b)): `S_i = mean_j[y(B_j) (y(AB_j^i) − y(A_j))] / V`;
//! - total (Jansen 1999, table 2 (f)): `ST_i = mean_j[(y(A_j) − y(AB_j^i))²] / (2 V)`.
//!
//! Centring changes the first-order estimate only (the total one is a difference). The 95 %
//! intervals are bootstrap percentiles over the base samples, resampled with replacement by
//! a counter-based generator keyed by the given seed, so they are reproducible; SALib's own
//! intervals use NumPy's generator and a normal approximation instead.

use crate::cpu::rng::philox4x32_10;
use serde::{Deserialize, Serialize};

/// One input's indices with their bootstrap intervals.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SobolIndex {
    pub first: f64,
    pub first_ci95: [f64; 2],
    pub total: f64,
    pub total_ci95: [f64; 2],
}

/// Why the indices of an output are not defined.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SobolUndefined {
    /// The outputs of A and B do not vary (every trial succeeded, say): nothing to apportion.
    Constant,
    /// Fewer than two base samples.
    TooFew,
}

/// The point estimates (first, total) of every input from the base samples `rows` (indices
/// with repetition, for the bootstrap), `yc` centred; `None` where A and B do not vary.
fn estimate(
    yc: &[f64],
    d: usize,
    rows: impl Iterator<Item = usize> + Clone,
) -> Option<Vec<(f64, f64)>> {
    let step = d + 2;
    let (mut n, mut s, mut s2) = (0.0, 0.0, 0.0);
    for j in rows.clone() {
        for v in [yc[j * step], yc[j * step + d + 1]] {
            n += 1.0;
            s += v;
            s2 += v * v;
        }
    }
    let mean = s / n;
    let var = s2 / n - mean * mean;
    // The population variance of A and B, from sums of centred values: zero only when every
    // one of them is equal (a relative floor guards the rounding of the sums).
    if var <= 1e-14 * (s2 / n) || var <= 0.0 {
        return None;
    }
    let m = n / 2.0;
    Some(
        (0..d)
            .map(|i| {
                let (mut first, mut total) = (0.0, 0.0);
                for j in rows.clone() {
                    let (a, ab, b) = (yc[j * step], yc[j * step + 1 + i], yc[j * step + d + 1]);
                    first += b * (ab - a);
                    total += (a - ab) * (a - ab);
                }
                (first / m / var, 0.5 * total / m / var)
            })
            .collect(),
    )
}

/// Counter-based draws of base-sample indices for bootstrap resample `r` (Philox, keyed by
/// `seed`; index = ⌊word · N / 2³²⌋, whose bias is below N / 2³²).
fn resample(seed: u64, r: u32, n: usize) -> impl Iterator<Item = usize> + Clone {
    (0..n).map(move |j| {
        let w = philox4x32_10(
            [(j / 4) as u32, r, 0x5ab0_1000, 0],
            [seed as u32, (seed >> 32) as u32],
        )[j % 4];
        ((u64::from(w) * n as u64) >> 32) as usize
    })
}

/// `y` centred by its mean over every run, after checking its shape: N (d + 2) outputs, N ≥ 2.
fn centred(y: &[f64], d: usize) -> Result<Vec<f64>, SobolUndefined> {
    let n = y.len() / (d + 2);
    assert_eq!(
        n * (d + 2),
        y.len(),
        "outputs of a Saltelli design: N (d + 2)"
    );
    if n < 2 {
        return Err(SobolUndefined::TooFew);
    }
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    Ok(y.iter().map(|v| v - mean).collect())
}

/// The point estimates for outputs `y` in SALib's order (d inputs): (first, total) per input.
pub fn sobol_point_estimates(y: &[f64], d: usize) -> Result<Vec<(f64, f64)>, SobolUndefined> {
    let yc = centred(y, d)?;
    estimate(&yc, d, 0..y.len() / (d + 2)).ok_or(SobolUndefined::Constant)
}

/// The indices with `resamples` bootstrap resamples of the base samples (percentile 95 %
/// intervals). Resamples in which A and B happen not to vary are left out of the intervals.
pub fn sobol_indices(
    y: &[f64],
    d: usize,
    resamples: u32,
    seed: u64,
) -> Result<Vec<SobolIndex>, SobolUndefined> {
    use rayon::prelude::*;
    let yc = centred(y, d)?;
    let n = y.len() / (d + 2);
    let point = estimate(&yc, d, 0..n).ok_or(SobolUndefined::Constant)?;
    let boot: Vec<Vec<(f64, f64)>> = (0..resamples)
        .into_par_iter()
        .filter_map(|r| estimate(&yc, d, resample(seed, r, n)))
        .collect();
    // The percentile interval of one estimate (`pick` takes it from a resample's list).
    let interval = |i: usize, pick: fn(&(f64, f64)) -> f64| -> [f64; 2] {
        let mut values: Vec<f64> = boot.iter().map(|b| pick(&b[i])).collect();
        values.sort_by(f64::total_cmp);
        [0.025, 0.975].map(|q| super::quantile_sorted(&values, q).unwrap_or(f64::NAN))
    };
    Ok(point
        .iter()
        .enumerate()
        .map(|(i, &(first, total))| SobolIndex {
            first,
            first_ci95: interval(i, |e| e.0),
            total,
            total_ci95: interval(i, |e| e.1),
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cpu::rng::uniform_open;
    use std::f64::consts::PI;

    /// The Ishigami function (a = 7, b = 0.1) on a Saltelli design of N base samples, inputs
    /// uniform on [−π, π]³, in SALib's order.
    fn ishigami(n: usize) -> Vec<f64> {
        let f =
            |x: [f64; 3]| x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin();
        let u = |j: usize, set: u32| -> [f64; 3] {
            let w = philox4x32_10([j as u32, set, 7, 0], [1, 2]);
            [0, 1, 2].map(|k| PI * (2.0 * uniform_open(w[k]) - 1.0))
        };
        let mut y = Vec::new();
        for j in 0..n {
            let (a, b) = (u(j, 0), u(j, 1));
            y.push(f(a));
            for i in 0..3 {
                let mut ab = a;
                ab[i] = b[i];
                y.push(f(ab));
            }
            y.push(f(b));
        }
        y
    }

    /// The analytic indices (Ishigami & Homma 1990; as in Saltelli et al. 2008, *Global
    /// Sensitivity Analysis: The Primer*):
    /// V1 = (1 + bπ⁴/5)²/2, V2 = a²/8, V13 = 8b²π⁸/225, V = V1 + V2 + V13.
    #[test]
    fn ishigami_indices_are_the_analytic_ones() {
        let (a, b) = (7.0f64, 0.1f64);
        let v1 = 0.5 * (1.0 + b * PI.powi(4) / 5.0).powi(2);
        let v2 = a * a / 8.0;
        let v13 = 8.0 * b * b * PI.powi(8) / 225.0;
        let v = v1 + v2 + v13;
        let first = [v1 / v, v2 / v, 0.0];
        let total = [(v1 + v13) / v, v2 / v, v13 / v];
        // The published values, to their four digits: the formulas above are the right ones.
        for (x, want) in first.iter().zip([0.3139, 0.4424, 0.0]) {
            assert!((x - want).abs() < 5e-5, "{x}");
        }
        for (x, want) in total.iter().zip([0.5576, 0.4424, 0.2437]) {
            assert!((x - want).abs() < 5e-5, "{x}");
        }
        let y = ishigami(1 << 15);
        let s = sobol_indices(&y, 3, 200, 99).unwrap();
        for i in 0..3 {
            // At N = 32768 the estimators' standard errors are about 0.005-0.01 (the bootstrap
            // intervals below say so): 0.03 is over three of them.
            assert!(
                (s[i].first - first[i]).abs() < 0.03,
                "S{}: {:?} vs {}",
                i + 1,
                s[i],
                first[i]
            );
            assert!(
                (s[i].total - total[i]).abs() < 0.03,
                "ST{}: {:?} vs {}",
                i + 1,
                s[i],
                total[i]
            );
            for (lo, hi, x) in [
                (s[i].first_ci95[0], s[i].first_ci95[1], s[i].first),
                (s[i].total_ci95[0], s[i].total_ci95[1], s[i].total),
            ] {
                assert!(lo <= x && x <= hi && hi - lo < 0.08, "{:?}", s[i]);
            }
        }
        // The intervals are reproducible, and another seed gives other ones.
        assert_eq!(sobol_indices(&y, 3, 200, 99).unwrap(), s);
        assert_ne!(sobol_indices(&y, 3, 200, 100).unwrap(), s);
    }

    /// A hand-made design of N = 2, d = 1: A = (1, 0), AB = (0, 0), B = (0, 1). The mean of all
    /// six outputs is 1/3, the variance of A and B (1, 0, 0, 1) is 1/4; first order
    /// = mean[(B − 1/3)(AB − A)] / V = [(−1/3)(−1) + (2/3)(0)] / 2 / (1/4) = 2/3; total
    /// = mean[(A − AB)²] / (2V) = (1/2) / (1/2) = 1.
    #[test]
    fn a_design_by_hand() {
        let y = [1.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        let s = sobol_point_estimates(&y, 1).unwrap();
        assert!((s[0].0 - 2.0 / 3.0).abs() < 1e-15, "{s:?}");
        assert!((s[0].1 - 1.0).abs() < 1e-15, "{s:?}");
        assert_eq!(
            sobol_point_estimates(&[1.0, 0.0, 1.0, 1.0, 1.0, 1.0], 1),
            Err(SobolUndefined::Constant)
        );
        assert_eq!(
            sobol_point_estimates(&[1.0, 0.0, 1.0], 1),
            Err(SobolUndefined::TooFew)
        );
    }
}
