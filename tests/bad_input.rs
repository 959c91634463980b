//! Bad input on the command line and on disk: each gets one clear error that names the key, the
//! flag or the path, and nothing is written.

mod common;

use std::path::Path;
use std::process::{Command, Output};

fn laservs() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_laservs"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

/// `laservs run configs/check.toml --trials TRIALS --backend cpu --quiet --out OUT`.
fn run_check(trials: &str, out: &Path) -> Command {
    let mut c = laservs();
    c.args(["run", "configs/check.toml", "--trials", trials])
        .args(["--backend", "cpu", "--quiet", "--out"])
        .arg(out);
    c
}

/// The stderr of a command that must have failed.
fn failure(out: &Output) -> String {
    assert!(
        !out.status.success(),
        "succeeded: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    String::from_utf8(out.stderr.clone()).unwrap()
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// `simulate` makes the checks `run` makes: a sweep on a key the config lacks, or a normal
/// that reaches outside its key's domain, is refused by both.
fn simulate_validates_as_run_does() {
    let dir = tempfile::tempdir().unwrap();
    for (extra, key, words) in [
        (
            "[[sweep]]\nkey = \"perturb.nothing\"\nvalues = [1.0]\n",
            "sweep[0].key",
            "not a numeric key",
        ),
        (
            "[perturb]\nfocal_scale = { normal = { std = 0.2 } }\n",
            "perturb.focal_scale",
            "outside (-1, ∞)",
        ),
    ] {
        let config = dir.path().join("bad.toml");
        std::fs::write(&config, format!("{}{extra}", common::paper_source())).unwrap();
        for command in ["simulate", "run"] {
            let err = failure(&laservs().arg(command).arg(&config).output().unwrap());
            assert!(err.contains(key) && err.contains(words), "{command}: {err}");
        }
    }
    assert_eq!(files_in(dir.path()), ["bad.toml"]);
}

/// `--trials 0` is the flag's error, said once, not a config line's.
fn zero_trials_blame_the_flag() {
    for command in ["run", "check"] {
        let err = failure(
            &laservs()
                .args([command, "configs/check.toml", "--trials", "0"])
                .output()
                .unwrap(),
        );
        assert!(err.contains("--trials"), "{command}: {err}");
        assert!(!err.contains("line "), "{command}: {err}");
        assert_eq!(err.matches("error").count(), 1, "{command}: {err}");
    }
}

/// `--out` at a file or below one: the path and the flag are named before any work, and the
/// file is left as it was.
fn out_at_a_file_names_the_flag_and_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("taken");
    std::fs::write(&file, b"keep").unwrap();
    for (out, words) in [
        (file.clone(), "is a file, not a directory"),
        (file.join("report"), "is below"),
    ] {
        let err = failure(&run_check("2", &out).output().unwrap());
        assert!(
            err.contains(&out.display().to_string())
                && err.contains("--out")
                && err.contains(words),
            "{err}"
        );
    }
    assert_eq!(std::fs::read(&file).unwrap(), b"keep");
    assert_eq!(files_in(dir.path()), ["taken"]);
}

fn is_root() -> bool {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata("/proc/self").is_ok_and(|m| m.uid() == 0)
}

/// A directory that cannot be written: the error names it and `--out`. As root (CI) nothing
/// is read-only, so the command runs as `nobody` there.
fn an_unwritable_directory_is_named() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    std::fs::set_permissions(dir.path(), std::fs::Permissions::from_mode(0o755)).unwrap();
    let locked = dir.path().join("locked");
    std::fs::create_dir(&locked).unwrap();
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o555)).unwrap();
    let config = dir.path().join("check.toml");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/check.toml"),
        &config,
    )
    .unwrap();
    let out = locked.join("report");
    let mut command = if is_root() {
        let mut c = Command::new("runuser");
        c.args(["-u", "nobody", "--", env!("CARGO_BIN_EXE_laservs")]);
        c
    } else {
        Command::new(env!("CARGO_BIN_EXE_laservs"))
    };
    let err = failure(
        &command
            .current_dir(dir.path())
            .arg("run")
            .arg(&config)
            .args(["--trials", "2", "--backend", "cpu", "--out"])
            .arg(&out)
            .output()
            .unwrap(),
    );
    assert!(
        err.contains(&out.display().to_string())
            && err.contains("--out")
            && err.contains("Permission denied"),
        "{err}"
    );
    assert!(files_in(&locked).is_empty());
}

