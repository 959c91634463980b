//! Calibration by procedure (`[calibration] method = "estimate"`, docs/model.md): instead of
//! perturbing the beliefs by given magnitudes, each trial calibrates the rig as a lab would
//! (poses of the beam on a calibration scene, spots detected in every camera, the normalised
//! 8-point algorithm, the essential matrix's factors, a plane fitted to triangulated spots), and
//! the laws believe what that yields.
//!
//! It runs on the host in f64 during trial preparation, once per trial and shared by every
//! controller. The poses live in a fixed array on the stack: no allocation per trial.

pub mod eight_point;
pub mod essential;

use crate::cpu::camera::Camera;
use crate::cpu::laws::LawCamera;
use crate::cpu::mirror::encoder_reading;
use crate::cpu::rng::normal_pair;
use crate::cpu::surface::{Plane, Surface};
use crate::param::cap_direction;
use crate::scenario::{MAX_CAMERAS, Rig};
pub use crate::scenario::{MAX_POSES, MIN_PLANE_SPOTS, MIN_POSES};
pub use crate::schema::columns::{DIAGNOSTICS, DiagnosticColumn, diagnostic, diagnostic_columns};
use nalgebra::{Matrix3, Vector2, Vector3};
use serde::Serialize;

/// The random draws of the procedure, each a keyed stream indexed by the pose.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Draw {
    /// `calibration.z`: pose `j`'s beam on the cap.
    Z,
    /// `calibration.pixel_noise`: the detection noise of pose `j` (camera 0, then camera 1).
    PixelNoise,
    /// `calibration.encoder_noise`: the encoder's error at pose `j`.
    EncoderNoise,
    /// `calibration.plane_z`: plane-fit spot `j`'s beam.
    PlaneZ,
    /// `calibration.plane_noise`: spot `j`'s detection noise (camera 0) and encoder error.
    PlaneNoise,
}

impl Draw {
    pub const ALL: [Draw; 5] = [
        Draw::Z,
        Draw::PixelNoise,
        Draw::EncoderNoise,
        Draw::PlaneZ,
        Draw::PlaneNoise,
    ];

    /// The stream's name (its Philox stream is the name's hash, like every keyed draw).
    pub fn name(self) -> &'static str {
        match self {
            Draw::Z => "calibration.z",
            Draw::PixelNoise => "calibration.pixel_noise",
            Draw::EncoderNoise => "calibration.encoder_noise",
            Draw::PlaneZ => "calibration.plane_z",
            Draw::PlaneNoise => "calibration.plane_noise",
        }
    }
}

/// Where the calibration spots lie.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scene<'a> {
    /// Planes parallel to `base` at `δ + depth` for each depth; pose `j` on depth `j mod D`.
    Planes { base: Plane, depths: &'a [f64] },
    /// The trial's surface at rest.
    Surface,
}

/// One trial's procedure, its values drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings<'a> {
    pub points: usize,
    pub cone_deg: f64,
    pub scene: Scene<'a>,
    pub pixel_noise_px: f64,
    pub encoder_noise_rad: f64,
    /// Relative error of the measured `|C_i|`.
    pub baseline_scale: f64,
    /// Spots of the plane fit, or `None` with `plane = "perturb"`.
    pub plane_points: Option<usize>,
    /// Estimate `F̂₀₁` between the two cameras too (`sensor.stereo_correction`).
    pub pair: bool,
}

/// A pose the rig saw: the encoder's reading and the detected pixel in each camera.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Seen {
    z_hat: Vector3<f64>,
    pixels: [Vector2<f64>; MAX_CAMERAS],
}

const UNSEEN: Seen = Seen {
    z_hat: Vector3::new(0.0, 0.0, 1.0),
    pixels: [Vector2::new(0.0, 0.0); MAX_CAMERAS],
};

