//! Sobol' indices of a Saltelli design against SALib (`tests/sobol_salib.py`): every index of a
//! campaign recomputed from its table, a changed index caught, and SALib's own Ishigami sample
//! analysed by laservs. Without Python: the design's runs mix A and B as they should, the usual
//! statistics come from the A runs, and dependent or unknown inputs are refused naming the key.

mod common;

use laservs::internal::campaign::{self, plan::Overrides};
use laservs::internal::config::Backend;
use serde_json::Value;
use std::path::{Path, PathBuf};

const MODULES: &str = "SALib, pyarrow";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn sobol_source() -> String {
    std::fs::read_to_string(root().join("configs/sobol.toml")).unwrap()
}

fn run_source(
    source: &str,
    trials: u32,
    out: &Path,
    table: Option<laservs::internal::table::Format>,
) -> campaign::Report {
    let over = Overrides {
        out: Some(out.to_path_buf()),
        trials: Some(trials),
        backend: Some(Backend::Cpu),
        table,
        ..Default::default()
    };
    let cfg = laservs::internal::config::LoadedConfig::parse(source).unwrap();
    campaign::run(&cfg, Path::new("t.toml"), &over, true).unwrap()
}

fn salib(args: &[&str]) -> std::process::Output {
    std::process::Command::new(common::python_with(MODULES))
        .arg(root().join("tests/sobol_salib.py"))
        .args(args)
        .output()
        .unwrap()
}

/// `configs/sobol.toml` at 128 base samples (16 runs each), and the same with both cameras'
/// rotation errors joined into one input: SALib recomputes every index from the table.
fn salib_recomputes_every_index_from_the_table() {
    let grouped = format!(
        "{}\nsobol_groups = {{ \"camera rotation\" = [\"perturb.camera_rotation_deg\"] }}\n",
        sobol_source()
    );
    for (name, source, d) in [("sobol.toml", sobol_source(), 14), ("grouped", grouped, 13)] {
        let dir = tempfile::tempdir().unwrap();
        let report = run_source(&source, 128, dir.path(), None);
        let design = report.summary.sobol.as_ref().expect("a Saltelli design");
        assert_eq!(design.inputs.len(), d, "{name}");
        assert_eq!(design.runs_per_point, 128 * (d as u32 + 2), "{name}");
        let out = salib(&["campaign", dir.path().to_str().unwrap(), "1.0"]);
        assert!(
            out.status.success(),
            "{name}: SALib disagrees:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let compared: Value = serde_json::from_slice(&out.stdout).unwrap();
        // Four laws and six pairs, two outputs each, d indices of two kinds each, minus any
        // constant outputs: most of them must be real comparisons.
        let n = compared["compared"].as_u64().unwrap();
        assert!(
            n as usize >= 10 * 2 * d,
            "{name}: only {n} indices compared"
        );
    }
}

/// One first-order index changed by 1e-6 in `summary.json`: the check fails naming it.
fn the_salib_check_catches_a_changed_index() {
    let dir = tempfile::tempdir().unwrap();
    run_source(&sobol_source(), 64, dir.path(), None);
    let path = dir.path().join("summary.json");
    let mut summary: Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    let entry = &mut summary["points"][0]["sobol"]["controllers"]["epipolar"]["settle_time_s"]["indices"]
        [1]["first"];
    *entry = Value::from(entry.as_f64().unwrap() + 1e-6);
    std::fs::write(&path, serde_json::to_vec(&summary).unwrap()).unwrap();
    let out = salib(&["campaign", dir.path().to_str().unwrap(), "1.0"]);
    assert!(!out.status.success(), "a changed index went unnoticed");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("epipolar settle: S1 of perturb.camera_rotation_deg[0]"),
        "{err}"
    );
}