/// A full disk: the error names the table it could not write, and no table is left. The full
/// disk is a 64 KiB tmpfs, which only root may mount (CI runs as root).
fn a_full_disk_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let small = dir.path().join("small");
    std::fs::create_dir(&small).unwrap();
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=64k", "tmpfs"])
        .arg(&small)
        .status()
        .is_ok_and(|s| s.success());
    assert!(
        mounted,
        "cannot mount a 64 KiB tmpfs at {}",
        small.display()
    );
    let out = small.join("report");
    let result = run_check("3000", &out).output().unwrap();
    let listing = std::fs::read_dir(&out).map(|_| files_in(&out));
    let _ = Command::new("umount").arg(&small).status();
    let err = failure(&result);
    // The file it could not write: a part of the table, in the run's progress.
    let part = out.join("progress").join("p000000-t");
    assert!(
        err.contains(&format!("cannot write {}", part.display()))
            && err.contains("No space left on device"),
        "{err}"
    );
    // No table and no report: the lock, and the progress a resumed run would go on from.
    assert_eq!(listing.unwrap(), [".laservs.lock", "progress"]);
}

/// lavapipe's "XDG_RUNTIME_DIR is invalid or not set" never reaches the user: laservs points
/// the variable at a private directory when it is unset.
fn no_runtime_dir_complaint_without_xdg_runtime_dir() {
    let out = laservs()
        .arg("devices")
        .env_remove("XDG_RUNTIME_DIR")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("XDG_RUNTIME_DIR"), "{err}");
}

/// `replay` past the campaign's trials says which trial it runs.
fn replay_past_the_campaign_says_so() {
    let out = laservs()
        .args([
            "replay",
            "configs/check.toml",
            "--trial",
            "1000000",
            "--controller",
            "epipolar",
            "--backend",
            "cpu",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("past the campaign's") && err.contains("run --trials 1000001"),
        "{err}"
    );
}

/// A directory another run holds is refused before any work, naming it.
fn a_directory_in_use_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let lock = std::fs::File::create(dir.path().join(".laservs.lock")).unwrap();
    lock.lock().unwrap();
    let err = failure(&run_check("2", dir.path()).output().unwrap());
    assert!(
        err.contains("in use by another laservs run")
            && err.contains(&dir.path().display().to_string()),
        "{err}"
    );
    assert_eq!(files_in(dir.path()), [".laservs.lock"]);
    drop(lock);
}

/// A run killed with SIGKILL leaves no report, only its progress; the next run in that
/// directory removes the temporaries killed runs left (here, one of this host's and one of
/// another host's on a shared filesystem, in the directory and in its progress) and completes.
fn a_killed_runs_temporaries_are_removed_by_the_next_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let mut child = run_check("1000000", &out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let progress = out.join("progress");
    let waited = std::time::Instant::now();
    while !progress.join("campaign.json").exists() {
        assert!(waited.elapsed().as_secs() < 120, "the run did not start");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!out.join("summary.json").exists());
    assert!(!out.join("trials.parquet").exists());
    let stale = [
        out.join(".trials.parquet.tmp-otherhost-12"),
        progress.join(".p000000-t0000000000.parquet.tmp-otherhost-12"),
    ];
    for s in &stale {
        std::fs::write(s, b"half a file").unwrap();
    }
    let rerun = run_check("2", &out).output().unwrap();
    assert!(
        rerun.status.success(),
        "{}",
        String::from_utf8_lossy(&rerun.stderr)
    );
    for s in &stale {
        assert!(!s.exists(), "{}", s.display());
    }
    assert!(!progress.exists(), "{:?}", files_in(&out));
    assert!(out.join("summary.json").is_file());
}

fn main() -> std::process::ExitCode {
    common::harness::prepare();
    let root = if is_root() {
        Ok(())
    } else {
        common::harness::missing("a full disk needs root", "to mount a small tmpfs")
    };
    let mut tests = crate::tests![
        a_directory_in_use_is_refused,
        a_killed_runs_temporaries_are_removed_by_the_next_run,
        simulate_validates_as_run_does,
        zero_trials_blame_the_flag,
        out_at_a_file_names_the_flag_and_the_path,
        an_unwritable_directory_is_named,
        no_runtime_dir_complaint_without_xdg_runtime_dir,
        replay_past_the_campaign_says_so,
    ];
    tests.extend(
        crate::tests![a_full_disk_names_the_file]
            .into_iter()
            .map(|t| t.needs(&root)),
    );
    common::harness::run(tests)
}
