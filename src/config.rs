//! The TOML configuration: its keys (unknown keys are rejected), and errors that name the key
//! and its line.

use crate::model::Law;
use crate::param::{Choice, IntParam, Param};
use serde::Deserialize;
use std::fmt;
use std::ops::Range;
use std::path::Path;
use toml::de::{DeTable, DeValue};

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub controllers: Vec<Law>,
    #[serde(default)]
    pub sim: SimConfig,
    #[serde(default)]
    pub mirror: MirrorConfig,
    pub surface: SurfaceConfig,
    #[serde(rename = "camera")]
    pub cameras: Vec<CameraConfig>,
    pub task: TaskConfig,
    #[serde(default)]
    pub sensor: SensorConfig,
    pub campaign: Option<CampaignConfig>,
    #[serde(default)]
    pub scenario: ScenarioConfig,
    #[serde(default)]
    pub perturb: PerturbConfig,
    #[serde(default, rename = "sweep")]
    pub sweeps: Vec<SweepConfig>,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    #[default]
    Auto,
    Gpu,
    Cpu,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignConfig {
    /// Reports go to `reports/<name>/`; defaults to the config file's stem.
    pub name: Option<String>,
    #[serde(default)]
    pub seed: u64,
    /// Per controller and per sweep point.
    #[serde(default = "one")]
    pub trials: u32,
    #[serde(default)]
    pub backend: Backend,
    /// Trials recorded into `trajectories.mcap`: the first `record` of each sweep point, for
    /// every controller (each controller's worst trial per point is recorded as well).
    #[serde(default)]
    pub record: u32,
    /// `parquet` (default) or `csv`.
    pub table: Option<crate::table::Format>,
}

fn one() -> u32 {
    1
}

/// Start and target drawn uniformly on spherical caps around z_nom, instead of `task.start`
/// and `task.target`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioConfig {
    pub start_cone_deg: Option<f64>,
    pub target_cone_deg: Option<f64>,
}

/// What the controller believes, versus the true rig. Each value is a magnitude; directions
/// (rotation axes, offsets) are drawn uniformly.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PerturbConfig {
    /// Rotation error of each camera about a uniformly random axis, degrees.
    pub camera_rotation_deg: Param,
    /// Centre error of each camera in a uniformly random direction, mm.
    pub camera_center_mm: Param,
    /// `f̂ = f (1 + s)`, per camera.
    pub focal_scale: Param,
    /// Principal point offset in a uniformly random image direction, px, per camera.
    pub principal_point_px: Param,
    /// The estimated plane's normal tilted by this angle about a random axis ⟂ n, degrees.
    pub normal_deg: Param,
    /// `δ̂ = δ (1 + s)`.
    pub distance_scale: Param,
}

impl Default for PerturbConfig {
    fn default() -> Self {
        Self {
            camera_rotation_deg: Param::Fixed(0.0),
            camera_center_mm: Param::Fixed(0.0),
            focal_scale: Param::Fixed(0.0),
            principal_point_px: Param::Fixed(0.0),
            normal_deg: Param::Fixed(0.0),
            distance_scale: Param::Fixed(0.0),
        }
    }
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepConfig {
    /// A numeric key, e.g. `perturb.camera_rotation_deg`.
    pub key: String,
    pub values: Vec<f64>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    pub dt: Param,
    pub steps: IntParam,
    pub gain: Param,
    pub tolerance_px: Param,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            dt: Param::Fixed(0.001),
            steps: IntParam::Fixed(1000),
            gain: Param::Fixed(10.0),
            tolerance_px: Param::Fixed(0.5),
        }
    }
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MirrorConfig {
    pub max_rate: Param,
    pub range_deg: Param,
}

