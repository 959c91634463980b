//! Average (fractional) ranks and Spearman's rank correlation.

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
pub(super) fn ranks_and_ties(values: &[f64]) -> (Vec<f64>, Vec<usize>) {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::test_util::assert_close;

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
}
