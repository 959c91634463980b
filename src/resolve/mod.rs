//! From a parsed config to a validated [`Scenario`] for each trial: every check that needs no
//! draw made once per campaign ([`Resolver::new`]), the rest per trial, each failing with the
//! key it concerns.
//!
//! Order (a file uses only earlier ones): settings, cameras, surfaces, cones, task, procedure, mod.

mod cameras;
mod cones;
mod procedure;
mod settings;
mod surfaces;
mod task;

pub use crate::param::cap_direction;
pub use cameras::COLLINEAR_TOLERANCE_RAD;
pub use cones::MAX_CONE_ATTEMPTS;

use crate::calibration;
use crate::config::{ConfigError, LoadedConfig, StereoCorrection};
use crate::cpu::camera::Camera;
use crate::cpu::laws::{Estimate, LawCamera};
use crate::cpu::stereo::StereoPair;
use crate::cpu::surface::Plane;
use crate::cpu::target::TargetPath;
use crate::model::{Failure, Law};
use crate::perturb;
use crate::sampler::Sampler;
use crate::scenario::{MAX_CAMERAS, Rig, Scenario};
use nalgebra::{Vector2, Vector3};
use task::Task;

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

/// A config turned into trials: every check that needs no draw is made once, when it is built
/// (controllers, cameras, which keys each surface kind and task take, where the start and
/// target come from); [`Resolver::trial`] then only draws and checks what the draws decide.
pub struct Resolver<'a> {
    cfg: &'a LoadedConfig,
    calibration: Calibration,
    cameras: Rig<Camera>,
    exact: Rig<LawCamera>,
    task: Task<'a>,
    /// Calibration by procedure (`method = "estimate"`), checked once.
    procedure: bool,
}

