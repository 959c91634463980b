// Per-trial metrics accumulated online, mirroring src/cpu/metrics.rs.

// Indices into TrialResult.metrics: the codes of model.rs's `Metric` (checked by the
// shared-constants test).
const METRIC_SETTLE_TIME_S: u32 = 0u;
const METRIC_FINAL_ERROR_PX: u32 = 1u;
const METRIC_FINAL_ERROR_MM: u32 = 2u;
const METRIC_STRAIGHTNESS_PX: u32 = 3u;
const METRIC_T90_S: u32 = 4u;
const METRIC_RATE: u32 = 5u;
const METRIC_TRACKING_RMS_PX: u32 = 6u;
const METRIC_TRACKING_MAX_PX: u32 = 7u;
const METRIC_TAIL_RATE_PER_S: u32 = 8u;
const METRIC_STEREO_DEGENERATE_STEPS: u32 = 9u;
const METRIC_FINAL_ERROR_ACROSS_PX: u32 = 10u;
const METRIC_FINAL_ERROR_ALONG_PX: u32 = 11u;
const METRIC_FIXED_POINT_ERROR_PX: u32 = 12u;
const METRIC_PERFORMANCE: u32 = 13u;
// Below this error (px) ln e is taken at the floor (cpu::metrics::TAIL_ERROR_FLOOR_PX).
const TAIL_ERROR_FLOOR_PX: f32 = 1e-30;

const FAILURE_NONE: u32 = 0u;
const FAILURE_NOT_CONVERGED: u32 = 1u;
const FAILURE_DIVERGED: u32 = 2u;
const FAILURE_LEFT_FOV: u32 = 3u;
const FAILURE_MISSED_SURFACE: u32 = 4u;
const FAILURE_MIRROR_LIMIT: u32 = 5u;
const FAILURE_SINGULAR: u32 = 6u;
const FAILURE_NON_FINITE: u32 = 7u;
const FAILURE_CALIBRATION_FAILED: u32 = 8u;
const FAILURE_UNDISTORT_FAILED: u32 = 9u;
// Not a Failure code (see the default of law_omega): the GPU's answer to a law code that is no law.
const FAILURE_NO_SUCH_LAW: u32 = 0xFFFFFFFFu;
const LN_10: f32 = 2.302585092994046;
// "No step yet" for the step counters.
const NO_STEP: u32 = 0xFFFFFFFFu;

struct MetricsAccumulator {
    dt: f32,
    tolerance_px: f32,
    tracking: bool,
    segment_start: vec2<f32>,
    segment_end: vec2<f32>,
    e0: f32,
    last_error_px: f32,
    last_error_mm: f32,
    last_violation: u32,
    t90_step: u32,
    straightness: f32,
    settled: bool,
    tracking_sum_sq: f32,
    tracking_count: u32,
    tracking_max: f32,
    // The tail fit (cpu::metrics::TailFit): first step, centre, and the centred sums.
    tail_from: u32,
    tail_centre: f32,
    tail_n: u32,
    tail_sk: f32,
    tail_skk: f32,
    tail_sy: f32,
    tail_sky: f32,
    // The stereo correction applies (cpu::metrics' stereo_degenerate is Some), and its count.
    stereo: bool,
    stereo_degenerate: u32,
    // The performance value is wanted (cpu::metrics' margin is Some), and the largest margin of
    // the running failure modes so far.
    performance: bool,
    margin: f32,
    // The trial's steps N (the horizon).
    steps: u32,
}

// cpu::metrics::PERFORMANCE_OF_DISCRETE_FAILURE and PERFORMANCE_OF_FAILURE.
const PERFORMANCE_OF_DISCRETE_FAILURE: f32 = 2.0;
const PERFORMANCE_OF_FAILURE: f32 = 1.00000012;

// cpu::metrics::image_margin: the larger of |2x/W − 1| and |2y/H − 1|, 1 on the border.
fn image_margin(cam: Camera, uv: vec2<f32>) -> f32 {
    let m = abs(2.0 * uv / cam.size.xy - vec2<f32>(1.0));
    return max(m.x, m.y);
}

