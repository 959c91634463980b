//! The TOML configuration: its keys (unknown keys are rejected), and errors that name the key
//! and its line.

pub mod camera_file;
pub mod edit;
mod params;
pub mod settings;

use crate::model::Law;
use crate::param::{Choice, IntParam, Param, PerCamera};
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
    /// Optional: regulation by default, its start and target from the cones where they are
    /// drawn.
    #[serde(default)]
    pub task: TaskConfig,
    #[serde(default)]
    pub sensor: SensorConfig,
    pub campaign: Option<CampaignConfig>,
    #[serde(default)]
    pub scenario: ScenarioConfig,
    #[serde(default)]
    pub perturb: PerturbConfig,
    #[serde(default)]
    pub calibration: CalibrationConfig,
    #[serde(default, rename = "sweep")]
    pub sweeps: Vec<SweepConfig>,
    #[serde(default)]
    pub analysis: AnalysisConfig,
    /// Rare-event estimation of each law's failure probability (`campaign::rare`).
    pub rare: Option<settings::Rare>,
}

/// How the statistics are computed from the table (not the trials: changing it changes the
/// summary, never the table).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AnalysisConfig {
    /// The success rate whose crossing is a robustness margin.
    pub margin_level: f64,
    /// The one-sided confidence of the margin's bound.
    pub margin_confidence: f64,
    /// `linear` or `log`: the margin's predictor is the key's value or its logarithm.
    pub margin_scale: settings::Scale,
    /// The fits on the drawn keys at each point (their margins and the regression of success).
    /// They cost host time per trial and controller; `false` skips them
    /// where host time matters more (the swept keys' margins are kept).
    pub drawn_fits: bool,
    /// Saltelli designs: inputs that count as one (group name → its members: a draw column,
    /// a per-camera key for all its cameras, a beam, or `noise`).
    pub sobol_groups: indexmap::IndexMap<String, Vec<String>>,
    /// Saltelli designs: bootstrap resamples behind each index's interval.
    pub sobol_resamples: u32,
    /// The memory the statistics' sorts hold at most, MB; beyond it they spill to the
    /// report's temporaries. It changes where the work is done, never a number.
    pub memory_mb: f64,
}

impl Default for AnalysisConfig {
    fn default() -> AnalysisConfig {
        let d = settings::Settings::default();
        AnalysisConfig {
            margin_level: d.level,
            margin_confidence: d.confidence,
            margin_scale: d.scale,
            drawn_fits: d.drawn_fits,
            sobol_groups: indexmap::IndexMap::new(),
            sobol_resamples: settings::DEFAULT_RESAMPLES,
            memory_mb: settings::DEFAULT_MEMORY_MB,
        }
    }
}

/// Where the trials run: the GPU when one opens (`auto`), the WGSL program on a GPU (`gpu`),
/// or the f64 CPU reference (`cpu`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    #[default]
    Auto,
    Gpu,
    Cpu,
}

impl Backend {
    /// As the config and `--backend` spell it.
    pub fn name(self) -> &'static str {
        match self {
            Backend::Auto => "auto",
            Backend::Gpu => "gpu",
            Backend::Cpu => "cpu",
        }
    }
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignConfig {
    /// Reports go to `runs/<name>/` unless `--out` says otherwise; defaults to the config
    /// file's stem.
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
    pub table: Option<settings::Format>,
    /// Trials per row group of `trials.parquet` (default 65 536): a fixed number per campaign,
    /// so that the file's bytes depend only on the config and seed.
    pub row_group_trials: Option<u32>,
    /// `fixed` (default: `trials` independent trials) or `saltelli` (`trials` base samples of
    /// a Saltelli design for Sobol' indices, `campaign::sobol`).
    #[serde(default)]
    pub design: DesignKind,
    /// Adaptive sample size: trials added `block` at a time until every Wilson half-width is
    /// at most `success_ci_halfwidth`, or `max_trials` (`campaign::adaptive`).
    pub until: Option<settings::Until>,
    /// Run although a cone's rejection loop admits under 5 % of its draws, or its admitted
    /// beams reach less than 95 % of its half-angle (`campaign::conditioned`).
    #[serde(default)]
    pub allow_conditioned: bool,
    /// Each law over a gain grid, and the comparison at each law's best gain.
    pub tune_gain: Option<settings::TuneGain>,
}

