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

/// A small campaign that draws: start and target in cones, pixel noise, so that trials differ
/// and a seed matters.
fn write_drawn_config(dir: &Path, name: &str) {
    let config = common::paper_with(&[
        (
            "[task]                # beam directions in R0 (normalised on read)\nstart = [-0.12, 0.10, 1.0]\ntarget = [0.10, -0.08, 1.0]",
            "[task]\n\n[scenario]\nstart_cone_deg = 6\ntarget_cone_deg = 6",
        ),
        ("pixel_noise_px = 0.0", "pixel_noise_px = 0.3"),
        ("steps = 1000", "steps = 300"),
    ]);
    let config =
        format!("{config}\n[campaign]\nname = \"{name}\"\ntrials = 8\nbackend = \"cpu\"\n");
    std::fs::write(dir.join(format!("{name}.toml")), config).unwrap();
}

fn csv_of(dir: &Path, report: &str) -> String {
    let csv = format!("{report}.csv");
    common::stdout_of_success(&laservs(dir, &["export", report, "--csv", "--out", &csv]));
    std::fs::read_to_string(dir.join(csv)).unwrap()
}

#[test]
fn a_report_holds_the_config_as_run_and_reruns_to_the_same_rows() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write_drawn_config(dir, "d");
    let run = |args: &[&str]| {
        common::stdout_of_success(&laservs(dir, &[&["run"], args, &["--quiet"]].concat()))
    };
    // Without overrides: config.toml is the file, byte for byte, and a rerun of it gives the
    // same table bytes.
    run(&["d.toml", "--out", "plain"]);
    let source = std::fs::read_to_string(dir.join("d.toml")).unwrap();
    assert_eq!(
        std::fs::read_to_string(dir.join("plain/config.toml")).unwrap(),
        source
    );
    run(&["plain/config.toml", "--out", "plain_again"]);
    assert_eq!(
        std::fs::read(dir.join("plain/trials.parquet")).unwrap(),
        std::fs::read(dir.join("plain_again/trials.parquet")).unwrap()
    );

    // With overrides: config.toml has them written in, keeps the file's comments, and a rerun
    // of it with no flag gives the same rows.
    run(&[
        "d.toml", "--out", "over", "--trials", "5", "--seed", "11", "--table", "csv",
    ]);
    let as_run = std::fs::read_to_string(dir.join("over/config.toml")).unwrap();
    assert!(
        as_run.contains("trials = 5") && as_run.contains("seed = 11"),
        "{as_run}"
    );
    assert!(as_run.contains("table = \"csv\""), "{as_run}");
    assert!(
        as_run.contains("# The reference rig of docs/model.md"),
        "{as_run}"
    );
    run(&["over/config.toml", "--out", "over_again"]);
    let rows = csv_of(dir, "over");
    assert_eq!(rows.lines().count(), 1 + 5 * 6, "{rows}");
    assert_eq!(rows, csv_of(dir, "over_again"));
    // And they are not the rows of the file without its overrides.
    assert_ne!(rows.lines().nth(1), csv_of(dir, "plain").lines().nth(1));
}

fn replay_stdout(dir: &Path, args: &[&str]) -> String {
    common::stdout_of_success(&laservs(dir, &[&["replay"], args].concat()))
}

#[test]
fn replay_takes_a_report_directory_with_its_overrides() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write_drawn_config(dir, "d");
    let args = ["run", "d.toml", "--out", "r", "--seed", "5", "--quiet"];
    common::stdout_of_success(&laservs(dir, &args));
    let trial = ["--trial", "3", "--controller", "epipolar"];
    let from_dir = replay_stdout(dir, &[&["r"][..], &trial].concat());
    // The report's seed, not the config's: the same as naming the seed by hand.
    let by_hand = replay_stdout(dir, &[&["d.toml"][..], &trial, &["--seed", "5"]].concat());
    let unseeded = replay_stdout(dir, &[&["d.toml"][..], &trial].concat());
    assert_eq!(from_dir, by_hand);
    assert_ne!(from_dir, unseeded);

    // An unknown controller lists the campaign's and every law's names.
    let out = laservs(
        dir,
        &["replay", "r", "--trial", "0", "--controller", "epipolr"],
    );
    assert!(!out.status.success());
    let e = stderr(&out);
    assert!(
        e.contains("`epipolr`") && e.contains("trifocal-printed"),
        "{e}"
    );
    // A directory that is not a report says what it lacks.
    std::fs::create_dir(dir.join("empty")).unwrap();
    let out = laservs(
        dir,
        &[
            "replay",
            "empty",
            "--trial",
            "0",
            "--controller",
            "standard",
        ],
    );
    assert!(stderr(&out).contains("config.toml"), "{}", stderr(&out));
}

