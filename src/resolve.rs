//! From a parsed config to a validated [`Scenario`] for each trial: every check that needs no
//! draw made once per campaign ([`Resolver::new`]), the rest per trial, each failing with the
//! key it concerns.

use crate::calibration;
use crate::config::{
    CalibrationScene, CameraConfig, ConfigError, LoadedConfig, PathKind, PlaneBelief,
    StereoCorrection, SurfaceConfig, SurfaceKind, TaskConfig, TaskKind,
};
use crate::cpu::camera::{Camera, CameraError, intrinsics, look_at_rotation};
use crate::cpu::laws::{Estimate, LawCamera};
use crate::cpu::stereo::StereoPair;
use crate::cpu::surface::{Motion, Plane, Shape, Surface, SurfaceError};
use crate::cpu::target::TargetPath;
use crate::keys::Key;
use crate::model::Law;
use crate::param::{Param, unit_interval};
use crate::perturb;
use crate::sampler::{Aux, Beam, Sampler, anchor_key};
use crate::scenario::{
    BeamProblem, MAX_CAMERAS, MAX_LATENCY_FRAMES, MirrorLimits, PathProblem, Rig, Scenario, Sensor,
    Sim,
};
use nalgebra::{Vector2, Vector3};

/// The pivot may not lie within this angle (rad) of the line through the two camera centres.
pub const COLLINEAR_TOLERANCE_RAD: f64 = 1e-3;
/// Draws tried for an admissible start or target on a cone before the trial is declared
/// impossible.
pub const MAX_CONE_ATTEMPTS: u32 = 1000;

type Result<T> = std::result::Result<T, ConfigError>;

/// Whether the controller's estimate is perturbed as `[perturb]` says (campaigns), or exact
/// (`simulate`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Calibration {
    Exact,
    Perturbed,
}

/// The configured controllers: at least one, no repeats, and cameras enough for each.
pub fn controllers(cfg: &LoadedConfig) -> Result<Vec<Law>> {
    let laws = &cfg.config.controllers;
    if laws.is_empty() {
        return Err(cfg.error("controllers", "at least one controller is needed"));
    }
    for (i, law) in laws.iter().enumerate() {
        if laws[..i].contains(law) {
            return Err(cfg.error("controllers", format!("`{law}` is listed twice")));
        }
        let n = cfg.config.cameras.len();
        if law.cameras_used() > n {
            return Err(cfg.error(
                "controllers",
                format!(
                    "`{law}` needs {} cameras but the rig has {n} [[camera]]",
                    law.cameras_used()
                ),
            ));
        }
    }
    Ok(laws.clone())
}

/// The scenario of one trial: fixed values from the config, distributions drawn by `sampler`.
/// (A campaign builds its [`Resolver`] once; this builds one for a single trial.)
pub fn scenario(
    cfg: &LoadedConfig,
    sampler: &mut Sampler,
    calibration: Calibration,
) -> Result<Scenario> {
    Resolver::new(cfg, calibration)?.trial(sampler)
}

/// Trial 0 of `seed` on its own (`simulate`, tests), its draws not kept.
pub fn single(cfg: &LoadedConfig, seed: u64, calibration: Calibration) -> Result<Scenario> {
    let draws = crate::sampler::DrawPlan::new(cfg);
    let mut row = draws.row();
    let noise = crate::cpu::rng::NoiseKey { seed, trial: 0 };
    scenario(cfg, &mut Sampler::new(noise, &draws, &mut row), calibration)
}

/// Why a calibration scene on one plane is refused.
const PLANAR_SCENE: &str = "every calibration spot would lie on one plane, and the \
    correspondences of a plane do not determine F (every [a]x H⁻¹ fits, H the plane's homography)";

