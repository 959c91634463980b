//! The regressions of success on the drawn keys, as `summary.json` holds them (computed by
//! `campaign::odds`).

use crate::model::Law;
use crate::stats::Undefined;
use indexmap::IndexMap;
use serde::{Deserialize, Serialize};

/// One standardised predictor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Standardised {
    pub key: String,
    pub label: String,
    /// `|x|` or `x`.
    pub predictor: String,
    pub mean: f64,
    pub sd: f64,
}

/// The regression at one point.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SuccessSensitivity {
    /// The predictors, in the order of the coefficients.
    pub keys: Vec<Standardised>,
    /// Numeric key columns left out: not defined in every trial, or constant.
    pub left_out: Vec<String>,
    pub laws: IndexMap<Law, SuccessModel>,
}

/// One law's regression.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SuccessModel {
    /// Why there is no fit: every trial succeeded, none did, or it did not converge
    /// (separation).
    pub undefined: Option<Undefined>,
    /// β₀ then one coefficient per standard deviation of each key; empty without a fit.
    pub coefficients: Vec<f64>,
    pub covariance: Vec<Vec<f64>>,
    pub deviance: Option<f64>,
    pub iterations: u32,
    /// Per key: e^β with its Wald 95 % interval and two-sided p.
    pub odds_ratios: Vec<OddsRatio>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OddsRatio {
    pub key: String,
    /// The odds of success multiply by this per standard deviation of the key.
    pub ratio: f64,
    pub ci95: [f64; 2],
    pub p: f64,
}
