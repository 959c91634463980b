//! The pan/tilt mirror (docs/model.md, "Mirror" and "The closed loop, step by step"): `ż = 2 ω x z`, saturation,
//! the reachable cone, the beam update and the encoder reading.

use nalgebra::Vector3;

/// `ω = ½ z x ż` (27): the mirror rate that produces the beam velocity `ż`.
#[inline]
pub fn omega_from_beam_velocity(z: &Vector3<f64>, z_dot: &Vector3<f64>) -> Vector3<f64> {
    0.5 * z.cross(z_dot)
}

/// A mirror rate as its unit axis and magnitude: saturation and the beam update both need `|ω|`,
/// and trial.wgsl computes it once (there it keeps a square root and a division off the chain
/// from one step's state to the next).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rate {
    /// `ω / |ω|`; zero for `ω = 0`.
    pub axis: Vector3<f64>,
    pub magnitude: f64,
}

impl Rate {
    /// The rate as a vector, `ω`.
    pub fn vector(&self) -> Vector3<f64> {
        self.axis * self.magnitude
    }
}

/// `ω` scaled down to `|ω| <= max_rate`, keeping its direction.
#[inline]
pub fn saturate(omega: Vector3<f64>, max_rate: f64) -> Rate {
    let n = omega.norm();
    let axis = if n == 0.0 {
        Vector3::zeros()
    } else {
        omega / n
    };
    Rate {
        axis,
        magnitude: n.min(max_rate),
    }
}

/// Rodrigues: `v` rotated by `angle` about the unit axis `k`.
#[inline]
pub fn rotate_about(v: &Vector3<f64>, k: &Vector3<f64>, angle: f64) -> Vector3<f64> {
    rodrigues(v, k, angle.sin_cos())
}

/// Rodrigues with the angle's (sine, cosine) given.
#[inline]
fn rodrigues(v: &Vector3<f64>, k: &Vector3<f64>, (s, c): (f64, f64)) -> Vector3<f64> {
    v * c + k.cross(v) * s + k * (k.dot(v) * (1.0 - c))
}

/// `v` rotated by the rotation vector `rot` (axis `unit(rot)`, angle `|rot|`).
#[inline]
pub fn rotate(v: &Vector3<f64>, rot: &Vector3<f64>) -> Vector3<f64> {
    Rotation::of(rot).apply(v)
}

/// A rotation vector's axis and the sine and cosine of its angle, computed once for rotating
/// several vectors (a camera's three axes): [`Rotation::apply`] is [`rotate`] bit for bit.
#[derive(Clone, Copy, Debug)]
pub struct Rotation {
    /// `None` for the zero rotation.
    axis_sin_cos: Option<(Vector3<f64>, (f64, f64))>,
}

impl Rotation {
    pub const IDENTITY: Rotation = Rotation { axis_sin_cos: None };

    #[inline]
    pub fn of(rot: &Vector3<f64>) -> Self {
        let angle = rot.norm();
        Rotation {
            axis_sin_cos: (angle != 0.0).then(|| (rot / angle, angle.sin_cos())),
        }
    }

    #[inline]
    pub fn apply(&self, v: &Vector3<f64>) -> Vector3<f64> {
        match &self.axis_sin_cos {
            None => *v,
            Some((k, sc)) => rodrigues(v, k, *sc),
        }
    }
}

/// One step of the beam: `z_{k+1} = Rot(2 ω dt) z_k`, renormalised.
#[inline]
pub fn advance(z: &Vector3<f64>, rate: &Rate, dt: f64) -> Vector3<f64> {
    rotate_about(z, &rate.axis, 2.0 * rate.magnitude * dt).normalize()
}

/// Whether the beam is inside the cone of half-angle `θ_max` around `z_nom = (0, 0, 1)`, given
/// `cos θ_max`.
#[inline]
pub fn within_range(z: &Vector3<f64>, cos_range: f64) -> bool {
    z.z >= cos_range
}

/// An orthonormal pair perpendicular to the unit vector `z`: `a = unit(z x e)`, `b = z x a`,
/// with `e = x` unless `z` is close to it, then `e = y`. Both backends use the same pair, so the
/// same noise words give the same encoder error.
#[inline]
pub fn perpendicular_basis(z: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let e = if z.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let a = z.cross(&e).normalize();
    (a, z.cross(&a))
}

/// The encoder's reading `ẑ = Rot(ε) z`, `ε = σ (n0 a + n1 b)` perpendicular to `z`.
#[inline]
pub fn encoder_reading(z: &Vector3<f64>, sigma: f64, n0: f64, n1: f64) -> Vector3<f64> {
    if sigma == 0.0 {
        return *z;
    }
    let (a, b) = perpendicular_basis(z);
    rotate(z, &((a * n0 + b * n1) * sigma)).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn omega_reproduces_the_beam_velocity() {
        let z = Vector3::new(0.1, -0.2, 1.0).normalize();
        let raw = Vector3::new(0.3, 0.5, -0.1);
        let z_dot = raw - z * z.dot(&raw);
        let omega = omega_from_beam_velocity(&z, &z_dot);
        // (26): ż = 2 ω x z.
        assert!((2.0 * omega.cross(&z) - z_dot).norm() < 1e-15);
    }

    #[test]
    fn saturation_scales_the_vector() {
        let w = Vector3::new(30.0, 40.0, 0.0);
        let unsaturated = saturate(w, 100.0);
        assert_eq!(unsaturated.magnitude, 50.0);
        assert!((unsaturated.vector() - w).norm() < 1e-12);
        let s = saturate(w, 5.0);
        assert!((s.axis - Vector3::new(0.6, 0.8, 0.0)).norm() < 1e-15);
        assert!((s.vector() - Vector3::new(3.0, 4.0, 0.0)).norm() < 1e-12);
        assert_eq!(saturate(Vector3::zeros(), 5.0).vector(), Vector3::zeros());
    }

    #[test]
    fn advance_rotates_by_twice_the_mirror_angle() {
        let z = Vector3::z();
        let omega = Vector3::new(0.0, 0.25, 0.0);
        let next = advance(&z, &saturate(omega, 1.0), 0.1);
        // A mirror turn of 0.025 rad turns the beam by 0.05 rad about y.
        assert!((next - Vector3::new(0.05f64.sin(), 0.0, 0.05f64.cos())).norm() < 1e-15);
    }

    #[test]
    fn encoder_error_is_perpendicular_and_of_the_drawn_size() {
        let z = Vector3::new(0.2, 0.1, 1.0).normalize();
        let (a, b) = perpendicular_basis(&z);
        assert!(a.dot(&z).abs() < 1e-15 && b.dot(&z).abs() < 1e-15 && a.dot(&b).abs() < 1e-15);
        let read = encoder_reading(&z, 1e-3, 3.0, 4.0);
        assert!((z.dot(&read).acos() - 5e-3).abs() < 1e-9);
    }

    #[test]
    fn range_is_a_cone_around_nominal() {
        let cos = 30f64.to_radians().cos();
        assert!(within_range(&Vector3::new(0.5, 0.0, 1.0).normalize(), cos));
        assert!(!within_range(&Vector3::new(0.6, 0.0, 1.0).normalize(), cos));
    }
}
