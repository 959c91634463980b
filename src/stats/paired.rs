//! Paired tests between two laws run on the same trials: the exact McNemar test on success
//! and the Wilcoxon signed-rank test on paired differences.

use super::quantiles::quantile_sorted;
use super::ranks::ranks_and_ties;
use super::special::{deviance_term, normal_cdf, stirling_error};
use serde::Serialize;
use std::f64::consts::{LN_2, PI};

/// Largest number of discordant pairs for which [`mcnemar_exact`] sums binomial coefficients in
/// integers. C(100, 50)·100 ≈ 1e31 still fits a `u128`.
const MCNEMAR_INTEGER_MAX_N: u64 = 100;

/// Exact (conditional) two-sided McNemar test for paired binary outcomes.
///
/// `only_a` (b) and `only_b` (c) are the discordant pairs: trials that only law A, or only law
/// B, got right. Under H₀ each discordant pair is equally likely to go either way, so with
/// n = b + c and X ~ Binomial(n, 1/2) the p-value is
///
/// ```text
/// p = min(1, 2 · P(X ≤ min(b, c)))
/// ```
///
/// n = 0 gives 1. Up to n = 100 the tail is summed exactly in integers and the result is
/// correctly rounded. Beyond that the tail is summed from its largest term k = min(b, c)
/// downward, relative to P(X = k), whose logarithm comes from Loader's saddle-point formula
/// rather than from differences of ln Γ (those lose ~1e-16 · n ln n, 1e-5 relative at
/// n = 2·10⁹); the sum stops once the rest is below one ulp, so the cost grows like √n. The
/// relative error is then about 1e-16 · |ln p| plus a few ulps. p-values below ~1e-308
/// underflow to 0.
///
/// Reference: Q. McNemar (1947), Psychometrika 12, 153–157; the exact conditional form as in
/// M. W. Fagerland, S. Lydersen, P. Laake (2013), BMC Medical Research Methodology 13:91.
///
/// # Panics
/// If `only_a + only_b` overflows `u64`.
pub fn mcnemar_exact(only_a: u64, only_b: u64) -> f64 {
    let n = only_a
        .checked_add(only_b)
        .expect("mcnemar_exact: discordant count overflows u64");
    if n == 0 {
        return 1.0;
    }
    let k = only_a.min(only_b);
    if n <= MCNEMAR_INTEGER_MAX_N {
        binomial_half_two_sided_integer(k, n)
    } else {
        binomial_half_two_sided_log(k, n)
    }
}

/// min(1, 2 P(X ≤ k)) for X ~ Bin(n, 1/2), n ≤ [`MCNEMAR_INTEGER_MAX_N`].
fn binomial_half_two_sided_integer(k: u64, n: u64) -> f64 {
    debug_assert!(n <= MCNEMAR_INTEGER_MAX_N && k <= n);
    let mut c: u128 = 1;
    let mut sum: u128 = 1;
    for i in 0..k {
        // C(n, i)·(n − i) = C(n, i + 1)·(i + 1): the division is exact.
        c = c * u128::from(n - i) / u128::from(i + 1);
        sum += c;
    }
    // 2·sum/2ⁿ: one rounding in the conversion, the power of two is exact.
    (sum as f64 * 2f64.powi(1 - n as i32)).min(1.0)
}

/// min(1, 2 P(X ≤ k)) for X ~ Bin(n, 1/2), k ≤ n/2, in log space.
fn binomial_half_two_sided_log(k: u64, n: u64) -> f64 {
    debug_assert!(2 * u128::from(k) <= u128::from(n));
    let (kf, nf) = (k as f64, n as f64);
    let ln_pmf_k = ln_binomial_half_pmf(kf, nf);
    // Terms relative to P(X = k), so nothing underflows however far out k is.
    let mut term = 1.0;
    let mut sum = 1.0;
    let mut i = k;
    while i > 0 {
        // P(X = i − 1)/P(X = i) = i/(n − i + 1) < 1 for i ≤ n/2, and it shrinks as i does, so
        // the terms not yet added are below term·r/(1 − r).
        let r = i as f64 / (nf - i as f64 + 1.0);
        term *= r;
        sum += term;
        if term * r <= (1.0 - r) * sum * f64::EPSILON {
            break;
        }
        i -= 1;
    }
    (LN_2 + ln_pmf_k + sum.ln()).exp().min(1.0)
}

