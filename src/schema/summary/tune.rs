//! `tune_gain` of `summary.json`: each law's success and settle time over a gain grid (on a
//! seed of its own), its best gain, and the campaign's comparison at those gains beside the
//! one at the common gain.

use crate::model::Law;
use indexmap::IndexMap;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TuneGain {
    /// The grid's range and size, as the config gives them.
    pub range: [f64; 2],
    pub points: u32,
    /// The seed the grid ran on (the campaign's, mixed: `campaign::tune::tuning_seed`).
    pub seed: u64,
    /// Trials per gain and sweep point.
    pub trials: u32,
    pub controllers: IndexMap<Law, TunedLaw>,
    /// The campaign at each law's best gain, on the campaign's seed: its report's directory
    /// (relative to this one) and, per sweep point, its verdict and each law's success.
    pub at_best_gain: AtGains,
    /// The same at the common gain: this report's own points.
    pub at_common_gain: AtGains,
}

/// One law over the grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TunedLaw {
    /// The grid's gain with the highest success rate (ties: the shorter median settle time,
    /// then the smaller gain).
    pub best_gain: f64,
    pub grid: Vec<GridPoint>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridPoint {
    pub gain: f64,
    /// Success rate over every sweep point's trials.
    pub success: f64,
    /// Median settle time over every trial, one that did not converge counting as later than
    /// the horizon (`None`: the median did not converge).
    pub settle_p50_s: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AtGains {
    /// The report these numbers come from, relative to this report's directory.
    pub report: String,
    pub points: Vec<AtGainsPoint>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AtGainsPoint {
    pub verdict: String,
    /// Per law: its gain there (`None`: the config's, possibly drawn or scheduled) and success.
    pub controllers: IndexMap<Law, AtGain>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AtGain {
    pub gain: Option<f64>,
    pub success: f64,
}
