//! `laservs slurm` against a real Slurm: a one-node cluster brought up for this file
//! (`tests/slurm_cluster.sh`, its own `SLURM_CONF` in a temporary directory). A campaign of 4
//! array tasks and its dependent merge gives the unsharded run's report; a cancelled task is
//! seen as missing by `status` and recovered with `--resubmit`. Under `CI=true` a cluster that
//! cannot start is a failure; elsewhere these tests are reported ignored, with the reason.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

/// The cluster's directory, set once in `main` before the tests start.
static CLUSTER: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();

fn laservs() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_laservs"));
    c.env("SLURM_CONF", slurm_conf());
    c
}

fn slurm_conf() -> PathBuf {
    CLUSTER
        .get()
        .map_or_else(PathBuf::new, |d| d.join("slurm.conf"))
}

fn slurm(tool: &str) -> Command {
    let mut c = Command::new(tool);
    c.env("SLURM_CONF", slurm_conf());
    c
}

fn succeeded(out: Output) -> String {
    common::stdout_of_success(&out)
}

/// [`common::small_rotation_sweep`] as a file in `root`.
fn config(root: &Path) -> PathBuf {
    common::small_rotation_sweep_file(root)
}

const CAMPAIGN: [&str; 4] = ["--trials", "48", "--backend", "cpu"];

/// The unsharded run's table, summary (but `run`) and recordings.
fn unsharded(cfg: &Path, out: &Path) -> (Vec<u8>, serde_json::Value, Vec<u8>) {
    succeeded(
        laservs()
            .arg("run")
            .arg(cfg)
            .arg("--out")
            .arg(out)
            .args(CAMPAIGN)
            .arg("--quiet")
            .output()
            .unwrap(),
    );
    report_of(out)
}

fn report_of(dir: &Path) -> (Vec<u8>, serde_json::Value, Vec<u8>) {
    let rec = laservs::internal::report::recording::read(&dir.join("trajectories.mcap"))
        .unwrap()
        .recordings;
    (
        std::fs::read(dir.join("trials.parquet")).unwrap(),
        common::summary_without_run(&dir.join("summary.json")),
        format!("{rec:?}").into_bytes(),
    )
}

/// The job ids of the campaign in `dir` (from its jobs.json).
fn job_ids(dir: &Path) -> Vec<String> {
    let jobs = laservs::internal::slurm::jobs(dir).unwrap();
    jobs.submissions
        .iter()
        .flat_map(|s| s.array.clone().into_iter().chain([s.merge.clone()]))
        .collect()
}

/// Waits until no job of the campaign in `dir` is in the queue.
fn wait_for_queue(dir: &Path) {
    let ids = job_ids(dir);
    let started = Instant::now();
    loop {
        let out = succeeded(
            slurm("squeue")
                .args(["-h", "-r", "-o", "%F"])
                .output()
                .unwrap(),
        );
        if !out.lines().any(|l| ids.contains(&l.trim().to_string())) {
            return;
        }
        assert!(
            started.elapsed() < Duration::from_secs(300),
            "the jobs did not finish:\n{out}"
        );
        std::thread::sleep(Duration::from_millis(200));
    }
}

fn status(dir: &Path) -> String {
    succeeded(laservs().arg("status").arg(dir).output().unwrap())
}

fn a_campaign_submitted_to_slurm_merges_to_the_unsharded_report() {
    let root = tempfile::tempdir().unwrap();
    let cfg = config(root.path());
    let dir = root.path().join("campaign");
    let printed = succeeded(
        laservs()
            .arg("slurm")
            .arg(&cfg)
            .args(["--shards", "4", "--out"])
            .arg(&dir)
            .args(CAMPAIGN)
            .arg("--submit")
            .output()
            .unwrap(),
    );
    assert!(
        printed.contains("job array") && printed.contains("squeue -j"),
        "{printed}"
    );
    wait_for_queue(&dir);
    let st = status(&dir);
    assert!(
        st.contains("4 of 4 shards complete; merge: merged"),
        "{st}\nlogs: {:?}",
        std::fs::read_dir(dir.join("slurm/logs")).map(|d| d.count())
    );
    let expected = unsharded(&cfg, &root.path().join("whole"));
    assert!(
        report_of(&dir) == expected,
        "the merged report differs from the unsharded run's"
    );
    // Each shard's log is where the script says.
    let logs = std::fs::read_dir(dir.join("slurm/logs")).unwrap().count();
    assert_eq!(logs, 5, "4 array tasks and the merge");
}

fn a_cancelled_task_is_recovered_with_resubmit() {
    let root = tempfile::tempdir().unwrap();
    let cfg = config(root.path());
    let dir = root.path().join("campaign");
    let submit = |how: &str| {
        succeeded(
            laservs()
                .arg("slurm")
                .arg(&cfg)
                .args(["--shards", "4", "--max-running", "1", "--out"])
                .arg(&dir)
                .args(CAMPAIGN)
                .arg(how)
                .output()
                .unwrap(),
        )
    };
    submit("--submit");
    // One task at a time: the last is still pending, so cancelling it races nothing.
    let array = laservs::internal::slurm::jobs(&dir).unwrap().submissions[0]
        .array
        .clone()
        .unwrap();
    succeeded(slurm("scancel").arg(format!("{array}_3")).output().unwrap());
    // The merge can never run now: Slurm cancels it (kill_invalid_depend).
    wait_for_queue(&dir);
    let st = status(&dir);
    assert!(
        st.contains("shard 3: missing") && st.contains("3 of 4 shards complete"),
        "{st}"
    );
    assert!(st.contains("merge: not queued"), "{st}");
    let printed = submit("--resubmit");
    assert!(printed.contains("submitted shards 3 "), "{printed}");
    wait_for_queue(&dir);
    let st = status(&dir);
    assert!(st.contains("4 of 4 shards complete; merge: merged"), "{st}");
    let expected = unsharded(&cfg, &root.path().join("whole"));
    assert!(report_of(&dir) == expected, "the recovered report differs");
    // Nothing left to resubmit.
    let again = laservs()
        .arg("slurm")
        .arg(&cfg)
        .args(["--shards", "4", "--out"])
        .arg(&dir)
        .args(CAMPAIGN)
        .arg("--resubmit")
        .output()
        .unwrap();
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("nothing to resubmit"));
}

