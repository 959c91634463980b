//! A fully specified trial: the true rig, what the controller believes, the task, the sensor,
//! and the key of its random sequence. A trial is a pure function of a `Scenario` and a law.

use crate::cpu::camera::{Camera, UndistortError};
use crate::cpu::laws::Estimate;
use crate::cpu::mirror::within_range;
pub use crate::cpu::rig::{MAX_CAMERAS, Rig};
use crate::cpu::rng::NoiseKey;
use crate::cpu::surface::{Plane, Surface};
use crate::cpu::target::TargetPath;
use crate::model::Law;
use nalgebra::{Vector2, Vector3};

/// The most calibration poses (and plane-fit spots) a trial may take.
pub const MAX_POSES: usize = 512;
/// Poses the 8-point algorithm needs.
pub const MIN_POSES: usize = 8;
/// Spots the plane fit needs.
pub const MIN_PLANE_SPOTS: usize = 3;
/// Frames of latency the backends can hold (the ring buffer of delayed measurements).
pub const MAX_LATENCY_FRAMES: u32 = 32;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sim {
    /// Step length, s.
    pub dt: f64,
    /// Number of steps N; metrics use k = 0 … N.
    pub steps: u32,
    /// Each law's gain λ(x), indexed by its code.
    pub gains: [GainSchedule; Law::ALL.len()],
    pub tolerance_px: f64,
    /// Whether the trial computes its performance value (rare-event estimation, `[rare]`).
    pub performance: bool,
}

impl Sim {
    /// `law`'s gain schedule.
    pub fn gain(&self, law: Law) -> GainSchedule {
        self.gains[law as usize]
    }
}

/// A law's gain as a function of the measured camera-0 error x (px), docs/model.md "Gain
/// schedule": `λ(x) = a e^(−b x) + λ∞`; a constant gain has `a = b = 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GainSchedule {
    pub a: f64,
    pub b: f64,
    pub at_infinity: f64,
}

impl GainSchedule {
    pub fn constant(gain: f64) -> Self {
        Self {
            a: 0.0,
            b: 0.0,
            at_infinity: gain,
        }
    }

    /// ViSP's `vpAdaptiveGain(λ0, λ∞, λ'0)`: `a = λ0 − λ∞`, `b = λ'0 / a`, 0 where `a` is 0.
    pub fn adaptive(at_zero: f64, at_infinity: f64, slope_at_zero: f64) -> Self {
        let a = at_zero - at_infinity;
        let b = if a == 0.0 { 0.0 } else { slope_at_zero / a };
        Self { a, b, at_infinity }
    }

    /// λ(x); exactly `λ∞` where `a` is 0, so an adaptive gain with `λ0 = λ∞` is the constant
    /// gain bit for bit.
    pub fn at(&self, x: f64) -> f64 {
        if self.a == 0.0 {
            self.at_infinity
        } else {
            self.a * (-self.b * x).exp() + self.at_infinity
        }
    }

