//! Tissue surfaces (docs/model.md, "Surfaces"): where the beam from the pivot meets them, how far a
//! point is from them, their normals, and their physiological motion.

use nalgebra::Vector3;
use std::f64::consts::TAU;

/// `n·P = δ` with `n` a unit vector. Also the form in which a law estimates the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    pub normal: Vector3<f64>,
    pub distance: f64,
}

/// Translation of the whole surface along its reference direction by `a sin(2π f t + φ)`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Motion {
    pub amplitude: f64,
    pub frequency: f64,
    pub phase: f64,
}

impl Motion {
    #[inline]
    pub fn offset(&self, t: f64) -> f64 {
        // Most surfaces do not move: no sine per step for them.
        if self.amplitude == 0.0 {
            return 0.0;
        }
        self.amplitude * (TAU * self.frequency * t + self.phase).sin()
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    Plane(Plane),
    Sphere {
        center: Vector3<f64>,
        radius: f64,
    },
    Cylinder {
        point: Vector3<f64>,
        axis: Vector3<f64>,
        radius: f64,
    },
    /// The base plane displaced along its normal by `A sin(2π ξ/Λ) sin(2π η/Λ)`, with
    /// `ξ = e1·P`, `η = e2·P` (in-plane coordinates from the point `δ n`).
    Bumps {
        base: Plane,
        amplitude: f64,
        wavelength: f64,
        e1: Vector3<f64>,
        e2: Vector3<f64>,
    },
}

/// Why a surface cannot be built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SurfaceError {
    ZeroVector,
    NonPositiveRadius,
    NonPositiveWavelength,
    /// The bumps' in-plane axes are built from the R0 x axis, which must not be the normal.
    NormalAlongX,
    /// A sphere centred on the pivot or a cylinder whose axis passes through it has no
    /// reference direction for motion.
    NoMotionDirection,
}

/// A shape with its motion. Every query takes the time `t`, because the shape moves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Surface {
    pub shape: Shape,
    pub motion: Motion,
    /// Unit reference direction of the motion.
    pub direction: Vector3<f64>,
}

/// Residual below which a bumps intersection is accepted (docs/model.md: 1e-9 mm in f64).
pub const BUMPS_RESIDUAL_TOL: f64 = 1e-9;

impl Shape {
    pub fn plane(normal: Vector3<f64>, distance: f64) -> Result<Self, SurfaceError> {
        Ok(Shape::Plane(Plane {
            normal: unit(normal)?,
            distance,
        }))
    }

    pub fn sphere(center: Vector3<f64>, radius: f64) -> Result<Self, SurfaceError> {
        positive_radius(radius)?;
        Ok(Shape::Sphere { center, radius })
    }

    pub fn cylinder(
        point: Vector3<f64>,
        axis: Vector3<f64>,
        radius: f64,
    ) -> Result<Self, SurfaceError> {
        positive_radius(radius)?;
        Ok(Shape::Cylinder {
            point,
            axis: unit(axis)?,
            radius,
        })
    }

    pub fn bumps(
        normal: Vector3<f64>,
        distance: f64,
        amplitude: f64,
        wavelength: f64,
    ) -> Result<Self, SurfaceError> {
        if !(wavelength > 0.0) {
            return Err(SurfaceError::NonPositiveWavelength);
        }
        let n = unit(normal)?;
        let x = Vector3::x();
        let e1 = x - n * x.dot(&n);
        if e1.norm() < 1e-9 {
            return Err(SurfaceError::NormalAlongX);
        }
        let e1 = e1.normalize();
        Ok(Shape::Bumps {
            base: Plane {
                normal: n,
                distance,
            },
            amplitude,
            wavelength,
            e1,
            e2: n.cross(&e1),
        })
    }

    /// Reference direction of motion (docs/model.md): `n`, `unit(s)`, or `unit(a - (a·u) u)`.
    fn motion_direction(&self) -> Result<Vector3<f64>, SurfaceError> {
        match *self {
            Shape::Plane(p) | Shape::Bumps { base: p, .. } => Ok(p.normal),
            Shape::Sphere { center, .. } => {
                unit(center).map_err(|_| SurfaceError::NoMotionDirection)
            }
            Shape::Cylinder { point, axis, .. } => {
                unit(point - axis * point.dot(&axis)).map_err(|_| SurfaceError::NoMotionDirection)
            }
        }
    }

    /// Signed distance-like residual of a point of the shape at rest (0 on the surface).
    pub fn residual(&self, q: &Vector3<f64>) -> f64 {
        match *self {
            Shape::Plane(p) => p.normal.dot(q) - p.distance,
            Shape::Sphere { center, radius } => (q - center).norm() - radius,
            Shape::Cylinder {
                point,
                axis,
                radius,
            } => {
                let m = q - point;
                (m - axis * m.dot(&axis)).norm() - radius
            }
            Shape::Bumps {
                base,
                amplitude,
                wavelength,
                e1,
                e2,
            } => {
                let k = TAU / wavelength;
                base.normal.dot(q)
                    - base.distance
                    - amplitude * (k * e1.dot(q)).sin() * (k * e2.dot(q)).sin()
            }
        }
    }

