//! `laservs compare`: two reports of the same trials, paired law by law, equal to statsmodels'
//! McNemar, scipy's Wilcoxon, numpy's Hodges–Lehmann shift and statsmodels' Holm on the same
//! rows (tests/compare_scipy.py); a comparison moved by 1e-6 is caught; reports of other
//! trials are refused.

mod common;

use common::harness;
use std::path::Path;
use std::process::{Command, Output};

const MODULES: &str = "numpy, pyarrow, scipy, statsmodels";

fn laservs(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_laservs"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

/// Two reports of `configs/robustness.toml` at 300 trials on the CPU: as it is, and with
/// 1.5 px of pixel noise; the comparison of them in `cmp.json`.
fn two_reports(dir: &Path) {
    let config = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/robustness.toml");
    let config = config.to_str().unwrap();
    let base = [
        "run",
        config,
        "--trials",
        "300",
        "--backend",
        "cpu",
        "--quiet",
    ];
    common::stdout_of_success(&laservs(dir, &[&base[..], &["--out", "a"]].concat()));
    let noisy = ["--out", "b", "--set", "sensor.pixel_noise_px=1.5"];
    common::stdout_of_success(&laservs(dir, &[&base[..], &noisy].concat()));
    let printed =
        common::stdout_of_success(&laservs(dir, &["compare", "a", "b", "--json", "cmp.json"]));
    assert!(
        printed.contains("standard") && printed.contains("success A→B"),
        "{printed}"
    );
}

fn peer(dir: &Path, json: &str) -> Output {
    Command::new(common::python_with(MODULES))
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/compare_scipy.py"))
        .args([dir.join("a"), dir.join("b"), dir.join(json)])
        .output()
        .unwrap()
}

fn the_comparison_equals_statsmodels_and_scipy_and_a_discrepancy_is_caught() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    two_reports(dir);
    let out = peer(dir, "cmp.json");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The noise moves the metrics: there is something to compare.
    let c: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("cmp.json")).unwrap()).unwrap();
    let law = &c["points"][0]["laws"][0];
    assert!(
        law["settle_time_s"]["wilcoxon_p"].as_f64().unwrap() < 1e-3,
        "{law}"
    );
    // One number moved by 1e-6 relative, each in turn, is caught.
    for (key, inner) in [
        ("mcnemar_p", None),
        ("settle_time_s", Some("shift")),
        ("final_error_px", Some("wilcoxon_p_holm")),
    ] {
        let mut bad = c.clone();
        let v = &mut bad["points"][0]["laws"][2][key];
        let v = match inner {
            Some(k) => &mut v[k],
            None => v,
        };
        *v = serde_json::json!(v.as_f64().unwrap() * (1.0 + 1e-6) + 1e-12);
        std::fs::write(dir.join("bad.json"), serde_json::to_vec(&bad).unwrap()).unwrap();
        assert!(
            !peer(dir, "bad.json").status.success(),
            "{key} {inner:?} moved and not caught"
        );
    }
}

fn reports_of_other_trials_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let config = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/robustness.toml");
    let config = config.to_str().unwrap();
    let base = ["run", config, "--backend", "cpu", "--quiet"];
    for extra in [
        ["--out", "a", "--trials", "20", "--seed", "7"],
        ["--out", "b", "--trials", "20", "--seed", "3"],
        ["--out", "c", "--trials", "21", "--seed", "7"],
    ] {
        common::stdout_of_success(&laservs(dir, &[&base[..], &extra[..]].concat()));
    }
    for (other, why) in [
        ("b", "seeds differ (7 and 3)"),
        ("c", "trial counts differ (20 and 21)"),
    ] {
        let out = laservs(dir, &["compare", "a", other]);
        assert!(!out.status.success());
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(e.contains(why) && e.contains("cannot be paired"), "{e}");
    }
}

fn main() -> std::process::ExitCode {
    harness::prepare();
    let python = common::python_need(MODULES);
    let mut tests = crate::tests![reports_of_other_trials_are_refused];
    tests.extend(
        crate::tests![the_comparison_equals_statsmodels_and_scipy_and_a_discrepancy_is_caught]
            .into_iter()
            .map(|t| t.needs(&python)),
    );
    harness::run(tests)
}
