//! What a run of a campaign is: the fields that its shards and its resumption must share.

use super::hash::campaign_config_hash;
use super::plan::{Overrides, Plan};
use crate::config::edit::Edit;
use crate::config::{Backend, LoadedConfig};
use crate::engine::Engine;
use crate::schema::summary::Adapter;
use crate::table::Format;
use serde::{Deserialize, Serialize};

/// What a run of a campaign is: every field that two shards of one campaign, or a run and its
/// resumption, must share. One definition, so that `merge` and `--resume` check the same
/// fields and name the same ones when they differ.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Campaign {
    pub version: String,
    pub config_hash: String,
    pub seed: u64,
    /// The command-line values it ran with.
    pub overrides: ShardOverrides,
    /// Trials per sweep point of the whole campaign.
    pub trials: u32,
    pub points: u32,
    /// `cpu` or `gpu`: f64 and f32 metrics differ, so rows of both cannot be joined.
    pub backend: String,
    pub adapter: Option<Adapter>,
    pub table: Format,
}

impl Campaign {
    /// The campaign `plan` runs on `engine`.
    pub fn of(cfg: &LoadedConfig, plan: &Plan, over: &Overrides, engine: &Engine) -> Campaign {
        Campaign {
            version: env!("CARGO_PKG_VERSION").into(),
            config_hash: campaign_config_hash(cfg),
            seed: plan.seed,
            overrides: ShardOverrides::of(cfg, over),
            trials: plan.trials,
            points: plan.points.len() as u32,
            backend: engine.name().into(),
            adapter: engine.adapter(),
            table: plan.table,
        }
    }

    /// The names of the fields in which `other` differs from this one.
    pub fn differences(&self, other: &Campaign) -> Vec<&'static str> {
        let fields = [
            ("version", self.version != other.version),
            ("config", self.config_hash != other.config_hash),
            ("seed", self.seed != other.seed),
            ("command-line overrides", self.overrides != other.overrides),
            ("trials per point", self.trials != other.trials),
            ("sweep points", self.points != other.points),
            ("backend", self.backend != other.backend),
            ("adapter", self.adapter != other.adapter),
            ("table format", self.table != other.table),
        ];
        fields.iter().filter(|f| f.1).map(|f| f.0).collect()
    }
}

/// The overrides of the command line a run used (those that change its results).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ShardOverrides {
    pub trials: Option<u32>,
    /// `--record` (absent from shards written before it existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub record: Option<u32>,
    pub seed: Option<u64>,
    pub backend: Option<Backend>,
    pub table: Option<Format>,
    /// `--set` and `--sweep`, in order (absent from shards written before they existed).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub edits: Vec<Edit>,
}

impl ShardOverrides {
    /// The overrides of `over`, and the edits `cfg` was read with, that change a run's
    /// results.
    pub fn of(cfg: &LoadedConfig, over: &Overrides) -> Self {
        ShardOverrides {
            trials: over.trials,
            record: over.record,
            seed: over.seed,
            backend: over.backend,
            table: over.table,
            edits: cfg.edits.clone(),
        }
    }
}
