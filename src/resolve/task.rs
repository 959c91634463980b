//! The `[task]` table: where the start beam and the target path's anchor come from, which keys
//! each task kind takes, and the target path laid out at its anchor.

use super::cones::{BeamSource, Rejection, beam_source, draw_on_cone};
use super::settings::drawn;
use crate::config::{ConfigError, LoadedConfig, PathKind, TaskConfig, TaskKind};
use crate::cpu::target::TargetPath;
use crate::keys::Key;
use crate::param::{Param, PerCamera};
use crate::perturb;
use crate::sampler::{Aux, Beam, Sampler};
use crate::scenario::{MAX_CAMERAS, Scenario};
use nalgebra::{Vector2, Vector3};

type Result<T> = std::result::Result<T, ConfigError>;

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

/// The shape of the target path before its anchor point is known.
#[derive(Clone, Copy, Debug, PartialEq)]
enum PathShape {
    Fixed,
    Circle { radius: f64, speed: f64, phase: f64 },
    Line { direction: Vector3<f64>, speed: f64 },
}

/// The task checked once per campaign: its start, its path's keys, and its anchor beam.
pub(super) struct Task<'a> {
    cfg: &'a LoadedConfig,
    start: BeamSource,
    path: PathSpec<'a>,
    /// `task.target` or `task.center`.
    anchor_key: &'static str,
    anchor: BeamSource,
}

impl<'a> Task<'a> {
    pub(super) fn new(cfg: &'a LoadedConfig) -> Result<Self> {
        let c = &cfg.config;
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
        Ok(Task {
            cfg,
            start,
            path,
            anchor_key,
            anchor,
        })
    }

    /// The trial's start beam: the given one if admissible, else drawn until admissible.
    pub(super) fn start(&self, sc: &Scenario, sampler: &mut Sampler) -> Result<Vector3<f64>> {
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

    /// The trial's target path, anchored at the given beam or at one drawn on its cone.
    pub(super) fn target(&self, sc: &Scenario, sampler: &mut Sampler) -> Result<TargetPath> {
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

/// Incoherent targets: camera i's given target moved by `task.target_noise_px` in a random
/// image direction (the cameras past the rig's unmoved).
pub(super) fn target_offsets(
    noise_px: &PerCamera,
    cameras: usize,
    sampler: &mut Sampler,
) -> [Vector2<f64>; MAX_CAMERAS] {
    let mut offsets = [Vector2::zeros(); MAX_CAMERAS];
    for (i, offset) in offsets.iter_mut().enumerate().take(cameras) {
        let s = sampler.per_camera(Key::TargetNoisePx, i, noise_px);
        let u = perturb::image_direction(sampler.words(Aux::TargetNoiseDirection(i), 0));
        *offset = u * s;
    }
    offsets
}

fn required<T: Copy>(cfg: &LoadedConfig, key: &str, v: Option<T>, why: &str) -> Result<T> {
    v.ok_or_else(|| cfg.error(key, format!("is required {why}")))
}

/// `key` refused where it is given.
fn forbid(cfg: &LoadedConfig, key: &str, present: bool, why: &str) -> Result<()> {
    if present {
        Err(cfg.error(key, format!("is not used {why}")))
    } else {
        Ok(())
    }
}

/// The task's keys for its kind (each key its kind needs given, no other), and the key of the
/// anchor beam (`task.target` or `task.center`). The values are drawn per trial.
fn path_spec<'a>(cfg: &LoadedConfig, t: &'a TaskConfig) -> Result<(PathSpec<'a>, &'static str)> {
    match t.kind {
        TaskKind::Regulation => {
            let why = "by kind = \"regulation\"";
            forbid(cfg, "task.path", t.path.is_some(), why)?;
            forbid(cfg, "task.center", t.center.is_some(), why)?;
            forbid(cfg, "task.radius_mm", t.radius_mm.is_some(), why)?;
            forbid(cfg, "task.speed_mm_s", t.speed_mm_s.is_some(), why)?;
            forbid(cfg, "task.phase_deg", t.phase_deg.is_some(), why)?;
            forbid(cfg, "task.direction", t.direction.is_some(), why)?;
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
                PathKind::Circle => Ok((circle_spec(cfg, t, speed)?, "task.center")),
                PathKind::Line => Ok((line_spec(cfg, t, speed)?, "task.target")),
            }
        }
    }
}

/// A circle's keys: its radius, and its phase if given.
fn circle_spec<'a>(
    cfg: &LoadedConfig,
    t: &'a TaskConfig,
    speed: &'a Param,
) -> Result<PathSpec<'a>> {
    let why = "by path = \"circle\"";
    forbid(cfg, "task.target", t.target.is_some(), why)?;
    forbid(cfg, "task.direction", t.direction.is_some(), why)?;
    let radius = required(
        cfg,
        "task.radius_mm",
        t.radius_mm.as_ref(),
        "for path = \"circle\"",
    )?;
    Ok(PathSpec::Circle {
        radius,
        speed,
        phase: t.phase_deg.as_ref(),
    })
}

