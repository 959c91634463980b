//! The six control laws of docs/model.md, each a small function from (measurements, estimates,
//! desired image velocity) to the mirror rate ω. Equation numbers are the paper's.
//!
//! Inputs are homogeneous pixels `m̃ = (u, v, 1)` and desired pixel velocities
//! `ṗ_d = (u̇, v̇, 0)`; everything the law knows about the rig is in [`Estimate`].

use super::camera::{Camera, Distortion, UndistortError, undistort_pixel};
use super::mirror::omega_from_beam_velocity;
use super::rig::Rig;
use super::surface::Plane;
use crate::model::Law;
use nalgebra::{Matrix2, Matrix2x3, Matrix3, Vector2, Vector3};

/// What a law believes about one camera, with the matrices it derives from it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LawCamera {
    pub k: Matrix3<f64>,
    pub k_inv: Matrix3<f64>,
    /// `R̂ = 0R̂_c`, camera axes as columns.
    pub r: Matrix3<f64>,
    /// `Ĉ`, in R0.
    pub c: Vector3<f64>,
    /// `Ê = [Ĉ]x R̂`.
    pub e: Matrix3<f64>,
    /// `F̂ = Ê K̂⁻¹`.
    pub f: Matrix3<f64>,
    /// `D̂`, the believed lens distortion.
    pub distortion: Distortion,
}

impl LawCamera {
    pub fn from_camera(cam: &Camera) -> Self {
        Self {
            k: cam.k,
            k_inv: cam.k_inv,
            r: cam.r,
            c: cam.c,
            e: cam.essential(),
            f: cam.fundamental(),
            distortion: cam.distortion,
        }
    }

    /// The ideal pixel the law believes the raw pixel `m` shows: `K̂ undistort_D̂(K̂⁻¹ m)`.
    pub fn undistort(&self, m: &Vector3<f64>) -> Result<Vector3<f64>, UndistortError> {
        undistort_pixel(&self.k, &self.k_inv, &self.distortion, m)
    }
}

/// The controller's model of the rig: its cameras and the plane it assumes for the scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    pub cameras: Rig<LawCamera>,
    pub plane: Plane,
}

/// What a law reads at one step.
#[derive(Clone, Copy, Debug)]
pub struct LawInput<'a> {
    /// Encoder reading of the beam, `ẑ`.
    pub z_hat: Vector3<f64>,
    /// Measured homogeneous pixel per camera (as delayed by the sensor).
    pub measured: [Vector3<f64>; 2],
    /// Desired pixel velocity per camera, `ṗ_d = -λ e + ṗ*` (11), (12).
    pub pd_dot: [Vector3<f64>; 2],
    /// The target per camera as the law is given it (homogeneous pixel, undistorted with the
    /// belief), `p̃*`: the interaction matrix at the desired position reads it.
    pub target: [Vector3<f64>; 2],
    pub estimate: &'a Estimate,
}

/// The law could not produce a rate: the two epipolar planes of the trifocal law coincide.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Singular;

/// `|c| / (|h_0| |h_1|)` below which the trifocal law is singular.
pub const TRIFOCAL_SINGULAR: f64 = 1e-9;

/// ω of `law` for one step. The result may be non-finite; the caller checks.
pub fn omega(law: Law, input: &LawInput) -> Result<Vector3<f64>, Singular> {
    let est = input.estimate;
    let (z, m, pd) = (&input.z_hat, &input.measured[0], &input.pd_dot[0]);
    let cam0 = &est.cameras[0];
    Ok(match law {
        Law::Standard => standard(z, m, pd, cam0, &est.plane),
        Law::StandardDesired => standard_desired(z, &input.target[0], pd, cam0, &est.plane),
        Law::StandardMean => standard_mean(z, m, &input.target[0], pd, cam0, &est.plane),
        Law::Alternate => alternate(z, m, pd, cam0, &est.plane),
        Law::Epipolar => epipolar(z, m, pd, cam0),
        Law::EpipolarPrinted => epipolar_printed(z, m, pd, cam0),
        Law::Trifocal | Law::TrifocalPrinted => {
            let printed_sign = law == Law::TrifocalPrinted;
            let cam1 = &est.cameras[1];
            trifocal(
                [&cam0.f, &cam1.f],
                &input.measured,
                &input.pd_dot,
                printed_sign,
            )?
        }
    })
}

