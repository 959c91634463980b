//! The `laservs` binary: `simulate` prints the table, writes the documented JSON, and fails
//! with a clear message on bad input without writing anything.

mod common;

use serde_json::Value;
use std::process::Command;

fn laservs() -> Command {
    Command::new(env!("CARGO_BIN_EXE_laservs"))
}

const METRICS: [&str; 8] = [
    "converged",
    "failure",
    "settle_time_s",
    "final_error_px",
    "final_error_mm",
    "straightness_px",
    "t90_s",
    "rate",
];

#[test]
fn simulate_writes_metrics_and_trajectories() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("paper.json");
    let out = laservs()
        .args(["simulate", "configs/paper.toml", "--json"])
        .arg(&json)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let table = common::stdout_of_success(&out);
    assert_eq!(table.lines().count(), 7, "{table}");
    assert!(
        table
            .lines()
            .any(|l| l.starts_with("trifocal-printed") && l.contains("left_fov"))
    );

    let doc: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let controllers = doc["controllers"].as_object().unwrap();
    assert_eq!(controllers.len(), 6);
    for (law, entry) in controllers {
        let metrics = entry["metrics"].as_object().unwrap();
        for key in METRICS {
            assert!(metrics.contains_key(key), "{law}: no metrics.{key}");
        }
        // The steps are the MCAP's: every key of `laservs.Step` and no other, two cameras, and
        // the last step's state says how the trial ended.
        let traj = entry["trajectory"].as_array().unwrap();
        let schema = laservs::internal::report::step::schema();
        let keys: Vec<&String> = schema["properties"].as_object().unwrap().keys().collect();
        for (k, step) in traj.iter().enumerate() {
            let fields: Vec<&String> = step.as_object().unwrap().keys().collect();
            assert_eq!(fields, keys, "{law}: step {k}");
            let m: laservs::internal::report::step::StepMessage =
                serde_json::from_value(step.clone()).unwrap();
            assert_eq!((m.k as usize, m.cameras.len()), (k, 2), "{law}");
            let last = k + 1 == traj.len();
            assert_eq!(
                m.state == "running",
                !last,
                "{law}: step {k} is {}",
                m.state
            );
        }
        let end = &traj.last().unwrap()["state"];
        if metrics["converged"] == true {
            assert_eq!(traj.len(), 1001, "{law}");
            assert!(traj[1000]["omega"].is_null());
            assert_eq!(traj[1000]["t"].as_f64().unwrap(), 1.0);
            assert_eq!(end, "converged");
        } else {
            assert_eq!(end, &metrics["failure"], "{law}");
        }
    }
    let standard = &controllers["standard"]["metrics"];
    assert!((standard["final_error_px"].as_f64().unwrap() - 9.537e-3).abs() < 5e-5);
    let failed = &controllers["trifocal-printed"]["metrics"];
    assert_eq!(failed["failure"], "left_fov");
    assert!(failed["final_error_px"].is_null());
}

#[test]
fn bad_config_fails_with_the_key_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("bad.toml");
    std::fs::write(
        &config,
        common::paper_with(&[("dt = 0.001", "dt = -0.001")]),
    )
    .unwrap();
    let json = dir.path().join("out.json");
    let out = laservs()
        .arg("simulate")
        .arg(&config)
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("sim.dt") && err.contains("line 6"), "{err}");
    assert!(!json.exists());
    let missing = laservs()
        .args(["simulate", "no/such/config.toml"])
        .output()
        .unwrap();
    assert!(!missing.status.success());
    assert!(
        String::from_utf8(missing.stderr)
            .unwrap()
            .contains("cannot read config")
    );
}

