// One closed-loop trial per invocation, mirroring src/cpu/trial.rs step by step.

const MAX_LATENCY_FRAMES: u32 = 32u;
// The host sets this false for batches of regulation trials only (see WITH_BUMPS).
override WITH_TRACKING: bool = true;
// Only the recording variant writes `records`; the others compile the recorder out.
override WITH_RECORDING: bool = false;
// Set false for batches in which no trial has pixel (encoder) noise, or latency.
override WITH_PIXEL_NOISE: bool = true;
override WITH_ENCODER_NOISE: bool = true;
override WITH_LATENCY: bool = true;
// Set false for batches in which no trial corrects its measured pairs.
override WITH_STEREO: bool = true;
// Set false for batches in which no camera, true or believed, has lens distortion: the
// distortion's code paths are then skipped exactly, as the CPU skips them.
override WITH_DISTORTION: bool = true;
// Set true for batches of rare-event estimation, whose trials compute their performance value.
override WITH_PERFORMANCE: bool = false;
// The law every invocation runs, or ANY_LAW: each reads its own from params. lavapipe runs
// every branch masked on both sides, uniform condition or not, so a law switch costs all six
// laws; a specialised pipeline runs one.
const ANY_LAW: u32 = 0xFFFFFFFFu;
override LAW: u32 = ANY_LAW;

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> trials: array<Trial>;
@group(0) @binding(2) var<storage, read_write> results: array<TrialResult>;
@group(0) @binding(5) var<storage, read_write> records: array<StepRecord>;

// The reference point at time t with, in both cameras, its given target's true ideal pixel
// (metrics), the pixel the law reads (law_ok: it could be undistorted) and its pixel velocity.
struct TargetImages {
    point: vec3<f32>,
    pixels: array<vec2<f32>, 2>,
    law_pixels: array<vec2<f32>, 2>,
    velocities: array<vec2<f32>, 2>,
    ok: bool,
    law_ok0: bool,
    law_ok1: bool,
}

// A camera's given target (cpu's Scenario::given_target): the raw pixel of `point` moved by
// `offset`, its true ideal pixel, and what the law reads of it.
struct Given {
    ideal: vec2<f32>,
    law: vec2<f32>,
    ok: bool,
}

fn given_target(cam: Camera, law: LawCamera, point: vec3<f32>, offset: vec2<f32>) -> Given {
    let p = project(cam, point);
    if (!WITH_DISTORTION || (cam.d2.z == 0.0 && law.d2.y == 0.0)) {
        let g = p.uv + offset;
        return Given(g, g, true);
    }
    let raw = raw_pixel(cam, p.uv);
    if (!raw.in_front) {
        return Given(vec2<f32>(0.0), vec2<f32>(0.0), false);
    }
    let given = raw.uv + offset;
    var ideal = p.uv;
    if (any(offset != vec2<f32>(0.0)) && cam.d2.z != 0.0) {
        ideal = undistort_pixel(cam.k, cam.d, cam.d2.x, given).x;
    }
    let l = law_undistort(law, given);
    return Given(ideal, l.x, l.ok);
}

// Cameras are passed one by one, not as an indexed array: a dynamically indexed array of
// structs lives in memory on most devices (lavapipe included) and costs more than the math.
// Each camera's given target is the point's image moved by `offset` (task.target_noise_px).
fn target_images(cam0: Camera, cam1: Camera, law0: LawCamera, law1: LawCamera, n_cams: u32,
                 path: Target, s: Surface, t: f32, offset: vec4<f32>) -> TargetImages {
    var out: TargetImages;
    let r = reference(path, s, t);
    out.ok = r.ok;
    out.point = r.point;
    let g0 = given_target(cam0, law0, r.point, offset.xy);
    out.pixels[0] = g0.ideal;
    out.law_pixels[0] = g0.law;
    out.law_ok0 = g0.ok;
    out.law_ok1 = true;
    out.velocities[0] = pixel_velocity(cam0, r.point, r.velocity);
    if (n_cams > 1u) {
        let g1 = given_target(cam1, law1, r.point, offset.zw);
        out.pixels[1] = g1.ideal;
        out.law_pixels[1] = g1.law;
        out.law_ok1 = g1.ok;
        out.velocities[1] = pixel_velocity(cam1, r.point, r.velocity);
    }
    return out;
}

