//! The closed vocabulary in which a claim is decided, and the rule that turns its tests into a
//! verdict. Everything here is pure: the numbers come in as [`Measured`], so each verdict can be
//! checked on synthetic inputs (the unit tests below give every one of them).
//!
//! A claim is a list of tests, each with one [`Criterion`] stated before the run:
//! - *identical*: a law's rows at two sweep points of one campaign (common random numbers) are
//!   the same, or differ, on every trial: bitwise on the f64 CPU reference, within 1e-9
//!   relative on the GPU ([`identical_within`]);
//! - *paired*: one law beats another on the same trials, by McNemar's exact test on success or
//!   Wilcoxon's signed-rank test on a metric, Holm-adjusted across every paired test of every
//!   claim, at [`ALPHA`];
//! - *bound*: a statistic above or below a stated value, with its 95 % interval where it has
//!   one (a success rate's Wilson interval): the whole interval must lie on the stated side;
//! - *pending*: what the test needs does not exist yet.
//!
//! A test [`Outcome`] is `holds`, `fails` (the evidence says the opposite), `inconclusive`
//! (a paired test or an interval that does not decide) or `pending`. The claim's [`Verdict`]:
//! `pending` when every test is; otherwise over the decided tests, `supported` when all hold,
//! `not_supported` when none does, `mixed` in between. Pending tests are listed beside it.

use crate::model::{Law, Metric};
use serde::{Deserialize, Serialize};

/// The level of every paired test, after Holm's adjustment across all claims.
pub const ALPHA: f64 = 0.05;

/// Relative agreement of two GPU rows taken as identical (f32 results of one computation are
/// bitwise equal; this allows only for a different path through the host's conversions).
pub const GPU_IDENTICAL_RELATIVE: f64 = 1e-9;

/// A sweep point, named by the values of (some of) its swept keys.
pub type At = Vec<(String, f64)>;

/// Which side of a bound the statistic must lie on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    Above,
    Below,
}

/// What a paired test compares.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "on")]
pub enum PairedOn {
    /// Success (converged), McNemar's exact test on the discordant trials.
    Success,
    /// A metric, Wilcoxon's signed-rank test over the trials where both laws have it;
    /// `lower_is_better` says which way "beats" points.
    Metric {
        metric: Metric,
        lower_is_better: bool,
    },
}

/// A statistic a bound is put on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "statistic")]
pub enum Statistic {
    /// The fraction of trials that converged, with its Wilson 95 % interval.
    SuccessRate,
    /// −slope of the least-squares line of ln e_k against t over the decay (1/s; nominal run).
    DecayRatePerS,
    /// R² of that line.
    DecayR2,
    /// The largest distance of camera `camera`'s true spot from the segment joining its first
    /// pixel to its given target (px; nominal run).
    StraightnessPx { camera: usize },
    /// The law function's arithmetic operations over those of `than`'s, in the compiled
    /// program ([`super::operations`]; campaign `program`).
    OperationRatio { than: Law },
}

impl Statistic {
    pub fn describe(self) -> String {
        match self {
            Statistic::SuccessRate => "success rate".into(),
            Statistic::DecayRatePerS => "decay rate of ln e (1/s)".into(),
            Statistic::DecayR2 => "R² of ln e against t".into(),
            Statistic::StraightnessPx { camera } => format!("camera {camera}'s path bow (px)"),
            Statistic::OperationRatio { than } => format!("operations over {than}'s"),
        }
    }
}

/// How one test is decided, stated before the run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Criterion {
    /// `law`'s rows at `to` against its rows at `from`, in `campaign`: `identical` says which
    /// way the test holds (every trial identical, or at least one changed).
    Identical {
        campaign: String,
        law: Law,
        from: At,
        to: At,
        identical: bool,
    },
    /// `better` beats `worse` at `at` in `campaign`; with `against`, `worse` is the law in that
    /// other campaign (same seed, trials and sweep: the same trials, common random numbers).
    Paired {
        campaign: String,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        against: Option<String>,
        at: At,
        better: Law,
        worse: Law,
        #[serde(flatten)]
        on: PairedOn,
    },
    /// `statistic` of `law` in `campaign` (`nominal`: the nominal run) lies on `side` of
    /// `value`.
    Bound {
        campaign: String,
        at: At,
        law: Law,
        #[serde(flatten)]
        statistic: Statistic,
        side: Side,
        value: f64,
    },
    /// Cannot be decided yet.
    Pending { until: String },
}

