//! Resuming a killed run: a run killed at any moment (at every stage through the fault hook,
//! and at random moments with SIGKILL) and resumed with `--resume` writes the report an
//! uninterrupted run writes: the same table bytes, the same summary but `run`, the same
//! recordings. A resume refuses a directory that holds another campaign, or a part or table
//! changed since it was written, and then changes nothing.

mod common;

use laservs::internal::report::recording;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// [`common::small_rotation_sweep`] (row groups of 8 trials: a run of 60 trials has 40 parts)
/// as a file in `root`.
fn config(root: &Path) -> PathBuf {
    common::small_rotation_sweep_file(root)
}

/// `laservs run CONFIG --out OUT --trials TRIALS --backend cpu --quiet` and `extra`.
fn run(config: &Path, out: &Path, trials: u32, extra: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_laservs"));
    c.arg("run")
        .arg(config)
        .arg("--out")
        .arg(out)
        .args([
            "--trials",
            &trials.to_string(),
            "--backend",
            "cpu",
            "--quiet",
        ])
        .args(extra)
        .env_remove(laservs::internal::output::FAULT);
    c
}

fn succeeded(out: Output) -> Output {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn refused(out: Output) -> String {
    assert!(!out.status.success(), "succeeded");
    String::from_utf8(out.stderr).unwrap()
}

/// What a report holds that must not depend on interruptions: the table's bytes, the summary
/// but `run`, the recordings.
fn report_of(dir: &Path, table: &str) -> (Vec<u8>, serde_json::Value, Vec<String>) {
    let recordings = recording::read(&dir.join(recording::FILE))
        .unwrap()
        .recordings
        .iter()
        .map(|r| format!("{r:?}"))
        .collect();
    (
        std::fs::read(dir.join(table)).unwrap(),
        common::summary_without_run(&dir.join("summary.json")),
        recordings,
    )
}

/// Every file under `dir` and its bytes.
fn contents(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut all = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                all.insert(p.clone(), std::fs::read(&p).unwrap());
            }
        }
    }
    all
}

/// Killed by the fault hook at `stage`: no summary (the report does not look complete).
fn killed_at(config: &Path, out: &Path, trials: u32, stage: &str, extra: &[&str]) {
    let o = run(config, out, trials, extra)
        .env(laservs::internal::output::FAULT, stage)
        .output()
        .unwrap();
    assert!(
        !o.status.success(),
        "{stage}: the fault hook did not stop the run"
    );
    assert!(!out.join("summary.json").exists(), "{stage}");
    assert!(!out.join("shard.json").exists(), "{stage}");
}

#[test]
fn a_run_killed_at_every_stage_resumes_to_the_same_report() {
    let root = tempfile::tempdir().unwrap();
    let cfg = config(root.path());
    let whole = root.path().join("whole");
    succeeded(run(&cfg, &whole, 60, &[]).output().unwrap());
    let expected = report_of(&whole, "trials.parquet");
    // After the first part, in the middle of a point, at a point's end (8 parts per point),
    // after the last part, then at each stage of the report.
    let stages = [
        "part:1",
        "part:3",
        "part:8",
        "part:40",
        "table",
        "statistics",
        "recording",
        "plots",
    ];
    for stage in stages {
        let out = root.path().join(stage.replace(':', "-"));
        killed_at(&cfg, &out, 60, stage, &[]);
        let resumed = succeeded(run(&cfg, &out, 60, &["--resume"]).output().unwrap());
        assert_eq!(
            report_of(&out, "trials.parquet"),
            expected,
            "killed at {stage}: {}",
            String::from_utf8_lossy(&resumed.stderr)
        );
        assert!(!out.join("progress").exists(), "{stage}");
    }
    // A resume of a complete report reuses its table and writes the same report.
    succeeded(run(&cfg, &whole, 60, &["--resume"]).output().unwrap());
    assert_eq!(report_of(&whole, "trials.parquet"), expected);
}

/// The files of `dir` (not below it) whose names hold `part`.
fn named(dir: &Path, part: &str) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(part))
        .collect()
}

