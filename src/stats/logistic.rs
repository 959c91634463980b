//! Multivariable logistic regression of success on several predictors: logit P(success) =
//! β₀ + Σⱼ βⱼxⱼ, by Newton's method (Fisher scoring is Newton's for the canonical logit link)
//! with step halving, as [`super::glm`] fits one predictor. The covariance is the inverse
//! information (XᵀWX)⁻¹. Tested against statsmodels in `tests/margins.rs`.

use nalgebra::{DMatrix, DVector};

/// A fitted logistic regression.
#[derive(Clone, Debug, PartialEq)]
pub struct LogisticFit {
    /// β₀ (the intercept), then one coefficient per predictor.
    pub beta: Vec<f64>,
    /// (XᵀWX)⁻¹, intercept first.
    pub covariance: Vec<Vec<f64>>,
    /// −2 ln L.
    pub deviance: f64,
    pub iterations: u32,
}

const MAX_ITERATIONS: u32 = 100;
/// As for one predictor: the last full step moved β by at most √(1e-18 · deviance) standard
/// errors.
const DECREMENT_TOLERANCE: f64 = 1e-18;

/// ln(1 + e^x) without overflow.
fn softplus(x: f64) -> f64 {
    if x > 0.0 {
        x + (-x).exp().ln_1p()
    } else {
        x.exp().ln_1p()
    }
}

/// −2 ln L at linear predictors `eta`: Σ 2 ln(1 + e^(−η)) for successes, 2 ln(1 + e^η) for
/// failures.
#[cfg(test)]
fn deviance(eta: &[f64], y: &[bool]) -> f64 {
    let mut d = Deviance::default();
    for (e, s) in eta.iter().zip(y) {
        d.add(*e, *s);
    }
    d.sum
}

/// −2 ln L summed term by term, in trial order. A term whose argument is bitwise that of the
/// last term of its outcome is taken from it (every term at the intercept-only start, where
/// all η are β₀): the same numbers. One term is kept per outcome, so that successes among
/// failures do not break the runs.
struct Deviance {
    last: [Option<(u64, f64)>; 2],
    sum: f64,
}

impl Default for Deviance {
    fn default() -> Self {
        // As `Iterator::sum`, from −0.0.
        Deviance {
            last: [None, None],
            sum: -0.0,
        }
    }
}

impl Deviance {
    fn add(&mut self, e: f64, s: bool) {
        let z = if s { -e } else { e };
        self.sum += once_per_run(&mut self.last[usize::from(s)], z, |z| 2.0 * softplus(z));
    }
}

/// `f(z)`, or the value kept in `last` when `z` is bitwise the argument it was computed at.
#[inline]
fn once_per_run(last: &mut Option<(u64, f64)>, z: f64, f: impl FnOnce(f64) -> f64) -> f64 {
    match *last {
        Some((bits, v)) if bits == z.to_bits() => v,
        _ => {
            let v = f(z);
            *last = Some((z.to_bits(), v));
            v
        }
    }
}

/// μ = 1/(1 + e^(−η)), the success probability at linear predictor η.
fn mean(eta: f64) -> f64 {
    1.0 / (1.0 + (-eta).exp())
}

/// Why a pass over rows kept elsewhere (a spilled file) failed.
pub use super::glm::ScanError;

/// A regression's predictors, one row per trial (without the intercept), read from the first
/// as often as the fit needs.
pub trait Rows: Sync {
    /// Predictors per row.
    fn width(&self) -> usize;
    /// Hands every row to `f`, in trial order.
    fn scan(&self, f: &mut dyn FnMut(&[f64])) -> Result<(), ScanError>;
}

/// Columns in memory, read as rows.
struct Columns<'a>(&'a [Vec<f64>]);

impl Rows for Columns<'_> {
    fn width(&self) -> usize {
        self.0.len()
    }
    fn scan(&self, f: &mut dyn FnMut(&[f64])) -> Result<(), ScanError> {
        let n = self.0.first().map_or(0, Vec::len);
        let mut row = vec![0.0; self.0.len()];
        for i in 0..n {
            for (r, c) in row.iter_mut().zip(self.0) {
                *r = c[i];
            }
            f(&row);
        }
        Ok(())
    }
}

/// Fits the regression of `y` on the columns `x` (each one value per trial); `None` when it
/// does not converge (separated data) or the information is singular (a constant or
/// collinear column).
pub fn logistic(x: &[Vec<f64>], y: &[bool]) -> Option<LogisticFit> {
    logistic_rows(&Columns(x), &|i| y[i], y.len()).expect("rows in memory")
}

/// The linear predictor β₀ + Σ βⱼ xⱼ of one row, summed as an iterator sums.
fn linear(b: &DVector<f64>, row: &[f64]) -> f64 {
    (0..b.len())
        .map(|j| b[j] * if j == 0 { 1.0 } else { row[j - 1] })
        .sum()
}

/// −2 ln L at β, one pass.
fn deviance_at(
    x: &dyn Rows,
    y: &(dyn Fn(usize) -> bool + Sync),
    b: &DVector<f64>,
) -> Result<f64, ScanError> {
    let (mut d, mut i) = (Deviance::default(), 0);
    x.scan(&mut |row| {
        d.add(linear(b, row), y(i));
        i += 1;
    })?;
    Ok(d.sum)
}