/// A calibration pose, for the record (`replay --json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Pose {
    /// The true beam.
    pub z: [f64; 3],
    /// The encoder's reading of it.
    pub z_measured: [f64; 3],
    /// The spot on the calibration scene; `None` when the beam misses it.
    pub point: Option<[f64; 3]>,
    /// The detected pixel per camera of the rig; `None` where the camera does not see it.
    pub pixels: Vec<Option<[f64; 2]>>,
    /// Whether every camera saw it (only those poses are used).
    pub used: bool,
}

/// One pose as the procedure saw it: the true beam, the encoder's reading, the spot (if the
/// beam met the scene), each camera's detected pixel (if it saw the spot), and whether the
/// pose was used.
pub struct Seeing<'a> {
    pub z: &'a Vector3<f64>,
    pub z_hat: &'a Vector3<f64>,
    pub point: Option<Vector3<f64>>,
    pub pixels: &'a [Option<Vector2<f64>>],
    pub used: bool,
}

impl Seeing<'_> {
    pub fn to_pose(&self) -> Pose {
        Pose {
            z: (*self.z).into(),
            z_measured: (*self.z_hat).into(),
            point: self.point.map(Into::into),
            pixels: self.pixels.iter().map(|p| p.map(Into::into)).collect(),
            used: self.used,
        }
    }
}

/// What the procedure tells an observer (a replay records it; a campaign ignores it, and
/// nothing is built or allocated for it).
pub trait Observer {
    fn pose(&mut self, _seen: &Seeing) {}
    fn plane_spot(&mut self, _seen: &Seeing) {}
}

impl Observer for () {}

/// The poses and plane-fit spots, recorded.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Record {
    pub poses: Vec<Pose>,
    pub plane_spots: Vec<Pose>,
}

impl Observer for Record {
    fn pose(&mut self, seen: &Seeing) {
        self.poses.push(seen.to_pose());
    }
    fn plane_spot(&mut self, seen: &Seeing) {
        self.plane_spots.push(seen.to_pose());
    }
}

/// The diagnostics of one camera's estimate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CameraDiagnostics {
    /// RMS distance (px) of the detected spots from their epipolar lines `F̂ᵀ x̃_j`.
    pub residual_px: f64,
    /// Angle (deg) between `F̂` and the true `F` as unit 9-vectors, sign aligned.
    pub f_error_deg: f64,
    /// σ8/σ1 of the normalised design matrix.
    pub inv_condition: f64,
}

impl CameraDiagnostics {
    /// The values in the order of the per-camera entries of [`DIAGNOSTICS`] (the table's).
    pub fn values(&self) -> [f64; DIAGNOSTICS.len() - 1] {
        [self.residual_px, self.f_error_deg, self.inv_condition]
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Diagnostics {
    pub poses_used: u32,
    /// Per camera of the rig, where its `F̂` was estimated.
    pub cameras: [Option<CameraDiagnostics>; MAX_CAMERAS],
}

/// Why a trial's calibration failed (the trial then fails as `calibration_failed`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Failed {
    /// Fewer than [`MIN_POSES`] poses seen by every camera.
    TooFewPoses,
    /// The spots of some camera collapse to one point.
    Degenerate,
    /// Fewer than [`MIN_PLANE_SPOTS`] plane-fit spots seen by camera 0, or all on one line.
    TooFewPlaneSpots,
}

impl std::fmt::Display for Failed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Failed::TooFewPoses => "fewer than 8 calibration poses are seen by every camera",
            Failed::Degenerate => "a camera's calibration spots collapse to one point",
            Failed::TooFewPlaneSpots => {
                "fewer than 3 plane-fit spots are seen by camera 0 (or they lie on one line)"
            }
        })
    }
}

/// What the laws believe after calibration: every camera (`K̂` as given, `R̂`, `Ĉ`, `Ê`, `F̂`
/// estimated), and the fitted plane (`None` with `plane = "perturb"`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Beliefs {
    pub cameras: Rig<LawCamera>,
    pub plane: Option<Plane>,
    /// `F̂₀₁` between the two cameras (`m̃1ᵀ F̂₀₁ m̃0 = 0`) from the 8-point algorithm on the
    /// poses' pixel pairs, when [`Settings::pair`] asks for it; `None` where it does not
    /// exist (the pairs collapse).
    pub f01: Option<Matrix3<f64>>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outcome {
    pub diagnostics: Diagnostics,
    pub beliefs: Result<Beliefs, Failed>,
}