/// The config-level checks of calibration by procedure; whether it is on.
fn calibration_checked(cfg: &LoadedConfig) -> Result<bool> {
    let c = &cfg.config;
    let k = &c.calibration;
    if !k.estimates() {
        return Ok(false);
    }
    let given = |key: &str| {
        crate::config::locate_exact(&cfg.source, key) || c.sweeps.iter().any(|s| s.key == key)
    };
    let mut replaced = vec!["perturb.camera_rotation_deg", "perturb.camera_center_mm"];
    if k.plane == PlaneBelief::Fit {
        replaced.extend(["perturb.normal_deg", "perturb.distance_scale"]);
    }
    if let Some(key) = replaced.into_iter().find(|k| given(k)) {
        return Err(cfg.error(
            key,
            "is what `calibration.method = \"estimate\"` estimates: give one or the other",
        ));
    }
    match k.scene {
        CalibrationScene::Planes => {
            let mut depths = k.depths_mm.clone();
            depths.sort_by(f64::total_cmp);
            depths.dedup();
            if depths.len() < 2 {
                return Err(cfg.error(
                    "calibration.depths_mm",
                    format!("{PLANAR_SCENE}: give two or more different depths"),
                ));
            }
        }
        CalibrationScene::Surface => {
            let kinds = c.surface.kind.options();
            if kinds.contains(&SurfaceKind::Plane) {
                return Err(cfg.error(
                    "calibration.scene",
                    format!(
                        "\"surface\" on a planar surface: {PLANAR_SCENE}; use \"planes\" with two or more depths"
                    ),
                ));
            }
            let zero_amplitude = c.surface.amplitude.as_ref().is_some_and(|a| {
                a.support() == (0.0, 0.0)
                    || c.sweeps
                        .iter()
                        .any(|s| s.key == "surface.amplitude" && s.values.contains(&0.0))
            });
            if kinds.contains(&SurfaceKind::Bumps) && zero_amplitude {
                return Err(cfg.error(
                    "surface.amplitude",
                    format!("bumps of amplitude 0 are a plane: {PLANAR_SCENE}"),
                ));
            }
        }
    }
    Ok(true)
}

/// Where a beam comes from: the config, or a cone it is drawn on.
#[derive(Clone, Copy, Debug)]
enum BeamSource {
    Given(Vector3<f64>),
    Cone(f64),
}

/// The task's path before its values are drawn and its anchor is known.
enum PathSpec<'a> {
    Fixed,
    Circle {
        radius: &'a Param,
        speed: &'a Param,
        phase: Option<&'a Param>,
    },
    Line {
        direction: Vector3<f64>,
        speed: &'a Param,
    },
}

/// A config turned into trials: every check that needs no draw is made once, when it is built
/// (controllers, cameras, which keys each surface kind and task take, where the start and
/// target come from); [`Resolver::trial`] then only draws and checks what the draws decide.
pub struct Resolver<'a> {
    cfg: &'a LoadedConfig,
    calibration: Calibration,
    cameras: Rig<Camera>,
    exact: Rig<LawCamera>,
    start: BeamSource,
    path: PathSpec<'a>,
    /// `task.target` or `task.center`.
    anchor_key: &'static str,
    anchor: BeamSource,
    /// Calibration by procedure (`method = "estimate"`), checked once.
    procedure: bool,
}

impl<'a> Resolver<'a> {
    pub fn new(cfg: &'a LoadedConfig, calibration: Calibration) -> Result<Self> {
        let laws = controllers(cfg)?;
        let c = &cfg.config;
        let cameras = cameras(cfg, &laws)?;
        surface_keys_given(cfg, &c.surface)?;
        let start = beam_source(
            cfg,
            "task.start",
            c.task.start,
            "scenario.start_cone_deg",
            c.scenario.start_cone_deg,
            "is required (or draw it with `scenario.start_cone_deg`)".into(),
        )?;
        let (path, anchor_key) = path_spec(cfg, &c.task)?;
        let given = if anchor_key == "task.center" {
            c.task.center
        } else {
            c.task.target
        };
        let anchor = beam_source(
            cfg,
            anchor_key,
            given,
            "scenario.target_cone_deg",
            c.scenario.target_cone_deg,
            format!(
                "is required for {} (or draw it with `scenario.target_cone_deg`)",
                task_name(&c.task)
            ),
        )?;
        let procedure = calibration_checked(cfg)?;
        if c.sensor.stereo_correction == StereoCorrection::Optimal && cameras.len() != 2 {
            return Err(cfg.error(
                "sensor.stereo_correction",
                format!(
                    "\"optimal\" corrects the pair of measured spots of two cameras; this rig has {}",
                    cameras.len()
                ),
            ));
        }
        Ok(Resolver {
            procedure,
            cfg,
            calibration,
            exact: Rig::from_fn(cameras.len(), |i| LawCamera::from_camera(&cameras[i])),
            cameras,
            start,
            path,
            anchor_key,
            anchor,
        })
    }

    /// Whether the beliefs come from calibration by procedure.
    pub fn estimates(&self) -> bool {
        self.procedure && self.calibration == Calibration::Perturbed
    }

