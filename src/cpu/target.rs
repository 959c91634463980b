//! The spot's reference on the surface: a fixed target (regulation) or a point moving along a
//! circle or a line (tracking). Paths are laid out in the tangent plane at their anchor point
//! and carried onto the surface along the ray from the pivot; the surface is taken at rest
//! (`t = 0`), as docs/model.md does for the regulation target.

use super::surface::Surface;
use nalgebra::Vector3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TargetPath {
    /// Regulation: the surface point on the beam `beam`.
    Fixed { beam: Vector3<f64> },
    /// `Q(t) = center + radius (cos φ(t) e1 + sin φ(t) e2)`, `φ(t) = phase + (speed/radius) t`.
    Circle {
        center: Vector3<f64>,
        e1: Vector3<f64>,
        e2: Vector3<f64>,
        radius: f64,
        speed: f64,
        phase: f64,
    },
    /// `Q(t) = origin + speed t direction`.
    Line {
        origin: Vector3<f64>,
        direction: Vector3<f64>,
        speed: f64,
    },
}

/// The reference point and its velocity at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reference {
    pub point: Vector3<f64>,
    pub velocity: Vector3<f64>,
}

impl TargetPath {
    pub fn is_tracking(&self) -> bool {
        !matches!(self, TargetPath::Fixed { .. })
    }

    /// The path point `Q(t)` in its tangent plane and `Q̇(t)`.
    fn plane_point(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        match *self {
            TargetPath::Fixed { beam } => (beam, Vector3::zeros()),
            TargetPath::Circle {
                center,
                e1,
                e2,
                radius,
                speed,
                phase,
            } => {
                let rate = speed / radius;
                let (s, c) = (phase + rate * t).sin_cos();
                (
                    center + (e1 * c + e2 * s) * radius,
                    (e2 * c - e1 * s) * (radius * rate),
                )
            }
            TargetPath::Line {
                origin,
                direction,
                speed,
            } => (origin + direction * (speed * t), direction * speed),
        }
    }

    /// `P*(t)` on the surface, with `Ṗ*` from implicit differentiation of the ray-surface
    /// intersection: `P = d u`, `ḋ = -d (g·u̇) / (g·u)` with `g` the surface normal at `P`.
    /// `None` when the ray through `Q(t)` misses the surface.
    pub fn reference(&self, surface: &Surface, t: f64) -> Option<Reference> {
        let (q, q_dot) = self.plane_point(t);
        let q_norm = q.norm();
        let u = q / q_norm;
        let d = surface.intersect(&u, 0.0)?;
        let point = u * d;
        let u_dot = (q_dot - u * u.dot(&q_dot)) / q_norm;
        let g = surface.normal(&point, 0.0);
        let d_dot = -d * g.dot(&u_dot) / g.dot(&u);
        Some(Reference {
            point,
            velocity: u * d_dot + u_dot * d,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cpu::surface::Shape;

    fn sphere() -> Surface {
        Surface::at_rest(Shape::sphere(Vector3::new(0.0, 0.0, 45.0), 16.0).unwrap())
    }

    #[test]
    fn fixed_target_does_not_move() {
        let r = TargetPath::Fixed {
            beam: Vector3::new(0.1, 0.0, 1.0),
        }
        .reference(&sphere(), 3.0)
        .unwrap();
        assert_eq!(r.velocity, Vector3::zeros());
        assert!(sphere().residual(&r.point, 0.0).abs() < 1e-12);
    }

    #[test]
    fn velocity_matches_finite_difference_on_a_curved_surface() {
        let s = sphere();
        let p = s.intersect(&Vector3::z(), 0.0).unwrap() * Vector3::z();
        let n = s.normal(&p, 0.0);
        let e1 = (Vector3::x() - n * n.x).normalize();
        let paths = [
            TargetPath::Circle {
                center: p,
                e1,
                e2: n.cross(&e1),
                radius: 2.0,
                speed: 5.0,
                phase: 0.3,
            },
            TargetPath::Line {
                origin: p,
                direction: e1,
                speed: 4.0,
            },
        ];
        for path in paths {
            for t in [0.0, 0.2, 0.7] {
                let r = path.reference(&s, t).unwrap();
                assert!(s.residual(&r.point, 0.0).abs() < 1e-9);
                let h = 1e-6;
                let fd = (path.reference(&s, t + h).unwrap().point
                    - path.reference(&s, t - h).unwrap().point)
                    / (2.0 * h);
                assert!((r.velocity - fd).norm() < 1e-6, "{path:?} at {t}");
            }
        }
    }

    #[test]
    fn circle_on_a_plane_keeps_its_speed() {
        let s = Surface::at_rest(Shape::plane(Vector3::z(), 30.0).unwrap());
        let path = TargetPath::Circle {
            center: Vector3::new(0.0, 0.0, 30.0),
            e1: Vector3::x(),
            e2: Vector3::y(),
            radius: 3.0,
            speed: 6.0,
            phase: 0.0,
        };
        for t in [0.0, 0.4, 1.1] {
            let r = path.reference(&s, t).unwrap();
            assert!((r.velocity.norm() - 6.0).abs() < 1e-9);
            assert!(((r.point - Vector3::new(0.0, 0.0, 30.0)).norm() - 3.0).abs() < 1e-9);
        }
    }
}
