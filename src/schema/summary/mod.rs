//! `summary.json`, typed: the structs the campaign writes and the report, the claims and a
//! reader of old reports read. Plain data: each statistic is computed in `campaign`.

pub mod margins;
pub mod odds;
pub mod rare;
pub mod sobol;
pub mod stopping;
pub mod tune;
pub mod verdict;

use crate::model::{Failure, Law, Metric};
use crate::stats;
use indexmap::IndexMap;
use serde::{Deserialize, Serialize};

/// The whole `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub name: String,
    pub version: String,
    /// SHA-256 of the config text.
    pub config_hash: String,
    pub seed: u64,
    /// The command line's edits of the config (`--set KEY=VALUE`, `--sweep KEY=V1,V2`), in
    /// order; `config_hash` is the file's before them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub edits: Vec<String>,
    /// The config was given as text or a structure (from Python), not read from a file:
    /// `config_hash` is the SHA-256 of that text, which no file holds.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub config_inline: bool,
    /// What the campaign tested, in words: every setting that differs from its default, every
    /// drawn key with its distribution and every swept key with its values.
    #[serde(default)]
    pub conditions: Vec<Condition>,
    /// Trials per controller and sweep point.
    pub trials: u32,
    /// `cpu` or `gpu`.
    pub backend: String,
    /// With `backend = "auto"`, the rule that chose the backend, in words (whether the adapter
    /// is software, and the campaign's size against the threshold).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub backend_rule: Option<String>,
    /// The GPU adapter; `null` on the CPU.
    pub adapter: Option<Adapter>,
    pub controllers: Vec<Law>,
    /// What depends on the machine, not on the config and seed.
    pub run: RunInfo,
    pub record: u32,
    pub recorded: Vec<RecordedTrial>,
    pub trajectory_backend: String,
    /// Robustness margins on each swept key, pooled over the points, and the settings of
    /// every margin (the drawn keys' are in `points[].margins`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub margins: Option<margins::Margins>,
    /// A Saltelli design's inputs and settings (its indices are in `points[].sobol`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sobol: Option<sobol::SobolDesign>,
    /// An adaptive campaign's rule, the trials it ran and why it stopped.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub until: Option<stopping::Stopped>,
    /// `[campaign] tune_gain`: each law over a gain grid and the comparison at its best gain.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tune_gain: Option<tune::TuneGain>,
    pub points: Vec<PointSummary>,
}

/// One condition of a campaign (`conditions` of `summary.json`, `laservs.conditions` of the
/// table's metadata, the page's first table).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Condition {
    /// The config key, `KEY[i]` for one camera's value: `perturb.camera_rotation_deg`.
    pub key: String,
    /// The key in words with its unit: `camera rotation error (deg)`.
    pub label: String,
    pub how: How,
    /// The value, distribution or sweep values in words, in the label's unit:
    /// `2`, `uniform on [0, 5]`, `0, 1, 2`, `sphere`.
    pub value: String,
}

/// How a condition's key gets its value.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum How {
    /// One value, other than the default, in every trial.
    Fixed,
    /// Drawn for each trial from a distribution.
    Drawn,
    /// Set to each sweep value in turn, one sweep point each.
    Swept,
}

/// A draw that a rejection loop conditions: a beam drawn on a cone until it is admissible
/// (`points[].conditioned[]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Conditioned {
    /// The cone's key: `scenario.start_cone_deg` or `scenario.target_cone_deg`.
    pub key: String,
    /// The beam's columns in the table (`task.start` for `task.start.x`, `.y`, `.z`).
    pub beam: String,
    /// The half-angle asked, deg.
    pub cone_deg: f64,
    /// The pilot at setup: trials drawn, draws their loops made, and the fraction of draws
    /// admitted.
    pub pilot_trials: u32,
    pub pilot_draws: u64,
    pub acceptance: f64,
    /// The widest admitted beam of the pilot, deg from z_nom.
    pub pilot_widest_deg: f64,
    /// The campaign's own beams, from the table's columns: the narrowest and widest angle
    /// from z_nom, deg.
    pub realised_deg: Option<[f64; 2]>,
}