/// ln P(X = k) for X ~ Bin(n, 1/2), 0 ≤ k < n, by Loader's saddle-point form
///
/// ```text
/// P(X = k) = √(n / (2π k (n − k))) · exp(δ(n) − δ(k) − δ(n − k) − D(k, n/2) − D(n − k, n/2))
/// ```
///
/// with δ the Stirling-series error and D the deviance term. Unlike
/// ln Γ(n + 1) − ln Γ(k + 1) − ln Γ(n − k + 1), whose terms are ~n ln n each and cancel, every
/// term here is of the size of the result, so the relative error stays near 1e-15 for any n.
///
/// Reference: C. Loader (2000), "Fast and accurate computation of binomial probabilities",
/// technical note, Bell Laboratories (the algorithm behind R's `dbinom`).
fn ln_binomial_half_pmf(k: f64, n: f64) -> f64 {
    if k == 0.0 {
        return -n * LN_2;
    }
    let m = 0.5 * n;
    let lc = stirling_error(n)
        - stirling_error(k)
        - stirling_error(n - k)
        - deviance_term(k, m)
        - deviance_term(n - k, m);
    let lf = (2.0 * PI).ln() + k.ln() + (-k / n).ln_1p();
    lc - 0.5 * lf
}

/// Largest sample without ties for which [`wilcoxon_signed_rank`] uses the exact null
/// distribution; beyond it the normal approximation is already close and the counts would
/// grow past 2²⁵.
const WILCOXON_EXACT_MAX_N: usize = 25;

/// Result of [`wilcoxon_signed_rank`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WilcoxonResult {
    /// Number of non-zero differences, the sample size of the test.
    pub n: usize,
    /// Sum of the (average) ranks of |dᵢ| over the positive differences.
    pub w_plus: f64,
    /// Two-sided p-value.
    pub p: f64,
    /// Median of all the differences given, zeros included (Hyndman & Fan definition 7).
    pub median_diff: f64,
}

/// Two-sided Wilcoxon signed-rank test of "the paired differences are symmetric about 0".
///
/// Zero differences are dropped before ranking (Wilcoxon's own treatment, SciPy's default
/// `zero_method="wilcox"`); the n remaining |dᵢ| get average ranks Rᵢ and W⁺ = Σ_{dᵢ>0} Rᵢ.
///
/// * n ≤ 25 and no ties: exact. Under H₀ every sign pattern is equally likely, so W⁺ is the sum
///   of a uniformly random subset of {1, …, n}; its distribution is counted from the generating
///   function ∏ᵢ (1 + tⁱ) and p = min(1, 2 min(P(W⁺ ≤ w), P(W⁺ ≥ w))).
/// * Otherwise: normal approximation with E W⁺ = n(n + 1)/4,
///   Var W⁺ = n(n + 1)(2n + 1)/24 − Σ (t³ − t)/48 over the tie groups of size t, a continuity
///   correction of 0.5 toward the mean (never past it) and p = 2(1 − Φ(|z|)).
///
/// Returns `None` when there is nothing to test: no differences, all differences zero, or any
/// NaN. In particular an all-zero input (two laws that behave identically) gives `None`, not
/// p = 1; a caller that wants to report its median (0) can do so itself.
///
/// References: F. Wilcoxon (1945), "Individual comparisons by ranking methods", Biometrics
/// Bulletin 1, 80–83; M. Hollander, D. A. Wolfe, E. Chicken (2014), Nonparametric Statistical
/// Methods, 3rd ed., §3.1 (tie-corrected large-sample approximation).
pub fn wilcoxon_signed_rank(diffs: &[f64]) -> Option<WilcoxonResult> {
    if diffs.iter().any(|d| d.is_nan()) {
        return None;
    }
    let nonzero: Vec<f64> = diffs.iter().copied().filter(|&d| d != 0.0).collect();
    if nonzero.is_empty() {
        return None;
    }
    let n = nonzero.len();
    let magnitudes: Vec<f64> = nonzero.iter().map(|d| d.abs()).collect();
    let (ranks, tie_sizes) = ranks_and_ties(&magnitudes);
    // Ranks are multiples of 1/2, so this sum is exact.
    let w_plus: f64 = nonzero
        .iter()
        .zip(&ranks)
        .filter(|(d, _)| **d > 0.0)
        .map(|(_, r)| r)
        .sum();
    let mut ties = Ties::default();
    for t in tie_sizes {
        ties.add(t);
    }
    let mut sorted = diffs.to_vec();
    super::quantiles::sort_total(&mut sorted);
    Some(wilcoxon_of(n, w_plus, ties, quantile_sorted(&sorted, 0.5)?))
}