/// How a campaign's trials are drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DesignKind {
    #[default]
    Fixed,
    Saltelli,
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
    /// Rotation error of each camera about a uniformly random axis, degrees. Each per-camera
    /// key takes one value for every camera or a list `[camera0, camera1]`.
    pub camera_rotation_deg: PerCamera,
    /// Centre error of each camera in a uniformly random direction, mm.
    pub camera_center_mm: PerCamera,
    /// `f̂ = f (1 + s)`, per camera.
    pub focal_scale: PerCamera,
    /// Principal point offset in a uniformly random image direction, px, per camera.
    pub principal_point_px: PerCamera,
    /// The estimated plane's normal tilted by this angle about a random axis ⟂ n, degrees.
    pub normal_deg: Param,
    /// `δ̂ = δ (1 + s)`.
    pub distance_scale: Param,
    /// Absolute errors of the believed lens distortion coefficients, `D̂ = D + δ`, per camera,
    /// signed.
    pub distortion_k1: PerCamera,
    pub distortion_k2: PerCamera,
    pub distortion_p1: PerCamera,
    pub distortion_p2: PerCamera,
    pub distortion_k3: PerCamera,
}

impl Default for PerturbConfig {
    fn default() -> Self {
        Self {
            camera_rotation_deg: PerCamera::All(Param::Fixed(0.0)),
            camera_center_mm: PerCamera::All(Param::Fixed(0.0)),
            focal_scale: PerCamera::All(Param::Fixed(0.0)),
            principal_point_px: PerCamera::All(Param::Fixed(0.0)),
            normal_deg: Param::Fixed(0.0),
            distance_scale: Param::Fixed(0.0),
            distortion_k1: PerCamera::All(Param::Fixed(0.0)),
            distortion_k2: PerCamera::All(Param::Fixed(0.0)),
            distortion_p1: PerCamera::All(Param::Fixed(0.0)),
            distortion_p2: PerCamera::All(Param::Fixed(0.0)),
            distortion_k3: PerCamera::All(Param::Fixed(0.0)),
        }
    }
}

/// How the beliefs are made: perturbed by `[perturb]` (the default), or estimated by a
/// simulated lab calibration (`crate::calibration`, docs/model.md "Calibration by procedure").
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CalibrationConfig {
    pub method: CalibrationMethod,
    /// Calibration poses of the beam.
    pub points: IntParam,
    /// Half-angle of the cap the poses are drawn on, deg; default half the mirror range.
    pub cone_deg: Option<Param>,
    pub scene: CalibrationScene,
    /// Depths of the calibration planes from the base plane, mm (`scene = "planes"`).
    pub depths_mm: Vec<f64>,
    /// Standard deviation of the spot detection during calibration, px per axis.
    pub pixel_noise_px: Param,
    /// Standard deviation of the encoder during calibration, rad.
    pub encoder_noise_rad: Param,
    /// Relative error of each measured `|C_i|` (the metric scale of the standard laws).
    pub baseline_scale: Param,
    pub plane: PlaneBelief,
    /// Spots on the tissue for the plane fit.
    pub plane_points: IntParam,
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        Self {
            method: CalibrationMethod::Perturb,
            points: IntParam::Fixed(24),
            cone_deg: None,
            scene: CalibrationScene::Planes,
            depths_mm: vec![-5.0, 0.0, 5.0],
            pixel_noise_px: Param::Fixed(0.3),
            encoder_noise_rad: Param::Fixed(0.0),
            baseline_scale: Param::Fixed(0.0),
            plane: PlaneBelief::Fit,
            plane_points: IntParam::Fixed(12),
        }
    }
}

