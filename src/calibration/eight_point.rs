//! The normalised 8-point algorithm (Hartley 1997) for the laser-to-camera fundamental matrix,
//! and the diagnostics of its estimate (docs/model.md, "Calibration by procedure").
//!
//! Convention: `x̃ᵀ F m̃ = 0`, with `x̃ = ẑ / ẑ_z` the laser's point and `m̃` the camera's pixel,
//! as for `F = [C]x R K⁻¹` of the laws. The design is accumulated as its 9 x 9 normal matrix, so
//! no n x 9 matrix is ever stored (OpenCV's `FM_8POINT` does the same).

use nalgebra::{Matrix3, SMatrix, SVector, Vector2, Vector3};

/// The translation and isotropic scale that give a point set centroid 0 and mean distance √2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Normaliser {
    pub centroid: Vector2<f64>,
    pub scale: f64,
}

impl Normaliser {
    /// The normaliser of `n` points, `None` when they all coincide.
    pub fn of(n: usize, point: impl Fn(usize) -> Vector2<f64>) -> Option<Normaliser> {
        let centroid = (0..n).map(&point).sum::<Vector2<f64>>() / n as f64;
        let mean = (0..n).map(|j| (point(j) - centroid).norm()).sum::<f64>() / n as f64;
        (mean > f64::EPSILON * (1.0 + centroid.norm())).then(|| Normaliser {
            centroid,
            scale: std::f64::consts::SQRT_2 / mean,
        })
    }

    pub fn apply(&self, p: &Vector2<f64>) -> Vector2<f64> {
        (p - self.centroid) * self.scale
    }

    /// `T` with `T (p, 1) = (apply(p), 1)`.
    pub fn matrix(&self) -> Matrix3<f64> {
        let s = self.scale;
        Matrix3::new(
            s,
            0.0,
            -s * self.centroid.x,
            0.0,
            s,
            -s * self.centroid.y,
            0.0,
            0.0,
            1.0,
        )
    }
}

/// An estimated fundamental matrix.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// `F̂`, rank 2, unit Frobenius norm.
    pub f: Matrix3<f64>,
    /// σ8/σ1 of the normalised design matrix: an inverse condition number, 0 when the
    /// correspondences do not determine F.
    pub inv_condition: f64,
}

/// `F̂` from `n >= 8` correspondences (`laser(j)`, `pixel(j)`), or `None` when either point set
/// collapses to one point.
pub fn estimate(
    n: usize,
    laser: impl Fn(usize) -> Vector2<f64>,
    pixel: impl Fn(usize) -> Vector2<f64>,
) -> Option<Estimate> {
    assert!(n >= 8, "the 8-point algorithm needs 8 correspondences");
    let tl = Normaliser::of(n, &laser)?;
    let tc = Normaliser::of(n, &pixel)?;
    let mut normal = SMatrix::<f64, 9, 9>::zeros();
    for j in 0..n {
        let x = tl.apply(&laser(j));
        let m = tc.apply(&pixel(j));
        // x'ᵀ F' m' = Σ_ab x'_a F'_ab m'_b, F' read row by row.
        let r = SVector::<f64, 9>::from([
            x.x * m.x,
            x.x * m.y,
            x.x,
            x.y * m.x,
            x.y * m.y,
            x.y,
            m.x,
            m.y,
            1.0,
        ]);
        normal.syger(1.0, &r, &r, 1.0);
    }
    let eig = normal.symmetric_eigen();
    let mut order: [usize; 9] = std::array::from_fn(|i| i);
    order.sort_by(|a, b| eig.eigenvalues[*b].total_cmp(&eig.eigenvalues[*a]));
    // The singular values of the design are the square roots of the normal matrix's eigenvalues.
    let sigma = |i: usize| eig.eigenvalues[order[i]].max(0.0).sqrt();
    let inv_condition = if sigma(0) > 0.0 {
        sigma(7) / sigma(0)
    } else {
        0.0
    };
    let v = eig.eigenvectors.column(order[8]);
    let f_norm = Matrix3::from_row_slice(v.as_slice());
    let svd = f_norm.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let s = svd.singular_values;
    let rank2 = u * Matrix3::from_diagonal(&Vector3::new(s[0], s[1], 0.0)) * vt;
    let f = tl.matrix().transpose() * rank2 * tc.matrix();
    Some(Estimate {
        f: f / f.norm(),
        inv_condition,
    })
}

/// Distance in pixels of `m` from the epipolar line `Fᵀ x̃` of the laser's point `x̃`.
pub fn line_distance(f: &Matrix3<f64>, laser: &Vector2<f64>, m: &Vector2<f64>) -> f64 {
    let l = f.tr_mul(&laser.push(1.0));
    (l.dot(&m.push(1.0))).abs() / l.xy().norm()
}

