//! `laservs replay`: one trial of a campaign re-run alone, with its draws, its metrics (equal
//! to its row of `trials.csv`), its trajectory and the fully resolved scenario, so that anyone
//! can re-simulate it independently.

use super::plan::Plan;
use crate::config::{ConfigError, LoadedConfig};
use crate::cpu::camera::Camera;
use crate::cpu::laws::LawCamera;
use crate::cpu::metrics::Metrics;
use crate::cpu::surface::Shape;
use crate::cpu::target::TargetPath;
use crate::cpu::trial::StepRecord;
use crate::engine::Engine;
use crate::model::Law;
use crate::report::step::trajectory_json;
use crate::sampler::Drawn;
use crate::scenario::Scenario;
use nalgebra::{Matrix3, Vector3};
use serde_json::{Map, Value, json};

pub struct Replay {
    /// The trial's index in the table (a Saltelli run's; its noise key may be another).
    pub trial: u32,
    /// What the run is in a Saltelli design (`A of base sample 3`, …).
    pub design_run: Option<String>,
    pub scenario: Scenario,
    pub draws: Vec<(String, Drawn)>,
    /// From the engine the campaign runs on, so that they equal the trial's row.
    pub metrics: Metrics,
    pub backend: &'static str,
    /// Recorded on the same engine.
    pub trajectory: Vec<StepRecord>,
    /// Calibration by procedure: what the lab measured and what it estimated.
    pub calibration: Option<CalibrationJson>,
}

/// `scenario.calibration` of `replay --json`: every pose with its true and measured beam and
/// each camera's detected pixel, so that anyone can re-estimate F from the same
/// correspondences; the estimates; the fitted plane; the diagnostics.
#[derive(Clone, Debug, serde::Serialize)]
pub struct CalibrationJson {
    pub poses: Vec<crate::calibration::Pose>,
    pub poses_used: u32,
    /// Per camera of the rig; `null` where its F̂ was not estimated.
    pub cameras: Vec<Option<CalibratedCamera>>,
    pub plane_spots: Vec<crate::calibration::Pose>,
    /// The fitted plane (`plane = "fit"`), if the fit succeeded.
    pub plane: Option<PlaneJson>,
    /// Why the calibration failed (the trial then fails as `calibration_failed`).
    pub failure: Option<String>,
}

#[derive(Clone, Debug, serde::Serialize)]
#[allow(non_snake_case)]
pub struct CalibratedCamera {
    /// `F̂`, rows; `x̃ᵀ F̂ m̃ = 0` with `x̃ = ẑ / ẑ_z`; unit Frobenius norm.
    pub F: [[f64; 3]; 3],
    pub E: [[f64; 3]; 3],
    pub R: [[f64; 3]; 3],
    pub C: [f64; 3],
    #[serde(flatten)]
    pub diagnostics: crate::calibration::CameraDiagnostics,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct PlaneJson {
    pub normal: [f64; 3],
    pub distance: f64,
}

fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    std::array::from_fn(|r| [m[(r, 0)], m[(r, 1)], m[(r, 2)]])
}

impl CalibrationJson {
    fn of(
        outcome: &crate::calibration::Outcome,
        record: crate::calibration::Record,
        cameras: usize,
    ) -> Self {
        let beliefs = outcome.beliefs.as_ref().ok();
        let cameras = (0..cameras)
            .map(|i| {
                let d = outcome.diagnostics.cameras[i]?;
                let b = beliefs?;
                let cam = &b.cameras[i];
                Some(CalibratedCamera {
                    F: rows(&cam.f),
                    E: rows(&cam.e),
                    R: rows(&cam.r),
                    C: cam.c.into(),
                    diagnostics: d,
                })
            })
            .collect();
        CalibrationJson {
            poses: record.poses,
            poses_used: outcome.diagnostics.poses_used,
            cameras,
            plane_spots: record.plane_spots,
            plane: beliefs.and_then(|b| b.plane).map(|p| PlaneJson {
                normal: p.normal.into(),
                distance: p.distance,
            }),
            failure: outcome.beliefs.as_ref().err().map(|f| f.to_string()),
        }
    }
}

