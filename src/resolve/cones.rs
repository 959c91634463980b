//! Where the start and anchor beams come from: given directions, or draws on a cap around
//! z_nom retried until one is admissible.

use crate::config::{ConfigError, LoadedConfig};
use crate::param::cap_direction;
use crate::sampler::{Aux, Beam, Sampler, anchor_key};
use crate::scenario::{BeamProblem, PathProblem};
use nalgebra::Vector3;

/// Draws tried for an admissible start or target on a cone before the trial is declared
/// impossible.
pub const MAX_CONE_ATTEMPTS: u32 = 1000;

type Result<T> = std::result::Result<T, ConfigError>;

/// Where a beam comes from: the config, or a cone it is drawn on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum BeamSource {
    Given(Vector3<f64>),
    Cone(f64),
}

/// The start or the anchor beam: given, or drawn on a cone, not both and not neither.
pub(super) fn beam_source(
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

/// A given beam, made unit.
fn beam(cfg: &LoadedConfig, key: &str, v: [f64; 3]) -> Result<Vector3<f64>> {
    let v = Vector3::from(v);
    let n = v.norm();
    if n > 1e-12 && n.is_finite() {
        Ok(v / n)
    } else {
        Err(cfg.error(key, "must be a non-zero direction"))
    }
}

/// A cone's half-angle, if given: strictly between 0 and 90 degrees.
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
pub(super) enum Rejection {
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
pub(super) fn draw_on_cone<T>(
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
    let attempts = sampler.cone_attempts(MAX_CONE_ATTEMPTS);
    for j in 0..attempts {
        sampler.cones[which as usize].attempts = j + 1;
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
            "no admissible {name} in {attempts} draws on a {cone_deg}° cone (trial {}; the last: {last})",
            sampler.trial
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::TEST_RIG;
    use crate::cpu::rng::NoiseKey;
    use crate::sampler::{DrawPlan, Drawn};

    fn rig() -> LoadedConfig {
        LoadedConfig::parse(TEST_RIG).unwrap()
    }

    fn start(cfg: &LoadedConfig, given: Option<[f64; 3]>, cone: Option<f64>) -> Result<BeamSource> {
        let missing = "is required".to_string();
        beam_source(
            cfg,
            "task.start",
            given,
            "scenario.start_cone_deg",
            cone,
            missing,
        )
    }

    #[test]
    fn a_beam_is_given_or_drawn_not_both_nor_neither() {
        let cfg = rig();
        // (0, 3, 4) / 5.
        assert_eq!(
            start(&cfg, Some([0.0, 3.0, 4.0]), None).unwrap(),
            BeamSource::Given(Vector3::new(0.0, 0.6, 0.8))
        );
        assert_eq!(start(&cfg, None, Some(5.0)).unwrap(), BeamSource::Cone(5.0));
        let e = start(&cfg, Some([0.0, 0.0, 1.0]), Some(5.0)).unwrap_err();
        assert_eq!(e.key, "task.start");
        assert_eq!(
            e.message,
            "give `task.start` or `scenario.start_cone_deg`, not both"
        );
        let e = start(&cfg, None, None).unwrap_err();
        assert_eq!(
            (e.key.as_str(), e.message.as_str()),
            ("task.start", "is required")
        );
    }

    #[test]
    fn bad_beams_and_cones_name_their_key() {
        let cfg = rig();
        let e = start(&cfg, Some([0.0, 0.0, 0.0]), None).unwrap_err();
        assert_eq!(e.key, "task.start");
        assert_eq!(e.message, "must be a non-zero direction");
        for deg in [0.0, 90.0, -3.0] {
            let e = start(&cfg, None, Some(deg)).unwrap_err();
            assert_eq!(e.key, "scenario.start_cone_deg");
            assert_eq!(e.message, format!("must be in (0, 90), got {deg}"));
        }
    }

    #[test]
    fn a_taken_draw_lies_on_the_cap_and_is_recorded() {
        let source = TEST_RIG.replace("start = [0.0, 0.0, 1.0]\n", "")
            + "[scenario]\nstart_cone_deg = 5.0\n";
        let cfg = LoadedConfig::parse(&source).unwrap();
        let plan = DrawPlan::new(&cfg);
        let mut row = plan.row();
        let noise = NoiseKey { seed: 3, trial: 0 };
        let mut sampler = Sampler::new(noise, &plan, &mut row);
        let mut seen = 0;
        // The third draw is taken.
        let z = draw_on_cone(
            &cfg,
            "scenario.start_cone_deg",
            5.0,
            Beam::Start,
            &mut sampler,
            |z| {
                seen += 1;
                if seen < 3 {
                    Err(Rejection::LineAlongNormal)
                } else {
                    Ok(*z)
                }
            },
        )
        .unwrap();
        assert_eq!(seen, 3);
        assert!((z.norm() - 1.0).abs() < 1e-15);
        assert!(z.z >= 5f64.to_radians().cos() - 1e-15, "{z}");
        let recorded: Vec<f64> = row
            .iter()
            .filter_map(|d| match d {
                Some(Drawn::Number(v)) => Some(*v),
                _ => None,
            })
            .collect();
        assert_eq!(recorded, vec![z.x, z.y, z.z]);
    }

    #[test]
    fn a_cone_without_an_admissible_draw_names_its_key_and_the_last_reason() {
        let cfg = rig();
        let plan = DrawPlan::new(&cfg);
        let mut row = plan.row();
        let mut sampler = Sampler::new(NoiseKey { seed: 0, trial: 0 }, &plan, &mut row);
        let mut tries = 0;
        let e = draw_on_cone(
            &cfg,
            "scenario.start_cone_deg",
            5.0,
            Beam::Start,
            &mut sampler,
            |_| {
                tries += 1;
                Err::<(), _>(Rejection::Beam(BeamProblem::MissesSurface))
            },
        )
        .unwrap_err();
        assert_eq!(tries, MAX_CONE_ATTEMPTS);
        assert_eq!(e.key, "scenario.start_cone_deg");
        assert_eq!(
            e.message,
            "no admissible task.start in 1000 draws on a 5° cone (trial 0; the last: the beam misses the surface)"
        );
    }
}