/// Results depend only on the config and the seed: one thread and all threads give the same
/// bytes (the `run` key of the summary aside).
#[test]
fn run_is_independent_of_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let run = |threads: Option<&str>, out: &str| {
        let mut cmd = laservs();
        cmd.args([
            "run",
            "configs/robustness.toml",
            "--trials",
            "300",
            "--quiet",
            "--out",
        ])
        .arg(dir.path().join(out))
        .current_dir(env!("CARGO_MANIFEST_DIR"));
        if let Some(t) = threads {
            cmd.args(["--threads", t]);
        }
        let o = cmd.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let stdout = String::from_utf8(o.stdout).unwrap();
        assert!(stdout.contains("trifocal"), "{stdout}");
        let table = std::fs::read(dir.path().join(out).join("trials.parquet")).unwrap();
        let export = laservs()
            .args(["export", "--csv"])
            .arg(dir.path().join(out))
            .output()
            .unwrap();
        common::stdout_of_success(&export);
        let csv = std::fs::read(dir.path().join(out).join("trials.csv")).unwrap();
        let mut summary: Value = serde_json::from_str(
            &std::fs::read_to_string(dir.path().join(out).join("summary.json")).unwrap(),
        )
        .unwrap();
        let run = summary.as_object_mut().unwrap().remove("run").unwrap();
        (table, csv, serde_json::to_string(&summary).unwrap(), run)
    };
    let (table1, csv1, sum1, run1) = run(Some("1"), "one");
    let (table2, csv2, sum2, _) = run(None, "all");
    assert_eq!(run1["threads"], 1);
    assert!(
        table1 == table2,
        "trials.parquet differs between 1 thread and all"
    );
    assert!(
        csv1 == csv2,
        "the exported trials.csv differs between 1 thread and all"
    );
    assert_eq!(sum1, sum2);
    assert_eq!(csv1.iter().filter(|b| **b == b'\n').count(), 1 + 300 * 4);

    let replay = laservs()
        .args([
            "replay",
            "configs/robustness.toml",
            "--trial",
            "12",
            "--controller",
            "trifocal",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(replay.status.success());
    let text = String::from_utf8(replay.stdout).unwrap();
    assert!(
        text.contains("perturb.camera_rotation_deg[1] = ") && text.contains("\"failure\""),
        "{text}"
    );
    let bad = laservs()
        .args([
            "replay",
            "configs/robustness.toml",
            "--trial",
            "1",
            "--controller",
            "quadrifocal",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(
        String::from_utf8(bad.stderr)
            .unwrap()
            .contains("unknown controller `quadrifocal`")
    );
}

/// `run` writes the whole report and names it; `report DIR` rebuilds the plots and the page
/// from the files; a directory that holds no finished campaign is a clear error.
#[test]
fn run_then_report() {
    let dir = tempfile::tempdir().unwrap();
    let out = laservs()
        .args([
            "run",
            "configs/paper.toml",
            "--backend",
            "cpu",
            "--quiet",
            "--out",
        ])
        .arg(dir.path())
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let said = common::stdout_of_success(&out);
    assert!(
        said.contains("6 recorded trials") && said.contains("index.html"),
        "{said}"
    );
    for f in [
        "trials.parquet",
        "summary.json",
        "trajectories.mcap",
        "index.html",
    ] {
        assert!(dir.path().join(f).is_file(), "{f}");
    }
    std::fs::remove_file(dir.path().join("index.html")).unwrap();
    let out = laservs().arg("report").arg(dir.path()).output().unwrap();
    assert!(common::stdout_of_success(&out).contains("8 plots"));
    assert!(dir.path().join("index.html").is_file());

    let empty = tempfile::tempdir().unwrap();
    let out = laservs().arg("report").arg(empty.path()).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("summary.json") && err.contains("finished"),
        "{err}"
    );
    assert_eq!(std::fs::read_dir(empty.path()).unwrap().count(), 0);
}

/// Every argument and option of every subcommand has a description in `-h`.
#[test]
fn every_flag_is_described_in_help() {
    for command in [
        "run", "report", "export", "replay", "check", "devices", "simulate",
    ] {
        let out = laservs().args([command, "-h"]).output().unwrap();
        let help = common::stdout_of_success(&out);
        let mut section = "";
        for line in help.lines() {
            if line.ends_with(':') && !line.starts_with(' ') {
                section = line;
                continue;
            }
            if !matches!(section, "Arguments:" | "Options:") || line.trim().is_empty() {
                continue;
            }
            // "  --trial <TRIAL>  The trial's index": the name, two spaces, the description.
            let described = line
                .trim_start()
                .split_once("  ")
                .is_some_and(|(_, text)| !text.trim().is_empty());
            assert!(
                described,
                "`laservs {command} -h`: no description for `{line}`"
            );
        }
    }
}

/// `reads` prints which beliefs each law reads: the trifocal law never the encoder, the
/// standard law everything (`tests/claims_reads.rs` checks the whole table).
#[test]
fn reads_prints_the_measured_table() {
    let out = laservs()
        .args(["reads", "configs/paper.toml", "--trials", "2"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let table = common::stdout_of_success(&out);
    let header = table.lines().next().unwrap();
    let laws: Vec<&str> = header.split_whitespace().skip(3).collect();
    assert_eq!(laws.len(), 6, "{table}");
    let row = |key: &str| -> Vec<String> {
        let line = table
            .lines()
            .find(|l| l.starts_with(key))
            .unwrap_or_else(|| panic!("no {key} row:\n{table}"));
        line.split_whitespace()
            .skip(1)
            .map(str::to_string)
            .collect()
    };
    let encoder = row("sensor.encoder_noise_rad");
    let at = |law: &str| laws.iter().position(|l| *l == law).unwrap();
    assert_eq!(encoder[at("trifocal")], "0/2", "{table}");
    assert_eq!(encoder[at("standard")], "2/2", "{table}");
    assert_eq!(row("perturb.normal_deg")[at("epipolar")], "0/2", "{table}");
}