/// Depth quantities from the estimated plane: `d̂ = δ̂ / (n̂·ẑ)` and
/// `Ẑ = (R̂ᵀ (d̂ ẑ - Ĉ))_z`.
fn plane_depths(z: &Vector3<f64>, cam: &LawCamera, plane: &Plane) -> (f64, f64) {
    let d = plane.distance / plane.normal.dot(z);
    let depth = cam.r.tr_mul(&(z * d - cam.c)).z;
    (d, depth)
}

/// The upper 2 x 3 block `A` of law 1's interaction matrix at the pixel `m` and the beam `z`:
/// `L = (d̂/Ẑ) K̂ [[1,0,-x],[0,1,-y],[0,0,0]] R̂ᵀ (I - ẑ n̂ᵀ / (n̂·ẑ))` (its third row is zero).
pub fn interaction(
    z: &Vector3<f64>,
    m: &Vector3<f64>,
    cam: &LawCamera,
    plane: &Plane,
) -> Matrix2x3<f64> {
    let x = cam.k_inv * m;
    let (d, depth) = plane_depths(z, cam, plane);
    let n = &plane.normal;
    let projector = Matrix3::identity() - z * n.transpose() / n.dot(z);
    let image = Matrix3::new(1.0, 0.0, -x.x, 0.0, 1.0, -x.y, 0.0, 0.0, 0.0);
    let l = (cam.k * image * cam.r.transpose() * projector) * (d / depth);
    l.fixed_rows::<2>(0).into()
}

/// `ż = L⁺ ṗ_d` with the rank-2 pseudo-inverse `L⁺ = [A⁺ 0]`, `A⁺ = Aᵀ (A Aᵀ)⁻¹`, and
/// `ω = ½ ẑ × ż` with the encoder reading `z`.
fn through_pseudo_inverse(z: &Vector3<f64>, a: &Matrix2x3<f64>, pd: &Vector3<f64>) -> Vector3<f64> {
    let gram: Matrix2<f64> = a * a.transpose();
    // A singular Gram matrix gives non-finite values, reported as `non_finite` by the loop.
    let gram_inv = gram
        .try_inverse()
        .unwrap_or(Matrix2::from_element(f64::NAN));
    let z_dot = a.transpose() * (gram_inv * Vector2::new(pd.x, pd.y));
    omega_from_beam_velocity(z, &z_dot)
}

/// Standard law, (9)-(11): `ż = L⁺ ṗ_d`, `L` at the measurement and the encoder reading.
pub fn standard(
    z: &Vector3<f64>,
    m: &Vector3<f64>,
    pd: &Vector3<f64>,
    cam: &LawCamera,
    plane: &Plane,
) -> Vector3<f64> {
    through_pseudo_inverse(z, &interaction(z, m, cam, plane), pd)
}

/// The beam the law believes reaches the target `p̃*`: the back-projection of `p̃*` through
/// the believed camera meets the believed plane at `P̂*`, and `ẑ* = unit(P̂*)`.
pub fn desired_beam(target: &Vector3<f64>, cam: &LawCamera, plane: &Plane) -> Vector3<f64> {
    let ray = cam.r * (cam.k_inv * target);
    let n = &plane.normal;
    let t = (plane.distance - n.dot(&cam.c)) / n.dot(&ray);
    (cam.c + ray * t).normalize()
}

/// `L*`: law 1's interaction matrix at the target (docs/model.md, "Controllers beyond the
/// paper"): `(x*, y*)` from `K̂⁻¹ p̃*`, the beam `ẑ*` of [`desired_beam`].
pub fn interaction_at_target(
    target: &Vector3<f64>,
    cam: &LawCamera,
    plane: &Plane,
) -> Matrix2x3<f64> {
    interaction(&desired_beam(target, cam, plane), target, cam, plane)
}

/// standard-desired: `ż = L*⁺ ṗ_d` (ViSP's `vpServo::DESIRED`); `ω = ½ ẑ × ż` with the
/// encoder reading, as law 1.
pub fn standard_desired(
    z: &Vector3<f64>,
    target: &Vector3<f64>,
    pd: &Vector3<f64>,
    cam: &LawCamera,
    plane: &Plane,
) -> Vector3<f64> {
    through_pseudo_inverse(z, &interaction_at_target(target, cam, plane), pd)
}

/// standard-mean: `ż = ((L + L*)/2)⁺ ṗ_d` (ViSP's `vpServo::MEAN`; Malis 2004).
pub fn standard_mean(
    z: &Vector3<f64>,
    m: &Vector3<f64>,
    target: &Vector3<f64>,
    pd: &Vector3<f64>,
    cam: &LawCamera,
    plane: &Plane,
) -> Vector3<f64> {
    let mean = (interaction(z, m, cam, plane) + interaction_at_target(target, cam, plane)) * 0.5;
    through_pseudo_inverse(z, &mean, pd)
}