#[test]
fn a_config_needs_no_task_table_when_cones_give_start_and_target() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write_drawn_config(dir, "d");
    let with_task = std::fs::read_to_string(dir.join("d.toml")).unwrap();
    let without = with_task.replacen("[task]\n\n", "", 1);
    assert_ne!(without, with_task);
    std::fs::write(dir.join("d.toml"), &without).unwrap();
    common::stdout_of_success(&laservs(dir, &["run", "d.toml", "--out", "r", "--quiet"]));
    // Without the cones either, the error names both ways to give the start.
    let neither = without.replacen("start_cone_deg = 6\n", "", 1);
    std::fs::write(dir.join("d.toml"), neither).unwrap();
    let out = laservs(dir, &["run", "d.toml", "--out", "r2", "--quiet"]);
    assert!(!out.status.success());
    let e = stderr(&out);
    assert!(
        e.contains("task.start") && e.contains("scenario.start_cone_deg"),
        "{e}"
    );
}

fn summary_of(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn a_set_is_the_same_as_editing_the_file_and_is_recorded() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write_drawn_config(dir, "d");
    let source = std::fs::read_to_string(dir.join("d.toml")).unwrap();
    let edited = source.replacen("pixel_noise_px = 0.3", "pixel_noise_px = 0.9", 1);
    assert_ne!(edited, source);
    std::fs::write(dir.join("e.toml"), &edited).unwrap();
    let run = |args: &[&str]| {
        common::stdout_of_success(&laservs(dir, &[&["run"], args, &["--quiet"]].concat()))
    };
    run(&[
        "d.toml",
        "--out",
        "set",
        "--set",
        "sensor.pixel_noise_px=0.9",
    ]);
    run(&["e.toml", "--out", "edited"]);
    run(&["d.toml", "--out", "plain"]);
    assert_eq!(csv_of(dir, "set"), csv_of(dir, "edited"));
    assert_ne!(csv_of(dir, "set"), csv_of(dir, "plain"));
    // Recorded: the summary names the edit and keeps the file's hash; config.toml holds it.
    let s = summary_of(&dir.join("set"));
    assert_eq!(
        s["edits"],
        serde_json::json!(["--set sensor.pixel_noise_px=0.9"])
    );
    assert_eq!(
        s["config_hash"],
        summary_of(&dir.join("plain"))["config_hash"]
    );
    let as_run = std::fs::read_to_string(dir.join("set/config.toml")).unwrap();
    assert_eq!(as_run, edited);
    // An edit makes another campaign: the plain one is not replaced by it.
    let out = laservs(
        dir,
        &[
            "run",
            "d.toml",
            "--out",
            "plain",
            "--set",
            "sensor.pixel_noise_px=0.9",
        ],
    );
    assert!(!out.status.success());
    assert!(
        stderr(&out).contains("--set and --sweep edits"),
        "{}",
        stderr(&out)
    );
    // A bad value names the key and the flag.
    let out = laservs(
        dir,
        &["run", "d.toml", "--out", "x", "--set", "sim.gain=fast"],
    );
    let e = stderr(&out);
    assert!(
        e.contains("`sim.gain`") && e.contains("(from --set sim.gain=fast)"),
        "{e}"
    );
}