impl CalibrationConfig {
    pub fn estimates(&self) -> bool {
        self.method == CalibrationMethod::Estimate
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CalibrationMethod {
    #[default]
    Perturb,
    Estimate,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CalibrationScene {
    #[default]
    Planes,
    Surface,
}

/// Where the plane of the standard and alternate laws comes from under `estimate`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PlaneBelief {
    #[default]
    Fit,
    Perturb,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepConfig {
    /// A numeric key, e.g. `perturb.camera_rotation_deg`.
    pub key: crate::keys::SweepKey,
    pub values: Vec<f64>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    pub dt: Param,
    pub steps: IntParam,
    pub gain: Gain,
    pub tolerance_px: Param,
    /// `[sim.gains]`: a law's own constant gain, instead of `gain`.
    pub gains: LawGains,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            dt: Param::Fixed(0.001),
            steps: IntParam::Fixed(1000),
            gain: Gain::Constant(Param::Fixed(10.0)),
            tolerance_px: Param::Fixed(0.5),
            gains: LawGains::default(),
        }
    }
}

/// `sim.gain`: a constant λ (a number or a distribution), or ViSP's adaptive schedule
/// `{ adaptive = { at_zero, at_infinity, slope_at_zero } }` (docs/model.md, "Gain schedule").
#[derive(Clone, Debug, PartialEq)]
pub enum Gain {
    Constant(Param),
    Adaptive(AdaptiveGain),
}

impl Gain {
    /// The constant gain's parameter (`None` for a schedule).
    pub fn constant(&self) -> Option<&Param> {
        match self {
            Gain::Constant(p) => Some(p),
            Gain::Adaptive(_) => None,
        }
    }
}

/// `λ(x) = a e^(−b x) + λ∞`, `a = λ0 − λ∞`, `b = λ'0 / a` (0 where `a` is 0), x in pixels.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdaptiveGain {
    /// λ0 = λ(0), 1/s.
    pub at_zero: f64,
    /// λ∞, the gain far from the target, 1/s.
    pub at_infinity: f64,
    /// λ'0 = −dλ/dx at 0 as ViSP states it (positive: the gain falls as the error grows),
    /// 1/(s px).
    pub slope_at_zero: f64,
}

impl<'de> Deserialize<'de> for Gain {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(GainVisitor)
    }
}

struct GainVisitor;

impl<'de> serde::de::Visitor<'de> for GainVisitor {
    type Value = Gain;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(
            "a number, a distribution, or { adaptive = { at_zero, at_infinity, slope_at_zero } }",
        )
    }
    fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Gain, E> {
        Ok(Gain::Constant(Param::Fixed(v)))
    }
    fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Gain, E> {
        Ok(Gain::Constant(Param::Fixed(v as f64)))
    }
    fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Gain, E> {
        Ok(Gain::Constant(Param::Fixed(v as f64)))
    }
    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Gain, A::Error> {
        use serde::de::Error;
        let Some(name) = map.next_key::<String>()? else {
            return Err(A::Error::custom(
                "an empty table; expected a number, a distribution or { adaptive = ... }",
            ));
        };
        if name != "adaptive" {
            return crate::param::distribution_named(&name, map).map(Gain::Constant);
        }
        let a: AdaptiveGain = map.next_value()?;
        if let Some(extra) = map.next_key::<String>()? {
            return Err(A::Error::custom(format!(
                "`{extra}` after `adaptive`: the gain is one schedule"
            )));
        }
        Ok(Gain::Adaptive(a))
    }
}

/// `[sim.gains]`: per law, its own constant gain (a number or a distribution).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(transparent)]
pub struct LawGains(pub std::collections::BTreeMap<Law, Param>);

impl LawGains {
    pub fn get(&self, law: Law) -> Option<&Param> {
        self.0.get(&law)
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
    /// The optimal stereo correction of the measured pair, for the laws that use both cameras.
    pub stereo_correction: StereoCorrection,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self {
            pixel_noise_px: Param::Fixed(0.0),
            latency_frames: IntParam::Fixed(0),
            encoder_noise_rad: Param::Fixed(0.0),
            stereo_correction: StereoCorrection::None,
        }
    }
}

