//! Binomial GLMs of success on one predictor, `P(success) = F(β₀ + β₁x)` with the logit or the
//! probit link, and the robustness margin they give: the predictor value at which the fitted
//! success equals a level, with a one-sided confidence bound.
//!
//! - **Fit**: iteratively reweighted least squares (Fisher scoring) with step halving, started
//!   at the intercept-only estimate, iterated until a full step moves β by less than
//!   √(1e-18 · deviance) standard errors. The model-based covariance is the inverse *expected* information (XᵀWX)⁻¹, as
//!   statsmodels' GLM reports it for both links.
//! - **Cluster-robust covariance** for observations clustered by trial (with common random
//!   numbers trial i has the same draws at every sweep point): the sandwich H⁻¹ M H⁻¹ with the
//!   *observed* Hessian H and the small-sample factor G/(G−1) · (N−1)/(N−K), exactly what
//!   statsmodels computes for `GLM(...).fit(cov_type="cluster")`. It needs only the joint success
//!   counts of every pair of groups, so a sweep's points never have to be held trial by trial.
//! - **The margin's bound** is Fieller's: the set of x with (β₀ + β₁x − θ)² ≤ z² Var(β₀ + β₁x),
//!   θ = g(level), z the one-sided normal quantile. It is a bounded interval only when the slope
//!   is determined (β₁² > z² Var β₁); otherwise no bound exists and we say so rather than
//!   report the delta method's symmetric interval, which is too narrow exactly then.
//!
//! Pure functions, f64 throughout; the tests compare with statsmodels (`tests/margins.rs`) and
//! check the bound's coverage on synthetic data with a known curve.

use super::special::{chi2_sf, inverse_mills, normal_cdf, normal_pdf, normal_quantile};
use serde::{Deserialize, Serialize};

/// The link between the linear predictor and the success probability.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Link {
    Logit,
    Probit,
}

/// A symmetric 2 × 2 matrix, row-major.
pub type Mat2 = [[f64; 2]; 2];

/// What the link gives at one linear predictor η.
#[derive(Clone, Copy)]
struct AtEta {
    /// μ = F(η) and 1 − μ, each computed directly (never as 1 − the other).
    mu: f64,
    one_minus_mu: f64,
    /// dμ/dη.
    f: f64,
    /// c = f / (μ(1 − μ)), the score's factor: (k − mμ)c is ∂ℓ/∂η. Computed without the
    /// quotient of two underflowing tails (it stays finite where μ rounds to 0 or 1).
    c: f64,
    /// dc/dη, the observed-information correction (0 for the logit).
    g_slope: f64,
}

impl Link {
    pub const ALL: [Link; 2] = [Link::Logit, Link::Probit];

    pub fn name(self) -> &'static str {
        match self {
            Link::Logit => "logit",
            Link::Probit => "probit",
        }
    }

    /// g(p), the linear predictor at which the success probability is p.
    pub fn of(self, p: f64) -> f64 {
        match self {
            Link::Logit => (p / (1.0 - p)).ln(),
            Link::Probit => normal_quantile(p),
        }
    }

    /// F(η), the success probability.
    pub fn mean(self, eta: f64) -> f64 {
        self.at(eta).mu
    }

    fn at(self, eta: f64) -> AtEta {
        match self {
            Link::Logit => {
                // One exponential: e = exp(−|η|), μ and 1 − μ as 1/(1 + e) and e/(1 + e).
                let e = (-eta.abs()).exp();
                let (near, far) = (1.0 / (1.0 + e), e / (1.0 + e));
                let (mu, one_minus_mu) = if eta >= 0.0 { (near, far) } else { (far, near) };
                AtEta {
                    mu,
                    one_minus_mu,
                    f: mu * one_minus_mu,
                    c: 1.0,
                    g_slope: 0.0,
                }
            }
            Link::Probit => {
                // One tail Φ(−|η|), accurate, and the other side as its complement.
                let a = eta.abs();
                let tail = normal_cdf(-a);
                let (mu, one_minus_mu) = if eta < 0.0 {
                    (tail, 1.0 - tail)
                } else {
                    (1.0 - tail, tail)
                };
                let f = normal_pdf(eta);
                // c = φ/(Φ(η)Φ(−η)) = (φ(|η|)/Φ(−|η|)) / Φ(|η|), even in η; past the tail's
                // underflow the inverse Mills ratio comes from erfcx.
                let mills = if tail > 1e-300 {
                    f / tail
                } else {
                    inverse_mills(a)
                };
                let c = mills / (1.0 - tail);
                // f' = −ηf and (μ(1 − μ))' = f(1 − 2μ): c' = −ηc − c²(1 − 2μ).
                let g_slope = -eta * c - c * c * (one_minus_mu - mu);
                AtEta {
                    mu,
                    one_minus_mu,
                    f,
                    c,
                    g_slope,
                }
            }
        }
    }
}

/// Binomial data grouped by observation: `m[j]` trials at predictor `x[j]`, `k[j]` of them
/// successes. Values of x may repeat (a sweep with another key swept beside this one).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Grouped {
    pub x: Vec<f64>,
    pub m: Vec<f64>,
    pub k: Vec<f64>,
}

/// Why a pass over observations kept elsewhere (a spilled file) failed.
pub type ScanError = Box<dyn std::error::Error + Send + Sync>;

/// One group of binomial observations: `m` trials at predictor `x`, `k` of them successes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Group {
    pub x: f64,
    pub m: f64,
    pub k: f64,
}

/// Grouped binomial observations in ascending x, read from the first as often as a fit needs:
/// [`Grouped`] in memory, or a file the statistics spilled.
pub trait Observations: Sync {
    /// Hands every group to `f` in order, a run of them at a time.
    fn scan(&self, f: &mut dyn FnMut(&[Group])) -> Result<(), ScanError>;