#[test]
fn a_sweep_flag_adds_or_replaces_a_sweep() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write_drawn_config(dir, "d");
    let args = [
        "run",
        "d.toml",
        "--out",
        "s",
        "--quiet",
        "--trials",
        "3",
        "--sweep",
        "perturb.camera_rotation_deg=0,1.5,3",
    ];
    common::stdout_of_success(&laservs(dir, &args));
    let s = summary_of(&dir.join("s"));
    let points = s["points"].as_array().unwrap();
    assert_eq!(points.len(), 3);
    assert_eq!(
        points[1]["sweep"]["perturb.camera_rotation_deg"], 1.5,
        "{}",
        points[1]["sweep"]
    );
}

#[test]
fn config_prints_a_config_that_runs_and_every_check() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write_drawn_config(dir, "d");
    let out = laservs(
        dir,
        &[
            "config",
            "d.toml",
            "--set",
            "sensor.pixel_noise_px=0.9",
            "--trials",
            "4",
        ],
    );
    let text = common::stdout_of_success(&out);
    for needle in [
        "pixel_noise_px = 0.9",
        "trials = 4",
        "# plan: 1 sweep point(s) x 6 law(s) x 4 trials",
        "# trials: the first 4",
        "# directory: runs/d",
    ] {
        assert!(text.contains(needle), "{needle} not in:\n{text}");
    }
    assert!(!dir.join("runs").exists(), "config wrote a report");
    // The output is a config: run as it is, it gives the rows of the edited run.
    std::fs::write(dir.join("printed.toml"), &text).unwrap();
    common::stdout_of_success(&laservs(
        dir,
        &["run", "printed.toml", "--out", "p", "--quiet"],
    ));
    let args = [
        "run",
        "d.toml",
        "--out",
        "q",
        "--quiet",
        "--trials",
        "4",
        "--set",
        "sensor.pixel_noise_px=0.9",
    ];
    common::stdout_of_success(&laservs(dir, &args));
    assert_eq!(csv_of(dir, "p"), csv_of(dir, "q"));
    // A check that fails is said, and config exits non-zero.
    let out = laservs(
        dir,
        &["config", "d.toml", "--set", "scenario.start_cone_deg=95"],
    );
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("# FAILED"),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
}

/// The error `laservs config` gives for the paper's rig with `edits`.
fn config_error(edits: &[&str]) -> String {
    let tmp = tempfile::tempdir().unwrap();
    write_config(tmp.path(), "a");
    let mut args = vec!["config", "a.toml"];
    for e in edits {
        args.extend(["--set", e]);
    }
    let out = laservs(tmp.path(), &args);
    assert!(!out.status.success(), "{edits:?} was accepted");
    stderr(&out)
}

#[test]
fn config_errors_suggest_the_key_and_say_numbers_in_words() {
    // A mistyped key, and a mistyped sweep key: the nearest accepted one is suggested.
    let e = config_error(&["sensor.pixel_nosie_px=1"]);
    assert!(e.contains("did you mean `pixel_noise_px`?"), "{e}");
    let tmp = tempfile::tempdir().unwrap();
    write_config(tmp.path(), "a");
    let out = laservs(tmp.path(), &["config", "a.toml", "--sweep", "sim.gian=1,2"]);
    let e = stderr(&out);
    assert!(
        e.contains("`sim.gian` is not a numeric key; did you mean `sim.gain`?"),
        "{e}"
    );
    // Nothing near: no suggestion.
    let e = config_error(&["sensor.zzz=1"]);
    assert!(
        e.contains("unknown field `zzz`") && !e.contains("did you mean"),
        "{e}"
    );
    // No Rust type names.
    let e = config_error(&["campaign.trials=-1"]);
    assert!(
        e.contains("a whole number from 0 to 4294967295") && !e.contains("u32"),
        "{e}"
    );
    // A constant out of its key's domain is said as the value it is.
    let e = config_error(&["perturb.focal_scale=-1.5"]);
    assert!(
        e.contains("`perturb.focal_scale`: is -1.5, outside (-1, ∞)"),
        "{e}"
    );
    assert!(!e.contains("can take values"), "{e}");
}