/// SALib's own Saltelli (Sobol'-sequence) sample of the Ishigami function: laservs' estimators
/// give SALib's indices to 1e-9 on it, and both are near the analytic ones.
fn ishigami_from_salib_agrees() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("ishigami.json");
    let out = salib(&["ishigami", "4096", file.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: Value = serde_json::from_slice(&std::fs::read(&file).unwrap()).unwrap();
    let y: Vec<f64> = doc["y"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let ours = laservs::internal::stats::sobol_point_estimates(&y, 3).unwrap();
    let analytic_first = [0.3139, 0.4424, 0.0];
    let analytic_total = [0.5576, 0.4424, 0.2437];
    for i in 0..3 {
        let (s1, st) = (
            doc["S1"][i].as_f64().unwrap(),
            doc["ST"][i].as_f64().unwrap(),
        );
        assert!(
            (ours[i].0 - s1).abs() < 1e-9,
            "S{}: {} vs SALib {s1}",
            i + 1,
            ours[i].0
        );
        assert!(
            (ours[i].1 - st).abs() < 1e-9,
            "ST{}: {} vs SALib {st}",
            i + 1,
            ours[i].1
        );
        assert!(
            (ours[i].0 - analytic_first[i]).abs() < 0.03,
            "S{}: {}",
            i + 1,
            ours[i].0
        );
        assert!(
            (ours[i].1 - analytic_total[i]).abs() < 0.03,
            "ST{}: {}",
            i + 1,
            ours[i].1
        );
    }
}

/// In the table, run AB^i of base sample j has input i's drawn columns from B_j and every other
/// one from A_j; `noise` (no column) changes the outcome and nothing drawn; the usual statistics
/// are those of the A runs alone; replay names what a run is.
fn runs_mix_a_and_b_and_statistics_use_a() {
    let dir = tempfile::tempdir().unwrap();
    let n = 24u32;
    let report = run_source(
        &sobol_source(),
        n,
        dir.path(),
        Some(laservs::internal::table::Format::Csv),
    );
    let design = report.summary.sobol.clone().unwrap();
    let inputs: Vec<String> = design.inputs.iter().map(|i| i.name.clone()).collect();
    let d = inputs.len();
    let step = d + 2;
    let all = common::csv_rows(&dir.path().join("trials.csv"));
    let standard: Vec<_> = all
        .iter()
        .filter(|r| r["controller"] == "standard")
        .collect();
    assert_eq!(standard.len(), n as usize * step);
    // The draw columns of input i (a beam's three components are one input).
    let header: Vec<String> = csv::Reader::from_path(dir.path().join("trials.csv"))
        .unwrap()
        .headers()
        .unwrap()
        .iter()
        .map(String::from)
        .collect();
    let columns = |input: &str| -> Vec<String> {
        header
            .iter()
            .filter(|h| *h == input || h.strip_prefix(input).is_some_and(|r| r.starts_with('.')))
            .cloned()
            .collect()
    };
    let drawn: Vec<String> = inputs.iter().flat_map(|i| columns(i)).collect();
    assert!(drawn.len() >= d + 3, "beams have three columns: {drawn:?}");
    let mut noise_changed = 0;
    for j in 0..n as usize {
        let (a, b) = (standard[j * step], standard[j * step + d + 1]);
        for (i, input) in inputs.iter().enumerate() {
            let ab = standard[j * step + 1 + i];
            for c in &drawn {
                let want = if columns(input).contains(c) {
                    &b[c]
                } else {
                    &a[c]
                };
                assert_eq!(&ab[c], want, "base sample {j}, AB of {input}, column {c}");
            }
            if input == "noise" && ab["final_error_px"] != a["final_error_px"] {
                noise_changed += 1;
            }
        }
        // A and B are independent draws: every continuous drawn column differs (a choice of
        // three latencies may well coincide).
        for c in drawn.iter().filter(|c| *c != "sensor.latency_frames") {
            assert_ne!(a[c], b[c], "base sample {j}: A and B share {c}");
        }
    }
    assert!(
        noise_changed > n / 2,
        "the per-step noise changed {noise_changed} of {n} outcomes"
    );

    // The statistics are the A runs': N trials per law, their successes counted by hand.
    assert_eq!(report.summary.trials, n);
    for (law, c) in &report.summary.points[0].controllers {
        let a_runs: Vec<_> = all
            .iter()
            .filter(|r| r["controller"] == law.name())
            .step_by(step)
            .collect();
        assert_eq!(c.n, u64::from(n));
        let ok = a_runs.iter().filter(|r| r["failure"] == "none").count() as u64;
        assert_eq!(c.converged, ok, "{law}");
    }
    // Every recorded trial is an A run.
    assert!(!report.summary.recorded.is_empty());
    for r in &report.summary.recorded {
        assert_eq!(
            r.trial as usize % step,
            0,
            "recorded run {} is not an A run",
            r.trial
        );
    }

    // Replay names the run and reproduces its row.
    let cfg = laservs::internal::config::LoadedConfig::parse(&sobol_source()).unwrap();
    let over = Overrides {
        trials: Some(n),
        backend: Some(Backend::Cpu),
        ..Default::default()
    };
    let plan = campaign::plan::plan(&cfg, Path::new("t.toml"), &over).unwrap();
    let t = (3 * step + 2) as u32;
    let r = campaign::replay::replay(
        &cfg,
        &plan,
        0,
        t,
        laservs::internal::model::Law::Standard,
        None,
    )
    .unwrap();
    let doc = campaign::replay::to_json(&r, 0, laservs::internal::model::Law::Standard);
    assert_eq!(doc["trial"], t);
    assert_eq!(
        doc["design_run"],
        format!("AB of base sample 3 with `{}` from B", inputs[1])
    );
    let row = standard[t as usize];
    assert_eq!(
        format!("{}", r.metrics.final_error_px.unwrap()),
        row["final_error_px"]
    );
}

/// Inputs that depend on each other, unknown group members, too few resamples: each refused
/// before any work, naming the key.
fn dependent_and_unknown_inputs_are_refused() {
    let robustness = std::fs::read_to_string(root().join("configs/robustness.toml")).unwrap();
    let saltelli = |s: &str| {
        s.replacen(
            "backend = \"auto\"",
            "backend = \"auto\"\ndesign = \"saltelli\"",
            1,
        )
    };
    let cases = [
        // A sphere's radius under a drawn surface kind.
        (
            saltelli(&robustness),
            "campaign.design",
            "`surface.radius` applies only to some",
        ),
        // A cone under a drawn mirror range.
        (
            sobol_source().replacen(
                "range_deg = 30.0",
                "range_deg = { uniform = [25.0, 30.0] }",
                1,
            ),
            "campaign.design",
            "depends on `mirror.range_deg`",
        ),
        (
            format!(
                "{}\nsobol_groups = {{ g = [\"perturb.nothing\"] }}\n",
                sobol_source()
            ),
            "analysis.sobol_groups.g",
            "`perturb.nothing` is no input",
        ),
        (
            format!(
                "{}\nsobol_groups = {{ g = [\"noise\"], h = [\"noise\"] }}\n",
                sobol_source()
            ),
            "analysis.sobol_groups.h",
            "`noise` is in group `g` already",
        ),
        (
            sobol_source().replacen("sobol_resamples = 200", "sobol_resamples = 20", 1),
            "analysis.sobol_resamples",
            "at least 200",
        ),
    ];
    for (source, key, words) in cases {
        let cfg = laservs::internal::config::LoadedConfig::parse(&source).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let over = Overrides {
            out: Some(dir.path().join("out")),
            trials: Some(4),
            backend: Some(Backend::Cpu),
            ..Default::default()
        };
        let err = campaign::run(&cfg, Path::new("t.toml"), &over, true)
            .err()
            .unwrap_or_else(|| panic!("{key}: accepted"))
            .to_string();
        assert!(err.contains(key) && err.contains(words), "{key}: {err}");
        assert!(!dir.path().join("out").exists(), "{key}: work was done");
    }
}

fn main() -> std::process::ExitCode {
    common::harness::prepare();
    let python = common::python_need(MODULES);
    let mut tests: Vec<_> = crate::tests![
        salib_recomputes_every_index_from_the_table,
        the_salib_check_catches_a_changed_index,
        ishigami_from_salib_agrees,
    ]
    .into_iter()
    .map(|t| t.needs(&python))
    .collect();
    tests.extend(crate::tests![
        runs_mix_a_and_b_and_statistics_use_a,
        dependent_and_unknown_inputs_are_refused,
    ]);
    common::harness::run(tests)
}
