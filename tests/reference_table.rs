//! docs/model.md, "Reference numbers": `simulate configs/paper.toml` reproduces the table of an
//! independent implementation.

mod common;

use laservs::internal::model::{Failure, Law};
use laservs::internal::simulate::{Run, simulate};

use common::REFERENCE_TABLE as TABLE;

/// Within 0.5 %, or 1e-4 px where the reference is near 0.
fn close(got: f64, want: f64) -> bool {
    if want.abs() < 1e-3 {
        (got - want).abs() <= 1e-4
    } else {
        ((got - want) / want).abs() <= 5e-3
    }
}

fn runs(source: &str) -> Vec<Run> {
    simulate(&common::load(source), 0, true).unwrap()
}

#[test]
fn paper_rig_reproduces_the_reference_table() {
    let runs = runs(&common::paper_with_every_law());
    assert_eq!(runs.len(), Law::ALL.len());
    for (law, e0, e01, e1, straight, t90) in TABLE {
        let run = runs.iter().find(|r| r.law == law).unwrap();
        let m = &run.metrics;
        let traj = &run.trajectory;
        assert_eq!(traj.len(), 1001, "{law}");
        let checks = [
            ("e_0", traj[0].error_px, e0),
            ("e(0.1 s)", traj[100].error_px, e01),
            ("e(1 s)", m.final_error_px.unwrap(), e1),
            ("e(1 s) from the trajectory", traj[1000].error_px, e1),
            ("straightness", m.straightness_px.unwrap(), straight),
            ("t90", m.t90_s.unwrap(), t90),
        ];
        for (name, got, want) in checks {
            assert!(close(got, want), "{law}: {name} = {got}, reference {want}");
        }
        let converged = law != Law::EpipolarPrinted;
        assert_eq!(m.converged, converged, "{law}");
    }
}

#[test]
fn printed_trifocal_sign_fails() {
    let runs = runs(&common::paper_source());
    let m = runs
        .iter()
        .find(|r| r.law == Law::TrifocalPrinted)
        .unwrap()
        .metrics;
    assert!(!m.converged);
    assert!(
        matches!(m.failure, Failure::LeftFov | Failure::Diverged),
        "{:?}",
        m.failure
    );
}

/// With the image and the mirror range made large enough that nothing stops it, the printed
/// trifocal law runs away at the reference's rate: e(0.1 s) = 507.635 px.
#[test]
fn printed_trifocal_diverges_as_the_reference_does() {
    let source = common::paper_with(&[
        ("range_deg = 30.0", "range_deg = 85.0"),
        (
            "principal_point = [320.0, 240.0]\nresolution = [640, 480]",
            "principal_point = [50320.0, 50240.0]\nresolution = [100000, 100000]",
        ),
        (
            "principal_point = [320.0, 240.0]\nresolution = [640, 480]",
            "principal_point = [50320.0, 50240.0]\nresolution = [100000, 100000]",
        ),
    ]);
    let runs = runs(&source);
    let run = runs.iter().find(|r| r.law == Law::TrifocalPrinted).unwrap();
    let e = run.trajectory[100].error_px;
    assert!(close(e, 507.635), "e(0.1 s) = {e}");
    // The principal point does not enter the normalised laws: the others are unchanged.
    let trifocal = runs.iter().find(|r| r.law == Law::Trifocal).unwrap();
    assert!(close(trifocal.trajectory[100].error_px, 86.8088));
}