    /// Gradient of the residual (not normalised).
    pub fn gradient(&self, q: &Vector3<f64>) -> Vector3<f64> {
        match *self {
            Shape::Plane(p) => p.normal,
            Shape::Sphere { center, .. } => q - center,
            Shape::Cylinder { point, axis, .. } => {
                let m = q - point;
                m - axis * m.dot(&axis)
            }
            Shape::Bumps {
                base,
                amplitude,
                wavelength,
                e1,
                e2,
            } => {
                let k = TAU / wavelength;
                let (a, b) = (k * e1.dot(q), k * e2.dot(q));
                base.normal
                    - (e1 * (a.cos() * b.sin()) + e2 * (a.sin() * b.cos())) * (amplitude * k)
            }
        }
    }

    /// Smallest positive `t` with `o + t z` on the shape at rest.
    pub fn intersect(&self, o: &Vector3<f64>, z: &Vector3<f64>) -> Option<f64> {
        match *self {
            Shape::Plane(p) => {
                let t = (p.distance - p.normal.dot(o)) / p.normal.dot(z);
                (t > 0.0 && t.is_finite()).then_some(t)
            }
            Shape::Sphere { center, radius } => {
                let m = o - center;
                smallest_positive_root(1.0, m.dot(z), m.norm_squared() - radius * radius)
            }
            Shape::Cylinder {
                point,
                axis,
                radius,
            } => {
                let m = o - point;
                let mp = m - axis * m.dot(&axis);
                let zp = z - axis * z.dot(&axis);
                smallest_positive_root(
                    zp.norm_squared(),
                    mp.dot(&zp),
                    mp.norm_squared() - radius * radius,
                )
            }
            Shape::Bumps {
                base, amplitude, ..
            } => self.intersect_bumps(o, z, base, amplitude.abs()),
        }
    }

    /// Brackets the first sign change of the residual inside the slab `|n·P - δ| <= |A|`, then
    /// refines it by safeguarded Newton. No sign change means the ray misses.
    fn intersect_bumps(
        &self,
        o: &Vector3<f64>,
        z: &Vector3<f64>,
        base: Plane,
        amplitude: f64,
    ) -> Option<f64> {
        let Shape::Bumps {
            wavelength, e1, e2, ..
        } = *self
        else {
            unreachable!("intersect_bumps is only called on bumps")
        };
        let nz = base.normal.dot(z);
        if !(nz > 0.0) {
            return None;
        }
        let no = base.normal.dot(o);
        let lo = ((base.distance - amplitude - no) / nz).max(0.0);
        let hi = (base.distance + amplitude - no) / nz;
        if !(hi > lo) {
            return (hi == lo && hi > 0.0).then_some(hi);
        }
        // Enough samples that the bump pattern advances at most π/8 in phase between two.
        let phase = TAU / wavelength * (e1.dot(z).abs() + e2.dot(z).abs()) * (hi - lo);
        let segments = (phase / (std::f64::consts::PI / 8.0))
            .ceil()
            .clamp(8.0, 1024.0) as u32;
        let g = |t: f64| self.residual(&(o + z * t));
        let mut a = lo;
        let mut ga = g(a);
        // The ray may meet the surface where the slab begins (the bottom of a trough): rounding
        // may leave that residual of either sign, so no sign change would show it.
        if ga.abs() < BUMPS_RESIDUAL_TOL {
            return (a > 0.0).then_some(a);
        }
        for i in 1..=segments {
            let b = lo + (hi - lo) * f64::from(i) / f64::from(segments);
            let gb = g(b);
            if ga.signum() != gb.signum() {
                return self.refine_root(o, z, a, b, ga);
            }
            a = b;
            ga = gb;
        }
        // Or where it ends (the top of a crest), with the same rounding.
        (ga.abs() < BUMPS_RESIDUAL_TOL).then_some(a)
    }

    /// Safeguarded Newton on `[a, b]`, where the residual changes sign.
    fn refine_root(
        &self,
        o: &Vector3<f64>,
        z: &Vector3<f64>,
        mut a: f64,
        mut b: f64,
        ga: f64,
    ) -> Option<f64> {
        let rising = ga < 0.0;
        let mut t = 0.5 * (a + b);
        for _ in 0..100 {
            let q = o + z * t;
            let r = self.residual(&q);
            if r.abs() < 0.01 * BUMPS_RESIDUAL_TOL {
                return Some(t);
            }
            if (r < 0.0) == rising {
                a = t;
            } else {
                b = t;
            }
            let newton = t - r / self.gradient(&q).dot(z);
            t = if newton > a && newton < b {
                newton
            } else {
                0.5 * (a + b)
            };
            if b - a <= f64::EPSILON * b {
                break;
            }
        }
        (self.residual(&(o + z * t)).abs() < BUMPS_RESIDUAL_TOL).then_some(t)
    }
}