impl Default for MirrorConfig {
    fn default() -> Self {
        Self {
            max_rate: Param::Fixed(50.0),
            range_deg: Param::Fixed(30.0),
        }
    }
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorConfig {
    pub pixel_noise_px: Param,
    pub latency_frames: IntParam,
    pub encoder_noise_rad: Param,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self {
            pixel_noise_px: Param::Fixed(0.0),
            latency_frames: IntParam::Fixed(0),
            encoder_noise_rad: Param::Fixed(0.0),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SurfaceKind {
    Plane,
    Sphere,
    Cylinder,
    Bumps,
}

impl SurfaceKind {
    pub fn name(self) -> &'static str {
        match self {
            SurfaceKind::Plane => "plane",
            SurfaceKind::Sphere => "sphere",
            SurfaceKind::Cylinder => "cylinder",
            SurfaceKind::Bumps => "bumps",
        }
    }
}

/// All surface keys; which ones a kind needs is checked when the scenario is built, so that the
/// error can say which key is missing or does not belong.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceConfig {
    /// A kind, or `{ choice = [...] }` of kinds (then the keys of every chosen kind are given).
    pub kind: Choice<SurfaceKind>,
    pub normal: Option<[f64; 3]>,
    pub distance: Option<Param>,
    pub center: Option<[f64; 3]>,
    pub radius: Option<Param>,
    pub point: Option<[f64; 3]>,
    pub axis: Option<[f64; 3]>,
    pub amplitude: Option<Param>,
    pub wavelength: Option<Param>,
    pub motion: Option<MotionConfig>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionConfig {
    /// mm
    pub amplitude: Param,
    /// Hz
    pub frequency: Param,
    /// rad
    #[serde(default = "zero")]
    pub phase: Param,
}

fn zero() -> Param {
    Param::Fixed(0.0)
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraConfig {
    pub center: [f64; 3],
    pub look_at: [f64; 3],
    pub down: Option<[f64; 3]>,
    pub f: Option<f64>,
    pub fx: Option<f64>,
    pub fy: Option<f64>,
    pub principal_point: [f64; 2],
    pub resolution: [u32; 2],
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TaskKind {
    #[default]
    Regulation,
    Tracking,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PathKind {
    Circle,
    Line,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskConfig {
    #[serde(default)]
    pub kind: TaskKind,
    /// Beam direction at k = 0 (normalised on read); or drawn, see `scenario.start_cone_deg`.
    pub start: Option<[f64; 3]>,
    /// Regulation: the target beam. Tracking along a line: the beam of the line's first point.
    pub target: Option<[f64; 3]>,
    pub path: Option<PathKind>,
    /// Tracking along a circle: the beam of the circle's centre.
    pub center: Option<[f64; 3]>,
    pub radius_mm: Option<Param>,
    pub speed_mm_s: Option<Param>,
    pub phase_deg: Option<Param>,
    /// Tracking along a line: its direction in R0, projected onto the tangent plane.
    pub direction: Option<[f64; 3]>,
}

/// A configuration error, located where the parser knows the place.
#[derive(Clone, Debug, PartialEq)]
pub struct ConfigError {
    /// The config key, e.g. `camera[1].center`; empty for errors of the whole document.
    pub key: String,
    /// 1-based line of the key (or of the nearest enclosing table that exists).
    pub line: Option<usize>,
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.line, self.key.is_empty()) {
            (Some(line), false) => write!(f, "line {line}: `{}`: {}", self.key, self.message),
            (None, false) => write!(f, "`{}`: {}", self.key, self.message),
            (Some(line), true) => write!(f, "line {line}: {}", self.message),
            (None, true) => f.write_str(&self.message),
        }
    }
}

impl std::error::Error for ConfigError {}

/// A config with its source text, to locate keys in error messages.
#[derive(Clone, Debug)]
pub struct LoadedConfig {
    pub config: Config,
    pub source: String,
}

impl LoadedConfig {
    pub fn parse(source: &str) -> Result<Self, ConfigError> {
        let config = toml::from_str::<Config>(source).map_err(|e| {
            let line = e.span().map(|s| line_of(source, s.start));
            ConfigError {
                key: String::new(),
                line,
                message: e.message().trim_end().to_string(),
            }
        })?;
        Ok(Self {
            config,
            source: source.to_string(),
        })
    }

    pub fn read(path: &Path) -> anyhow::Result<Self> {
        let source = std::fs::read_to_string(path)
            .map_err(|e| anyhow::anyhow!("cannot read config {}: {e}", path.display()))?;
        Self::parse(&source).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
    }

    /// An error at `key` (dotted, with `[i]` for array elements).
    pub fn error(&self, key: &str, message: impl Into<String>) -> ConfigError {
        ConfigError {
            key: key.to_string(),
            line: locate(&self.source, key),
            message: message.into(),
        }
    }
}

/// 1-based line of a byte offset.
fn line_of(source: &str, offset: usize) -> usize {
    source[..offset.min(source.len())].matches('\n').count() + 1
}

/// The line of `key` in `source`, or of the deepest part of it that exists.
pub fn locate(source: &str, key: &str) -> Option<usize> {
    let doc = DeTable::parse(source).ok()?;
    let mut span: Option<Range<usize>> = None;
    let mut table = doc.get_ref();
    let mut value: Option<&DeValue> = None;
    for part in key.split('.') {
        let (name, index) = match part.split_once('[') {
            Some((name, rest)) => (name, rest.trim_end_matches(']').parse::<usize>().ok()),
            None => (part, None),
        };
        if let Some(DeValue::Table(t)) = value {
            table = t;
        } else if value.is_some() {
            break;
        }
        let Some((k, v)) = table.get_key_value(name) else {
            break;
        };
        span = Some(k.span());
        value = Some(v.get_ref());
        if let Some(i) = index {
            let Some(DeValue::Array(items)) = value else {
                break;
            };
            let Some(item) = items.get(i) else { break };
            span = Some(item.span());
            value = Some(item.get_ref());
        }
    }
    span.map(|s| line_of(source, s.start))
}

/// A small valid config for unit tests: two cameras, a plane, a fixed start and target, two
/// laws. Tables such as `[sim]`, `[sensor]` or `[perturb]` may be appended.
#[cfg(test)]
pub(crate) const TEST_RIG: &str = r#"
controllers = ["epipolar", "standard"]
[surface]
kind = "plane"
normal = [0.0, 0.0, 1.0]
distance = 30.0
[[camera]]
center = [8.0, -5.0, 0.0]
look_at = [0.0, 0.0, 30.0]
f = 800.0
principal_point = [320.0, 240.0]
resolution = [640, 480]
[[camera]]
center = [-8.0, -5.0, 0.0]
look_at = [0.0, 0.0, 30.0]
f = 800.0
principal_point = [320.0, 240.0]
resolution = [640, 480]
[task]
start = [0.0, 0.0, 1.0]
target = [0.05, 0.0, 1.0]
"#;

#[cfg(test)]
mod tests {
    use super::*;

    const DOC: &str = "controllers = [\"standard\"]\n\n[sim]\ndt = 0.001\n\n[[camera]]\ncenter = [1, 2, 3]\n\n[[camera]]\ncenter = [4, 5, 6]\nf = 800.0\n";

    #[test]
    fn keys_are_located_by_line() {
        assert_eq!(locate(DOC, "controllers"), Some(1));
        assert_eq!(locate(DOC, "sim.dt"), Some(4));
        assert_eq!(locate(DOC, "camera[0].center"), Some(7));
        assert_eq!(locate(DOC, "camera[1].f"), Some(11));
        // A missing key points at the deepest part that exists.
        assert_eq!(locate(DOC, "camera[1].fx"), Some(9));
        assert_eq!(locate(DOC, "sim.steps"), Some(3));
        assert_eq!(locate(DOC, "surface.radius"), None);
    }
}