// cpu::metrics::mirror_margin: the beam's angle from the rest beam over the range.
fn mirror_margin(z_z: f32, range_rad: f32) -> f32 {
    return acos(clamp(z_z, -1.0, 1.0)) / range_rad;
}

// cpu::metrics::excess: a margin beyond the task's own reference, rescaled so that 1 stays the
// mode's failure.
fn excess(m: f32, reference: f32) -> f32 {
    if (reference < 1.0) {
        return max((m - reference) / (1.0 - reference), 0.0);
    }
    return m;
}

// cpu::metrics::MetricsAccumulator::bound.
fn metrics_bound(acc: ptr<function, MetricsAccumulator>, margin: f32) {
    if (WITH_PERFORMANCE && (*acc).performance) {
        (*acc).margin = max((*acc).margin, margin);
    }
}

// cpu::metrics::MetricsAccumulator::performance, into r.
fn set_performance(r: ptr<function, TrialResult>, acc: MetricsAccumulator, failure: u32, failed: bool) {
    if (!(WITH_PERFORMANCE && acc.performance)) {
        return;
    }
    var g = max(acc.margin, acc.last_error_px / acc.tolerance_px);
    if (failure == FAILURE_NONE && !failed) {
        // How late the trial settled: its settle step over the horizon's steps.
        var settled_at = 0u;
        if (acc.last_violation != NO_STEP) {
            settled_at = acc.last_violation + 1u;
        }
        g = max(g, f32(settled_at) / f32(acc.steps));
    }
    if (failure == FAILURE_LEFT_FOV || failure == FAILURE_MIRROR_LIMIT || failure == FAILURE_DIVERGED) {
        g = acc.margin;
    } else if (failure != FAILURE_NONE) {
        g = PERFORMANCE_OF_DISCRETE_FAILURE;
    }
    if (failed) {
        g = max(g, PERFORMANCE_OF_FAILURE);
    } else {
        g = min(g, 1.0);
    }
    (*r).metrics[METRIC_PERFORMANCE] = g;
    (*r).present = (*r).present | (1u << METRIC_PERFORMANCE);
}

// ceil(0.8 steps), as cpu::metrics::tail_from.
fn tail_from(steps: u32) -> u32 {
    return (4u * steps + 4u) / 5u;
}

fn metrics_new(dt: f32, steps: u32, tolerance_px: f32, tracking: bool, target_px: vec2<f32>) -> MetricsAccumulator {
    let first = tail_from(steps);
    let centre = 0.5 * (f32(first) + f32(steps));
    return MetricsAccumulator(dt, tolerance_px, tracking, target_px, target_px, 0.0, 0.0, 0.0, NO_STEP, NO_STEP, 0.0, false, 0.0, 0u, 0.0, first, centre, 0u, 0.0, 0.0, 0.0, 0.0, false, 0u, false, 0.0, steps);
}

fn distance_to_segment(p: vec2<f32>, a: vec2<f32>, b: vec2<f32>) -> f32 {
    let ab = b - a;
    let len2 = dot(ab, ab);
    var s = 0.0;
    if (len2 > 0.0) {
        s = clamp(dot(p - a, ab) / len2, 0.0, 1.0);
    }
    return length(p - (a + ab * s));
}