// Step k's pixel noise in pixels from the step's generator words: (u, v) of camera 0, then of
// camera 1.
fn pixel_noise_of(w: vec4<u32>, sigma_px: f32) -> vec4<f32> {
    return vec4<f32>(normal_pair(w.x, w.y), normal_pair(w.z, w.w)) * sigma_px;
}

// Step k's two unit normal encoder draws from the step's generator words.
fn encoder_noise_of(w: vec4<u32>) -> vec2<f32> {
    return normal_pair(w.x, w.y);
}

// Writes step k of the trial recorded at records[base + k], as cpu::trial's `emit` builds it.
fn record_step(base: u32, k: u32, t: f32, error_px: f32, error_mm: f32, p0: Pixel, p1: Pixel,
               meas0: vec2<f32>, meas1: vec2<f32>, goal: TargetImages, n_cams: u32, z: vec3<f32>,
               omega: vec3<f32>, has_omega: bool) {
    var r: StepRecord;
    r.k = k;
    r.flags = select(0u, 1u, has_omega) | select(0u, 2u, p0.in_front) | 8u;
    if (n_cams > 1u) {
        r.flags = r.flags | select(0u, 4u, p1.in_front) | 16u;
    }
    r.errors = vec4<f32>(t, error_px, error_mm, 0.0);
    r.p_true = vec4<f32>(p0.uv, p1.uv);
    r.p_meas = vec4<f32>(meas0, meas1);
    r.p_target = vec4<f32>(goal.pixels[0], goal.pixels[1]);
    r.z = vec4<f32>(z, 0.0);
    r.omega = vec4<f32>(omega, 0.0);
    records[base + k] = r;
}

fn all_finite(v: vec3<f32>) -> bool {
    // NaN fails every comparison; infinities exceed the largest f32.
    return all(abs(v) <= vec3<f32>(3.4028235e38));
}

