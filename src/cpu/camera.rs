//! Pinhole cameras of the rig (docs/model.md, "Cameras"): look-at construction, projection, visibility,
//! and the laser-to-camera epipolar geometry the laws use.

use nalgebra::{Matrix3, Vector2, Vector3};

/// A calibrated pinhole camera. `r` has the camera axes (x, y, z) as columns, expressed in R0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub k: Matrix3<f64>,
    pub k_inv: Matrix3<f64>,
    pub r: Matrix3<f64>,
    pub c: Vector3<f64>,
    pub width: f64,
    pub height: f64,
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
        })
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

    /// The pixel of a point when the camera sees it (in front and inside the image).
    #[inline]
    pub fn visible(&self, p: &Vector3<f64>) -> Option<Vector3<f64>> {
        self.project(p).filter(|px| self.in_image(px))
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

/// A camera of the paper's rig at `center`, looking at (0, 0, 30): f = 800 px, 640 x 480, the
/// principal point at the centre (unit tests of several modules).
#[cfg(test)]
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
