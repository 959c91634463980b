//! Sensor and actuator effects, failure reasons and tracking, each shown to act on the closed
//! loop (not only on a value the config reads).

mod common;

use laservs::internal::cpu::rng::NoiseKey;
use laservs::internal::cpu::trial::{StepRecord, run_trial};
use laservs::internal::model::{Failure, Law};
use laservs::internal::scenario::Scenario;

fn record(sc: &Scenario, law: Law) -> (laservs::internal::cpu::metrics::Metrics, Vec<StepRecord>) {
    let mut traj = Vec::new();
    let m = run_trial(sc, law, &mut traj);
    (m, traj)
}

const BIG_IMAGES: [(&str, &str); 3] = [
    ("range_deg = 30.0", "range_deg = 85.0"),
    (
        "principal_point = [320.0, 240.0]\nresolution = [640, 480]",
        "principal_point = [50320.0, 50240.0]\nresolution = [100000, 100000]",
    ),
    (
        "principal_point = [320.0, 240.0]\nresolution = [640, 480]",
        "principal_point = [50320.0, 50240.0]\nresolution = [100000, 100000]",
    ),
];

#[test]
fn pixel_noise_has_the_configured_spread_and_follows_the_seed() {
    let mut sc = common::scenario(&common::paper_with(&[(
        "pixel_noise_px = 0.0",
        "pixel_noise_px = 2.0",
    )]));
    let (m, traj) = record(&sc, Law::Epipolar);
    let residuals: Vec<f64> = traj
        .iter()
        .flat_map(|s| {
            let (t, n) = (s.p_true[0].unwrap(), s.p_meas[0].unwrap());
            [n.x - t.x, n.y - t.y]
        })
        .collect();
    let var = residuals.iter().map(|r| r * r).sum::<f64>() / residuals.len() as f64;
    // 2002 samples: the standard error of the standard deviation is 2 / sqrt(2 * 2002) = 0.03.
    assert!((var.sqrt() - 2.0).abs() < 0.12, "std {}", var.sqrt());
    // The loop feels it: at the end the true error sits on a noise floor of about
    // σ sqrt(λ dt / 2) = 0.14 px per axis, well above the noiseless decay.
    let nominal = record(&common::scenario(&common::paper_source()), Law::Epipolar).1;
    let tail_rms = |t: &[StepRecord]| {
        (t[900..]
            .iter()
            .map(|s| s.error_px * s.error_px)
            .sum::<f64>()
            / 101.0)
            .sqrt()
    };
    assert!(
        tail_rms(&traj) > 3.0 * tail_rms(&nominal),
        "{} vs {}",
        tail_rms(&traj),
        tail_rms(&nominal)
    );
    assert!(m.final_error_px.unwrap() < 1.0);
    let again = record(&sc, Law::Epipolar).1;
    assert_eq!(traj, again);
    sc.noise = NoiseKey { seed: 1, trial: 0 };
    assert_ne!(traj, record(&sc, Law::Epipolar).1);
    sc.noise = NoiseKey { seed: 0, trial: 1 };
    assert_ne!(traj, record(&sc, Law::Epipolar).1);
}

#[test]
fn latency_holds_the_first_measurement_then_delays() {
    let sc = common::scenario(&common::paper_with(&[(
        "latency_frames = 0",
        "latency_frames = 5",
    )]));
    // The trifocal law reads no encoder: while it sees m_0 (k <= 5) its rate cannot change.
    let (m, traj) = record(&sc, Law::Trifocal);
    let w0 = traj[0].omega.unwrap();
    for s in &traj[..=5] {
        assert_eq!(s.omega.unwrap(), w0, "k = {}", s.k);
    }
    assert_ne!(traj[6].omega.unwrap(), w0);
    let nominal = common::scenario(&common::paper_source());
    let (m0, _) = record(&nominal, Law::Trifocal);
    // Five frames of delay at λ dt = 0.01 overshoot: the path bends more than without delay.
    assert!(m.straightness_px.unwrap() > m0.straightness_px.unwrap());
}

#[test]
fn encoder_noise_reaches_only_the_laws_that_read_the_encoder() {
    let nominal = common::scenario(&common::paper_source());
    let noisy = common::scenario(&common::paper_with(&[(
        "encoder_noise_rad = 0.0",
        "encoder_noise_rad = 2e-3",
    )]));
    for law in [Law::Standard, Law::Alternate, Law::Epipolar] {
        assert_ne!(record(&nominal, law).1, record(&noisy, law).1, "{law}");
    }
    assert_eq!(
        record(&nominal, Law::Trifocal).1,
        record(&noisy, Law::Trifocal).1
    );
}

#[test]
fn saturation_caps_the_rate_and_slows_the_loop() {
    let sc = common::scenario(&common::paper_with(&[(
        "max_rate = 50.0",
        "max_rate = 0.3",
    )]));
    let (m, traj) = record(&sc, Law::Alternate);
    for s in traj.iter().filter_map(|s| s.omega) {
        assert!(s.norm() <= 0.3 * (1.0 + 1e-12));
    }
    // Unsaturated, t90 = 0.230 s (docs/model.md).
    assert!(m.t90_s.is_none_or(|t| t > 0.3), "t90 {:?}", m.t90_s);
    assert!(
        traj.iter()
            .any(|s| s.omega.is_some_and(|w| w.norm() > 0.3 * 0.999))
    );
}

