//! Incoherent targets (`task.target_noise_px`, docs/model.md "Stereo spot correction and incoherent
//! targets") on the CPU reference, on the paper rig with exact calibration and no noise: each
//! camera is given the target's image moved by the offset, the monocular laws reach camera 0's
//! given target, and the trifocal law, whose two given targets cannot both be reached, settles
//! on the beam unit(F̂₀ p̃*₀ × F̂₁ p̃*₁) that docs/model.md names as its fixed point.

mod common;

use laservs::internal::cpu::trial::{StepRecord, run_trial};
use laservs::internal::model::{Failure, Law};
use laservs::internal::scenario::Scenario;
use nalgebra::{Vector2, Vector3};

fn with_noise(noise: &str) -> Scenario {
    common::scenario(&common::paper_with(&[(
        "target = [0.10, -0.08, 1.0]",
        &format!("target = [0.10, -0.08, 1.0]\ntarget_noise_px = {noise}"),
    )]))
}

/// The same over 3 s: e^(-λt) = e^(-30), so the loop's own convergence is below any bound.
fn with_noise_long(noise: &str) -> Scenario {
    common::scenario(&common::paper_with(&[
        (
            "target = [0.10, -0.08, 1.0]",
            &format!("target = [0.10, -0.08, 1.0]\ntarget_noise_px = {noise}"),
        ),
        ("steps = 1000", "steps = 3000"),
    ]))
}

/// The last recorded step of `law` on `sc`.
fn last_step(sc: &Scenario, law: Law) -> (laservs::internal::model::Metrics, StepRecord) {
    let mut steps: Vec<StepRecord> = Vec::new();
    let m = run_trial(sc, law, &mut steps);
    (m, *steps.last().expect("a step"))
}

#[test]
fn each_camera_is_given_the_target_moved_by_its_offset() {
    let plain = with_noise("0.0");
    let sc = with_noise("5.0");
    let (_, a) = last_step(&plain, Law::Trifocal);
    let (_, b) = last_step(&sc, Law::Trifocal);
    for i in 0..2 {
        let offset = sc.target_offset_px[i];
        // A magnitude of 5 px in a random direction, a different one per camera.
        assert!((offset.norm() - 5.0).abs() < 1e-12, "{offset}");
        let moved = b.p_target[i].unwrap() - a.p_target[i].unwrap();
        assert!(
            (moved - offset).norm() < 1e-12,
            "camera {i}: {moved} vs {offset}"
        );
    }
    assert!((sc.target_offset_px[0] - sc.target_offset_px[1]).norm() > 1e-6);
    assert_eq!(plain.target_offset_px, [Vector2::zeros(); 2]);
}

#[test]
fn the_monocular_laws_reach_camera_0s_given_target() {
    let sc = with_noise("5.0");
    for law in [Law::Standard, Law::Alternate, Law::Epipolar] {
        let (m, last) = last_step(&sc, law);
        assert_eq!(m.failure, Failure::None, "{law:?}");
        assert!(m.converged, "{law:?}: {:?}", m.final_error_px);
        let given = last.p_target[0].unwrap();
        assert!(
            (last.p_true[0].unwrap() - given).norm() < 0.5,
            "{law:?}: not at the given target"
        );
        // So the spot is not at the target point: final_error_mm (docs/model.md's
        // intended_error_mm) is 5 px at about 32 mm and f = 800 px, some 0.2 mm.
        let mm = m.final_error_mm.unwrap();
        assert!(mm > 0.1 && mm < 0.5, "{law:?}: {mm} mm");
    }
}

