//! What the controller believes, versus the true rig (`[perturb]`): each camera rotated about
//! a random axis, moved in a random direction, its focal length scaled and its principal point
//! shifted; the scene plane tilted about a random axis and its distance scaled.

use crate::config::PerturbConfig;
use crate::cpu::camera::{Camera, intrinsics_inverse};
use crate::cpu::laws::LawCamera;
use crate::cpu::mirror::{perpendicular_basis, rotate};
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

/// The law's view of camera `i`. Fails with the key whose draw made a focal length
/// non-positive.
pub fn camera(
    cam: &Camera,
    i: usize,
    p: &PerturbConfig,
    s: &mut Sampler,
) -> Result<LawCamera, String> {
    let angle = s
        .per_camera(Key::CameraRotationDeg, i, &p.camera_rotation_deg)
        .to_radians();
    let axis = sphere_direction(s.words(Aux::RotationAxis(i), 0));
    let rot = axis * angle;
    let r = Matrix3::from_columns(&[
        rotate(&cam.r.column(0).into(), &rot),
        rotate(&cam.r.column(1).into(), &rot),
        rotate(&cam.r.column(2).into(), &rot),
    ]);
    let shift = s.per_camera(Key::CameraCenterMm, i, &p.camera_center_mm);
    let c = cam.c + sphere_direction(s.words(Aux::CenterDirection(i), 0)) * shift;
    let scale = 1.0 + s.per_camera(Key::FocalScale, i, &p.focal_scale);
    let offset = s.per_camera(Key::PrincipalPointPx, i, &p.principal_point_px);
    let u = image_direction(s.words(Aux::PrincipalPointDirection(i), 0));
    let mut k = cam.k;
    k[(0, 0)] *= scale;
    k[(1, 1)] *= scale;
    k[(0, 2)] += offset * u.x;
    k[(1, 2)] += offset * u.y;
    if !(k[(0, 0)] > 0.0 && k[(1, 1)] > 0.0) {
        return Err(crate::sampler::per_camera_name(Key::FocalScale, i));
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
    })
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
    let w = s.words(Aux::NormalAxis, 0);
    let phi = TAU * unit_interval(w[0], w[1]);
    let (a, b) = perpendicular_basis(&truth.normal);
    let axis = a * phi.cos() + b * phi.sin();
    Plane {
        normal: rotate(&truth.normal, &(axis * tilt)).normalize(),
        distance: truth.distance * (1.0 + s.value(Key::DistanceScale, &p.distance_scale)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cpu::camera::{intrinsics, look_at_rotation};
    use crate::cpu::rng::NoiseKey;
    use crate::param::Param;
    use crate::sampler::DrawPlan;

    fn cam() -> Camera {
        let c = Vector3::new(8.0, -5.0, 0.0);
        let r = look_at_rotation(c, Vector3::new(0.0, 0.0, 30.0), Vector3::y()).unwrap();
        Camera::new(intrinsics(800.0, 800.0, 320.0, 240.0), r, c, 640.0, 480.0).unwrap()
    }

    fn config(rot: f64, center: f64, focal: f64, pp: f64, normal: f64, dist: f64) -> PerturbConfig {
        PerturbConfig {
            camera_rotation_deg: Param::Fixed(rot),
            camera_center_mm: Param::Fixed(center),
            focal_scale: Param::Fixed(focal),
            principal_point_px: Param::Fixed(pp),
            normal_deg: Param::Fixed(normal),
            distance_scale: Param::Fixed(dist),
        }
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
        assert_eq!(err, "perturb.focal_scale[1]");
    }
}