/// Calibrates the rig `truth` whose intrinsics are believed as in `intrinsics` (its other
/// fields are replaced). `words(draw, j)` gives the random words of each draw.
pub fn calibrate(
    truth: &Rig<Camera>,
    intrinsics: &Rig<LawCamera>,
    surface: &Surface,
    s: &Settings,
    words: &dyn Fn(Draw, u32) -> [u32; 4],
    observer: &mut dyn Observer,
) -> Outcome {
    let mut diagnostics = Diagnostics {
        poses_used: 0,
        cameras: [None; MAX_CAMERAS],
    };
    let beliefs = beliefs(
        truth,
        intrinsics,
        surface,
        s,
        words,
        observer,
        &mut diagnostics,
    );
    Outcome {
        diagnostics,
        beliefs,
    }
}

/// The procedure itself; `diagnostics` gets what was measured before any failure.
fn beliefs(
    truth: &Rig<Camera>,
    intrinsics: &Rig<LawCamera>,
    surface: &Surface,
    s: &Settings,
    words: &dyn Fn(Draw, u32) -> [u32; 4],
    observer: &mut dyn Observer,
    diagnostics: &mut Diagnostics,
) -> Result<Beliefs, Failed> {
    let mut seen = [UNSEEN; MAX_POSES];
    let mut n = 0;
    for j in 0..s.points.min(MAX_POSES) as u32 {
        let z = cap_direction(words(Draw::Z, j), s.cone_deg);
        let z_hat = reading(&z, s.encoder_noise_rad, words(Draw::EncoderNoise, j), 0);
        let point = hit(&s.scene, surface, &z, j).map(|d| z * d);
        let noise = noise_of(s.pixel_noise_px, words(Draw::PixelNoise, j));
        let mut pixels = [None; MAX_CAMERAS];
        if let Some(p) = point {
            for (i, cam) in truth.iter().enumerate() {
                // The raw detection, undistorted with the believed coefficients: a pose
                // whose detection cannot be undistorted is not used.
                pixels[i] = cam
                    .visible(&p)
                    .and_then(|px| {
                        intrinsics[i]
                            .undistort(&(px.xy() + noise[i]).push(1.0))
                            .ok()
                    })
                    .map(|px| px.xy());
            }
        }
        let used = pixels[..truth.len()].iter().all(Option::is_some);
        if used {
            seen[n] = Seen {
                z_hat,
                pixels: pixels.map(|p| p.unwrap_or_default()),
            };
            n += 1;
        }
        observer.pose(&Seeing {
            z: &z,
            z_hat: &z_hat,
            point,
            pixels: &pixels[..truth.len()],
            used,
        });
    }
    let seen = &seen[..n];
    diagnostics.poses_used = n as u32;
    if n < MIN_POSES {
        return Err(Failed::TooFewPoses);
    }
    let laser = |j: usize| seen[j].z_hat.xy() / seen[j].z_hat.z;
    let mut cameras = *intrinsics;
    for (i, cam) in cameras.iter_mut().enumerate() {
        let est =
            eight_point::estimate(n, laser, |j| seen[j].pixels[i]).ok_or(Failed::Degenerate)?;
        let residual2 = seen
            .iter()
            .enumerate()
            .map(|(j, p)| eight_point::line_distance(&est.f, &laser(j), &p.pixels[i]).powi(2))
            .sum::<f64>()
            / n as f64;
        diagnostics.cameras[i] = Some(CameraDiagnostics {
            residual_px: residual2.sqrt(),
            f_error_deg: f_error_deg(&est.f, &truth[i]),
            inv_condition: est.inv_condition,
        });
        let e = essential::project(&(est.f * cam.k)).ok_or(Failed::Degenerate)?;
        let factors = essential::factors(&e).expect("an SVD of a 3 x 3 matrix");
        let k_inv = cam.k_inv;
        let (r, t) = essential::choose(&factors, n, |j| {
            (seen[j].z_hat, k_inv * seen[j].pixels[i].push(1.0))
        });
        let c = t * (truth[i].c.norm() * (1.0 + s.baseline_scale));
        *cam = LawCamera {
            r,
            c,
            e,
            f: est.f,
            ..*cam
        };
    }
    let plane = match s.plane_points {
        None => None,
        Some(m) => Some(
            fit_plane(&truth[0], &cameras[0], surface, s, m, words, observer)
                .ok_or(Failed::TooFewPlaneSpots)?,
        ),
    };
    let f01 = (s.pair && truth.len() == 2)
        .then(|| eight_point::estimate(n, |j| seen[j].pixels[1], |j| seen[j].pixels[0]))
        .flatten()
        .map(|e| e.f);
    Ok(Beliefs {
        cameras,
        plane,
        f01,
    })
}