    /// The scenario of one trial.
    pub fn trial(&self, sampler: &mut Sampler) -> Result<Scenario> {
        let cfg = self.cfg;
        let c = &cfg.config;
        let sim = Sim {
            dt: drawn(cfg, sampler, Key::SimDt, &c.sim.dt)?,
            steps: sampler.int(Key::SimSteps, &c.sim.steps),
            gain: drawn(cfg, sampler, Key::SimGain, &c.sim.gain)?,
            tolerance_px: drawn(cfg, sampler, Key::SimTolerancePx, &c.sim.tolerance_px)?,
        };
        if sim.steps == 0 {
            return Err(cfg.error("sim.steps", "must be at least 1"));
        }
        let range_deg = drawn(cfg, sampler, Key::MirrorRangeDeg, &c.mirror.range_deg)?;
        let mirror = MirrorLimits::new(
            drawn(cfg, sampler, Key::MirrorMaxRate, &c.mirror.max_rate)?,
            range_deg.to_radians(),
        );
        let sensor = Sensor {
            pixel_noise_px: drawn(
                cfg,
                sampler,
                Key::SensorPixelNoisePx,
                &c.sensor.pixel_noise_px,
            )?,
            latency_frames: sampler.int(Key::SensorLatencyFrames, &c.sensor.latency_frames),
            encoder_noise_rad: drawn(
                cfg,
                sampler,
                Key::SensorEncoderNoiseRad,
                &c.sensor.encoder_noise_rad,
            )?,
        };
        if sensor.latency_frames > MAX_LATENCY_FRAMES {
            return Err(cfg.error(
                "sensor.latency_frames",
                format!(
                    "at most {MAX_LATENCY_FRAMES} frames, got {}",
                    sensor.latency_frames
                ),
            ));
        }
        let surface = surface(cfg, &c.surface, sampler)?;
        let mut sc = Scenario {
            sim,
            mirror,
            sensor,
            surface,
            estimate: Estimate {
                cameras: self.exact,
                // Replaced below, once the target is known.
                plane: Plane {
                    normal: Vector3::z(),
                    distance: 1.0,
                },
            },
            cameras: self.cameras,
            start: Vector3::z(),
            target: TargetPath::Fixed { beam: Vector3::z() },
            target_offset_px: [Vector2::zeros(); MAX_CAMERAS],
            noise: sampler.noise,
            failed: None,
            stereo: None,
            incoherent: c.task.target_noise_px.is_some(),
            fixed_point_px: None,
        };
        sc.start = self.start_beam(&sc, sampler)?;
        // Incoherent targets: drawn before the target, whose admissibility checks the given
        // targets too.
        if let Some(p) = &c.task.target_noise_px {
            for i in 0..sc.cameras.len() {
                let s = sampler.per_camera(Key::TargetNoisePx, i, p);
                let u = perturb::image_direction(sampler.words(Aux::TargetNoiseDirection(i), 0));
                sc.target_offset_px[i] = u * s;
            }
        }
        sc.target = self.target(&sc, sampler)?;
        let true_plane = sc
            .target_tangent_plane()
            .expect("the target was checked to hit the surface");
        sc.estimate.plane = true_plane;
        if self.calibration == Calibration::Perturbed {
            let p = &c.perturb;
            let cameras = Rig::try_from_fn(sc.cameras.len(), |i| {
                perturb::camera(&sc.cameras[i], i, p, sampler)
            })
            .map_err(|key| cfg.error(&key, "makes a focal length non-positive"))?;
            sc.estimate = Estimate {
                cameras,
                plane: perturb::plane(&true_plane, p, sampler),
            };
            if self.procedure {
                let outcome = self.calibrate(&sc, &true_plane, sampler, &mut ())?;
                sampler.record_diagnostics(&outcome.diagnostics, sc.cameras.len());
                match outcome.beliefs {
                    Ok(b) => {
                        sc.estimate.cameras = b.cameras;
                        if let Some(plane) = b.plane {
                            sc.estimate.plane = plane;
                        }
                        // The pair's F̂₀₁ from the same poses' pixels.
                        sc.stereo = b.f01.and_then(StereoPair::of);
                        if self.stereo() && sc.stereo.is_none() {
                            sc.failed = Some(crate::model::Failure::CalibrationFailed);
                        }
                    }
                    Err(_) => sc.failed = Some(crate::model::Failure::CalibrationFailed),
                }
                sc.fixed_point_px = sc.incoherent.then(|| sc.trifocal_fixed_point()).flatten();
                return Ok(sc);
            }
        }
        if self.stereo() {
            let [a, b] = [0, 1].map(|i| sc.estimate.cameras[i]);
            sc.stereo = StereoPair::of_cameras(&a.k, &a.r, &a.c, &b.k, &b.r, &b.c);
            if sc.stereo.is_none() {
                return Err(cfg.error(
                    "sensor.stereo_correction",
                    format!(
                        "the believed cameras share a centre in trial {}: no epipolar geometry between them",
                        sampler.trial
                    ),
                ));
            }
        }
        sc.fixed_point_px = sc.incoherent.then(|| sc.trifocal_fixed_point()).flatten();
        Ok(sc)
    }

