//! Calibration by procedure (`calibration.method = "estimate"`): the config's checks, made once,
//! and each trial's procedure settings drawn and handed to [`crate::calibration`].

use super::settings::drawn;
use crate::calibration;
use crate::config::{
    CalibrationConfig, CalibrationScene, ConfigError, LoadedConfig, PlaneBelief, SurfaceKind,
};
use crate::cpu::surface::{Plane, Shape, Surface};
use crate::keys::Key;
use crate::sampler::{Aux, Sampler};
use crate::scenario::Scenario;

type Result<T> = std::result::Result<T, ConfigError>;

/// Why a calibration scene on one plane is refused.
const PLANAR_SCENE: &str = "every calibration spot would lie on one plane, and the \
    correspondences of a plane do not determine F (every [a]x H⁻¹ fits, H the plane's homography)";

/// The config-level checks of calibration by procedure; whether it is on.
pub(super) fn checked(cfg: &LoadedConfig) -> Result<bool> {
    let c = &cfg.config;
    let k = &c.calibration;
    if !k.estimates() {
        return Ok(false);
    }
    let given = |key: &str| {
        crate::config::locate_exact(&cfg.source, key)
            || c.sweeps.iter().any(|s| s.key.to_string() == key)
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
    scene_checked(cfg)?;
    Ok(true)
}

/// The calibration scene is not one plane: two or more depths, or a surface that is not flat.
fn scene_checked(cfg: &LoadedConfig) -> Result<()> {
    let c = &cfg.config;
    let k = &c.calibration;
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
                        .any(|s| s.key.key == Key::SurfaceAmplitude && s.values.contains(&0.0))
            });
            if kinds.contains(&SurfaceKind::Bumps) && zero_amplitude {
                return Err(cfg.error(
                    "surface.amplitude",
                    format!("bumps of amplitude 0 are a plane: {PLANAR_SCENE}"),
                ));
            }
        }
    }
    Ok(())
}

