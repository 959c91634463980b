// Tissue surfaces, mirroring src/cpu/surface.rs. Queries take the time t: the surface moves.

const SURFACE_PLANE: u32 = 0u;
const SURFACE_SPHERE: u32 = 1u;
const SURFACE_CYLINDER: u32 = 2u;
const SURFACE_BUMPS: u32 = 3u;
const TAU: f32 = 6.283185307179586;
const PI: f32 = 3.141592653589793;
// docs/model.md: a bumps root is accepted at |residual| < 1e-4 mm in f32.
const BUMPS_RESIDUAL_TOL: f32 = 1e-4;
// The host sets these false for batches without such a surface. lavapipe runs every case of
// a switch masked, so each step would pay for every kind: the bumps root finder's loops make
// the whole trial loop about 3x slower, sphere and cylinder together about 10 %.
override WITH_BUMPS: bool = true;
override WITH_SPHERE: bool = true;
override WITH_CYLINDER: bool = true;
// The host sets this false for batches in which no surface moves: the motion's sine, masked,
// would run on every step of every trial (about 10 % of the trial loop).
override WITH_MOTION: bool = true;

struct Hit {
    t: f32,
    hit: bool,
}

fn motion_offset(s: Surface, t: f32) -> f32 {
    if (!WITH_MOTION || s.motion.x == 0.0) {
        return 0.0;
    }
    return s.motion.x * sin(TAU * s.motion.y * t + s.motion.z);
}

fn translation(s: Surface, t: f32) -> vec3<f32> {
    return s.direction.xyz * motion_offset(s, t);
}

// Signed residual of a point of the shape at rest (0 on the surface).
fn shape_residual(s: Surface, q: vec3<f32>) -> f32 {
    switch (s.kind) {
        case 0u: {
            return dot(s.a.xyz, q) - s.p.x;
        }
        case 1u: {
            return length(q - s.a.xyz) - s.p.x;
        }
        case 2u: {
            let m = q - s.a.xyz;
            return length(m - s.b.xyz * dot(m, s.b.xyz)) - s.p.x;
        }
        default: {
            let k = TAU / s.p.z;
            return dot(s.a.xyz, q) - s.p.x - s.p.y * sin(k * dot(s.b.xyz, q)) * sin(k * dot(s.e2.xyz, q));
        }
    }
}

fn shape_gradient(s: Surface, q: vec3<f32>) -> vec3<f32> {
    switch (s.kind) {
        case 0u: {
            return s.a.xyz;
        }
        case 1u: {
            return q - s.a.xyz;
        }
        case 2u: {
            let m = q - s.a.xyz;
            return m - s.b.xyz * dot(m, s.b.xyz);
        }
        default: {
            let k = TAU / s.p.z;
            let a = k * dot(s.b.xyz, q);
            let b = k * dot(s.e2.xyz, q);
            return s.a.xyz - (s.b.xyz * (cos(a) * sin(b)) + s.e2.xyz * (sin(a) * cos(b))) * (s.p.y * k);
        }
    }
}

// Smallest positive root of a t² + 2 b t + c, in the cancellation-free form.
fn smallest_positive_root(a: f32, b: f32, c: f32) -> Hit {
    let disc = b * b - a * c;
    if (!(disc >= 0.0) || a == 0.0) {
        return Hit(0.0, false);
    }
    var sgn = 1.0;
    if (b < 0.0) {
        sgn = -1.0;
    }
    let q = -(b + sgn * sqrt(disc));
    var r1 = 0.0;
    var r2 = 0.0;
    if (q != 0.0) {
        r1 = q / a;
        r2 = c / q;
    }
    let lo = min(r1, r2);
    let hi = max(r1, r2);
    if (lo > 0.0) {
        return Hit(lo, true);
    }
    if (hi > 0.0) {
        return Hit(hi, true);
    }
    return Hit(0.0, false);
}

