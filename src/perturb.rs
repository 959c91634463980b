//! What the controller believes, versus the true rig (`[perturb]`): each camera rotated about
//! a random axis, moved in a random direction, its focal length scaled and its principal point
//! shifted; the scene plane tilted about a random axis and its distance scaled.

use crate::config::PerturbConfig;
use crate::cpu::camera::{Camera, Distortion, intrinsics_inverse};
use crate::cpu::laws::LawCamera;
use crate::cpu::mirror::{Rotation, perpendicular_basis, rotate};
use crate::cpu::surface::Plane;
use crate::keys::Key;
use crate::param::unit_interval;
use crate::sampler::{Aux, Sampler};
use nalgebra::{Matrix3, Vector2, Vector3};
use std::f64::consts::TAU;

/// A direction uniform on the unit sphere.
pub fn sphere_direction(w: [u32; 4]) -> Vector3<f64> {
    let z = 2.0 * unit_interval(w[0], w[1]) - 1.0;
    let phi = TAU * unit_interval(w[2], w[3]);
    let r = (1.0 - z * z).max(0.0).sqrt();
    Vector3::new(r * phi.cos(), r * phi.sin(), z)
}

/// A belief that no camera model can hold.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PerturbError {
    /// The drawn focal scale of camera `camera` makes its focal length non-positive.
    #[error("`{}` makes a focal length non-positive", crate::sampler::per_camera_name(Key::FocalScale, *camera))]
    FocalLength { camera: usize },
}

impl PerturbError {
    /// The key (table column) whose draw made the belief impossible.
    pub fn key(&self) -> String {
        match self {
            PerturbError::FocalLength { camera } => {
                crate::sampler::per_camera_name(Key::FocalScale, *camera)
            }
        }
    }
}

/// The law's view of camera `i`. Fails where a draw made a focal length non-positive.
pub fn camera(
    cam: &Camera,
    i: usize,
    p: &PerturbConfig,
    s: &mut Sampler,
) -> Result<LawCamera, PerturbError> {
    let angle = s
        .per_camera(Key::CameraRotationDeg, i, &p.camera_rotation_deg)
        .to_radians();
    // A zero angle is the identity whatever the (unit) axis: the axis is not drawn.
    let rot = if angle == 0.0 {
        Rotation::IDENTITY
    } else {
        Rotation::of(&(sphere_direction(s.words(Aux::RotationAxis(i), 0)) * angle))
    };
    let r = Matrix3::from_columns(&[
        rot.apply(&cam.r.column(0).into()),
        rot.apply(&cam.r.column(1).into()),
        rot.apply(&cam.r.column(2).into()),
    ]);
    let shift = s.per_camera(Key::CameraCenterMm, i, &p.camera_center_mm);
    // A zero shift or offset moves nothing, and its direction (sines, cosines, a square root)
    // is not drawn: x + 0·d is x unless x is −0.0, whose result takes the sign of d.
    let c = if shift == 0.0 && !has_negative_zero(cam.c.iter()) {
        cam.c
    } else {
        cam.c + sphere_direction(s.words(Aux::CenterDirection(i), 0)) * shift
    };
    let scale = 1.0 + s.per_camera(Key::FocalScale, i, &p.focal_scale);
    let offset = s.per_camera(Key::PrincipalPointPx, i, &p.principal_point_px);
    let mut k = cam.k;
    k[(0, 0)] *= scale;
    k[(1, 1)] *= scale;
    if offset != 0.0 || has_negative_zero([k[(0, 2)], k[(1, 2)]].iter()) {
        let u = image_direction(s.words(Aux::PrincipalPointDirection(i), 0));
        k[(0, 2)] += offset * u.x;
        k[(1, 2)] += offset * u.y;
    }
    if !(k[(0, 0)] > 0.0 && k[(1, 1)] > 0.0) {
        return Err(PerturbError::FocalLength { camera: i });
    }
    let e = c.cross_matrix() * r;
    let k_inv = intrinsics_inverse(&k);
    Ok(LawCamera {
        k,
        k_inv,
        r,
        c,
        e,
        f: e * k_inv,
        distortion: believed_distortion(&cam.distortion, i, p, s),
    })
}

