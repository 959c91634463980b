// The optimal stereo correction of a measured pair (Hartley-Sturm), mirroring
// src/cpu/stereo.rs step by step in f32, except in step 5: of the sextic's roots it refines the
// one nearest the first-order root (nearest_root says why). The host passes F₀₁ and its
// epipoles in normalised image coordinates n = (m - o_i) / s, one scale s for both images
// (gpu::layout::stereo_pair says why; the optimum is the same pair).

struct StereoPair {
    f: mat3x3<f32>,
    e0: vec3<f32>,
    e1: vec3<f32>,
}

struct Corrected {
    m0: vec2<f32>,
    m1: vec2<f32>,
    ok: bool,
}

// Newton steps from the first-order root (cpu::stereo::nearest_root).
const STEREO_NEWTON_STEPS: u32 = 8u;

// g(t)'s seven coefficients, lowest first (cpu::stereo::sextic).
fn sextic(a: f32, b: f32, c: f32, d: f32, f0: f32, f1: f32) -> array<f32, 7> {
    let ff0 = f0 * f0;
    let ff1 = f1 * f1;
    let q0 = b * b + ff1 * d * d;
    let q1 = 2.0 * (a * b + ff1 * c * d);
    let q2 = a * a + ff1 * c * c;
    let k = a * d - b * c;
    let bd = b * d;
    let ac = a * c;
    let cross = a * d + b * c;
    return array<f32, 7>(
        -k * bd,
        q0 * q0 - k * cross,
        2.0 * q0 * q1 - k * (ac + 2.0 * ff0 * bd),
        q1 * q1 + 2.0 * q0 * q2 - k * 2.0 * ff0 * cross,
        2.0 * q1 * q2 - k * (2.0 * ff0 * ac + ff0 * ff0 * bd),
        q2 * q2 - k * ff0 * ff0 * cross,
        -k * ff0 * ff0 * ac,
    );
}

// The root of g nearest the first-order one, -g[0] / g[1] (cpu::stereo::nearest_root), by
// Newton's method. The f64 reference finds every root (Durand-Kerner), as OpenCV does; here one
// root is refined instead: lavapipe gives each invocation 65 535 loop iterations in all (a
// trial's 1000 steps would spend them in the simultaneous iteration within ten steps, and its
// loops then end), and the loops below have constant counts that the compiler unrolls. For a
// measured pair near consistency (noise and calibration errors of pixels to tens of pixels,
// the epipoles thousands away) this root is the minimum the full search finds; a test on the
// reference holds it to that.
fn nearest_root(g: array<f32, 7>) -> f32 {
    var t = 0.0;
    if (g[1] != 0.0) {
        t = -g[0] / g[1];
    }
    for (var i = 0u; i < STEREO_NEWTON_STEPS; i = i + 1u) {
        let v = sextic_value(g, t);
        if (v.y != 0.0) {
            t = t - v.x / v.y;
        }
    }
    return t;
}

// (g(t), g'(t)) by Horner's rule (cpu::stereo::sextic_value).
fn sextic_value(g: array<f32, 7>, t: f32) -> vec2<f32> {
    var p = g[6];
    var dp = 0.0;
    for (var k = 0u; k < 6u; k = k + 1u) {
        dp = dp * t + p;
        p = p * t + g[5u - k];
    }
    return vec2<f32>(p, dp);
}

// The foot of the origin on the line (l.x, l.y, l.z).
fn foot(l: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(-l.x * l.z, -l.y * l.z, l.x * l.x + l.y * l.y);
}

// The rotation taking a unit (e.x, e.y) to (1, 0): rows (e.x, e.y, 0), (-e.y, e.x, 0), (0, 0, 1).
fn rotation(e: vec3<f32>) -> mat3x3<f32> {
    return mat3x3<f32>(vec3<f32>(e.x, -e.y, 0.0), vec3<f32>(e.y, e.x, 0.0), vec3<f32>(0.0, 0.0, 1.0));
}

fn translation_inverse(m: vec2<f32>) -> mat3x3<f32> {
    return mat3x3<f32>(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(m, 1.0));
}

fn stereo_cost(t: f32, a: f32, b: f32, c: f32, d: f32, f0: f32, f1: f32) -> f32 {
    let u = a * t + b;
    let v = c * t + d;
    return t * t / (1.0 + f0 * f0 * t * t) + v * v / (u * u + f1 * f1 * v * v);
}

// The corrected pair (cpu::stereo::correct), in the pair's coordinates; `ok` is false when a
// measured point lies at its image's epipole (the pair is then returned as measured).
fn correct(pair: StereoPair, m0: vec2<f32>, m1: vec2<f32>) -> Corrected {
    var out = Corrected(m0, m1, false);
    // 1. Translations to the measured points.
    let t0_inv = translation_inverse(m0);
    let t1_inv = translation_inverse(m1);
    let f = transpose(t1_inv) * pair.f * t0_inv;
    var e0 = vec3<f32>(pair.e0.xy - m0 * pair.e0.z, pair.e0.z);
    var e1 = vec3<f32>(pair.e1.xy - m1 * pair.e1.z, pair.e1.z);
    let h0 = length(e0.xy);
    let h1 = length(e1.xy);
    if (!(h0 > 1e-12 * length(e0) && h1 > 1e-12 * length(e1))) {
        return out;
    }
    e0 = e0 / h0;
    e1 = e1 / h1;
    // 2. One scale for both images.
    let g0 = abs(e0.z);
    let g1 = abs(e1.z);
    var k = 1.0;
    if (g0 > 0.0 && g1 > 0.0) {
        k = sqrt(g0 * g1);
    } else if (max(g0, g1) > 0.0) {
        k = max(g0, g1);
    }
    // 3. Rotations; F in the rotated, scaled images (fr[col][row]).
    let r0 = rotation(e0);
    let r1 = rotation(e1);
    let fr = r1 * f * transpose(r0);
    let a = fr[1][1] / (k * k);
    let b = fr[2][1] / k;
    let c = fr[1][2] / k;
    let d = fr[2][2];
    let f0 = e0.z / k;
    let f1 = e1.z / k;
    // 4-5. The candidates: the root nearest the first-order one, and t = infinity.
    let at_infinity = 1.0 / (f0 * f0) + c * c / (a * a + f1 * f1 * c * c);
    let t = nearest_root(sextic(a, b, c, d, f0, f1));
    let s = stereo_cost(t, a, b, c, d, f0, f1);
    var l0 = vec3<f32>(f0, 0.0, -1.0);
    var l1 = vec3<f32>(-f1 * c, a, c);
    if (!(at_infinity < s)) {
        l0 = vec3<f32>(t * f0, 1.0, -t);
        l1 = vec3<f32>(-f1 * (c * t + d), a * t + b, c * t + d);
    }
    // Back: unscale, unrotate, untranslate.
    let x0 = foot(l0);
    let x1 = foot(l1);
    let p0 = t0_inv * transpose(r0) * vec3<f32>(x0.xy / k, x0.z);
    let p1 = t1_inv * transpose(r1) * vec3<f32>(x1.xy / k, x1.z);
    out.m0 = p0.xy / p0.z;
    out.m1 = p1.xy / p1.z;
    out.ok = true;
    return out;
}
