//! A point's verdict, as `summary.json` holds it (decided by `campaign::verdict`).

use crate::model::Law;
use serde::{Deserialize, Serialize};

/// The level at which a Holm-adjusted McNemar p separates two laws.
pub const ALPHA: f64 = 0.05;

/// Below this many trials a point's laws are not tested against each other.
pub const MIN_TRIALS: u64 = 10;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Verdict {
    /// Best first.
    pub ranking: Vec<Ranked>,
    /// The ranking in one line.
    pub statement: String,
    /// False when there were too few trials to test (only identity groups the laws).
    pub tested: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Ranked {
    pub law: Law,
    pub success_rate: f64,
    /// 1 for the best group.
    pub group: u32,
    /// The law that leads its group (itself for a leader).
    pub leader: Law,
    /// Identical on every trial to its leader.
    pub identical_to_leader: bool,
    /// The Holm-adjusted McNemar p against its leader (a member), or against the leader of
    /// the group above (a leader after the first); `null` for the best law, or untested.
    pub p_holm: Option<f64>,
    /// Its success rate minus that of the law `p_holm` compares it with, and Tango's 95 %
    /// interval for the paired difference; `null` for the best law.
    #[serde(default)]
    pub difference: Option<f64>,
    #[serde(default)]
    pub difference_ci95: Option<[f64; 2]>,
}