/// `D̂ = D + δ`, δ drawn from `perturb.distortion_*` for camera `i`.
fn believed_distortion(d: &Distortion, i: usize, p: &PerturbConfig, s: &mut Sampler) -> Distortion {
    let mut error = |key, param| s.per_camera(key, i, param);
    let delta = [
        error(Key::DistortionK1, &p.distortion_k1),
        error(Key::DistortionK2, &p.distortion_k2),
        error(Key::DistortionP1, &p.distortion_p1),
        error(Key::DistortionP2, &p.distortion_p2),
        error(Key::DistortionK3, &p.distortion_k3),
    ];
    if delta.iter().all(|x| *x == 0.0) {
        return *d;
    }
    let c = d.coefficients();
    Distortion::from_coefficients(std::array::from_fn(|j| c[j] + delta[j]))
}

/// Whether any of `xs` is −0.0.
fn has_negative_zero<'a>(mut xs: impl Iterator<Item = &'a f64>) -> bool {
    xs.any(|x| *x == 0.0 && x.is_sign_negative())
}

/// A uniformly random unit image direction (cos φ, sin φ), φ = 2π U from words 0 and 1: the
/// direction of a principal-point offset and of a given-target offset.
pub fn image_direction(w: [u32; 4]) -> Vector2<f64> {
    let phi = TAU * unit_interval(w[0], w[1]);
    Vector2::new(phi.cos(), phi.sin())
}