impl<'a> Resolver<'a> {
    pub fn new(cfg: &'a LoadedConfig, calibration: Calibration) -> Result<Self> {
        let laws = controllers(cfg)?;
        let c = &cfg.config;
        let cameras = cameras::cameras(cfg, &laws)?;
        surfaces::surface_keys_given(cfg, &c.surface)?;
        let task = Task::new(cfg)?;
        let procedure = procedure::checked(cfg)?;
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
            task,
        })
    }

    /// Whether the beliefs come from calibration by procedure.
    pub fn estimates(&self) -> bool {
        self.procedure && self.calibration == Calibration::Perturbed
    }

    /// The scenario of one trial.
    pub fn trial(&self, sampler: &mut Sampler) -> Result<Scenario> {
        let mut sc = self.targeted(sampler)?;
        let true_plane = sc
            .target_tangent_plane()
            .expect("the target was checked to hit the surface");
        sc.estimate.plane = true_plane;
        self.believe(&mut sc, &true_plane, sampler)?;
        sc.fixed_point_px = sc.incoherent.then(|| sc.trifocal_fixed_point()).flatten();
        Ok(sc)
    }

    /// The true rig, start and target of one trial, without the beliefs: what a pilot of the
    /// cones' rejection loops needs (the sampler's `cones` say what they did).
    pub fn beams(&self, sampler: &mut Sampler) -> Result<()> {
        self.targeted(sampler).map(|_| ())
    }

    /// The trial's settings, surface, start and target drawn; the beliefs exact until
    /// [`Resolver::trial`] draws them.
    fn targeted(&self, sampler: &mut Sampler) -> Result<Scenario> {
        let mut sc = self.untargeted(sampler)?;
        sc.start = self.task.start(&sc, sampler)?;
        // Incoherent targets: drawn before the target, whose admissibility checks the given
        // targets too.
        if let Some(p) = &self.cfg.config.task.target_noise_px {
            sc.target_offset_px = task::target_offsets(p, sc.cameras.len(), sampler);
        }
        sc.target = self.task.target(&sc, sampler)?;
        Ok(sc)
    }

    /// The trial's settings and surface drawn, the true rig in place and believed exactly; the
    /// start, the target and the plane believed are placeholders until they are known.
    fn untargeted(&self, sampler: &mut Sampler) -> Result<Scenario> {
        let cfg = self.cfg;
        let sim = settings::sim(cfg, sampler)?;
        let mirror = settings::mirror(cfg, sampler)?;
        let sensor = settings::sensor(cfg, sampler)?;
        let surface = surfaces::surface(cfg, &cfg.config.surface, sampler)?;
        Ok(Scenario {
            sim,
            mirror,
            sensor,
            surface,
            estimate: Estimate {
                cameras: self.exact,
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
            incoherent: cfg.config.task.target_noise_px.is_some(),
            fixed_point_px: None,
        })
    }

    /// What the laws believe in place of the exact rig and `true_plane`: perturbed as
    /// `[perturb]` says or calibrated by procedure (campaigns), and the pair's stereo geometry.
    fn believe(&self, sc: &mut Scenario, true_plane: &Plane, sampler: &mut Sampler) -> Result<()> {
        if self.calibration == Calibration::Perturbed {
            self.perturb(sc, true_plane, sampler)?;
            if self.procedure {
                return self.calibrated(sc, true_plane, sampler);
            }
        }
        if self.stereo() {
            sc.stereo = Some(self.believed_pair(sc, sampler.trial)?);
        }
        Ok(())
    }

    /// The beliefs perturbed by `[perturb]`'s magnitudes.
    fn perturb(&self, sc: &mut Scenario, true_plane: &Plane, sampler: &mut Sampler) -> Result<()> {
        let p = &self.cfg.config.perturb;
        let cameras = Rig::try_from_fn(sc.cameras.len(), |i| {
            perturb::camera(&sc.cameras[i], i, p, sampler)
        })
        .map_err(|e| {
            self.cfg
                .error(&e.key(), "makes a focal length non-positive")
        })?;
        sc.estimate = Estimate {
            cameras,
            plane: perturb::plane(true_plane, p, sampler),
        };
        Ok(())
    }

    /// The beliefs the trial's calibration by procedure yields (over the perturbed
    /// intrinsics); a failed calibration fails the trial rather than the campaign.
    fn calibrated(
        &self,
        sc: &mut Scenario,
        true_plane: &Plane,
        sampler: &mut Sampler,
    ) -> Result<()> {
        let outcome = self.calibrate(sc, true_plane, sampler, &mut ())?;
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
                    sc.failed = Some(Failure::CalibrationFailed);
                }
            }
            Err(_) => sc.failed = Some(Failure::CalibrationFailed),
        }
        Ok(())
    }

    /// The stereo geometry of the two believed cameras; none where they share a centre.
    fn believed_pair(&self, sc: &Scenario, trial: u32) -> Result<StereoPair> {
        let [a, b] = [0, 1].map(|i| sc.estimate.cameras[i]);
        StereoPair::of_cameras(&a.k, &a.r, &a.c, &b.k, &b.r, &b.c).ok_or_else(|| {
            self.cfg.error(
                "sensor.stereo_correction",
                format!(
                    "the believed cameras share a centre in trial {trial}: no epipolar geometry between them"
                ),
            )
        })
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
        procedure::calibrate(self.cfg, sc, tangent, self.stereo(), sampler, observer)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::TEST_RIG;

    const SECOND_CAMERA: &str = "[[camera]]\ncenter = [-8.0, -5.0, 0.0]\nlook_at = [0.0, 0.0, 30.0]\n\
        f = 800.0\nprincipal_point = [320.0, 240.0]\nresolution = [640, 480]\n";
    const TASK: &str = "[task]\nstart = [0.0, 0.0, 1.0]\ntarget = [0.05, 0.0, 1.0]\n";

    fn parse(source: &str) -> LoadedConfig {
        LoadedConfig::parse(source).unwrap()
    }

    fn one_camera_rig() -> String {
        assert!(TEST_RIG.contains(SECOND_CAMERA));
        TEST_RIG.replacen(SECOND_CAMERA, "", 1)
    }

    #[test]
    fn a_fixed_rig_resolves_to_its_config_believed_exactly() {
        let sc = single(&parse(TEST_RIG), 0, Calibration::Exact).unwrap();
        assert_eq!(sc.start, Vector3::z());
        // target = (0.05, 0, 1) made unit, its spot on z = 30 at (1.5, 0, 30).
        let beam = Vector3::new(0.05, 0.0, 1.0) / 1.0025f64.sqrt();
        let TargetPath::Fixed { beam: b } = sc.target else {
            panic!("{:?}", sc.target)
        };
        assert!((b - beam).norm() < 1e-15, "{b}");
        // The plane is its own tangent plane.
        assert!((sc.estimate.plane.normal - Vector3::z()).norm() < 1e-15);
        assert!((sc.estimate.plane.distance - 30.0).abs() < 1e-12);
        for (i, c) in [[8.0, -5.0, 0.0], [-8.0, -5.0, 0.0]]
            .into_iter()
            .enumerate()
        {
            // Each optical axis points at look_at = (0, 0, 30).
            let axis = (Vector3::new(0.0, 0.0, 30.0) - Vector3::from(c)).normalize();
            assert!((sc.cameras[i].r.column(2) - axis).norm() < 1e-15);
            assert_eq!(
                sc.estimate.cameras[i],
                LawCamera::from_camera(&sc.cameras[i])
            );
        }
        assert_eq!((sc.sim.dt, sc.sim.steps), (0.001, 1000));
        assert!(sc.stereo.is_none() && sc.failed.is_none() && !sc.incoherent);
    }

    #[test]
    fn a_circle_is_laid_out_in_the_tangent_plane_at_its_anchor() {
        let source = TEST_RIG.replacen(
            TASK,
            "[task]\nkind = \"tracking\"\npath = \"circle\"\nstart = [0.0, 0.0, 1.0]\n\
             center = [0.0, 0.0, 1.0]\nradius_mm = 2.0\nspeed_mm_s = 3.0\n",
            1,
        );
        let sc = single(&parse(&source), 0, Calibration::Exact).unwrap();
        // Centre beam z hits z = 30 at (0, 0, 30), normal z: e1 = x, e2 = z x x = y; no
        // phase given is phase 0.
        assert_eq!(
            sc.target,
            TargetPath::Circle {
                center: Vector3::new(0.0, 0.0, 30.0),
                e1: Vector3::x(),
                e2: Vector3::y(),
                radius: 2.0,
                speed: 3.0,
                phase: 0.0,
            }
        );
    }

    #[test]
    fn controllers_are_listed_once_and_have_their_cameras() {
        let twice = TEST_RIG.replacen(
            "controllers = [\"epipolar\", \"standard\"]",
            "controllers = [\"epipolar\", \"epipolar\"]",
            1,
        );
        let e = controllers(&parse(&twice)).unwrap_err();
        assert_eq!(e.key, "controllers");
        assert_eq!(e.message, "`epipolar` is listed twice");
        let trifocal = one_camera_rig().replacen(
            "controllers = [\"epipolar\", \"standard\"]",
            "controllers = [\"trifocal\"]",
            1,
        );
        let e = controllers(&parse(&trifocal)).unwrap_err();
        assert_eq!(
            e.message,
            "`trifocal` needs 2 cameras but the rig has 1 [[camera]]"
        );
    }

    #[test]
    fn optimal_stereo_correction_needs_two_cameras() {
        let optimal = "[sensor]\nstereo_correction = \"optimal\"\n";
        let cfg = parse(&format!("{}{optimal}", one_camera_rig()));
        let e = Resolver::new(&cfg, Calibration::Exact).err().unwrap();
        assert_eq!(e.key, "sensor.stereo_correction");
        // With two cameras the exact pair's geometry is there.
        let cfg = parse(&format!("{TEST_RIG}{optimal}"));
        let sc = single(&cfg, 0, Calibration::Exact).unwrap();
        assert!(sc.stereo.is_some());
    }
}
