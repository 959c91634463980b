//! The optimal stereo correction of a measured pair (docs/model.md, "Stereo spot correction"):
//! the pair `(m0', m1')` nearest the measured `(m0, m1)` in `|m0' − m0|² + |m1' − m1|²` that
//! satisfies `m̃1'ᵀ F₀₁ m̃0' = 0`, by Hartley and Sturm's polynomial method (Hartley &
//! Zisserman, *Multiple View Geometry*, 2nd ed., algorithm 12.1), as OpenCV's `correctMatches`
//! computes it.
//!
//! The steps, with `x = m0`, `x' = m1`:
//! 1. translate each image so that its measured point is the origin;
//! 2. scale both images by one factor `k` so that the epipoles lie at distances whose product
//!    is 1 (the cost scales by `k²` in both images alike, so the optimum is the same; without it
//!    the sextic's leading coefficient, `∝ f⁴`, is 1e-14 for epipoles 3000 px away, and its
//!    roots span fourteen decades — too many for f32);
//! 3. rotate each image so that its epipole is `(1, 0, f)`;
//! 4. the pencils of epipolar lines are then `(t f, 1, −t)` and `F (0, t, 1)ᵀ`, and the cost is
//!    `s(t) = t²/(1 + f²t²) + (ct + d)²/((at + b)² + f'²(ct + d)²)`, whose stationary points
//!    are the real roots of the sextic `g(t) = t((at + b)² + f'²(ct + d)²)² − (ad − bc)(1 +
//!    f²t²)²(at + b)(ct + d)`;
//! 5. every root of `g` (Durand–Kerner) is a candidate through its real part, as is `t = ∞`;
//!    the one of least cost gives the two lines, and each corrected point is the foot of the
//!    origin on its line, taken back through the rotation, scale and translation.
//!
//! A measured point at its image's epipole leaves step 3 undefined: the pair is then kept
//! uncorrected and the trial counts it. shaders/stereo.wgsl is the same in f32.

use nalgebra::{Matrix3, Vector2, Vector3};

/// What the correction needs of the believed rig: `F₀₁` (`m̃1ᵀ F₀₁ m̃0 = 0`) and its epipoles,
/// `F₀₁ e0 = 0` and `F₀₁ᵀ e1 = 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StereoPair {
    pub f: Matrix3<f64>,
    pub e0: Vector3<f64>,
    pub e1: Vector3<f64>,
}

impl StereoPair {
    /// From a rank-2 `F₀₁`: the epipoles are the null vectors, each the largest cross product
    /// of two of its rows (columns), which a rank-2 matrix makes exact.
    pub fn of(f: Matrix3<f64>) -> Option<StereoPair> {
        let f = f / f.norm();
        let null = |a: Vector3<f64>, b: Vector3<f64>, c: Vector3<f64>| {
            [a.cross(&b), b.cross(&c), c.cross(&a)]
                .into_iter()
                .max_by(|x, y| x.norm_squared().total_cmp(&y.norm_squared()))
                .filter(|v| v.norm() > 1e-12)
                .map(|v| v.normalize())
        };
        let rows = |m: &Matrix3<f64>| {
            (
                m.row(0).transpose(),
                m.row(1).transpose(),
                m.row(2).transpose(),
            )
        };
        let (r0, r1, r2) = rows(&f);
        let (c0, c1, c2) = rows(&f.transpose());
        Some(StereoPair {
            f,
            e0: null(r0, r1, r2)?,
            e1: null(c0, c1, c2)?,
        })
    }

    /// `F₀₁ = K̂₁⁻ᵀ [t]x R K̂₀⁻¹` with `R = R̂₁ᵀ R̂₀`, `t = R̂₁ᵀ (Ĉ₀ − Ĉ₁)` (docs/model.md): camera
    /// `i` with intrinsics `k_i`, axes `r_i` (columns, in R0) and centre `c_i`.
    pub fn of_cameras(
        k0: &Matrix3<f64>,
        r0: &Matrix3<f64>,
        c0: &Vector3<f64>,
        k1: &Matrix3<f64>,
        r1: &Matrix3<f64>,
        c1: &Vector3<f64>,
    ) -> Option<StereoPair> {
        let r = r1.transpose() * r0;
        let t = r1.transpose() * (c0 - c1);
        let k0_inv = k0.try_inverse()?;
        let k1_inv = k1.try_inverse()?;
        StereoPair::of(k1_inv.transpose() * t.cross_matrix() * r * k0_inv)
    }
}

