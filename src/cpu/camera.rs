//! Pinhole cameras of the rig (docs/model.md, "Cameras"): look-at construction, projection, visibility,
//! and the laser-to-camera epipolar geometry the laws use.

use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

/// A calibrated pinhole camera. `r` has the camera axes (x, y, z) as columns, expressed in R0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub k: Matrix3<f64>,
    pub k_inv: Matrix3<f64>,
    pub r: Matrix3<f64>,
    pub c: Vector3<f64>,
    pub width: f64,
    pub height: f64,
    /// The lens's distortion (zero: a pinhole).
    pub distortion: Distortion,
    /// The square of the distortion's fold radius (infinite for none): a point farther from
    /// the axis (normalised) is not seen.
    pub fold_radius2: f64,
}

/// Why a camera layout cannot be built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CameraError {
    LookAtIsCenter,
    DownParallelToView,
    NonPositiveFocal,
    EmptyImage,
}

/// Intrinsic matrix `[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`.
pub fn intrinsics(fx: f64, fy: f64, cx: f64, cy: f64) -> Matrix3<f64> {
    Matrix3::new(fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0)
}

/// Inverse of an intrinsic matrix, in closed form.
pub fn intrinsics_inverse(k: &Matrix3<f64>) -> Matrix3<f64> {
    let (fx, fy, cx, cy) = (k[(0, 0)], k[(1, 1)], k[(0, 2)], k[(1, 2)]);
    Matrix3::new(
        1.0 / fx,
        0.0,
        -cx / fx,
        0.0,
        1.0 / fy,
        -cy / fy,
        0.0,
        0.0,
        1.0,
    )
}

/// Rotation whose columns are the camera axes: `z_c = unit(look_at - C)`,
/// `x_c = unit(down x z_c)`, `y_c = z_c x x_c`.
pub fn look_at_rotation(
    center: Vector3<f64>,
    look_at: Vector3<f64>,
    down: Vector3<f64>,
) -> Result<Matrix3<f64>, CameraError> {
    let view = look_at - center;
    if view.norm() < 1e-9 {
        return Err(CameraError::LookAtIsCenter);
    }
    let z = view.normalize();
    let x = down.cross(&z);
    // Also catches `down = 0`, where both sides are zero.
    if !(x.norm() > 1e-9 * down.norm()) {
        return Err(CameraError::DownParallelToView);
    }
    let x = x.normalize();
    let y = z.cross(&x);
    Ok(Matrix3::from_columns(&[x, y, z]))
}

impl Camera {
    pub fn new(
        k: Matrix3<f64>,
        r: Matrix3<f64>,
        c: Vector3<f64>,
        width: f64,
        height: f64,
    ) -> Result<Self, CameraError> {
        if !(k[(0, 0)] > 0.0 && k[(1, 1)] > 0.0) {
            return Err(CameraError::NonPositiveFocal);
        }
        if !(width >= 1.0 && height >= 1.0) {
            return Err(CameraError::EmptyImage);
        }
        Ok(Self {
            k,
            k_inv: intrinsics_inverse(&k),
            r,
            c,
            width,
            height,
            distortion: Distortion::default(),
            fold_radius2: f64::INFINITY,
        })
    }

    /// This camera with the lens distortion `d`.
    pub fn with_distortion(self, d: Distortion) -> Self {
        let r = d.fold_radius();
        Self {
            distortion: d,
            fold_radius2: r * r,
            ..self
        }
    }

    /// A point of R0 in the camera frame: `cP = Rᵀ (P - C)`.
    #[inline]
    pub fn to_camera(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.r.tr_mul(&(p - self.c))
    }

    /// Homogeneous pixel `K cP / cP_z`, or `None` when the point is not in front of the camera.
    #[inline]
    pub fn project(&self, p: &Vector3<f64>) -> Option<Vector3<f64>> {
        let cp = self.to_camera(p);
        if cp.z > 0.0 {
            Some(self.k * (cp / cp.z))
        } else {
            None
        }
    }

