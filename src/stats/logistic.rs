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
fn deviance(eta: &[f64], y: &[bool]) -> f64 {
    // A term whose argument is bitwise that of the last term of its outcome is taken from it
    // (every term at the intercept-only start, where all η are β₀): the same numbers. One term
    // is kept per outcome, so that successes among failures do not break the runs.
    let mut last: [Option<(u64, f64)>; 2] = [None, None];
    eta.iter()
        .zip(y)
        .map(|(e, s)| {
            let z = if *s { -e } else { *e };
            once_per_run(&mut last[usize::from(*s)], z, |z| 2.0 * softplus(z))
        })
        .sum()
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

/// Fits the regression of `y` on the columns `x` (each one value per trial); `None` when it
/// does not converge (separated data) or the information is singular (a constant or
/// collinear column).
pub fn logistic(x: &[Vec<f64>], y: &[bool]) -> Option<LogisticFit> {
    let n = y.len();
    let p = x.len() + 1;
    let row = |i: usize, j: usize| if j == 0 { 1.0 } else { x[j - 1][i] };
    let successes = y.iter().filter(|s| **s).count() as f64;
    let rate = (successes + 0.5) / (n as f64 + 1.0);
    let mut beta = DVector::<f64>::zeros(p);
    beta[0] = (rate / (1.0 - rate)).ln();
    let predict = |b: &DVector<f64>| -> Vec<f64> {
        (0..n)
            .map(|i| (0..p).map(|j| b[j] * row(i, j)).sum())
            .collect()
    };
    let mut eta = predict(&beta);
    let mut previous = deviance(&eta, y);
    for iteration in 1..=MAX_ITERATIONS {
        // Summed in flat arrays (each cell over the trials in order, as into the matrices).
        let (mut upper, mut sums) = (vec![0.0; p * p], vec![0.0; p]);
        let mut last = None;
        for i in 0..n {
            let mu = once_per_run(&mut last, eta[i], mean);
            let w = mu * (1.0 - mu);
            let r = f64::from(u8::from(y[i])) - mu;
            for a in 0..p {
                let xa = row(i, a);
                sums[a] += r * xa;
                for b in a..p {
                    upper[a * p + b] += w * xa * row(i, b);
                }
            }
        }
        let info = DMatrix::<f64>::from_fn(p, p, |a, b| upper[a.min(b) * p + a.max(b)]);
        let score = DVector::<f64>::from_vec(sums);
        let chol = info.clone().cholesky()?;
        let mut step = chol.solve(&score);
        let decrement = step.dot(&(&info * &step));
        let mut halvings = 0;
        let current = loop {
            let next = &beta + &step;
            let e = predict(&next);
            let d = deviance(&e, y);
            if d.is_finite() && d <= previous * (1.0 + 1e-12) {
                beta = next;
                eta = e;
                break d;
            }
            halvings += 1;
            if halvings > 40 {
                return None;
            }
            step /= 2.0;
        };
        if halvings == 0 && decrement <= DECREMENT_TOLERANCE * current.max(1.0) {
            // The information at the estimate.
            let mut info = DMatrix::<f64>::zeros(p, p);
            for (i, e) in eta.iter().enumerate() {
                let mu = mean(*e);
                let w = mu * (1.0 - mu);
                for a in 0..p {
                    for b in 0..p {
                        info[(a, b)] += w * row(i, a) * row(i, b);
                    }
                }
            }
            let inv = info.cholesky()?.inverse();
            return Some(LogisticFit {
                beta: beta.iter().copied().collect(),
                covariance: (0..p)
                    .map(|a| (0..p).map(|b| inv[(a, b)]).collect())
                    .collect(),
                deviance: current,
                iterations: iteration,
            });
        }
        previous = current;
    }
    None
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