/// The distance along `z` to the calibration scene for pose `j`, if the beam meets it in
/// front of the pivot.
fn hit(scene: &Scene, surface: &Surface, z: &Vector3<f64>, j: u32) -> Option<f64> {
    match scene {
        Scene::Planes { base, depths } => {
            let depth = depths[j as usize % depths.len()];
            let d = (base.distance + depth) / base.normal.dot(z);
            (d > 0.0 && d.is_finite()).then_some(d)
        }
        Scene::Surface => surface.intersect(z, 0.0),
    }
}

fn reading(z: &Vector3<f64>, sigma: f64, w: [u32; 4], half: usize) -> Vector3<f64> {
    if sigma == 0.0 {
        return *z;
    }
    let (a, b) = normal_pair(w[2 * half], w[2 * half + 1]);
    encoder_reading(z, sigma, a, b)
}

/// The detection noise of one pose in each camera (px).
/// The angle between an estimated F̂ and camera `truth`'s F, both taken to normalised image
/// coordinates (F̂K against E = FK, with the true K). In pixels the angle between two F's as
/// 9-vectors weights their entries by the pixel coordinates they multiply (hundreds in the
/// third column), so the same geometric error reads differently in two mirrored cameras (one
/// measured 3-4 times the other's on the paper rig, at equal residuals); normalised
/// coordinates are the same in both.
fn f_error_deg(f_hat: &Matrix3<f64>, truth: &Camera) -> f64 {
    eight_point::angle_deg(&(f_hat * truth.k), &truth.essential())
}

fn noise_of(sigma: f64, w: [u32; 4]) -> [Vector2<f64>; MAX_CAMERAS] {
    if sigma == 0.0 {
        return [Vector2::zeros(); MAX_CAMERAS];
    }
    let (a, b) = normal_pair(w[0], w[1]);
    let (c, d) = normal_pair(w[2], w[3]);
    [Vector2::new(a, b) * sigma, Vector2::new(c, d) * sigma]
}