/// `sensor.stereo_correction` (docs/model.md, "Stereo spot correction").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum StereoCorrection {
    /// The law reads the measured pair as it is.
    #[default]
    None,
    /// The pair is replaced by the nearest pair that satisfies the believed epipolar
    /// constraint between the cameras (Hartley-Sturm).
    Optimal,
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
    /// The optical centre in R0, mm (with `look_at` or `rotation`).
    pub center: Option<[f64; 3]>,
    /// The pose by look-at: the point the optical axis passes through.
    pub look_at: Option<[f64; 3]>,
    pub down: Option<[f64; 3]>,
    /// The pose as calibrated: the camera-to-R0 rotation, rows as written, its columns the
    /// camera's axes in R0 (with `center`).
    pub rotation: Option<[[f64; 3]; 3]>,
    /// The pose in OpenCV's extrinsic convention, cP = R P + t (instead of `center`).
    pub rig_to_camera: Option<RigToCamera>,
    /// The pose relative to camera 0 in OpenCV's stereo convention, `c1P = R c0P + T`
    /// (`stereoCalibrate`'s R and T, mm).
    pub from_camera0: Option<RigToCamera>,
    pub f: Option<f64>,
    pub fx: Option<f64>,
    pub fy: Option<f64>,
    /// Required, unless a calibration `file` gives it.
    pub principal_point: Option<[f64; 2]>,
    /// Required, unless a calibration `file` gives it.
    pub resolution: Option<[u32; 2]>,
    /// OpenCV's plumb_bob coefficients `[k1, k2, p1, p2, k3]` of the true lens (zeros when
    /// neither the table nor its file gives them).
    pub distortion: Option<[f64; 5]>,
    /// A calibration file (ROS `camera_info`, OpenCV FileStorage YAML or JSON), relative to
    /// the config: it fills the keys the table leaves out.
    pub file: Option<String>,
    /// Millimetres per unit of the calibration file's stereo `T` (1: the file's T is in mm).
    pub translation_scale: Option<f64>,
}

impl CameraConfig {
    /// The lens's coefficients, zeros for a pinhole.
    pub fn distortion(&self) -> [f64; 5] {
        self.distortion.unwrap_or_default()
    }
}

/// OpenCV's extrinsics of a camera: `cP = rotation P + translation`, P in R0, mm.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigToCamera {
    pub rotation: [[f64; 3]; 3],
    pub translation: [f64; 3],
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

#[derive(Clone, Debug, Default, Deserialize)]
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
    /// Per camera, how far (px) camera i's given target lies from the image of the target
    /// point, in a uniformly random image direction: incoherent targets (docs/model.md).
    pub target_noise_px: Option<PerCamera>,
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

impl ConfigError {
    /// This error in the config file at `file` (empty: a config given as text, no file), as
    /// the typed [`InFile`] that front ends read the key, line and file from.
    pub fn in_file(self, file: &Path) -> anyhow::Error {
        InFile {
            file: (!file.as_os_str().is_empty()).then(|| file.to_path_buf()),
            error: self,
        }
        .into()
    }
}

/// A [`ConfigError`] with the config file it is in (`None` for a config given as text).
#[derive(Clone, Debug, PartialEq)]
pub struct InFile {
    pub file: Option<std::path::PathBuf>,
    pub error: ConfigError,
}

impl fmt::Display for InFile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.file {
            Some(file) => write!(f, "{}: {}", file.display(), self.error),
            None => write!(f, "{}", self.error),
        }
    }
}

impl std::error::Error for InFile {}

/// A config with its source text, to locate keys in error messages.
#[derive(Clone, Debug)]
pub struct LoadedConfig {
    pub config: Config,
    /// The text parsed: the file with the command line's edits made.
    pub source: String,
    /// The file as given, whose SHA-256 is the campaign's `config_hash`.
    pub given: String,
    /// The command line's `--set` and `--sweep`, in order.
    pub edits: Vec<edit::Edit>,
    /// The calibration files the cameras were read from, in camera order.
    pub camera_files: Vec<UsedFile>,
    /// Given as text or a structure (the Python package's `run(config=...)`), not read from a
    /// file: `config_hash` hashes that text, which no file holds.
    pub inline: bool,
}

/// A calibration file a camera was read from.
#[derive(Clone, Debug, PartialEq)]
pub struct UsedFile {
    pub camera: usize,
    /// As the config writes it.
    pub given: String,
    pub sha256: String,
}

impl LoadedConfig {
    /// Parses `source`, reading calibration files relative to the working directory.
    pub fn parse(source: &str) -> Result<Self, ConfigError> {
        Self::parse_in(source, Path::new(""))
    }

