//! The Hodges–Lehmann estimate of a paired shift: the median of the Walsh averages
//! (dᵢ + dⱼ)/2, i ≤ j, of the differences, the estimator that goes with Wilcoxon's signed-rank
//! test. The n(n + 1)/2 averages are never stored: the k-th smallest is found by bisection on
//! the ordered bit patterns of `f64`, counting the averages at or below a value in O(n) on the
//! sorted differences, so the cost is O(n log n + 64 n) and the result is exactly an average.
//!
//! Reference: J. L. Hodges, E. L. Lehmann (1963), "Estimates of location based on rank tests",
//! Annals of Mathematical Statistics 34, 598–611.

/// How many Walsh averages of `sorted` (ascending) are at most `x`.
fn count_at_most(sorted: &[f64], x: f64) -> u64 {
    let n = sorted.len();
    let mut count = 0u64;
    // For each i, the j ≥ i with (dᵢ + dⱼ)/2 ≤ x are i..end; `end` falls as i grows.
    let mut end = n;
    for i in 0..n {
        while end > i && (sorted[i] + sorted[end - 1]) / 2.0 > x {
            end -= 1;
        }
        if end <= i {
            break;
        }
        count += (end - i) as u64;
    }
    count
}

/// `x` as an integer that orders as `x` does (negative values below positive ones).
fn ordered(x: f64) -> u64 {
    let b = x.to_bits();
    if b >> 63 == 1 { !b } else { b | (1 << 63) }
}

fn unordered(u: u64) -> f64 {
    f64::from_bits(if u >> 63 == 1 { u & !(1 << 63) } else { !u })
}

/// The k-th smallest Walsh average (1-based) of `sorted`.
fn kth_average(sorted: &[f64], k: u64) -> f64 {
    let (mut lo, mut hi) = (ordered(sorted[0]), ordered(sorted[sorted.len() - 1]));
    // The smallest value v with count(≤ v) ≥ k: every average lies in [min, max].
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if count_at_most(sorted, unordered(mid)) >= k {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    unordered(lo)
}

/// The Hodges–Lehmann shift of the paired differences `diffs`; `None` when there are none or
/// one is not finite.
pub fn hodges_lehmann(diffs: &[f64]) -> Option<f64> {
    if diffs.is_empty() || diffs.iter().any(|d| !d.is_finite()) {
        return None;
    }
    let mut sorted = diffs.to_vec();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len() as u64;
    let m = n * (n + 1) / 2;
    Some(if m % 2 == 1 {
        kth_average(&sorted, m.div_ceil(2))
    } else {
        (kth_average(&sorted, m / 2) + kth_average(&sorted, m / 2 + 1)) / 2.0
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every Walsh average, stored: the definition.
    fn by_definition(d: &[f64]) -> f64 {
        let mut w = Vec::new();
        for i in 0..d.len() {
            for j in i..d.len() {
                w.push((d[i] + d[j]) / 2.0);
            }
        }
        w.sort_by(f64::total_cmp);
        let m = w.len();
        if m % 2 == 1 {
            w[m / 2]
        } else {
            (w[m / 2 - 1] + w[m / 2]) / 2.0
        }
    }

    #[test]
    fn a_hand_worked_shift() {
        // d = (1, 2, 10): averages 1, 1.5, 2, 5.5, 6, 10; median (2 + 5.5)/2.
        assert_eq!(hodges_lehmann(&[10.0, 1.0, 2.0]), Some(3.75));
        // d = (-1, 3): averages -1, 1, 3; median 1.
        assert_eq!(hodges_lehmann(&[3.0, -1.0]), Some(1.0));
        assert_eq!(hodges_lehmann(&[]), None);
        assert_eq!(hodges_lehmann(&[1.0, f64::INFINITY]), None);
    }

    #[test]
    fn the_bisection_equals_the_definition() {
        let mut x = 0.123_f64;
        for n in [1, 2, 5, 40, 301] {
            let d: Vec<f64> = (0..n)
                .map(|i| {
                    x = (x * 997.0 + 0.31).fract();
                    // Ties and negative values too.
                    if i % 7 == 0 { 0.25 } else { x - 0.4 }
                })
                .collect();
            assert_eq!(hodges_lehmann(&d), Some(by_definition(&d)), "n = {n}");
        }
    }
}
