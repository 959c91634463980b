//! One recorded step as it is stored in `trajectories.mcap` and read back by the report: the
//! MCAP message payload (JSON) and its JSON Schema, kept next to each other.

use crate::cpu::trial::StepRecord;
use crate::model::Failure;
use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

/// An image point, pixels.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pixel {
    pub u: f64,
    pub v: f64,
}

/// A vector in the mirror frame R0.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Xyz {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// What one camera saw at a step; `null` where the point is behind it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraStep {
    /// The true spot's pixel.
    #[serde(rename = "true")]
    pub truth: Option<Pixel>,
    /// The pixel measured at this step (noise added, before latency).
    pub measured: Option<Pixel>,
    /// The target's pixel.
    pub target: Option<Pixel>,
}

/// One step of one trial: the payload of one MCAP message.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepMessage {
    pub k: u32,
    /// Simulated time, s (also the message's `log_time`, in ns).
    pub t: f64,
    pub error_px: f64,
    pub error_mm: f64,
    pub cameras: Vec<CameraStep>,
    /// Beam direction.
    pub z: Xyz,
    /// The saturated rate sent at this step, rad/s; `null` at the last step.
    pub omega: Option<Xyz>,
    /// `running` before the last recorded step; there, how the trial ended: `converged` or the
    /// failure reason (as in `trials.csv`).
    pub state: String,
}

fn pixel(p: Option<Vector2<f64>>) -> Option<Pixel> {
    p.map(|p| Pixel { u: p.x, v: p.y })
}

fn xyz(v: &Vector3<f64>) -> Xyz {
    Xyz {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

/// The state of a trial's last recorded step.
pub fn final_state(failure: Failure) -> &'static str {
    match failure {
        Failure::None => "converged",
        f => f.name(),
    }
}

impl StepMessage {
    /// Every step of a trial that ended with `failure` (its last step carries it).
    pub fn of_trial(trajectory: &[StepRecord], n_cams: usize, failure: Failure) -> Vec<Self> {
        let last = trajectory.len().saturating_sub(1);
        trajectory
            .iter()
            .enumerate()
            .map(|(i, step)| Self::new(step, n_cams, i == last, failure))
            .collect()
    }

    /// `last` marks the trial's last recorded step, which carries `failure`.
    pub fn new(s: &StepRecord, n_cams: usize, last: bool, failure: Failure) -> Self {
        Self {
            k: s.k,
            t: s.t,
            error_px: s.error_px,
            error_mm: s.error_mm,
            cameras: (0..n_cams)
                .map(|i| CameraStep {
                    truth: pixel(s.p_true[i]),
                    measured: pixel(s.p_meas[i]),
                    target: pixel(s.p_target[i]),
                })
                .collect(),
            z: xyz(&s.z),
            omega: s.omega.as_ref().map(xyz),
            state: if last {
                final_state(failure)
            } else {
                "running"
            }
            .to_string(),
        }
    }
}

/// The JSON Schema of [`StepMessage`] (draft 2020-12). It lists every field and allows no
/// others, so a payload that drifts from the struct fails validation.
pub fn schema() -> Value {
    let number = json!({"type": "number"});
    let object = |props: &[&str]| {
        let p: serde_json::Map<String, Value> = props
            .iter()
            .map(|k| ((*k).to_string(), number.clone()))
            .collect();
        json!({"type": "object", "properties": p, "required": props, "additionalProperties": false})
    };
    let nullable = |mut v: Value| {
        v["type"] = json!(["object", "null"]);
        v
    };
    let pixel = nullable(object(&["u", "v"]));
    let mut states = vec!["running", "converged"];
    states.extend(
        Failure::ALL
            .iter()
            .filter(|f| **f != Failure::None)
            .map(|f| f.name()),
    );
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "laservs.Step",
        "description": "One step of a closed-loop laser-steering trial",
        "type": "object",
        "properties": {
            "k": {"type": "integer", "minimum": 0},
            "t": {"type": "number", "description": "simulated time, s"},
            "error_px": {"type": "number", "description": "image error in camera 0, px"},
            "error_mm": {"type": "number", "description": "spot-to-target distance, mm"},
            "cameras": {
                "type": "array",
                "items": {
                    "type": "object",
                    "properties": {"true": pixel, "measured": pixel, "target": pixel},
                    "required": ["true", "measured", "target"],
                    "additionalProperties": false,
                },
            },
            "z": object(&["x", "y", "z"]),
            "omega": nullable(object(&["x", "y", "z"])),
            "state": {"type": "string", "enum": states},
        },
        "required": ["k", "t", "error_px", "error_mm", "cameras", "z", "omega", "state"],
        "additionalProperties": false,
    })
}

/// A trial's trajectory as JSON: one [`StepMessage`] per step, the form `trajectories.mcap`
/// stores (the last step's `state` says how the trial ended).
pub fn trajectory_json(steps: &[StepRecord], n_cams: usize, failure: Failure) -> Vec<Value> {
    StepMessage::of_trial(steps, n_cams, failure)
        .iter()
        .map(|m| serde_json::to_value(m).expect("a step serialises"))
        .collect()
}