    /// Whether measured pairs are corrected (validation guarantees two cameras then).
    fn stereo(&self) -> bool {
        self.cfg.config.sensor.stereo_correction == StereoCorrection::Optimal
    }

    /// The trial's calibration by procedure, from the scenario whose beliefs hold the
    /// intrinsics as `[perturb]` gives them (the rest is replaced). `observer` sees the poses.
    pub fn calibrate(
        &self,
        sc: &Scenario,
        tangent: &Plane,
        sampler: &mut Sampler,
        observer: &mut dyn calibration::Observer,
    ) -> Result<calibration::Outcome> {
        let cfg = self.cfg;
        let k = &cfg.config.calibration;
        let range_deg = sc.mirror.range_rad().to_degrees();
        let cone_deg = match &k.cone_deg {
            Some(p) => drawn(cfg, sampler, Key::CalibrationConeDeg, p)?,
            None => range_deg / 2.0,
        };
        if cone_deg > range_deg {
            return Err(cfg.error(
                "calibration.cone_deg",
                format!(
                    "{cone_deg} deg is beyond the mirror range ({range_deg} deg) in trial {}",
                    sampler.trial
                ),
            ));
        }
        let scene = match k.scene {
            CalibrationScene::Planes => calibration::Scene::Planes {
                base: match sc.surface.shape {
                    Shape::Plane(p) => p,
                    Shape::Bumps { base, .. } => base,
                    // A curved surface: its tangent plane at the target.
                    _ => *tangent,
                },
                depths: &k.depths_mm,
            },
            CalibrationScene::Surface => {
                if let Shape::Bumps { amplitude, .. } = sc.surface.shape
                    && amplitude == 0.0
                {
                    return Err(cfg.error(
                        "surface.amplitude",
                        format!(
                            "is 0 in trial {}: {PLANAR_SCENE} (with `calibration.scene = \"surface\"`)",
                            sampler.trial
                        ),
                    ));
                }
                calibration::Scene::Surface
            }
        };
        let settings = calibration::Settings {
            points: sampler.int(Key::CalibrationPoints, &k.points) as usize,
            cone_deg,
            scene,
            pixel_noise_px: drawn(
                cfg,
                sampler,
                Key::CalibrationPixelNoisePx,
                &k.pixel_noise_px,
            )?,
            encoder_noise_rad: drawn(
                cfg,
                sampler,
                Key::CalibrationEncoderNoiseRad,
                &k.encoder_noise_rad,
            )?,
            baseline_scale: drawn(
                cfg,
                sampler,
                Key::CalibrationBaselineScale,
                &k.baseline_scale,
            )?,
            plane_points: (k.plane == PlaneBelief::Fit)
                .then(|| sampler.int(Key::CalibrationPlanePoints, &k.plane_points) as usize),
            pair: self.stereo(),
        };
        let words = |d, j| sampler.words(Aux::Calibration(d), j);
        Ok(calibration::calibrate(
            &sc.cameras,
            &sc.estimate.cameras,
            &sc.surface,
            &settings,
            &words,
            observer,
        ))
    }

    fn start_beam(&self, sc: &Scenario, sampler: &mut Sampler) -> Result<Vector3<f64>> {
        let cfg = self.cfg;
        match self.start {
            BeamSource::Given(z) => {
                sc.admissible_spot(&z, 0.0)
                    .map_err(|p| cfg.error("task.start", format!("not admissible: {p}")))?;
                Ok(z)
            }
            BeamSource::Cone(deg) => draw_on_cone(
                cfg,
                "scenario.start_cone_deg",
                deg,
                Beam::Start,
                sampler,
                |z| {
                    sc.admissible_spot(z, 0.0)
                        .map(|_| *z)
                        .map_err(Rejection::Beam)
                },
            ),
        }
    }

    fn target(&self, sc: &Scenario, sampler: &mut Sampler) -> Result<TargetPath> {
        let cfg = self.cfg;
        let shape = self.path_shape(sampler)?;
        match self.anchor {
            BeamSource::Given(z) => anchored_path(sc, &shape, &z)
                .map_err(|why| cfg.error(self.anchor_key, why.to_string())),
            BeamSource::Cone(deg) => draw_on_cone(
                cfg,
                "scenario.target_cone_deg",
                deg,
                Beam::Anchor,
                sampler,
                |z| anchored_path(sc, &shape, z),
            ),
        }
    }