    /// Parses `source`, reading calibration files relative to `dir`.
    pub fn parse_in(source: &str, dir: &Path) -> Result<Self, ConfigError> {
        let mut cfg = Self::parse_toml(source)?;
        cfg.read_camera_files(dir)?;
        Ok(cfg)
    }

    fn parse_toml(source: &str) -> Result<Self, ConfigError> {
        let config = toml::from_str::<Config>(source).map_err(|e| {
            let at = e.span().map(|s| s.start);
            ConfigError {
                // The deepest key whose value holds the error (`sim.gain`, `camera[0].center`):
                // serde's message alone names neither.
                key: at.and_then(|at| key_at(source, at)).unwrap_or_default(),
                line: at.map(|at| line_of(source, at)),
                message: in_words(e.message().trim_end()),
            }
        })?;
        if let Some((key, line, text)) = non_finite(source) {
            return Err(ConfigError {
                key,
                line: Some(line),
                message: format!(
                    "{text} is not a finite number; every number of a config must be finite"
                ),
            });
        }
        Ok(Self {
            config,
            source: source.to_string(),
            given: source.to_string(),
            edits: Vec::new(),
            camera_files: Vec::new(),
            inline: false,
        })
    }

    /// Each camera's `file` read (relative to `dir`) into the keys its table leaves out.
    fn read_camera_files(&mut self, dir: &Path) -> Result<(), ConfigError> {
        for i in 0..self.config.cameras.len() {
            let scale = self.config.cameras[i].translation_scale;
            let Some(given) = self.config.cameras[i].file.clone() else {
                if scale.is_some() {
                    let key = format!("camera[{i}].translation_scale");
                    return Err(self.error(&key, "scales a calibration file's `T`; give `file`"));
                }
                continue;
            };
            let key = format!("camera[{i}].file");
            let file = camera_file::read(&dir.join(&given), i)
                .map_err(|e| self.error(&key, e.to_string()))?;
            camera_file::fill(&mut self.config.cameras[i], &file).map_err(|message| {
                self.error(&format!("camera[{i}].translation_scale"), message)
            })?;
            self.camera_files.push(UsedFile {
                camera: i,
                given,
                sha256: file.sha256,
            });
        }
        Ok(())
    }

    /// `given` with `edits` made, parsed; an error in an edited key says which edit made it.
    pub fn with_edits(given: &str, edits: &[edit::Edit]) -> Result<Self, ConfigError> {
        Self::with_edits_in(given, edits, Path::new(""))
    }

    /// [`LoadedConfig::with_edits`] reading calibration files relative to `dir`.
    pub fn with_edits_in(
        given: &str,
        edits: &[edit::Edit],
        dir: &Path,
    ) -> Result<Self, ConfigError> {
        let text = edit::apply(given, edits)?;
        let mut cfg = Self::parse_in(&text, dir).map_err(|mut e| {
            let mut by = edits
                .iter()
                .filter(|d| d.key().is_some_and(|k| e.key.starts_with(k)));
            if let Some(d) = by.next_back() {
                e.message = format!("{} (from {d})", e.message);
            }
            e
        })?;
        cfg.given = given.to_string();
        cfg.edits = edits.to_vec();
        Ok(cfg)
    }

    /// Reads and parses the config at `path`; every error names the path.
    pub fn read(path: &Path) -> anyhow::Result<Self> {
        Self::read_with(path, &[])
    }

    /// [`LoadedConfig::read`] with the command line's edits made.
    pub fn read_with(path: &Path, edits: &[edit::Edit]) -> anyhow::Result<Self> {
        let source = read_text(path)?;
        let dir = path.parent().unwrap_or(Path::new(""));
        Self::with_edits_in(&source, edits, dir).map_err(|e| e.in_file(path))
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

/// A config file that cannot be read (missing, a directory, no permission).
#[derive(Debug)]
pub struct Unreadable {
    pub path: std::path::PathBuf,
    pub error: std::io::Error,
}

impl fmt::Display for Unreadable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "cannot read config {}: {}",
            self.path.display(),
            self.error
        )
    }
}

impl std::error::Error for Unreadable {}