fn metrics_update(acc: ptr<function, MetricsAccumulator>, k: u32, e_px: f32, e_mm: f32, p: vec2<f32>) {
    if (k == 0u) {
        (*acc).e0 = e_px;
        (*acc).segment_start = p;
    }
    (*acc).last_error_px = e_px;
    (*acc).last_error_mm = e_mm;
    if (e_px > (*acc).tolerance_px) {
        (*acc).last_violation = k;
    }
    if ((*acc).t90_step == NO_STEP && e_px <= 0.1 * (*acc).e0) {
        (*acc).t90_step = k;
    }
    if (!(*acc).tracking) {
        (*acc).straightness = max((*acc).straightness, distance_to_segment(p, (*acc).segment_start, (*acc).segment_end));
    }
    if (e_px <= (*acc).tolerance_px) {
        (*acc).settled = true;
    }
    if ((*acc).settled) {
        (*acc).tracking_sum_sq = (*acc).tracking_sum_sq + e_px * e_px;
        (*acc).tracking_count = (*acc).tracking_count + 1u;
        (*acc).tracking_max = max((*acc).tracking_max, e_px);
    }
    if (k >= (*acc).tail_from) {
        let x = f32(k) - (*acc).tail_centre;
        let y = log(max(e_px, TAIL_ERROR_FLOOR_PX));
        (*acc).tail_n = (*acc).tail_n + 1u;
        (*acc).tail_sk = (*acc).tail_sk + x;
        (*acc).tail_skk = (*acc).tail_skk + x * x;
        (*acc).tail_sy = (*acc).tail_sy + y;
        (*acc).tail_sky = (*acc).tail_sky + x * y;
    }
}

// The result after the last step, or after the step at which `failure` ended the trial
// (FAILURE_NONE for a trial that ran to the end). Bit i of `present` marks metrics[i].
fn metrics_finish(acc: MetricsAccumulator, failure: u32) -> TrialResult {
    var r: TrialResult;
    r.failure = failure;
    r.converged = 0u;
    r.present = 0u;
    if (acc.t90_step != NO_STEP) {
        let t90 = f32(acc.t90_step) * acc.dt;
        r.metrics[METRIC_T90_S] = t90;
        r.present = r.present | (1u << METRIC_T90_S);
        if (t90 > 0.0) {
            r.metrics[METRIC_RATE] = LN_10 / t90;
            r.present = r.present | (1u << METRIC_RATE);
        }
    }
    if (acc.stereo) {
        r.metrics[METRIC_STEREO_DEGENERATE_STEPS] = f32(acc.stereo_degenerate);
        r.present = r.present | (1u << METRIC_STEREO_DEGENERATE_STEPS);
    }
    if (failure != FAILURE_NONE) {
        set_performance(&r, acc, failure, true);
        return r;
    }
    let converged = acc.last_error_px <= acc.tolerance_px;
    set_performance(&r, acc, FAILURE_NONE, !converged);
    if (converged) {
        r.converged = 1u;
        var settle_step = 0u;
        if (acc.last_violation != NO_STEP) {
            settle_step = acc.last_violation + 1u;
        }
        r.metrics[METRIC_SETTLE_TIME_S] = f32(settle_step) * acc.dt;
        r.present = r.present | (1u << METRIC_SETTLE_TIME_S);
    } else {
        r.failure = FAILURE_NOT_CONVERGED;
        let n = f32(acc.tail_n);
        let det = n * acc.tail_skk - acc.tail_sk * acc.tail_sk;
        if (acc.tail_n >= 2u && det > 0.0) {
            r.metrics[METRIC_TAIL_RATE_PER_S] = -(n * acc.tail_sky - acc.tail_sk * acc.tail_sy) / det / acc.dt;
            r.present = r.present | (1u << METRIC_TAIL_RATE_PER_S);
        }
    }
    r.metrics[METRIC_FINAL_ERROR_PX] = acc.last_error_px;
    r.metrics[METRIC_FINAL_ERROR_MM] = acc.last_error_mm;
    r.present = r.present | (1u << METRIC_FINAL_ERROR_PX) | (1u << METRIC_FINAL_ERROR_MM);
    if (!acc.tracking) {
        r.metrics[METRIC_STRAIGHTNESS_PX] = acc.straightness;
        r.present = r.present | (1u << METRIC_STRAIGHTNESS_PX);
    } else if (acc.tracking_count > 0u) {
        r.metrics[METRIC_TRACKING_RMS_PX] = sqrt(acc.tracking_sum_sq / f32(acc.tracking_count));
        r.metrics[METRIC_TRACKING_MAX_PX] = acc.tracking_max;
        r.present = r.present | (1u << METRIC_TRACKING_RMS_PX) | (1u << METRIC_TRACKING_MAX_PX);
    }
    return r;
}
