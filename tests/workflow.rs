//! A researcher's workflow around the statistics: a result is never lost to a run of another
//! campaign (refused unless `--force`, the same campaign rerun in place), and a run without
//! `--out` never writes into the repository's committed `reports/`.

mod common;

use std::path::Path;
use std::process::{Command, Output};

fn laservs(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_laservs"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A small campaign named `name` (the paper's rig, 6 trials) in `dir/<name>.toml`; configs
/// of two names differ in their bytes, so they are two campaigns.
fn write_config(dir: &Path, name: &str) {
    let config = format!(
        "{}\n[campaign]\nname = \"{name}\"\ntrials = 6\n",
        common::paper_source()
    );
    std::fs::write(dir.join(format!("{name}.toml")), config).unwrap();
}

/// The bytes of every file of a report directory (recursively), by relative path.
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().display().to_string();
                files.push((rel, std::fs::read(&p).unwrap()));
            }
        }
    }
    files.sort();
    files
}

fn summary_name(dir: &Path) -> String {
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    s["name"].as_str().unwrap().to_string()
}

#[test]
fn a_run_of_another_campaign_into_a_report_is_refused_and_changes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write_config(dir, "a");
    write_config(dir, "b");
    let run = |args: &[&str]| {
        laservs(
            dir,
            &[&["run"], args, &["--backend", "cpu", "--quiet"]].concat(),
        )
    };
    common::stdout_of_success(&run(&["a.toml", "--out", "out"]));
    let before = snapshot(&dir.join("out"));

    // Another config into the same directory: refused, naming both campaigns and the flag.
    let out = run(&["b.toml", "--out", "out"]);
    assert!(!out.status.success());
    let e = stderr(&out);
    for needle in ["campaign `a`", "campaign `b`", "config", "--force", "out"] {
        assert!(e.contains(needle), "{needle} not in: {e}");
    }
    assert_eq!(
        snapshot(&dir.join("out")),
        before,
        "a refused run changed the report"
    );

    // The same config with another seed or trial count is another campaign too.
    for extra in [["--seed", "7"], ["--trials", "5"]] {
        let out = run(&[&["a.toml", "--out", "out"][..], &extra[..]].concat());
        assert!(!out.status.success(), "{extra:?} was not refused");
        assert!(stderr(&out).contains("differ"), "{}", stderr(&out));
    }
    assert_eq!(snapshot(&dir.join("out")), before);

    // The same campaign is rerun in place.
    common::stdout_of_success(&run(&["a.toml", "--out", "out"]));
    assert_eq!(summary_name(&dir.join("out")), "a");

    // --force replaces it.
    common::stdout_of_success(&run(&["b.toml", "--out", "out", "--force"]));
    assert_eq!(summary_name(&dir.join("out")), "b");
}

#[test]
fn an_unreadable_summary_is_not_replaced_without_force() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write_config(dir, "a");
    std::fs::create_dir(dir.join("out")).unwrap();
    std::fs::write(dir.join("out/summary.json"), "{\"not\": \"laservs\"}").unwrap();
    let args = [
        "run",
        "a.toml",
        "--out",
        "out",
        "--backend",
        "cpu",
        "--quiet",
    ];
    let out = laservs(dir, &args);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("cannot read"), "{}", stderr(&out));
    assert_eq!(
        std::fs::read_to_string(dir.join("out/summary.json")).unwrap(),
        "{\"not\": \"laservs\"}"
    );
    common::stdout_of_success(&laservs(dir, &[&args[..], &["--force"]].concat()));
    assert_eq!(summary_name(&dir.join("out")), "a");
}

#[test]
fn a_default_run_writes_under_runs_not_reports() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write_config(dir, "paper");
    common::stdout_of_success(&laservs(
        dir,
        &["run", "paper.toml", "--backend", "cpu", "--quiet"],
    ));
    assert!(dir.join("runs/paper/summary.json").is_file());
    assert!(
        !dir.join("reports").exists(),
        "a default run wrote into reports/"
    );
    // --help says where a default run goes.
    let help = common::stdout_of_success(&laservs(dir, &["run", "--help"]));
    assert!(help.contains("runs/<campaign.name>"), "{help}");
    assert_eq!(laservs::internal::campaign::plan::DEFAULT_OUT_ROOT, "runs");
}
