//! From a parsed config to a validated [`Scenario`] for one trial: every check that can be made
//! before any trial runs, each failing with the key it concerns.

use crate::config::{
    CameraConfig, ConfigError, LoadedConfig, PathKind, SurfaceConfig, SurfaceKind, TaskConfig,
    TaskKind,
};
use crate::cpu::camera::{Camera, CameraError, intrinsics, look_at_rotation};
use crate::cpu::laws::{Estimate, LawCamera};
use crate::cpu::surface::{Motion, Plane, Shape, Surface, SurfaceError};
use crate::cpu::target::TargetPath;
use crate::model::Law;
use crate::param::unit_interval;
use crate::perturb;
use crate::sampler::Sampler;
use crate::scenario::{MAX_CAMERAS, MAX_LATENCY_FRAMES, MirrorLimits, Scenario, Sensor, Sim};
use nalgebra::Vector3;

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
pub fn scenario(
    cfg: &LoadedConfig,
    sampler: &mut Sampler,
    calibration: Calibration,
) -> Result<Scenario> {
    let laws = controllers(cfg)?;
    let c = &cfg.config;
    let sim = Sim {
        dt: positive(cfg, "sim.dt", sampler.value("sim.dt", &c.sim.dt))?,
        steps: sampler.int("sim.steps", &c.sim.steps),
        gain: positive(cfg, "sim.gain", sampler.value("sim.gain", &c.sim.gain))?,
        tolerance_px: positive(
            cfg,
            "sim.tolerance_px",
            sampler.value("sim.tolerance_px", &c.sim.tolerance_px),
        )?,
    };
    if sim.steps == 0 {
        return Err(cfg.error("sim.steps", "must be at least 1"));
    }
    let range_deg = sampler.value("mirror.range_deg", &c.mirror.range_deg);
    if !(range_deg > 0.0 && range_deg < 90.0) {
        return Err(cfg.error(
            "mirror.range_deg",
            format!("must be in (0, 90), got {range_deg}"),
        ));
    }
    let mirror = MirrorLimits {
        max_rate: positive(
            cfg,
            "mirror.max_rate",
            sampler.value("mirror.max_rate", &c.mirror.max_rate),
        )?,
        range_rad: range_deg.to_radians(),
    };
    let sensor = Sensor {
        pixel_noise_px: non_negative(
            cfg,
            "sensor.pixel_noise_px",
            sampler.value("sensor.pixel_noise_px", &c.sensor.pixel_noise_px),
        )?,
        latency_frames: sampler.int("sensor.latency_frames", &c.sensor.latency_frames),
        encoder_noise_rad: non_negative(
            cfg,
            "sensor.encoder_noise_rad",
            sampler.value("sensor.encoder_noise_rad", &c.sensor.encoder_noise_rad),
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
    let cameras = cameras(cfg, &laws)?;
    let surface = surface(cfg, &c.surface, sampler)?;
    let mut sc = Scenario {
        sim,
        mirror,
        sensor,
        surface,
        estimate: Estimate {
            cameras: cameras.iter().map(LawCamera::from_camera).collect(),
            // Replaced below, once the target is known.
            plane: Plane {
                normal: Vector3::z(),
                distance: 1.0,
            },
        },
        cameras,
        start: Vector3::z(),
        target: TargetPath::Fixed { beam: Vector3::z() },
        noise: sampler.noise,
    };
    sc.start = start_beam(cfg, &sc, sampler)?;
    sc.target = target(cfg, &sc, sampler)?;
    let true_plane = sc
        .target_tangent_plane()
        .expect("the target was checked to hit the surface");
    sc.estimate.plane = true_plane;
    if calibration == Calibration::Perturbed {
        let p = &c.perturb;
        sc.estimate = Estimate {
            cameras: sc
                .cameras
                .iter()
                .enumerate()
                .map(|(i, cam)| perturb::camera(cam, i, p, sampler))
                .collect::<std::result::Result<_, _>>()
                .map_err(|key| cfg.error(&key, "makes a focal length non-positive"))?,
            plane: perturb::plane(&true_plane, p, sampler),
        };
    }
    Ok(sc)
}

fn positive(cfg: &LoadedConfig, key: &str, v: f64) -> Result<f64> {
    if v > 0.0 && v.is_finite() {
        Ok(v)
    } else {
        Err(cfg.error(key, format!("must be positive, got {v}")))
    }
}

fn non_negative(cfg: &LoadedConfig, key: &str, v: f64) -> Result<f64> {
    if v >= 0.0 && v.is_finite() {
        Ok(v)
    } else {
        Err(cfg.error(key, format!("must be zero or positive, got {v}")))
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

fn cameras(cfg: &LoadedConfig, laws: &[Law]) -> Result<Vec<Camera>> {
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
    let cams = list
        .iter()
        .enumerate()
        .map(|(i, cc)| camera(cfg, i, cc))
        .collect::<Result<Vec<_>>>()?;
    if laws.iter().any(|l| l.uses_epipolar_geometry()) {
        if let Some(i) = cams.iter().position(|c| c.c.norm() < 1e-9) {
            return Err(cfg.error(
                &format!("camera[{i}].center"),
                "a camera at the mirror pivot has no epipolar geometry with the laser",
            ));
        }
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

fn surface(cfg: &LoadedConfig, sc: &SurfaceConfig, sampler: &mut Sampler) -> Result<Surface> {
    let kinds = sc.kind.options();
    // Checked for every trial (a `choice` of kinds draws one per trial), so nothing is
    // allocated unless there is an error to report.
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
    let kind = sampler.choice("surface.kind", &sc.kind, SurfaceKind::name);
    let v = |a: Option<[f64; 3]>| Vector3::from(a.unwrap_or_default());
    let mut f = |key: &str, p: &Option<crate::param::Param>| {
        p.as_ref().map_or(0.0, |p| sampler.value(key, p))
    };
    let shape = match kind {
        SurfaceKind::Plane => Shape::plane(v(sc.normal), f("surface.distance", &sc.distance)),
        SurfaceKind::Sphere => Shape::sphere(v(sc.center), f("surface.radius", &sc.radius)),
        SurfaceKind::Cylinder => {
            Shape::cylinder(v(sc.point), v(sc.axis), f("surface.radius", &sc.radius))
        }
        SurfaceKind::Bumps => {
            let distance = f("surface.distance", &sc.distance);
            let amplitude = f("surface.amplitude", &sc.amplitude);
            Shape::bumps(
                v(sc.normal),
                distance,
                amplitude,
                f("surface.wavelength", &sc.wavelength),
            )
        }
    };
    let shape = shape.map_err(|e| surface_error(cfg, kind, e))?;
    let motion = match &sc.motion {
        None => Motion::default(),
        Some(m) => Motion {
            amplitude: sampler.value("surface.motion.amplitude", &m.amplitude),
            frequency: sampler.value("surface.motion.frequency", &m.frequency),
            phase: sampler.value("surface.motion.phase", &m.phase),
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

/// Draws directions on a cap until `accept` takes one; `name` is the draw's stream and the
/// prefix of its recorded components.
fn draw_on_cone<T>(
    cfg: &LoadedConfig,
    cone_key: &str,
    cone_deg: f64,
    name: &str,
    sampler: &mut Sampler,
    mut accept: impl FnMut(&Vector3<f64>) -> std::result::Result<T, String>,
) -> Result<T> {
    let mut last = String::new();
    for j in 0..MAX_CONE_ATTEMPTS {
        let z = cap_direction(sampler.words(name, j), cone_deg);
        match accept(&z) {
            Ok(t) => {
                for (axis, v) in ["x", "y", "z"].iter().zip(z.iter()) {
                    sampler.record(format!("{name}.{axis}"), *v);
                }
                return Ok(t);
            }
            Err(why) => last = why,
        }
    }
    Err(cfg.error(
        cone_key,
        format!(
            "no admissible {name} in {MAX_CONE_ATTEMPTS} draws on a {cone_deg}° cone (trial {}; the last: {last})",
            sampler.noise.trial
        ),
    ))
}

fn start_beam(cfg: &LoadedConfig, sc: &Scenario, sampler: &mut Sampler) -> Result<Vector3<f64>> {
    let t = &cfg.config.task;
    let cone_deg = cone(
        cfg,
        "scenario.start_cone_deg",
        cfg.config.scenario.start_cone_deg,
    )?;
    match (t.start, cone_deg) {
        (Some(_), Some(_)) => Err(cfg.error(
            "task.start",
            "give `task.start` or `scenario.start_cone_deg`, not both",
        )),
        (None, None) => Err(cfg.error(
            "task.start",
            "is required (or draw it with `scenario.start_cone_deg`)",
        )),
        (Some(v), None) => {
            let z = beam(cfg, "task.start", v)?;
            sc.admissible_spot(&z, 0.0)
                .map_err(|p| cfg.error("task.start", format!("not admissible: {p}")))?;
            Ok(z)
        }
        (None, Some(deg)) => draw_on_cone(
            cfg,
            "scenario.start_cone_deg",
            deg,
            "task.start",
            sampler,
            |z| {
                sc.admissible_spot(z, 0.0)
                    .map(|_| *z)
                    .map_err(|p| p.to_string())
            },
        ),
    }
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

/// The task's keys for its kind, with the values this trial uses; and the key of the anchor
/// beam (`task.target` or `task.center`).
fn path_shape(
    cfg: &LoadedConfig,
    t: &TaskConfig,
    sampler: &mut Sampler,
) -> Result<(PathShape, &'static str)> {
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
            Ok((PathShape::Fixed, "task.target"))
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
            let speed = non_negative(
                cfg,
                "task.speed_mm_s",
                sampler.value("task.speed_mm_s", speed),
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
                    let radius = positive(
                        cfg,
                        "task.radius_mm",
                        sampler.value("task.radius_mm", radius),
                    )?;
                    let phase = t
                        .phase_deg
                        .as_ref()
                        .map_or(0.0, |p| sampler.value("task.phase_deg", p));
                    Ok((
                        PathShape::Circle {
                            radius,
                            speed,
                            phase: phase.to_radians(),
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
                        PathShape::Line {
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
) -> std::result::Result<TargetPath, String> {
    let p = sc
        .admissible_spot(z, 0.0)
        .map_err(|p| format!("not admissible: {p}"))?;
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
                return Err("the line direction is along the surface normal".into());
            }
            TargetPath::Line {
                origin: p,
                direction: along.normalize(),
                speed,
            }
        }
    };
    let mut candidate = sc.clone();
    candidate.target = path;
    match candidate.target_path_problem() {
        None => Ok(path),
        Some(why) => Err(why),
    }
}

fn target(cfg: &LoadedConfig, sc: &Scenario, sampler: &mut Sampler) -> Result<TargetPath> {
    let t = &cfg.config.task;
    let (shape, anchor_key) = path_shape(cfg, t, sampler)?;
    let given = if anchor_key == "task.center" {
        t.center
    } else {
        t.target
    };
    let cone_deg = cone(
        cfg,
        "scenario.target_cone_deg",
        cfg.config.scenario.target_cone_deg,
    )?;
    match (given, cone_deg) {
        (Some(_), Some(_)) => Err(cfg.error(
            anchor_key,
            format!("give `{anchor_key}` or `scenario.target_cone_deg`, not both"),
        )),
        (None, None) => Err(cfg.error(
            anchor_key,
            format!(
                "is required for {} (or draw it with `scenario.target_cone_deg`)",
                task_name(t)
            ),
        )),
        (Some(v), None) => {
            let z = beam(cfg, anchor_key, v)?;
            anchored_path(sc, &shape, &z).map_err(|why| cfg.error(anchor_key, why))
        }
        (None, Some(deg)) => draw_on_cone(
            cfg,
            "scenario.target_cone_deg",
            deg,
            anchor_key,
            sampler,
            |z| anchored_path(sc, &shape, z),
        ),
    }
}

fn task_name(t: &TaskConfig) -> &'static str {
    match (t.kind, t.path) {
        (TaskKind::Regulation, _) => "regulation",
        (TaskKind::Tracking, Some(PathKind::Circle)) => "path = \"circle\"",
        (TaskKind::Tracking, _) => "path = \"line\"",
    }
}