/// `g(t)`'s seven coefficients, lowest first, expanded by hand: with
/// `q = (at + b)² + f'²(ct + d)² = q0 + q1 t + q2 t²`, `t q²` has `q0², 2 q0 q1, q1² + 2 q0 q2,
/// 2 q1 q2, q2²` at degrees 1 to 5, and `(1 + f²t²)²(at + b)(ct + d)` has `bd, ad + bc,
/// ac + 2f²bd, 2f²(ad + bc), 2f²ac + f⁴bd, f⁴(ad + bc), f⁴ac` at degrees 0 to 6.
pub fn sextic(a: f64, b: f64, c: f64, d: f64, f0: f64, f1: f64) -> [f64; 7] {
    let (ff0, ff1) = (f0 * f0, f1 * f1);
    let q0 = b * b + ff1 * d * d;
    let q1 = 2.0 * (a * b + ff1 * c * d);
    let q2 = a * a + ff1 * c * c;
    let k = a * d - b * c;
    let (bd, ac, cross) = (b * d, a * c, a * d + b * c);
    [
        -k * bd,
        q0 * q0 - k * cross,
        2.0 * q0 * q1 - k * (ac + 2.0 * ff0 * bd),
        q1 * q1 + 2.0 * q0 * q2 - k * 2.0 * ff0 * cross,
        2.0 * q1 * q2 - k * (2.0 * ff0 * ac + ff0 * ff0 * bd),
        q2 * q2 - k * ff0 * ff0 * cross,
        -k * ff0 * ff0 * ac,
    ]
}

/// The simultaneous iteration stops when no root moves by more than this, relatively, or after
/// so many rounds: a double root converges only linearly, and the candidate that wins is
/// polished by Newton's method afterwards ([`polish`]), so the others need not be exact.
const ROOT_TOLERANCE: f64 = 1e-10;
const ROOT_ITERATIONS: usize = 100;