    /// The task's path shape with this trial's values.
    fn path_shape(&self, sampler: &mut Sampler) -> Result<PathShape> {
        let cfg = self.cfg;
        let speed = |sampler: &mut Sampler, p| drawn(cfg, sampler, Key::TaskSpeedMmS, p);
        Ok(match self.path {
            PathSpec::Fixed => PathShape::Fixed,
            PathSpec::Circle {
                radius,
                speed: v,
                phase,
            } => {
                let speed = speed(sampler, v)?;
                let radius = drawn(cfg, sampler, Key::TaskRadiusMm, radius)?;
                let phase = phase.map_or(0.0, |p| sampler.value(Key::TaskPhaseDeg, p));
                PathShape::Circle {
                    radius,
                    speed,
                    phase: phase.to_radians(),
                }
            }
            PathSpec::Line {
                direction,
                speed: v,
            } => PathShape::Line {
                direction,
                speed: speed(sampler, v)?,
            },
        })
    }
}

/// The start or the anchor beam: given, or drawn on a cone, not both and not neither.
fn beam_source(
    cfg: &LoadedConfig,
    key: &str,
    given: Option<[f64; 3]>,
    cone_key: &str,
    cone_deg: Option<f64>,
    missing: String,
) -> Result<BeamSource> {
    match (given, cone(cfg, cone_key, cone_deg)?) {
        (Some(_), Some(_)) => {
            Err(cfg.error(key, format!("give `{key}` or `{cone_key}`, not both")))
        }
        (None, None) => Err(cfg.error(key, missing)),
        (Some(v), None) => Ok(BeamSource::Given(beam(cfg, key, v)?)),
        (None, Some(deg)) => Ok(BeamSource::Cone(deg)),
    }
}

/// `key`'s value for this trial if it lies in the key's domain (the registry's), else an
/// error naming the key.
fn drawn(cfg: &LoadedConfig, sampler: &mut Sampler, key: Key, p: &Param) -> Result<f64> {
    let v = sampler.value(key, p);
    match key.domain().problem(v) {
        None => Ok(v),
        Some(why) => Err(cfg.error(key.name(), why)),
    }
}

fn beam(cfg: &LoadedConfig, key: &str, v: [f64; 3]) -> Result<Vector3<f64>> {
    let v = Vector3::from(v);
    let n = v.norm();
    if n > 1e-12 && n.is_finite() {
        Ok(v / n)
    } else {
        Err(cfg.error(key, "must be a non-zero direction"))
    }
}

fn cameras(cfg: &LoadedConfig, laws: &[Law]) -> Result<Rig<Camera>> {
    let list = &cfg.config.cameras;
    if list.is_empty() || list.len() > MAX_CAMERAS {
        return Err(cfg.error(
            "camera",
            format!(
                "the rig needs 1 or {MAX_CAMERAS} [[camera]] tables, got {}",
                list.len()
            ),
        ));
    }
    let cams = Rig::try_from_fn(list.len(), |i| camera(cfg, i, &list[i]))?;
    if laws.iter().any(|l| l.uses_epipolar_geometry())
        && let Some(i) = cams.iter().position(|c| c.c.norm() < 1e-9)
    {
        return Err(cfg.error(
            &format!("camera[{i}].center"),
            "a camera at the mirror pivot has no epipolar geometry with the laser",
        ));
    }
    if cams.len() == 2 && laws.iter().any(|l| l.cameras_used() == 2) {
        let (a, b) = (&cams[0].c, &cams[1].c);
        if (a - b).norm() < 1e-9 {
            return Err(cfg.error("camera[1].center", "both cameras have the same centre"));
        }
        let sin = a.normalize().cross(&b.normalize()).norm();
        if sin < COLLINEAR_TOLERANCE_RAD.sin() {
            return Err(cfg.error(
                "camera[1].center",
                format!(
                    "the mirror pivot lies within {:.1e} rad of the line through the camera \
                     centres: the trifocal law's epipolar planes coincide",
                    sin.asin()
                ),
            ));
        }
    }
    Ok(cams)
}

