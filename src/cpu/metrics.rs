//! Per-trial metrics (docs/model.md, "Metrics"), accumulated online: each step updates a few
//! numbers, so no trajectory has to be stored and the WGSL side can keep the same state.

use crate::model::Failure;
use nalgebra::Vector2;

pub use crate::model::Metrics;

/// Running state of the metrics of one trial.
#[derive(Clone, Debug)]
pub struct MetricsAccumulator {
    dt: f64,
    tolerance_px: f64,
    tracking: bool,
    /// Start and end of the ideal straight image path (regulation).
    segment: (Vector2<f64>, Vector2<f64>),
    e0: f64,
    last_error_px: f64,
    last_error_mm: f64,
    /// Last step whose error exceeded the tolerance.
    last_violation: Option<u32>,
    t90_step: Option<u32>,
    straightness: f64,
    settled: bool,
    tracking_sum_sq: f64,
    tracking_count: u32,
    tracking_max: f64,
    tail: TailFit,
    /// Steps whose measured pair the stereo correction left as it was; `None` where the trial
    /// corrects no pair (no correction, or a law that uses one camera).
    pub stereo_degenerate: Option<u32>,
    /// The largest margin of the running failure modes so far (field of view, mirror range,
    /// divergence); `None` where the performance value is not wanted.
    margin: Option<f64>,
}

/// The performance value of a trial that failed without a margin of its own (the spot missed
/// the surface, a singular law, a non-finite value, calibration or undistortion failed).
pub const PERFORMANCE_OF_DISCRETE_FAILURE: f64 = 2.0;

/// The smallest performance value of a failed trial: a trial failing exactly at a margin of 1
/// (a pixel on the image's edge) is put above 1, so that `performance > 1` is the failure.
pub const PERFORMANCE_OF_FAILURE: f64 = 1.0 + f32::EPSILON as f64;

/// How far the image point `p` is toward leaving an image of `width` × `height`: the larger of
/// |2x/W − 1| and |2y/H − 1|, 1 on its border.
#[inline]
pub fn image_margin(p: &Vector2<f64>, width: f64, height: f64) -> f64 {
    (2.0 * p.x / width - 1.0)
        .abs()
        .max((2.0 * p.y / height - 1.0).abs())
}

/// How far the beam `z` is toward the mirror's range: its angle from the rest beam over the range.
#[inline]
pub fn mirror_margin(z_z: f64, range_rad: f64) -> f64 {
    z_z.clamp(-1.0, 1.0).acos() / range_rad
}

/// A margin `m` beyond the task's own `reference` (the larger of the start's and the target's),
/// rescaled so that 1 stays the mode's failure: `max(0, (m − r) / (1 − r))`. A trial whose path
/// stays between its start and target scores 0; one at the border scores 1. A reference of 1
/// or more (a start already outside) leaves the margin as it is.
#[inline]
pub fn excess(m: f64, reference: f64) -> f64 {
    if reference < 1.0 {
        ((m - reference) / (1.0 - reference)).max(0.0)
    } else {
        m
    }
}

/// The least-squares slope of ln e against the step over the tail window k >= ceil(0.8 N), the
/// step index centred on the window's middle so that the sums stay small (the WGSL side keeps
/// them in f32).
#[derive(Clone, Debug)]
struct TailFit {
    /// The trial's steps N (the horizon).
    steps: u32,
    from: u32,
    centre: f64,
    n: u32,
    sk: f64,
    skk: f64,
    sy: f64,
    sky: f64,
}

/// Below this error (px) ln e is taken at the floor: an exact zero would make the slope infinite.
pub const TAIL_ERROR_FLOOR_PX: f64 = 1e-30;

/// The first step of the tail window of a trial of `steps` steps: ceil(0.8 steps).
pub fn tail_from(steps: u32) -> u32 {
    (4 * steps).div_ceil(5)
}

impl TailFit {
    fn new(steps: u32) -> Self {
        let from = tail_from(steps);
        Self {
            steps,
            from,
            centre: 0.5 * (f64::from(from) + f64::from(steps)),
            n: 0,
            sk: 0.0,
            skk: 0.0,
            sy: 0.0,
            sky: 0.0,
        }
    }

