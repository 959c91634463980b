//! One closed-loop trial, step by step, exactly as docs/model.md's "The closed loop, step by step" states it.

use super::laws::{self, LawInput};
use super::metrics::{Metrics, MetricsAccumulator};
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

/// The reference point at time `t` and its pixels and pixel velocities in every camera
/// (`NaN` pixels for a camera that has the point behind it).
#[derive(Clone, Copy, Debug)]
struct TargetImages {
    point: Vector3<f64>,
    pixels: [Vector3<f64>; MAX_CAMERAS],
    velocities: [Vector3<f64>; MAX_CAMERAS],
}

fn target_images(sc: &Scenario, t: f64) -> Option<TargetImages> {
    let reference = sc.target.reference(&sc.surface, t)?;
    let mut images = TargetImages {
        point: reference.point,
        pixels: [Vector3::repeat(f64::NAN); MAX_CAMERAS],
        velocities: [Vector3::zeros(); MAX_CAMERAS],
    };
    for (i, cam) in sc.cameras.iter().enumerate() {
        // Camera i's given target: the point's image, moved by `task.target_noise_px`.
        let offset = sc.target_offset_px[i].push(0.0);
        images.pixels[i] = cam
            .project(&reference.point)
            .map_or(images.pixels[i], |p| p + offset);
        images.velocities[i] = cam.pixel_velocity(&reference.point, &reference.velocity);
    }
    Some(images)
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
        return Metrics::empty(false, failure);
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
    let mut acc = MetricsAccumulator::new(dt, steps, sc.sim.tolerance_px, tracking, target_px0);
    if sc.stereo.is_some() && used > 1 {
        acc.stereo_degenerate = Some(0);
    }
    let mut history = [[nan; MAX_CAMERAS]; MAX_LATENCY_FRAMES as usize + 1];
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
        if !within_range(&z, cos_range) {
            return acc.finish(Some(Failure::MirrorLimit));
        }
        let spot = z * d;
        let mut p_true = [None; MAX_CAMERAS];
        for (p, cam) in p_true.iter_mut().zip(cams) {
            *p = cam.project(&spot);
        }
        if (0..used).any(|i| !p_true[i].is_some_and(|p| cams[i].in_image(&p))) {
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
        let p0 = p_true[0].unwrap_or(nan);
        let error_px = (pixel(&p0) - pixel(&p_star[0])).norm();
        let error_mm = (spot - target.point).norm();
        if !(error_px.is_finite() && error_mm.is_finite()) {
            return acc.finish(Some(Failure::NonFinite));
        }
        if k == 0 {
            diverge_above = (10.0 * error_px).max(cams[0].diagonal());
        } else if error_px > diverge_above {
            return acc.finish(Some(Failure::Diverged));
        }
        acc.update(k, error_px, error_mm, pixel(&p0));
        last = (p0, p_star[0]);

        // 2. Measurements, latency, encoder.
        let mut measured = [nan; MAX_CAMERAS];
        let sigma_px = sc.sensor.pixel_noise_px;
        let noise = (sigma_px > 0.0)
            .then(|| pixel_noise_of(draw(sc.noise, Stream::PixelNoise, k), sigma_px));
        // A camera the law does not read is measured only for the record.
        let measured_cams = if R::ENABLED { n_cams } else { used };
        for i in 0..measured_cams {
            if let Some(p) = p_true[i] {
                measured[i] = noise.map_or(p, |n| p + n[i]);
            }
        }
        // The optimal stereo correction of the pair the law reads (both cameras see the spot:
        // a law that uses them both has passed the field-of-view check).
        if let (Some(pair), Some(degenerate)) = (&sc.stereo, acc.stereo_degenerate.as_mut()) {
            match stereo::correct(pair, pixel(&measured[0]), pixel(&measured[1])) {
                Some((m0, m1)) => {
                    measured[0] = m0.push(1.0);
                    measured[1] = m1.push(1.0);
                }
                None => *degenerate += 1,
            }
        }
        history[k as usize % (latency + 1)] = measured;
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
        let seen = if k >= latency {
            history[(k - latency) % (latency + 1)]
        } else {
            history[0]
        };
        let sigma_enc = sc.sensor.encoder_noise_rad;
        let z_hat = if sigma_enc > 0.0 {
            let (n0, n1) = encoder_noise_of(draw(sc.noise, Stream::EncoderNoise, k as u32));
            encoder_reading(&z, sigma_enc, n0, n1)
        } else {
            z
        };

        // 3. The law, saturated.
        let mut pd_dot = [Vector3::zeros(); MAX_CAMERAS];
        for i in 0..n_cams {
            let e = seen[i] - p_star[i];
            pd_dot[i] = Vector3::new(
                -sc.sim.gain * e.x + target.velocities[i].x,
                -sc.sim.gain * e.y + target.velocities[i].y,
                0.0,
            );
        }
        let input = LawInput {
            z_hat,
            measured: seen,
            pd_dot,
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
