//! Statistics for the Monte Carlo campaign report: confidence intervals for success rates,
//! quantile summaries, paired tests between laws, and rank correlation.
//!
//! Everything is plain `f64` code with the special functions written out here, so that the
//! report does not pull in a statistics crate for a handful of formulas. Every function is a
//! pure function of its arguments.

use std::f64::consts::{FRAC_1_SQRT_2, FRAC_2_SQRT_PI, LN_2, PI};

use serde::{Deserialize, Serialize};

/// Two-sided 95 % standard normal quantile, Φ⁻¹(0.975).
pub const Z95: f64 = 1.959963984540054;

/// Wilson score interval for a binomial proportion.
///
/// With p̂ = s/n it is the set of p₀ that the score test |p̂ − p₀| ≤ z √(p₀(1 − p₀)/n) does not
/// reject:
///
/// ```text
/// centre = (p̂ + z²/2n) / (1 + z²/n)
/// half   = z / (1 + z²/n) · √(p̂(1 − p̂)/n + z²/4n²)
/// ```
///
/// The bounds are `centre ∓ half`; for s = 0 the lower bound is exactly 0 and for s = n the upper
/// bound is exactly 1. With n = 0 nothing is known and the result is (0, 1). Pass [`Z95`] for a
/// 95 % interval.
///
/// Reference: E. B. Wilson (1927), "Probable inference, the law of succession, and statistical
/// inference", JASA 22, 209–212; R. G. Newcombe (1998), Statistics in Medicine 17, 857–872
/// (method 3).
///
/// # Panics
/// If `successes > n`.
pub fn wilson_interval(successes: u64, n: u64, z: f64) -> (f64, f64) {
    assert!(
        successes <= n,
        "wilson_interval: {successes} successes in {n} trials"
    );
    if n == 0 {
        return (0.0, 1.0);
    }
    let nf = n as f64;
    let p = successes as f64 / nf;
    let z2 = z * z;
    let denom = 1.0 + z2 / nf;
    let centre = (p + z2 / (2.0 * nf)) / denom;
    let half = z.abs() / denom * (p * (1.0 - p) / nf + z2 / (4.0 * nf * nf)).sqrt();
    // At s = 0 and s = n the bound is 0 or 1 algebraically, but `centre ∓ half` rounds to a few
    // ulps either side; a report printing "0 failures, CI from 1e-17" would be misleading.
    let lower = if successes == 0 {
        0.0
    } else {
        (centre - half).max(0.0)
    };
    let upper = if successes == n {
        1.0
    } else {
        (centre + half).min(1.0)
    };
    (lower, upper)
}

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
    values.sort_by(f64::total_cmp);
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    Some(Summary {
        mean,
        p50: quantile_sorted(values, 0.5)?,
        p90: quantile_sorted(values, 0.9)?,
        p99: quantile_sorted(values, 0.99)?,
        max: *values.last()?,
    })
}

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

/// δ(n) = ln Γ(n + 1) − (n + ½) ln n + n − ½ ln 2π for a positive integer n.
fn stirling_error(n: f64) -> f64 {
    // Below 16 the asymptotic series is not yet accurate; values from mpmath at 40 digits.
    const SMALL: [f64; 15] = [
        0.08106146679532726,
        0.0413406959554093,
        0.02767792568499834,
        0.020790672103765093,
        0.016644691189821193,
        0.013876128823070748,
        0.01189670994589177,
        0.010411265261972096,
        0.009255462182712733,
        0.00833056343336287,
        0.007573675487951841,
        0.00694284010720953,
        0.006408994188004207,
        0.0059513701127588475,
        0.005554733551962801,
    ];
    if n <= 15.0 {
        debug_assert!(n >= 1.0 && n == n.floor());
        return SMALL[n as usize - 1];
    }
    // Σ B₂ₖ/(2k(2k − 1) n^(2k−1)) to k = 7: 1/(12n) − 1/(360n³) + 1/(1260n⁵) − 1/(1680n⁷)
    // + 1/(1188n⁹) − 691/(360360n¹¹) + 1/(156n¹³); the first omitted term, 3617/(122400n¹⁵),
    // is 3e-20 at n = 16, far below an ulp of δ(16) ≈ 5e-3.
    const SERIES: [f64; 7] = [
        1.0 / 12.0,
        -1.0 / 360.0,
        1.0 / 1260.0,
        -1.0 / 1680.0,
        1.0 / 1188.0,
        -691.0 / 360360.0,
        1.0 / 156.0,
    ];
    let inv_nn = 1.0 / (n * n);
    SERIES.iter().rev().fold(0.0, |acc, c| acc * inv_nn + c) / n
}