/// The tie groups of the ranked magnitudes, in their sorted order: whether any group has more
/// than one, and Σ (t³ − t) summed in that order (the variance's correction).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Ties {
    pub any: bool,
    pub correction: f64,
}

impl Ties {
    /// Adds the next group, of `t` equal magnitudes.
    pub fn add(&mut self, t: usize) {
        let tf = t as f64;
        self.correction += tf * tf * tf - tf;
        self.any |= t > 1;
    }
}

/// The test from its parts: `n` non-zero differences, W⁺, the tie groups and the median of
/// every difference (what an out-of-core pass over the sorted magnitudes gathers).
pub fn wilcoxon_of(n: usize, w_plus: f64, ties: Ties, median_diff: f64) -> WilcoxonResult {
    let p = if n <= WILCOXON_EXACT_MAX_N && !ties.any {
        signed_rank_exact_p(n, w_plus as usize)
    } else {
        signed_rank_normal_p(n, w_plus, ties.correction)
    };
    WilcoxonResult {
        n,
        w_plus,
        p,
        median_diff,
    }
}

/// Exact two-sided p of W⁺ = w for n untied ranks.
fn signed_rank_exact_p(n: usize, w: usize) -> f64 {
    debug_assert!(n <= WILCOXON_EXACT_MAX_N);
    let max = n * (n + 1) / 2;
    // counts[s] = number of subsets of {1, …, n} with sum s; at most 2ⁿ ≤ 2²⁵.
    let mut counts = vec![0u64; max + 1];
    counts[0] = 1;
    for r in 1..=n {
        let reach = r * (r + 1) / 2;
        for s in (r..=reach).rev() {
            counts[s] += counts[s - r];
        }
    }
    let lower: u64 = counts[..=w].iter().sum();
    let upper: u64 = counts[w..].iter().sum();
    // Integers below 2⁵³ over a power of two: the quotient is exact.
    (2.0 * lower.min(upper) as f64 / (1u64 << n) as f64).min(1.0)
}