fn camera(cfg: &LoadedConfig, i: usize, cc: &CameraConfig) -> Result<Camera> {
    let key = |k: &str| format!("camera[{i}].{k}");
    let (fx, fy) = match (cc.f, cc.fx, cc.fy) {
        (Some(f), None, None) => (f, f),
        (None, Some(fx), Some(fy)) => (fx, fy),
        (Some(_), _, _) => {
            return Err(cfg.error(&key("f"), "give either `f` or `fx` and `fy`, not both"));
        }
        _ => {
            return Err(cfg.error(
                &key("fx"),
                "give the focal length as `f` or as `fx` and `fy`",
            ));
        }
    };
    let center = Vector3::from(cc.center);
    let down = Vector3::from(cc.down.unwrap_or([0.0, 1.0, 0.0]));
    let r = look_at_rotation(center, Vector3::from(cc.look_at), down).map_err(|e| match e {
        CameraError::LookAtIsCenter => cfg.error(&key("look_at"), "equals the camera centre"),
        _ => cfg.error(
            &key("down"),
            "is parallel to the viewing direction (or zero)",
        ),
    })?;
    let [cx, cy] = cc.principal_point;
    let [w, h] = cc.resolution;
    Camera::new(
        intrinsics(fx, fy, cx, cy),
        r,
        center,
        f64::from(w),
        f64::from(h),
    )
    .map_err(|e| match e {
        CameraError::NonPositiveFocal => {
            let k = if cc.f.is_some() { "f" } else { "fx" };
            cfg.error(
                &key(k),
                format!("focal lengths must be positive, got ({fx}, {fy})"),
            )
        }
        _ => cfg.error(
            &key("resolution"),
            format!("must be at least 1 x 1, got {w} x {h}"),
        ),
    })
}

/// The keys each surface kind takes.
fn surface_keys(kind: SurfaceKind) -> &'static [&'static str] {
    match kind {
        SurfaceKind::Plane => &["normal", "distance"],
        SurfaceKind::Sphere => &["center", "radius"],
        SurfaceKind::Cylinder => &["point", "axis", "radius"],
        SurfaceKind::Bumps => &["normal", "distance", "amplitude", "wavelength"],
    }
}

/// Every key the surface kinds of the config need is given, and no other.
fn surface_keys_given(cfg: &LoadedConfig, sc: &SurfaceConfig) -> Result<()> {
    let kinds = sc.kind.options();
    let what = || {
        let names: Vec<&str> = kinds.iter().map(|k| k.name()).collect();
        if kinds.len() == 1 {
            format!("kind = \"{}\"", names[0])
        } else {
            format!("kinds {}", names.join(", "))
        }
    };
    let given: [(&str, bool); 8] = [
        ("normal", sc.normal.is_some()),
        ("distance", sc.distance.is_some()),
        ("center", sc.center.is_some()),
        ("radius", sc.radius.is_some()),
        ("point", sc.point.is_some()),
        ("axis", sc.axis.is_some()),
        ("amplitude", sc.amplitude.is_some()),
        ("wavelength", sc.wavelength.is_some()),
    ];
    for (name, present) in given {
        let key = || format!("surface.{name}");
        let mut users = kinds
            .iter()
            .filter(|k| surface_keys(**k).contains(&name))
            .map(|k| k.name());
        let first_user = users.next();
        if present && first_user.is_none() {
            let takes: Vec<&str> = kinds
                .iter()
                .flat_map(|k| surface_keys(*k).iter().copied())
                .collect();
            return Err(cfg.error(
                &key(),
                format!("is not a key of {} (it takes {})", what(), takes.join(", ")),
            ));
        }
        if let (false, Some(user)) = (present, first_user) {
            return Err(cfg.error(&key(), format!("is required for kind = \"{user}\"")));
        }
    }
    Ok(())
}

fn surface(cfg: &LoadedConfig, sc: &SurfaceConfig, sampler: &mut Sampler) -> Result<Surface> {
    let kind = sampler.surface_kind(&sc.kind);
    let v = |a: Option<[f64; 3]>| Vector3::from(a.unwrap_or_default());
    let mut f = |key: Key, p: &Option<Param>| p.as_ref().map_or(0.0, |p| sampler.value(key, p));
    let shape = match kind {
        SurfaceKind::Plane => Shape::plane(v(sc.normal), f(Key::SurfaceDistance, &sc.distance)),
        SurfaceKind::Sphere => Shape::sphere(v(sc.center), f(Key::SurfaceRadius, &sc.radius)),
        SurfaceKind::Cylinder => {
            Shape::cylinder(v(sc.point), v(sc.axis), f(Key::SurfaceRadius, &sc.radius))
        }
        SurfaceKind::Bumps => {
            let distance = f(Key::SurfaceDistance, &sc.distance);
            let amplitude = f(Key::SurfaceAmplitude, &sc.amplitude);
            Shape::bumps(
                v(sc.normal),
                distance,
                amplitude,
                f(Key::SurfaceWavelength, &sc.wavelength),
            )
        }
    };
    let shape = shape.map_err(|e| surface_error(cfg, kind, e))?;
    let motion = match &sc.motion {
        None => Motion::default(),
        Some(m) => Motion {
            amplitude: sampler.value(Key::MotionAmplitude, &m.amplitude),
            frequency: sampler.value(Key::MotionFrequency, &m.frequency),
            phase: sampler.value(Key::MotionPhase, &m.phase),
        },
    };
    if !(motion.amplitude.is_finite() && motion.frequency.is_finite() && motion.phase.is_finite()) {
        return Err(cfg.error(
            "surface.motion",
            "amplitude, frequency and phase must be finite",
        ));
    }
    Surface::new(shape, motion).map_err(|e| surface_error(cfg, kind, e))
}