/// A printed settle cell as the summary gives it: the value to 4 places, or `> horizon`.
fn censored(q: &serde_json::Value) -> String {
    if q["beyond_horizon"] == true {
        "> horizon".into()
    } else {
        format!("{:.4}", q["value"].as_f64().unwrap())
    }
}

#[test]
fn the_printed_table_shows_settle_times_over_every_trial() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let config = common::small_rotation_sweep_file(dir);
    let args = [
        "run",
        config.to_str().unwrap(),
        "--out",
        "r",
        "--trials",
        "40",
        "--backend",
        "cpu",
        "--quiet",
    ];
    let printed = common::stdout_of_success(&laservs(dir, &args));
    let s = summary_of(&dir.join("r"));
    assert!(
        printed.contains("settle_p50_all_s")
            && printed.contains("counting as later than the horizon")
    );
    let mut beyond = 0;
    for (p, point) in s["points"].as_array().unwrap().iter().enumerate() {
        let block = printed.split("\n\n").nth(p).unwrap();
        for (law, c) in point["controllers"].as_object().unwrap() {
            let row = block
                .lines()
                .find(|l| l.split_whitespace().next() == Some(law))
                .unwrap();
            let all = &c["settle_all_trials"];
            let (p50, p99) = (censored(&all["p50"]), censored(&all["p99"]));
            assert!(
                row.contains(&format!("  {p50}  ")) && row.contains(&format!("  {p99}  ")),
                "{law} at {p}: {row} vs {all}"
            );
            beyond += usize::from(p99 == "> horizon");
            // Where trials failed, the converged-only p99 (which the table showed before) is
            // not what is printed.
            let converged_p99 = format!(
                "{:.4}",
                c["metrics"]["settle_time_s"]["p99"]
                    .as_f64()
                    .unwrap_or(f64::NAN)
            );
            if c["converged"] != c["n"] {
                assert!(
                    !row.contains(&converged_p99) || p99 == converged_p99,
                    "{row}"
                );
            }
        }
    }
    assert!(beyond > 0, "no law failed often enough to test > horizon");
}

#[test]
fn edits_reach_shards_their_merge_and_the_slurm_scripts() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write_drawn_config(dir, "d");
    let set = ["--set", "sensor.pixel_noise_px=0.9"];
    let ok = |args: &[&str]| common::stdout_of_success(&laservs(dir, args));
    ok(&[&["run", "d.toml", "--out", "whole", "--quiet"][..], &set].concat());
    for i in 0..2 {
        let shard = format!("{i}/2");
        let out = format!("s{i}");
        ok(&[
            &["run", "d.toml", "--shard", &shard, "--out", &out, "--quiet"][..],
            &set,
        ]
        .concat());
    }
    ok(&["merge", "merged", "s0", "s1"]);
    assert_eq!(csv_of(dir, "merged"), csv_of(dir, "whole"));
    assert_eq!(
        summary_of(&dir.join("merged"))["edits"],
        summary_of(&dir.join("whole"))["edits"]
    );
    // The job array's shards get the edits, quoted for the shell.
    ok(&[
        &["slurm", "d.toml", "--shards", "2", "--out", "cluster"][..],
        &set,
        &["--sweep", "sim.gain=5,10"],
    ]
    .concat());
    let script = std::fs::read_to_string(dir.join("cluster/slurm/run.sbatch")).unwrap();
    assert!(
        script.contains("--set 'sensor.pixel_noise_px=0.9' --sweep 'sim.gain=5,10'"),
        "{script}"
    );
}

