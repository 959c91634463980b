//! `points[].rare` of `summary.json`: each law's failure probability at one sweep point by
//! rare-event estimation (`campaign::rare`), the conditions of its failures, and what
//! separates two laws' rare regions.

use crate::model::Law;
use indexmap::IndexMap;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointRare {
    /// `subset` or `importance`.
    pub method: String,
    /// The `[rare]` section as run.
    #[serde(default)]
    pub settings: crate::config::settings::Rare,
    pub controllers: IndexMap<Law, RareEstimate>,
    /// Per pair of laws (a before b in controller order), the inputs whose distributions
    /// among the two laws' failures differ the most.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub separating: Vec<Separation>,
}

/// One law's failure probability at one point.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RareEstimate {
    /// The estimate p̂ of P(the trial fails), its coefficient of variation and its log-normal
    /// 95 % interval (absent where p̂ = 0: no failure was found).
    pub p: f64,
    pub cov: Option<f64>,
    pub ci95: Option<[f64; 2]>,
    /// Trials spent, every estimate and level together.
    pub trials: u64,
    /// Independent estimates averaged (more were added until the CoV met `target_cov`).
    pub runs: u32,
    /// Whether every run reached the failure threshold (subset simulation: within
    /// `max_levels`); otherwise `p` is the last level's, an upper bound.
    pub reached: bool,
    /// The first run's levels (subset simulation) or cross-entropy rounds (importance).
    pub levels: Vec<RareLevel>,
    /// Importance sampling: the final sample's effective sample size (Σw)²/Σw² and its size.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ess: Option<f64>,
    /// The most probable failure found: the failure nearest the origin of the standard normal
    /// inputs, as the trial's drawn values.
    pub design_point: Vec<InputValue>,
    /// The performance value at the design point (above 1: it fails).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub design_performance: Option<f64>,
    /// Each drawn value's distribution among the failures against its prior.
    pub failures: Vec<InputShift>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RareLevel {
    /// The threshold on the performance value (1 for the last).
    pub threshold: f64,
    /// The level's conditional probability (subset) or fraction above the threshold.
    pub p: f64,
    /// Fraction of the chains' candidates accepted (1 for a level drawn from the prior).
    pub acceptance: f64,
    pub trials: u64,
}

/// One drawn value of a trial: its column, its label with unit, the value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InputValue {
    pub name: String,
    pub label: String,
    pub value: f64,
}

/// A drawn value among one law's failures against its prior: means, standard deviations,
/// and the shift of the mean in prior standard deviations.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InputShift {
    pub name: String,
    pub label: String,
    pub prior_mean: f64,
    pub prior_sd: f64,
    pub failures_mean: f64,
    pub failures_sd: f64,
    pub shift_sd: f64,
}

/// Two laws' failures compared input by input: the inputs whose means among the failures
/// differ by at least half a prior standard deviation, largest first.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Separation {
    pub a: Law,
    pub b: Law,
    pub inputs: Vec<SeparatingInput>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SeparatingInput {
    pub name: String,
    pub label: String,
    /// Mean among a's failures minus mean among b's, in prior standard deviations.
    pub difference_sd: f64,
}