#[test]
fn a_run_killed_while_its_statistics_spill_resumes_to_the_same_report() {
    let root = tempfile::tempdir().unwrap();
    let cfg = config(root.path());
    // 1 kB: every sort of the statistics spills runs of a few values.
    let small = ["--set", "analysis.memory_mb=0.001"];
    let whole = root.path().join("whole");
    succeeded(run(&cfg, &whole, 60, &small).output().unwrap());
    assert!(named(&whole, "spill").is_empty());
    let out = root.path().join("killed");
    killed_at(&cfg, &out, 60, "spill", &small);
    assert!(
        !named(&out, ".spill-").is_empty(),
        "the kill left no spill file"
    );
    let resume = [small[0], small[1], "--resume"];
    succeeded(run(&cfg, &out, 60, &resume).output().unwrap());
    assert_eq!(
        report_of(&out, "trials.parquet"),
        report_of(&whole, "trials.parquet")
    );
    assert!(
        named(&out, "spill").is_empty(),
        "{:?}",
        named(&out, "spill")
    );
}

#[test]
fn a_csv_run_killed_resumes_to_the_same_table() {
    let root = tempfile::tempdir().unwrap();
    let cfg = config(root.path());
    let whole = root.path().join("whole");
    let csv = ["--table", "csv"];
    succeeded(run(&cfg, &whole, 30, &csv).output().unwrap());
    let out = root.path().join("killed");
    killed_at(&cfg, &out, 30, "part:5", &csv);
    succeeded(
        run(&cfg, &out, 30, &["--table", "csv", "--resume"])
            .output()
            .unwrap(),
    );
    assert_eq!(
        report_of(&out, "trials.csv"),
        report_of(&whole, "trials.csv")
    );
}

#[test]
fn a_killed_shard_resumes_to_the_same_shard() {
    let root = tempfile::tempdir().unwrap();
    let cfg = config(root.path());
    let shard = ["--shard", "1/3"];
    let whole = root.path().join("whole");
    succeeded(run(&cfg, &whole, 60, &shard).output().unwrap());
    let manifest = |d: &Path| std::fs::read_to_string(d.join("shard.json")).unwrap();
    for stage in ["part:2", "table", "recording"] {
        let out = root.path().join(stage.replace(':', "-"));
        killed_at(&cfg, &out, 60, stage, &shard);
        succeeded(
            run(&cfg, &out, 60, &["--shard", "1/3", "--resume"])
                .output()
                .unwrap(),
        );
        assert_eq!(manifest(&out).replace(&out.display().to_string(), ""), {
            manifest(&whole).replace(&whole.display().to_string(), "")
        });
        assert_eq!(
            std::fs::read(out.join("trials.parquet")).unwrap(),
            std::fs::read(whole.join("trials.parquet")).unwrap(),
            "{stage}"
        );
        assert_eq!(
            std::fs::read(out.join(recording::FILE)).unwrap(),
            std::fs::read(whole.join(recording::FILE)).unwrap(),
            "{stage}"
        );
    }
    // A complete shard whose table was edited is refused, not run again over it.
    let table = whole.join("trials.parquet");
    let mut bytes = std::fs::read(&table).unwrap();
    bytes[200] ^= 1;
    std::fs::write(&table, &bytes).unwrap();
    let err = refused(
        run(&cfg, &whole, 60, &["--shard", "1/3", "--resume"])
            .output()
            .unwrap(),
    );
    assert!(
        err.contains("checksum") && err.contains("nothing was changed"),
        "{err}"
    );
    assert_eq!(std::fs::read(&table).unwrap(), bytes);
}

/// A small deterministic generator, for kill moments that differ from run to run of the test
/// only through the machine's speed.
fn lcg(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*state >> 11) as f64 / (1u64 << 53) as f64
}