    /// Hands `f` every group's (`key(x)`, m) in ascending order of the key (`total_cmp`; the
    /// order within equal keys is not kept): sorted in memory here, spilled by observations
    /// that are.
    fn sorted_by(
        &self,
        key: &mut dyn FnMut(f64) -> f64,
        f: &mut dyn FnMut(f64, f64),
    ) -> Result<(), ScanError> {
        let mut groups = Vec::new();
        self.scan(&mut |run| groups.extend(run.iter().map(|g| (key(g.x), g.m))))?;
        groups.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (k, m) in groups {
            f(k, m);
        }
        Ok(())
    }
}

impl Observations for Grouped {
    fn scan(&self, f: &mut dyn FnMut(&[Group])) -> Result<(), ScanError> {
        let mut run = Vec::with_capacity(1024);
        for ((x, m), k) in self.x.iter().zip(&self.m).zip(&self.k) {
            run.push(Group {
                x: *x,
                m: *m,
                k: *k,
            });
            if run.len() == run.capacity() {
                f(&run);
                run.clear();
            }
        }
        f(&run);
        Ok(())
    }
}

/// `f` of every group of `data`, in order.
fn each(data: &dyn Observations, f: &mut impl FnMut(&Group)) -> Result<(), ScanError> {
    data.scan(&mut |run| run.iter().for_each(&mut *f))
}

/// What one pass tells of observations before any fit: their size, the range of x and the
/// extremes of x among the groups with a success and with a failure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shape {
    pub groups: usize,
    pub trials: f64,
    pub successes: f64,
    /// The smallest and largest x.
    pub range: Option<(f64, f64)>,
    with_success: (f64, f64),
    with_failure: (f64, f64),
}

impl Shape {
    pub fn of(data: &dyn Observations) -> Result<Shape, ScanError> {
        // As `Iterator::sum` and the folds of min and max, in group order.
        let (mut trials, mut successes) = (-0.0, -0.0);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let none = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut s, mut f, mut groups) = (none, none, 0);
        each(data, &mut |&Group { x, m, k }| {
            groups += 1;
            trials += m;
            successes += k;
            lo = lo.min(x);
            hi = hi.max(x);
            if k > 0.0 {
                s = (s.0.min(x), s.1.max(x));
            }
            if k < m {
                f = (f.0.min(x), f.1.max(x));
            }
        })?;
        Ok(Shape {
            groups,
            trials,
            successes,
            range: (lo <= hi).then_some((lo, hi)),
            with_success: s,
            with_failure: f,
        })
    }

    /// Why no margin can be fitted to these data, before any fit: every trial succeeded, none
    /// did, x takes one value, or x separates successes from failures (completely, or with
    /// one shared value: the likelihood then has no maximum, the slope runs to infinity).
    pub fn degenerate(&self) -> Option<Undefined> {
        let (n, s) = (self.trials, self.successes);
        if n == 0.0 {
            return Some(Undefined::NoTrials);
        }
        if s == n {
            return Some(Undefined::AllSucceeded);
        }
        if s == 0.0 {
            return Some(Undefined::NoneSucceeded);
        }
        let (lo, hi) = self.range.expect("trials");
        if lo == hi {
            return Some(Undefined::OneValue);
        }
        let ((s_min, s_max), (f_min, f_max)) = (self.with_success, self.with_failure);
        if s_max < f_min || f_max < s_min {
            Some(Undefined::Separated)
        } else if s_max == f_min || f_max == s_min {
            Some(Undefined::QuasiSeparated)
        } else {
            None
        }
    }
}

impl Grouped {
    /// One observation per trial, trials with equal x grouped (ascending x). NaN values of x
    /// (the key does not apply to the trial) are left out.
    pub fn of_trials(x: &[f64], success: &[bool]) -> Grouped {
        let mut pairs: Vec<(f64, bool)> = x
            .iter()
            .zip(success)
            .filter(|(v, _)| !v.is_nan())
            .map(|(v, s)| (*v, *s))
            .collect();
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let sorted: Vec<f64> = pairs.iter().map(|p| p.0).collect();
        Grouped::of_sorted(&sorted, pairs.iter().map(|p| p.1))
    }

    /// As [`Grouped::of_trials`] from values already sorted ascending (no NaN), with the
    /// success of each: the sort of a column is shared by every law.
    pub fn of_sorted(x: &[f64], success: impl Iterator<Item = bool>) -> Grouped {
        let mut out = Grouped::default();
        for (v, s) in x.iter().zip(success) {
            if out.x.last() != Some(v) {
                out.x.push(*v);
                out.m.push(0.0);
                out.k.push(0.0);
            }
            *out.m.last_mut().expect("pushed") += 1.0;
            *out.k.last_mut().expect("pushed") += f64::from(u8::from(s));
        }
        out
    }

    fn shape(&self) -> Shape {
        Shape::of(self).expect("observations in memory")
    }

    pub fn trials(&self) -> f64 {
        self.shape().trials
    }

    pub fn successes(&self) -> f64 {
        self.shape().successes
    }

    /// The smallest and largest x.
    pub fn range(&self) -> Option<(f64, f64)> {
        self.shape().range
    }

    /// [`Shape::degenerate`] of these data.
    pub fn degenerate(&self) -> Option<Undefined> {
        self.shape().degenerate()
    }
}

/// Why a margin is not a number.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Undefined {
    NoTrials,
    /// Every trial succeeded: no curve to cross the level.
    AllSucceeded,
    NoneSucceeded,
    /// The predictor took a single value.
    OneValue,
    /// Successes and failures lie on either side of a value of x: no maximum likelihood.
    Separated,
    /// As separated, with one value of x shared by both.
    QuasiSeparated,
    /// The fit did not converge.
    NotConverged,
    /// The key has no direction (a setting): no side of the crossing is the safe one.
    NoDirection,
    /// The fitted slope says success grows with an error (or falls with a resource).
    WrongDirection,
    /// The fitted curve crosses the level outside the observed values of x.
    OutsideRange,
    /// The slope is not determined at this confidence (β₁² ≤ z² Var β₁): Fieller's set is
    /// unbounded, so no bound exists.
    SlopeUndetermined,
}

