// The control laws, mirroring src/cpu/laws.rs. m: measured homogeneous pixel (u, v, 1);
// pd: desired pixel velocity (u̇, v̇, 0); the LawCamera and the plane are what the law believes.

const LAW_STANDARD: u32 = 0u;
const LAW_ALTERNATE: u32 = 1u;
const LAW_EPIPOLAR: u32 = 2u;
const LAW_EPIPOLAR_PRINTED: u32 = 3u;
const LAW_TRIFOCAL: u32 = 4u;
const LAW_TRIFOCAL_PRINTED: u32 = 5u;
const LAW_STANDARD_DESIRED: u32 = 6u;
const LAW_STANDARD_MEAN: u32 = 7u;
const TRIFOCAL_SINGULAR: f32 = 1e-9;

// A law's ω, or the failure that ends the trial instead of it: FAILURE_NONE when ω is the
// law's output, FAILURE_SINGULAR, or FAILURE_NO_SUCH_LAW from law_omega's default.
struct LawResult {
    omega: vec3<f32>,
    failure: u32,
}

// How many cameras the law reads: Law::cameras_used, through the LAW_CAMERAS table that
// src/gpu/shader.rs generates from it (no hand copy here). A code that is no law reads camera
// 0 only, and law_omega fails it.
fn cameras_used(law: u32) -> u32 {
    if (law < N_LAWS) {
        return LAW_CAMERAS[law];
    }
    return 1u;
}

// K̂⁻¹ applied to a homogeneous pixel or a pixel velocity.
fn normalised(cam: LawCamera, v: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(v.x * cam.k_inv.x + v.z * cam.k_inv.z, v.y * cam.k_inv.y + v.z * cam.k_inv.w, v.z);
}

fn k_inverse(cam: LawCamera) -> mat3x3<f32> {
    return mat3x3<f32>(
        vec3<f32>(cam.k_inv.x, 0.0, 0.0),
        vec3<f32>(0.0, cam.k_inv.y, 0.0),
        vec3<f32>(cam.k_inv.z, cam.k_inv.w, 1.0),
    );
}

// d̂ = δ̂ / (n̂·ẑ), Ẑ = (R̂ᵀ (d̂ ẑ - Ĉ))_z
fn plane_depths(z: vec3<f32>, cam: LawCamera, plane: vec4<f32>) -> vec2<f32> {
    let d = plane.w / dot(plane.xyz, z);
    return vec2<f32>(d, dot(cam.r[2], z * d - cam.c.xyz));
}

// The upper 2 x 3 block A of law 1's interaction matrix at the pixel m and the beam z,
// L = (d̂/Ẑ) K̂ [[1,0,-x],[0,1,-y],[0,0,0]] R̂ᵀ (I - ẑ n̂ᵀ / (n̂·ẑ)), as its two rows.
struct Interaction {
    a0: vec3<f32>,
    a1: vec3<f32>,
}

fn interaction(z: vec3<f32>, m: vec3<f32>, cam: LawCamera, plane: vec4<f32>) -> Interaction {
    let x = normalised(cam, m);
    let depths = plane_depths(z, cam, plane);
    let n = plane.xyz;
    let nz = dot(n, z);
    // Rows of R̂ᵀ (I - ẑ n̂ᵀ / (n̂·ẑ)): r_i - n (r_i·ẑ) / (n̂·ẑ).
    let b0 = cam.r[0] - n * (dot(cam.r[0], z) / nz);
    let b1 = cam.r[1] - n * (dot(cam.r[1], z) / nz);
    let b2 = cam.r[2] - n * (dot(cam.r[2], z) / nz);
    let s = depths.x / depths.y;
    return Interaction((b0 - b2 * x.x) * (cam.k.x * s), (b1 - b2 * x.y) * (cam.k.y * s));
}

