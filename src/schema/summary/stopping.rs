//! Why an adaptive campaign stopped, as `summary.json` holds it (`campaign::adaptive`).

use crate::config::settings::Until;
use serde::{Deserialize, Serialize};

/// Why the campaign stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reason {
    /// Every half-width met the target.
    TargetMet,
    /// `max_trials` ran first.
    MaxTrials,
}

/// The widest interval when the campaign stopped: a success rate's half-width, or a Sobol'
/// index's interval width (`index` names it: `S` or `T`, the output and the input).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Widest {
    pub point: usize,
    pub controller: crate::model::Law,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub index: Option<String>,
    pub value: f64,
}

/// What an adaptive campaign did, for the summary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stopped {
    pub rule: Until,
    /// Trials per point it ran (the summary's `trials`).
    pub trials: u32,
    pub rounds: u32,
    pub reason: Reason,
    pub widest: Widest,
}
