//! Sample quantiles (Hyndman & Fan definition 7) and the mean-and-quantiles [`Summary`] of a
//! metric.

use serde::{Deserialize, Serialize};

/// Sample quantile of already sorted data by linear interpolation between order statistics.
///
/// With n values x₀ ≤ … ≤ xₙ₋₁ and h = (n − 1) q, the quantile is
/// `x[⌊h⌋] + (h − ⌊h⌋)(x[⌊h⌋ + 1] − x[⌊h⌋])`. This is definition 7 of Hyndman & Fan (1996),
/// "Sample quantiles in statistical packages", The American Statistician 50, 361–365: the
/// default of R's `quantile` and of NumPy's `quantile`/`percentile`.
///
/// Returns `None` for empty data or for q outside [0, 1] (NaN included). `sorted` must be in
/// ascending order (checked in debug builds).
pub fn quantile_sorted(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() || !(0.0..=1.0).contains(&q) {
        return None;
    }
    debug_assert!(
        sorted.windows(2).all(|w| w[0].total_cmp(&w[1]).is_le()),
        "quantile_sorted: input is not sorted"
    );
    let h = (sorted.len() - 1) as f64 * q;
    let lo = h.floor() as usize;
    let frac = h - lo as f64;
    let a = sorted[lo];
    if frac == 0.0 || lo + 1 >= sorted.len() {
        return Some(a);
    }
    let b = sorted[lo + 1];
    // Equal neighbours are returned as they are: with infinities `a + frac * (b - a)` is NaN.
    if a == b {
        return Some(a);
    }
    Some(a + frac * (b - a))
}

/// Mean and upper quantiles of one metric over a campaign.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub mean: f64,
    pub p50: f64,
    pub p90: f64,
    pub p99: f64,
    pub max: f64,
}

/// Arithmetic mean and the 0.5, 0.9 and 0.99 quantiles ([`quantile_sorted`], Hyndman & Fan
/// definition 7) and the maximum of `values`.
///
/// Sorts `values` in place with [`f64::total_cmp`], so a caller can reuse the sorted data.
/// Returns `None` when `values` is empty. NaNs are not filtered: a positive NaN sorts last, so it
/// shows up in `max` and `mean` rather than silently disappearing.
pub fn summarize(values: &mut [f64]) -> Option<Summary> {
    if values.is_empty() {
        return None;
    }
    sort_total(values);
    summarize_sorted(values)
}

/// [`summarize`] of values already in [`f64::total_cmp`] order (summed in that order).
pub fn summarize_sorted(values: &[f64]) -> Option<Summary> {
    if values.is_empty() {
        return None;
    }
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    Some(Summary {
        mean,
        p50: quantile_sorted(values, 0.5)?,
        p90: quantile_sorted(values, 0.9)?,
        p99: quantile_sorted(values, 0.99)?,
        max: *values.last()?,
    })
}

/// Sorts `values` by [`f64::total_cmp`]: a radix sort of their total-order keys for mid-sized
/// inputs, a parallel sort for large ones (values equal under total_cmp are bitwise equal,
/// so the result is the same whichever sort).
pub(super) fn sort_total(values: &mut [f64]) {
    use super::ranks::{from_total_order_key, radix_sort, total_order_key};
    if values.len() < 1024 {
        values.sort_unstable_by(f64::total_cmp);
        return;
    }
    if values.len() >= super::ranks::PARALLEL_SORT {
        use rayon::slice::ParallelSliceMut;
        values.par_sort_unstable_by(f64::total_cmp);
        return;
    }
    let mut keyed: Vec<(u64, u32)> = values.iter().map(|v| (total_order_key(*v), 0)).collect();
    radix_sort(&mut keyed);
    for (v, (k, _)) in values.iter_mut().zip(keyed) {
        *v = from_total_order_key(k);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::test_util::assert_close;

    #[test]
    fn type_7_quantiles_of_one_to_ten() {
        // By hand with h = 9q: q = .5 → 4.5 → 5 + .5 = 5.5; q = .9 → 8.1 → 9 + .1 = 9.1;
        // q = .99 → 8.91 → 9 + .91 = 9.91; q = .25 → 2.25 → 3.25 (numpy.quantile gives the same).
        let x: Vec<f64> = (1..=10).map(f64::from).collect();
        assert_close(quantile_sorted(&x, 0.5).unwrap(), 5.5, 1e-12);
        assert_close(quantile_sorted(&x, 0.9).unwrap(), 9.1, 1e-12);
        assert_close(quantile_sorted(&x, 0.99).unwrap(), 9.91, 1e-12);
        assert_close(quantile_sorted(&x, 0.25).unwrap(), 3.25, 1e-12);
        assert_eq!(quantile_sorted(&x, 0.0), Some(1.0));
        assert_eq!(quantile_sorted(&x, 1.0), Some(10.0));
    }

    #[test]
    fn quantile_edge_cases() {
        for q in [0.0, 0.5, 0.9, 0.99, 1.0] {
            assert_eq!(quantile_sorted(&[7.0], q), Some(7.0));
        }
        assert_eq!(quantile_sorted(&[], 0.5), None);
        assert_eq!(quantile_sorted(&[1.0, 2.0], 1.5), None);
        assert_eq!(quantile_sorted(&[1.0, 2.0], -0.1), None);
        assert_eq!(quantile_sorted(&[1.0, 2.0], f64::NAN), None);
        // Interpolating between two infinities must not produce inf − inf = NaN.
        let inf = f64::INFINITY;
        assert_eq!(quantile_sorted(&[1.0, inf, inf], 0.75), Some(inf));
    }

    #[test]
    fn large_inputs_sort_as_total_cmp() {
        // Below and above PARALLEL_SORT: the radix and the parallel sort.
        for n in [5000, super::super::ranks::PARALLEL_SORT + 1000] {
            sorts_as_total_cmp(n);
        }
    }

    fn sorts_as_total_cmp(n: usize) {
        let mut s = 7u64;
        let mut v: Vec<f64> = (0..n)
            .map(|i| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                match i % 50 {
                    0 => f64::NAN,
                    1 => -0.0,
                    2 => 0.0,
                    3 => f64::NEG_INFINITY,
                    _ => (s >> 11) as f64 / 2f64.powi(40) - 2000.0,
                }
            })
            .collect();
        let mut expected = v.clone();
        expected.sort_by(f64::total_cmp);
        sort_total(&mut v);
        let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&v), bits(&expected));
    }

    #[test]
    fn summarize_sorts_and_summarises() {
        // Same hand values as type_7_quantiles_of_one_to_ten; mean of 1..10 is 55/10.
        let mut v: Vec<f64> = [3, 9, 1, 10, 5, 7, 2, 8, 6, 4]
            .iter()
            .map(|&i| f64::from(i))
            .collect();
        let s = summarize(&mut v).unwrap();
        assert_eq!(v, (1..=10).map(f64::from).collect::<Vec<_>>());
        assert_close(s.mean, 5.5, 1e-15);
        assert_close(s.p50, 5.5, 1e-12);
        assert_close(s.p90, 9.1, 1e-12);
        assert_close(s.p99, 9.91, 1e-12);
        assert_eq!(s.max, 10.0);
        assert_eq!(summarize(&mut Vec::new()), None);
        let mut one = vec![7.0];
        let s = summarize(&mut one).unwrap();
        assert_eq!(
            (s.mean, s.p50, s.p90, s.p99, s.max),
            (7.0, 7.0, 7.0, 7.0, 7.0)
        );
    }
}