impl Undefined {
    /// In the words of the report.
    pub fn describe(self) -> &'static str {
        match self {
            Undefined::NoTrials => "no trials",
            Undefined::AllSucceeded => "every trial succeeded",
            Undefined::NoneSucceeded => "no trial succeeded",
            Undefined::OneValue => "one value only",
            Undefined::Separated => "separated: every failure beyond every success (no finite fit)",
            Undefined::QuasiSeparated => {
                "quasi-separated: successes and failures share one value only (no finite fit)"
            }
            Undefined::NotConverged => "fit did not converge",
            Undefined::NoDirection => "a setting (no direction)",
            Undefined::WrongDirection => "slope has the wrong sign",
            Undefined::OutsideRange => "crosses outside the observed range",
            Undefined::SlopeUndetermined => "slope not determined",
        }
    }
}

/// A fitted GLM.
#[derive(Clone, Debug, PartialEq)]
pub struct Fit {
    pub link: Link,
    /// β₀, β₁.
    pub beta: [f64; 2],
    /// The inverse expected information (XᵀWX)⁻¹ at the estimate.
    pub covariance: Mat2,
    /// −2 ln L of the trials as 0/1 outcomes (statsmodels' deviance on one row per trial).
    pub deviance: f64,
    /// The trials the fit saw (Σ m).
    pub trials: f64,
    pub iterations: u32,
}

const MAX_ITERATIONS: u32 = 100;
/// Convergence: the last step moved β by at most √(1e-18 · deviance) standard errors
/// (4e-8 at a deviance of 2000).
const DECREMENT_TOLERANCE: f64 = 1e-18;

fn inverse(a: Mat2) -> Option<Mat2> {
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    if !det.is_finite() || det == 0.0 {
        return None;
    }
    Some([
        [a[1][1] / det, -a[0][1] / det],
        [-a[1][0] / det, a[0][0] / det],
    ])
}

fn product(a: Mat2, b: Mat2) -> Mat2 {
    let mut c = [[0.0; 2]; 2];
    for (i, row) in c.iter_mut().enumerate() {
        for (j, cell) in row.iter_mut().enumerate() {
            *cell = a[i][0] * b[0][j] + a[i][1] * b[1][j];
        }
    }
    c
}

/// k ln(k/e), 0 when k = 0.
fn xlogy_ratio(k: f64, e: f64) -> f64 {
    if k == 0.0 { 0.0 } else { k * (k / e).ln() }
}

/// The link at η, computed once for a run of equal η (bitwise): the same numbers.
struct Links {
    link: Link,
    memo: Option<Memo>,
}

impl Links {
    fn new(link: Link) -> Self {
        Links { link, memo: None }
    }

    fn at(&mut self, eta: f64) -> &mut Memo {
        if self
            .memo
            .as_ref()
            .is_none_or(|h| h.eta_bits != eta.to_bits())
        {
            self.memo = Some(Memo {
                eta_bits: eta.to_bits(),
                at: self.link.at(eta),
                ln_mu: None,
                ln_one_minus_mu: None,
            });
        }
        self.memo.as_mut().expect("just set")
    }
}

/// The deviance of the grouped data against its saturated model, at β.
fn grouped_deviance(link: Link, data: &dyn Observations, beta: [f64; 2]) -> Result<f64, ScanError> {
    let mut d = 0.0;
    let mut links = Links::new(link);
    each(data, &mut |&Group { x, m, k }| {
        let a = links.at(beta[0] + beta[1] * x).at;
        d += 2.0 * (xlogy_ratio(k, m * a.mu) + xlogy_ratio(m - k, m * a.one_minus_mu));
    })?;
    Ok(d)
}

/// Fits `link` to `data` by IRLS; `None` when it does not converge (or the information is
/// singular). Check [`Grouped::degenerate`] first: separated data have no estimate.
pub fn fit(link: Link, data: &Grouped) -> Option<Fit> {
    fit_observations(link, data).expect("observations in memory")
}

/// [`fit`] of observations read pass by pass (each IRLS iterate is one pass over them).
pub fn fit_observations(link: Link, data: &dyn Observations) -> Result<Option<Fit>, ScanError> {
    // Started at the intercept-only estimate, g(success rate): with one trial per observation
    // and a rate near 1 it saves several iterations over a start from each observation.
    let shape = Shape::of(data)?;
    let rate = (shape.successes + 0.5) / (shape.trials + 1.0);
    let mut beta = [link.of(rate), 0.0];
    let mut here = pass(link, data, beta)?;
    let mut previous = here.deviance;
    for iteration in 1..=MAX_ITERATIONS {
        // Weighted least squares of the working response z on [1, x].
        if !here.finite {
            return Ok(None);
        }
        let (xtwx, xtwz) = (here.xtwx, here.xtwz);
        let Some(inv) = inverse(xtwx) else {
            return Ok(None);
        };
        let mut next = [
            inv[0][0] * xtwz[0] + inv[0][1] * xtwz[1],
            inv[1][0] * xtwz[0] + inv[1][1] * xtwz[1],
        ];
        // Step halving (as R's glm.fit): a step that raises the deviance, or leaves the range
        // where it is finite, is halved until it does not; from a far start a full Fisher step
        // on a long-tailed predictor can overshoot.
        let mut halvings = 0;
        loop {
            here = pass(link, data, next)?;
            if here.deviance.is_finite() && here.deviance <= previous * (1.0 + 1e-12) {
                break;
            }
            halvings += 1;
            if halvings > 40 {
                return Ok(None);
            }
            next = [(next[0] + beta[0]) / 2.0, (next[1] + beta[1]) / 2.0];
        }
        let current = here.deviance;
        // The step's size in the information metric, ΔβᵀXᵀWXΔβ (the deviance change a Newton
        // step predicts): unlike the deviance's own change it stays resolvable near the
        // optimum, where Fisher scoring for the probit converges only linearly.
        let step = [next[0] - beta[0], next[1] - beta[1]];
        let decrement = step[0] * (xtwx[0][0] * step[0] + xtwx[0][1] * step[1])
            + step[1] * (xtwx[1][0] * step[0] + xtwx[1][1] * step[1]);
        beta = next;
        // Converged: a full step (a halved step's small change says nothing about the
        // optimum) that moved β by next to nothing in standard errors.
        if halvings == 0 && decrement <= DECREMENT_TOLERANCE * current.abs().max(1.0) {
            // XᵀWX at β is the pass's own: the inverse expected information.
            let Some(covariance) = inverse(here.xtwx) else {
                return Ok(None);
            };
            return Ok(Some(Fit {
                link,
                beta,
                covariance,
                deviance: current,
                trials: shape.trials,
                iterations: iteration,
            }));
        }
        previous = current;
    }
    Ok(None)
}

