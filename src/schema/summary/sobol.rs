//! A Saltelli design's inputs and Sobol' indices, as `summary.json` holds them (computed by
//! `campaign::sobol`).

use crate::model::Law;
use crate::stats::{SobolIndex, SobolUndefined};
use indexmap::IndexMap;
use serde::{Deserialize, Serialize};

/// One input of the design: its name (a source's, or a group's) and the random sources in it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Input {
    pub name: String,
    /// In words, with its unit (the page and the plots use it).
    pub label: String,
    pub members: Vec<String>,
}

/// The indices of one output, or why they are not defined.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Output {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub undefined: Option<SobolUndefined>,
    /// The base samples whose d + 2 runs do not all give the same output: all the information
    /// the indices rest on (with rare failures, few, and the success indices are noisy).
    pub varied: u64,
    /// Per input, in the design's order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub indices: Vec<Entry>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    pub input: String,
    #[serde(flatten)]
    pub index: SobolIndex,
}

/// A law's indices, or a pair's (of the difference a − b).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Outputs {
    /// Success, 0 or 1.
    pub success: Output,
    /// The settle time, a trial that did not settle counting as the horizon.
    pub settle_time_s: Output,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairOutputs {
    pub a: Law,
    pub b: Law,
    #[serde(flatten)]
    pub outputs: Outputs,
}

/// A point's Sobol' indices.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointSobol {
    pub controllers: IndexMap<Law, Outputs>,
    /// The difference of each pair's outcomes, a before b in controller order.
    pub differences: Vec<PairOutputs>,
}

/// The design as the summary states it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SobolDesign {
    pub base_samples: u32,
    pub runs_per_point: u32,
    pub inputs: Vec<Input>,
    pub resamples: u32,
    /// The estimators, in words.
    pub estimators: String,
}

impl SobolDesign {
    /// Runs per base sample, d + 2 (as `campaign::sobol::Design::step`).
    pub fn step(&self) -> usize {
        self.inputs.len() + 2
    }
}