    #[inline]
    pub fn in_image(&self, px: &Vector3<f64>) -> bool {
        px.x >= 0.0 && px.x < self.width && px.y >= 0.0 && px.y < self.height
    }

    /// The raw pixel of the ideal pixel `ideal` (what the lens shows, `K distort(K⁻¹ ideal)`),
    /// or `None` beyond the fold. Without distortion, `ideal` itself.
    #[inline]
    pub fn raw(&self, ideal: &Vector3<f64>) -> Option<Vector3<f64>> {
        if self.distortion.is_zero() {
            return Some(*ideal);
        }
        let x = (self.k_inv * ideal).xy();
        (x.norm_squared() < self.fold_radius2)
            .then(|| self.k * self.distortion.distort(&x).push(1.0))
    }

    /// The ideal and the raw pixel of a point when the camera sees it (docs/model.md, "Lens
    /// distortion"): in front, inside the fold and its raw pixel inside the image.
    #[inline]
    pub fn sees(&self, p: &Vector3<f64>) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let ideal = self.project(p)?;
        let raw = self.raw(&ideal)?;
        self.in_image(&raw).then_some((ideal, raw))
    }

    /// The raw pixel of a point when the camera sees it.
    #[inline]
    pub fn visible(&self, p: &Vector3<f64>) -> Option<Vector3<f64>> {
        self.sees(p).map(|(_, raw)| raw)
    }

    /// The ideal pixel of the raw pixel `m`, undistorted with the true coefficients.
    pub fn ideal_of_raw(&self, m: &Vector3<f64>) -> Result<Vector3<f64>, UndistortError> {
        undistort_pixel(&self.k, &self.k_inv, &self.distortion, m)
    }

    /// Pixel velocity of a point moving at `p_dot`: `(1/Z) K [[1,0,-x],[0,1,-y],[0,0,0]] Rᵀ Ṗ`.
    pub fn pixel_velocity(&self, p: &Vector3<f64>, p_dot: &Vector3<f64>) -> Vector3<f64> {
        let cp = self.to_camera(p);
        let cv = self.r.tr_mul(p_dot);
        let (x, y) = (cp.x / cp.z, cp.y / cp.z);
        let normalised = Vector3::new(cv.x - x * cv.z, cv.y - y * cv.z, 0.0) / cp.z;
        self.k * normalised
    }

    pub fn diagonal(&self) -> f64 {
        Vector2::new(self.width, self.height).norm()
    }

    /// The laser-to-camera essential matrix `E = [C]x R`: `zᵀ E x̃ = 0` for the beam `z` and the
    /// normalised image point `x̃` of the spot.
    pub fn essential(&self) -> Matrix3<f64> {
        self.c.cross_matrix() * self.r
    }

    /// The fundamental matrix `F = E K⁻¹`, acting on homogeneous pixels.
    pub fn fundamental(&self) -> Matrix3<f64> {
        self.essential() * self.k_inv
    }
}

/// OpenCV's plumb_bob lens distortion (docs/model.md, "Lens distortion"): the coefficients
/// `D = (k1, k2, p1, p2, k3)` of one camera, acting on normalised coordinates.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Distortion {
    pub k1: f64,
    pub k2: f64,
    pub p1: f64,
    pub p2: f64,
    pub k3: f64,
}

/// Newton's iterations of an undistortion, at most.
pub const UNDISTORT_ITERATIONS: u32 = 20;
/// An undistortion has converged when the distorted root is this close to the point, in
/// normalised coordinates.
pub const UNDISTORT_TOLERANCE: f64 = 1e-14;

/// Why a raw point could not be undistorted: the failure `undistort_failed`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UndistortError {
    /// Newton's method did not reach the tolerance in its iterations (or left the finite).
    NotConverged,
    /// The root lies beyond the fold: the map's Jacobian there is not positive.
    BeyondFold,
}