/// The link at the last η of a [`pass`], and its logarithms once one was needed.
struct Memo {
    eta_bits: u64,
    at: AtEta,
    ln_mu: Option<f64>,
    ln_one_minus_mu: Option<f64>,
}

/// What one pass over the observations at β gives: the deviance, and the weighted least
/// squares sums of the Fisher step from β (`finite` false where a weight is not finite, and
/// no step can be taken).
struct Pass {
    deviance: f64,
    xtwx: Mat2,
    xtwz: [f64; 2],
    finite: bool,
}

/// The link at every η = β₀ + β₁x, the deviance there and the sums of the next step, in one
/// pass (each summed in observation order).
fn pass(link: Link, data: &dyn Observations, beta: [f64; 2]) -> Result<Pass, ScanError> {
    let (mut d, mut xtwx, mut xtwz, mut finite) = (0.0, [[0.0; 2]; 2], [0.0; 2], true);
    // An observation whose η is bitwise the one before's takes its link and logarithms
    // instead of computing them again: the same numbers. At the start (β₁ = 0) every η is
    // β₀, so that pass costs one link, not one per observation.
    let mut links = Links::new(link);
    each(data, &mut |&Group { x, m, k }| {
        let eta = beta[0] + beta[1] * x;
        let here = links.at(eta);
        let a = here.at;
        // −2 ln L of the 0/1 outcomes.
        if k > 0.0 {
            d -= 2.0 * k * *here.ln_mu.get_or_insert_with(|| a.mu.ln());
        }
        if k < m {
            d -= 2.0
                * (m - k)
                * *here
                    .ln_one_minus_mu
                    .get_or_insert_with(|| a.one_minus_mu.ln());
        }
        // w = m f c and w z = w η + (k − mμ) c: finite where f underflows (w = 0).
        let w = m * a.f * a.c;
        let wz = w * eta + (k - m * a.mu) * a.c;
        finite &= w.is_finite() && wz.is_finite();
        xtwx[0][0] += w;
        xtwx[0][1] += w * x;
        xtwx[1][1] += w * x * x;
        xtwz[0] += wz;
        xtwz[1] += wz * x;
    })?;
    xtwx[1][0] = xtwx[0][1];
    Ok(Pass {
        deviance: d,
        xtwx,
        xtwz,
        finite,
    })
}

impl Fit {
    /// The cluster-robust covariance of β for observations clustered by trial: each of
    /// `clusters` trials contributes one 0/1 outcome to every group j (so `m[j] = clusters`),
    /// and `joint[j][l]` is the number of trials that succeeded in both groups j and l
    /// (`joint[j][j] = k[j]`).
    ///
    /// The score of trial i is s_i = Σ_j c_j (y_ij − μ_j) v_j with v_j = [1, x_j] and
    /// c_j = f/(μ(1 − μ)) at group j, so M = Σ_i s_i s_iᵀ = Σ_jl c_j c_l C_jl v_j v_lᵀ with
    /// C_jl = Σ_i (y_ij − μ_j)(y_il − μ_l) = joint_jl − μ_l k_j − μ_j k_l + G μ_j μ_l.
    pub fn cluster_covariance(&self, data: &Grouped, joint: &[Vec<f64>], clusters: f64) -> Mat2 {
        let groups = data.x.len();
        let at: Vec<AtEta> = (0..groups)
            .map(|j| self.link.at(self.beta[0] + self.beta[1] * data.x[j]))
            .collect();
        // The observed Hessian of the log-likelihood (statsmodels' `GLM.hessian`, observed).
        let mut hessian = [[0.0; 2]; 2];
        for (j, a) in at.iter().enumerate() {
            let h = -data.m[j] * a.f * a.c + (data.k[j] - data.m[j] * a.mu) * a.g_slope;
            let x = data.x[j];
            hessian[0][0] += h;
            hessian[0][1] += h * x;
            hessian[1][1] += h * x * x;
        }
        hessian[1][0] = hessian[0][1];
        let mut meat = [[0.0; 2]; 2];
        for j in 0..groups {
            let cj = at[j].c;
            for l in 0..groups {
                let cl = at[l].c;
                let (mj, ml) = (at[j].mu, at[l].mu);
                let cov = joint[j][l] - ml * data.k[j] - mj * data.k[l] + clusters * mj * ml;
                let w = cj * cl * cov;
                let (xj, xl) = (data.x[j], data.x[l]);
                meat[0][0] += w;
                meat[0][1] += w * xl;
                meat[1][0] += w * xj;
                meat[1][1] += w * xj * xl;
            }
        }
        let Some(h_inv) = inverse(hessian) else {
            return [[f64::NAN; 2]; 2];
        };
        let observations = data.trials();
        let correction = clusters / (clusters - 1.0) * (observations - 1.0) / (observations - 2.0);
        let mut cov = product(product(h_inv, meat), h_inv);
        for row in cov.iter_mut() {
            for cell in row.iter_mut() {
                *cell *= correction;
            }
        }
        cov
    }

