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
    let (rx, ry) = (average_ranks(x), average_ranks(y));
    pearson_of_ranks(x.len(), rx.into_iter().zip(ry))
}

/// The Pearson correlation of two rankings of the same n ≥ 2 items (average ranks), given
/// as (x rank, y rank) pairs: the sums of [`spearman_of_sums`], exact.
fn pearson_of_ranks(n: usize, pairs: impl Iterator<Item = (f64, f64)>) -> Option<f64> {
    // An average rank is a multiple of ½: its doubled deviation from the mean rank (n + 1)/2
    // is an integer.
    let deviation = |r: f64| (2.0 * r) as i64 - (n as i64 + 1);
    let (mut sxy, mut sxx, mut syy) = (0i128, 0i128, 0i128);
    for (a, b) in pairs {
        let (da, db) = (i128::from(deviation(a)), i128::from(deviation(b)));
        sxy += da * db;
        sxx += da * da;
        syy += db * db;
    }
    spearman_of_sums(n as u64, sxy, sxx, syy)
}

/// Spearman's ρ of n items from the sums of products of their doubled rank deviations
/// dx = 2 r_x − (n + 1), dy likewise: Σ dx dy / √(Σ dx² Σ dy²). The sums are exact integers,
/// so ρ is the same number whatever order they were summed in; `None` with fewer than two
/// items or a constant side.
pub fn spearman_of_sums(n: u64, sxy: i128, sxx: i128, syy: i128) -> Option<f64> {
    if n < 2 || sxx == 0 || syy == 0 {
        return None;
    }
    // Quarters of the sums: the deviations' own (r − mean) sums, as they were summed in f64
    // (exact below 2⁵¹, where the quotient is the same number).
    let (sxy, sxx, syy) = (sxy as f64 / 4.0, sxx as f64 / 4.0, syy as f64 / 4.0);
    Some((sxy / (sxx * syy).sqrt()).clamp(-1.0, 1.0))
}

/// A key whose unsigned order is [`f64::total_cmp`]'s (the IEEE 754 totalOrder trick: flip
/// every bit of a negative number, only the sign bit of a positive one).
#[inline]
pub(super) fn total_order_key(v: f64) -> u64 {
    let b = v.to_bits();
    if b >> 63 == 1 { !b } else { b | (1 << 63) }
}

/// The inverse of [`total_order_key`].
#[inline]
pub(super) fn from_total_order_key(k: u64) -> f64 {
    f64::from_bits(if k >> 63 == 1 { k & !(1 << 63) } else { !k })
}

/// Columns this long are sorted on every core.
pub(super) const PARALLEL_SORT: usize = 1 << 16;

/// Indices of `values` in [`f64::total_cmp`] order (the order of equal values unspecified).
pub(super) fn sorted_order(values: &[f64]) -> Vec<u32> {
    assert!(values.len() <= u32::MAX as usize, "at most 2^32 values");
    let mut keyed: Vec<(u64, u32)> = values
        .iter()
        .enumerate()
        .map(|(i, v)| (total_order_key(*v), i as u32))
        .collect();
    if keyed.len() >= PARALLEL_SORT {
        // On every core: the statistics run once the device is done, with the CPU to
        // themselves. Ties are bitwise-equal values, so the unstable order does not matter.
        use rayon::slice::ParallelSliceMut;
        keyed.par_sort_unstable_by_key(|(k, _)| *k);
    } else {
        radix_sort(&mut keyed);
    }
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// Sorts (key, payload) pairs by key, stably: an LSD radix sort on bytes, which skips the
/// bytes every key shares (the sign and exponent bytes of a metric's values, often). Linear
/// in n, several times faster than a comparison sort on the columns of a large campaign.
pub(super) fn radix_sort(items: &mut Vec<(u64, u32)>) {
    if items.len() < 256 {
        items.sort_by_key(|(k, _)| *k);
        return;
    }
    let mut counts = [[0usize; 256]; 8];
    for (k, _) in items.iter() {
        for (d, c) in counts.iter_mut().enumerate() {
            c[((k >> (8 * d)) & 0xff) as usize] += 1;
        }
    }
    let mut buffer = vec![(0u64, 0u32); items.len()];
    for (d, c) in counts.iter().enumerate() {
        // Every key has the same byte here: the pass would not move anything.
        if c.contains(&items.len()) {
            continue;
        }
        let mut next = [0usize; 256];
        let mut sum = 0;
        for (b, n) in c.iter().enumerate() {
            next[b] = sum;
            sum += n;
        }
        for item in items.iter() {
            let b = ((item.0 >> (8 * d)) & 0xff) as usize;
            buffer[next[b]] = *item;
            next[b] += 1;
        }
        std::mem::swap(items, &mut buffer);
    }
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
    let order = sorted_order(values);
    let mut ranks = vec![0.0; n];
    let mut tie_sizes = Vec::new();
    let mut i = 0;
    while i < n {
        let mut j = i + 1;
        while j < n && values[order[j] as usize] == values[order[i] as usize] {
            j += 1;
        }
        // Sorted positions i..j hold ranks i + 1 ..= j.
        let rank = (i + 1 + j) as f64 / 2.0;
        for &k in &order[i..j] {
            ranks[k as usize] = rank;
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
    fn total_order_keys_sort_as_total_cmp() {
        let v = [
            f64::NAN,
            -f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            -0.0,
            0.0,
            -1.5,
            1.5,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            1e-310,
        ];
        for a in v {
            for b in v {
                assert_eq!(
                    total_order_key(a).cmp(&total_order_key(b)),
                    a.total_cmp(&b),
                    "{a} {b}"
                );
            }
        }
    }

    #[test]
    fn radix_sort_sorts_by_key_and_keeps_ties_in_order() {
        let mut s = 99u64;
        let mut items: Vec<(u64, u32)> = (0..5000)
            .map(|i| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                // Few distinct high bytes, many ties: the skipped passes and stability matter.
                ((s >> 40) % 300 + (7 << 56), i)
            })
            .collect();
        let mut expected = items.clone();
        expected.sort_by_key(|(k, _)| *k);
        radix_sort(&mut items);
        assert_eq!(items, expected);
        for v in [-2.5, -0.0, 0.0, 1e-310, f64::INFINITY, f64::NAN] {
            assert_eq!(
                from_total_order_key(total_order_key(v)).to_bits(),
                v.to_bits()
            );
        }
    }

    #[test]
    fn large_columns_rank_as_small_ones() {
        // Above PARALLEL_SORT: the parallel sort gives the ranks an index sort gives.
        let n = PARALLEL_SORT + 123;
        let v: Vec<f64> = (0..n)
            .map(|i| f64::from((i as u32 * 7919) % 5000) - 2500.0)
            .collect();
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
        let ranks = average_ranks(&v);
        // Each value appears n / 5000 or n / 5000 + 1 times: its rank is the mean position.
        let mut i = 0;
        while i < n {
            let mut j = i;
            while j < n && v[order[j]] == v[order[i]] {
                j += 1;
            }
            for &k in &order[i..j] {
                assert_eq!(ranks[k], (i + 1 + j) as f64 / 2.0);
            }
            i = j;
        }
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