/// The GPU adapter a campaign ran on, as wgpu reports it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Adapter {
    pub name: String,
    pub driver: String,
    pub driver_info: String,
    pub backend: GraphicsApi,
    pub device_type: DeviceType,
}

/// The graphics API behind an adapter, named as wgpu names its backends.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum GraphicsApi {
    Noop,
    Vulkan,
    Metal,
    Dx12,
    Gl,
    BrowserWebGpu,
}

/// The kind of device behind an adapter, named as wgpu names them; `Cpu` is a software
/// rasteriser such as lavapipe.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum DeviceType {
    Other,
    IntegratedGpu,
    DiscreteGpu,
    VirtualGpu,
    Cpu,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    pub elapsed_s: f64,
    pub threads: usize,
    /// Where the time went (absent from summaries written before it was recorded).
    #[serde(default)]
    pub stages: Stages,
    /// MB the statistics' sorts wrote to spill files; absent where they fit in
    /// `analysis.memory_mb` (and from summaries written before it was recorded).
    #[serde(default, skip_serializing_if = "nothing_spilled")]
    pub spilled_mb: f64,
}

fn nothing_spilled(mb: &f64) -> bool {
    *mb == 0.0
}

/// Wall seconds of a run's stages, up to the summary.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Stages {
    /// Opening the backend and checking the first trials (before any file is written).
    pub setup_s: f64,
    /// Running every trial and writing the table.
    pub trials_s: f64,
    /// The statistics, read back from the table.
    pub statistics_s: f64,
}

/// A trial recorded into `trajectories.mcap`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecordedTrial {
    pub point: usize,
    pub trial: u32,
    pub controller: Law,
    /// `first`, `worst` or both.
    pub reasons: Vec<String>,
    pub topic: String,
}

/// One sweep point.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointSummary {
    /// The value of each swept key, in sweep order.
    pub sweep: IndexMap<String, f64>,
    /// The draws rejection loops condition at this point: each cone's acceptance and reach
    /// (`campaign::conditioned`); absent without cones.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub conditioned: Vec<Conditioned>,
    pub controllers: IndexMap<Law, ControllerSummary>,
    /// Every pair of controllers (a before b in controller order), on the same trials.
    pub paired: Vec<Paired>,
    /// Per controller, per draw column: Spearman's ρ with two metrics.
    pub sensitivity: IndexMap<Law, IndexMap<String, Sensitivity>>,
    /// The laws ranked and grouped by the paired tests (`campaign::verdict`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub verdict: Option<verdict::Verdict>,
    /// Robustness margins on each drawn numeric key, at this point ([`margins`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub margins: Vec<margins::KeyMargins>,
    /// Per law, the logistic regression of success on every drawn numeric key, standardised:
    /// odds ratios per standard deviation ([`odds`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub success_sensitivity: Option<odds::SuccessSensitivity>,
    /// A Saltelli design's Sobol' indices at this point ([`sobol`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sobol: Option<sobol::PointSobol>,
    /// Calibration by procedure: each diagnostic column's mean and quantiles over the trials
    /// where it is defined (`crate::calibration::DIAGNOSTICS`).
    #[serde(default, skip_serializing_if = "IndexMap::is_empty")]
    pub calibration: IndexMap<String, stats::Summary>,
    /// `[rare]`: each law's failure probability by rare-event estimation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rare: Option<rare::PointRare>,
}

/// One law at one sweep point: its outcomes over the trials, and its metrics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerSummary {
    pub n: u64,
    pub converged: u64,
    pub success_rate: f64,
    /// Wilson score interval.
    pub success_ci95: [f64; 2],
    /// Count of each failure that occurred (not `none`).
    pub failures: IndexMap<Failure, u64>,
    /// Over converged trials; `null` when no converged trial has the metric.
    pub metrics: IndexMap<Metric, Option<stats::Summary>>,
    /// Settle-time quantiles over every trial, one that did not converge counting as "not
    /// settled by the horizon": no survivorship bias (absent for tracking, which has no
    /// settle time).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settle_all_trials: Option<SettleAllTrials>,
    /// The `not_converged` trials split by their tail ([`NotConvergedSplit`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub not_converged_split: Option<NotConvergedSplit>,
}

