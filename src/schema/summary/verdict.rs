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
    /// The law `p_holm` and `difference` compare it with; `null` for the best law.
    #[serde(default)]
    pub against: Option<Law>,
    /// Within its group, the laws the settle-time and final-error tests separate, best first:
    /// 1 for the first tier.
    #[serde(default = "first_tier")]
    pub tier: u32,
    /// What puts this law behind the one before it in the ranking; `null` where nothing
    /// does (the best law, and a law in the same group and tier as the one before).
    #[serde(default)]
    pub separated_by: Option<Separation>,
    /// For a `settle_time` or `final_error` separation, the Holm-adjusted Wilcoxon p of this
    /// law against the leader of the tier above.
    #[serde(default)]
    pub tie_p_holm: Option<f64>,
}

fn first_tier() -> u32 {
    1
}

/// The test that separates two laws of a verdict.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Separation {
    /// The success rate (McNemar, Holm-adjusted): another group.
    Success,
    /// Tied on success, the settle time over every trial (Wilcoxon, Holm-adjusted; an
    /// unsettled trial is later than any settled one).
    SettleTime,
    /// Tied on success and settle time, the final error over the trials both laws finish
    /// (Wilcoxon, Holm-adjusted).
    FinalError,
}