    /// The deviance of the grouped data against the saturated model, χ² with groups − 2
    /// degrees of freedom: the goodness of fit of a curve over a sweep's points. `None` with
    /// fewer than three groups.
    pub fn grouped_deviance_test(&self, data: &Grouped, groups: usize) -> Option<GoodnessOfFit> {
        let df = groups.checked_sub(2).filter(|d| *d > 0)? as f64;
        let statistic = self.grouped_deviance(data);
        Some(GoodnessOfFit {
            statistic,
            df,
            p: chi2_sf(statistic, df),
        })
    }

    /// The deviance of the grouped data against its saturated model (one group per
    /// observation of `data`).
    pub fn grouped_deviance(&self, data: &Grouped) -> f64 {
        grouped_deviance(self.link, data, self.beta).expect("observations in memory")
    }

    /// The Hosmer–Lemeshow test with `bins` bins of the fitted probability, cut at its
    /// quantiles over the trials (Hyndman & Fan 7, duplicate cuts merged, each bin (a, b]
    /// and the first [a, b], as R's `ResourceSelection::hoslem.test`; empty bins dropped): Σ
    /// over bins and both outcomes of (O − E)²/E, χ² with bins − 2 degrees of freedom. `None`
    /// with fewer than three bins (a key with two values).
    pub fn hosmer_lemeshow(&self, data: &Grouped, bins: usize) -> Option<GoodnessOfFit> {
        self.hosmer_lemeshow_of(data, bins)
            .expect("observations in memory")
    }

    /// [`Fit::hosmer_lemeshow`] of observations read pass by pass.
    pub fn hosmer_lemeshow_of(
        &self,
        data: &dyn Observations,
        bins: usize,
    ) -> Result<Option<GoodnessOfFit>, ScanError> {
        let cuts = self.cuts(data, bins)?;
        let used = cuts.len() - 1;
        if used < 3 {
            return Ok(None);
        }
        let (mut observed, mut expected, mut size) =
            (vec![0.0; used], vec![0.0; used], vec![0.0; used]);
        let mut links = Links::new(self.link);
        each(data, &mut |&Group { x, m, k }| {
            let mu = links.at(self.beta[0] + self.beta[1] * x).at.mu;
            // The bin (cuts[b], cuts[b+1]] holding mu, the first bin closed below.
            let b = (0..used).find(|b| mu <= cuts[b + 1]).unwrap_or(used - 1);
            observed[b] += k;
            expected[b] += m * mu;
            size[b] += m;
        })?;
        // Bins that hold no trial (two cuts between the same two fitted values) are dropped.
        let filled: Vec<usize> = (0..used).filter(|b| size[*b] > 0.0).collect();
        if filled.len() < 3 {
            return Ok(None);
        }
        // (O − E)²/E, 0 for a cell expected and observed empty (a fitted probability that
        // rounds to 0 or 1).
        let cell = |o: f64, e: f64| {
            if e == 0.0 && o == 0.0 {
                0.0
            } else {
                (o - e).powi(2) / e
            }
        };
        let statistic: f64 = filled
            .iter()
            .map(|b| {
                let (o, e, n) = (observed[*b], expected[*b], size[*b]);
                cell(o, e) + cell(n - o, n - e)
            })
            .sum();
        let df = (filled.len() - 2) as f64;
        Ok(Some(GoodnessOfFit {
            statistic,
            df,
            p: chi2_sf(statistic, df),
        }))
    }

    /// The Hosmer–Lemeshow cuts: the fitted probability's quantiles over the trials, `bins + 1`
    /// of them, duplicates merged.
    fn cuts(&self, data: &dyn Observations, bins: usize) -> Result<Vec<f64>, ScanError> {
        let total = self.trials;
        // The positions (0-based, trials in order of the fitted probability) each cut reads.
        let at: Vec<(f64, f64, f64)> = (0..=bins)
            .map(|i| {
                let h = (total - 1.0) * i as f64 / bins as f64;
                (h, h.floor(), h.ceil())
            })
            .collect();
        // The fitted probability is monotone in x, which the groups are sorted by: its order
        // is theirs or its reverse (ties aside, whose values are equal), so position r is trial
        // r in group order, or trial total − 1 − r; both are read in one pass, and a sort is
        // only needed if rounding broke the monotony.
        let rising_at = at.iter().flat_map(|(_, lo, hi)| [*lo, *hi]);
        let falling_at = at
            .iter()
            .flat_map(|(_, lo, hi)| [total - 1.0 - lo, total - 1.0 - hi]);
        let wanted: Vec<f64> = rising_at.chain(falling_at).collect();
        let (values, rising, falling) = self.at_positions(data, &wanted)?;
        let interpolate = |v: &[f64]| -> Vec<f64> {
            at.iter()
                .zip(v.chunks(2))
                .map(|((h, lo, _), v)| v[0] + (h - lo) * (v[1] - v[0]))
                .collect()
        };
        let (up, down) = values.split_at(2 * at.len());
        let mut cuts = if rising {
            interpolate(up)
        } else if falling {
            interpolate(down)
        } else {
            self.cuts_sorted(data, &at)?
        };
        cuts.dedup();
        Ok(cuts)
    }

