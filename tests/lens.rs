//! Lens distortion in the closed loop (docs/model.md, "Lens distortion"): with exact beliefs and
//! no noise a distorted rig's trials are the pinhole rig's (the laws see the same normalised
//! coordinates); a belief that cannot undistort what the camera shows fails as
//! `undistort_failed`, never as a wrong number.

mod common;

use laservs::internal::cpu::trial::{StepRecord, run_trial};
use laservs::internal::model::{Failure, Law};
use laservs::internal::resolve::Calibration;
use laservs::internal::scenario::Scenario;

/// Every coefficient of the plumb_bob model, a realistic endoscope's barrel distortion.
const LENS: &str = "distortion = [-0.3, 0.1, 0.001, -0.0005, 0.01]\n";
const CAMERA_END: &str = "resolution = [640, 480]\n";

fn distorted(source: &str) -> String {
    assert_eq!(source.matches(CAMERA_END).count(), 2);
    source.replace(CAMERA_END, &format!("{CAMERA_END}{LENS}"))
}

/// Trial 0 of `source` with its beliefs perturbed by `[perturb]`.
fn scenario(source: &str) -> Scenario {
    laservs::internal::resolve::single(&common::load(source), 0, Calibration::Perturbed)
        .unwrap_or_else(|e| panic!("config is invalid: {e}"))
}

fn trajectory(source: &str, law: Law) -> (laservs::internal::model::Metrics, Vec<StepRecord>) {
    let sc = scenario(source);
    let mut steps = Vec::new();
    let m = run_trial(&sc, law, &mut steps);
    (m, steps)
}

#[test]
fn exact_beliefs_give_the_pinhole_trajectories() {
    let pinhole = common::paper_source();
    let lens = distorted(&pinhole);
    for law in Law::ALL {
        let (m0, a) = trajectory(&pinhole, law);
        let (m1, b) = trajectory(&lens, law);
        assert_eq!(
            (m0.failure, m0.converged),
            (m1.failure, m1.converged),
            "{law}"
        );
        if m0.failure == Failure::LeftFov {
            // The spot leaves the raw image, whose border is not the ideal image's: the same
            // path, cut at another step.
            assert!(
                a.len().abs_diff(b.len()) < 10,
                "{law}: {} {}",
                a.len(),
                b.len()
            );
        } else {
            assert_eq!(a.len(), b.len(), "{law}");
        }
        let mut largest = 0.0_f64;
        for (s, t) in a.iter().zip(&b) {
            // The spot on the surface: the beams at the same step, scaled to the ~30 mm range.
            largest = largest.max((s.z - t.z).norm() * 30.0);
            largest = largest.max((s.error_mm - t.error_mm).abs());
        }
        eprintln!(
            "{law}: {:?}, spots differ by at most {largest:.1e} mm",
            m1.failure
        );
        assert!(largest < 1e-9, "{law}: spots differ by {largest:e} mm");
        // The distorted rig really is distorted: the raw start is 0.7 px from the ideal one.
        let sc = scenario(&lens);
        let ideal = b[0].p_true[0].unwrap().push(1.0);
        let raw = sc.cameras[0].raw(&ideal).unwrap();
        assert!((raw - ideal).norm() > 0.5, "{law}: raw {raw} ideal {ideal}");
    }
}

#[test]
fn a_wrong_belief_moves_the_trajectory() {
    // The negative of the test above: a believed k1 off by 0.05 changes the path the laws
    // take (their normalised coordinates differ), so the comparison can fail.
    let lens = distorted(&common::paper_source());
    let wrong = format!("{lens}\n[perturb]\ndistortion_k1 = 0.05\n");
    let (_, a) = trajectory(&lens, Law::Standard);
    let (_, b) = trajectory(&wrong, Law::Standard);
    let largest = a
        .iter()
        .zip(&b)
        .map(|(s, t)| (s.z - t.z).norm() * 30.0)
        .fold(0.0, f64::max);
    assert!(largest > 1e-4, "{largest:e} mm");
}

#[test]
fn a_belief_that_cannot_undistort_fails_as_undistort_failed() {
    // A pinhole camera believed to have strong barrel distortion: k̂1 = −8 folds at a
    // normalised radius of 1/√24 = 0.204, where distort reaches 0.204 (1 − 8/24) = 0.136; the
    // paper's start lies farther out in camera 0, so no point undistorts to it.
    let source = format!(
        "{}\n[perturb]\ndistortion_k1 = [-8.0, 0.0]\n",
        common::paper_source()
    );
    let sc = scenario(&source);
    let start = sc.cameras[0].project(&(sc.start * 30.0)).unwrap();
    let x = sc.cameras[0].k_inv * start;
    assert!(
        x.xy().norm() > 0.136,
        "start at normalised radius {}",
        x.xy().norm()
    );
    for law in Law::ALL {
        let (m, steps) = trajectory(&source, law);
        assert_eq!(m.failure, Failure::UndistortFailed, "{law}");
        assert_eq!(steps.len(), 1, "{law}: it fails when the law first reads");
        assert!(m.final_error_px.is_none());
    }
}
