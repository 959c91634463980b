//! `claims.json`, typed: what `claims::run` writes and `claims::page` renders.

use super::criterion::{Criterion, Measured, Outcome, Verdict};
use crate::schema::summary::Adapter;
use serde::{Deserialize, Serialize};

pub const FILE: &str = "claims.json";

/// The whole `claims.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClaimsReport {
    pub version: String,
    /// `cpu` or `gpu`: every campaign ran on it.
    pub backend: String,
    pub adapter: Option<Adapter>,
    /// `--trials`, when given (each campaign's own otherwise).
    pub trials_override: Option<u32>,
    /// The level of every paired test, after Holm's adjustment across all of them.
    pub alpha: f64,
    /// Wall seconds of the whole run.
    pub elapsed_s: f64,
    pub campaigns: Vec<CampaignRun>,
    pub claims: Vec<ClaimResult>,
}

/// One campaign as it ran.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CampaignRun {
    pub name: String,
    /// The config's path in the repository; its text is `configs/<name>.toml` here.
    pub config: String,
    /// SHA-256 of the config text.
    pub config_hash: String,
    pub seed: u64,
    /// Trials per point (1 for the nominal run).
    pub trials: u32,
    pub points: usize,
    pub backend: String,
    /// Its report's `index.html`, relative to `claims.json` (`null` for the nominal run).
    pub report: Option<String>,
    pub elapsed_s: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClaimResult {
    pub id: u32,
    pub title: String,
    pub quote: String,
    pub section: String,
    pub note: String,
    pub verdict: Verdict,
    pub tests: Vec<TestResult>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TestResult {
    pub says: String,
    pub criterion: Criterion,
    pub measured: Measured,
    pub outcome: Outcome,
    /// The backend that decided it (`null` when pending).
    pub backend: Option<String>,
}