/// The law's plane: the true one with its normal tilted by `normal_deg` about a random axis
/// perpendicular to it, and its distance scaled by `1 + distance_scale`.
pub fn plane(truth: &Plane, p: &PerturbConfig, s: &mut Sampler) -> Plane {
    let tilt = s.value(Key::NormalDeg, &p.normal_deg).to_radians();
    // No tilt rotates by the zero vector whatever the axis (a unit vector, finite): the
    // axis is not drawn.
    let rotated = if tilt == 0.0 {
        truth.normal
    } else {
        let w = s.words(Aux::NormalAxis, 0);
        let phi = TAU * unit_interval(w[0], w[1]);
        let (a, b) = perpendicular_basis(&truth.normal);
        let axis = a * phi.cos() + b * phi.sin();
        rotate(&truth.normal, &(axis * tilt))
    };
    Plane {
        normal: rotated.normalize(),
        distance: truth.distance * (1.0 + s.value(Key::DistanceScale, &p.distance_scale)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cpu::camera::{intrinsics, look_at_rotation};
    use crate::cpu::rng::NoiseKey;
    use crate::param::{Param, PerCamera};
    use crate::sampler::DrawPlan;

    fn cam() -> Camera {
        let c = Vector3::new(8.0, -5.0, 0.0);
        let r = look_at_rotation(c, Vector3::new(0.0, 0.0, 30.0), Vector3::y()).unwrap();
        Camera::new(intrinsics(800.0, 800.0, 320.0, 240.0), r, c, 640.0, 480.0).unwrap()
    }

    fn config(rot: f64, center: f64, focal: f64, pp: f64, normal: f64, dist: f64) -> PerturbConfig {
        PerturbConfig {
            camera_rotation_deg: PerCamera::All(Param::Fixed(rot)),
            camera_center_mm: PerCamera::All(Param::Fixed(center)),
            focal_scale: PerCamera::All(Param::Fixed(focal)),
            principal_point_px: PerCamera::All(Param::Fixed(pp)),
            normal_deg: Param::Fixed(normal),
            distance_scale: Param::Fixed(dist),
            ..PerturbConfig::default()
        }
    }

    #[test]
    fn distortion_errors_add_to_the_true_coefficients_of_their_camera() {
        let truth =
            cam().with_distortion(Distortion::from_coefficients([-0.3, 0.1, 0.0, 0.0, 0.0]));
        let p = PerturbConfig {
            distortion_k1: PerCamera::Each(vec![Param::Fixed(0.05), Param::Fixed(-0.02)]),
            distortion_p2: PerCamera::All(Param::Fixed(1e-3)),
            ..PerturbConfig::default()
        };
        let plan = DrawPlan::unrecorded();
        let mut s = Sampler::new(NoiseKey { seed: 1, trial: 0 }, &plan, &mut []);
        let law0 = camera(&truth, 0, &p, &mut s).unwrap();
        let law1 = camera(&truth, 1, &p, &mut s).unwrap();
        assert_eq!(
            law0.distortion.coefficients(),
            [-0.3 + 0.05, 0.1, 0.0, 1e-3, 0.0]
        );
        assert_eq!(
            law1.distortion.coefficients(),
            [-0.3 - 0.02, 0.1, 0.0, 1e-3, 0.0]
        );
        // Nothing else about the camera is believed wrongly.
        assert_eq!((law0.k, law0.r, law0.c), (truth.k, truth.r, truth.c));
    }

    #[test]
    fn zero_perturbation_is_the_truth() {
        let plan = DrawPlan::unrecorded();
        let mut s = Sampler::new(NoiseKey { seed: 1, trial: 0 }, &plan, &mut []);
        let law = camera(&cam(), 0, &PerturbConfig::default(), &mut s).unwrap();
        assert_eq!(law, LawCamera::from_camera(&cam()));
    }

    #[test]
    fn each_error_has_its_drawn_size() {
        let truth = cam();
        for trial in 0..20 {
            let plan = DrawPlan::unrecorded();
            let mut s = Sampler::new(NoiseKey { seed: 1, trial }, &plan, &mut []);
            let law = camera(&truth, 1, &config(5.0, 0.5, 0.02, 3.0, 0.0, 0.0), &mut s).unwrap();
            let angle = ((law.r * truth.r.transpose()).trace() - 1.0) / 2.0;
            assert!((angle.acos().to_degrees() - 5.0).abs() < 1e-9);
            assert!(((law.c - truth.c).norm() - 0.5).abs() < 1e-12);
            assert!((law.k[(0, 0)] - 816.0).abs() < 1e-9 && (law.k[(1, 1)] - 816.0).abs() < 1e-9);
            let pp = nalgebra::Vector2::new(law.k[(0, 2)] - 320.0, law.k[(1, 2)] - 240.0);
            assert!((pp.norm() - 3.0).abs() < 1e-9);
            assert!((law.e - law.c.cross_matrix() * law.r).norm() < 1e-12);
        }
    }

    /// The perturbation as written before zero sizes skipped their directions: every
    /// direction drawn, every axis rotated on its own. `guard = false` is the shortcut without
    /// its −0.0 guard, which the test shows would differ.
    fn camera_in_full(cam: &Camera, p: &PerturbConfig, s: &mut Sampler, guard: bool) -> LawCamera {
        let angle = s
            .per_camera(Key::CameraRotationDeg, 0, &p.camera_rotation_deg)
            .to_radians();
        let rot = sphere_direction(s.words(Aux::RotationAxis(0), 0)) * angle;
        let r = Matrix3::from_columns(&[0, 1, 2].map(|j| rotate(&cam.r.column(j).into(), &rot)));
        let shift = s.per_camera(Key::CameraCenterMm, 0, &p.camera_center_mm);
        let c = if !guard && shift == 0.0 {
            cam.c
        } else {
            cam.c + sphere_direction(s.words(Aux::CenterDirection(0), 0)) * shift
        };
        let scale = 1.0 + s.per_camera(Key::FocalScale, 0, &p.focal_scale);
        let offset = s.per_camera(Key::PrincipalPointPx, 0, &p.principal_point_px);
        let u = image_direction(s.words(Aux::PrincipalPointDirection(0), 0));
        let mut k = cam.k;
        k[(0, 0)] *= scale;
        k[(1, 1)] *= scale;
        k[(0, 2)] += offset * u.x;
        k[(1, 2)] += offset * u.y;
        let e = c.cross_matrix() * r;
        let k_inv = intrinsics_inverse(&k);
        LawCamera {
            k,
            k_inv,
            r,
            c,
            e,
            f: e * k_inv,
            distortion: cam.distortion,
        }
    }

    fn bits(l: &LawCamera) -> Vec<u64> {
        [l.k, l.k_inv, l.r, l.e, l.f]
            .iter()
            .flat_map(|m| m.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
            .chain(l.c.iter().map(|x| x.to_bits()))
            .collect()
    }

    #[test]
    fn skipped_directions_leave_every_bit_as_drawn_in_full() {
        // A centre with −0.0 components: x + 0·d takes d's sign there.
        let truth = {
            let c = Vector3::new(-0.0, -5.0, -0.0);
            let r = look_at_rotation(c, Vector3::new(0.0, 0.0, 30.0), Vector3::y()).unwrap();
            Camera::new(intrinsics(800.0, 800.0, 320.0, 240.0), r, c, 640.0, 480.0).unwrap()
        };
        let configs = [
            config(1.0, 0.0, 0.0, 0.0, 0.0, 0.0),
            config(0.0, 0.5, 0.01, 2.0, 0.0, 0.0),
            config(0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
            config(2.0, 0.3, 0.0, 0.0, 0.0, 0.0),
        ];
        let mut unguarded_differs = false;
        for (n, p) in configs.iter().enumerate() {
            for trial in 0..64 {
                let plan = DrawPlan::unrecorded();
                let key = NoiseKey { seed: 3, trial };
                let got = camera(&truth, 0, p, &mut Sampler::new(key, &plan, &mut [])).unwrap();
                let full = camera_in_full(&truth, p, &mut Sampler::new(key, &plan, &mut []), true);
                assert_eq!(bits(&got), bits(&full), "config {n}, trial {trial}");
                let unguarded =
                    camera_in_full(&truth, p, &mut Sampler::new(key, &plan, &mut []), false);
                unguarded_differs |= bits(&unguarded) != bits(&full);
            }
        }
        assert!(unguarded_differs, "the −0.0 guard is needed for some trial");
    }

    #[test]
    fn an_untilted_plane_is_the_truth_renormalised() {
        let truth = Plane {
            normal: Vector3::new(0.1, 0.2, 1.0).normalize(),
            distance: 30.0,
        };
        for trial in 0..16 {
            let plan = DrawPlan::unrecorded();
            let mut s = Sampler::new(NoiseKey { seed: 4, trial }, &plan, &mut []);
            let est = plane(&truth, &config(0.0, 0.0, 0.0, 0.0, 0.0, 0.0), &mut s);
            // In full: the axis drawn and the normal rotated by the zero vector.
            let w = s.words(Aux::NormalAxis, 0);
            let phi = TAU * unit_interval(w[0], w[1]);
            let (a, b) = perpendicular_basis(&truth.normal);
            let axis = a * phi.cos() + b * phi.sin();
            let full = rotate(&truth.normal, &(axis * 0.0)).normalize();
            assert_eq!(est.normal.map(f64::to_bits), full.map(f64::to_bits));
            assert_eq!(est.distance.to_bits(), truth.distance.to_bits());
        }
    }

    #[test]
    fn plane_tilt_and_scale() {
        let truth = Plane {
            normal: Vector3::new(0.1, 0.2, 1.0).normalize(),
            distance: 30.0,
        };
        let plan = DrawPlan::unrecorded();
        let mut s = Sampler::new(NoiseKey { seed: 4, trial: 2 }, &plan, &mut []);
        let est = plane(&truth, &config(0.0, 0.0, 0.0, 0.0, 3.0, -0.1), &mut s);
        assert!((est.normal.dot(&truth.normal).acos().to_degrees() - 3.0).abs() < 1e-9);
        assert!((est.distance - 27.0).abs() < 1e-12);
    }

    #[test]
    fn sphere_directions_are_uniform() {
        let n = 20_000;
        let mean: Vector3<f64> = (0..n)
            .map(|j| {
                sphere_direction(crate::param::key_words(
                    NoiseKey { seed: 2, trial: 0 },
                    "d",
                    j,
                ))
            })
            .sum::<Vector3<f64>>()
            / f64::from(n);
        // Each component has variance 1/3: the standard error of the mean is 0.004.
        assert!(mean.norm() < 0.02, "{mean}");
    }

    #[test]
    fn non_positive_focal_is_reported() {
        let plan = DrawPlan::unrecorded();
        let mut s = Sampler::new(NoiseKey { seed: 1, trial: 0 }, &plan, &mut []);
        let err = camera(&cam(), 1, &config(0.0, 0.0, -1.5, 0.0, 0.0, 0.0), &mut s).unwrap_err();
        assert_eq!(err, PerturbError::FocalLength { camera: 1 });
        assert_eq!(err.key(), "perturb.focal_scale[1]");
    }
}