    fn add(&mut self, k: u32, e: f64) {
        if k < self.from {
            return;
        }
        let x = f64::from(k) - self.centre;
        let y = e.max(TAIL_ERROR_FLOOR_PX).ln();
        self.n += 1;
        self.sk += x;
        self.skk += x * x;
        self.sy += y;
        self.sky += x * y;
    }

    /// -d ln e / dt in 1/s (positive while the error decays), from two points on.
    fn rate(&self, dt: f64) -> Option<f64> {
        let n = f64::from(self.n);
        let det = n * self.skk - self.sk * self.sk;
        (self.n >= 2 && det > 0.0).then(|| -(n * self.sky - self.sk * self.sy) / det / dt)
    }
}

impl MetricsAccumulator {
    /// `target` is the target pixel in camera 0; the start comes with the first update. The
    /// trial runs steps k = 0..=`steps`.
    pub fn new(
        dt: f64,
        steps: u32,
        tolerance_px: f64,
        tracking: bool,
        target: Vector2<f64>,
    ) -> Self {
        Self {
            dt,
            tolerance_px,
            tracking,
            segment: (target, target),
            e0: f64::NAN,
            last_error_px: f64::NAN,
            last_error_mm: f64::NAN,
            last_violation: None,
            t90_step: None,
            straightness: 0.0,
            settled: false,
            tracking_sum_sq: 0.0,
            tracking_count: 0,
            tracking_max: 0.0,
            tail: TailFit::new(steps),
            stereo_degenerate: None,
            margin: None,
        }
    }

    /// Computes the performance value (`performance`) when `wanted`.
    pub fn with_margin(mut self, wanted: bool) -> Self {
        self.margin = wanted.then_some(0.0);
        self
    }

    /// A running failure mode's margin at this step (above 1: that mode fails).
    #[inline]
    pub fn bound(&mut self, margin: f64) {
        if let Some(m) = &mut self.margin {
            *m = m.max(margin);
        }
    }

    /// The performance value of the trial ending with `failure` (docs/model.md "Performance
    /// value"): the running margins, with the final error over the tolerance for a trial that
    /// ran to the end, above 1 exactly when it failed.
    fn performance(&self, failure: Option<Failure>, failed: bool) -> Option<f64> {
        let running = self.margin?;
        // How late a trial settled: its settle step over the horizon's steps (at most 1).
        let settled_at = self.last_violation.map_or(0, |k| k + 1);
        let late = f64::from(settled_at) / f64::from(self.tail.steps);
        let g = match failure.filter(|f| f.ends_trial()) {
            Some(Failure::LeftFov | Failure::MirrorLimit | Failure::Diverged) => running,
            Some(_) => PERFORMANCE_OF_DISCRETE_FAILURE,
            None if failed => running.max(self.last_error_px / self.tolerance_px),
            None => running
                .max(self.last_error_px / self.tolerance_px)
                .max(late),
        };
        Some(if failed {
            g.max(PERFORMANCE_OF_FAILURE)
        } else {
            g.min(1.0)
        })
    }

    /// Step `k`: image error `e_px` and spot error `e_mm`, true pixel `p` in camera 0.
    pub fn update(&mut self, k: u32, e_px: f64, e_mm: f64, p: Vector2<f64>) {
        if k == 0 {
            self.e0 = e_px;
            self.segment.0 = p;
        }
        self.last_error_px = e_px;
        self.last_error_mm = e_mm;
        if e_px > self.tolerance_px {
            self.last_violation = Some(k);
        }
        if self.t90_step.is_none() && e_px <= 0.1 * self.e0 {
            self.t90_step = Some(k);
        }
        if !self.tracking {
            let (a, b) = self.segment;
            self.straightness = self.straightness.max(distance_to_segment(p, a, b));
        }
        if e_px <= self.tolerance_px {
            self.settled = true;
        }
        if self.settled {
            self.tracking_sum_sq += e_px * e_px;
            self.tracking_count += 1;
            self.tracking_max = self.tracking_max.max(e_px);
        }
        self.tail.add(k, e_px);
    }