/// D(x, m) = x ln(x/m) + m − x ≥ 0.
fn deviance_term(x: f64, m: f64) -> f64 {
    if (x - m).abs() < 0.1 * (x + m) {
        // Near x = m the direct form is a difference of large, almost equal terms; expand in
        // v = (x − m)/(x + m) instead: D = (x − m) v + 2x Σ_{j≥1} v^(2j+1)/(2j + 1).
        let v = (x - m) / (x + m);
        let v2 = v * v;
        let mut sum = (x - m) * v;
        let mut power = 2.0 * x * v;
        let mut j = 1.0;
        loop {
            power *= v2;
            let next = sum + power / (2.0 * j + 1.0);
            if next == sum {
                return sum;
            }
            sum = next;
            j += 1.0;
        }
    } else {
        x * (x / m).ln() + m - x
    }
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
    let has_ties = tie_sizes.iter().any(|&t| t > 1);
    let p = if n <= WILCOXON_EXACT_MAX_N && !has_ties {
        signed_rank_exact_p(n, w_plus as usize)
    } else {
        signed_rank_normal_p(n, w_plus, &tie_sizes)
    };
    let mut sorted = diffs.to_vec();
    sorted.sort_by(f64::total_cmp);
    Some(WilcoxonResult {
        n,
        w_plus,
        p,
        median_diff: quantile_sorted(&sorted, 0.5)?,
    })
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
fn signed_rank_normal_p(n: usize, w_plus: f64, tie_sizes: &[usize]) -> f64 {
    let nf = n as f64;
    let mean = nf * (nf + 1.0) / 4.0;
    let ties: f64 = tie_sizes
        .iter()
        .map(|&t| {
            let t = t as f64;
            t * t * t - t
        })
        .sum();
    let var = nf * (nf + 1.0) * (2.0 * nf + 1.0) / 24.0 - ties / 48.0;
    // Clamped at 0: a W⁺ within 0.5 of the mean (possible with average ranks) gives p = 1,
    // where an unconditional correction would overshoot the mean and give p slightly below 1.
    let z = ((w_plus - mean).abs() - 0.5).max(0.0) / var.sqrt();
    (2.0 * normal_cdf(-z)).min(1.0)
}

/// Spearman's rank correlation coefficient ρ: the Pearson correlation of the average ranks of
/// `x` and of `y` (ties share the mean of the ranks they span).
///
/// Returns `None` when the lengths differ, there are fewer than two pairs, either side is
/// constant (ρ undefined), or any value is NaN.
///
/// Reference: C. Spearman (1904), "The proof and measurement of association between two
/// things", American Journal of Psychology 15, 72–101.
pub fn spearman(x: &[f64], y: &[f64]) -> Option<f64> {
    if x.len() != y.len() || x.len() < 2 || x.iter().chain(y).any(|v| v.is_nan()) {
        return None;
    }
    let rx = average_ranks(x);
    let ry = average_ranks(y);
    // Average ranks always sum to n(n + 1)/2, so the mean is exact without summing.
    let mean = (x.len() as f64 + 1.0) / 2.0;
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in rx.iter().zip(&ry) {
        let (da, db) = (a - mean, b - mean);
        sxy += da * db;
        sxx += da * da;
        syy += db * db;
    }
    if sxx == 0.0 || syy == 0.0 {
        return None;
    }
    Some((sxy / (sxx * syy).sqrt()).clamp(-1.0, 1.0))
}

/// 1-based ranks of `values` in ascending order; equal values get the mean of the ranks they
/// would occupy (the "average" or "fractional" ranking, R's `rank(ties.method = "average")`,
/// SciPy's `rankdata(method="average")`).
///
/// Order is [`f64::total_cmp`] and ties are `==`, so −0.0 and 0.0 tie, while every NaN is its
/// own group (a positive NaN ranks above +∞).
pub fn average_ranks(values: &[f64]) -> Vec<f64> {
    ranks_and_ties(values).0
}

/// Average ranks plus the size of every tie group (1 for an untied value).
fn ranks_and_ties(values: &[f64]) -> (Vec<f64>, Vec<usize>) {
    let n = values.len();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let mut ranks = vec![0.0; n];
    let mut tie_sizes = Vec::new();
    let mut i = 0;
    while i < n {
        let mut j = i + 1;
        while j < n && values[order[j]] == values[order[i]] {
            j += 1;
        }
        // Sorted positions i..j hold ranks i + 1 ..= j.
        let rank = (i + 1 + j) as f64 / 2.0;
        for &k in &order[i..j] {
            ranks[k] = rank;
        }
        tie_sizes.push(j - i);
        i = j;
    }
    (ranks, tie_sizes)
}

// W. J. Cody's rational Chebyshev approximations for erf/erfc (netlib SPECFUN `CALERF`).
const CODY_THRESHOLD: f64 = 0.46875;
const CODY_A: [f64; 5] = [
    3.1611237438705655,
    113.86415415105016,
    377.485237685302,
    3209.3775891384694,
    0.18577770618460315,
];
const CODY_B: [f64; 4] = [
    23.601290952344122,
    244.02463793444417,
    1282.6165260773723,
    2844.236833439171,
];
const CODY_C: [f64; 9] = [
    0.5641884969886701,
    8.883149794388377,
    66.11919063714163,
    298.6351381974001,
    881.952221241769,
    1712.0476126340707,
    2051.0783778260716,
    1230.3393547979972,
    2.1531153547440383e-8,
];
const CODY_D: [f64; 8] = [
    15.744926110709835,
    117.6939508913125,
    537.1811018620099,
    1621.3895745666903,
    3290.7992357334597,
    4362.619090143247,
    3439.3676741437216,
    1230.3393548037495,
];
const CODY_P: [f64; 6] = [
    0.30532663496123236,
    0.36034489994980445,
    0.12578172611122926,
    0.016083785148742275,
    0.0006587491615298378,
    0.016315387137302097,
];
const CODY_Q: [f64; 5] = [
    2.568520192289822,
    1.8729528499234604,
    0.5279051029514285,
    0.06051834131244132,
    0.0023352049762686918,
];

/// erf(x) for |x| ≤ 0.46875.
fn erf_near_zero(x: f64) -> f64 {
    let z = x * x;
    let mut num = CODY_A[4] * z;
    let mut den = z;
    for (a, b) in CODY_A[..3].iter().zip(&CODY_B[..3]) {
        num = (num + a) * z;
        den = (den + b) * z;
    }
    x * (num + CODY_A[3]) / (den + CODY_B[3])
}

/// R(y) = exp(y²) erfc(y) for y > 0.46875.
fn erfc_times_exp_sq(y: f64) -> f64 {
    // Beyond this Cody's asymptotic form has converged to its leading term in double precision.
    const HUGE: f64 = 6.71e7;
    let frac_1_sqrt_pi = 0.5 * FRAC_2_SQRT_PI;
    if y <= 4.0 {
        let mut num = CODY_C[8] * y;
        let mut den = y;
        for (c, d) in CODY_C[..7].iter().zip(&CODY_D[..7]) {
            num = (num + c) * y;
            den = (den + d) * y;
        }
        (num + CODY_C[7]) / (den + CODY_D[7])
    } else if y >= HUGE {
        frac_1_sqrt_pi / y
    } else {
        let z = 1.0 / (y * y);
        let mut num = CODY_P[5] * z;
        let mut den = z;
        for (p, q) in CODY_P[..4].iter().zip(&CODY_Q[..4]) {
            num = (num + p) * z;
            den = (den + q) * z;
        }
        (frac_1_sqrt_pi - z * (num + CODY_P[4]) / (den + CODY_Q[4])) / y
    }
}

/// exp(−c·a²) for c ∈ {1, ½}, a ≥ 0 moderate.
///
/// a² rounded would put a relative error of about a²·1e-16 into the result; splitting a into a
/// multiple of 1/16 (whose square is exact) and a small remainder keeps it near one ulp.
fn exp_neg_sq(a: f64, c: f64) -> f64 {
    let head = (a * 16.0).trunc() / 16.0;
    let rest = (a - head) * (a + head);
    (-c * head * head).exp() * (-c * rest).exp()
}

/// Complementary error function erfc(x) = 2/√π ∫ₓ^∞ e^(−t²) dt.
///
/// W. J. Cody's rational Chebyshev approximations on |x| ≤ 0.46875, (0.46875, 4] and (4, ∞),
/// with erfc(−x) = 2 − erfc(x). Against mpmath the relative error is below 1e-15 on
/// [−3, 26.5], i.e. down to the subnormal range; erfc reaches 0 near x = 27.3.
///
/// Reference: W. J. Cody (1969), "Rational Chebyshev approximations for the error function",
/// Mathematics of Computation 23, 631–637; netlib SPECFUN `CALERF`.
pub fn erfc(x: f64) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    let y = x.abs();
    if y <= CODY_THRESHOLD {
        return 1.0 - erf_near_zero(x);
    }
    // erfc(27) ≈ 5e-319 is the last representable decade; past it the split below would only
    // meet infinities.
    let tail = if y > 30.0 {
        0.0
    } else {
        exp_neg_sq(y, 1.0) * erfc_times_exp_sq(y)
    };
    if x < 0.0 { 2.0 - tail } else { tail }
}