/// What was measured for one test, before the paired tests' adjustment.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Measured {
    /// Trials the test used.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub trials: Option<u64>,
    /// Identical: the trials whose rows differ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub changed: Option<u64>,
    /// Bound: the statistic; paired: the effect, better − worse (success rates, or the median
    /// paired difference of the metric).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub value: Option<f64>,
    /// The statistic's or the effect's 95 % interval, where it has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ci95: Option<[f64; 2]>,
    /// Paired: the two-sided p before adjustment.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p: Option<f64>,
    /// Paired: the Holm-adjusted p (set by [`adjust`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p_holm: Option<f64>,
    /// Paired: the two laws gave the same outcome on every trial.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub identical: Option<bool>,
    /// Operation ratio: the two counts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub operations: Option<[u64; 2]>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    Holds,
    Fails,
    Inconclusive,
    Pending,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Supported,
    NotSupported,
    Mixed,
    Pending,
}

impl Verdict {
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Supported => "supported",
            Verdict::NotSupported => "not supported",
            Verdict::Mixed => "mixed",
            Verdict::Pending => "pending",
        }
    }
}

/// Whether two rows' values agree: bitwise (`NaN` equal to `NaN`) with `relative = 0`, else
/// within `relative` of the larger magnitude.
pub fn identical_within(a: f64, b: f64, relative: f64) -> bool {
    if a.is_nan() || b.is_nan() {
        return a.is_nan() && b.is_nan();
    }
    if relative == 0.0 {
        return a.to_bits() == b.to_bits();
    }
    (a - b).abs() <= relative * a.abs().max(b.abs())
}

/// Holm's adjustment of every paired test's p across all claims, in place.
pub fn adjust(measured: &mut [&mut Measured]) {
    let p: Vec<Option<f64>> = measured.iter().map(|m| m.p).collect();
    for (m, q) in measured.iter_mut().zip(crate::stats::holm_defined(&p)) {
        m.p_holm = q;
    }
}

/// A test's outcome from its criterion and what was measured (paired tests after [`adjust`]).
pub fn outcome(criterion: &Criterion, m: &Measured) -> Outcome {
    match criterion {
        Criterion::Pending { .. } => Outcome::Pending,
        Criterion::Identical { identical, .. } => match m.changed {
            Some(changed) => {
                if (changed == 0) == *identical {
                    Outcome::Holds
                } else {
                    Outcome::Fails
                }
            }
            None => Outcome::Inconclusive,
        },
        Criterion::Paired { .. } => match (m.p_holm, m.value) {
            (Some(p), Some(effect)) if p < ALPHA && effect > 0.0 => Outcome::Holds,
            (Some(p), Some(effect)) if p < ALPHA && effect < 0.0 => Outcome::Fails,
            _ => Outcome::Inconclusive,
        },
        Criterion::Bound { side, value, .. } => {
            let Some(v) = m.value.filter(|v| v.is_finite()) else {
                // A statistic that does not exist (a diverged run has no straightness) does
                // not lie on either side.
                return Outcome::Fails;
            };
            let [lo, hi] = m.ci95.unwrap_or([v, v]);
            let (inside, outside) = match side {
                Side::Above => (lo > *value, hi <= *value),
                Side::Below => (hi < *value, lo >= *value),
            };
            if inside {
                Outcome::Holds
            } else if outside {
                Outcome::Fails
            } else {
                Outcome::Inconclusive
            }
        }
    }
}