// ż = L⁺ ṗ_d with L⁺ = [A⁺ 0], A⁺ = Aᵀ (A Aᵀ)⁻¹; ω = ½ ẑ × ż with the encoder reading z.
fn through_pseudo_inverse(z: vec3<f32>, a: Interaction, pd: vec3<f32>) -> vec3<f32> {
    let g00 = dot(a.a0, a.a0);
    let g01 = dot(a.a0, a.a1);
    let g11 = dot(a.a1, a.a1);
    let det = g00 * g11 - g01 * g01;
    // A singular Gram matrix gives non-finite values, reported as non_finite by the loop.
    let y0 = (g11 * pd.x - g01 * pd.y) / det;
    let y1 = (g00 * pd.y - g01 * pd.x) / det;
    return omega_from_beam_velocity(z, a.a0 * y0 + a.a1 * y1);
}

// Standard law (9)-(11): ż = L⁺ ṗ_d, L at the measurement and the encoder reading.
fn standard(z: vec3<f32>, m: vec3<f32>, pd: vec3<f32>, cam: LawCamera, plane: vec4<f32>) -> vec3<f32> {
    return through_pseudo_inverse(z, interaction(z, m, cam, plane), pd);
}

// The beam the law believes reaches the goal: the back-projection of p̃* meets the believed
// plane at P̂*, ẑ* = unit(P̂*).
fn desired_beam(goal: vec3<f32>, cam: LawCamera, plane: vec4<f32>) -> vec3<f32> {
    let ray = cam.r * normalised(cam, goal);
    let t = (plane.w - dot(plane.xyz, cam.c.xyz)) / dot(plane.xyz, ray);
    return normalize(cam.c.xyz + ray * t);
}

// L*: law 1's interaction matrix at the goal, with the beam of desired_beam.
fn interaction_at_target(goal: vec3<f32>, cam: LawCamera, plane: vec4<f32>) -> Interaction {
    return interaction(desired_beam(goal, cam, plane), goal, cam, plane);
}

// standard-desired: ż = L*⁺ ṗ_d (ViSP's DESIRED); ω with the encoder reading, as law 1.
fn standard_desired(z: vec3<f32>, goal: vec3<f32>, pd: vec3<f32>, cam: LawCamera, plane: vec4<f32>) -> vec3<f32> {
    return through_pseudo_inverse(z, interaction_at_target(goal, cam, plane), pd);
}

// standard-mean: ż = ((L + L*)/2)⁺ ṗ_d (ViSP's MEAN).
fn standard_mean(z: vec3<f32>, m: vec3<f32>, goal: vec3<f32>, pd: vec3<f32>, cam: LawCamera, plane: vec4<f32>) -> vec3<f32> {
    let l = interaction(z, m, cam, plane);
    let l_star = interaction_at_target(goal, cam, plane);
    let mean = Interaction((l.a0 + l_star.a0) * 0.5, (l.a1 + l_star.a1) * 0.5);
    return through_pseudo_inverse(z, mean, pd);
}

// Alternate law (13)-(15): v = R̂ x̃, ż = (Ẑ/d̂) (I - ẑẑᵀ) (I - v n̂ᵀ / (n̂·v)) R̂ ẋ.
fn alternate(z: vec3<f32>, m: vec3<f32>, pd: vec3<f32>, cam: LawCamera, plane: vec4<f32>) -> vec3<f32> {
    let depths = plane_depths(z, cam, plane);
    let n = plane.xyz;
    let v = cam.r * normalised(cam, m);
    let a = cam.r * normalised(cam, pd);
    let in_plane = a - v * (dot(n, a) / dot(n, v));
    let z_dot = (in_plane - z * dot(z, in_plane)) * (depths.y / depths.x);
    return omega_from_beam_velocity(z, z_dot);
}

// The shared form of (25): ż = s [ w wᵀ B (I - ĥ_c ĥ_cᵀ) v - h ĥ_cᵀ v ].
fn epipolar_core(z: vec3<f32>, h_raw: vec3<f32>, hc_raw: vec3<f32>, v: vec3<f32>, back: mat3x3<f32>) -> vec3<f32> {
    let h = normalize(h_raw);
    let hc = normalize(hc_raw);
    let w = cross(z, h);
    let s = length(hc_raw) / length(h_raw);
    let along = dot(hc, v);
    let in_plane = back * (v - hc * along);
    let z_dot = (w * dot(w, in_plane) - h * along) * s;
    return omega_from_beam_velocity(z, z_dot);
}