/// The text of the config file at `path`; an unreadable or non-UTF-8 file names the path.
fn read_text(path: &Path) -> anyhow::Result<String> {
    let bytes = std::fs::read(path).map_err(|error| Unreadable {
        path: path.to_path_buf(),
        error,
    })?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let bytes = e.as_bytes();
        let line = bytes[..at].iter().filter(|b| **b == b'\n').count() + 1;
        anyhow::anyhow!(
            "{}: line {line}: not UTF-8 text (byte {at} is 0x{:02x}); a config is TOML, which is UTF-8",
            path.display(),
            bytes[at]
        )
    })
}

/// serde's message in a researcher's words: an unknown field gets the nearest accepted one
/// ("did you mean"), and Rust's integer types are said as the numbers they take.
fn in_words(message: &str) -> String {
    let mut out = message.to_string();
    for (ty, words) in [
        ("u8", "a whole number from 0 to 255"),
        ("u32", "a whole number from 0 to 4294967295"),
        ("u64", "a whole number ≥ 0"),
        ("usize", "a whole number ≥ 0"),
        ("i64", "a whole number"),
        ("f64", "a number"),
    ] {
        out = replace_word(
            &out,
            &format!("expected {ty}"),
            &format!("expected {words}"),
        );
    }
    if let Some(rest) = message.strip_prefix("unknown field `")
        && let Some((word, expected)) = rest.split_once('`')
    {
        let accepted = expected.split('`').skip(1).step_by(2);
        if let Some(near) = crate::keys::nearest(word, accepted) {
            out.push_str(&format!("; did you mean `{near}`?"));
        }
    }
    out
}

/// `text` with each `word` that no letter, digit or `_` follows replaced by `by`.
fn replace_word(text: &str, word: &str, by: &str) -> String {
    let mut out = String::new();
    let mut rest = text;
    while let Some(at) = rest.find(word) {
        let after = &rest[at + word.len()..];
        let whole = !after.starts_with(|c: char| c.is_alphanumeric() || c == '_');
        out.push_str(&rest[..at]);
        out.push_str(if whole { by } else { word });
        rest = after;
    }
    out.push_str(rest);
    out
}

/// 1-based line of a byte offset.
fn line_of(source: &str, offset: usize) -> usize {
    source[..offset.min(source.len())].matches('\n').count() + 1
}

/// Every value of a TOML document with its dotted key (`camera[1].center[2]`), depth first, in
/// document order; `visit` returns `Some` to stop.
fn walk<'a, T>(
    table: &'a DeTable<'a>,
    prefix: &str,
    visit: &mut impl FnMut(&str, &'a toml::Spanned<DeValue<'a>>) -> Option<T>,
) -> Option<T> {
    fn value<'a, T>(
        key: &str,
        v: &'a toml::Spanned<DeValue<'a>>,
        visit: &mut impl FnMut(&str, &'a toml::Spanned<DeValue<'a>>) -> Option<T>,
    ) -> Option<T> {
        if let Some(found) = visit(key, v) {
            return Some(found);
        }
        match v.get_ref() {
            DeValue::Table(t) => walk(t, key, visit),
            DeValue::Array(items) => items
                .iter()
                .enumerate()
                .find_map(|(i, item)| value(&format!("{key}[{i}]"), item, visit)),
            _ => None,
        }
    }
    table.iter().find_map(|(k, v)| {
        let key = if prefix.is_empty() {
            k.get_ref().to_string()
        } else {
            format!("{prefix}.{}", k.get_ref())
        };
        value(&key, v, visit)
    })
}

/// Whether `source` gives the dotted `key` itself (not merely a table above it).
pub fn locate_exact(source: &str, key: &str) -> bool {
    let Ok(doc) = DeTable::parse(source) else {
        return false;
    };
    walk(doc.get_ref(), "", &mut |k, _| (k == key).then_some(())).is_some()
}

/// The deepest key whose value's text holds byte `offset`, without the element indices of a
/// number array (`camera[0].center`, not `camera[0].center[2]`).
pub fn key_at(source: &str, offset: usize) -> Option<String> {
    let doc = DeTable::parse(source).ok()?;
    let mut best: Option<String> = None;
    walk::<()>(doc.get_ref(), "", &mut |key, v| {
        let span = v.span();
        // An array of tables spans only its `[[name]]` headers: its items are matched below.
        if span.start <= offset && offset < span.end.max(span.start + 1) {
            let scalar_item =
                key.ends_with(']') && !matches!(v.get_ref(), DeValue::Table(_) | DeValue::Array(_));
            if !scalar_item {
                best = Some(key.to_string());
            }
        }
        None
    });
    best
}