// Safeguarded Newton on [a, b], where the residual changes sign.
fn refine_root(s: Surface, o: vec3<f32>, z: vec3<f32>, a0: f32, b0: f32, ga: f32) -> Hit {
    var a = a0;
    var b = b0;
    let rising = ga < 0.0;
    var t = 0.5 * (a + b);
    for (var i = 0u; i < 100u; i = i + 1u) {
        let q = o + z * t;
        let r = shape_residual(s, q);
        if (abs(r) < 0.01 * BUMPS_RESIDUAL_TOL) {
            return Hit(t, true);
        }
        if ((r < 0.0) == rising) {
            a = t;
        } else {
            b = t;
        }
        let newton = t - r / dot(shape_gradient(s, q), z);
        if (newton > a && newton < b) {
            t = newton;
        } else {
            t = 0.5 * (a + b);
        }
        if (b - a <= 1.1920929e-7 * b) {
            break;
        }
    }
    return Hit(t, abs(shape_residual(s, o + z * t)) < BUMPS_RESIDUAL_TOL);
}

// Brackets the first sign change inside the slab |n·P - δ| <= |A|, then refines it.
fn intersect_bumps(s: Surface, o: vec3<f32>, z: vec3<f32>) -> Hit {
    let n = s.a.xyz;
    let amplitude = abs(s.p.y);
    let nz = dot(n, z);
    if (!(nz > 0.0)) {
        return Hit(0.0, false);
    }
    let no = dot(n, o);
    let lo = max((s.p.x - amplitude - no) / nz, 0.0);
    let hi = (s.p.x + amplitude - no) / nz;
    if (!(hi > lo)) {
        return Hit(hi, hi == lo && hi > 0.0);
    }
    let phase = TAU / s.p.z * (abs(dot(s.b.xyz, z)) + abs(dot(s.e2.xyz, z))) * (hi - lo);
    let segments = u32(clamp(ceil(phase / (PI / 16.0)), 16.0, 4096.0));
    var a = lo;
    var ga = shape_residual(s, o + z * a);
    // The ray may meet the surface where the slab begins (the bottom of a trough): rounding may
    // leave that residual of either sign, so no sign change would show it.
    if (abs(ga) < BUMPS_RESIDUAL_TOL) {
        return Hit(a, a > 0.0);
    }
    for (var i = 1u; i <= segments; i = i + 1u) {
        let b = lo + (hi - lo) * f32(i) / f32(segments);
        let gb = shape_residual(s, o + z * b);
        if (sign(ga) != sign(gb)) {
            return refine_root(s, o, z, a, b, ga);
        }
        a = b;
        ga = gb;
    }
    // Or where it ends (the top of a crest), with the same rounding.
    return Hit(a, abs(ga) < BUMPS_RESIDUAL_TOL);
}

// Smallest positive t with o + t z on the shape at rest.
fn shape_intersect(s: Surface, o: vec3<f32>, z: vec3<f32>) -> Hit {
    switch (s.kind) {
        case 0u: {
            let t = (s.p.x - dot(s.a.xyz, o)) / dot(s.a.xyz, z);
            return Hit(t, t > 0.0 && abs(t) < 3.0e38);
        }
        case 1u: {
            if (WITH_SPHERE) {
                let m = o - s.a.xyz;
                return smallest_positive_root(1.0, dot(m, z), dot(m, m) - s.p.x * s.p.x);
            }
            return Hit(0.0, false);
        }
        case 2u: {
            if (WITH_CYLINDER) {
                let u = s.b.xyz;
                let m = o - s.a.xyz;
                let mp = m - u * dot(m, u);
                let zp = z - u * dot(z, u);
                return smallest_positive_root(dot(zp, zp), dot(mp, zp), dot(mp, mp) - s.p.x * s.p.x);
            }
            return Hit(0.0, false);
        }
        default: {
            if (WITH_BUMPS) {
                return intersect_bumps(s, o, z);
            }
            return Hit(0.0, false);
        }
    }
}

// Distance d from the pivot along the unit beam z to the surface at time t.
fn surface_intersect(s: Surface, z: vec3<f32>, t: f32) -> Hit {
    return shape_intersect(s, -translation(s, t), z);
}

// Unit normal at a surface point, oriented away from the pivot.
fn surface_normal(s: Surface, p: vec3<f32>, t: f32) -> vec3<f32> {
    let g = normalize(shape_gradient(s, p - translation(s, t)));
    if (dot(g, p) < 0.0) {
        return -g;
    }
    return g;
}