#[test]
fn a_run_killed_at_random_moments_resumes_to_the_same_report() {
    let root = tempfile::tempdir().unwrap();
    let cfg = config(root.path());
    let whole = root.path().join("whole");
    let trials = 400;
    // The shorter of two whole runs: a first run slowed by a busy machine would put later
    // kills after the end of faster runs.
    let mut duration = std::time::Duration::MAX;
    for _ in 0..2 {
        let started = std::time::Instant::now();
        succeeded(run(&cfg, &whole, trials, &[]).output().unwrap());
        duration = duration.min(started.elapsed());
    }
    let expected = report_of(&whole, "trials.parquet");
    let mut state = 12345;
    let mut interrupted = 0;
    for k in 0..6 {
        let out = root.path().join(format!("k{k}"));
        let moment = 0.05 + 0.75 * lcg(&mut state);
        // A machine that sped up since the whole runs were timed can finish before the kill:
        // then the run is made again (replacing its report) and killed sooner.
        for attempt in 0..4 {
            let mut child = run(&cfg, &out, trials, &["--force"])
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::null())
                .spawn()
                .unwrap();
            std::thread::sleep(duration.mul_f64(moment * 0.5f64.powi(attempt)));
            // SIGKILL: no destructor, no flush.
            child.kill().unwrap();
            let status = child.wait().unwrap();
            if !status.success() {
                interrupted += 1;
                assert!(!out.join("summary.json").exists());
                break;
            }
        }
        // Resumed once, or twice: a resumed run can be killed and resumed again.
        if k % 2 == 1 {
            let mut again = run(&cfg, &out, trials, &["--resume"])
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::null())
                .spawn()
                .unwrap();
            std::thread::sleep(duration.mul_f64(0.2));
            again.kill().unwrap();
            again.wait().unwrap();
        }
        succeeded(run(&cfg, &out, trials, &["--resume"]).output().unwrap());
        assert_eq!(report_of(&out, "trials.parquet"), expected, "kill {k}");
    }
    assert!(
        interrupted >= 5,
        "only {interrupted} of 6 kills interrupted the run"
    );
}

#[test]
fn a_resume_refuses_another_campaign_or_a_changed_part_and_changes_nothing() {
    let root = tempfile::tempdir().unwrap();
    let cfg = config(root.path());
    let out = root.path().join("killed");
    killed_at(&cfg, &out, 60, "part:4", &[]);
    let before = contents(&out);
    // Another seed, another trial count, another table format: another campaign.
    for (trials, flags, differ) in [
        (60, &["--seed", "8", "--resume"][..], "seed"),
        (61, &["--resume"][..], "trials per point"),
        (60, &["--table", "csv", "--resume"][..], "table format"),
    ] {
        let err = refused(run(&cfg, &out, trials, flags).output().unwrap());
        assert!(
            err.contains("another campaign")
                && err.contains(differ)
                && err.contains("nothing was changed"),
            "{err}"
        );
        assert!(
            contents(&out) == before,
            "{differ}: the directory was changed"
        );
    }
    // A part changed after it was written.
    let part = out.join("progress/p000000-t0000000008.parquet");
    let mut bytes = std::fs::read(&part).unwrap();
    let middle = bytes.len() / 2;
    bytes[middle] ^= 1;
    std::fs::write(&part, &bytes).unwrap();
    let before = contents(&out);
    let err = refused(run(&cfg, &out, 60, &["--resume"]).output().unwrap());
    assert!(
        err.contains("p000000-t0000000008.parquet") && err.contains("checksum"),
        "{err}"
    );
    assert!(contents(&out) == before);
    // Without --resume the run starts over, and completes.
    succeeded(run(&cfg, &out, 60, &[]).output().unwrap());
    assert!(out.join("summary.json").is_file());
    // A complete report of another campaign is refused too.
    let err = refused(
        run(&cfg, &out, 60, &["--seed", "9", "--resume"])
            .output()
            .unwrap(),
    );
    assert!(
        err.contains("another campaign") && err.contains("seed"),
        "{err}"
    );
}

#[test]
fn a_resume_refuses_an_assembled_table_that_was_changed() {
    let root = tempfile::tempdir().unwrap();
    let cfg = config(root.path());
    let out = root.path().join("killed");
    killed_at(&cfg, &out, 60, "statistics", &[]);
    let table = out.join("trials.parquet");
    let mut bytes = std::fs::read(&table).unwrap();
    bytes[100] ^= 1;
    std::fs::write(&table, &bytes).unwrap();
    let err = refused(run(&cfg, &out, 60, &["--resume"]).output().unwrap());
    assert!(
        err.contains("trials.parquet") && err.contains("checksum"),
        "{err}"
    );
}

#[test]
fn a_resume_with_nothing_to_resume_runs_afresh() {
    let root = tempfile::tempdir().unwrap();
    let cfg = config(root.path());
    let out = root.path().join("new");
    succeeded(run(&cfg, &out, 12, &["--resume"]).output().unwrap());
    let whole = root.path().join("whole");
    succeeded(run(&cfg, &whole, 12, &[]).output().unwrap());
    assert_eq!(
        report_of(&out, "trials.parquet"),
        report_of(&whole, "trials.parquet")
    );
}