    /// The schedule with λ scaled by `factor` at every x.
    pub fn scaled(self, factor: f64) -> Self {
        Self {
            a: self.a * factor,
            b: self.b,
            at_infinity: self.at_infinity * factor,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MirrorLimits {
    /// |ω| limit, rad/s.
    pub max_rate: f64,
    /// Half-angle of the reachable cone around z_nom, rad.
    range_rad: f64,
    /// cos of it, which every admissibility check of a trial's preparation compares with
    /// (kept with the angle so that the two cannot disagree).
    cos_range: f64,
}

impl MirrorLimits {
    pub fn new(max_rate: f64, range_rad: f64) -> Self {
        MirrorLimits {
            max_rate,
            range_rad,
            cos_range: range_rad.cos(),
        }
    }

    pub fn range_rad(&self) -> f64 {
        self.range_rad
    }

    /// `range_rad.cos()`.
    pub fn cos_range(&self) -> f64 {
        self.cos_range
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sensor {
    pub pixel_noise_px: f64,
    pub latency_frames: u32,
    pub encoder_noise_rad: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    pub sim: Sim,
    pub mirror: MirrorLimits,
    pub sensor: Sensor,
    pub surface: Surface,
    /// The true cameras.
    pub cameras: Rig<Camera>,
    /// What the laws believe.
    pub estimate: Estimate,
    /// Unit beam direction at k = 0.
    pub start: Vector3<f64>,
    pub target: TargetPath,
    /// Per camera, the given target's offset (px) from the image of the target point
    /// (`task.target_noise_px`): camera i is given `project_i(P*) + offset[i]`.
    pub target_offset_px: [Vector2<f64>; MAX_CAMERAS],
    pub noise: NoiseKey,
    /// A failure decided before the first step (`calibration_failed`): the trial does not run.
    pub failed: Option<crate::model::Failure>,
    /// `sensor.stereo_correction = "optimal"`: the believed F₀₁ and its epipoles, with which
    /// the laws that use both cameras correct each measured pair.
    pub stereo: Option<crate::cpu::stereo::StereoPair>,
    /// Incoherent targets (`task.target_noise_px`): whether the metrics of incoherent targets
    /// apply, and camera 0's image of the trifocal law's fixed point (regulation, two cameras;
    /// `None` otherwise or where its beam misses the surface or camera 0).
    pub incoherent: bool,
    pub fixed_point_px: Option<Vector2<f64>>,
}

/// A camera's given target: its true ideal pixel (what the metrics compare with) and what the
/// law reads (the raw pixel undistorted with the believed coefficients), both homogeneous.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GivenTarget {
    pub ideal: Vector3<f64>,
    pub law: Result<Vector3<f64>, UndistortError>,
}

/// Why a beam direction is not admissible as a start or target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BeamProblem {
    MissesSurface,
    OutsideMirrorRange,
    /// Camera `index` cannot see the spot.
    NotVisible {
        index: usize,
    },
    /// Camera `index`'s given target (the target's image moved by `task.target_noise_px`)
    /// lies outside its image.
    GivenTargetOutside {
        index: usize,
    },
}

impl std::fmt::Display for BeamProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BeamProblem::MissesSurface => write!(f, "the beam misses the surface"),
            BeamProblem::OutsideMirrorRange => write!(f, "the beam is outside the mirror range"),
            BeamProblem::NotVisible { index } => {
                write!(f, "the spot is not visible in camera {index}")
            }
            BeamProblem::GivenTargetOutside { index } => write!(
                f,
                "camera {index}'s given target (moved by task.target_noise_px) is outside its image"
            ),
        }
    }
}

/// What is wrong with a target path, and when (for a tracking path).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathProblem {
    pub at: Option<f64>,
    pub what: PathFault,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PathFault {
    MissesSurface,
    OutsideMirrorRange,
    NotAdmissible(BeamProblem),
}

impl std::fmt::Display for PathProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if let Some(t) = self.at {
            write!(f, "the tracking path at t = {t:.3} s: ")?;
        }
        match self.what {
            PathFault::MissesSurface => write!(f, "the target misses the surface"),
            PathFault::OutsideMirrorRange => write!(f, "the target is outside the mirror range"),
            PathFault::NotAdmissible(p) => write!(f, "not admissible: {p}"),
        }
    }
}

impl Scenario {
    /// Where the unit beam `z` meets the surface at time `t`, if that spot is admissible: inside
    /// the mirror range and visible in every camera of the rig.
    pub fn admissible_spot(&self, z: &Vector3<f64>, t: f64) -> Result<Vector3<f64>, BeamProblem> {
        if !within_range(z, self.mirror.cos_range()) {
            return Err(BeamProblem::OutsideMirrorRange);
        }
        let d = self
            .surface
            .intersect(z, t)
            .ok_or(BeamProblem::MissesSurface)?;
        self.visible_everywhere(&(z * d)).map(|()| z * d)
    }

    /// Camera 0's image of the trifocal law's fixed point under incoherent targets (docs/model.md,
    /// "Incoherent targets"): the beam `unit(F̂₀ p̃*₀ × F̂₁ p̃*₁)`, on both given targets'
    /// epipolar lines, signed toward `z_nom`, where it meets the surface at rest. `None` for a
    /// tracking task, one camera, or a beam that misses the surface or camera 0.
    pub fn trifocal_fixed_point(&self) -> Option<Vector2<f64>> {
        if self.target.is_tracking() || self.cameras.len() < 2 {
            return None;
        }
        let point = self.target.reference(&self.surface, 0.0)?.point;
        let given = |i: usize| self.given_target(i, &point).and_then(|g| g.law.ok());
        let (g0, g1) = (given(0)?, given(1)?);
        let mut z = (self.estimate.cameras[0].f * g0).cross(&(self.estimate.cameras[1].f * g1));
        if z.z < 0.0 {
            z = -z;
        }
        let z = z.try_normalize(0.0)?;
        let d = self.surface.intersect(&z, 0.0)?;
        self.cameras[0].project(&(z * d)).map(|p| p.xy())
    }

