//! Settings that the configuration holds and the layers above read: plain data with their
//! defaults, no computation.

use serde::{Deserialize, Serialize};

/// The predictor's scale.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scale {
    #[default]
    Linear,
    Log,
}

/// How the margins are computed (`[analysis]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// The success rate whose crossing is the margin.
    pub level: f64,
    /// The one-sided confidence of the bound.
    pub confidence: f64,
    pub scale: Scale,
    /// Whether the drawn keys are fitted at each point (margins and the regression of success).
    #[serde(default = "yes")]
    pub drawn_fits: bool,
}

fn yes() -> bool {
    true
}

impl Default for Settings {
    fn default() -> Settings {
        Settings {
            level: 0.95,
            confidence: 0.95,
            scale: Scale::Linear,
            drawn_fits: true,
        }
    }
}

/// `[analysis] memory_mb` unless set: the statistics' sorts in 1 GB.
pub const DEFAULT_MEMORY_MB: f64 = 1024.0;

/// `[campaign] tune_gain`: each law over a gain grid, and the comparison at each law's best
/// gain (`campaign::tune`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TuneGain {
    /// The grid's smallest and largest gain, 1/s (log-spaced between them).
    pub range: [f64; 2],
    /// Gains on the grid.
    pub points: u32,
}

/// `[rare]`: each law's failure probability at each sweep point by rare-event estimation
/// (`campaign::rare`), beside the campaign's crude trials.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Rare {
    pub method: RareMethod,
    /// Subset simulation: each intermediate level's conditional probability. Importance
    /// sampling: the fraction of each cross-entropy round that sets its threshold.
    pub p0: f64,
    /// Trials per level (subset simulation) or per round (importance sampling).
    pub per_level: u32,
    /// Independent estimates are added, and averaged, until the CoV is at most this (or
    /// `max_trials` would be passed).
    pub target_cov: f64,
    /// Levels (subset simulation) or rounds (importance sampling) at most.
    pub max_levels: u32,
    /// Trials per law and sweep point at most, over every estimate.
    pub max_trials: u64,
}

impl Default for Rare {
    fn default() -> Self {
        Rare {
            method: RareMethod::Subset,
            p0: 0.1,
            per_level: 10_000,
            target_cov: 0.2,
            max_levels: 10,
            max_trials: 1_000_000,
        }
    }
}

/// How `[rare]` estimates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RareMethod {
    /// Subset simulation (Au & Beck 2001).
    #[default]
    Subset,
    /// Importance sampling, a Gaussian proposal whose mean is fitted by cross-entropy.
    Importance,
}

impl RareMethod {
    pub fn name(self) -> &'static str {
        match self {
            RareMethod::Subset => "subset",
            RareMethod::Importance => "importance",
        }
    }
}

/// The stopping rule, as the config gives it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Until {
    /// The largest Wilson 95 % half-width accepted, for every law at every point.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub success_ci_halfwidth: Option<f64>,
    /// A Saltelli design: the widest 95 % interval of a Sobol' index accepted.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sobol_ci_width: Option<f64>,
    /// Trials (a Saltelli design: base samples) per point at most.
    pub max_trials: u32,
    /// Trials (base samples) added per round, at every point.
    pub block: u32,
}

/// The file formats of the table.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// `trials.parquet`: typed columns, zstd; pandas, polars, pyarrow, DuckDB and MATLAB read it.
    #[default]
    Parquet,
    /// `trials.csv`: text, one row per line.
    Csv,
}

impl Format {
    pub const ALL: [Format; 2] = [Format::Parquet, Format::Csv];

    pub fn file(self) -> &'static str {
        match self {
            Format::Parquet => "trials.parquet",
            Format::Csv => "trials.csv",
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Format::Parquet => "parquet",
            Format::Csv => "csv",
        }
    }
}

/// Bootstrap resamples behind each interval unless `[analysis] sobol_resamples` says otherwise.
pub const DEFAULT_RESAMPLES: u32 = 200;
