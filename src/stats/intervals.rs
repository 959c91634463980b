//! Confidence intervals for a success rate: Wilson's score interval.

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::test_util::{assert_close, assert_rel};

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
}