#[test]
fn auto_says_what_it_chose_and_why_and_a_small_campaign_skips_a_software_adapter() {
    use laservs::internal::engine::Engine;
    use laservs::internal::gpu::device;
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write_config(dir, "a");
    // 6 trials x 6 laws: 36 runs, far below the threshold.
    let out = laservs(dir, &["run", "a.toml", "--out", "r"]);
    common::stdout_of_success(&out);
    let choice = Engine::auto_for(36);
    let first = stderr(&out).lines().next().unwrap_or_default().to_string();
    assert!(
        first.starts_with("backend: ") && first.contains(&choice.rule),
        "{first}"
    );
    let s = summary_of(&dir.join("r"));
    assert_eq!(s["backend_rule"], choice.rule.as_str());
    let hardware = device::adapters().iter().any(device::is_hardware);
    if !hardware {
        // No GPU here (CI's lavapipe, or nothing): the CPU reference, and the rule says why.
        assert_eq!(s["backend"], "cpu");
        assert!(
            choice.rule.contains("software adapter") || choice.rule.contains("no GPU adapter"),
            "{}",
            choice.rule
        );
    }
    // An explicit backend has no rule to record.
    common::stdout_of_success(&laservs(
        dir,
        &["run", "a.toml", "--out", "c", "--backend", "cpu", "--quiet"],
    ));
    assert!(summary_of(&dir.join("c")).get("backend_rule").is_none());
}

/// The rows of a report's table, the columns `drop` left out.
fn rows_without(dir: &Path, report: &str, drop: &str) -> Vec<Vec<(String, String)>> {
    csv_of(dir, report);
    common::csv_rows(&dir.join(format!("{report}.csv")))
        .into_iter()
        .map(|r| {
            let mut r: Vec<_> = r.into_iter().filter(|(k, _)| k != drop).collect();
            r.sort();
            r
        })
        .collect()
}

#[test]
fn per_camera_keys_take_a_value_per_camera_and_sweep_one_camera() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write_drawn_config(dir, "d");
    let run = |out: &str, edits: &[&str]| {
        let mut args = vec!["run", "d.toml", "--quiet", "--out", out];
        for e in edits {
            args.extend(["--set", e]);
        }
        laservs(dir, &args)
    };
    let ok = |out: &str, edits: &[&str]| common::stdout_of_success(&run(out, edits));
    ok("both", &["perturb.camera_rotation_deg=1.5"]);
    ok("same", &["perturb.camera_rotation_deg=[1.5, 1.5]"]);
    ok("first", &["perturb.camera_rotation_deg=[1.5, 0.0]"]);
    // One value for both cameras is a list of that value twice; camera 1 unrotated is not.
    assert_eq!(csv_of(dir, "same"), csv_of(dir, "both"));
    assert_ne!(csv_of(dir, "first"), csv_of(dir, "both"));
    // A distribution for one camera: only its column is drawn, within its range.
    ok(
        "drawn",
        &["perturb.camera_rotation_deg=[{ uniform = [1.0, 2.0] }, 0.0]"],
    );
    csv_of(dir, "drawn");
    let rows = common::csv_rows(&dir.join("drawn.csv"));
    assert!(!rows[0].contains_key("perturb.camera_rotation_deg[1]"));
    for r in &rows {
        let v: f64 = r["perturb.camera_rotation_deg[0]"].parse().unwrap();
        assert!((1.0..=2.0).contains(&v), "{v}");
    }

    // Sweeping camera 0's value to 1.5 over [0, 0] is the file with [1.5, 0.0]: the same rows
    // but for the sweep's column.
    let sweep = laservs(
        dir,
        &[
            "run",
            "d.toml",
            "--quiet",
            "--out",
            "swept",
            "--set",
            "perturb.camera_rotation_deg=[0.0, 0.0]",
            "--sweep",
            "perturb.camera_rotation_deg[0]=1.5",
        ],
    );
    common::stdout_of_success(&sweep);
    let column = "perturb.camera_rotation_deg[0]";
    let swept = common::csv_rows(&{
        csv_of(dir, "swept");
        dir.join("swept.csv")
    });
    assert!(swept.iter().all(|r| r[column] == "1.5"));
    assert!(!swept[0].contains_key("perturb.camera_rotation_deg[1]"));
    assert_eq!(
        rows_without(dir, "swept", column),
        rows_without(dir, "first", column)
    );

    // A list of the wrong length and a camera the rig lacks are refused, naming the key.
    let e = stderr(&run("x", &["perturb.camera_rotation_deg=[1.5]"]));
    assert!(
        e.contains("`perturb.camera_rotation_deg`") && e.contains("2 cameras"),
        "{e}"
    );
    let e = stderr(&laservs(
        dir,
        &["run", "d.toml", "--sweep", "perturb.focal_scale[2]=0.1"],
    ));
    assert!(
        e.contains("perturb.focal_scale[2]") && e.contains("camera 2"),
        "{e}"
    );
    let e = stderr(&laservs(
        dir,
        &["run", "d.toml", "--sweep", "sim.gain[0]=5"],
    ));
    assert!(e.contains("not one per camera"), "{e}");
}

