//! Robustness margins as `summary.json` holds them (computed by `campaign::margins`).

use crate::config::settings::Settings;
use crate::keys::Direction;
use crate::model::Law;
use crate::stats::{GoodnessOfFit, Link, Mat2, Undefined};
use indexmap::IndexMap;
use serde::{Deserialize, Serialize};

/// The covariance behind the bounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Covariance {
    /// Cluster-robust by trial (observed-information sandwich, statsmodels' small-sample
    /// factor).
    ClusterByTrial,
    /// The inverse expected information.
    Model,
}

/// The goodness-of-fit test reported.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FitTest {
    /// The grouped deviance over the sweep's points.
    GroupedDeviance,
    /// Hosmer–Lemeshow over 10 bins of the fitted probability.
    HosmerLemeshow,
}

/// The margins of one key, for every law.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KeyMargins {
    /// The key, or its table column (`perturb.camera_rotation_deg[0]`).
    pub key: String,
    /// The human name with its unit ([`crate::keys::column_label`]).
    pub label: String,
    pub direction: Direction,
    /// What was regressed on: `x`, `|x|`, `ln x` or `ln |x|`.
    pub predictor: String,
    pub covariance: Covariance,
    pub fit_test: FitTest,
    pub laws: IndexMap<Law, Margin>,
}

/// One law's margin on one key.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Margin {
    /// Observations fitted (trials, times points for a swept key).
    pub n: u64,
    pub successes: u64,
    /// Observations left out: the key does not apply to the trial, or `ln` of a value ≤ 0.
    pub excluded: u64,
    /// The observed range of the key's value (in its own units, as the margin).
    pub range: Option<[f64; 2]>,
    /// The margin by the better fitting link, in the key's units.
    pub margin: Option<f64>,
    /// Its one-sided bound.
    pub bound: Option<f64>,
    /// Why there is no margin: the data (every trial succeeded, separation, ...) or the
    /// better link's fit (wrong slope, outside the range, slope not determined).
    pub undefined: Option<Undefined>,
    /// The link with the smaller deviance.
    pub better: Option<Link>,
    pub logit: Option<LinkFit>,
    pub probit: Option<LinkFit>,
}

/// One link's fit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinkFit {
    /// β₀, β₁ of g(P(success)) = β₀ + β₁ · predictor.
    pub coefficients: [f64; 2],
    /// Their covariance ([`KeyMargins::covariance`] says which).
    pub covariance: Mat2,
    /// −2 ln L of the 0/1 outcomes.
    pub deviance: f64,
    pub iterations: u32,
    pub goodness_of_fit: Option<GoodnessOfFit>,
    /// The crossing and its bound, in the key's units, or why not.
    pub margin: Option<f64>,
    pub bound: Option<f64>,
    pub undefined: Option<Undefined>,
}

/// Margins of every swept key and how they were computed (`summary.json`'s `margins`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Margins {
    pub settings: Settings,
    /// Fieller's interval, one-sided.
    pub bound_method: String,
    pub swept: Vec<KeyMargins>,
}