/// Smallest positive root of `a t² + 2 b t + c`, in the cancellation-free form.
fn smallest_positive_root(a: f64, b: f64, c: f64) -> Option<f64> {
    let disc = b * b - a * c;
    if !(disc >= 0.0) || a == 0.0 {
        return None;
    }
    let q = -(b + b.signum() * disc.sqrt());
    let (r1, r2) = if q == 0.0 { (0.0, 0.0) } else { (q / a, c / q) };
    let (lo, hi) = if r1 < r2 { (r1, r2) } else { (r2, r1) };
    if lo > 0.0 {
        Some(lo)
    } else if hi > 0.0 {
        Some(hi)
    } else {
        None
    }
}

fn unit(v: Vector3<f64>) -> Result<Vector3<f64>, SurfaceError> {
    let n = v.norm();
    if n > 1e-12 && n.is_finite() {
        Ok(v / n)
    } else {
        Err(SurfaceError::ZeroVector)
    }
}

fn positive_radius(r: f64) -> Result<(), SurfaceError> {
    if r > 0.0 {
        Ok(())
    } else {
        Err(SurfaceError::NonPositiveRadius)
    }
}

impl Surface {
    pub fn new(shape: Shape, motion: Motion) -> Result<Self, SurfaceError> {
        let direction = if motion.amplitude == 0.0 {
            shape.motion_direction().unwrap_or_else(|_| Vector3::z())
        } else {
            shape.motion_direction()?
        };
        Ok(Self {
            shape,
            motion,
            direction,
        })
    }

    pub fn at_rest(shape: Shape) -> Self {
        Self::new(shape, Motion::default()).expect("a surface without motion needs no direction")
    }

    #[inline]
    fn translation(&self, t: f64) -> Vector3<f64> {
        self.direction * self.motion.offset(t)
    }

    /// Distance `d` from the pivot along the unit beam `z` to the surface at time `t`.
    #[inline]
    pub fn intersect(&self, z: &Vector3<f64>, t: f64) -> Option<f64> {
        self.shape.intersect(&-self.translation(t), z)
    }

    pub fn residual(&self, p: &Vector3<f64>, t: f64) -> f64 {
        self.shape.residual(&(p - self.translation(t)))
    }

    /// Unit normal at a surface point, oriented away from the pivot (so `n·P > 0` nearby).
    pub fn normal(&self, p: &Vector3<f64>, t: f64) -> Vector3<f64> {
        let g = self.shape.gradient(&(p - self.translation(t))).normalize();
        if g.dot(p) < 0.0 { -g } else { g }
    }