/// Normal-approximation two-sided p of W⁺ with tie-corrected variance.
fn signed_rank_normal_p(n: usize, w_plus: f64, ties: f64) -> f64 {
    let nf = n as f64;
    let mean = nf * (nf + 1.0) / 4.0;
    let var = nf * (nf + 1.0) * (2.0 * nf + 1.0) / 24.0 - ties / 48.0;
    // Clamped at 0: a W⁺ within 0.5 of the mean (possible with average ranks) gives p = 1,
    // where an unconditional correction would overshoot the mean and give p slightly below 1.
    let z = ((w_plus - mean).abs() - 0.5).max(0.0) / var.sqrt();
    (2.0 * normal_cdf(-z)).min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::test_util::{assert_close, assert_rel};

    #[test]
    fn mcnemar_small_counts_are_exact() {
        // By hand: P(X ≤ 1 | n = 10) = (1 + 10)/1024, p = 22/1024 = 0.021484375.
        assert_eq!(mcnemar_exact(1, 9), 0.021484375);
        assert_eq!(mcnemar_exact(9, 1), 0.021484375);
        // P(X = 0 | n = 30) = 2⁻³⁰, p = 2⁻²⁹.
        assert_eq!(mcnemar_exact(0, 30), 2.0 * 0.5f64.powi(30));
        assert_eq!(mcnemar_exact(0, 0), 1.0);
        // b = c: P(X ≤ n/2) ≥ 1/2, so 2P ≥ 1 and the p-value is clipped to 1.
        assert_eq!(mcnemar_exact(5, 5), 1.0);
        assert_eq!(mcnemar_exact(50, 50), 1.0);
        // mpmath, 40-digit binomial sum: 0.05688793364098079167.
        assert_rel(mcnemar_exact(40, 60), 0.05688793364098079, 1e-15);
    }

    #[test]
    fn mcnemar_large_counts() {
        let (b, c) = (480u64, 520u64);
        let p = mcnemar_exact(b, c);
        assert!(p > 0.0 && p < 1.0);
        // Continuity-corrected normal approximation, z = (|b − c| − 1)/√(b + c) ≈ 1.2333.
        let z = ((c - b) as f64 - 1.0) / ((b + c) as f64).sqrt();
        assert_close(p, 2.0 * normal_cdf(-z), 0.01);
        // mpmath, 40-digit binomial sum: 0.21744829320414094281.
        assert_rel(p, 0.21744829320414094, 1e-10);
        // b + c = 10⁶. mpmath: 0.04560829986538208642; normal approximation 2Φ(−1.999) ≈ 0.0456.
        assert_rel(mcnemar_exact(499_000, 501_000), 0.04560829986538208, 1e-13);
        assert_eq!(mcnemar_exact(500_000, 500_000), 1.0);
        // Where ln Γ differences would lose 1e-5 (n ln n ≈ 4e10); mpmath: 0.025352444671547586.
        assert_rel(
            mcnemar_exact(1_000_000_000, 1_000_100_000),
            0.025352444671547586,
            1e-12,
        );
        // A small k in a large n (table branch of the Stirling error); mpmath:
        // 5.04735940724544e-32 and 0.0023809925216453425.
        assert_rel(mcnemar_exact(30, 200), 5.04735940724544e-32, 1e-13);
        assert_rel(mcnemar_exact(101, 150), 0.0023809925216453425, 1e-13);
    }

    #[test]
    fn mcnemar_log_path_matches_integer_path() {
        // The two implementations share nothing but the definition.
        for n in [20u64, 57, 100] {
            for k in 0..=n / 2 {
                let exact = binomial_half_two_sided_integer(k, n);
                let log = binomial_half_two_sided_log(k, n);
                assert_rel(log, exact, 1e-13);
            }
        }
    }

    /// Exact two-sided p by enumerating all 2ⁿ sign assignments of the ranks 1..=n.
    fn brute_force_signed_rank_p(n: usize, w: usize) -> f64 {
        let (mut le, mut ge) = (0u64, 0u64);
        for mask in 0u32..(1 << n) {
            let s: usize = (0..n).filter(|i| mask & (1 << i) != 0).map(|i| i + 1).sum();
            le += u64::from(s <= w);
            ge += u64::from(s >= w);
        }
        (2.0 * le.min(ge) as f64 / f64::from(1u32 << n)).min(1.0)
    }

    #[test]
    fn wilcoxon_all_positive() {
        // W⁺ = 55 is the maximum, reached by one of 2¹⁰ sign patterns: p = 2/1024.
        let d: Vec<f64> = (1..=10).map(f64::from).collect();
        let r = wilcoxon_signed_rank(&d).unwrap();
        assert_eq!(r.n, 10);
        assert_eq!(r.w_plus, 55.0);
        assert_eq!(r.p, 0.001953125);
        assert_close(r.median_diff, 5.5, 1e-12);
    }

    #[test]
    fn wilcoxon_one_negative() {
        // W⁺ = 2+3+4+5 = 14; P(W⁺ ≥ 14) = P(W⁺ ≤ 1) = |{∅, {1}}|/2⁵ = 2/32; p = 0.125.
        let r = wilcoxon_signed_rank(&[-1.0, 2.0, 3.0, 4.0, 5.0]).unwrap();
        assert_eq!((r.n, r.w_plus, r.p), (5, 14.0, 0.125));
    }

    #[test]
    fn wilcoxon_drops_zeros_but_keeps_them_in_the_median() {
        // Same test as wilcoxon_one_negative; median of [-1, 0, 0, 2, 3, 4, 5] is 2.
        let r = wilcoxon_signed_rank(&[0.0, -1.0, 0.0, 2.0, 3.0, 4.0, 5.0]).unwrap();
        assert_eq!((r.n, r.w_plus, r.p, r.median_diff), (5, 14.0, 0.125, 2.0));
        assert_eq!(wilcoxon_signed_rank(&[]), None);
        assert_eq!(wilcoxon_signed_rank(&[0.0, 0.0, -0.0]), None);
        assert_eq!(wilcoxon_signed_rank(&[1.0, f64::NAN]), None);
    }

    #[test]
    fn wilcoxon_scipy_example() {
        // Derived by hand (no SciPy run): |d| in order are 0.2−, 0.7−, 1.5−, 2.1, …, 9.9, so
        // W⁻ = 1+2+3 = 6 (SciPy's two-sided statistic) and W⁺ = 55 − 6 = 49. Subsets of
        // {1..10} with sum ≤ 6: sums 0,1,2 one each, 3 two, 4 two, 5 three, 6 four → 14;
        // p = 2·14/1024 = 0.02734375. Median: (3.3 + 4.4)/2.
        let d = [-1.5, 2.1, 3.3, -0.2, 4.4, 5.0, 6.1, -0.7, 8.0, 9.9];
        let r = wilcoxon_signed_rank(&d).unwrap();
        assert_eq!(r.n, 10);
        assert_eq!(r.w_plus, 49.0);
        assert_eq!(r.p, 0.02734375);
        assert_eq!(r.p, brute_force_signed_rank_p(10, 49));
        assert_close(r.median_diff, 3.85, 1e-12);
    }

    #[test]
    fn unsettled_trials_tie_at_the_top() {
        // By hand: nonzero |d| are 0.1, 0.2 and three infinities, ranked 1, 2 and (3+4+5)/3 = 4;
        // W⁺ = 1 + 4 = 5. With ties: mean 5·6/4 = 7.5, variance 5·6·11/24 − (3³ − 3)/48 =
        // 13.25, z = (2.5 − 0.5)/√13.25, p = 2Φ(−z).
        let inf = f64::INFINITY;
        let d = [-inf, -inf, 0.1, -0.2, inf, 0.0];
        let r = wilcoxon_signed_rank(&d).unwrap();
        assert_eq!((r.n, r.w_plus), (5, 5.0));
        assert_close(r.p, 2.0 * normal_cdf(-2.0 / 13.25f64.sqrt()), 1e-15);
        // The same as any one finite value above every other magnitude.
        let finite = [-1e9, -1e9, 0.1, -0.2, 1e9, 0.0];
        assert_eq!(wilcoxon_signed_rank(&finite).unwrap().p, r.p);
    }

    #[test]
    fn wilcoxon_exact_distribution_matches_enumeration() {
        // Deterministic sign patterns from an LCG over untied magnitudes.
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        for n in 1..=12usize {
            for _ in 0..6 {
                let d: Vec<f64> = (0..n)
                    .map(|i| {
                        state = state
                            .wrapping_mul(6_364_136_223_846_793_005)
                            .wrapping_add(1_442_695_040_888_963_407);
                        let magnitude = 0.37 + 1.1 * i as f64;
                        if state >> 63 == 1 {
                            magnitude
                        } else {
                            -magnitude
                        }
                    })
                    .collect();
                let r = wilcoxon_signed_rank(&d).unwrap();
                let expected_w: f64 = (0..n).filter(|&i| d[i] > 0.0).map(|i| (i + 1) as f64).sum();
                assert_eq!(r.w_plus, expected_w);
                assert_eq!(
                    r.p,
                    brute_force_signed_rank_p(n, r.w_plus as usize),
                    "{d:?}"
                );
            }
        }
    }

    #[test]
    fn wilcoxon_large_sample_with_ties_uses_corrected_normal() {
        // 30 differences: |d| = 1 ×6 (4 positive), 2 ×10 (7 positive), 3 ×14 (10 positive).
        // By hand: average ranks 3.5, 11.5, 23.5; W⁺ = 4·3.5 + 7·11.5 + 10·23.5 = 329.5;
        // mean 30·31/4 = 232.5; var = 30·31·61/24 − (210 + 990 + 2730)/48 = 2281.875;
        // z = (97 − 0.5)/√2281.875. mpmath: 2Φ(−z) = 0.043368906290712363953.
        let mut d = Vec::new();
        for (value, pos, neg) in [(1.0, 4, 2), (2.0, 7, 3), (3.0, 10, 4)] {
            d.extend(std::iter::repeat_n(value, pos));
            d.extend(std::iter::repeat_n(-value, neg));
        }
        let r = wilcoxon_signed_rank(&d).unwrap();
        assert_eq!((r.n, r.w_plus), (30, 329.5));
        let z = 96.5 / 2281.875f64.sqrt();
        assert_rel(r.p, 2.0 * normal_cdf(-z), 1e-14);
        assert_rel(r.p, 0.04336890629071236, 1e-12);
        assert_eq!(r.median_diff, 2.0);
    }

    #[test]
    fn wilcoxon_normal_approximation_without_ties_and_with_small_n_ties() {
        // n = 30 > 25, no ties: W⁺ = 465, mean 232.5, var = 30·31·61/24 = 2363.75.
        let d: Vec<f64> = (1..=30).map(f64::from).collect();
        let r = wilcoxon_signed_rank(&d).unwrap();
        assert_eq!(r.w_plus, 465.0);
        assert_rel(r.p, 2.0 * normal_cdf(-(232.0 / 2363.75f64.sqrt())), 1e-14);
        // n = 5 with ties: ranks 1.5, 1.5, 3.5, 3.5, 5; W⁺ = 13.5; mean 7.5;
        // var = 5·6·11/24 − (6 + 6)/48 = 13.5; z = (6 − 0.5)/√13.5.
        let r = wilcoxon_signed_rank(&[1.0, -1.0, 2.0, 2.0, 3.0]).unwrap();
        assert_eq!(r.w_plus, 13.5);
        assert_rel(r.p, 2.0 * normal_cdf(-(5.5 / 13.5f64.sqrt())), 1e-14);
        // [1, −1]: tied ranks 1.5, 1.5; W⁺ = 1.5 = mean 2·3/4, so z = 0 and p = 1.
        let r = wilcoxon_signed_rank(&[1.0, -1.0]).unwrap();
        assert_eq!((r.w_plus, r.p), (1.5, 1.0));
    }
}

