// The data exchanged with the host, mirrored by src/gpu/layout.rs (a test compares the offsets
// of every member). Vectors are vec4 (w unused unless noted) and matrices mat3x3 (columns padded
// to 16 bytes), so the Rust side is plain [f32; 4] arrays.

// A true camera: axes as the columns of r, centre c, intrinsics k = (fx, fy, cx, cy),
// size = (width, height, 0, 0), lens distortion d = (k1, k2, p1, p2) and
// d2 = (k3, the fold radius squared or 0 for none, 1 when distorted, 0).
struct Camera {
    r: mat3x3<f32>,
    c: vec4<f32>,
    k: vec4<f32>,
    size: vec4<f32>,
    d: vec4<f32>,
    d2: vec4<f32>,
}

// What a law believes about a camera (cpu::laws::LawCamera): R̂, Ê = [Ĉ]x R̂, F̂ = Ê K̂⁻¹,
// k = (fx, fy, cx, cy), k_inv = (1/fx, 1/fy, -cx/fx, -cy/fy), c = Ĉ, the believed distortion
// d = (k1, k2, p1, p2) and d2 = (k3, 1 when distorted, 0, 0).
struct LawCamera {
    r: mat3x3<f32>,
    e: mat3x3<f32>,
    f: mat3x3<f32>,
    k: vec4<f32>,
    k_inv: vec4<f32>,
    c: vec4<f32>,
    d: vec4<f32>,
    d2: vec4<f32>,
}

// kind 0 plane: a = n, p.x = δ | 1 sphere: a = centre, p.x = r | 2 cylinder: a = point,
// b = axis, p.x = r | 3 bumps: a = n, b = e1, e2, p = (δ, A, Λ, 0).
// motion = (amplitude, frequency, phase, 0); direction = the unit reference direction.
struct Surface {
    kind: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
    a: vec4<f32>,
    b: vec4<f32>,
    e2: vec4<f32>,
    p: vec4<f32>,
    motion: vec4<f32>,
    direction: vec4<f32>,
}

// kind 0 fixed: a = beam | 1 circle: a = centre, e1, e2, p = (radius, speed, phase, 0) |
// 2 line: a = origin, e1 = direction, p.y = speed.
struct Target {
    kind: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
    a: vec4<f32>,
    e1: vec4<f32>,
    e2: vec4<f32>,
    p: vec4<f32>,
}

// One trial's scenario (crate::scenario::Scenario), shared by every law of a dispatch.
struct Trial {
    cameras: array<Camera, 2>,
    law_cameras: array<LawCamera, 2>,
    surface: Surface,
    target_path: Target,
    // The law's plane: normal in xyz, distance in w.
    plane: vec4<f32>,
    start: vec4<f32>,
    // dt, 1 when the trial computes its performance value (else 0), tolerance_px, max_rate
    sim: vec4<f32>,
    // pixel_noise_px, encoder_noise_rad, cos(range), range (rad)
    sensor: vec4<f32>,
    // steps, latency_frames, number of cameras, the failure decided before the first step
    // (crate::model::Failure; 0 when the trial runs)
    ints: vec4<u32>,
    // seed (low, high word), trial, 0
    key: vec4<u32>,
    // The given targets' offsets from the target's images (task.target_noise_px): u0, v0, u1, v1.
    target_offset: vec4<f32>,
    // sensor.stereo_correction: F₀₁ and its epipoles (xyz) in normalised coordinates
    // n = (m - o_i) / s; stereo_e0.w = s, 0 when the pair is not corrected; stereo_origin =
    // (o_0, o_1).
    stereo_f: mat3x3<f32>,
    stereo_e0: vec4<f32>,
    stereo_e1: vec4<f32>,
    stereo_origin: vec4<f32>,
    // Incoherent targets: camera 0's image of the trifocal fixed point in xy, z = 1 when there
    // is one; w = 1 when the metrics of incoherent targets apply (task.target_noise_px).
    fixed_point: vec4<f32>,
    // Each law's gain schedule by its code: (a, b, λ∞, 0), λ(x) = a e^(−b x) + λ∞ (a = 0: the
    // constant λ∞).
    gains: array<vec4<f32>, 16>,
}

// One (trial, law): failure code (crate::model::Failure), converged (0/1), bit i of present set
// when metrics[i] applies, in the order of campaign::run::metric_values; `recorded`, the steps
// written to `records` (recording dispatches only).
struct TrialResult {
    failure: u32,
    converged: u32,
    present: u32,
    recorded: u32,
    metrics: array<f32, 14>,
}

// One recorded step (cpu::trial::StepRecord). flags: bit 0 omega is present; bit 1 + i camera i
// sees the spot (its true and measured pixels are present); bit 3 + i camera i exists (its
// target pixel is present). Per-camera pixels are packed (u0, v0, u1, v1).
struct StepRecord {
    k: u32,
    flags: u32,
    _pad0: u32,
    _pad1: u32,
    // t, error_px, error_mm, 0
    errors: vec4<f32>,
    p_true: vec4<f32>,
    p_meas: vec4<f32>,
    p_target: vec4<f32>,
    z: vec4<f32>,
    omega: vec4<f32>,
}

// Per dispatch: `count` trials, each run with laws[0 .. n_laws] (law codes of crate::model::Law);
// the result of (trial i, law j) is results[i * n_laws + j]. In recording dispatches step k of
// (trial i, law j) is records[(i * n_laws + j) * record_stride + k]. `reserved` is 0.
struct Params {
    count: u32,
    n_laws: u32,
    reserved: u32,
    record_stride: u32,
    laws: array<vec4<u32>, 4>,
}