    /// The plane a law believes in when it is told the truth: the tangent plane at the target's
    /// point at t = 0 (the surface itself for a plane).
    pub fn target_tangent_plane(&self) -> Option<Plane> {
        let anchor = self.target.reference(&self.surface, 0.0)?;
        Some(self.surface.tangent_plane(&anchor.point, 0.0))
    }

    /// Why the target is not admissible at some step (on the surface, in the mirror range,
    /// visible everywhere), or `None` when it is at every step `k = 0 … N`.
    pub fn target_path_problem(&self) -> Option<PathProblem> {
        self.path_problem(&self.target)
    }

    /// Why `path` would not be an admissible target for this scenario (see
    /// [`Scenario::target_path_problem`]).
    pub fn path_problem(&self, path: &TargetPath) -> Option<PathProblem> {
        let steps = if path.is_tracking() {
            self.sim.steps
        } else {
            0
        };
        let cos_range = self.mirror.cos_range();
        for k in 0..=steps {
            let t = f64::from(k) * self.sim.dt;
            let problem = |what| PathProblem {
                at: path.is_tracking().then_some(t),
                what,
            };
            let Some(r) = path.reference(&self.surface, t) else {
                return Some(problem(PathFault::MissesSurface));
            };
            if !within_range(&r.point.normalize(), cos_range) {
                return Some(problem(PathFault::OutsideMirrorRange));
            }
            if let Err(p) = self.visible_everywhere(&r.point) {
                return Some(problem(PathFault::NotAdmissible(p)));
            }
            if let Err(p) = self.given_targets_in_image(&r.point) {
                return Some(problem(PathFault::NotAdmissible(p)));
            }
        }
        None
    }

    /// Whether every camera's given target for the target point `p` (its image plus the
    /// camera's `target_offset_px`) lies in its image.
    fn given_targets_in_image(&self, p: &Vector3<f64>) -> Result<(), BeamProblem> {
        for (index, cam) in self.cameras.iter().enumerate() {
            let offset = self.target_offset_px[index];
            if offset == Vector2::zeros() {
                continue;
            }
            let given = cam
                .project(p)
                .and_then(|px| cam.raw(&px))
                .map(|px| px + offset.push(0.0));
            if !given.is_some_and(|g| cam.in_image(&g)) {
                return Err(BeamProblem::GivenTargetOutside { index });
            }
        }
        Ok(())
    }

    /// Camera `i`'s given target for the target point `p`, or `None` when `p` is behind the
    /// camera (docs/model.md, "Lens distortion"): the camera shows the raw pixel of `p` moved by
    /// the camera's `target_offset_px`; the metrics compare the true ideal pixel of that, the
    /// law reads it undistorted with its believed coefficients.
    pub fn given_target(&self, i: usize, p: &Vector3<f64>) -> Option<GivenTarget> {
        let (cam, law) = (&self.cameras[i], &self.estimate.cameras[i]);
        let ideal = cam.project(p)?;
        let offset = self.target_offset_px[i].push(0.0);
        if cam.distortion.is_zero() && law.distortion.is_zero() {
            let given = ideal + offset;
            return Some(GivenTarget {
                ideal: given,
                law: Ok(given),
            });
        }
        let Some(raw) = cam.raw(&ideal).map(|raw| raw + offset) else {
            let beyond = Err(UndistortError::BeyondFold);
            return Some(GivenTarget {
                ideal: Vector3::repeat(f64::NAN),
                law: beyond,
            });
        };
        let ideal = if offset == Vector3::zeros() {
            ideal
        } else {
            cam.ideal_of_raw(&raw).unwrap_or(Vector3::repeat(f64::NAN))
        };
        Some(GivenTarget {
            ideal,
            law: law.undistort(&raw),
        })
    }

    /// Whether every camera sees the surface point `p`.
    pub fn visible_everywhere(&self, p: &Vector3<f64>) -> Result<(), BeamProblem> {
        match self.cameras.iter().position(|c| c.visible(p).is_none()) {
            Some(index) => Err(BeamProblem::NotVisible { index }),
            None => Ok(()),
        }
    }
}