    /// The fitted probability of the trials at positions `wanted` (0-based, in group order),
    /// and whether it rises and whether it falls along the groups, in one pass.
    fn at_positions(
        &self,
        data: &dyn Observations,
        wanted: &[f64],
    ) -> Result<(Vec<f64>, bool, bool), ScanError> {
        let mut order: Vec<usize> = (0..wanted.len()).collect();
        order.sort_by(|a, b| wanted[*a].total_cmp(&wanted[*b]));
        let mut out = vec![f64::NAN; wanted.len()];
        let (mut seen, mut next) = (0.0, 0);
        let (mut rising, mut falling, mut last) = (true, true, None::<f64>);
        let mut links = Links::new(self.link);
        each(data, &mut |&Group { x, m, .. }| {
            let mu = links.at(self.beta[0] + self.beta[1] * x).at.mu;
            if let Some(l) = last {
                rising &= l.total_cmp(&mu).is_le();
                falling &= l.total_cmp(&mu).is_ge();
            }
            last = Some(mu);
            seen += m;
            while next < order.len() && wanted[order[next]] < seen {
                out[order[next]] = mu;
                next += 1;
            }
        })?;
        // Positions past the last trial read the last group (as the sorted order does).
        for i in &order[next..] {
            out[*i] = last.unwrap_or(f64::NAN);
        }
        Ok((out, rising, falling && !rising))
    }

    /// The cuts where rounding broke the fitted probability's monotony: the groups sorted by
    /// it ([`Observations::sorted_by`]), the cut positions read in one pass.
    fn cuts_sorted(
        &self,
        data: &dyn Observations,
        at: &[(f64, f64, f64)],
    ) -> Result<Vec<f64>, ScanError> {
        let wanted: Vec<f64> = at.iter().flat_map(|(_, lo, hi)| [*lo, *hi]).collect();
        let mut order: Vec<usize> = (0..wanted.len()).collect();
        order.sort_by(|a, b| wanted[*a].total_cmp(&wanted[*b]));
        let mut values = vec![f64::NAN; wanted.len()];
        let (mut seen, mut next, mut last) = (0.0, 0, f64::NAN);
        let mut links = Links::new(self.link);
        let mut mu = |x: f64| links.at(self.beta[0] + self.beta[1] * x).at.mu;
        data.sorted_by(&mut mu, &mut |mu, m| {
            seen += m;
            while next < order.len() && wanted[order[next]] < seen {
                values[order[next]] = mu;
                next += 1;
            }
            last = mu;
        })?;
        for i in &order[next..] {
            values[*i] = last;
        }
        Ok(at
            .iter()
            .zip(values.chunks(2))
            .map(|((h, lo, _), v)| v[0] + (h - lo) * (v[1] - v[0]))
            .collect())
    }
}

/// A goodness-of-fit test: the statistic, its χ² degrees of freedom and p.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GoodnessOfFit {
    pub statistic: f64,
    pub df: f64,
    pub p: f64,
}

/// Which side of the crossing is conservative.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// Success falls as x grows (an error): the margin is the largest tolerable x, and its
    /// bound the lower end of Fieller's interval.
    Falling,
    /// Success grows with x (a resource): the smallest sufficient x, bounded above.
    Rising,
}

/// Where a fitted curve crosses `level`, and the one-sided bound at `confidence` on the
/// conservative side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crossing {
    pub x: f64,
    pub bound: f64,
}

/// The crossing of `level` by F(β₀ + β₁x) with covariance `cov`, on `side`, within `range`
/// (the observed x).
pub fn crossing(
    link: Link,
    beta: [f64; 2],
    cov: Mat2,
    level: f64,
    confidence: f64,
    side: Side,
    range: (f64, f64),
) -> Result<Crossing, Undefined> {
    let [b0, b1] = beta;
    let falling = b1 < 0.0;
    if b1 == 0.0 || falling != (side == Side::Falling) {
        return Err(Undefined::WrongDirection);
    }
    let theta = link.of(level);
    let x = (theta - b0) / b1;
    if !(range.0..=range.1).contains(&x) {
        return Err(Undefined::OutsideRange);
    }
    // Fieller: a x² + 2 b x + c ≤ 0.
    let z = normal_quantile(confidence);
    let a = b1 * b1 - z * z * cov[1][1];
    let b = (b0 - theta) * b1 - z * z * cov[0][1];
    let c = (b0 - theta).powi(2) - z * z * cov[0][0];
    if a <= 0.0 || !a.is_finite() {
        return Err(Undefined::SlopeUndetermined);
    }
    let root = (b * b - a * c).max(0.0).sqrt();
    let (lo, hi) = ((-b - root) / a, (-b + root) / a);
    Ok(Crossing {
        x,
        bound: match side {
            Side::Falling => lo,
            Side::Rising => hi,
        },
    })
}

