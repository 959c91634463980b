//! One closed-loop trial, step by step, exactly as docs/model.md's "The closed loop, step by step" states it.

use super::laws::{self, LawInput};
use super::metrics::{
    Metrics, MetricsAccumulator, PERFORMANCE_OF_DISCRETE_FAILURE, excess, image_margin,
    mirror_margin,
};
use super::mirror::{advance, encoder_reading, saturate, within_range};
use super::rng::{Stream, draw, normal_pair};
use super::stereo;
use crate::model::{Failure, Law};
use crate::scenario::{MAX_CAMERAS, MAX_LATENCY_FRAMES, Scenario};
use nalgebra::{Vector2, Vector3};

/// The state of one step, for recording. Per-camera entries beyond the rig's cameras are `None`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepRecord {
    pub k: u32,
    pub t: f64,
    pub error_px: f64,
    pub error_mm: f64,
    /// True pixel per camera (`None` behind the camera).
    pub p_true: [Option<Vector2<f64>>; MAX_CAMERAS],
    /// Measured pixel per camera at this step (before latency).
    pub p_meas: [Option<Vector2<f64>>; MAX_CAMERAS],
    pub p_target: [Option<Vector2<f64>>; MAX_CAMERAS],
    pub z: Vector3<f64>,
    /// The saturated rate sent at this step; `None` at k = N and when the law failed.
    pub omega: Option<Vector3<f64>>,
}

/// Receives each step of a trial that is being recorded.
pub trait Recorder {
    /// Whether the loop should build step records at all.
    const ENABLED: bool = true;
    fn record(&mut self, step: &StepRecord);
}

/// Records nothing; the trial loop compiles to the metrics alone.
impl Recorder for () {
    const ENABLED: bool = false;
    #[inline]
    fn record(&mut self, _: &StepRecord) {}
}

impl Recorder for Vec<StepRecord> {
    fn record(&mut self, step: &StepRecord) {
        self.push(*step);
    }
}

fn pixel(p: &Vector3<f64>) -> Vector2<f64> {
    Vector2::new(p.x, p.y)
}

/// The reference point at time `t` and, in every camera, its given target's true ideal pixel
/// (metrics), the pixel the law reads, and its pixel velocity (`NaN` pixels for a camera that
/// has the point behind it; a law pixel that could not be undistorted is `None`).
#[derive(Clone, Copy, Debug)]
struct TargetImages {
    point: Vector3<f64>,
    pixels: [Vector3<f64>; MAX_CAMERAS],
    law_pixels: [Option<Vector3<f64>>; MAX_CAMERAS],
    velocities: [Vector3<f64>; MAX_CAMERAS],
}

fn target_images(sc: &Scenario, t: f64) -> Option<TargetImages> {
    let reference = sc.target.reference(&sc.surface, t)?;
    let nan = Vector3::repeat(f64::NAN);
    let mut images = TargetImages {
        point: reference.point,
        pixels: [nan; MAX_CAMERAS],
        law_pixels: [Some(nan); MAX_CAMERAS],
        velocities: [Vector3::zeros(); MAX_CAMERAS],
    };
    for (i, cam) in sc.cameras.iter().enumerate() {
        if let Some(given) = sc.given_target(i, &reference.point) {
            images.pixels[i] = given.ideal;
            images.law_pixels[i] = given.law.ok();
        }
        images.velocities[i] = cam.pixel_velocity(&reference.point, &reference.velocity);
    }
    Some(images)
}

/// What the law reads of a camera's raw detection `m`: undistorted with its belief, `None`
/// where that fails (`undistort_failed` once the law reads it).
fn law_reading(sc: &Scenario, i: usize, m: &Vector3<f64>) -> Option<Vector3<f64>> {
    sc.estimate.cameras[i].undistort(m).ok()
}

/// Step k's pixel noise in pixels, per camera, from the step's generator words `w`: camera i's
/// is words 2i and 2i + 1. trial.wgsl draws the words at the end of the step before and
/// transforms them at the start of the step, where lavapipe overlaps them with the state's
/// chain; here both happen where the noise is used.
fn pixel_noise_of(w: [u32; 4], sigma_px: f64) -> [Vector3<f64>; MAX_CAMERAS] {
    std::array::from_fn(|i| {
        let (du, dv) = normal_pair(w[2 * i], w[2 * i + 1]);
        Vector3::new(du, dv, 0.0) * sigma_px
    })
}

/// Step k's two unit normal encoder draws from the step's generator words.
fn encoder_noise_of(w: [u32; 4]) -> (f64, f64) {
    normal_pair(w[0], w[1])
}