// `record_base` is where this (trial, law)'s steps go in `records` (recording variant only).
fn run_trial(index: u32, law: u32, record_base: u32) -> TrialResult {
    // A failure decided before the first step (calibration_failed): no step runs.
    let failed_before = trials[index].ints.w;
    if (failed_before != FAILURE_NONE) {
        var out: TrialResult;
        out.failure = failed_before;
        if (WITH_PERFORMANCE && trials[index].sim.y != 0.0) {
            out.metrics[METRIC_PERFORMANCE] = PERFORMANCE_OF_DISCRETE_FAILURE;
            out.present = 1u << METRIC_PERFORMANCE;
        }
        return out;
    }
    let cam0 = trials[index].cameras[0];
    let cam1 = trials[index].cameras[1];
    let law_cam0 = trials[index].law_cameras[0];
    let law_cam1 = trials[index].law_cameras[1];
    let surface = trials[index].surface;
    let path = trials[index].target_path;
    let plane = trials[index].plane;
    let key = trials[index].key;
    let dt = trials[index].sim.x;
    let gain = trials[index].gains[law];
    let tolerance_px = trials[index].sim.z;
    let max_rate = trials[index].sim.w;
    let sigma_px = trials[index].sensor.x;
    let sigma_enc = trials[index].sensor.y;
    let cos_range = trials[index].sensor.z;
    let steps = trials[index].ints.x;
    let latency = min(trials[index].ints.y, MAX_LATENCY_FRAMES);
    let n_cams = trials[index].ints.z;
    let used = cameras_used(law);
    let tracking = is_tracking(path);

    // A regulation target does not move: its images are computed once.
    let target_offset = trials[index].target_offset;
    let fixed_target = target_images(cam0, cam1, law_cam0, law_cam1, n_cams, path, surface, 0.0, target_offset);
    var acc = metrics_new(dt, steps, tolerance_px, tracking, fixed_target.pixels[0]);
    acc.performance = trials[index].sim.y != 0.0;
    // The performance value's margins count from the task's own extent (cpu::trial).
    let range_rad = trials[index].sensor.w;
    let mirror_ref = max(mirror_margin(normalize(fixed_target.point).z, range_rad), mirror_margin(trials[index].start.z, range_rad));
    var image_ref0 = image_margin(cam0, fixed_target.pixels[0]);
    var image_ref1 = image_margin(cam1, fixed_target.pixels[1]);
    let stereo_scale = trials[index].stereo_e0.w;
    let stereo_origin = trials[index].stereo_origin;
    let stereo = StereoPair(trials[index].stereo_f, trials[index].stereo_e0.xyz, trials[index].stereo_e1.xyz);
    acc.stereo = WITH_STEREO && stereo_scale > 0.0 && used > 1u;
    // Measurements of the last latency + 1 steps, per camera.
    var history0: array<vec2<f32>, 33>;
    var history1: array<vec2<f32>, 33>;
    // Whether the measurement of each of those steps could not be undistorted.
    var unreadable_history: array<bool, 33>;
    var diverge_above = 3.4028235e38;
    var z = trials[index].start.xyz;
    // One exit, after the loop: a `return` inside it costs more than a `break` on lavapipe.
    var failure = FAILURE_NONE;
    var recorded = 0u;
    // The last step's spot image and given target in camera 0 (incoherent targets' metrics).
    var last_p0 = vec2<f32>(0.0);
    var last_goal0 = vec2<f32>(0.0);
    let pixel_noise = WITH_PIXEL_NOISE && sigma_px > 0.0;
    let encoder_noise = WITH_ENCODER_NOISE && sigma_enc > 0.0;
    // Step k's generator words are drawn at the end of step k - 1, after the mirror moves, and
    // turned into normal numbers at the start of step k. Neither depends on the state: placed
    // there, lavapipe's CPU works on them while the state waits for its divisions and square
    // roots. Measured on the trifocal law, the split is about 8 % faster than both at the end of
    // the step before, which was 10-20 % faster than both where the noise is used.
    var pixel_w = vec4<u32>(0u);
    if (pixel_noise) {
        pixel_w = draw(key, STREAM_PIXEL_NOISE, 0u);
    }
    var encoder_w = vec4<u32>(0u);
    if (encoder_noise) {
        encoder_w = draw(key, STREAM_ENCODER_NOISE, 0u);
    }

    for (var k = 0u; k <= steps; k = k + 1u) {
        let t = f32(k) * dt;
        // Unguarded: only noisy trials use them, and a guard here costs the masking.
        let pixel_n = pixel_noise_of(pixel_w, sigma_px);
        let encoder_n = encoder_noise_of(encoder_w);

        // 1. The true spot and its images.
        let hit = surface_intersect(surface, z, t);
        if (!hit.hit) {
            failure = FAILURE_MISSED_SURFACE;
            break;
        }
        metrics_bound(&acc, excess(mirror_margin(z.z, range_rad), mirror_ref));
        if (!within_range(z, cos_range)) {
            failure = FAILURE_MIRROR_LIMIT;
            break;
        }
        let spot = z * hit.t;
        // The ideal pixels (metrics) and the raw ones (what each camera shows).
        let p0 = project(cam0, spot);
        var p1 = Pixel(vec2<f32>(0.0), false);
        if (n_cams > 1u) {
            p1 = project(cam1, spot);
        }
        var raw0 = p0;
        var raw1 = p1;
        if (WITH_DISTORTION) {
            raw0 = raw_pixel(cam0, p0.uv);
            raw0.in_front = raw0.in_front && p0.in_front;
            raw1 = raw_pixel(cam1, p1.uv);
            raw1.in_front = raw1.in_front && p1.in_front;
        }
        if (WITH_PERFORMANCE && raw0.in_front) {
            let m = image_margin(cam0, raw0.uv);
            if (k == 0u) {
                image_ref0 = max(image_ref0, m);
            }
            metrics_bound(&acc, excess(m, image_ref0));
        }
        if (WITH_PERFORMANCE && used > 1u && raw1.in_front) {
            let m = image_margin(cam1, raw1.uv);
            if (k == 0u) {
                image_ref1 = max(image_ref1, m);
            }
            metrics_bound(&acc, excess(m, image_ref1));
        }
        if (!(raw0.in_front && in_image(cam0, raw0.uv)) || (used > 1u && !(raw1.in_front && in_image(cam1, raw1.uv)))) {
            failure = FAILURE_LEFT_FOV;
            break;
        }
        var goal = fixed_target;
        if (WITH_TRACKING && tracking) {
            goal = target_images(cam0, cam1, law_cam0, law_cam1, n_cams, path, surface, t, target_offset);
            if (!goal.ok) {
                failure = FAILURE_MISSED_SURFACE;
                break;
            }
        }
        let error_px = length(p0.uv - goal.pixels[0]);
        let error_mm = length(spot - goal.point);
        if (!(abs(error_px) <= 3.4028235e38 && abs(error_mm) <= 3.4028235e38)) {
            failure = FAILURE_NON_FINITE;
            break;
        }
        if (k == 0u) {
            diverge_above = max(10.0 * error_px, diagonal(cam0));
        } else {
            metrics_bound(&acc, error_px / diverge_above);
            if (error_px > diverge_above) {
                failure = FAILURE_DIVERGED;
                break;
            }
        }
        metrics_update(&acc, k, error_px, error_mm, p0.uv);
        last_p0 = p0.uv;
        last_goal0 = goal.pixels[0];
        // The recorder also records the measurements of the last step.
        if (!WITH_RECORDING && k == steps) {
            break;
        }

        // 2. Measurements (the raw detection with its noise, as the law reads it), latency,
        // encoder.
        let slot = k % (latency + 1u);
        var meas0 = raw0.uv;
        var meas1 = raw1.uv;
        if (pixel_noise) {
            meas0 = meas0 + pixel_n.xy;
            // A camera the law does not read is measured only for the record.
            if (used > 1u || (WITH_RECORDING && n_cams > 1u)) {
                meas1 = meas1 + pixel_n.zw;
            }
        }
        var unreadable = false;
        if (WITH_DISTORTION) {
            let u0 = law_undistort(law_cam0, meas0);
            meas0 = u0.x;
            unreadable = !u0.ok;
            if (n_cams > 1u) {
                let u1 = law_undistort(law_cam1, meas1);
                meas1 = u1.x;
                unreadable = unreadable || (used > 1u && !u1.ok);
            }
        }
        // The optimal stereo correction of the pair the law reads (both cameras see the spot).
        if (WITH_STEREO && acc.stereo && !unreadable) {
            let c = correct(stereo, (meas0 - stereo_origin.xy) / stereo_scale, (meas1 - stereo_origin.zw) / stereo_scale);
            if (c.ok) {
                meas0 = c.m0 * stereo_scale + stereo_origin.xy;
                meas1 = c.m1 * stereo_scale + stereo_origin.zw;
            } else {
                acc.stereo_degenerate = acc.stereo_degenerate + 1u;
            }
        }
        if (WITH_RECORDING && k == steps) {
            record_step(record_base, k, t, error_px, error_mm, p0, p1, meas0, meas1, goal, n_cams, z, vec3<f32>(0.0), false);
            recorded = k + 1u;
            break;
        }
        if (WITH_LATENCY) {
            history0[slot] = meas0;
            history1[slot] = meas1;
            if (WITH_DISTORTION) {
                unreadable_history[slot] = unreadable;
            }
        }
        var seen_slot = 0u;
        if (k >= latency) {
            seen_slot = (k - latency) % (latency + 1u);
        }
        var z_hat = z;
        if (encoder_noise) {
            z_hat = encoder_reading(z, sigma_enc, encoder_n);
        }

        // 3. The law, saturated.
        // Without latency the law sees this step's measurement.
        var m0 = meas0;
        var m1 = meas1;
        var unreadable_seen = unreadable;
        if (WITH_LATENCY) {
            m0 = history0[seen_slot];
            m1 = history1[seen_slot];
            if (WITH_DISTORTION) {
                unreadable_seen = unreadable_history[seen_slot];
            }
        }
        // The measurement or target the law reads could not be undistorted.
        if (WITH_DISTORTION && (unreadable_seen || !goal.law_ok0 || (used > 1u && !goal.law_ok1))) {
            failure = FAILURE_UNDISTORT_FAILED;
            if (WITH_RECORDING) {
                record_step(record_base, k, t, error_px, error_mm, p0, p1, meas0, meas1, goal, n_cams, z, vec3<f32>(0.0), false);
                recorded = k + 1u;
            }
            break;
        }
        // λ(x) at the measured camera-0 error the law receives.
        var lambda = gain.z;
        if (gain.x != 0.0) {
            lambda = gain.x * exp(-gain.y * length(m0 - goal.law_pixels[0])) + gain.z;
        }
        let pd0 = -lambda * (m0 - goal.law_pixels[0]) + goal.velocities[0];
        let pd1 = -lambda * (m1 - goal.law_pixels[1]) + goal.velocities[1];
        let result = law_omega(
            law, z_hat,
            vec3<f32>(m0, 1.0), vec3<f32>(m1, 1.0),
            vec3<f32>(pd0, 0.0), vec3<f32>(pd1, 0.0),
            vec3<f32>(goal.law_pixels[0], 1.0),
            law_cam0, law_cam1, plane,
        );
        if (result.failure != FAILURE_NONE || !all_finite(result.omega)) {
            failure = select(FAILURE_NON_FINITE, result.failure, result.failure != FAILURE_NONE);
            if (WITH_RECORDING) {
                record_step(record_base, k, t, error_px, error_mm, p0, p1, meas0, meas1, goal, n_cams, z, vec3<f32>(0.0), false);
                recorded = k + 1u;
            }
            break;
        }
        let rate = saturate_rate(result.omega, max_rate);
        if (WITH_RECORDING) {
            record_step(record_base, k, t, error_px, error_mm, p0, p1, meas0, meas1, goal, n_cams, z, rate_vector(rate), true);
            recorded = k + 1u;
        }

        // 4. The mirror moves.
        z = advance(z, rate, dt);
        if (pixel_noise) {
            pixel_w = draw(key, STREAM_PIXEL_NOISE, k + 1u);
        }
        if (encoder_noise) {
            encoder_w = draw(key, STREAM_ENCODER_NOISE, k + 1u);
        }
    }
    var out = metrics_finish(acc, failure);
    out.recorded = recorded;
    let fixed = trials[index].fixed_point;
    if (failure == FAILURE_NONE && fixed.w > 0.0) {
        incoherent_metrics(&out, cam0, last_p0, last_goal0, fixed);
    }
    return out;
}