/// Standard normal cumulative distribution function Φ(x) = ½ erfc(−x/√2).
///
/// The lower tail is computed directly (never as 1 − something), so Φ(x < 0) keeps full relative
/// accuracy (below 1e-15 against mpmath) until it leaves the normal range near x = −37.5, and
/// stays positive down to Φ(−38.4) ≈ 7e-323; below about −38.5 it is 0 because the true value
/// is not representable. The Gaussian factor is formed from x itself rather than from the
/// rounded x/√2, which would cost ~x² ulps in the tail.
///
/// Reference: as for [`erfc`] (Cody 1969); Φ(x) = ½ erfc(−x/√2) follows from t = −u/√2 in
/// Φ(x) = ∫_{−∞}^{x} e^(−u²/2) du / √(2π).
pub fn normal_cdf(x: f64) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    let a = x.abs();
    let y = a * FRAC_1_SQRT_2;
    if y <= CODY_THRESHOLD {
        return 0.5 + 0.5 * erf_near_zero(x * FRAC_1_SQRT_2);
    }
    let tail = if a > 40.0 {
        0.0
    } else {
        0.5 * exp_neg_sq(a, 0.5) * erfc_times_exp_sq(y)
    };
    if x < 0.0 { tail } else { 1.0 - tail }
}