/// The angle in degrees between two matrices as 9-vectors, with the sign that makes it
/// smallest (a fundamental matrix is defined up to scale and sign). `2 atan2(|a-b|, |a+b|)`
/// keeps its precision near 0, where `acos` loses half the digits.
pub fn angle_deg(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    let (a, mut b) = (a / a.norm(), b / b.norm());
    if a.dot(&b) < 0.0 {
        b = -b;
    }
    (2.0 * (a - b).norm().atan2((a + b).norm())).to_degrees()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cpu::camera::{Camera, intrinsics, look_at_rotation};

    fn camera(center: [f64; 3]) -> Camera {
        let c = Vector3::from(center);
        let r = look_at_rotation(c, Vector3::new(0.0, 0.0, 30.0), Vector3::y()).unwrap();
        Camera::new(intrinsics(800.0, 780.0, 330.0, 235.0), r, c, 640.0, 480.0).unwrap()
    }

    /// Spots on two planes at different depths, seen by `cam`: (laser point, pixel).
    fn correspondences(cam: &Camera, n: usize) -> Vec<(Vector2<f64>, Vector2<f64>)> {
        (0..n)
            .map(|j| {
                let a = j as f64 * 2.399_963; // golden angle
                let r = 0.2 * ((j as f64 + 0.5) / n as f64).sqrt();
                let z = Vector3::new(r * a.cos(), r * a.sin(), 1.0).normalize();
                let depth = if j % 2 == 0 { 27.0 } else { 33.0 };
                let p = z * (depth / z.z);
                let m = cam.project(&p).unwrap();
                (z.xy() / z.z, m.xy())
            })
            .collect()
    }

    #[test]
    fn normaliser_gives_centroid_zero_and_mean_distance_root_two() {
        let pts = [
            Vector2::new(1.0, 2.0),
            Vector2::new(4.0, 6.0),
            Vector2::new(-2.0, 0.5),
        ];
        let t = Normaliser::of(3, |j| pts[j]).unwrap();
        let moved: Vec<_> = pts.iter().map(|p| t.apply(p)).collect();
        assert!(moved.iter().sum::<Vector2<f64>>().norm() < 1e-12);
        let mean = moved.iter().map(|p| p.norm()).sum::<f64>() / 3.0;
        assert!((mean - 2f64.sqrt()).abs() < 1e-12);
        let h = t.matrix() * pts[1].push(1.0);
        assert!((h.xy() - moved[1]).norm() < 1e-12 && h.z == 1.0);
        assert_eq!(Normaliser::of(2, |_| Vector2::new(3.0, 3.0)), None);
    }

    #[test]
    fn noise_free_points_give_the_true_matrix() {
        for center in [[8.0, -5.0, 0.0], [-8.0, -5.0, 0.0], [3.0, 9.0, -2.0]] {
            let cam = camera(center);
            let pts = correspondences(&cam, 24);
            let est = estimate(pts.len(), |j| pts[j].0, |j| pts[j].1).unwrap();
            assert!(angle_deg(&est.f, &cam.fundamental()) < 1e-7, "{center:?}");
            assert!((est.f.norm() - 1.0).abs() < 1e-12);
            assert!(est.f.determinant().abs() < 1e-12);
            assert!(est.inv_condition > 1e-4, "{}", est.inv_condition);
            for (x, m) in &pts {
                assert!(line_distance(&est.f, x, m) < 1e-6);
            }
        }
    }

    #[test]
    fn one_plane_does_not_determine_the_matrix() {
        // Every spot at the same depth: the design has a second null direction.
        let cam = camera([8.0, -5.0, 0.0]);
        let pts: Vec<_> = correspondences(&cam, 24)
            .into_iter()
            .map(|(x, _)| {
                let z = x.push(1.0).normalize();
                (x, cam.project(&(z * (30.0 / z.z))).unwrap().xy())
            })
            .collect();
        let est = estimate(pts.len(), |j| pts[j].0, |j| pts[j].1).unwrap();
        assert!(est.inv_condition < 1e-7, "{}", est.inv_condition);
    }

    #[test]
    fn line_distance_by_hand() {
        // F with Fᵀ x̃ = (1, 0, -100) for x̃ = (0, 0, 1): the line u = 100.
        let f = Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -100.0);
        let d = line_distance(&f, &Vector2::zeros(), &Vector2::new(103.0, 7.0));
        assert!((d - 3.0).abs() < 1e-12);
    }

    #[test]
    fn angle_ignores_scale_and_sign() {
        let a = Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0);
        assert!(angle_deg(&a, &(-3.0 * a)) < 1e-12);
        let b = Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        // cos θ = 1/√2 between (1,1)/√2 and (1,0).
        assert!((angle_deg(&a, &b) - 45.0).abs() < 1e-12);
        let c = a + Matrix3::from_element(1e-12);
        assert!(angle_deg(&a, &c) > 0.0);
    }
}