/// The roots of `c[0] + … + c[n] tⁿ`, as (re, im), by Durand and Kerner's simultaneous
/// iteration:
/// - leading coefficients below `1e-12` of the largest are dropped (their roots lie beyond any
///   line the cost can prefer to `t = ∞`, which is a candidate of its own);
/// - zero low coefficients are roots at 0, given exactly;
/// - the iteration starts from the Newton polygon's radii (the upper convex hull of
///   `(k, ln |c_k|)`: an edge from `i` to `j` holds `j − i` roots of modulus about
///   `(|c_i| / |c_j|)^(1/(j−i))`), as MPSolve does: the sextic's roots span many decades (about
///   1e-5 to 3e4 on the paper rig), and from one circle the iteration would take hundreds of
///   steps to separate them.
pub fn roots(c: &[f64]) -> Vec<(f64, f64)> {
    let scale = c.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    if scale == 0.0 {
        return Vec::new();
    }
    let mut n = c.len() - 1;
    while n > 0 && c[n].abs() <= 1e-12 * scale {
        n -= 1;
    }
    let zeros = c[..n].iter().take_while(|x| **x == 0.0).count();
    let mut out = vec![(0.0, 0.0); zeros];
    let c = &c[zeros..=n];
    let n = c.len() - 1;
    if n == 0 {
        return out;
    }
    let monic: Vec<f64> = c.iter().map(|x| x / c[n]).collect();
    let mut z = newton_polygon_start(&monic);
    let mul = |a: (f64, f64), b: (f64, f64)| (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
    for _ in 0..ROOT_ITERATIONS {
        let mut moved = 0.0_f64;
        for i in 0..n {
            // Horner's p(z_i), then the product of (z_i - z_j).
            let mut p = (1.0, 0.0);
            for k in (0..n).rev() {
                p = mul(p, z[i]);
                p.0 += monic[k];
            }
            let mut den = (1.0, 0.0);
            for j in 0..n {
                if j != i {
                    den = mul(den, (z[i].0 - z[j].0, z[i].1 - z[j].1));
                }
            }
            let d2 = den.0 * den.0 + den.1 * den.1;
            if d2 == 0.0 {
                continue;
            }
            let step = (
                (p.0 * den.0 + p.1 * den.1) / d2,
                (p.1 * den.0 - p.0 * den.1) / d2,
            );
            z[i] = (z[i].0 - step.0, z[i].1 - step.1);
            moved = moved.max(step.0.hypot(step.1) / z[i].0.hypot(z[i].1));
        }
        if !(moved > ROOT_TOLERANCE) {
            break;
        }
    }
    out.extend(z);
    out
}

/// Starting points for the roots of the monic `c` (`c[0] ≠ 0`): on each edge of the Newton
/// polygon, as many points as the edge is long, on the circle of its radius, at angles offset
/// by the edge's start so that no two edges start alike.
pub fn newton_polygon_start(c: &[f64]) -> Vec<(f64, f64)> {
    let n = c.len() - 1;
    let ln = |k: usize| c[k].abs().ln();
    let mut z = Vec::with_capacity(n);
    let mut i = 0;
    while i < n {
        // The next hull vertex: the steepest slope from i (the farthest among equals).
        let mut j = i + 1;
        for k in i + 1..=n {
            if c[k] != 0.0
                && (c[j] == 0.0
                    || (ln(k) - ln(i)) * (j - i) as f64 >= (ln(j) - ln(i)) * (k - i) as f64)
            {
                j = k;
            }
        }
        let q = j - i;
        let radius = ((ln(i) - ln(j)) / q as f64).exp();
        for l in 0..q {
            let a = std::f64::consts::TAU * (l as f64 / q as f64 + i as f64 / n as f64) + 0.4;
            z.push((radius * a.cos(), radius * a.sin()));
        }
        i = j;
    }
    z
}

/// Newton steps of [`nearest_root`] (`STEREO_NEWTON_STEPS` in shaders/stereo.wgsl).
pub const STEREO_NEWTON_STEPS: usize = 8;

/// `g(t)` and `g'(t)` by Horner's rule.
pub fn sextic_value(g: &[f64; 7], t: f64) -> (f64, f64) {
    let (mut p, mut dp) = (g[6], 0.0);
    for k in (0..6).rev() {
        dp = dp * t + p;
        p = p * t + g[k];
    }
    (p, dp)
}

/// The root of `g` nearest the first-order one, `−g[0] / g[1]`, by [`STEREO_NEWTON_STEPS`]
/// Newton steps: what shaders/stereo.wgsl uses instead of every root (see there why).
/// [`correct`] takes every root.
pub fn nearest_root(g: &[f64; 7]) -> f64 {
    let mut t = if g[1] != 0.0 { -g[0] / g[1] } else { 0.0 };
    for _ in 0..STEREO_NEWTON_STEPS {
        let (p, dp) = sextic_value(g, t);
        if dp != 0.0 {
            t -= p / dp;
        }
    }
    t
}

/// Up to four Newton steps on `g` from `t`, each kept only while it shrinks `|g|`: the winning
/// candidate to full precision.
pub fn polish(g: &[f64; 7], mut t: f64) -> f64 {
    let eval = |t: f64| sextic_value(g, t);
    for _ in 0..4 {
        let (p, dp) = eval(t);
        if dp == 0.0 || p == 0.0 {
            break;
        }
        let next = t - p / dp;
        if !(eval(next).0.abs() < p.abs()) {
            break;
        }
        t = next;
    }
    t
}

/// The foot of the origin on the line `(λ, μ, ν)`.
fn foot(l: Vector3<f64>) -> Vector3<f64> {
    Vector3::new(-l.x * l.z, -l.y * l.z, l.x * l.x + l.y * l.y)
}

/// The rotation taking a unit `(ex, ey)` to `(1, 0)`.
fn rotation(e: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(e.x, e.y, 0.0, -e.y, e.x, 0.0, 0.0, 0.0, 1.0)
}

/// The translation taking the origin to `m` (the inverse of the one taking `m` to the origin).
fn translation_inverse(m: Vector2<f64>) -> Matrix3<f64> {
    Matrix3::new(1.0, 0.0, m.x, 0.0, 1.0, m.y, 0.0, 0.0, 1.0)
}

/// The cost `s(t)` of step 4.
fn stereo_cost(t: f64, a: f64, b: f64, c: f64, d: f64, f0: f64, f1: f64) -> f64 {
    let (u, v) = (a * t + b, c * t + d);
    t * t / (1.0 + f0 * f0 * t * t) + v * v / (u * u + f1 * f1 * v * v)
}

/// The corrected pair, or `None` when a measured point lies at its image's epipole.
pub fn correct(
    pair: &StereoPair,
    m0: Vector2<f64>,
    m1: Vector2<f64>,
) -> Option<(Vector2<f64>, Vector2<f64>)> {
    correct_by(pair, m0, m1, Search::Every)
}

/// [`correct`] with only the root [`nearest_root`] refines as a candidate beside `t = ∞`: what
/// shaders/stereo.wgsl computes (tests hold it to [`correct`]).
pub fn correct_nearest(
    pair: &StereoPair,
    m0: Vector2<f64>,
    m1: Vector2<f64>,
) -> Option<(Vector2<f64>, Vector2<f64>)> {
    correct_by(pair, m0, m1, Search::Nearest)
}

/// Which roots of the sextic are candidates.
#[derive(Clone, Copy)]
enum Search {
    Every,
    Nearest,
}

fn correct_by(
    pair: &StereoPair,
    m0: Vector2<f64>,
    m1: Vector2<f64>,
    search: Search,
) -> Option<(Vector2<f64>, Vector2<f64>)> {
    // 1. Translations to the measured points (T⁻¹ moves the origin back).
    let (t0_inv, t1_inv) = (translation_inverse(m0), translation_inverse(m1));
    let f = t1_inv.transpose() * pair.f * t0_inv;
    // Epipoles in the translated images: T e = (ex − m ez, ey − m ez, ez).
    let moved =
        |e: &Vector3<f64>, m: Vector2<f64>| Vector3::new(e.x - m.x * e.z, e.y - m.y * e.z, e.z);
    let (mut e0, mut e1) = (moved(&pair.e0, m0), moved(&pair.e1, m1));
    let (h0, h1) = (e0.xy().norm(), e1.xy().norm());
    if !(h0 > 1e-12 * e0.norm() && h1 > 1e-12 * e1.norm()) {
        return None;
    }
    e0 /= h0;
    e1 /= h1;
    // 2. One scale for both images: the epipoles at distances 1/|f| with product 1.
    let (g0, g1) = (e0.z.abs(), e1.z.abs());
    let k = if g0 > 0.0 && g1 > 0.0 {
        (g0 * g1).sqrt()
    } else if g0.max(g1) > 0.0 {
        g0.max(g1)
    } else {
        1.0
    };
    // 3. Rotations putting each epipole on the x axis; F in the rotated, scaled images.
    let (r0, r1) = (rotation(&e0), rotation(&e1));
    let fr = r1 * f * r0.transpose();
    let (a, b, c, d) = (
        fr[(1, 1)] / (k * k),
        fr[(1, 2)] / k,
        fr[(2, 1)] / k,
        fr[(2, 2)],
    );
    let (f0, f1) = (e0.z / k, e1.z / k);
    // 4-5. The candidates and their costs.
    let cost = |t: f64| stereo_cost(t, a, b, c, d, f0, f1);
    let at_infinity = 1.0 / (f0 * f0) + c * c / (a * a + f1 * f1 * c * c);
    let g = sextic(a, b, c, d, f0, f1);
    let candidates = match search {
        Search::Every => roots(&g).into_iter().map(|z| z.0).collect(),
        Search::Nearest => vec![nearest_root(&g)],
    };
    let mut best: Option<(f64, f64)> = None;
    for t in candidates {
        let s = cost(t);
        if s.is_finite() && best.is_none_or(|(_, b)| s < b) {
            best = Some((t, s));
        }
    }
    let best = best.map(|(t, s)| {
        let t = polish(&g, t);
        (t, cost(t).min(s))
    });
    let (l0, l1) = match best {
        Some((t, s)) if !(at_infinity < s) => (
            Vector3::new(t * f0, 1.0, -t),
            Vector3::new(-f1 * (c * t + d), a * t + b, c * t + d),
        ),
        _ => (Vector3::new(f0, 0.0, -1.0), Vector3::new(-f1 * c, a, c)),
    };
    // Back: unscale (a point x_s of the scaled image is x_s / k), unrotate, untranslate.
    let back = |x: Vector3<f64>, r: &Matrix3<f64>, t_inv: &Matrix3<f64>| {
        let x = Vector3::new(x.x / k, x.y / k, x.z);
        let p = t_inv * r.transpose() * x;
        Vector2::new(p.x / p.z, p.y / p.z)
    };
    Some((back(foot(l0), &r0, &t0_inv), back(foot(l1), &r1, &t1_inv)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cpu::camera::{intrinsics, look_at_rotation};

    /// The reference rig's cameras (docs/model.md, "Reference numbers").
    fn rig() -> StereoPair {
        let k = intrinsics(800.0, 800.0, 320.0, 240.0);
        let target = Vector3::new(0.0, 0.0, 30.0);
        let down = Vector3::new(0.0, 1.0, 0.0);
        let c0 = Vector3::new(8.0, -5.0, 0.0);
        let c1 = Vector3::new(-8.0, -5.0, 0.0);
        let r0 = look_at_rotation(c0, target, down).unwrap();
        let r1 = look_at_rotation(c1, target, down).unwrap();
        StereoPair::of_cameras(&k, &r0, &c0, &k, &r1, &c1).unwrap()
    }

    fn residual(p: &StereoPair, m0: Vector2<f64>, m1: Vector2<f64>) -> f64 {
        m1.push(1.0).dot(&(p.f * m0.push(1.0)))
    }

    #[test]
    fn the_sextic_by_hand() {
        // a = b = c = d = 1, f = f' = 0: g = t((t + 1)²)² − 0 = t(t + 1)⁴.
        let g = sextic(1.0, 1.0, 1.0, 1.0, 0.0, 0.0);
        assert_eq!(g, [0.0, 1.0, 4.0, 6.0, 4.0, 1.0, 0.0]);
        // a = 0, b = 1, c = 1, d = 0, f = 1, f' = 0: ad − bc = −1,
        // g = t · 1 + (1 + t²)² t = 2t + 2t³ + t⁵.
        let g = sextic(0.0, 1.0, 1.0, 0.0, 1.0, 0.0);
        assert_eq!(g, [0.0, 2.0, 0.0, 2.0, 0.0, 1.0, 0.0]);
    }

    #[test]
    fn roots_of_a_polynomial_with_known_roots() {
        // (t − 1)(t + 2)(t − 3)(t² + 1) = t⁵ − 2t⁴ − 4t³ + 4t² − 5t + 6 … expanded by hand:
        // (t − 1)(t + 2) = t² + t − 2; × (t − 3) = t³ − 2t² − 5t + 6; × (t² + 1) =
        // t⁵ − 2t⁴ − 4t³ + 4t² − 5t + 6.
        let mut r = roots(&[6.0, -5.0, 4.0, -4.0, -2.0, 1.0]);
        let key = |z: &(f64, f64)| ((z.0 * 1e6).round(), z.1);
        r.sort_by(|a, b| key(a).partial_cmp(&key(b)).unwrap());
        let expected = [(-2.0, 0.0), (0.0, -1.0), (0.0, 1.0), (1.0, 0.0), (3.0, 0.0)];
        for (got, want) in r.iter().zip(expected) {
            assert!(
                (got.0 - want.0).abs() < 1e-12 && (got.1 - want.1).abs() < 1e-12,
                "{r:?}"
            );
        }
        // A negligible leading coefficient is dropped, not chased to 1e20.
        assert_eq!(roots(&[-1.0, 1.0, 1e-20]).len(), 1);
        // Zero low coefficients are exact roots at 0: t²(t − 2).
        let r = roots(&[0.0, 0.0, -2.0, 1.0]);
        assert_eq!(&r[..2], &[(0.0, 0.0), (0.0, 0.0)]);
        assert!(
            (r[2].0 - 2.0).abs() < 1e-14 && r[2].1.abs() < 1e-14,
            "{r:?}"
        );
        // Roots twelve decades apart: (t − 1e-6)(t + 1)(t − 1e6), found to full precision.
        // Expanded: t³ + (1 − 1e6 − 1e-6) t² + (1 − 1e6 ... ) computed as a product here.
        let (a, b, c) = (1e-6, -1.0, 1e6);
        let poly = [-a * b * c, a * b + b * c + a * c, -(a + b + c), 1.0];
        let mut r = roots(&poly);
        r.sort_by(|x, y| x.0.total_cmp(&y.0));
        for (got, want) in r.iter().zip([b, a, c]) {
            assert!(
                (got.0 - want).abs() < 1e-12 * want.abs() && got.1.abs() < 1e-9,
                "{r:?}"
            );
        }
    }

    #[test]
    fn the_newton_polygon_gives_each_decade_its_roots() {
        // (t − 1e-3)(t − 1)(t − 1e3): |c| = 1, ~1e3, ~1e3, 1 at degrees 0..3: the hull is
        // (0, 0), (1, ln 1001), (2, ln 1001.001), (3, 0)... radii 1e-3-ish, ~1, 1e3-ish.
        let (a, b, c) = (1e-3, 1.0, 1e3);
        let poly = [-a * b * c, a * b + b * c + a * c, -(a + b + c), 1.0];
        let mut radii: Vec<f64> = newton_polygon_start(&poly)
            .iter()
            .map(|z| z.0.hypot(z.1))
            .collect();
        radii.sort_by(f64::total_cmp);
        for (got, want) in radii.iter().zip([a, b, c]) {
            assert!(got / want > 0.5 && got / want < 2.0, "{radii:?}");
        }
    }

    #[test]
    fn corresponding_points_are_left_where_they_are() {
        let p = rig();
        let k = intrinsics(800.0, 800.0, 320.0, 240.0);
        let target = Vector3::new(0.0, 0.0, 30.0);
        let down = Vector3::new(0.0, 1.0, 0.0);
        let cams = [Vector3::new(8.0, -5.0, 0.0), Vector3::new(-8.0, -5.0, 0.0)]
            .map(|c| (c, look_at_rotation(c, target, down).unwrap()));
        let project = |x: Vector3<f64>, (c, r): (Vector3<f64>, Matrix3<f64>)| {
            let q = k * (r.transpose() * (x - c));
            Vector2::new(q.x / q.z, q.y / q.z)
        };
        for x in [
            Vector3::new(0.0, 0.0, 30.0),
            Vector3::new(2.0, -1.5, 28.0),
            Vector3::new(-3.0, 2.0, 33.0),
        ] {
            let (m0, m1) = (project(x, cams[0]), project(x, cams[1]));
            let (c0, c1) = correct(&p, m0, m1).unwrap();
            assert!(
                (c0 - m0).norm() < 1e-9 && (c1 - m1).norm() < 1e-9,
                "{c0} {m0} {c1} {m1}"
            );
        }
    }

    #[test]
    fn a_corrected_pair_satisfies_the_constraint_and_is_nearer_than_any_other_on_it() {
        let p = rig();
        let cases = [
            (Vector2::new(300.0, 250.0), Vector2::new(340.0, 231.0)),
            (Vector2::new(120.0, 400.0), Vector2::new(500.0, 90.0)),
            (Vector2::new(320.0, 240.0), Vector2::new(320.0, 260.0)),
        ];
        for (m0, m1) in cases {
            let (c0, c1) = correct(&p, m0, m1).unwrap();
            let scale = p.f.norm() * (1.0 + m0.norm()) * (1.0 + m1.norm());
            assert!(
                residual(&p, c0, c1).abs() < 1e-12 * scale,
                "{}",
                residual(&p, c0, c1)
            );
            let d = (c0 - m0).norm_squared() + (c1 - m1).norm_squared();
            // Any other consistent pair is farther: move c0 across its epipolar line (onto
            // another one) and put c1 at the foot of m1 on the line that corresponds to it.
            for step in [-2.0, -0.5, -0.01, 0.01, 0.5, 2.0] {
                let l0 = p.f.transpose() * c1.push(1.0);
                let across = Vector2::new(l0.x, l0.y).normalize();
                let q0 = c0 + across * step;
                let l1 = p.f * q0.push(1.0);
                let n = Vector2::new(l1.x, l1.y);
                let q1 = m1 - n * ((l1.dot(&m1.push(1.0))) / n.norm_squared());
                let other = (q0 - m0).norm_squared() + (q1 - m1).norm_squared();
                assert!(other >= d - 1e-9, "{other} < {d}");
            }
        }
    }

    #[test]
    fn a_point_at_its_epipole_is_not_corrected() {
        let p = rig();
        let e0 = Vector2::new(p.e0.x / p.e0.z, p.e0.y / p.e0.z);
        assert_eq!(correct(&p, e0, Vector2::new(300.0, 200.0)), None);
    }
}