/// Alternate law, (13)-(15) as corrected: `v = R̂ x̃`,
/// `ż = (Ẑ/d̂) (I - ẑẑᵀ) (I - v n̂ᵀ / (n̂·v)) R̂ ẋ`.
pub fn alternate(
    z: &Vector3<f64>,
    m: &Vector3<f64>,
    pd: &Vector3<f64>,
    cam: &LawCamera,
    plane: &Plane,
) -> Vector3<f64> {
    let (d, depth) = plane_depths(z, cam, plane);
    let n = &plane.normal;
    let v = cam.r * (cam.k_inv * m);
    let a = cam.r * (cam.k_inv * pd);
    let in_plane = a - v * (n.dot(&a) / n.dot(&v));
    let z_dot = (in_plane - z * z.dot(&in_plane)) * (depth / d);
    omega_from_beam_velocity(z, &z_dot)
}

/// Epipolar law, (16)-(27) as corrected, in normalised coordinates:
/// `h = unit(Ê x̃)`, `ĥ_c = unit(Êᵀ ẑ)`, `w = ẑ x h`, `s = |Êᵀ ẑ| / |Ê x̃|`,
/// `ż = s [ w wᵀ R̂ (I - ĥ_c ĥ_cᵀ) ẋ - h ĥ_cᵀ ẋ ]`.
pub fn epipolar(
    z: &Vector3<f64>,
    m: &Vector3<f64>,
    pd: &Vector3<f64>,
    cam: &LawCamera,
) -> Vector3<f64> {
    let x = cam.k_inv * m;
    let x_dot = cam.k_inv * pd;
    epipolar_core(z, &(cam.e * x), &cam.e.tr_mul(z), &x_dot, &cam.r)
}

/// Epipolar law exactly as printed, (22)-(25), with `F̂` acting on pixels:
/// `h = unit(F̂ m̃)`, `ĥ_c = unit(F̂ᵀ ẑ)`, `s = |F̂ᵀ ẑ| / |F̂ m̃|`,
/// `ż = s [ w wᵀ R̂ K̂⁻¹ (I - ĥ_c ĥ_cᵀ) ṗ_d - h ĥ_cᵀ ṗ_d ]`.
pub fn epipolar_printed(
    z: &Vector3<f64>,
    m: &Vector3<f64>,
    pd: &Vector3<f64>,
    cam: &LawCamera,
) -> Vector3<f64> {
    epipolar_core(z, &(cam.f * m), &cam.f.tr_mul(z), pd, &(cam.r * cam.k_inv))
}

/// The shared form of (25): `ż = s [ w wᵀ B (I - ĥ_c ĥ_cᵀ) v - h ĥ_cᵀ v ]` from the raw
/// epipolar-plane normals `h_raw` (in R0) and `hc_raw` (in the camera), where the image velocity
/// `v` is brought back to R0 by `B` (`B = R̂` for normalised `v`, `R̂ K̂⁻¹` for pixels).
fn epipolar_core(
    z: &Vector3<f64>,
    h_raw: &Vector3<f64>,
    hc_raw: &Vector3<f64>,
    v: &Vector3<f64>,
    back: &Matrix3<f64>,
) -> Vector3<f64> {
    let h = h_raw.normalize();
    let hc = hc_raw.normalize();
    let w = z.cross(&h);
    let s = hc_raw.norm() / h_raw.norm();
    let along = hc.dot(v);
    let in_plane = back * (v - hc * along);
    let z_dot = (w * w.dot(&in_plane) - h * along) * s;
    omega_from_beam_velocity(z, &z_dot)
}