    /// The tangent plane at a surface point: what a law that needs a plane believes there.
    pub fn tangent_plane(&self, p: &Vector3<f64>, t: f64) -> Plane {
        let normal = self.normal(p, t);
        Plane {
            normal,
            distance: normal.dot(p),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cpu::rng::{NoiseKey, Stream, draw, uniform_open};

    fn paper_plane() -> Shape {
        Shape::plane(
            Vector3::new(-(0.3f64).sin(), 0.0, (0.3f64).cos()),
            30.0 * (0.3f64).cos(),
        )
        .unwrap()
    }

    fn shapes() -> Vec<Shape> {
        vec![
            paper_plane(),
            Shape::sphere(Vector3::new(0.0, 0.0, 45.0), 16.0).unwrap(),
            Shape::cylinder(
                Vector3::new(0.0, 0.0, 40.0),
                Vector3::new(0.0, 1.0, 0.1),
                12.0,
            )
            .unwrap(),
            Shape::bumps(Vector3::new(-0.2, 0.1, 1.0), 30.0, 1.5, 6.0).unwrap(),
        ]
    }

    /// Beam directions in a 40° cone around z, from the project's own generator.
    fn random_beams(n: u32) -> impl Iterator<Item = Vector3<f64>> {
        (0..n).map(|i| {
            let w = draw(NoiseKey { seed: 99, trial: i }, Stream::PixelNoise, 0);
            let theta = 40f64.to_radians() * uniform_open(w[0]).sqrt();
            let phi = TAU * uniform_open(w[1]);
            Vector3::new(
                theta.sin() * phi.cos(),
                theta.sin() * phi.sin(),
                theta.cos(),
            )
        })
    }

    #[test]
    fn hit_points_lie_on_the_surface() {
        for shape in shapes() {
            let motion = Motion {
                amplitude: 0.5,
                frequency: 1.3,
                phase: 0.2,
            };
            let surface = Surface::new(shape, motion).unwrap();
            let mut hits = 0;
            for (i, z) in random_beams(2000).enumerate() {
                let t = i as f64 * 1e-3;
                if let Some(d) = surface.intersect(&z, t) {
                    hits += 1;
                    let r = surface.residual(&(z * d), t);
                    assert!(r.abs() < 1e-9, "{shape:?}: residual {r} at z = {z}");
                }
            }
            // The sphere covers about a quarter of the 40° cone; the others almost all of it.
            assert!(hits > 400, "{shape:?}: only {hits} hits");
        }
    }

    #[test]
    fn hit_is_the_first_crossing() {
        // The near side of the sphere, not the far side.
        let s = Surface::at_rest(Shape::sphere(Vector3::new(0.0, 0.0, 45.0), 16.0).unwrap());
        assert!((s.intersect(&Vector3::z(), 0.0).unwrap() - 29.0).abs() < 1e-12);
        // From inside a sphere the only positive root is in front.
        let inside = Surface::at_rest(
            Shape::sphere(Vector3::zeros(), 10.0).unwrap_or_else(|_| unreachable!()),
        );
        assert!((inside.intersect(&Vector3::z(), 0.0).unwrap() - 10.0).abs() < 1e-12);
        // Steep bumps (slopes up to 3): the first root along the ray, nothing solid before it.
        let bumps = Surface::at_rest(Shape::bumps(Vector3::z(), 30.0, 2.0, 4.0).unwrap());
        for z in random_beams(300) {
            let d = bumps.intersect(&z, 0.0).unwrap();
            let before = (1..200).map(|i| bumps.residual(&(z * (d * f64::from(i) / 200.0)), 0.0));
            assert!(
                before.into_iter().all(|r| r < 0.0),
                "crossing before d = {d}"
            );
        }
    }

    #[test]
    fn misses_are_reported() {
        let sphere = Surface::at_rest(Shape::sphere(Vector3::new(0.0, 0.0, 45.0), 16.0).unwrap());
        assert_eq!(
            sphere.intersect(&Vector3::new(1.0, 0.0, 0.2).normalize(), 0.0),
            None
        );
        let plane = Surface::at_rest(paper_plane());
        assert_eq!(plane.intersect(&-Vector3::z(), 0.0), None);
        let cylinder = Surface::at_rest(
            Shape::cylinder(Vector3::new(0.0, 0.0, 40.0), Vector3::y(), 5.0).unwrap(),
        );
        assert_eq!(cylinder.intersect(&Vector3::y(), 0.0), None);
        let bumps = Surface::at_rest(Shape::bumps(Vector3::z(), 30.0, 1.0, 5.0).unwrap());
        assert_eq!(
            bumps.intersect(&Vector3::new(1.0, 0.0, -0.1).normalize(), 0.0),
            None
        );
    }

    #[test]
    fn flat_bumps_equal_the_plane() {
        let n = Vector3::new(-(0.3f64).sin(), 0.0, (0.3f64).cos());
        let delta = 30.0 * (0.3f64).cos();
        let plane = Surface::at_rest(Shape::plane(n, delta).unwrap());
        let bumps = Surface::at_rest(Shape::bumps(n, delta, 0.0, 5.0).unwrap());
        for z in random_beams(500) {
            let (dp, db) = (plane.intersect(&z, 0.0), bumps.intersect(&z, 0.0));
            assert_eq!(dp.is_some(), db.is_some());
            if let (Some(dp), Some(db)) = (dp, db) {
                assert!((dp - db).abs() < 1e-9, "{dp} vs {db}");
            }
        }
    }

    #[test]
    fn motion_translates_along_the_reference_direction() {
        let motion = Motion {
            amplitude: 2.0,
            frequency: 1.0,
            phase: 0.0,
        };
        let s = Surface::new(
            Shape::sphere(Vector3::new(0.0, 0.0, 45.0), 16.0).unwrap(),
            motion,
        )
        .unwrap();
        // A quarter period: the sphere has moved 2 mm away from the pivot.
        assert!((s.intersect(&Vector3::z(), 0.25).unwrap() - 31.0).abs() < 1e-12);
        assert!(Surface::new(Shape::sphere(Vector3::zeros(), 5.0).unwrap(), motion).is_err());
    }

    #[test]
    fn normals_face_away_from_the_pivot() {
        for shape in shapes() {
            let s = Surface::at_rest(shape);
            for z in random_beams(50) {
                if let Some(d) = s.intersect(&z, 0.0) {
                    let p = z * d;
                    let plane = s.tangent_plane(&p, 0.0);
                    assert!(plane.normal.dot(&z) > 0.0);
                    assert!((plane.normal.dot(&p) - plane.distance).abs() < 1e-9);
                }
            }
        }
    }
}