/// The information XᵀWX (its upper triangle, flat) and the score at β, one pass (each cell
/// summed over the trials in order).
fn step_sums(
    x: &dyn Rows,
    y: &(dyn Fn(usize) -> bool + Sync),
    b: &DVector<f64>,
) -> Result<(Vec<f64>, Vec<f64>), ScanError> {
    let p = b.len();
    let (mut upper, mut sums) = (vec![0.0; p * p], vec![0.0; p]);
    let (mut last, mut i) = (None, 0);
    x.scan(&mut |row| {
        let at = |j: usize| if j == 0 { 1.0 } else { row[j - 1] };
        let mu = once_per_run(&mut last, linear(b, row), mean);
        let w = mu * (1.0 - mu);
        let r = f64::from(u8::from(y(i))) - mu;
        for a in 0..p {
            let xa = at(a);
            sums[a] += r * xa;
            for c in a..p {
                upper[a * p + c] += w * xa * at(c);
            }
        }
        i += 1;
    })?;
    Ok((upper, sums))
}

/// The information at β, whole, one pass.
fn information(x: &dyn Rows, b: &DVector<f64>) -> Result<DMatrix<f64>, ScanError> {
    let p = b.len();
    let mut info = DMatrix::<f64>::zeros(p, p);
    x.scan(&mut |row| {
        let at = |j: usize| if j == 0 { 1.0 } else { row[j - 1] };
        let mu = mean(linear(b, row));
        let w = mu * (1.0 - mu);
        for a in 0..p {
            for c in 0..p {
                info[(a, c)] += w * at(a) * at(c);
            }
        }
    })?;
    Ok(info)
}

/// [`logistic`] of `n` rows read pass by pass, `y(i)` trial i's success.
pub fn logistic_rows(
    x: &dyn Rows,
    y: &(dyn Fn(usize) -> bool + Sync),
    n: usize,
) -> Result<Option<LogisticFit>, ScanError> {
    let p = x.width() + 1;
    let successes = (0..n).filter(|i| y(*i)).count() as f64;
    let rate = (successes + 0.5) / (n as f64 + 1.0);
    let mut beta = DVector::<f64>::zeros(p);
    beta[0] = (rate / (1.0 - rate)).ln();
    let mut previous = deviance_at(x, y, &beta)?;
    for iteration in 1..=MAX_ITERATIONS {
        let (upper, sums) = step_sums(x, y, &beta)?;
        let info = DMatrix::<f64>::from_fn(p, p, |a, b| upper[a.min(b) * p + a.max(b)]);
        let score = DVector::<f64>::from_vec(sums);
        let Some(chol) = info.clone().cholesky() else {
            return Ok(None);
        };
        let mut step = chol.solve(&score);
        let decrement = step.dot(&(&info * &step));
        let mut halvings = 0;
        let current = loop {
            let next = &beta + &step;
            let d = deviance_at(x, y, &next)?;
            if d.is_finite() && d <= previous * (1.0 + 1e-12) {
                beta = next;
                break d;
            }
            halvings += 1;
            if halvings > 40 {
                return Ok(None);
            }
            step /= 2.0;
        };
        if halvings == 0 && decrement <= DECREMENT_TOLERANCE * current.max(1.0) {
            // The information at the estimate.
            let Some(chol) = information(x, &beta)?.cholesky() else {
                return Ok(None);
            };
            let inv = chol.inverse();
            return Ok(Some(LogisticFit {
                beta: beta.iter().copied().collect(),
                covariance: (0..p)
                    .map(|a| (0..p).map(|b| inv[(a, b)]).collect())
                    .collect(),
                deviance: current,
                iterations: iteration,
            }));
        }
        previous = current;
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::glm::{Grouped, Link, fit};
    use crate::stats::test_util::assert_rel;

    #[test]
    fn one_predictor_agrees_with_the_one_predictor_fit() {
        // The same model fitted two ways: this module's Newton on one column, and the GLM
        // module's IRLS on grouped data.
        let x: Vec<f64> = (0..400).map(|i| f64::from(i % 20)).collect();
        let y: Vec<bool> = (0..400u32)
            .map(|i| (i * 7919 % 13) > (i % 20) / 3)
            .collect();
        let multi = logistic(std::slice::from_ref(&x), &y).expect("converges");
        let one = fit(Link::Logit, &Grouped::of_trials(&x, &y)).expect("converges");
        for j in 0..2 {
            assert_rel(multi.beta[j], one.beta[j], 1e-9);
            for k in 0..2 {
                assert_rel(multi.covariance[j][k], one.covariance[j][k], 1e-8);
            }
        }
        assert_rel(multi.deviance, one.deviance, 1e-12);
    }

    #[test]
    fn a_deviance_that_reuses_the_last_term_gives_every_bit_of_one_that_does_not() {
        let y: Vec<bool> = (0..50u32).map(|i| i % 3 == 0).collect();
        // Every η equal (the start), runs of equal η, and every η different.
        for eta in [
            vec![-2.7; 50],
            (0..50)
                .map(|i| f64::from(i / 4) * 0.3 - 1.0)
                .collect::<Vec<_>>(),
            (0..50).map(|i| f64::from(i) * 0.11 - 2.0).collect(),
        ] {
            let afresh: f64 = eta
                .iter()
                .zip(&y)
                .map(|(e, s)| 2.0 * softplus(if *s { -e } else { *e }))
                .sum();
            assert_eq!(deviance(&eta, &y).to_bits(), afresh.to_bits());
        }
    }

    #[test]
    fn separated_or_collinear_data_have_no_fit() {
        let x = vec![vec![1.0, 2.0, 3.0, 4.0]];
        assert!(logistic(&x, &[true, true, false, false]).is_none());
        let twice = vec![vec![1.0, 2.0, 3.0, 4.0], vec![2.0, 4.0, 6.0, 8.0]];
        assert!(logistic(&twice, &[true, false, true, false]).is_none());
    }
}