/// The trifocal law converges to the beam whose two epipolar lines (F̂ᵢ p̃*ᵢ, i = 0, 1) it is
/// on: their cross product, toward z_nom. Its error against camera 0's given target is then
/// not zero, and by about the offsets' size.
#[test]
fn the_trifocal_law_settles_on_its_fixed_point() {
    let sc = with_noise_long("5.0");
    let (m, last) = last_step(&sc, Law::Trifocal);
    let line = |i: usize| {
        let p = last.p_target[i].unwrap();
        sc.estimate.cameras[i].f * Vector3::new(p.x, p.y, 1.0)
    };
    let mut fixed = line(0).cross(&line(1)).normalize();
    if fixed.z < 0.0 {
        fixed = -fixed;
    }
    let angle = last.z.normalize().cross(&fixed).norm();
    assert!(angle < 1e-9, "{angle} rad from the fixed point");
    // Camera 0's given target is not reached. (The fixed point's image can lie farther from it
    // than the offsets: where the two epipolar lines meet at a small angle, moving one moves
    // their crossing along the other; 11 px here for offsets of 5.)
    let e = m.final_error_px.unwrap();
    assert!(e > 0.5 && e < 50.0, "{e}");
    assert!(!m.converged);
    // Without offsets the fixed point is the target itself.
    let (m, _) = last_step(&with_noise_long("0.0"), Law::Trifocal);
    assert!(m.converged && m.final_error_px.unwrap() < 1e-9);
}

/// The metrics of incoherent targets. The trifocal law settles on its fixed point: its spot is
/// the fixed point's image (to 1e-6 px after 3 s), and camera 0's given target lies on the
/// fixed beam's epipolar line in camera 0 (the fixed beam satisfies x̃ᵀ F̂₀ p̃*₀ = 0, and the
/// beliefs are exact), so its whole error is along the line. The standard law reaches camera
/// 0's given target: no error either way, and its distance from the fixed point's image is the
/// trifocal law's final error, measured on the other law.
#[test]
fn the_metrics_of_incoherent_targets() {
    let sc = with_noise_long("5.0");
    let (tri, _) = last_step(&sc, Law::Trifocal);
    let (std_, _) = last_step(&sc, Law::Standard);
    let e = tri.final_error_px.unwrap();
    assert!(tri.fixed_point_error_px.unwrap() < 1e-6, "{tri:?}");
    assert!(tri.final_error_across_px.unwrap() < 1e-6, "{tri:?}");
    assert!(
        (tri.final_error_along_px.unwrap() - e).abs() < 1e-6,
        "{tri:?}"
    );
    assert!(std_.final_error_px.unwrap() < 1e-6);
    assert!(
        std_.final_error_across_px.unwrap() < 1e-6 && std_.final_error_along_px.unwrap() < 1e-6
    );
    assert!(
        (std_.fixed_point_error_px.unwrap() - e).abs() < 1e-6,
        "{std_:?} {e}"
    );
    // Midway, the split is a split: across² + along² = e².
    let short = with_noise("5.0");
    let mut sc_mid = short.clone();
    sc_mid.sim.steps = 150;
    let (m, _) = last_step(&sc_mid, Law::Epipolar);
    let (a, b, e) = (
        m.final_error_across_px.unwrap(),
        m.final_error_along_px.unwrap(),
        m.final_error_px.unwrap(),
    );
    assert!(a > 1.0 && b > 1.0, "{m:?}");
    assert!((a * a + b * b - e * e).abs() < 1e-9 * e * e, "{m:?}");
    // Without the key the metrics do not exist.
    let (plain, _) = last_step(&common::scenario(&common::paper_with(&[])), Law::Trifocal);
    assert_eq!(
        (
            plain.final_error_across_px,
            plain.final_error_along_px,
            plain.fixed_point_error_px
        ),
        (None, None, None)
    );
}

#[test]
fn a_given_target_outside_the_image_is_refused() {
    let source = common::paper_with(&[(
        "target = [0.10, -0.08, 1.0]",
        "target = [0.10, -0.08, 1.0]\ntarget_noise_px = 2000.0",
    )]);
    let err = laservs::internal::resolve::single(
        &common::load(&source),
        0,
        laservs::internal::resolve::Calibration::Exact,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("task.target_noise_px"), "{err}");
    assert!(err.contains("outside its image"), "{err}");
}