const LANCZOS_G: f64 = 7.0;
const LANCZOS_COEFFICIENTS: [f64; 9] = [
    0.9999999999998099,
    676.5203681218851,
    -1259.1392167224028,
    771.3234287776531,
    -176.6150291621406,
    12.507343278686905,
    -0.13857109526572012,
    9.984369578019572e-6,
    1.5056327351493116e-7,
];
/// ½ ln(2π).
const HALF_LN_2PI: f64 = 0.9189385332046727;

/// |sin(πx)|, with the argument reduced exactly so that the result stays accurate near the
/// integers (where sin(π·x) of the rounded product would not).
fn abs_sin_pi(x: f64) -> f64 {
    // Exact: either the nearest integer is 0, or it is within a factor of two of x (Sterbenz).
    let r = x - x.round();
    (PI * r).sin().abs()
}

/// Natural logarithm of the absolute value of the gamma function, ln |Γ(x)|.
///
/// For x ≥ ½ the Lanczos approximation with g = 7 and nine coefficients (P. Godfrey's set):
///
/// ```text
/// Γ(x + 1) = √(2π) (x + g + ½)^(x + ½) e^(−(x + g + ½)) A_g(x),
/// A_g(x) = c₀ + Σ_{k=1}^{8} c_k / (x + k),
/// ```
///
/// For x < ½ the reflection formula Γ(x) Γ(1 − x) = π / sin(πx). Poles (x = 0, −1, −2, …)
/// give +∞, NaN gives NaN. Against mpmath the absolute error is below 2e-14 on [−20, 20]
/// (away from the poles) and the relative error a few 1e-16 for x ≥ 10³.
///
/// Reference: C. Lanczos (1964), "A precision approximation of the gamma function", SIAM J.
/// Numer. Anal. B 1, 86–96.
pub fn ln_gamma(x: f64) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    if x == f64::INFINITY {
        return f64::INFINITY;
    }
    if x < 0.5 {
        if x == x.floor() {
            return f64::INFINITY;
        }
        return (PI / abs_sin_pi(x)).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let t = x + LANCZOS_G + 0.5;
    let mut sum = LANCZOS_COEFFICIENTS[0];
    for (k, c) in LANCZOS_COEFFICIENTS.iter().enumerate().skip(1) {
        sum += c / (x + k as f64);
    }
    HALF_LN_2PI + (x + 0.5) * t.ln() - t + sum.ln()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_close(actual: f64, expected: f64, tol: f64) {
        assert!(
            (actual - expected).abs() <= tol,
            "{actual:e} differs from {expected:e} by more than {tol:e}"
        );
    }

    fn assert_rel(actual: f64, expected: f64, rel: f64) {
        assert!(
            ((actual - expected) / expected).abs() <= rel,
            "{actual:e} differs from {expected:e} by more than {rel:e} relative"
        );
    }

    // ---- Wilson ----

    #[test]
    fn wilson_8_of_10() {
        // Closed form evaluated with mpmath at 40 digits: 0.4901624715366417,
        // 0.9433178485456247 (0.4901624, 0.9433178 to seven digits).
        let (lo, hi) = wilson_interval(8, 10, Z95);
        assert_close(lo, 0.4901624715366417, 1e-12);
        assert_close(hi, 0.9433178485456247, 1e-12);
    }

    #[test]
    fn wilson_edges_are_exact() {
        // With s = 0 the formula reduces by hand to (0, z²/(n + z²)), with s = n to
        // (n/(n + z²), 1); mpmath: 0.2775327998628892 and 0.7224672001371108 for n = 10.
        let z2 = Z95 * Z95;
        let (lo, hi) = wilson_interval(0, 10, Z95);
        assert_eq!(lo, 0.0);
        assert_close(hi, z2 / (10.0 + z2), 1e-15);
        assert_close(hi, 0.2775327998628892, 1e-15);
        let (lo, hi) = wilson_interval(10, 10, Z95);
        assert_eq!(hi, 1.0);
        assert_close(lo, 10.0 / (10.0 + z2), 1e-15);
        assert_close(lo, 0.7224672001371108, 1e-15);
        assert_eq!(wilson_interval(0, 0, Z95), (0.0, 1.0));
    }

    #[test]
    fn wilson_bounds_are_where_the_score_test_is_on_the_edge() {
        // Definition of the interval: at an interior bound p₀, n(p̂ − p₀)² = z² p₀(1 − p₀).
        for &(s, n) in &[
            (1u64, 29u64),
            (8, 10),
            (81, 263),
            (500, 1000),
            (3, 1_000_000),
        ] {
            let p_hat = s as f64 / n as f64;
            let (lo, hi) = wilson_interval(s, n, Z95);
            assert!(lo < p_hat && p_hat < hi);
            for p0 in [lo, hi] {
                let lhs = n as f64 * (p_hat - p0).powi(2);
                let rhs = Z95 * Z95 * p0 * (1.0 - p0);
                assert_rel(lhs, rhs, 1e-9);
            }
        }
    }

    #[test]
    #[should_panic(expected = "successes")]
    fn wilson_rejects_more_successes_than_trials() {
        wilson_interval(11, 10, Z95);
    }

    // ---- quantiles and summary ----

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

    // ---- McNemar ----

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
    fn stirling_error_values() {
        // Table range: against the definition δ(n) = ln Γ(n + 1) − (n + ½) ln n + n − ½ ln 2π,
        // which only cancels mildly for n ≤ 15.
        for n in 1..=15u32 {
            let nf = f64::from(n);
            let direct = ln_gamma(nf + 1.0) - (nf + 0.5) * nf.ln() + nf - HALF_LN_2PI;
            assert_close(stirling_error(nf), direct, 1e-14);
        }
        // Series range: mpmath at 40 digits (the ln Γ form above would cancel to ~1e-13 here).
        let table = [
            (16.0, 0.0052076559196096404),
            (20.0, 0.004166319691996922),
            (30.0, 0.0027776749297526936),
            (48.0, 0.0017360859968765974),
            (60.0, 0.0013888760298270133),
        ];
        for (n, expected) in table {
            assert_rel(stirling_error(n), expected, 1e-15);
        }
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

    // ---- Wilcoxon ----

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

    // ---- normal CDF and erfc ----

    #[test]
    fn normal_cdf_reference_values() {
        assert_eq!(normal_cdf(0.0), 0.5);
        // Z95 is Φ⁻¹(0.975) rounded to 16 digits; mpmath: Φ(Z95) = 0.97499999999999998623.
        assert_close(normal_cdf(Z95), 0.975, 1e-12);
        // mpmath.ncdf at 40 digits: 2.8665157187919391167e-7 and 7.619853024160526066e-24.
        assert_rel(normal_cdf(-5.0), 2.866515718791939e-7, 1e-10);
        assert_rel(normal_cdf(-10.0), 7.619853024160527e-24, 1e-8);
        // mpmath.ncdf at 40 digits.
        let table = [
            (-1.0, 0.15865525393145705),
            (-3.0, 0.0013498980316300946),
            (-5.0, 2.866515718791939e-07),
            (-10.0, 7.619853024160525e-24),
            (-20.0, 2.7536241186062337e-89),
            (-37.5, 4.605353009581955e-308),
            (0.3, 0.6179114221889527),
            (-0.6, 0.2742531177500736),
            (2.5, 0.9937903346742238),
        ];
        for (x, expected) in table {
            assert_rel(normal_cdf(x), expected, 5e-15);
        }
        // mpmath: Φ(8) = 1 − 6.22e-16.
        assert_close(normal_cdf(8.0), 0.9999999999999993, 2e-16);
    }

    #[test]
    fn normal_cdf_far_tail_and_limits() {
        // mpmath: Φ(−38) = 2.88542835e-316, subnormal (so only ~8 digits survive).
        assert_rel(normal_cdf(-38.0), 2.88542835e-316, 1e-6);
        assert!(normal_cdf(-38.4) > 0.0);
        assert_eq!(normal_cdf(-40.0), 0.0);
        assert_eq!(normal_cdf(f64::NEG_INFINITY), 0.0);
        assert_eq!(normal_cdf(f64::INFINITY), 1.0);
        assert!(normal_cdf(f64::NAN).is_nan());
        // Tail monotone across the branch points 0.46875·√2 and 4·√2.
        let mut prev = 0.0;
        for i in 0..=4000 {
            let x = -40.0 + 0.01 * f64::from(i);
            let p = normal_cdf(x);
            assert!(p >= prev, "Φ not monotone at {x}");
            prev = p;
        }
    }

    #[test]
    fn normal_cdf_symmetry() {
        for i in 0..=800 {
            let x = 0.01 * f64::from(i);
            assert_close(normal_cdf(x) + normal_cdf(-x), 1.0, 2e-16);
        }
    }

    #[test]
    fn erfc_reference_values() {
        // mpmath.erfc at 40 digits.
        let table = [
            (0.3, 0.6713732405408726),
            (0.5, 0.4795001221869535),
            (1.0, 0.15729920705028513),
            (3.0, 2.209049699858544e-05),
            (4.5, 1.9661604415428876e-10),
            (10.0, 2.088487583762545e-45),
            (26.0, 5.663192408856143e-296),
            (-1.0, 1.8427007929497148),
        ];
        for (x, expected) in table {
            assert_rel(erfc(x), expected, 5e-15);
        }
        assert_eq!(erfc(0.0), 1.0);
        assert_eq!(erfc(30.0), 0.0);
        assert_eq!(erfc(f64::INFINITY), 0.0);
        assert_eq!(erfc(f64::NEG_INFINITY), 2.0);
    }

    // ---- Spearman ----

    #[test]
    fn spearman_monotone() {
        let x: Vec<f64> = (0..20).map(|i| f64::from(i) * 0.3).collect();
        let y: Vec<f64> = x.iter().map(|v| v.exp()).collect();
        assert_close(spearman(&x, &y).unwrap(), 1.0, 1e-15);
        let rev: Vec<f64> = x.iter().map(|v| -v * v * v).collect();
        assert_close(spearman(&x, &rev).unwrap(), -1.0, 1e-15);
    }

    #[test]
    fn spearman_textbook_example() {
        // IQ vs. hours of TV, Wikipedia "Spearman's rank correlation coefficient":
        // Σd² = 194, ρ = 1 − 6·194/(10·99) = −29/165.
        let x = [
            106.0, 86.0, 100.0, 101.0, 99.0, 103.0, 97.0, 113.0, 112.0, 110.0,
        ];
        let y = [7.0, 0.0, 27.0, 50.0, 28.0, 29.0, 20.0, 12.0, 6.0, 17.0];
        assert_close(spearman(&x, &y).unwrap(), -29.0 / 165.0, 1e-14);
    }

    #[test]
    fn spearman_with_ties() {
        // By hand: ranks x = [1, 2.5, 2.5, 4], y = [1, 3, 2, 4]; deviations from 2.5 are
        // [−1.5, 0, 0, 1.5] and [−1.5, .5, −.5, 1.5]; Sxy = 4.5, Sxx = 4.5, Syy = 5;
        // ρ = 4.5/√22.5 = √0.9.
        let rho = spearman(&[1.0, 2.0, 2.0, 3.0], &[1.0, 3.0, 2.0, 4.0]).unwrap();
        assert_close(rho, 0.9f64.sqrt(), 1e-15);
    }

    #[test]
    fn spearman_undefined_cases() {
        assert_eq!(spearman(&[1.0, 2.0], &[1.0]), None);
        assert_eq!(spearman(&[1.0], &[1.0]), None);
        assert_eq!(spearman(&[1.0, 2.0, 3.0], &[5.0, 5.0, 5.0]), None);
        assert_eq!(spearman(&[4.0, 4.0], &[1.0, 2.0]), None);
        assert_eq!(spearman(&[1.0, f64::NAN], &[1.0, 2.0]), None);
    }

    #[test]
    fn average_ranks_of_ties() {
        // By hand: 10 → 1; the three 20s share ranks 2, 3, 4 → 3; 30 → 5.
        assert_eq!(
            average_ranks(&[10.0, 20.0, 20.0, 30.0, 20.0]),
            vec![1.0, 3.0, 3.0, 5.0, 3.0]
        );
        assert_eq!(average_ranks(&[3.0, 1.0, 2.0]), vec![3.0, 1.0, 2.0]);
        assert_eq!(average_ranks(&[0.0, -0.0]), vec![1.5, 1.5]);
        assert!(average_ranks(&[]).is_empty());
    }

    // ---- ln Γ ----

    #[test]
    fn ln_gamma_reference_values() {
        // Γ(1) = Γ(2) = 1, Γ(½) = √π, Γ(10) = 9! = 362880.
        assert_close(ln_gamma(1.0), 0.0, 1e-15);
        assert_close(ln_gamma(2.0), 0.0, 1e-15);
        assert_close(ln_gamma(0.5), PI.sqrt().ln(), 1e-15);
        assert_close(ln_gamma(10.0), 362_880f64.ln(), 1e-13);
        // Reflection: Γ(−½) = −2√π.
        assert_close(ln_gamma(-0.5), (2.0 * PI.sqrt()).ln(), 1e-15);
        // mpmath.loggamma at 40 digits.
        assert_rel(ln_gamma(0.1), 2.252712651734206, 1e-15);
        assert_rel(ln_gamma(2.5), 0.2846828704729192, 1e-14);
        assert_rel(ln_gamma(1e-8), 18.42068073818021, 1e-15);
        assert_rel(ln_gamma(1_000_001.0), 12815518.384658169, 1e-15);
        assert_eq!(ln_gamma(0.0), f64::INFINITY);
        assert_eq!(ln_gamma(-3.0), f64::INFINITY);
        assert!(ln_gamma(f64::NAN).is_nan());
    }

    #[test]
    fn ln_gamma_100_5_by_recurrence() {
        // Γ(x + 1) = xΓ(x) from Γ(½) = √π: ln Γ(100.5) = ln √π + Σ_{k=0}^{99} ln(k + ½).
        // mpmath.loggamma(100.5) = 361.4355404677776215552519.
        let by_recurrence =
            PI.sqrt().ln() + (0..100).map(|k| (f64::from(k) + 0.5).ln()).sum::<f64>();
        assert_rel(ln_gamma(100.5), by_recurrence, 1e-14);
        assert_rel(ln_gamma(100.5), 361.4355404677776, 1e-15);
    }

    #[test]
    fn ln_gamma_matches_log_factorials() {
        // ln Γ(n + 1) = Σ_{k≤n} ln k.
        let mut ln_fact = 0.0;
        for n in 1..=170u32 {
            ln_fact += f64::from(n).ln();
            let got = ln_gamma(f64::from(n) + 1.0);
            assert_close(got, ln_fact, 1e-13 * ln_fact.max(1.0));
        }
    }
}