impl Distortion {
    /// From OpenCV's order, `[k1, k2, p1, p2, k3]`.
    pub fn from_coefficients([k1, k2, p1, p2, k3]: [f64; 5]) -> Self {
        Distortion { k1, k2, p1, p2, k3 }
    }

    pub fn coefficients(&self) -> [f64; 5] {
        [self.k1, self.k2, self.p1, self.p2, self.k3]
    }

    /// All coefficients zero: the pinhole model, whose code paths skip distortion entirely.
    pub fn is_zero(&self) -> bool {
        self.coefficients().iter().all(|c| *c == 0.0)
    }

    /// The distorted normalised point of `x`.
    pub fn distort(&self, x: &Vector2<f64>) -> Vector2<f64> {
        let Distortion { k1, k2, p1, p2, k3 } = *self;
        let (u, v) = (x.x, x.y);
        let r2 = u * u + v * v;
        let rho = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
        Vector2::new(
            u * rho + 2.0 * p1 * u * v + p2 * (r2 + 2.0 * u * u),
            v * rho + p1 * (r2 + 2.0 * v * v) + 2.0 * p2 * u * v,
        )
    }

    /// The Jacobian of [`Distortion::distort`] at `x`.
    pub fn jacobian(&self, x: &Vector2<f64>) -> Matrix2<f64> {
        let Distortion { k1, k2, p1, p2, k3 } = *self;
        let (u, v) = (x.x, x.y);
        let r2 = u * u + v * v;
        let rho = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
        // dρ/du = 2u ρ', dρ/dv = 2v ρ'.
        let rho_1 = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2);
        let cross = 2.0 * u * v * rho_1 + 2.0 * p1 * u + 2.0 * p2 * v;
        Matrix2::new(
            rho + 2.0 * u * u * rho_1 + 2.0 * p1 * v + 6.0 * p2 * u,
            cross,
            cross,
            rho + 2.0 * v * v * rho_1 + 6.0 * p1 * v + 2.0 * p2 * u,
        )
    }

    /// The normalised point whose distortion is `xd`: Newton's method from `xd`.
    pub fn undistort(&self, xd: &Vector2<f64>) -> Result<Vector2<f64>, UndistortError> {
        let mut x = *xd;
        for _ in 0..=UNDISTORT_ITERATIONS {
            let residual = self.distort(&x) - xd;
            if !residual.iter().all(|r| r.is_finite()) {
                return Err(UndistortError::NotConverged);
            }
            let j = self.jacobian(&x);
            if residual.norm() <= UNDISTORT_TOLERANCE {
                return if j.determinant() > 0.0 {
                    Ok(x)
                } else {
                    Err(UndistortError::BeyondFold)
                };
            }
            let Some(step) = j.try_inverse().map(|inv| inv * residual) else {
                return Err(UndistortError::NotConverged);
            };
            x -= step;
        }
        Err(UndistortError::NotConverged)
    }

    /// The fold radius r_f: the smallest r > 0 where 1 + 3 k1 r² + 5 k2 r⁴ + 7 k3 r⁶ = 0, where
    /// the radial map stops being one-to-one; infinite if there is none.
    pub fn fold_radius(&self) -> f64 {
        let q = |s: f64| 1.0 + s * (3.0 * self.k1 + s * (5.0 * self.k2 + s * 7.0 * self.k3));
        // q's turning points split s > 0 into intervals on which q is monotone.
        let mut ends = positive_roots(3.0 * self.k1, 10.0 * self.k2, 21.0 * self.k3);
        ends.push(f64::INFINITY);
        let mut a = 0.0_f64;
        for b in ends {
            let mut b = b;
            if b.is_infinite() {
                // Past the last turning point q is monotone: find where it has turned negative.
                b = a.max(1.0);
                while q(b) > 0.0 && b < 1e300 {
                    b *= 2.0;
                }
            }
            if q(b) <= 0.0 {
                return bisect(q, a, b).sqrt();
            }
            a = b;
        }
        f64::INFINITY
    }
}