/// The first number of `source` that is infinite or NaN: its key, line and text. An infinite
/// `clamp` bound is allowed (a one-sided clamp); it cannot make a draw non-finite.
fn non_finite(source: &str) -> Option<(String, usize, String)> {
    let doc = DeTable::parse(source).ok()?;
    walk(doc.get_ref(), "", &mut |key, v| {
        let DeValue::Float(f) = v.get_ref() else {
            return None;
        };
        let x: f64 = f.as_str().replace('_', "").parse().ok()?;
        let one_sided_clamp = x.is_infinite() && key.contains(".clamp[");
        (!x.is_finite() && !one_sided_clamp).then(|| {
            (
                key.to_string(),
                line_of(source, v.span().start),
                f.as_str().to_string(),
            )
        })
    })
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

    /// `TEST_RIG` with line `from` replaced by `to`.
    fn rig_with(from: &str, to: &str) -> String {
        assert!(TEST_RIG.contains(from), "{from}");
        TEST_RIG.replacen(from, to, 1)
    }

    #[test]
    fn type_and_shape_errors_name_their_key() {
        let cases = [
            (
                format!("{TEST_RIG}[sim]\ngain = \"ten\"\n"),
                "sim.gain",
                "invalid type",
            ),
            (
                rig_with("center = [-8.0, -5.0, 0.0]", "center = [-8.0, -5.0]"),
                "camera[1].center",
                "invalid length 2",
            ),
            (
                format!("{TEST_RIG}[sensor]\nlatency_frames = -3\n"),
                "sensor.latency_frames",
                "non-negative integer",
            ),
            (
                rig_with(
                    "f = 800.0\nprincipal_point = [320.0, 240.0]\nresolution = [640, 480]\n[task]",
                    "f = 800.0\nprincipal_point = [320.0, \"x\"]\nresolution = [640, 480]\n[task]",
                ),
                "camera[1].principal_point",
                "invalid type",
            ),
        ];
        for (source, key, message) in cases {
            let e = LoadedConfig::parse(&source).unwrap_err();
            assert_eq!(e.key, key, "{e}");
            assert!(e.message.contains(message), "{e}");
            assert_eq!(e.line, locate(&source, key), "{e}");
            assert!(e.to_string().contains(&format!("`{key}`")), "{e}");
        }
    }

    #[test]
    fn non_finite_numbers_are_refused_with_their_key() {
        for (extra, key) in [
            (
                "[perturb]\nfocal_scale = { uniform = [-0.15, inf] }\n",
                "perturb.focal_scale.uniform[1]",
            ),
            ("[sim]\ngain = nan\n", "sim.gain"),
            ("[perturb]\nnormal_deg = -inf\n", "perturb.normal_deg"),
        ] {
            let source = format!("{TEST_RIG}{extra}");
            let e = LoadedConfig::parse(&source).unwrap_err();
            assert_eq!(e.key, key, "{e}");
            assert!(e.message.contains("not a finite number"), "{e}");
        }
        let a = rig_with("distance = 30.0", "distance = inf");
        assert_eq!(LoadedConfig::parse(&a).unwrap_err().key, "surface.distance");
        // A one-sided clamp is allowed: no draw can be infinite.
        let clamp = format!(
            "{TEST_RIG}[perturb]\nfocal_scale = {{ normal = {{ std = 0.1, clamp = [-0.5, inf] }} }}\n"
        );
        assert!(LoadedConfig::parse(&clamp).is_ok());
    }

    #[test]
    fn a_config_that_is_not_utf8_names_its_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.toml");
        let mut bytes = b"controllers = [\"standard\"]\n# caf".to_vec();
        bytes.extend([0xe9, b'\n']);
        std::fs::write(&path, &bytes).unwrap();
        let e = LoadedConfig::read(&path).unwrap_err().to_string();
        assert!(e.contains("bad.toml: line 2: not UTF-8"), "{e}");
    }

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