    /// The metrics after the last step, or after the step at which `failure` ended the trial.
    pub fn finish(&self, failure: Option<Failure>) -> Metrics {
        let t90_s = self.t90_step.map(|k| f64::from(k) * self.dt);
        let rate = t90_s
            .filter(|t| *t > 0.0)
            .map(|t| std::f64::consts::LN_10 / t);
        if let Some(failure) = failure.filter(|f| f.ends_trial()) {
            let performance = self.performance(Some(failure), true);
            return Metrics {
                converged: false,
                failure,
                settle_time_s: None,
                final_error_px: None,
                final_error_mm: None,
                straightness_px: None,
                t90_s,
                rate,
                tracking_rms_px: None,
                tracking_max_px: None,
                tail_rate_per_s: None,
                stereo_degenerate_steps: self.stereo_degenerate.map(f64::from),
                final_error_across_px: None,
                final_error_along_px: None,
                fixed_point_error_px: None,
                performance,
            };
        }
        let converged = self.last_error_px <= self.tolerance_px;
        let settle_step = self.last_violation.map_or(0, |k| k + 1);
        let tracked = self.tracking && self.tracking_count > 0;
        Metrics {
            converged,
            failure: if converged {
                Failure::None
            } else {
                Failure::NotConverged
            },
            settle_time_s: converged.then(|| f64::from(settle_step) * self.dt),
            final_error_px: Some(self.last_error_px),
            final_error_mm: Some(self.last_error_mm),
            straightness_px: (!self.tracking).then_some(self.straightness),
            t90_s,
            rate,
            tracking_rms_px: tracked
                .then(|| (self.tracking_sum_sq / f64::from(self.tracking_count)).sqrt()),
            tracking_max_px: tracked.then_some(self.tracking_max),
            tail_rate_per_s: if converged {
                None
            } else {
                self.tail.rate(self.dt)
            },
            stereo_degenerate_steps: self.stereo_degenerate.map(f64::from),
            // Set by the trial, which has the cameras (incoherent targets).
            final_error_across_px: None,
            final_error_along_px: None,
            fixed_point_error_px: None,
            performance: self.performance(None, !converged),
        }
    }
}