/// The trial's calibration by procedure, from the scenario whose beliefs hold the intrinsics
/// as `[perturb]` gives them (the rest is replaced); `pair` asks for the pair's F̂₀₁ too.
/// `observer` sees the poses.
pub(super) fn calibrate(
    cfg: &LoadedConfig,
    sc: &Scenario,
    tangent: &Plane,
    pair: bool,
    sampler: &mut Sampler,
    observer: &mut dyn calibration::Observer,
) -> Result<calibration::Outcome> {
    let k = &cfg.config.calibration;
    let cone_deg = cone_deg(cfg, sc.mirror.range_rad().to_degrees(), sampler)?;
    let scene = scene(cfg, k, &sc.surface, tangent, sampler.trial)?;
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
        pair,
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

/// The half-angle of the poses' cap: drawn, or half the mirror range; within the range.
fn cone_deg(cfg: &LoadedConfig, range_deg: f64, sampler: &mut Sampler) -> Result<f64> {
    let cone_deg = match &cfg.config.calibration.cone_deg {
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
    Ok(cone_deg)
}

/// The trial's calibration scene: planes parallel to the surface's (its tangent plane at the
/// target where it is curved), or the surface itself if this trial's is not flat.
fn scene<'a>(
    cfg: &LoadedConfig,
    k: &'a CalibrationConfig,
    surface: &Surface,
    tangent: &Plane,
    trial: u32,
) -> Result<calibration::Scene<'a>> {
    Ok(match k.scene {
        CalibrationScene::Planes => calibration::Scene::Planes {
            base: match surface.shape {
                Shape::Plane(p) => p,
                Shape::Bumps { base, .. } => base,
                _ => *tangent,
            },
            depths: &k.depths_mm,
        },
        CalibrationScene::Surface => {
            if let Shape::Bumps { amplitude, .. } = surface.shape
                && amplitude == 0.0
            {
                return Err(cfg.error(
                    "surface.amplitude",
                    format!(
                        "is 0 in trial {trial}: {PLANAR_SCENE} (with `calibration.scene = \"surface\"`)"
                    ),
                ));
            }
            calibration::Scene::Surface
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::TEST_RIG;
    use crate::cpu::rng::NoiseKey;
    use crate::cpu::surface::Motion;
    use crate::sampler::DrawPlan;
    use nalgebra::Vector3;

    fn rig(extra: &str) -> LoadedConfig {
        LoadedConfig::parse(&format!("{TEST_RIG}{extra}")).unwrap()
    }

    const ESTIMATE: &str = "[calibration]\nmethod = \"estimate\"\n";

    #[test]
    fn the_procedure_is_on_only_when_it_estimates() {
        assert!(!checked(&rig("")).unwrap());
        assert!(checked(&rig(ESTIMATE)).unwrap());
    }

    #[test]
    fn what_the_procedure_estimates_may_not_be_perturbed_too() {
        let e = checked(&rig(&format!(
            "{ESTIMATE}[perturb]\ncamera_center_mm = 0.5\n"
        )))
        .unwrap_err();
        assert_eq!(e.key, "perturb.camera_center_mm");
        // With the plane perturbed rather than fitted, its perturbation is the plane's belief.
        let perturbed_plane =
            format!("{ESTIMATE}plane = \"perturb\"\n[perturb]\nnormal_deg = 1.0\n");
        assert!(checked(&rig(&perturbed_plane)).unwrap());
    }

    #[test]
    fn a_scene_on_one_plane_is_refused() {
        // Two depths equal are one plane.
        let e = checked(&rig(&format!("{ESTIMATE}depths_mm = [4.0, 4.0]\n"))).unwrap_err();
        assert_eq!(e.key, "calibration.depths_mm");
        assert!(
            e.message.ends_with("give two or more different depths"),
            "{e}"
        );
        let e = checked(&rig(&format!("{ESTIMATE}scene = \"surface\"\n"))).unwrap_err();
        assert_eq!(e.key, "calibration.scene");
    }

    #[test]
    fn the_cap_defaults_to_half_the_mirror_range_and_stays_within_it() {
        let cone = |extra: &str, range_deg: f64| {
            let cfg = rig(extra);
            let plan = DrawPlan::new(&cfg);
            let mut row = plan.row();
            let mut sampler = Sampler::new(NoiseKey { seed: 0, trial: 0 }, &plan, &mut row);
            cone_deg(&cfg, range_deg, &mut sampler)
        };
        assert_eq!(cone(ESTIMATE, 30.0).unwrap(), 15.0);
        assert_eq!(
            cone(&format!("{ESTIMATE}cone_deg = 12.0\n"), 30.0).unwrap(),
            12.0
        );
        let e = cone(&format!("{ESTIMATE}cone_deg = 40.0\n"), 30.0).unwrap_err();
        assert_eq!(e.key, "calibration.cone_deg");
        assert_eq!(
            e.message,
            "40 deg is beyond the mirror range (30 deg) in trial 0"
        );
    }

    #[test]
    fn the_planes_are_parallel_to_the_surface_or_its_tangent_plane() {
        let cfg = rig(ESTIMATE);
        let k = &cfg.config.calibration;
        let tangent = Plane {
            normal: Vector3::new(0.6, 0.0, 0.8),
            distance: 20.0,
        };
        let on = |shape: Shape| {
            let surface = Surface::new(shape, Motion::default()).unwrap();
            scene(&cfg, k, &surface, &tangent, 0).unwrap()
        };
        let flat = Plane {
            normal: Vector3::z(),
            distance: 30.0,
        };
        let depths = &[-5.0, 0.0, 5.0][..];
        assert_eq!(
            on(Shape::Plane(flat)),
            calibration::Scene::Planes { base: flat, depths }
        );
        let sphere = Shape::sphere(Vector3::new(0.0, 0.0, 40.0), 10.0).unwrap();
        assert_eq!(
            on(sphere),
            calibration::Scene::Planes {
                base: tangent,
                depths
            }
        );
    }
}