/// The `laservs.conditions` metadata of a Parquet table.
fn table_conditions(path: &Path) -> serde_json::Value {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    let reader = SerializedFileReader::new(std::fs::File::open(path).unwrap()).unwrap();
    let kv = reader
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .unwrap();
    let text = kv
        .iter()
        .find(|k| k.key == "laservs.conditions")
        .and_then(|k| k.value.clone())
        .expect("no laservs.conditions in the table's metadata");
    serde_json::from_str(&text).unwrap()
}

#[test]
fn a_report_says_what_it_tested_in_its_summary_page_and_table() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write_drawn_config(dir, "d");
    common::stdout_of_success(&laservs(
        dir,
        &[
            "run",
            "d.toml",
            "--quiet",
            "--out",
            "out",
            "--set",
            "perturb.camera_rotation_deg={ uniform = [0.0, 2.0] }",
        ],
    ));
    let s = summary_of(&dir.join("out"));
    let keys: Vec<&str> = s.as_object().unwrap().keys().map(String::as_str).collect();
    assert!(
        keys.iter().position(|k| *k == "conditions") < keys.iter().position(|k| *k == "points"),
        "{keys:?}"
    );
    let find = |key: &str| {
        s["conditions"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["key"] == key)
            .cloned()
    };
    // The paper's rig: a plane; the file's fixed pixel noise, the --set distribution, the
    // cones; not the gain, which is at its default.
    assert_eq!(find("surface.kind").unwrap()["value"], "plane");
    let noise = find("sensor.pixel_noise_px").unwrap();
    assert_eq!(
        (&noise["how"], &noise["value"], &noise["label"]),
        (
            &serde_json::json!("fixed"),
            &serde_json::json!("0.3"),
            &serde_json::json!("pixel noise (px)")
        )
    );
    let rot = find("perturb.camera_rotation_deg").unwrap();
    assert_eq!(rot["how"], "drawn");
    assert_eq!(rot["value"], "uniform on [0, 2] (each camera)");
    assert_eq!(find("scenario.start_cone_deg").unwrap()["how"], "drawn");
    assert!(find("sim.gain").is_none());
    // The table carries the same, and the page opens with them.
    assert_eq!(
        table_conditions(&dir.join("out/trials.parquet")),
        s["conditions"]
    );
    let page = std::fs::read_to_string(dir.join("out/index.html")).unwrap();
    let at = page
        .find("<h2>Conditions</h2>")
        .expect("no conditions on the page");
    assert!(at < page.find("<h2>Verdict</h2>").unwrap());
    assert!(page.contains("<td>camera rotation error (deg)</td><td><code>perturb.camera_rotation_deg</code></td><td>drawn</td><td>uniform on [0, 2] (each camera)</td>"));
}