/// Holm's step-down adjustment of the p-values of one family of tests, in their order: the
/// i-th smallest p is multiplied by (m − i + 1), the products made non-decreasing in that order
/// and capped at 1. It controls the family-wise error rate without assuming independence.
pub fn holm(p: &[f64]) -> Vec<f64> {
    let m = p.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|a, b| p[*a].total_cmp(&p[*b]));
    let mut adjusted = vec![f64::NAN; m];
    let mut running: f64 = 0.0;
    for (rank, &i) in order.iter().enumerate() {
        running = running.max(((m - rank) as f64 * p[i]).min(1.0));
        adjusted[i] = running;
    }
    adjusted
}

/// [`holm`] over the p-values that exist, one family: the others stay `None`.
pub fn holm_defined(p: &[Option<f64>]) -> Vec<Option<f64>> {
    let defined: Vec<f64> = p.iter().flatten().copied().collect();
    let mut adjusted = holm(&defined).into_iter();
    p.iter().map(|v| v.and_then(|_| adjusted.next())).collect()
}

#[cfg(test)]
mod holm_tests {
    use super::holm;

    #[test]
    fn holm_over_the_defined_values_only() {
        // The family is the two defined p-values: 0.01 × 2 = 0.02, 0.04 × 1 raised to 0.04.
        let got = super::holm_defined(&[Some(0.04), None, Some(0.01)]);
        assert_eq!(got[1], None);
        assert!((got[0].unwrap() - 0.04).abs() < 1e-15 && (got[2].unwrap() - 0.02).abs() < 1e-15);
    }

    #[test]
    fn holm_by_hand() {
        // Sorted: 0.005 × 4 = 0.02; 0.01 × 3 = 0.03; 0.03 × 2 = 0.06; 0.04 × 1 = 0.04, raised
        // to 0.06 (adjusted p-values never decrease with the raw ones). statsmodels'
        // multipletests(method="holm") gives the same.
        let got = holm(&[0.01, 0.04, 0.03, 0.005]);
        let want = [0.03, 0.06, 0.06, 0.02];
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() < 1e-15, "{got:?}");
        }
        // Capped at 1; one test is its own family.
        assert_eq!(holm(&[0.6, 0.7]), vec![1.0, 1.0]);
        assert_eq!(holm(&[0.2]), vec![0.2]);
        assert!(holm(&[]).is_empty());
    }
}