/// Distance from `p` to the segment `[a, b]`.
pub fn distance_to_segment(p: Vector2<f64>, a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let s = if len2 > 0.0 {
        ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * s)).norm()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> Vector2<f64> {
        Vector2::new(x, y)
    }

    #[test]
    fn segment_distance_by_hand() {
        assert_eq!(
            distance_to_segment(v(1.0, 1.0), v(0.0, 0.0), v(2.0, 0.0)),
            1.0
        );
        assert_eq!(
            distance_to_segment(v(-3.0, 4.0), v(0.0, 0.0), v(2.0, 0.0)),
            5.0
        );
        assert_eq!(
            distance_to_segment(v(5.0, 4.0), v(0.0, 0.0), v(2.0, 0.0)),
            5.0
        );
        assert_eq!(
            distance_to_segment(v(3.0, 4.0), v(0.0, 0.0), v(0.0, 0.0)),
            5.0
        );
    }

    /// A hand-made error sequence: 100, 50, 9, 0.6, 0.4, 0.7, 0.3, 0.2 with tolerance 0.5.
    #[test]
    fn regulation_metrics_by_hand() {
        let errors = [100.0, 50.0, 9.0, 0.6, 0.4, 0.7, 0.3, 0.2];
        let mut acc = MetricsAccumulator::new(0.01, 7, 0.5, false, v(0.0, 0.0));
        for (k, e) in errors.iter().enumerate() {
            // The pixel leaves the straight line by 2 px at step 2.
            let off = if k == 2 { 2.0 } else { 0.0 };
            acc.update(k as u32, *e, e / 10.0, v(*e, off));
        }
        let m = acc.finish(None);
        assert!(m.converged);
        assert_eq!(m.failure, Failure::None);
        assert_eq!(m.settle_time_s, Some(0.06)); // last violation at k = 5
        assert_eq!(m.final_error_px, Some(0.2));
        assert_eq!(m.final_error_mm, Some(0.02));
        assert_eq!(m.straightness_px, Some(2.0));
        assert_eq!(m.t90_s, Some(0.02)); // 9 <= 10 at k = 2
        assert!((m.rate.unwrap() - std::f64::consts::LN_10 / 0.02).abs() < 1e-9);
        assert_eq!(m.tracking_rms_px, None);
    }

    #[test]
    fn failures_blank_the_final_metrics_but_keep_t90() {
        let mut acc = MetricsAccumulator::new(0.001, 1, 0.5, false, v(0.0, 0.0));
        acc.update(0, 10.0, 1.0, v(10.0, 0.0));
        acc.update(1, 0.9, 0.1, v(0.9, 0.0));
        let m = acc.finish(Some(Failure::LeftFov));
        assert!(!m.converged);
        assert_eq!(m.failure, Failure::LeftFov);
        assert_eq!(m.final_error_px, None);
        assert_eq!(m.settle_time_s, None);
        assert_eq!(m.straightness_px, None);
        assert_eq!(m.t90_s, Some(0.001));
    }

    #[test]
    fn unconverged_trials_report_their_final_error() {
        let mut acc = MetricsAccumulator::new(0.001, 1, 0.5, false, v(0.0, 0.0));
        acc.update(0, 10.0, 1.0, v(10.0, 0.0));
        acc.update(1, 3.0, 0.3, v(3.0, 0.0));
        let m = acc.finish(None);
        assert_eq!(m.failure, Failure::NotConverged);
        assert_eq!(m.final_error_px, Some(3.0));
        assert_eq!(m.settle_time_s, None);
        assert_eq!(m.t90_s, None);
        assert_eq!(m.rate, None);
        // One step: the tail window (k >= 1) holds a single point, so no slope.
        assert_eq!(m.tail_rate_per_s, None);
    }

    /// e_k = 50 exp(-3 k dt) over 20 steps, never within tolerance: the tail window is
    /// k = 16..=20 (ceil(0.8 * 20) = 16) and the fitted rate is exactly 3 /s.
    #[test]
    fn tail_rate_of_an_exponential_decay() {
        assert_eq!(
            [tail_from(20), tail_from(10), tail_from(5), tail_from(1)],
            [16, 8, 4, 1]
        );
        let dt = 0.01;
        let mut acc = MetricsAccumulator::new(dt, 20, 0.5, false, v(0.0, 0.0));
        for k in 0..=20u32 {
            // Before the window the sequence jumps about: only k >= 16 may count.
            let e = if k < 16 {
                1e3 * f64::from(k % 3 + 1)
            } else {
                50.0 * (-3.0 * f64::from(k) * dt).exp()
            };
            acc.update(k, e, 0.0, v(e, 0.0));
        }
        let m = acc.finish(None);
        assert_eq!(m.failure, Failure::NotConverged);
        assert!(
            (m.tail_rate_per_s.unwrap() - 3.0).abs() < 1e-9,
            "{:?}",
            m.tail_rate_per_s
        );
        // A growing error has a negative rate; a converged trial has none.
        let mut grow = MetricsAccumulator::new(dt, 20, 0.5, false, v(0.0, 0.0));
        let mut done = MetricsAccumulator::new(dt, 20, 0.5, false, v(0.0, 0.0));
        for k in 0..=20u32 {
            let e = (0.5 * f64::from(k) * dt).exp();
            grow.update(k, e, 0.0, v(e, 0.0));
            done.update(k, 0.1, 0.0, v(0.1, 0.0));
        }
        assert!((grow.finish(None).tail_rate_per_s.unwrap() + 0.5).abs() < 1e-9);
        assert_eq!(done.finish(None).tail_rate_per_s, None);
        // A trial ended by a failure has none either.
        assert_eq!(acc.finish(Some(Failure::LeftFov)).tail_rate_per_s, None);
    }

    #[test]
    fn tracking_error_counts_from_the_first_settle() {
        let mut acc = MetricsAccumulator::new(0.001, 3, 0.5, true, v(0.0, 0.0));
        for (k, e) in [10.0, 0.4, 0.6, 0.2].iter().enumerate() {
            acc.update(k as u32, *e, 0.0, v(0.0, 0.0));
        }
        let m = acc.finish(None);
        let rms = ((0.16 + 0.36 + 0.04) / 3.0f64).sqrt();
        assert!((m.tracking_rms_px.unwrap() - rms).abs() < 1e-12);
        assert_eq!(m.tracking_max_px, Some(0.6));
        assert_eq!(m.straightness_px, None);
    }
}