/// A slow trial would have settled within this many horizons at its tail rate.
pub const SLOW_WITHIN_HORIZONS: f64 = 10.0;

/// The trials that ran to the horizon without converging, told apart by `tail_rate_per_s`: a
/// *slow* one still decays and, at that rate, would reach the tolerance within
/// [`SLOW_WITHIN_HORIZONS`] horizons, ln(e_N / tol) / rate <= 10 N dt; every other one
/// (growing, flat, too slow, or too short a tail to fit) is *stalled*. A longer horizon would
/// rescue the slow ones, not the stalled.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct NotConvergedSplit {
    pub slow: u64,
    pub stalled: u64,
}

/// Quantiles of the settle time over all `n` trials, of which `settled` converged.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SettleAllTrials {
    pub n: u64,
    pub settled: u64,
    pub p50: Censored,
    pub p90: Censored,
    pub p99: Censored,
}

/// A quantile of a time censored at the horizon: `value` when it falls among the trials that
/// settled, else `null` with `beyond_horizon` (the quantile is later than the horizon: more
/// than that fraction of trials did not settle).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Censored {
    pub value: Option<f64>,
    pub beyond_horizon: bool,
}

/// Two laws compared on the same trials of one point: the paired outcome counts and tests.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Paired {
    pub a: Law,
    pub b: Law,
    pub both: u64,
    pub only_a: u64,
    pub only_b: u64,
    pub neither: u64,
    /// Exact McNemar test on (only_a, only_b).
    pub mcnemar_p: f64,
    /// Wilcoxon signed-rank test on the settle times of trials both converged in.
    pub wilcoxon_p: Option<f64>,
    pub median_diff_settle_s: Option<f64>,
    /// `mcnemar_p` adjusted by Holm's step-down method over the point's pairs.
    #[serde(default)]
    pub mcnemar_p_holm: f64,
    /// The difference of the success rates, a − b = (only_a − only_b)/n.
    #[serde(default)]
    pub difference: f64,
    /// Tango's 95 % score interval for it (paired proportions; [`crate::stats::tango_interval`]).
    #[serde(default)]
    pub difference_ci95: Option<[f64; 2]>,
    /// `wilcoxon_p` adjusted by Holm's method over the point's pairs that have one.
    #[serde(default)]
    pub wilcoxon_p_holm: Option<f64>,
    /// The Wilcoxon signed-rank test on the settle times of *every* trial: a trial that did not
    /// settle counts as later than any that did, so a difference with one side unsettled is
    /// ±∞ and all of them tie at the top rank; both unsettled is a zero difference (dropped).
    /// No survivorship bias: a law that settles fast in the few trials it wins does not win.
    #[serde(default)]
    pub wilcoxon_all_p: Option<f64>,
    /// `wilcoxon_all_p` adjusted by Holm's method over the point's pairs that have one.
    #[serde(default)]
    pub wilcoxon_all_p_holm: Option<f64>,
    /// The law the all-trial signed ranks put later to settle (W⁺ of a − b above its mean
    /// n(n + 1)/4: `a`; below: `b`); `null` where they balance or there is no test.
    #[serde(default)]
    pub settle_all_later: Option<Law>,
    /// The Wilcoxon signed-rank test on the final errors of the trials both laws finish (a
    /// final error that is not null for both), its Holm adjustment over the point's pairs that
    /// have one, the median of a − b, and the law the signed ranks put larger.
    #[serde(default)]
    pub wilcoxon_final_error_p: Option<f64>,
    #[serde(default)]
    pub wilcoxon_final_error_p_holm: Option<f64>,
    #[serde(default)]
    pub median_diff_final_error_px: Option<f64>,
    #[serde(default)]
    pub final_error_larger: Option<Law>,
    /// The two laws gave the same outcome on every trial and the same metrics within the
    /// table's rounding (`campaign::summary::Precision::identical_tolerances`): one law written two ways
    /// (standard and alternate are, for every estimate: docs/model.md, "Corrections").
    #[serde(default)]
    pub identical: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sensitivity {
    pub final_error_px: Option<f64>,
    pub settle_time_s: Option<f64>,
}