#[test]
fn conditioned_draws_are_reported_and_refused_below_the_floors() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write_drawn_config(dir, "d");
    // 6° cones on the paper's rig: every draw admitted, the beams within the cone.
    common::stdout_of_success(&laservs(dir, &["run", "d.toml", "--quiet", "--out", "ok"]));
    let s = summary_of(&dir.join("ok"));
    let c = &s["points"][0]["conditioned"];
    assert_eq!(c.as_array().unwrap().len(), 2, "{c}");
    assert_eq!(c[0]["key"], "scenario.start_cone_deg");
    assert_eq!(c[0]["beam"], "task.start");
    assert_eq!(
        (c[0]["acceptance"].as_f64(), c[0]["pilot_draws"].as_u64()),
        (Some(1.0), Some(4096))
    );
    let [lo, hi] = [0, 1].map(|i| c[0]["realised_deg"][i].as_f64().unwrap());
    assert!(0.0 <= lo && lo <= hi && hi <= 6.0, "{lo} {hi}");
    // The angles are those of the table's own beams: the widest start's z is cos(hi).
    let rows = common::csv_rows(&{
        csv_of(dir, "ok");
        dir.join("ok.csv")
    });
    let min_z = rows
        .iter()
        .map(|r| r["task.start.z"].parse::<f64>().unwrap())
        .fold(f64::INFINITY, f64::min);
    assert!(
        (min_z.acos().to_degrees() - hi).abs() < 1e-9,
        "{min_z} {hi}"
    );

    // An 80° start cone: the rig reaches a small part of it. Refused before any file is
    // written, naming the key, the figures and the way out.
    let out = laservs(
        dir,
        &[
            "run",
            "d.toml",
            "--out",
            "wide",
            "--set",
            "scenario.start_cone_deg=80",
        ],
    );
    assert!(!out.status.success());
    let e = stderr(&out);
    for needle in [
        "`scenario.start_cone_deg`",
        "80° from z_nom",
        "allow_conditioned = true",
        "pilot of 4096 trials",
    ] {
        assert!(e.contains(needle), "{needle} not in: {e}");
    }
    assert!(!dir.join("wide").exists());
    // Allowed: it runs, and says how conditioned the draws were.
    common::stdout_of_success(&laservs(
        dir,
        &[
            "run",
            "d.toml",
            "--quiet",
            "--out",
            "wide",
            "--set",
            "scenario.start_cone_deg=80",
            "--set",
            "campaign.allow_conditioned=true",
        ],
    ));
    let c = &summary_of(&dir.join("wide"))["points"][0]["conditioned"][0];
    let acceptance = c["acceptance"].as_f64().unwrap();
    assert!(acceptance > 0.0 && acceptance < 0.5, "{c}");
    assert!(c["pilot_widest_deg"].as_f64().unwrap() < 0.95 * 80.0, "{c}");
    assert!(c["realised_deg"][1].as_f64().unwrap() < 0.95 * 80.0, "{c}");
    let page = std::fs::read_to_string(dir.join("wide/index.html")).unwrap();
    assert!(page.contains("redrawn until the rig reaches them"));
    // `laservs config` says the pilot's figures and refuses as run does.
    let out = laservs(
        dir,
        &["config", "d.toml", "--set", "scenario.start_cone_deg=80"],
    );
    assert!(!out.status.success());
    let text = String::from_utf8_lossy(&out.stdout).into_owned() + &stderr(&out);
    assert!(
        text.contains("conditioned draws: `scenario.start_cone_deg` (point 0) admits"),
        "{text}"
    );
}

#[test]
fn a_verdict_separates_laws_tied_on_success_by_settle_time() {
    // The committed rotation sweep (tests/report.rs holds it current): at 0° every law
    // converges in all 100 trials, and epipolar settles later than the standard laws.
    let s = summary_of(&Path::new(env!("CARGO_MANIFEST_DIR")).join("reports/rotation_sweep"));
    let point = &s["points"][0];
    let rates: Vec<f64> = point["controllers"]
        .as_object()
        .unwrap()
        .values()
        .map(|c| c["success_rate"].as_f64().unwrap())
        .collect();
    assert!(rates.iter().all(|r| *r == 1.0), "{rates:?}");
    let v = &point["verdict"];
    let statement = v["statement"].as_str().unwrap();
    assert!(
        statement.contains("epipolar (100.0 %; +0.0 pp"),
        "{statement}"
    );
    assert!(statement.contains("settles later, p = "), "{statement}");
    let epipolar = v["ranking"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["law"] == "epipolar")
        .unwrap();
    assert_eq!(epipolar["separated_by"], "settle_time");
    assert!(epipolar["tie_p_holm"].as_f64().unwrap() < 0.05);
    assert_eq!(epipolar["group"], 1);
    assert!(epipolar["tier"].as_u64().unwrap() > 1);
}