/// A line's keys: its direction, not zero.
fn line_spec<'a>(cfg: &LoadedConfig, t: &'a TaskConfig, speed: &'a Param) -> Result<PathSpec<'a>> {
    let why = "by path = \"line\"";
    forbid(cfg, "task.center", t.center.is_some(), why)?;
    forbid(cfg, "task.radius_mm", t.radius_mm.is_some(), why)?;
    forbid(cfg, "task.phase_deg", t.phase_deg.is_some(), why)?;
    let dir = required(cfg, "task.direction", t.direction, "for path = \"line\"")?;
    let d = Vector3::from(dir);
    if !(d.norm() > 1e-12) {
        return Err(cfg.error("task.direction", "must not be zero"));
    }
    Ok(PathSpec::Line {
        direction: d,
        speed,
    })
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::TEST_RIG;
    use crate::cpu::rng::NoiseKey;
    use crate::sampler::DrawPlan;

    const TASK: &str = "[task]\nstart = [0.0, 0.0, 1.0]\ntarget = [0.05, 0.0, 1.0]\n";

    /// TEST_RIG with its `[task]` table replaced by `table`.
    fn rig_with_task(table: &str) -> LoadedConfig {
        assert!(TEST_RIG.ends_with(TASK));
        LoadedConfig::parse(&TEST_RIG.replacen(TASK, table, 1)).unwrap()
    }

    fn error_of(table: &str) -> (String, String) {
        let e = Task::new(&rig_with_task(table)).err().expect(table);
        (e.key, e.message)
    }

    /// `f` with trial 0's sampler of `cfg`.
    fn with_sampler<T>(cfg: &LoadedConfig, f: impl FnOnce(&mut Sampler) -> T) -> T {
        let plan = DrawPlan::new(cfg);
        let mut row = plan.row();
        f(&mut Sampler::new(
            NoiseKey { seed: 0, trial: 0 },
            &plan,
            &mut row,
        ))
    }

    #[test]
    fn each_kind_refuses_the_keys_it_does_not_take() {
        let (key, message) = error_of(&format!("{TASK}center = [0.0, 0.0, 1.0]\n"));
        assert_eq!(key, "task.center");
        assert_eq!(message, "is not used by kind = \"regulation\"");
        let line = "[task]\nkind = \"tracking\"\npath = \"line\"\nstart = [0.0, 0.0, 1.0]\n\
                    target = [0.0, 0.0, 1.0]\nspeed_mm_s = 5.0\nradius_mm = 2.0\n";
        let (key, message) = error_of(&format!("{line}direction = [1.0, 0.0, 0.0]\n"));
        assert_eq!(key, "task.radius_mm");
        assert_eq!(message, "is not used by path = \"line\"");
    }

    #[test]
    fn each_kind_requires_its_keys() {
        let tracking = "[task]\nkind = \"tracking\"\nstart = [0.0, 0.0, 1.0]\n";
        let (key, message) = error_of(tracking);
        assert_eq!(key, "task.path");
        assert_eq!(message, "is required for tracking (\"circle\" or \"line\")");
        let circle =
            format!("{tracking}path = \"circle\"\ncenter = [0.0, 0.0, 1.0]\nspeed_mm_s = 5.0\n");
        let (key, message) = error_of(&circle);
        assert_eq!(key, "task.radius_mm");
        assert_eq!(message, "is required for path = \"circle\"");
        let line = format!(
            "{tracking}path = \"line\"\ntarget = [0.0, 0.0, 1.0]\nspeed_mm_s = 5.0\ndirection = [0.0, 0.0, 0.0]\n"
        );
        assert_eq!(error_of(&line).0, "task.direction");
        let no_center = format!("{tracking}path = \"circle\"\nspeed_mm_s = 5.0\nradius_mm = 2.0\n");
        let (key, message) = error_of(&no_center);
        assert_eq!(key, "task.center");
        assert_eq!(
            message,
            "is required for path = \"circle\" (or draw it with `scenario.target_cone_deg`)"
        );
    }

    #[test]
    fn a_circle_takes_its_drawn_values_and_its_phase_in_radians() {
        let cfg = rig_with_task(
            "[task]\nkind = \"tracking\"\npath = \"circle\"\nstart = [0.0, 0.0, 1.0]\n\
             center = [0.0, 0.0, 1.0]\nradius_mm = 2.0\nspeed_mm_s = 3.0\nphase_deg = 90.0\n",
        );
        let task = Task::new(&cfg).unwrap();
        assert_eq!(task.anchor_key, "task.center");
        assert_eq!(task.anchor, BeamSource::Given(Vector3::z()));
        let shape = with_sampler(&cfg, |s| task.path_shape(s)).unwrap();
        assert_eq!(
            shape,
            PathShape::Circle {
                radius: 2.0,
                speed: 3.0,
                phase: std::f64::consts::FRAC_PI_2
            }
        );
    }

    #[test]
    fn incoherent_targets_move_each_camera_by_the_noise() {
        let cfg = rig_with_task(&format!("{TASK}target_noise_px = 2.5\n"));
        let noise = cfg.config.task.target_noise_px.as_ref().unwrap();
        // A unit image direction times 2.5 px, for the one camera asked for.
        let offsets = with_sampler(&cfg, |s| target_offsets(noise, 1, s));
        assert!((offsets[0].norm() - 2.5).abs() < 1e-12, "{}", offsets[0]);
        assert_eq!(offsets[1], Vector2::zeros());
    }
}