fn surface_error(cfg: &LoadedConfig, kind: SurfaceKind, e: SurfaceError) -> ConfigError {
    match e {
        SurfaceError::ZeroVector => {
            let key = if kind == SurfaceKind::Cylinder { "surface.axis" } else { "surface.normal" };
            cfg.error(key, "must be a non-zero vector")
        }
        SurfaceError::NonPositiveRadius => cfg.error("surface.radius", "must be positive"),
        SurfaceError::NonPositiveWavelength => cfg.error("surface.wavelength", "must be positive"),
        SurfaceError::NormalAlongX => cfg.error(
            "surface.normal",
            "bumps need a normal that is not along the R0 x axis (their pattern axes start from x)",
        ),
        SurfaceError::NoMotionDirection => cfg.error(
            "surface.motion",
            "this surface has no reference direction for motion (its centre or axis passes through the pivot)",
        ),
    }
}

/// A unit direction uniform on the spherical cap of half-angle `cone_deg` around z_nom.
pub fn cap_direction(w: [u32; 4], cone_deg: f64) -> Vector3<f64> {
    let cos_max = cone_deg.to_radians().cos();
    let cos_t = 1.0 - unit_interval(w[0], w[1]) * (1.0 - cos_max);
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    let phi = std::f64::consts::TAU * unit_interval(w[2], w[3]);
    Vector3::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t)
}

fn cone(cfg: &LoadedConfig, key: &str, v: Option<f64>) -> Result<Option<f64>> {
    match v {
        Some(deg) if !(deg > 0.0 && deg < 90.0) => {
            Err(cfg.error(key, format!("must be in (0, 90), got {deg}")))
        }
        v => Ok(v),
    }
}

/// Why a beam drawn on a cone was not taken.
#[derive(Clone, Copy, Debug)]
enum Rejection {
    Beam(BeamProblem),
    Path(PathProblem),
    LineAlongNormal,
}

impl std::fmt::Display for Rejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Rejection::Beam(p) => write!(f, "not admissible: {p}"),
            Rejection::Path(p) => write!(f, "{p}"),
            Rejection::LineAlongNormal => {
                write!(f, "the line direction is along the surface normal")
            }
        }
    }
}

/// Draws directions on a cap until `accept` takes one, and records the one taken. Rejections
/// are kept as values; only the last is written out, in the error when none is taken.
fn draw_on_cone<T>(
    cfg: &LoadedConfig,
    cone_key: &str,
    cone_deg: f64,
    which: Beam,
    sampler: &mut Sampler,
    mut accept: impl FnMut(&Vector3<f64>) -> std::result::Result<T, Rejection>,
) -> Result<T> {
    let aux = match which {
        Beam::Start => Aux::Start,
        Beam::Anchor => Aux::Anchor,
    };
    let mut last = None;
    for j in 0..MAX_CONE_ATTEMPTS {
        let z = cap_direction(sampler.words(aux, j), cone_deg);
        match accept(&z) {
            Ok(t) => {
                sampler.record_beam(which, &z);
                return Ok(t);
            }
            Err(why) => last = Some(why),
        }
    }
    let name = match which {
        Beam::Start => "task.start",
        Beam::Anchor => anchor_key(&cfg.config),
    };
    // The start's rejections were written without the "not admissible: " prefix.
    let last = match (which, last) {
        (Beam::Start, Some(Rejection::Beam(p))) => p.to_string(),
        (_, Some(w)) => w.to_string(),
        (_, None) => String::new(),
    };
    Err(cfg.error(
        cone_key,
        format!(
            "no admissible {name} in {MAX_CONE_ATTEMPTS} draws on a {cone_deg}° cone (trial {}; the last: {last})",
            sampler.trial
        ),
    ))
}

fn required<T: Copy>(cfg: &LoadedConfig, key: &str, v: Option<T>, why: &str) -> Result<T> {
    v.ok_or_else(|| cfg.error(key, format!("is required {why}")))
}