/// Runs `law` on `sc` and returns its metrics; each step goes to `recorder`.
pub fn run_trial<R: Recorder>(sc: &Scenario, law: Law, recorder: &mut R) -> Metrics {
    if let Some(failure) = sc.failed {
        // Decided before the first step (calibration_failed): no step runs, no metric applies.
        let mut m = Metrics::empty(false, failure);
        if sc.sim.performance {
            m.performance = Some(PERFORMANCE_OF_DISCRETE_FAILURE);
        }
        return m;
    }
    let cams = &sc.cameras;
    let n_cams = cams.len();
    let used = law.cameras_used();
    let cos_range = sc.mirror.cos_range();
    let latency = sc.sensor.latency_frames.min(MAX_LATENCY_FRAMES) as usize;
    let (dt, steps) = (sc.sim.dt, sc.sim.steps);
    let tracking = sc.target.is_tracking();
    let nan = Vector3::repeat(f64::NAN);

    // A regulation target does not move: its images are computed once.
    let regulation_target = if tracking {
        None
    } else {
        target_images(sc, 0.0)
    };
    let target_px0 =
        target_images(sc, 0.0).map_or(Vector2::repeat(f64::NAN), |r| pixel(&r.pixels[0]));
    let mut acc = MetricsAccumulator::new(dt, steps, sc.sim.tolerance_px, tracking, target_px0)
        .with_margin(sc.sim.performance);
    // The performance value's margins count from the task's own extent: the start's and the
    // target's beam angle and image positions (the images' set at step 0).
    let range_rad = sc.mirror.range_rad();
    let target0 = if sc.sim.performance {
        target_images(sc, 0.0)
    } else {
        None
    };
    let mirror_ref = target0.as_ref().map_or(0.0, |r| {
        mirror_margin(r.point.normalize().z, range_rad).max(mirror_margin(sc.start.z, range_rad))
    });
    let mut image_ref = [0.0; MAX_CAMERAS];
    for (i, cam) in cams.iter().enumerate() {
        if let Some(r) = &target0 {
            image_ref[i] = image_margin(&r.pixels[i].xy(), cam.width, cam.height);
        }
    }
    if sc.stereo.is_some() && used > 1 {
        acc.stereo_degenerate = Some(0);
    }
    let mut history = [[nan; MAX_CAMERAS]; MAX_LATENCY_FRAMES as usize + 1];
    let mut unreadable_history = [false; MAX_LATENCY_FRAMES as usize + 1];
    let mut diverge_above = f64::INFINITY;
    let mut z = sc.start;
    // The last step's spot image and given target in camera 0 (incoherent targets' metrics).
    let mut last = (nan, nan);

    for k in 0..=steps {
        let t = f64::from(k) * dt;
        // 1. The true spot and its images.
        let Some(d) = sc.surface.intersect(&z, t) else {
            return acc.finish(Some(Failure::MissedSurface));
        };
        acc.bound(excess(mirror_margin(z.z, range_rad), mirror_ref));
        if !within_range(&z, cos_range) {
            return acc.finish(Some(Failure::MirrorLimit));
        }
        let spot = z * d;
        // The ideal pixels (metrics) and the raw ones (what each camera shows; `None` beyond
        // the distortion's fold).
        let mut p_true = [None; MAX_CAMERAS];
        let mut p_raw = [None; MAX_CAMERAS];
        for (i, cam) in cams.iter().enumerate() {
            p_true[i] = cam.project(&spot);
            p_raw[i] = p_true[i].and_then(|p| cam.raw(&p));
        }
        for i in 0..used {
            if let Some(p) = p_raw[i] {
                let m = image_margin(&p.xy(), cams[i].width, cams[i].height);
                if k == 0 {
                    image_ref[i] = image_ref[i].max(m);
                }
                acc.bound(excess(m, image_ref[i]));
            }
        }
        if (0..used).any(|i| !p_raw[i].is_some_and(|p| cams[i].in_image(&p))) {
            return acc.finish(Some(Failure::LeftFov));
        }
        let target = match regulation_target {
            Some(fixed) => fixed,
            // Validation guarantees a reference at every step; a miss here would be a moving
            // surface leaving the target's ray, which is the target missing the surface.
            None => match target_images(sc, t) {
                Some(target) => target,
                None => return acc.finish(Some(Failure::MissedSurface)),
            },
        };
        let p_star = target.pixels;
        let law_star = target.law_pixels;
        let p0 = p_true[0].unwrap_or(nan);
        let error_px = (pixel(&p0) - pixel(&p_star[0])).norm();
        let error_mm = (spot - target.point).norm();
        if !(error_px.is_finite() && error_mm.is_finite()) {
            return acc.finish(Some(Failure::NonFinite));
        }
        if k == 0 {
            diverge_above = (10.0 * error_px).max(cams[0].diagonal());
        } else {
            acc.bound(error_px / diverge_above);
            if error_px > diverge_above {
                return acc.finish(Some(Failure::Diverged));
            }
        }
        acc.update(k, error_px, error_mm, pixel(&p0));
        last = (p0, p_star[0]);

        // 2. Measurements (the raw detection with its noise, as the law reads it), latency,
        // encoder.
        let mut measured = [nan; MAX_CAMERAS];
        let sigma_px = sc.sensor.pixel_noise_px;
        let noise = (sigma_px > 0.0)
            .then(|| pixel_noise_of(draw(sc.noise, Stream::PixelNoise, k), sigma_px));
        // A camera the law does not read is measured only for the record.
        let measured_cams = if R::ENABLED { n_cams } else { used };
        let mut unreadable = false;
        for i in 0..measured_cams {
            if let Some(p) = p_raw[i] {
                let raw = noise.map_or(p, |n| p + n[i]);
                match law_reading(sc, i, &raw) {
                    Some(m) => measured[i] = m,
                    None => unreadable |= i < used,
                }
            }
        }
        // The optimal stereo correction of the pair the law reads (both cameras see the spot:
        // a law that uses them both has passed the field-of-view check).
        if let (Some(pair), Some(degenerate)) = (&sc.stereo, acc.stereo_degenerate.as_mut())
            && !unreadable
        {
            match stereo::correct(pair, pixel(&measured[0]), pixel(&measured[1])) {
                Some((m0, m1)) => {
                    measured[0] = m0.push(1.0);
                    measured[1] = m1.push(1.0);
                }
                None => *degenerate += 1,
            }
        }
        history[k as usize % (latency + 1)] = measured;
        unreadable_history[k as usize % (latency + 1)] = unreadable;
        let mut emit = |omega: Option<Vector3<f64>>| {
            if R::ENABLED {
                recorder.record(&StepRecord {
                    k,
                    t,
                    error_px,
                    error_mm,
                    p_true: p_true.map(|p| p.map(|p| pixel(&p))),
                    p_meas: [0, 1]
                        .map(|i| (i < n_cams && p_true[i].is_some()).then(|| pixel(&measured[i]))),
                    p_target: [0, 1].map(|i| (i < n_cams).then(|| pixel(&p_star[i]))),
                    z,
                    omega,
                });
            }
        };
        if k == steps {
            emit(None);
            break;
        }
        let k = k as usize;
        let seen_slot = if k >= latency {
            (k - latency) % (latency + 1)
        } else {
            0
        };
        let seen = history[seen_slot];
        // The measurement or target the law reads could not be undistorted.
        if unreadable_history[seen_slot] || law_star[..used].iter().any(Option::is_none) {
            emit(None);
            return acc.finish(Some(Failure::UndistortFailed));
        }
        let sigma_enc = sc.sensor.encoder_noise_rad;
        let z_hat = if sigma_enc > 0.0 {
            let (n0, n1) = encoder_noise_of(draw(sc.noise, Stream::EncoderNoise, k as u32));
            encoder_reading(&z, sigma_enc, n0, n1)
        } else {
            z
        };

        // 3. The law, saturated.
        let mut pd_dot = [Vector3::zeros(); MAX_CAMERAS];
        let error = |i: usize| seen[i] - law_star[i].unwrap_or(nan);
        // λ(x) at the measured camera-0 error the law receives.
        let gain = sc.sim.gain(law).at(error(0).xy().norm());
        for (i, pd) in pd_dot.iter_mut().enumerate().take(n_cams) {
            let e = error(i);
            *pd = Vector3::new(
                -gain * e.x + target.velocities[i].x,
                -gain * e.y + target.velocities[i].y,
                0.0,
            );
        }
        let input = LawInput {
            z_hat,
            measured: seen,
            pd_dot,
            target: law_star.map(|t| t.unwrap_or(nan)),
            estimate: &sc.estimate,
        };
        let rate = match laws::omega(law, &input) {
            Ok(w) if w.iter().all(|c| c.is_finite()) => saturate(w, sc.mirror.max_rate),
            failed => {
                emit(None);
                let reason = match failed {
                    Err(laws::Singular) => Failure::Singular,
                    Ok(_) => Failure::NonFinite,
                };
                return acc.finish(Some(reason));
            }
        };
        emit(Some(rate.vector()));

        // 4. The mirror moves.
        z = advance(&z, &rate, dt);
    }
    let mut metrics = acc.finish(None);
    if sc.incoherent {
        incoherent_metrics(sc, last.0, last.1, &mut metrics);
    }
    metrics
}

/// The metrics of incoherent targets at the last step (docs/model.md, "Incoherent targets"):
/// the final error split across and along the final beam's epipolar line in camera 0 (the line
/// through camera 0's images of the mirror's centre and of the spot `p`), and the distance of
/// `p` from camera 0's image of the trifocal fixed point.
pub fn incoherent_metrics(sc: &Scenario, p: Vector3<f64>, target: Vector3<f64>, m: &mut Metrics) {
    let cam = &sc.cameras[0];
    // The mirror's centre, homogeneous (it may lie behind the camera: the line is still its).
    let centre = cam.k * cam.to_camera(&Vector3::zeros());
    let line = centre.cross(&p);
    let e = pixel(&p) - pixel(&target);
    let across = (line.dot(&target) / line.xy().norm()).abs();
    m.final_error_across_px = Some(across);
    m.final_error_along_px = Some((e.norm_squared() - across * across).max(0.0).sqrt());
    m.fixed_point_error_px = sc.fixed_point_px.map(|f| (pixel(&p) - f).norm());
}