/// The claim's verdict from its tests' outcomes.
pub fn verdict(outcomes: &[Outcome]) -> Verdict {
    let decided: Vec<Outcome> = outcomes
        .iter()
        .copied()
        .filter(|o| *o != Outcome::Pending)
        .collect();
    if decided.is_empty() {
        return Verdict::Pending;
    }
    let holding = decided.iter().filter(|o| **o == Outcome::Holds).count();
    if holding == decided.len() {
        Verdict::Supported
    } else if holding == 0 {
        Verdict::NotSupported
    } else {
        Verdict::Mixed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bound(side: Side, value: f64) -> Criterion {
        Criterion::Bound {
            campaign: "c".into(),
            at: vec![],
            law: Law::Standard,
            statistic: Statistic::SuccessRate,
            side,
            value,
        }
    }

    fn paired() -> Criterion {
        Criterion::Paired {
            campaign: "c".into(),
            against: None,
            at: vec![],
            better: Law::Trifocal,
            worse: Law::Standard,
            on: PairedOn::Success,
        }
    }

    fn identical(identical: bool) -> Criterion {
        Criterion::Identical {
            campaign: "c".into(),
            law: Law::Trifocal,
            from: vec![],
            to: vec![],
            identical,
        }
    }

    fn with(value: f64, ci95: Option<[f64; 2]>) -> Measured {
        Measured {
            value: Some(value),
            ci95,
            ..Default::default()
        }
    }

    #[test]
    fn a_bound_holds_only_when_its_whole_interval_is_on_its_side() {
        let above = bound(Side::Above, 0.95);
        assert_eq!(
            outcome(&above, &with(0.97, Some([0.96, 0.98]))),
            Outcome::Holds
        );
        assert_eq!(
            outcome(&above, &with(0.96, Some([0.94, 0.97]))),
            Outcome::Inconclusive
        );
        assert_eq!(
            outcome(&above, &with(0.90, Some([0.88, 0.95]))),
            Outcome::Fails
        );
        let below = bound(Side::Below, 0.05);
        assert_eq!(outcome(&below, &with(0.0, None)), Outcome::Holds);
        assert_eq!(outcome(&below, &with(0.8, None)), Outcome::Fails);
        // A value exactly at the bound is not strictly on its side.
        assert_eq!(outcome(&below, &with(0.05, None)), Outcome::Fails);
        // A statistic that does not exist lies on neither side.
        assert_eq!(outcome(&below, &with(f64::NAN, None)), Outcome::Fails);
        assert_eq!(outcome(&below, &Measured::default()), Outcome::Fails);
    }

    #[test]
    fn a_paired_test_needs_its_adjusted_p_and_its_direction() {
        let c = paired();
        let m = |effect: f64, p_holm: f64| Measured {
            value: Some(effect),
            p: Some(p_holm),
            p_holm: Some(p_holm),
            ..Default::default()
        };
        assert_eq!(outcome(&c, &m(0.02, 0.01)), Outcome::Holds);
        assert_eq!(outcome(&c, &m(-0.02, 0.01)), Outcome::Fails);
        assert_eq!(outcome(&c, &m(0.02, 0.2)), Outcome::Inconclusive);
        // Before adjustment there is no decision.
        let raw = Measured {
            value: Some(0.02),
            p: Some(1e-9),
            ..Default::default()
        };
        assert_eq!(outcome(&c, &raw), Outcome::Inconclusive);
    }

    #[test]
    fn holm_across_claims_can_undo_a_significance() {
        // 0.03 alone is significant; with two smaller p beside it Holm multiplies it by 1
        // (third of three) but the second, 0.02, by 2: 0.04; the first, 0.01, by 3: 0.03.
        let mut a = Measured {
            p: Some(0.01),
            ..Default::default()
        };
        let mut b = Measured {
            p: Some(0.02),
            ..Default::default()
        };
        let mut c = Measured {
            p: Some(0.03),
            ..Default::default()
        };
        let mut none = Measured::default();
        adjust(&mut [&mut a, &mut b, &mut none, &mut c]);
        assert!((a.p_holm.unwrap() - 0.03).abs() < 1e-15);
        assert!((b.p_holm.unwrap() - 0.04).abs() < 1e-15);
        assert!(
            (c.p_holm.unwrap() - 0.04).abs() < 1e-15,
            "monotone: max(0.04, 0.03)"
        );
        assert_eq!(none.p_holm, None);
        let mut d = Measured {
            p: Some(0.03),
            ..Default::default()
        };
        let mut e = Measured {
            p: Some(0.03),
            ..Default::default()
        };
        adjust(&mut [&mut d, &mut e]);
        assert!(d.p_holm.unwrap() >= ALPHA, "0.03 twice: 0.06");
    }

    #[test]
    fn identity_tests_go_both_ways() {
        let changed = |n: u64| Measured {
            changed: Some(n),
            trials: Some(100),
            ..Default::default()
        };
        assert_eq!(outcome(&identical(true), &changed(0)), Outcome::Holds);
        assert_eq!(outcome(&identical(true), &changed(1)), Outcome::Fails);
        assert_eq!(outcome(&identical(false), &changed(100)), Outcome::Holds);
        assert_eq!(outcome(&identical(false), &changed(0)), Outcome::Fails);
        assert_eq!(
            outcome(&identical(true), &Measured::default()),
            Outcome::Inconclusive
        );
    }

    #[test]
    fn every_verdict_from_outcomes() {
        use Outcome::*;
        assert_eq!(verdict(&[Holds, Holds, Pending]), Verdict::Supported);
        assert_eq!(verdict(&[Fails, Inconclusive]), Verdict::NotSupported);
        assert_eq!(verdict(&[Holds, Inconclusive]), Verdict::Mixed);
        assert_eq!(verdict(&[Holds, Fails]), Verdict::Mixed);
        assert_eq!(verdict(&[Pending]), Verdict::Pending);
        assert_eq!(verdict(&[]), Verdict::Pending);
    }

    #[test]
    fn rows_are_compared_bitwise_or_relatively() {
        assert!(identical_within(f64::NAN, f64::NAN, 0.0));
        assert!(!identical_within(f64::NAN, 1.0, 0.0));
        assert!(!identical_within(1.0, 1.0 + f64::EPSILON, 0.0));
        assert!(identical_within(
            1.0,
            1.0 + f64::EPSILON,
            GPU_IDENTICAL_RELATIVE
        ));
        assert!(!identical_within(1.0, 1.0 + 1e-8, GPU_IDENTICAL_RELATIVE));
        // 0 and −0 differ in bits: a law that computed a different zero did something else.
        assert!(!identical_within(0.0, -0.0, 0.0));
    }
}