/// The scripts as text: every option where sbatch reads it (GRES is not on the test node, so
/// `--gpus-per-task` is checked here and not run), absolute paths, and the array size refused
/// beyond MaxArraySize.
fn the_scripts_carry_every_option() {
    let root = tempfile::tempdir().unwrap();
    let cfg = config(root.path());
    let dir = root.path().join("campaign");
    succeeded(
        laservs()
            .arg("slurm")
            .arg(&cfg)
            .args(["--shards", "8", "--out"])
            .arg(&dir)
            .args([
                "--partition",
                "gpu",
                "--time",
                "01:30:00",
                "--account",
                "lab",
            ])
            .args([
                "--gpus-per-task",
                "1",
                "--cpus-per-task",
                "4",
                "--seed",
                "3",
            ])
            .output()
            .unwrap(),
    );
    let run = std::fs::read_to_string(dir.join("slurm/run.sbatch")).unwrap();
    for line in [
        "#!/bin/bash",
        "#SBATCH --array=0-7",
        "#SBATCH --partition=gpu",
        "#SBATCH --time=01:30:00",
        "#SBATCH --account=lab",
        "#SBATCH --gpus-per-task=1",
        "#SBATCH --cpus-per-task=4",
    ] {
        assert!(run.lines().any(|l| l == line), "{line} not in\n{run}");
    }
    assert!(run.contains(&format!(
        "#SBATCH --output={}/slurm/logs/run-%A_%a.out",
        dir.display()
    )));
    assert!(run.contains("--shard \"$SLURM_ARRAY_TASK_ID/8\"") && run.contains("--resume"));
    assert!(run.contains(" --seed 3"), "{run}");
    assert!(run.contains(&format!("'{}'", cfg.canonicalize().unwrap().display())));
    let merge = std::fs::read_to_string(dir.join("slurm/merge.sbatch")).unwrap();
    assert!(
        merge.contains("merge '") && merge.contains("/{0..7}"),
        "{merge}"
    );
    assert!(
        !merge.contains("gpus-per-task"),
        "the merge needs no GPU:\n{merge}"
    );
    // One campaign per directory: another shard count there is refused.
    let again = laservs()
        .arg("slurm")
        .arg(&cfg)
        .args(["--shards", "4", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&again.stderr);
    assert!(
        !again.status.success() && err.contains("in 8 shards"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("slurm/run.sbatch")).unwrap(),
        run
    );
    // Beyond MaxArraySize (Slurm's default, 1001, on the test cluster).
    let over = laservs()
        .arg("slurm")
        .arg(&cfg)
        .args(["--shards", "1002", "--out"])
        .arg(root.path().join("big"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&over.stderr);
    assert!(
        !over.status.success() && err.contains("MaxArraySize is 1001"),
        "{err}"
    );
    assert!(!root.path().join("big").exists());
}

/// `status` of a directory `slurm` did not write says so.
fn status_of_another_directory_says_so() {
    let root = tempfile::tempdir().unwrap();
    let out = laservs().arg("status").arg(root.path()).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("not a campaign that `laservs slurm` wrote"),
        "{err}"
    );
}

fn is_root() -> bool {
    Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
}

/// Brings the cluster up in `dir`, or says why it cannot.
fn start_cluster(dir: &Path) -> common::harness::Need {
    if !is_root() {
        return common::harness::missing("a Slurm cluster", "its daemons need root");
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/slurm_cluster.sh");
    match Command::new(&script).arg("start").arg(dir).output() {
        Ok(o) if o.status.success() => Ok(()),
        Ok(o) => common::harness::missing(
            "a Slurm cluster",
            format!(
                "{} start failed (install slurm-wlm and munge): {}",
                script.display(),
                String::from_utf8_lossy(&o.stderr).trim()
            ),
        ),
        Err(e) => common::harness::missing("a Slurm cluster", e),
    }
}

fn main() -> std::process::ExitCode {
    common::harness::prepare();
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("cluster");
    CLUSTER.set(dir.clone()).unwrap();
    let cluster = start_cluster(&dir);
    let mut tests = crate::tests![status_of_another_directory_says_so];
    tests.extend(
        crate::tests![
            a_campaign_submitted_to_slurm_merges_to_the_unsharded_report,
            a_cancelled_task_is_recovered_with_resubmit,
            the_scripts_carry_every_option,
        ]
        .into_iter()
        .map(|t| t.needs(&cluster)),
    );
    let result = common::harness::run(tests);
    if cluster.is_ok() {
        let _ = Command::new(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/slurm_cluster.sh"))
            .arg("stop")
            .arg(&dir)
            .status();
    }
    result
}