/// Trifocal law, (28)-(37) as corrected: `h_i = F̂_i m̃_i`, `ḣ_i = F̂_i ṗ_d,i`, `c = h_0 x h_1`,
/// `ċ = ḣ_0 x h_1 + h_0 x ḣ_1`, `ω = (c x ċ) / (2 |c|²)`. With `printed_sign`, the sign of (37)
/// as printed, which makes the loop unstable. Reads no encoder.
pub fn trifocal(
    f: [&Matrix3<f64>; 2],
    m: &[Vector3<f64>; 2],
    pd: &[Vector3<f64>; 2],
    printed_sign: bool,
) -> Result<Vector3<f64>, Singular> {
    let h0 = f[0] * m[0];
    let h1 = f[1] * m[1];
    let h0_dot = f[0] * pd[0];
    let h1_dot = f[1] * pd[1];
    let c = h0.cross(&h1);
    let c_dot = h0_dot.cross(&h1) + h0.cross(&h1_dot);
    let c_norm2 = c.norm_squared();
    if c_norm2.sqrt() < TRIFOCAL_SINGULAR * h0.norm() * h1.norm() {
        return Err(Singular);
    }
    let omega = c.cross(&c_dot) / (2.0 * c_norm2);
    Ok(if printed_sign { -omega } else { omega })
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::cpu::rng::{NoiseKey, Stream, draw, normal_pair, uniform_open};

    fn camera(center: [f64; 3]) -> Camera {
        crate::cpu::camera::paper_rig_camera(center)
    }

    fn estimate() -> Estimate {
        Estimate {
            cameras: Rig::from_slice(&[
                LawCamera::from_camera(&camera([8.0, -5.0, 0.0])),
                LawCamera::from_camera(&camera([-8.0, -5.0, 0.0])),
            ]),
            plane: Plane {
                normal: Vector3::new(-(0.3f64).sin(), 0.0, (0.3f64).cos()),
                distance: 30.0 * (0.3f64).cos(),
            },
        }
    }

    /// A beam reading, a pixel per camera, a desired pixel velocity per camera.
    type Inputs = (Vector3<f64>, [Vector3<f64>; 2], [Vector3<f64>; 2]);

    /// Random law inputs: a beam near z_nom, arbitrary pixels and pixel velocities.
    fn random_inputs(n: u32) -> Vec<Inputs> {
        (0..n)
            .map(|i| {
                let key = NoiseKey { seed: 5, trial: i };
                let a = draw(key, Stream::PixelNoise, 0);
                let b = draw(key, Stream::PixelNoise, 1);
                let (g0, g1) = normal_pair(b[0], b[1]);
                let (g2, g3) = normal_pair(b[2], b[3]);
                let z = Vector3::new(0.15 * g0, 0.15 * g1, 1.0).normalize();
                let px = |w: u32, scale: f64| scale * uniform_open(w);
                let m = [
                    Vector3::new(px(a[0], 640.0), px(a[1], 480.0), 1.0),
                    Vector3::new(px(a[2], 640.0), px(a[3], 480.0), 1.0),
                ];
                let pd = [
                    Vector3::new(300.0 * g2, -200.0 * g3, 0.0),
                    Vector3::new(-150.0 * g3, 250.0 * g2, 0.0),
                ];
                (z, m, pd)
            })
            .collect()
    }

    #[test]
    fn monocular_omega_is_perpendicular_to_the_beam_reading() {
        let est = estimate();
        for (z, m, pd) in random_inputs(500) {
            let input = LawInput {
                z_hat: z,
                measured: m,
                pd_dot: pd,
                target: m,
                estimate: &est,
            };
            for law in [
                Law::Standard,
                Law::Alternate,
                Law::Epipolar,
                Law::EpipolarPrinted,
            ] {
                let w = omega(law, &input).unwrap();
                assert!(w.norm() > 0.0);
                assert!(
                    w.dot(&z).abs() < 1e-12 * w.norm(),
                    "{law}: ω·ẑ = {}",
                    w.dot(&z)
                );
            }
        }
    }

    #[test]
    fn trifocal_omega_is_perpendicular_to_c() {
        let est = estimate();
        for (_, m, pd) in random_inputs(500) {
            let f = [&est.cameras[0].f, &est.cameras[1].f];
            let c = (f[0] * m[0]).cross(&(f[1] * m[1]));
            for printed in [false, true] {
                let w = trifocal(f, &m, &pd, printed).unwrap();
                assert!(w.dot(&c).abs() < 1e-12 * w.norm() * c.norm());
            }
        }
    }

    #[test]
    fn trifocal_is_invariant_to_the_scale_and_sign_of_each_f() {
        let est = estimate();
        for (_, m, pd) in random_inputs(200) {
            let (f0, f1) = (est.cameras[0].f, est.cameras[1].f);
            let reference = trifocal([&f0, &f1], &m, &pd, false).unwrap();
            for (s0, s1) in [(-1.0, 1.0), (3.7, -0.02), (-250.0, -1e-3), (1e4, 1.0)] {
                let scaled = trifocal([&(f0 * s0), &(f1 * s1)], &m, &pd, false).unwrap();
                assert!((scaled - reference).norm() < 1e-12 * reference.norm());
            }
        }
    }

    #[test]
    fn epipolar_is_invariant_to_the_scale_of_e() {
        let est = estimate();
        for (z, m, pd) in random_inputs(200) {
            let cam = &est.cameras[0];
            let reference = epipolar(&z, &m[0], &pd[0], cam);
            for s in [-1.0, 0.3, -42.0, 1e5] {
                let scaled = LawCamera {
                    e: cam.e * s,
                    ..*cam
                };
                let w = epipolar(&z, &m[0], &pd[0], &scaled);
                assert!((w - reference).norm() < 1e-12 * reference.norm());
            }
        }
    }

    /// Both laws invert the same estimated map from ż to ṗ (kernel span(ẑ)), so they agree for
    /// any estimate, right or wrong: the pseudo-inverse picks the solution ⟂ ẑ, which is the
    /// alternate law's. Campaigns therefore show them identical.
    #[test]
    fn standard_equals_alternate_under_any_estimate() {
        let mut cam = camera([8.0, -5.0, 0.0]);
        cam.r = nalgebra::Rotation3::from_scaled_axis(Vector3::new(0.1, -0.15, 0.25)).into_inner()
            * cam.r;
        cam.c += Vector3::new(0.7, -0.2, 0.4);
        cam.k = crate::cpu::camera::intrinsics(760.0, 830.0, 310.0, 251.0);
        cam.k_inv = crate::cpu::camera::intrinsics_inverse(&cam.k);
        let law_cam = LawCamera::from_camera(&cam);
        let plane = Plane {
            normal: Vector3::new(0.1, -0.2, 1.0).normalize(),
            distance: 27.0,
        };
        for (z, m, pd) in random_inputs(300) {
            let a = standard(&z, &m[0], &pd[0], &law_cam, &plane);
            let b = alternate(&z, &m[0], &pd[0], &law_cam, &plane);
            assert!((a - b).norm() < 1e-9 * a.norm(), "{a} vs {b}");
        }
    }

    #[test]
    fn trifocal_printed_is_the_opposite_rate() {
        let est = estimate();
        let (_, m, pd) = random_inputs(1).remove(0);
        let f = [&est.cameras[0].f, &est.cameras[1].f];
        let w = trifocal(f, &m, &pd, false).unwrap();
        assert_eq!(trifocal(f, &m, &pd, true).unwrap(), -w);
    }

    #[test]
    fn coincident_epipolar_planes_are_singular() {
        let est = estimate();
        let f = [&est.cameras[0].f, &est.cameras[0].f];
        let m = [Vector3::new(300.0, 200.0, 1.0); 2];
        assert_eq!(
            trifocal(f, &m, &[Vector3::zeros(); 2], false),
            Err(Singular)
        );
    }

    /// With an exact model, the standard, alternate and trifocal laws turn a feasible desired
    /// pixel velocity into exactly the beam motion that produces it. (The epipolar law does not:
    /// its in-plane term is a projection, hence its slightly curved paths in docs/model.md's table.)
    #[test]
    fn exact_laws_realise_the_desired_image_velocity() {
        let est = estimate();
        let cams = [camera([8.0, -5.0, 0.0]), camera([-8.0, -5.0, 0.0])];
        let plane = est.plane;
        for z in [
            Vector3::new(0.05, -0.02, 1.0).normalize(),
            Vector3::new(-0.1, 0.08, 1.0).normalize(),
        ] {
            let p = z * (plane.distance / plane.normal.dot(&z));
            let m = [cams[0].project(&p).unwrap(), cams[1].project(&p).unwrap()];
            // A feasible image velocity: the one produced by some beam motion.
            let z_dot_true = Vector3::new(0.2, -0.1, 0.0);
            let z_dot_true = z_dot_true - z * z.dot(&z_dot_true);
            let d = plane.distance / plane.normal.dot(&z);
            let d_dot =
                -plane.distance * plane.normal.dot(&z_dot_true) / plane.normal.dot(&z).powi(2);
            let p_dot = z * d_dot + z_dot_true * d;
            let pd = [
                cams[0].pixel_velocity(&p, &p_dot),
                cams[1].pixel_velocity(&p, &p_dot),
            ];
            let input = LawInput {
                z_hat: z,
                measured: m,
                pd_dot: pd,
                target: m,
                estimate: &est,
            };
            let want = omega_from_beam_velocity(&z, &z_dot_true);
            for law in [Law::Standard, Law::Alternate, Law::Trifocal] {
                let w = omega(law, &input).unwrap();
                assert!(
                    (w - want).norm() < 1e-9 * want.norm(),
                    "{law}: {w} vs {want}"
                );
            }
        }
    }
}