/// The shape of the target path before its anchor point is known.
enum PathShape {
    Fixed,
    Circle { radius: f64, speed: f64, phase: f64 },
    Line { direction: Vector3<f64>, speed: f64 },
}

/// The task's keys for its kind (each key its kind needs given, no other), and the key of the
/// anchor beam (`task.target` or `task.center`). The values are drawn per trial.
fn path_spec<'a>(cfg: &LoadedConfig, t: &'a TaskConfig) -> Result<(PathSpec<'a>, &'static str)> {
    let forbid = |key: &str, present: bool, why: &str| -> Result<()> {
        if present {
            Err(cfg.error(key, format!("is not used {why}")))
        } else {
            Ok(())
        }
    };
    match t.kind {
        TaskKind::Regulation => {
            let why = "by kind = \"regulation\"";
            forbid("task.path", t.path.is_some(), why)?;
            forbid("task.center", t.center.is_some(), why)?;
            forbid("task.radius_mm", t.radius_mm.is_some(), why)?;
            forbid("task.speed_mm_s", t.speed_mm_s.is_some(), why)?;
            forbid("task.phase_deg", t.phase_deg.is_some(), why)?;
            forbid("task.direction", t.direction.is_some(), why)?;
            Ok((PathSpec::Fixed, "task.target"))
        }
        TaskKind::Tracking => {
            let path = required(
                cfg,
                "task.path",
                t.path,
                "for tracking (\"circle\" or \"line\")",
            )?;
            let speed = required(
                cfg,
                "task.speed_mm_s",
                t.speed_mm_s.as_ref(),
                "for tracking",
            )?;
            match path {
                PathKind::Circle => {
                    let why = "by path = \"circle\"";
                    forbid("task.target", t.target.is_some(), why)?;
                    forbid("task.direction", t.direction.is_some(), why)?;
                    let radius = required(
                        cfg,
                        "task.radius_mm",
                        t.radius_mm.as_ref(),
                        "for path = \"circle\"",
                    )?;
                    Ok((
                        PathSpec::Circle {
                            radius,
                            speed,
                            phase: t.phase_deg.as_ref(),
                        },
                        "task.center",
                    ))
                }
                PathKind::Line => {
                    let why = "by path = \"line\"";
                    forbid("task.center", t.center.is_some(), why)?;
                    forbid("task.radius_mm", t.radius_mm.is_some(), why)?;
                    forbid("task.phase_deg", t.phase_deg.is_some(), why)?;
                    let dir = required(cfg, "task.direction", t.direction, "for path = \"line\"")?;
                    let d = Vector3::from(dir);
                    if !(d.norm() > 1e-12) {
                        return Err(cfg.error("task.direction", "must not be zero"));
                    }
                    Ok((
                        PathSpec::Line {
                            direction: d,
                            speed,
                        },
                        "task.target",
                    ))
                }
            }
        }
    }
}

/// The path anchored at the surface point of beam `z`, if the whole path is admissible.
fn anchored_path(
    sc: &Scenario,
    shape: &PathShape,
    z: &Vector3<f64>,
) -> std::result::Result<TargetPath, Rejection> {
    let p = sc.admissible_spot(z, 0.0).map_err(Rejection::Beam)?;
    let n = sc.surface.normal(&p, 0.0);
    let path = match *shape {
        PathShape::Fixed => TargetPath::Fixed { beam: *z },
        PathShape::Circle {
            radius,
            speed,
            phase,
        } => {
            // In-plane axes as for the bumps: e1 from R0's x axis, unless the normal is along it.
            let seed = if n.x.abs() < 0.9 {
                Vector3::x()
            } else {
                Vector3::y()
            };
            let e1 = (seed - n * n.dot(&seed)).normalize();
            TargetPath::Circle {
                center: p,
                e1,
                e2: n.cross(&e1),
                radius,
                speed,
                phase,
            }
        }
        PathShape::Line { direction, speed } => {
            let along = direction - n * n.dot(&direction);
            if !(along.norm() > 1e-9 * direction.norm()) {
                return Err(Rejection::LineAlongNormal);
            }
            TargetPath::Line {
                origin: p,
                direction: along.normalize(),
                speed,
            }
        }
    };
    match sc.path_problem(&path) {
        None => Ok(path),
        Some(why) => Err(Rejection::Path(why)),
    }
}

fn task_name(t: &TaskConfig) -> &'static str {
    match (t.kind, t.path) {
        (TaskKind::Regulation, _) => "regulation",
        (TaskKind::Tracking, Some(PathKind::Circle)) => "path = \"circle\"",
        (TaskKind::Tracking, _) => "path = \"line\"",
    }
}
