//! Controllers beyond the paper (docs/model.md, "The control laws", 7 and 8): the interaction
//! matrix at the target and the mean of both, against an independent numpy implementation of
//! the paper rig's nominal loop (`tests/laws_numpy.py`), which also reproduces the standard
//! law's reference row; the reference table holds the same numbers.

mod common;

use common::harness;
use laservs::internal::model::Law;
use laservs::internal::simulate::simulate;

/// Within 0.5 %, or 1e-4 px where the reference is near 0 (the reference table's tolerance).
fn close(got: f64, want: f64) -> bool {
    if want.abs() < 1e-3 {
        (got - want).abs() <= 1e-4
    } else {
        ((got - want) / want).abs() <= 5e-3
    }
}

/// numpy's rows: (law, [e0, e(0.1 s), e(1 s), straightness, t90]).
fn numpy_rows() -> Vec<(Law, [f64; 5])> {
    let out = common::python_on_json("numpy", "laws_numpy.py", &serde_json::json!({}));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
    rows.iter()
        .map(|r| {
            let law: Law = serde_json::from_value(r["law"].clone()).unwrap();
            let f = |k: &str| r[k].as_f64().unwrap();
            (
                law,
                [f("e0"), f("e_0.1"), f("e_1"), f("straightness"), f("t90")],
            )
        })
        .collect()
}

fn laservs_row(law: Law) -> [f64; 5] {
    let runs = simulate(&common::load(&common::paper_with_every_law()), 0, true).unwrap();
    let run = runs.iter().find(|r| r.law == law).unwrap();
    let (t, m) = (&run.trajectory, &run.metrics);
    [
        t[0].error_px,
        t[100].error_px,
        m.final_error_px.unwrap(),
        m.straightness_px.unwrap(),
        m.t90_s.unwrap(),
    ]
}

fn the_interaction_matrix_choices_equal_numpys() {
    let rows = numpy_rows();
    assert_eq!(rows.len(), 3);
    for (law, want) in rows {
        let got = laservs_row(law);
        for (i, (g, w)) in got.iter().zip(want).enumerate() {
            assert!(close(*g, w), "{law}: quantity {i}: laservs {g}, numpy {w}");
        }
        let table = common::REFERENCE_TABLE.iter().find(|r| r.0 == law).unwrap();
        let tabled = [table.1, table.2, table.3, table.4, table.5];
        for (t, w) in tabled.iter().zip(want) {
            assert!(
                close(*t, w),
                "{law}: the reference table's {t} is not numpy's {w}"
            );
        }
    }
}

/// The comparison can fail: the desired law's numbers are not the standard law's.
fn a_law_swapped_for_another_is_caught() {
    let rows = numpy_rows();
    let desired = rows.iter().find(|r| r.0 == Law::StandardDesired).unwrap().1;
    let standard = laservs_row(Law::Standard);
    assert!(!close(standard[1], desired[1]), "{standard:?} {desired:?}");
}

fn main() -> std::process::ExitCode {
    harness::prepare();
    let python = common::python_need("numpy");
    let tests = tests![
        the_interaction_matrix_choices_equal_numpys,
        a_law_swapped_for_another_is_caught
    ];
    harness::run(tests.into_iter().map(|t| t.needs(&python)).collect())
}