#[test]
fn runaway_law_meets_the_mirror_limit() {
    let sc = common::scenario(&common::paper_with(&[
        BIG_IMAGES[1],
        BIG_IMAGES[2],
        ("range_deg = 30.0", "range_deg = 25.0"),
    ]));
    let (m, traj) = record(&sc, Law::TrifocalPrinted);
    assert_eq!(m.failure, Failure::MirrorLimit);
    let last = traj.last().unwrap().z;
    // The last recorded beam is still inside the cone; the next one is not.
    assert!(last.z >= 25f64.to_radians().cos());
}

#[test]
fn runaway_law_misses_a_sphere() {
    let sc = common::scenario(&common::paper_with(&[
        BIG_IMAGES[0],
        BIG_IMAGES[1],
        BIG_IMAGES[2],
        (
            "kind = \"plane\"\nnormal = [-0.29552020666133955, 0.0, 0.955336489125606]\ndistance = 28.66009467376818",
            "kind = \"sphere\"\ncenter = [0.0, 0.0, 45.0]\nradius = 16.0",
        ),
    ]));
    assert_eq!(
        record(&sc, Law::TrifocalPrinted).0.failure,
        Failure::MissedSurface
    );
    assert!(record(&sc, Law::Trifocal).0.converged);
}

#[test]
fn leaving_the_image_ends_the_trial_and_blanks_final_metrics() {
    let sc = common::scenario(&common::paper_source());
    let (m, traj) = record(&sc, Law::TrifocalPrinted);
    assert_eq!(m.failure, Failure::LeftFov);
    assert!(traj.len() < 1001);
    assert_eq!(
        (m.final_error_px, m.settle_time_s, m.straightness_px),
        (None, None, None)
    );
}

/// A bumpy surface and a moving plane: the laws still converge (the estimate is the tangent
/// plane at the target), and the moving tissue is felt by the loop.
#[test]
fn bumps_and_motion() {
    let bumps = common::scenario(&common::paper_with(&[(
        "kind = \"plane\"\nnormal = [-0.29552020666133955, 0.0, 0.955336489125606]\ndistance = 28.66009467376818",
        "kind = \"bumps\"\nnormal = [-0.29552020666133955, 0.0, 0.955336489125606]\ndistance = 28.66009467376818\namplitude = 0.8\nwavelength = 12.0",
    )]));
    for law in [Law::Standard, Law::Alternate, Law::Epipolar, Law::Trifocal] {
        assert!(record(&bumps, law).0.converged, "{law} on bumps");
    }
    let moving = common::scenario(&common::paper_with(&[(
        "distance = 28.66009467376818",
        "distance = 28.66009467376818\nmotion = { amplitude = 0.3, frequency = 1.0 }",
    )]));
    let still = common::scenario(&common::paper_source());
    let (mm, _) = record(&moving, Law::Epipolar);
    let (ms, _) = record(&still, Law::Epipolar);
    assert_ne!(mm.final_error_px, ms.final_error_px);
    // At t = 1 s the sine is back at 0: the spot is on P*(0) again up to the loop's lag.
    assert!(mm.final_error_mm.unwrap() < 0.05);
}

/// Tracking a circle with the feed-forward term of (12): once settled the error stays far below
/// the lag a pure proportional law would have (image speed / λ).
#[test]
fn tracking_a_circle_with_feed_forward() {
    let sc = common::scenario(&common::paper_with(&[(
        "target = [0.10, -0.08, 1.0]",
        "kind = \"tracking\"\npath = \"circle\"\ncenter = [0.0, 0.0, 1.0]\nradius_mm = 3.0\nspeed_mm_s = 10.0",
    )]));
    for law in [Law::Standard, Law::Alternate, Law::Trifocal] {
        let (m, traj) = record(&sc, law);
        assert!(m.converged, "{law}: {:?}", m.failure);
        // Image speed of the target in camera 0, from its recorded pixels.
        let step = |i: usize| traj[i + 1].p_target[0].unwrap() - traj[i].p_target[0].unwrap();
        let speed = step(500).norm() / sc.sim.dt;
        let proportional_lag = speed / sc.sim.gain(law).at(0.0);
        assert!(proportional_lag > 20.0, "lag {proportional_lag}");
        let max = m.tracking_max_px.unwrap();
        assert!(max < 0.5, "{law}: tracking max {max} px");
        assert!(m.tracking_rms_px.unwrap() <= max);
        assert_eq!(m.straightness_px, None);
    }
}

#[test]
fn tracking_a_line() {
    let sc = common::scenario(&common::paper_with(&[(
        "target = [0.10, -0.08, 1.0]",
        "kind = \"tracking\"\npath = \"line\"\ntarget = [-0.05, 0.0, 1.0]\ndirection = [1.0, 0.2, 0.0]\nspeed_mm_s = 4.0",
    )]));
    let (m, traj) = record(&sc, Law::Epipolar);
    assert!(m.converged, "{:?}", m.failure);
    let moved = (traj[1000].p_target[0].unwrap() - traj[0].p_target[0].unwrap()).norm();
    assert!(moved > 50.0, "the target moved {moved} px");
}