// The metrics of incoherent targets at the last step (cpu::trial::incoherent_metrics).
fn incoherent_metrics(out: ptr<function, TrialResult>, cam: Camera, p: vec2<f32>, given: vec2<f32>, fixed: vec4<f32>) {
    // The mirror's centre in camera 0, homogeneous: K Rᵀ (0 - C).
    let cp = transpose(cam.r) * (-cam.c.xyz);
    let centre = vec3<f32>(cam.k.x * cp.x + cam.k.z * cp.z, cam.k.y * cp.y + cam.k.w * cp.z, cp.z);
    let line = cross(centre, vec3<f32>(p, 1.0));
    let e = p - given;
    let across = abs(dot(line, vec3<f32>(given, 1.0))) / length(line.xy);
    (*out).metrics[METRIC_FINAL_ERROR_ACROSS_PX] = across;
    (*out).metrics[METRIC_FINAL_ERROR_ALONG_PX] = sqrt(max(dot(e, e) - across * across, 0.0));
    (*out).present = (*out).present | (1u << METRIC_FINAL_ERROR_ACROSS_PX) | (1u << METRIC_FINAL_ERROR_ALONG_PX);
    if (fixed.z > 0.0) {
        (*out).metrics[METRIC_FIXED_POINT_ERROR_PX] = length(p - fixed.xy);
        (*out).present = (*out).present | (1u << METRIC_FIXED_POINT_ERROR_PX);
    }
}