/// `K undistort_D(K⁻¹ m)`: the ideal pixel of the raw pixel `m` for intrinsics `k` (inverse
/// `k_inv`) and coefficients `d`; `m` itself, untouched, when `d` is zero.
pub fn undistort_pixel(
    k: &Matrix3<f64>,
    k_inv: &Matrix3<f64>,
    d: &Distortion,
    m: &Vector3<f64>,
) -> Result<Vector3<f64>, UndistortError> {
    if d.is_zero() {
        return Ok(*m);
    }
    let x = d.undistort(&(k_inv * m).xy())?;
    Ok(k * x.push(1.0))
}

/// The positive roots of c0 + c1 s + c2 s², ascending.
fn positive_roots(c0: f64, c1: f64, c2: f64) -> Vec<f64> {
    let mut roots = if c2 == 0.0 {
        if c1 == 0.0 { vec![] } else { vec![-c0 / c1] }
    } else {
        let disc = c1 * c1 - 4.0 * c2 * c0;
        if disc < 0.0 {
            vec![]
        } else {
            let sq = disc.sqrt();
            vec![(-c1 - sq) / (2.0 * c2), (-c1 + sq) / (2.0 * c2)]
        }
    };
    roots.retain(|s| *s > 0.0 && s.is_finite());
    roots.sort_by(f64::total_cmp);
    roots
}

/// The root of `q` in [a, b], where q(a) > 0 ≥ q(b), to the last bit.
fn bisect(q: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    for _ in 0..2100 {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            break;
        }
        if q(m) > 0.0 { a = m } else { b = m }
    }
    b
}