// Epipolar law (16)-(27), normalised coordinates: h = unit(Ê x̃), ĥ_c = unit(Êᵀ ẑ).
fn epipolar(z: vec3<f32>, m: vec3<f32>, pd: vec3<f32>, cam: LawCamera) -> vec3<f32> {
    let x = normalised(cam, m);
    let x_dot = normalised(cam, pd);
    return epipolar_core(z, cam.e * x, z * cam.e, x_dot, cam.r);
}

// Epipolar law as printed (22)-(25), F̂ on pixels: h = unit(F̂ m̃), ĥ_c = unit(F̂ᵀ ẑ).
fn epipolar_printed(z: vec3<f32>, m: vec3<f32>, pd: vec3<f32>, cam: LawCamera) -> vec3<f32> {
    return epipolar_core(z, cam.f * m, z * cam.f, pd, cam.r * k_inverse(cam));
}

// Trifocal law (28)-(37): c = h_0 x h_1, ċ = ḣ_0 x h_1 + h_0 x ḣ_1, ω = ± (c x ċ) / (2 |c|²).
fn trifocal(f0: mat3x3<f32>, f1: mat3x3<f32>, m0: vec3<f32>, m1: vec3<f32>, pd0: vec3<f32>, pd1: vec3<f32>, printed_sign: bool) -> LawResult {
    let h0 = f0 * m0;
    let h1 = f1 * m1;
    let h0_dot = f0 * pd0;
    let h1_dot = f1 * pd1;
    let c = cross(h0, h1);
    let c_dot = cross(h0_dot, h1) + cross(h0, h1_dot);
    let c_norm2 = dot(c, c);
    if (sqrt(c_norm2) < TRIFOCAL_SINGULAR * length(h0) * length(h1)) {
        return LawResult(vec3<f32>(0.0), FAILURE_SINGULAR);
    }
    var omega = cross(c, c_dot) / (2.0 * c_norm2);
    if (printed_sign) {
        omega = -omega;
    }
    return LawResult(omega, FAILURE_NONE);
}

// One case per law, selected by its LAW_* code (src/gpu/shader.rs has a test that parses
// this switch and checks it against Law::ALL).
fn law_omega(law: u32, z_hat: vec3<f32>, m0: vec3<f32>, m1: vec3<f32>, pd0: vec3<f32>, pd1: vec3<f32>, goal0: vec3<f32>, cam0: LawCamera, cam1: LawCamera, plane: vec4<f32>) -> LawResult {
    switch (law) {
        case LAW_STANDARD: {
            return LawResult(standard(z_hat, m0, pd0, cam0, plane), FAILURE_NONE);
        }
        case LAW_STANDARD_DESIRED: {
            return LawResult(standard_desired(z_hat, goal0, pd0, cam0, plane), FAILURE_NONE);
        }
        case LAW_STANDARD_MEAN: {
            return LawResult(standard_mean(z_hat, m0, goal0, pd0, cam0, plane), FAILURE_NONE);
        }
        case LAW_ALTERNATE: {
            return LawResult(alternate(z_hat, m0, pd0, cam0, plane), FAILURE_NONE);
        }
        case LAW_EPIPOLAR: {
            return LawResult(epipolar(z_hat, m0, pd0, cam0), FAILURE_NONE);
        }
        case LAW_EPIPOLAR_PRINTED: {
            return LawResult(epipolar_printed(z_hat, m0, pd0, cam0), FAILURE_NONE);
        }
        case LAW_TRIFOCAL: {
            return trifocal(cam0.f, cam1.f, m0, m1, pd0, pd1, false);
        }
        case LAW_TRIFOCAL_PRINTED: {
            return trifocal(cam0.f, cam1.f, m0, m1, pd0, pd1, true);
        }
        // The host only passes `Law as u32`, so a code that reaches this is a bug in the host or
        // in this switch. It runs no law: falling into one would report that law's results
        // under another name. The trial ends there with FAILURE_NO_SUCH_LAW, which is outside
        // model.rs's Failure codes, so TrialResult::metrics reads it as a non_finite failure,
        // never as a converged trial. A Failure variant of its own would be a reason that the
        // f64 reference can never give, in every match on Failure, for a code that valid laws
        // never produce.
        default: {
            return LawResult(vec3<f32>(0.0), FAILURE_NO_SUCH_LAW);
        }
    }
}