@compute @workgroup_size(64)
fn run_trials(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let item = gid.y * (nwg.x * 64u) + gid.x;
    if (LAW == ANY_LAW) {
        // Trial-major: the laws of one trial run side by side.
        if (item >= params.count * params.n_laws) {
            return;
        }
        let j = item % params.n_laws;
        results[item] = run_trial(item / params.n_laws, params.laws[j / 4u][j % 4u], item * params.record_stride);
    } else {
        // One invocation per trial; the host dispatches once per law.
        if (item >= params.count) {
            return;
        }
        var j = 0u;
        for (var s = 0u; s < params.n_laws; s = s + 1u) {
            if (params.laws[s / 4u][s % 4u] == LAW) {
                j = s;
            }
        }
        let slot = item * params.n_laws + j;
        results[slot] = run_trial(item, LAW, slot * params.record_stride);
    }
}

// Generator check: rng_out[i] = philox4x32_10(rng_in[2i], rng_in[2i + 1].xy).
@group(0) @binding(3) var<storage, read> rng_in: array<vec4<u32>>;
@group(0) @binding(4) var<storage, read_write> rng_out: array<vec4<u32>>;

@compute @workgroup_size(64)
fn rng_test(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= arrayLength(&rng_out)) {
        return;
    }
    rng_out[i] = philox4x32_10(rng_in[2u * i], rng_in[2u * i + 1u].xy);
}