#[cfg(test)]
/// A camera of the paper's rig at `center`, looking at (0, 0, 30): f = 800 px, 640 x 480, the
/// principal point at the centre (unit tests of several modules).
pub(crate) fn paper_rig_camera(center: [f64; 3]) -> Camera {
    let c = Vector3::from(center);
    let r = look_at_rotation(c, Vector3::new(0.0, 0.0, 30.0), Vector3::y()).unwrap();
    Camera::new(intrinsics(800.0, 800.0, 320.0, 240.0), r, c, 640.0, 480.0).unwrap()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_camera() -> Camera {
        paper_rig_camera([8.0, -5.0, 0.0])
    }

    const ENDOSCOPE: Distortion = Distortion {
        k1: -0.3,
        k2: 0.1,
        p1: 1e-3,
        p2: -2e-3,
        k3: 0.01,
    };

    #[test]
    fn the_fold_radius_is_where_the_radial_map_turns() {
        // 1 + 3 k1 r² = 0: r = √(2/3) at k1 = −0.5; 1 + 5 k2 r⁴ = 0: r = 2^¼ at k2 = −0.1.
        let only = |k1, k2| Distortion {
            k1,
            k2,
            ..Default::default()
        };
        assert!((only(-0.5, 0.0).fold_radius() - (2.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert!((only(0.0, -0.1).fold_radius() - 2f64.powf(0.25)).abs() < 1e-15);
        assert_eq!(only(0.1, 0.0).fold_radius(), f64::INFINITY);
        assert_eq!(Distortion::default().fold_radius(), f64::INFINITY);
        // k1 > 0 with k2 < 0: q(s) = 1 + 0.3 s − 0.5 s² has its root at s = (0.3 + √2.09)/1.
        let r = only(0.1, -0.1).fold_radius();
        assert!((r * r - (0.3 + 2.09f64.sqrt())).abs() < 1e-14, "{r}");
    }

    #[test]
    fn the_jacobian_is_the_derivative_and_undistortion_inverts() {
        let d = ENDOSCOPE;
        for (u, v) in [(0.3, -0.2), (-0.45, 0.35), (0.0, 0.0), (0.1, 0.5)] {
            let x = Vector2::new(u, v);
            let h = 1e-6;
            let j = d.jacobian(&x);
            for (c, e) in [Vector2::x(), Vector2::y()].iter().enumerate() {
                let fd = (d.distort(&(x + e * h)) - d.distort(&(x - e * h))) / (2.0 * h);
                assert!((fd - j.column(c)).norm() < 1e-9, "{x} {c}");
            }
            let back = d.undistort(&d.distort(&x)).unwrap();
            assert!((back - x).norm() < 1e-14, "{x}: {back}");
        }
        // No distortion: distort is the identity and undistort returns the point itself.
        let x = Vector2::new(0.2, -0.1);
        assert_eq!(Distortion::default().distort(&x), x);
        assert_eq!(Distortion::default().undistort(&x), Ok(x));
    }

    #[test]
    fn a_point_beyond_the_fold_does_not_undistort() {
        // k1 = −0.5: the radial map r (1 − r²/2) peaks at r_f = √(2/3) with r_d = 0.544; a
        // distorted radius of 0.6 has no preimage.
        let d = Distortion {
            k1: -0.5,
            ..Default::default()
        };
        assert_eq!(
            d.undistort(&Vector2::new(0.6, 0.0)),
            Err(UndistortError::NotConverged)
        );
        assert!(d.undistort(&Vector2::new(0.5, 0.0)).is_ok());
    }

    #[test]
    fn look_at_point_projects_to_principal_point() {
        let cam = paper_camera();
        let px = cam.project(&Vector3::new(0.0, 0.0, 30.0)).unwrap();
        assert!((px - Vector3::new(320.0, 240.0, 1.0)).norm() < 1e-9);
        assert!((cam.r.transpose() * cam.r - Matrix3::identity()).norm() < 1e-12);
        assert!((cam.r.determinant() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn points_behind_or_outside_are_not_visible() {
        let cam = paper_camera();
        assert!(cam.project(&Vector3::new(8.0, -5.0, -10.0)).is_none());
        assert!(cam.visible(&Vector3::new(0.0, 0.0, 30.0)).is_some());
        assert!(cam.visible(&Vector3::new(40.0, 0.0, 30.0)).is_none());
    }

    #[test]
    fn epipolar_constraint_holds_for_any_spot() {
        let cam = paper_camera();
        let e = cam.essential();
        let f = cam.fundamental();
        for p in [Vector3::new(1.0, 2.0, 30.0), Vector3::new(-3.0, 0.5, 25.0)] {
            let z = p.normalize();
            let px = cam.project(&p).unwrap();
            let x = cam.k_inv * px;
            assert!((z.dot(&(e * x))).abs() < 1e-9 * (e * x).norm());
            assert!((z.dot(&(f * px))).abs() < 1e-9 * (f * px).norm());
        }
    }

    #[test]
    fn pixel_velocity_matches_finite_difference() {
        let cam = paper_camera();
        let p = Vector3::new(1.0, 2.0, 30.0);
        let v = Vector3::new(0.3, -0.7, 0.2);
        let h = 1e-6;
        let fd =
            (cam.project(&(p + v * h)).unwrap() - cam.project(&(p - v * h)).unwrap()) / (2.0 * h);
        assert!((cam.pixel_velocity(&p, &v) - fd).norm() < 1e-5);
    }

    #[test]
    fn degenerate_layouts_are_rejected() {
        let c = Vector3::new(0.0, 0.0, 0.0);
        assert_eq!(
            look_at_rotation(c, c, Vector3::y()),
            Err(CameraError::LookAtIsCenter)
        );
        assert_eq!(
            look_at_rotation(c, Vector3::new(0.0, 5.0, 0.0), Vector3::y()),
            Err(CameraError::DownParallelToView)
        );
    }
}