/// The least-squares plane (orthogonal distances) through `m` spots on the true surface at
/// rest, each detected in camera 0 and triangulated with the calibrated camera 0 and the
/// encoder's reading; `None` when fewer than 3 are seen or they lie on one line.
fn fit_plane(
    truth: &Camera,
    believed: &LawCamera,
    surface: &Surface,
    s: &Settings,
    m: usize,
    words: &dyn Fn(Draw, u32) -> [u32; 4],
    observer: &mut dyn Observer,
) -> Option<Plane> {
    let (mut count, mut sum, mut outer) = (0usize, Vector3::zeros(), Matrix3::zeros());
    for j in 0..m.min(MAX_POSES) as u32 {
        let z = cap_direction(words(Draw::PlaneZ, j), s.cone_deg);
        let w = words(Draw::PlaneNoise, j);
        let z_hat = reading(&z, s.encoder_noise_rad, w, 1);
        let point = surface.intersect(&z, 0.0).map(|d| z * d);
        let noise = noise_of(s.pixel_noise_px, w)[0];
        let pixel = point
            .and_then(|p| truth.visible(&p))
            .and_then(|px| believed.undistort(&(px.xy() + noise).push(1.0)).ok())
            .map(|px| px.xy());
        observer.plane_spot(&Seeing {
            z: &z,
            z_hat: &z_hat,
            point,
            pixels: &[pixel],
            used: pixel.is_some(),
        });
        let Some(px) = pixel else { continue };
        let ray = believed.r * (believed.k_inv * px.push(1.0));
        let Some((q, _, _)) = essential::midpoint(&z_hat, &believed.c, &ray) else {
            continue;
        };
        count += 1;
        sum += q;
        outer += q * q.transpose();
    }
    if count < MIN_PLANE_SPOTS {
        return None;
    }
    let centroid = sum / count as f64;
    let scatter = outer / count as f64 - centroid * centroid.transpose();
    let eig = scatter.symmetric_eigen();
    let mut order = [0, 1, 2];
    order.sort_by(|a, b| eig.eigenvalues[*a].total_cmp(&eig.eigenvalues[*b]));
    // Spots on one line leave two directions without spread: no plane.
    let (mid, high) = (eig.eigenvalues[order[1]], eig.eigenvalues[order[2]]);
    if !(mid > 1e-12 * high) {
        return None;
    }
    let mut normal: Vector3<f64> = eig.eigenvectors.column(order[0]).into();
    if normal.dot(&centroid) < 0.0 {
        normal = -normal;
    }
    Some(Plane {
        normal,
        distance: normal.dot(&centroid),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::cpu::laws::{LawInput, omega};
    use crate::cpu::rng::NoiseKey;
    use crate::cpu::surface::Shape;
    use crate::model::Law;
    use crate::param::key_words_in;

    fn camera(center: [f64; 3]) -> Camera {
        crate::cpu::camera::paper_rig_camera(center)
    }

    fn rig() -> Rig<Camera> {
        Rig::from_slice(&[camera([8.0, -5.0, 0.0]), camera([-8.0, -5.0, 0.0])])
    }

    fn tilted() -> Plane {
        Plane {
            normal: Vector3::new(-(0.3f64).sin(), 0.0, (0.3f64).cos()),
            distance: 30.0 * (0.3f64).cos(),
        }
    }

    fn settings(depths: &[f64]) -> Settings<'_> {
        Settings {
            points: 24,
            cone_deg: 15.0,
            scene: Scene::Planes {
                base: tilted(),
                depths,
            },
            pixel_noise_px: 0.0,
            encoder_noise_rad: 0.0,
            baseline_scale: 0.0,
            plane_points: Some(12),
            pair: true,
        }
    }

    fn run(s: &Settings, trial: u32) -> Outcome {
        let truth = rig();
        let exact = Rig::from_fn(2, |i| LawCamera::from_camera(&truth[i]));
        let surface = Surface::at_rest(Shape::Plane(tilted()));
        let noise = NoiseKey { seed: 5, trial };
        let words = |d: Draw, j| key_words_in(noise, crate::param::key_stream(d.name()), j);
        calibrate(&truth, &exact, &surface, s, &words, &mut ())
    }

    #[test]
    fn noise_free_calibration_recovers_the_rig_and_the_plane() {
        let depths = [-5.0, 0.0, 5.0];
        for trial in 0..10 {
            let out = run(&settings(&depths), trial);
            let b = out.beliefs.unwrap();
            assert_eq!(out.diagnostics.poses_used, 24);
            for (i, cam) in rig().iter().enumerate() {
                let d = out.diagnostics.cameras[i].unwrap();
                assert!(d.f_error_deg < 1e-6, "{d:?}");
                assert!(d.residual_px < 1e-6, "{d:?}");
                assert!(d.inv_condition > 1e-3, "{d:?}");
                assert!((b.cameras[i].r - cam.r).norm() < 1e-9);
                assert!((b.cameras[i].c - cam.c).norm() < 1e-9);
                assert!(eight_point::angle_deg(&b.cameras[i].e, &cam.essential()) < 1e-6);
            }
            let plane = b.plane.unwrap();
            assert!((plane.normal - tilted().normal).norm() < 1e-9);
            assert!((plane.distance - tilted().distance).abs() < 1e-9);
            // F̂₀₁ from the pairs is the true F₀₁ (docs/model.md's formula).
            let t = rig();
            let truth = crate::cpu::stereo::StereoPair::of_cameras(
                &t[0].k, &t[0].r, &t[0].c, &t[1].k, &t[1].r, &t[1].c,
            )
            .unwrap();
            assert!(eight_point::angle_deg(&b.f01.unwrap(), &truth.f) < 1e-6);
        }
        // Only when asked for.
        let s = Settings {
            pair: false,
            ..settings(&depths)
        };
        assert_eq!(run(&s, 0).beliefs.unwrap().f01, None);
    }

    /// The F error is the same for mirror-image cameras given mirror-image errors: camera 1 is
    /// camera 0 mirrored in x = 0, its F is -M F₀ P (M = diag(-1, 1, 1), P the pixel mirror
    /// u → 640 - u), and so is its perturbed estimate. In pixels the angles differed.
    #[test]
    fn the_f_error_is_the_same_in_mirrored_cameras() {
        let cams = rig();
        let m = Matrix3::from_diagonal(&Vector3::new(-1.0, 1.0, 1.0));
        let p = Matrix3::new(-1.0, 0.0, 640.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0);
        let f0 = cams[0].fundamental();
        let mirrored = -m * f0 * p;
        // The rig is mirror-symmetric: the mirrored F is camera 1's.
        assert!(eight_point::angle_deg(&mirrored, &cams[1].fundamental()) < 1e-9);
        let delta = Matrix3::new(1.0, -2.0, 0.5, 0.3, 1.5, -1.0, 2.0, 0.7, -0.4) * 1e-3 * f0.norm();
        let e0 = f_error_deg(&(f0 + delta), &cams[0]);
        let e1 = f_error_deg(&(-m * (f0 + delta) * p), &cams[1]);
        assert!(e0 > 1e-3 && (e0 - e1).abs() < 1e-9 * e0, "{e0} {e1}");
        // In pixels they are not.
        let pixels = |f: &Matrix3<f64>, c: &Camera| eight_point::angle_deg(f, &c.fundamental());
        let (p0, p1) = (
            pixels(&(f0 + delta), &cams[0]),
            pixels(&(-m * (f0 + delta) * p), &cams[1]),
        );
        assert!((p0 - p1).abs() > 0.1 * p0, "{p0} {p1}");
    }

    #[test]
    fn noisy_calibration_errs_and_says_so() {
        let depths = [-5.0, 0.0, 5.0];
        let s = Settings {
            pixel_noise_px: 0.5,
            ..settings(&depths)
        };
        let out = run(&s, 0);
        let d = out.diagnostics.cameras[0].unwrap();
        // The residual of 24 spots with 0.5 px of noise per axis is of the order of the noise.
        assert!(d.residual_px > 0.05 && d.residual_px < 1.5, "{d:?}");
        assert!(d.f_error_deg > 1e-4, "{d:?}");
        assert!(out.beliefs.is_ok());
    }

    #[test]
    fn a_global_scale_error_cancels_in_the_standard_law_with_a_fitted_plane() {
        let depths = [-5.0, 0.0, 5.0];
        let s = Settings {
            pixel_noise_px: 0.3,
            ..settings(&depths)
        };
        let scaled = Settings {
            baseline_scale: 0.2,
            ..s
        };
        let (a, b) = (
            run(&s, 3).beliefs.unwrap(),
            run(&scaled, 3).beliefs.unwrap(),
        );
        // Ĉ and the fitted plane scale together ...
        assert!((b.cameras[0].c - a.cameras[0].c * 1.2).norm() < 1e-9);
        let (pa, pb) = (a.plane.unwrap(), b.plane.unwrap());
        assert!((pb.distance - 1.2 * pa.distance).abs() < 1e-9);
        assert!((pb.normal - pa.normal).norm() < 1e-9);
        // ... so d̂/Ẑ, and with it the standard and alternate laws, do not change.
        let est = |b: &Beliefs| crate::cpu::laws::Estimate {
            cameras: b.cameras,
            plane: b.plane.unwrap(),
        };
        let (ea, eb) = (est(&a), est(&b));
        for law in [Law::Standard, Law::Alternate] {
            let input = |e| LawInput {
                z_hat: Vector3::new(0.02, -0.01, 1.0).normalize(),
                measured: [Vector3::new(300.0, 250.0, 1.0); 2],
                pd_dot: [Vector3::new(40.0, -30.0, 0.0); 2],
                target: [Vector3::new(320.0, 240.0, 1.0); 2],
                estimate: e,
            };
            let (wa, wb) = (
                omega(law, &input(&ea)).unwrap(),
                omega(law, &input(&eb)).unwrap(),
            );
            assert!((wa - wb).norm() < 1e-9 * wa.norm(), "{law}");
        }
    }

    #[test]
    fn near_planar_scenes_run_and_report_a_small_inverse_condition() {
        let near = [0.0, 1e-4];
        let out = run(&settings(&near), 0);
        let d = out.diagnostics.cameras[0].unwrap();
        let good = run(&settings(&[-5.0, 0.0, 5.0]), 0).diagnostics.cameras[0].unwrap();
        assert!(
            d.inv_condition < 1e-4 * good.inv_condition,
            "{d:?} {good:?}"
        );
    }

    #[test]
    fn too_few_poses_or_plane_spots_fail() {
        // Depth -1000 puts the plane behind the pivot: half the poses miss it.
        let depths = [-1000.0, 0.0];
        let s = Settings {
            points: 14,
            ..settings(&depths)
        };
        let out = run(&s, 0);
        assert_eq!(out.diagnostics.poses_used, 7);
        assert_eq!(out.beliefs, Err(Failed::TooFewPoses));
        assert!(out.diagnostics.cameras.iter().all(Option::is_none));
        let depths = [-5.0, 5.0];
        let s = Settings {
            plane_points: Some(2),
            ..settings(&depths)
        };
        let out = run(&s, 0);
        assert_eq!(out.beliefs, Err(Failed::TooFewPlaneSpots));
        // F was estimated: its diagnostics are reported.
        assert!(out.diagnostics.cameras[1].is_some());
    }

    #[test]
    fn the_record_holds_every_pose() {
        let depths = [-1000.0, 0.0];
        let truth = rig();
        let exact = Rig::from_fn(2, |i| LawCamera::from_camera(&truth[i]));
        let surface = Surface::at_rest(Shape::Plane(tilted()));
        let noise = NoiseKey { seed: 5, trial: 0 };
        let words = |d: Draw, j| key_words_in(noise, crate::param::key_stream(d.name()), j);
        let mut record = Record::default();
        let s = Settings {
            points: 20,
            ..settings(&depths)
        };
        calibrate(&truth, &exact, &surface, &s, &words, &mut record);
        assert_eq!(record.poses.len(), 20);
        assert_eq!(record.poses.iter().filter(|p| p.used).count(), 10);
        assert!(record.poses.iter().step_by(2).all(|p| p.point.is_none()));
        assert_eq!(record.plane_spots.len(), 12);
    }

    #[test]
    fn diagnostic_columns_are_named_once() {
        let names = diagnostic_columns(2);
        assert_eq!(names.len(), 7);
        for n in &names {
            assert!(diagnostic(n).is_some(), "{n}");
        }
        assert_eq!(names[2], "calibration.f_error_deg[0]");
        assert!(diagnostic("calibration.points").is_none());
        assert!(diagnostic("calibration.residual_px").is_none());
        assert!(diagnostic("calibration.residual_px[2]").is_none());
        // `values` follows the table's order of the per-camera columns.
        let d = CameraDiagnostics {
            residual_px: 1.0,
            f_error_deg: 2.0,
            inv_condition: 3.0,
        };
        let named: Vec<&str> = DIAGNOSTICS[1..].iter().map(|c| c.name).collect();
        assert_eq!(named, ["residual_px", "f_error_deg", "inv_condition"]);
        assert_eq!(d.values(), [1.0, 2.0, 3.0]);
    }
}
