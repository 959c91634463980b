//! From an estimated essential matrix to a camera pose: the projection onto the essential
//! matrices, the four (R, t) that factor it, the choice among them by cheirality, and the
//! midpoint triangulation of a laser ray and a camera ray (docs/model.md, "Calibration by
//! procedure").

use nalgebra::{Matrix3, Vector3};

/// `Ê` with its singular values replaced by (1, 1, 0).
pub fn project(e: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let svd = e.svd(true, true);
    Some(svd.u? * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 0.0)) * svd.v_t?)
}

/// The four `(R, t)`, `R` a rotation and `t` a unit vector, with `[t]x R ∝ ±Ê` for an
/// essential `Ê` (Hartley and Zisserman, result 9.19).
pub fn factors(e: &Matrix3<f64>) -> Option<[(Matrix3<f64>, Vector3<f64>); 4]> {
    let svd = e.svd(true, true);
    let (mut u, mut vt) = (svd.u?, svd.v_t?);
    // Proper rotations: flipping the third singular vector leaves U diag(1, 1, 0) Vᵀ alone.
    if u.determinant() < 0.0 {
        u.column_mut(2).neg_mut();
    }
    if vt.determinant() < 0.0 {
        vt.row_mut(2).neg_mut();
    }
    let w = Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    let t: Vector3<f64> = u.column(2).into();
    let (ra, rb) = (u * w * vt, u * w.transpose() * vt);
    Some([(ra, t), (ra, -t), (rb, t), (rb, -t)])
}

/// The midpoint of the shortest segment between the ray `λ a` from the pivot and the ray
/// `o + μ b` from a camera centre, with `λ` and `μ`; `None` for parallel rays.
pub fn midpoint(
    a: &Vector3<f64>,
    o: &Vector3<f64>,
    b: &Vector3<f64>,
) -> Option<(Vector3<f64>, f64, f64)> {
    // Minimise |λ a - o - μ b|²: the normal equations of (λ, μ).
    let (aa, ab, bb) = (a.dot(a), a.dot(b), b.dot(b));
    let det = ab * ab - aa * bb;
    if det.abs() <= 1e-14 * aa * bb {
        return None;
    }
    let (ao, bo) = (a.dot(o), b.dot(o));
    let lambda = (ab * bo - bb * ao) / det;
    let mu = (aa * bo - ab * ao) / det;
    Some(((a * lambda + o + b * mu) / 2.0, lambda, mu))
}

/// The factor of `Ê` that puts the most of the rays `(a_j, b_j)` (laser direction, camera ray
/// in the camera's frame) in front of both the pivot and the camera; the first on a tie.
pub fn choose(
    factors: &[(Matrix3<f64>, Vector3<f64>); 4],
    n: usize,
    rays: impl Fn(usize) -> (Vector3<f64>, Vector3<f64>),
) -> (Matrix3<f64>, Vector3<f64>) {
    let in_front = |(r, t): &(Matrix3<f64>, Vector3<f64>)| {
        (0..n)
            .filter(|j| {
                let (a, b) = rays(*j);
                midpoint(&a, t, &(r * b)).is_some_and(|(_, l, m)| l > 0.0 && m > 0.0)
            })
            .count()
    };
    let mut best = 0;
    let mut most = in_front(&factors[0]);
    for (i, f) in factors.iter().enumerate().skip(1) {
        let c = in_front(f);
        if c > most {
            (best, most) = (i, c);
        }
    }
    factors[best]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cpu::rng::{NoiseKey, Stream, draw, normal_pair};
    use crate::perturb::sphere_direction;

    /// A random rotation and a unit translation.
    fn rig(i: u32) -> (Matrix3<f64>, Vector3<f64>) {
        let key = NoiseKey { seed: 11, trial: i };
        let axis = sphere_direction(draw(key, Stream::PixelNoise, 0));
        let (angle, _) = normal_pair(draw(key, Stream::PixelNoise, 1)[0], 7);
        let r = nalgebra::Rotation3::from_scaled_axis(axis * angle).into_inner();
        let t = sphere_direction(draw(key, Stream::PixelNoise, 2));
        (r, t)
    }

    #[test]
    fn projection_gives_unit_singular_values() {
        let (r, t) = rig(0);
        let e = t.cross_matrix() * r * 7.5;
        let p = project(&e).unwrap();
        let s = p.svd(false, false).singular_values;
        assert!((s[0] - 1.0).abs() < 1e-12 && (s[1] - 1.0).abs() < 1e-12 && s[2] < 1e-12);
        assert!(crate::calibration::eight_point::angle_deg(&p, &e) < 1e-9);
    }

    #[test]
    fn the_factors_hold_the_true_pose_and_cheirality_finds_it() {
        for i in 0..50 {
            let (r, t) = rig(i);
            // Points in front of the pivot, seen from a camera at t (camera axes r).
            let points: Vec<Vector3<f64>> = (0..20)
                .map(|j| {
                    let d = sphere_direction(draw(
                        NoiseKey { seed: 3, trial: i },
                        Stream::PixelNoise,
                        j,
                    ));
                    t * 3.0 + d
                })
                .filter(|p| p.z.abs() > 0.1)
                .collect();
            let rays = |j: usize| {
                let p = points[j];
                (p, r.tr_mul(&(p - t)))
            };
            // Use only points in front of both (the scene a lab would see).
            let visible: Vec<usize> = (0..points.len())
                .filter(|j| {
                    let (a, b) = rays(*j);
                    a.norm() > 0.0 && b.norm() > 0.0 && midpoint(&a, &t, &(r * b)).is_some()
                })
                .collect();
            let e = project(&(t.cross_matrix() * r)).unwrap();
            let f = factors(&(-e)).unwrap();
            for (ri, ti) in &f {
                assert!((ri.determinant() - 1.0).abs() < 1e-12);
                assert!((ri.transpose() * ri - Matrix3::identity()).norm() < 1e-12);
                assert!(
                    crate::calibration::eight_point::angle_deg(&(ti.cross_matrix() * ri), &e)
                        < 1e-9
                );
            }
            let (rc, tc) = choose(&f, visible.len(), |k| rays(visible[k]));
            assert!((rc - r).norm() < 1e-9, "rig {i}: rotation");
            assert!((tc - t).norm() < 1e-9, "rig {i}: direction of C");
        }
    }

    #[test]
    fn midpoint_by_hand() {
        // The x axis and the line through (1, 1, 2) along z: the closest points are (1, 0, 0)
        // (λ = 1) and (1, 1, 0) (μ = -2).
        let (p, l, m) =
            midpoint(&Vector3::x(), &Vector3::new(1.0, 1.0, 2.0), &Vector3::z()).unwrap();
        assert!((l - 1.0).abs() < 1e-12 && (m + 2.0).abs() < 1e-12);
        assert!((p - Vector3::new(1.0, 0.5, 0.0)).norm() < 1e-12);
        assert!(midpoint(&Vector3::x(), &Vector3::y(), &(Vector3::x() * 2.0)).is_none());
    }
}
