// The pan/tilt mirror, mirroring src/cpu/mirror.rs.

// ω = ½ z x ż (27)
fn omega_from_beam_velocity(z: vec3<f32>, z_dot: vec3<f32>) -> vec3<f32> {
    return 0.5 * cross(z, z_dot);
}

// A mirror rate as its unit axis and magnitude (cpu::mirror::Rate). Saturation and the beam
// update both need |ω|: computed once, it keeps a square root and a division off the chain from
// one step's state to the next (epipolar about 9 % faster).
struct Rate {
    axis: vec3<f32>,
    magnitude: f32,
}

// The rate as a vector, ω (cpu::mirror::Rate::vector).
fn rate_vector(rate: Rate) -> vec3<f32> {
    return rate.axis * rate.magnitude;
}

// cpu::mirror::saturate (the WGSL name `saturate` is a builtin): ω with |ω| <= max_rate.
fn saturate_rate(omega: vec3<f32>, max_rate: f32) -> Rate {
    let n = length(omega);
    return Rate(omega * select(1.0 / n, 0.0, n == 0.0), min(n, max_rate));
}

// (sin x, cos x), as f64::sin_cos: one reduction to [-π/4, π/4] serves both, where lavapipe's
// sin and cos each reduce and evaluate on their own (about 8 % of the trial loop). π/2 in three
// parts (Cody-Waite) keeps the reduction accurate to |x| ~ 1e4; cephes' sinf/cosf polynomials.
fn sin_cos(x: f32) -> vec2<f32> {
    let q = round(x * 0.6366197723675814);
    let r = ((x - q * 1.5703125) - q * 4.837512969970703e-4) - q * 7.549789954891882e-8;
    let r2 = r * r;
    let s = r + r * r2 * (-1.6666654611e-1 + r2 * (8.3321608736e-3 + r2 * -1.9515295891e-4));
    let c = 1.0 - 0.5 * r2 + r2 * r2 * (4.166664568298827e-2 + r2 * (-1.388731625493765e-3 + r2 * 2.443315711809948e-5));
    // x = q π/2 + r: quadrant q mod 4 swaps and negates.
    let quadrant = u32(i32(q) & 3);
    var sc = vec2<f32>(s, c);
    if ((quadrant & 1u) != 0u) {
        sc = vec2<f32>(c, -s);
    }
    if ((quadrant & 2u) != 0u) {
        sc = -sc;
    }
    return sc;
}

// Rodrigues: v rotated by `angle` about the unit axis k.
fn rotate_about(v: vec3<f32>, k: vec3<f32>, angle: f32) -> vec3<f32> {
    let sc = sin_cos(angle);
    return v * sc.y + cross(k, v) * sc.x + k * (dot(k, v) * (1.0 - sc.y));
}

// v rotated by the rotation vector rot. At angle 0 the axis is 0, which gives v: no early
// return, which inlined into the trial loop costs more than the arithmetic on lavapipe.
fn rotate(v: vec3<f32>, rot: vec3<f32>) -> vec3<f32> {
    let angle = length(rot);
    return rotate_about(v, rot * select(1.0 / angle, 0.0, angle == 0.0), angle);
}

// z_{k+1} = Rot(2 ω dt) z_k, renormalised.
fn advance(z: vec3<f32>, rate: Rate, dt: f32) -> vec3<f32> {
    return normalize(rotate_about(z, rate.axis, 2.0 * rate.magnitude * dt));
}

fn within_range(z: vec3<f32>, cos_range: f32) -> bool {
    return z.z >= cos_range;
}

struct Basis {
    a: vec3<f32>,
    b: vec3<f32>,
}

// a = unit(z x e), b = z x a, e = x unless z is close to it, then y.
fn perpendicular_basis(z: vec3<f32>) -> Basis {
    var e = vec3<f32>(1.0, 0.0, 0.0);
    if (abs(z.x) >= 0.9) {
        e = vec3<f32>(0.0, 1.0, 0.0);
    }
    let a = normalize(cross(z, e));
    return Basis(a, cross(z, a));
}

// ẑ = Rot(ε) z, ε = σ (n0 a + n1 b)
fn encoder_reading(z: vec3<f32>, sigma: f32, n: vec2<f32>) -> vec3<f32> {
    if (sigma == 0.0) {
        return z;
    }
    let basis = perpendicular_basis(z);
    return normalize(rotate(z, (basis.a * n.x + basis.b * n.y) * sigma));
}