/// The pointwise band of the fitted probability at x: F(η ± z se(η)), z two-sided at
/// `confidence`.
pub fn band(link: Link, beta: [f64; 2], cov: Mat2, x: f64, confidence: f64) -> (f64, f64) {
    let z = normal_quantile(0.5 + confidence / 2.0);
    let eta = beta[0] + beta[1] * x;
    let se = (cov[0][0] + 2.0 * x * cov[0][1] + x * x * cov[1][1])
        .max(0.0)
        .sqrt();
    (link.mean(eta - z * se), link.mean(eta + z * se))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::test_util::{assert_close, assert_rel};

    /// A small generator for synthetic data (SplitMix64), independent of the simulation's.
    struct SplitMix(u64);

    impl SplitMix {
        fn uniform(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn grouped_data_by_hand() {
        let g = Grouped::of_trials(
            &[2.0, 1.0, 2.0, f64::NAN, 1.0, 3.0],
            &[true, true, false, true, true, false],
        );
        assert_eq!(g.x, vec![1.0, 2.0, 3.0]);
        assert_eq!(g.m, vec![2.0, 2.0, 1.0]);
        assert_eq!(g.k, vec![2.0, 1.0, 0.0]);
        // Successes at 1 and 2, failures at 2 and 3: one shared value.
        assert_eq!(g.degenerate(), Some(Undefined::QuasiSeparated));
        let separated = Grouped::of_trials(&[1.0, 2.0, 3.0], &[true, true, false]);
        assert_eq!(separated.degenerate(), Some(Undefined::Separated));
        let overlapping = Grouped::of_trials(&[1.0, 2.0, 3.0, 4.0], &[true, false, true, false]);
        assert_eq!(overlapping.degenerate(), None);
        assert_eq!(
            Grouped::of_trials(&[1.0, 2.0], &[true, true]).degenerate(),
            Some(Undefined::AllSucceeded)
        );
        assert_eq!(
            Grouped::of_trials(&[1.0, 1.0], &[true, false]).degenerate(),
            Some(Undefined::OneValue)
        );
    }

    #[test]
    fn a_saturated_two_group_fit_reproduces_the_rates() {
        // Two groups: the fit passes through both empirical rates, so by hand
        // β₁ = logit(0.8) − logit(0.4) over x 0 → 1, and the grouped deviance is 0.
        let g = Grouped {
            x: vec![0.0, 1.0],
            m: vec![10.0, 10.0],
            k: vec![8.0, 4.0],
        };
        let f = fit(Link::Logit, &g).expect("converges");
        assert_close(f.beta[0], (0.8f64 / 0.2).ln(), 1e-12);
        assert_close(f.beta[1], (0.4f64 / 0.6).ln() - (0.8f64 / 0.2).ln(), 1e-12);
        assert_close(f.grouped_deviance(&g), 0.0, 1e-10);
        // Var β₀ = 1/(m p (1−p)) at the first group: 1/(10 · 0.8 · 0.2).
        assert_rel(f.covariance[0][0], 1.0 / 1.6, 1e-10);
        // −2 ln L = −2 Σ k ln p + (m − k) ln(1 − p).
        let ll = 8.0 * 0.8f64.ln() + 2.0 * 0.2f64.ln() + 4.0 * 0.4f64.ln() + 6.0 * 0.6f64.ln();
        assert_rel(f.deviance, -2.0 * ll, 1e-12);
        let p = fit(Link::Probit, &g).expect("converges");
        assert_close(p.beta[0], normal_quantile(0.8), 1e-10);
        let mu = Link::Probit.mean(p.beta[0] + p.beta[1] * g.x[1]);
        assert_close(mu, 0.4, 1e-10);
    }

    #[test]
    fn crossing_and_fieller_by_hand() {
        // β = (3, −1), logit: the fit crosses 0.5 at x = 3. With Var β₀ = 0.04, Var β₁ = 0.01,
        // no covariance and z = Φ⁻¹(0.95): (3 − x)² ≤ z² (0.04 + 0.01 x²).
        let cov = [[0.04, 0.0], [0.0, 0.01]];
        let c = crossing(
            Link::Logit,
            [3.0, -1.0],
            cov,
            0.5,
            0.95,
            Side::Falling,
            (0.0, 10.0),
        )
        .expect("defined");
        assert_close(c.x, 3.0, 1e-15);
        let z2 = normal_quantile(0.95).powi(2);
        // (1 − 0.01 z²) x² − 6x + 9 − 0.04 z² = 0, lower root.
        let (a, b, cc) = (1.0 - 0.01 * z2, -6.0, 9.0 - 0.04 * z2);
        let lower = (-b - (b * b - 4.0 * a * cc).sqrt()) / (2.0 * a);
        assert_close(c.bound, lower, 1e-12);
        assert!(c.bound < 3.0);
        let rising = crossing(
            Link::Logit,
            [-3.0, 1.0],
            cov,
            0.5,
            0.95,
            Side::Rising,
            (0.0, 10.0),
        )
        .expect("defined");
        assert!(rising.bound > 3.0);
        assert_eq!(
            crossing(
                Link::Logit,
                [3.0, -1.0],
                cov,
                0.5,
                0.95,
                Side::Rising,
                (0.0, 10.0)
            ),
            Err(Undefined::WrongDirection)
        );
        assert_eq!(
            crossing(
                Link::Logit,
                [3.0, -1.0],
                cov,
                0.5,
                0.95,
                Side::Falling,
                (0.0, 2.0)
            ),
            Err(Undefined::OutsideRange)
        );
        // A slope within z standard errors of 0: Fieller's set is unbounded.
        let weak = [[0.04, 0.0], [0.0, 0.5]];
        assert_eq!(
            crossing(
                Link::Logit,
                [3.0, -1.0],
                weak,
                0.5,
                0.95,
                Side::Falling,
                (0.0, 10.0)
            ),
            Err(Undefined::SlopeUndetermined)
        );
    }

    /// Synthetic hit/miss data on a sweep: `per` trials at each of `xs`, success with
    /// probability F(β₀ + β₁x).
    fn synthetic(
        link: Link,
        beta: [f64; 2],
        xs: &[f64],
        per: usize,
        rng: &mut SplitMix,
    ) -> Grouped {
        let mut g = Grouped::default();
        for x in xs {
            let p = link.mean(beta[0] + beta[1] * x);
            let k = (0..per).filter(|_| rng.uniform() < p).count();
            g.x.push(*x);
            g.m.push(per as f64);
            g.k.push(k as f64);
        }
        g
    }

    #[test]
    fn the_bound_covers_the_true_margin() {
        // 400 replicates of a sweep of 6 values × 200 trials from a known curve (for each
        // link); the true 95 % crossing is (g(0.95) − β₀)/β₁. A one-sided 95 % bound must lie
        // below it in 95 % of replicates: with 400 replicates the binomial standard error is
        // 1.1 pp, so the accepted band [0.92, 0.98] is about ±2.7 standard errors.
        for link in Link::ALL {
            let beta = match link {
                Link::Logit => [6.0, -0.12],
                Link::Probit => [3.4, -0.07],
            };
            let truth = (link.of(0.95) - beta[0]) / beta[1];
            let xs = [0.0, 5.0, 10.0, 20.0, 30.0, 40.0];
            let mut rng = SplitMix(17);
            let (mut covered, mut defined) = (0, 0);
            let replicates = 400;
            for _ in 0..replicates {
                let g = synthetic(link, beta, &xs, 200, &mut rng);
                if g.degenerate().is_some() {
                    continue;
                }
                let f = fit(link, &g).expect("converges");
                if let Ok(c) = crossing(
                    link,
                    f.beta,
                    f.covariance,
                    0.95,
                    0.95,
                    Side::Falling,
                    (0.0, 40.0),
                ) {
                    defined += 1;
                    covered += usize::from(c.bound <= truth);
                }
            }
            assert!(
                defined >= replicates * 95 / 100,
                "{link:?}: {defined} defined"
            );
            let rate = covered as f64 / defined as f64;
            assert!((0.92..=0.98).contains(&rate), "{link:?}: coverage {rate}");
        }
    }

    #[test]
    fn the_coverage_check_can_fail() {
        // The same check with the bound taken at the estimate itself (z = 0, confidence ½)
        // covers about half the time: the acceptance band rejects it.
        let link = Link::Logit;
        let beta = [6.0, -0.12];
        let truth = (link.of(0.95) - beta[0]) / beta[1];
        let mut rng = SplitMix(17);
        let mut covered = 0;
        for _ in 0..400 {
            let g = synthetic(
                link,
                beta,
                &[0.0, 5.0, 10.0, 20.0, 30.0, 40.0],
                200,
                &mut rng,
            );
            let f = fit(link, &g).expect("converges");
            let c = crossing(
                link,
                f.beta,
                f.covariance,
                0.95,
                0.5,
                Side::Falling,
                (0.0, 40.0),
            )
            .expect("defined");
            covered += usize::from(c.bound <= truth);
        }
        let rate = covered as f64 / 400.0;
        assert!(!(0.92..=0.98).contains(&rate), "coverage {rate}");
    }

    #[test]
    fn cluster_covariance_of_independent_clusters_is_near_the_model_one() {
        // Trials independent across groups: the sandwich estimates the same covariance as
        // the inverse information (within sampling error, here 15 %).
        let link = Link::Logit;
        let beta = [2.0, -0.1];
        let xs = [0.0, 10.0, 20.0, 30.0, 40.0];
        let n = 4000;
        let mut rng = SplitMix(3);
        let outcomes: Vec<Vec<bool>> = xs
            .iter()
            .map(|x| {
                let p = link.mean(beta[0] + beta[1] * x);
                (0..n).map(|_| rng.uniform() < p).collect()
            })
            .collect();
        let g = Grouped {
            x: xs.to_vec(),
            m: vec![n as f64; xs.len()],
            k: outcomes
                .iter()
                .map(|o| o.iter().filter(|s| **s).count() as f64)
                .collect(),
        };
        let joint: Vec<Vec<f64>> = outcomes
            .iter()
            .map(|a| {
                outcomes
                    .iter()
                    .map(|b| a.iter().zip(b).filter(|(x, y)| **x && **y).count() as f64)
                    .collect()
            })
            .collect();
        let f = fit(link, &g).expect("converges");
        let robust = f.cluster_covariance(&g, &joint, n as f64);
        for (i, j) in [(0, 0), (1, 1), (0, 1)] {
            assert_rel(robust[i][j], f.covariance[i][j], 0.15);
        }
    }

    /// The pass as it was before it kept the last link: every observation's link and
    /// logarithms computed afresh.
    fn pass_afresh(link: Link, data: &Grouped, beta: [f64; 2]) -> (f64, Mat2, [f64; 2], bool) {
        let (mut d, mut xtwx, mut xtwz, mut finite) = (0.0, [[0.0; 2]; 2], [0.0; 2], true);
        for j in 0..data.x.len() {
            let (m, k, x) = (data.m[j], data.k[j], data.x[j]);
            let eta = beta[0] + beta[1] * x;
            let a = link.at(eta);
            if k > 0.0 {
                d -= 2.0 * k * a.mu.ln();
            }
            if k < m {
                d -= 2.0 * (m - k) * a.one_minus_mu.ln();
            }
            let w = m * a.f * a.c;
            let wz = w * eta + (k - m * a.mu) * a.c;
            finite &= w.is_finite() && wz.is_finite();
            xtwx[0][0] += w;
            xtwx[0][1] += w * x;
            xtwx[1][1] += w * x * x;
            xtwz[0] += wz;
            xtwz[1] += wz * x;
        }
        xtwx[1][0] = xtwx[0][1];
        (d, xtwx, xtwz, finite)
    }

    #[test]
    fn a_pass_that_reuses_the_last_link_gives_every_bit_of_one_that_does_not() {
        // Groups of one to three trials, some all failed (only ln(1 − μ) is needed), some all
        // succeeded (only ln μ), some mixed: a reused link must bring the right logarithm.
        let data = Grouped {
            x: (0..60).map(|i| -3.0 + 0.1 * f64::from(i)).collect(),
            m: (0..60).map(|i| f64::from(1 + i % 3)).collect(),
            k: (0..60)
                .map(|i| f64::from((i * 7 % 5).min(1 + i % 3)))
                .collect(),
        };
        // The start (every η is β₀: one link for all), a slope too small to move η off β₀
        // (the same), and an ordinary iterate (a link per observation).
        for beta in [[-1.3, 0.0], [0.7, 1e-300], [0.4, -0.9]] {
            for link in Link::ALL {
                let p = pass(link, &data, beta).unwrap();
                let (d, xtwx, xtwz, finite) = pass_afresh(link, &data, beta);
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(p.deviance.to_bits(), d.to_bits(), "{link:?} at {beta:?}");
                assert_eq!(bits(&p.xtwx.concat()), bits(&xtwx.concat()));
                assert_eq!(bits(&p.xtwz), bits(&xtwz));
                assert_eq!(p.finite, finite);
            }
        }
        // The data are not degenerate: the deviance takes both logarithms.
        assert!(
            data.k
                .iter()
                .zip(&data.m)
                .any(|(k, m)| *k == 0.0 && *m > 1.0)
        );
        assert!(data.k.iter().zip(&data.m).any(|(k, m)| k == m));
        assert!(data.k.iter().zip(&data.m).any(|(k, m)| *k > 0.0 && k < m));
    }
}