/// Trial `trial` of sweep point `point` with `law`: metrics and trajectory from `engine` (the
/// CPU reference when `None`).
pub fn replay(
    cfg: &LoadedConfig,
    plan: &Plan,
    point: usize,
    trial: u32,
    law: Law,
    engine: Option<&Engine>,
) -> Result<Replay, ConfigError> {
    plan.points.get(point).ok_or_else(|| ConfigError {
        key: "sweep".into(),
        line: None,
        message: format!(
            "point {point} does not exist: the sweep has {} points",
            plan.points.len()
        ),
    })?;
    if !plan.controllers.contains(&law) {
        return Err(cfg.error(
            "controllers",
            format!("`{law}` is not one of the configured controllers"),
        ));
    }
    let preparer = super::run::Preparer::new(cfg, plan)?;
    let (scenario, draws) = preparer.named_trial(point, trial)?;
    let calibration = preparer
        .calibration(point, trial, &scenario)?
        .map(|(outcome, record)| CalibrationJson::of(&outcome, record, scenario.cameras.len()));
    let engine = engine.unwrap_or(&Engine::Cpu);
    let engine_error = |message| ConfigError {
        key: String::new(),
        line: None,
        message,
    };
    let (metrics, trajectory) = engine
        .record(std::slice::from_ref(&scenario), law)
        .map_err(|e| engine_error(e.to_string()))?
        .pop()
        .ok_or_else(|| engine_error("the engine recorded nothing".into()))?;
    let backend = engine.name();
    Ok(Replay {
        trial,
        design_run: plan.design.as_ref().map(|d| d.describe(trial)),
        scenario,
        draws,
        metrics,
        backend,
        trajectory,
        calibration,
    })
}

/// A trial replayed by [`replay_named`], with the engine that ran it.
pub struct Replayed {
    pub replay: Replay,
    pub law: Law,
    /// The engine in words, with the rule where `auto` chose it.
    pub backend: String,
    /// The campaign's trials where the trial replayed is past them (it is then the trial a
    /// longer campaign would run).
    pub past_end: Option<u32>,
}

/// Trial `trial` of point `point` of the campaign `cfg` (read from `config_path`) with the law
/// named `controller`, on the backend and seed of `over`: `laservs replay`.
pub fn replay_named(
    cfg: &LoadedConfig,
    config_path: &std::path::Path,
    over: &super::plan::Overrides,
    (point, trial): (usize, u32),
    controller: &str,
) -> anyhow::Result<Replayed> {
    let law = law_named(controller, cfg)?;
    let plan = super::plan::plan(cfg, config_path, over).map_err(|e| e.in_file(config_path))?;
    // One trial: `auto` weighs it as a campaign of one run per law.
    let (backend, rule) = match plan.backend {
        crate::config::Backend::Auto => {
            let a = Engine::auto_for(1);
            (a.backend, format!(" ({})", a.rule))
        }
        b => (b, String::new()),
    };
    let engine = Engine::select(backend).map_err(anyhow::Error::msg)?;
    let replay =
        replay(cfg, &plan, point, trial, law, Some(&engine)).map_err(|e| e.in_file(config_path))?;
    Ok(Replayed {
        replay,
        law,
        backend: format!("{}{rule}", engine.describe()),
        past_end: (trial >= plan.trials).then_some(plan.trials),
    })
}

/// The law named `name`; an unknown name is refused with the campaign's controllers and every
/// law's name.
pub fn law_named(name: &str, cfg: &LoadedConfig) -> anyhow::Result<Law> {
    Law::ALL
        .into_iter()
        .find(|l| l.name() == name)
        .ok_or_else(|| {
            let names = |laws: &mut dyn Iterator<Item = Law>| {
                laws.map(Law::name).collect::<Vec<_>>().join(", ")
            };
            anyhow::anyhow!(
                "unknown controller `{name}`: this campaign's are {}; the laws are {}",
                names(&mut cfg.config.controllers.iter().copied()),
                names(&mut Law::ALL.into_iter())
            )
        })
}

fn vec3(v: &Vector3<f64>) -> Value {
    json!([v.x, v.y, v.z])
}

fn mat3(m: &Matrix3<f64>) -> Value {
    json!(rows(m))
}

fn camera_json(
    k: &Matrix3<f64>,
    r: &Matrix3<f64>,
    c: &Vector3<f64>,
    resolution: [f64; 2],
) -> Value {
    json!({"K": mat3(k), "R": mat3(r), "C": vec3(c), "resolution": resolution})
}

fn true_camera(cam: &Camera) -> Value {
    camera_json(&cam.k, &cam.r, &cam.c, [cam.width, cam.height])
}

/// A camera as a law believes it, with the matrices the laws read (`E` and `F` are estimated
/// themselves under calibration by procedure, not `[C]x R`).
fn law_camera(law: &LawCamera, truth: &Camera) -> Value {
    let mut v = camera_json(&law.k, &law.r, &law.c, [truth.width, truth.height]);
    v["E"] = mat3(&law.e);
    v["F"] = mat3(&law.f);
    v
}

/// The resolved scenario in the keys of the config, with cameras as matrices.
pub fn scenario_json(sc: &Scenario) -> Value {
    let mut surface = Map::new();
    match sc.surface.shape {
        Shape::Plane(p) => {
            surface.insert("kind".into(), json!("plane"));
            surface.insert("normal".into(), vec3(&p.normal));
            surface.insert("distance".into(), json!(p.distance));
        }
        Shape::Sphere { center, radius } => {
            surface.insert("kind".into(), json!("sphere"));
            surface.insert("center".into(), vec3(&center));
            surface.insert("radius".into(), json!(radius));
        }
        Shape::Cylinder {
            point,
            axis,
            radius,
        } => {
            surface.insert("kind".into(), json!("cylinder"));
            surface.insert("point".into(), vec3(&point));
            surface.insert("axis".into(), vec3(&axis));
            surface.insert("radius".into(), json!(radius));
        }
        Shape::Bumps {
            base,
            amplitude,
            wavelength,
            ..
        } => {
            surface.insert("kind".into(), json!("bumps"));
            surface.insert("normal".into(), vec3(&base.normal));
            surface.insert("distance".into(), json!(base.distance));
            surface.insert("amplitude".into(), json!(amplitude));
            surface.insert("wavelength".into(), json!(wavelength));
        }
    }
    let m = sc.surface.motion;
    surface.insert(
        "motion".into(),
        json!({"amplitude": m.amplitude, "frequency": m.frequency, "phase": m.phase}),
    );
    let target_beam = sc
        .target
        .reference(&sc.surface, 0.0)
        .map(|r| r.point.normalize());
    let path = match sc.target {
        TargetPath::Fixed { .. } => Value::Null,
        TargetPath::Circle {
            center,
            e1,
            e2,
            radius,
            speed,
            phase,
        } => json!({
            "path": "circle", "center": vec3(&center), "e1": vec3(&e1), "e2": vec3(&e2),
            "radius_mm": radius, "speed_mm_s": speed, "phase_rad": phase,
        }),
        TargetPath::Line {
            origin,
            direction,
            speed,
        } => json!({
            "path": "line", "origin": vec3(&origin), "direction": vec3(&direction), "speed_mm_s": speed,
        }),
    };
    json!({
        "sim": {"dt": sc.sim.dt, "steps": sc.sim.steps, "gains": gains_json(sc), "tolerance_px": sc.sim.tolerance_px},
        "mirror": {"max_rate": sc.mirror.max_rate, "range_deg": sc.mirror.range_rad().to_degrees()},
        "sensor": {
            "pixel_noise_px": sc.sensor.pixel_noise_px,
            "latency_frames": sc.sensor.latency_frames,
            "encoder_noise_rad": sc.sensor.encoder_noise_rad,
        },
        "surface": surface,
        "cameras": sc.cameras.iter().map(true_camera).collect::<Vec<_>>(),
        "estimate": {
            "cameras": sc.estimate.cameras.iter().zip(&sc.cameras).map(|(l, t)| law_camera(l, t)).collect::<Vec<_>>(),
            "plane": {"normal": vec3(&sc.estimate.plane.normal), "distance": sc.estimate.plane.distance},
        },
        "start": vec3(&sc.start),
        "target": target_beam.as_ref().map_or(Value::Null, vec3),
        "tracking": path,
        "noise": {"seed": sc.noise.seed, "trial": sc.noise.trial},
        // sensor.stereo_correction: the believed F₀₁ (m̃1ᵀ F m̃0 = 0, unit norm) and its epipoles.
        "stereo": sc.stereo.map(|p| json!({"F": mat3(&p.f), "e0": vec3(&p.e0), "e1": vec3(&p.e1)})),
    })
}

/// Each law's gain: the constant λ, or the schedule's (a, b, λ∞).
fn gains_json(sc: &Scenario) -> Value {
    let gains: serde_json::Map<String, Value> = Law::ALL
        .iter()
        .map(|&law| {
            let g = sc.sim.gain(law);
            let v = if g.a == 0.0 {
                json!(g.at_infinity)
            } else {
                json!({"a": g.a, "b": g.b, "at_infinity": g.at_infinity})
            };
            (law.name().to_string(), v)
        })
        .collect();
    Value::Object(gains)
}

pub fn draws_json(draws: &[(String, Drawn)]) -> Value {
    Value::Object(
        draws
            .iter()
            .map(|(k, v)| {
                let v = match v {
                    Drawn::Number(x) => json!(x),
                    Drawn::Name(s) => json!(s),
                };
                (k.clone(), v)
            })
            .collect(),
    )
}

pub fn to_json(r: &Replay, point: usize, law: Law) -> Value {
    let n_cams = r.scenario.cameras.len();
    let mut doc = json!({
        "point": point,
        "trial": r.trial,
        "controller": law.name(),
        "draws": draws_json(&r.draws),
        "metrics": r.metrics,
        "backend": r.backend,
        "trajectory_backend": r.backend,
        "trajectory": trajectory_json(&r.trajectory, n_cams, r.metrics.failure),
        "scenario": scenario_json(&r.scenario),
    });
    if let Some(c) = &r.calibration {
        doc["scenario"]["calibration"] = serde_json::to_value(c).expect("plain data");
    }
    if let Some(run) = &r.design_run {
        doc["design_run"] = json!(run);
    }
    doc
}
