//! Campaigns: reproducible draws that reach the closed loop, zero perturbation equal to
//! `simulate`, replay equal to the table, statistics that separate the laws, and reports that
//! are never left looking complete when a run fails.

mod common;

use laservs::internal::campaign::summary::Precision;
use laservs::internal::campaign::{self, plan::Overrides, replay};
use laservs::internal::config::LoadedConfig;
use laservs::internal::model::Law;
use laservs::internal::simulate::simulate;
use serde_json::Value;
use std::collections::HashMap;
use std::path::Path;

/// The paper rig as a campaign with start and target drawn on 8° cones.
fn cone_campaign(extra: &str) -> String {
    let mut s = common::paper_with(&[
        ("start = [-0.12, 0.10, 1.0]\n", ""),
        ("target = [0.10, -0.08, 1.0]\n", ""),
    ]);
    s.push_str("\n[scenario]\nstart_cone_deg = 8\ntarget_cone_deg = 8\n\n[campaign]\nname = \"t\"\nseed = 11\ntrials = 40\n");
    s.push_str(extra);
    s
}

fn run(source: &str, dir: &Path) -> campaign::Report {
    common::run_campaign(source, "t.toml", dir)
}

/// The rows of a campaign's table (exported to CSV text when it is the Parquet one).
fn read_rows(table: &Path) -> Vec<HashMap<String, String>> {
    let path = if table.extension().is_some_and(|e| e == "parquet") {
        let csv = table.with_extension("exported.csv");
        laservs::internal::table::export_csv(table.parent().unwrap(), &csv).unwrap();
        csv
    } else {
        table.to_path_buf()
    };
    common::csv_rows(&path)
}

fn num(row: &HashMap<String, String>, key: &str) -> f64 {
    row[key]
        .parse()
        .unwrap_or_else(|_| panic!("{key} = {:?}", row[key]))
}

const METRICS: [&str; 6] = [
    "settle_time_s",
    "final_error_px",
    "final_error_mm",
    "straightness_px",
    "t90_s",
    "rate",
];

/// With every perturbation at zero, trial i of a campaign is `simulate` on its drawn start
/// and target.
#[test]
fn zero_perturbation_reproduces_simulate() {
    let dir = tempfile::tempdir().unwrap();
    let source = cone_campaign("");
    let report = run(&source, dir.path());
    let rows = read_rows(&report.table);
    assert_eq!(rows.len(), 40 * 6);
    for trial in [0usize, 7, 23] {
        let mine: Vec<_> = rows
            .iter()
            .filter(|r| r["trial"] == trial.to_string())
            .collect();
        let beam = |name: &str| {
            format!(
                "[{}, {}, {}]",
                mine[0][&format!("{name}.x")],
                mine[0][&format!("{name}.y")],
                mine[0][&format!("{name}.z")]
            )
        };
        let single = common::paper_with(&[
            (
                "start = [-0.12, 0.10, 1.0]",
                &format!("start = {}", beam("task.start")),
            ),
            (
                "target = [0.10, -0.08, 1.0]",
                &format!("target = {}", beam("task.target")),
            ),
        ]);
        let runs = simulate(&common::load(&single), 11, false).unwrap();
        for run in runs {
            let row = mine
                .iter()
                .find(|r| r["controller"] == run.law.name())
                .unwrap();
            assert_eq!(
                row["failure"],
                run.metrics.failure.name(),
                "trial {trial} {}",
                run.law
            );
            let values = [
                run.metrics.settle_time_s,
                run.metrics.final_error_px,
                run.metrics.final_error_mm,
                run.metrics.straightness_px,
                run.metrics.t90_s,
                run.metrics.rate,
            ];
            for (key, v) in METRICS.iter().zip(values) {
                match v {
                    None => assert_eq!(row[*key], "", "{key}"),
                    // The beam went through CSV text and back: exact round trip of f64.
                    Some(v) => assert_eq!(num(row, key), v, "trial {trial} {} {key}", run.law),
                }
            }
        }
    }
}

const PERTURBED: &str = "\n[perturb]\ncamera_rotation_deg = { uniform = [0.0, 30.0] }\ncamera_center_mm = { uniform = [0.0, 1.0] }\nfocal_scale = { normal = { std = 0.05, clamp = [-0.3, 0.3] } }\nprincipal_point_px = { uniform = [0.0, 10.0] }\nnormal_deg = { uniform = [0.0, 10.0] }\ndistance_scale = { uniform = [-0.2, 0.2] }\n";

#[test]
fn replay_matches_its_row_and_resolves_the_scenario() {
    let dir = tempfile::tempdir().unwrap();
    let source = cone_campaign(&format!(
        "{PERTURBED}\n[[sweep]]\nkey = \"sensor.pixel_noise_px\"\nvalues = [0.0, 1.0]\n"
    ));
    let report = run(&source, dir.path());
    let rows = read_rows(&report.table);
    let cfg = common::load(&source);
    for (point, trial, law) in [
        (0usize, 3u32, Law::Epipolar),
        (1, 17, Law::Trifocal),
        (1, 39, Law::Standard),
    ] {
        let row = rows
            .iter()
            .find(|r| {
                r["point"] == point.to_string()
                    && r["trial"] == trial.to_string()
                    && r["controller"] == law.name()
            })
            .unwrap();
        let r = replay::replay(&cfg, &report.plan, point, trial, law, None).unwrap();
        let doc = replay::to_json(&r, point, law);
        for (key, v) in doc["draws"].as_object().unwrap() {
            assert_eq!(num(row, key), v.as_f64().unwrap(), "{key}");
        }
        assert_eq!(doc["metrics"]["failure"], row["failure"].as_str());
        for key in METRICS {
            match doc["metrics"][key].as_f64() {
                None => assert_eq!(row[key], ""),
                Some(v) => assert_eq!(num(row, key), v, "{key}"),
            }
        }
        let sc = &doc["scenario"];
        for key in [
            "sim", "mirror", "sensor", "surface", "cameras", "estimate", "start", "target",
        ] {
            assert!(!sc[key].is_null(), "scenario.{key}");
        }
        assert_eq!(sc["sensor"]["pixel_noise_px"], [0.0, 1.0][point]);
        // The estimate is perturbed: its rotation differs from the truth by the drawn angle.
        let get = |m: &Value, r: usize, c: usize| m[r][c].as_f64().unwrap();
        let (t, e) = (&sc["cameras"][0]["R"], &sc["estimate"]["cameras"][0]["R"]);
        // trace(Rᵀ R̂) = 1 + 2 cos θ.
        let trace: f64 = (0..3)
            .map(|c| (0..3).map(|r| get(t, r, c) * get(e, r, c)).sum::<f64>())
            .sum();
        let angle = ((trace - 1.0) / 2.0).clamp(-1.0, 1.0).acos().to_degrees();
        let drawn = num(row, "perturb.camera_rotation_deg[0]");
        assert!((angle - drawn).abs() < 1e-6, "{angle} vs {drawn}");
        assert_eq!(doc["trajectory"].as_array().unwrap()[0]["k"], 0);
    }
}

#[test]
fn common_random_numbers_across_controllers_and_sweep_points() {
    let dir = tempfile::tempdir().unwrap();
    let source = cone_campaign(&format!(
        "{PERTURBED}\n[[sweep]]\nkey = \"perturb.normal_deg\"\nvalues = [0.0, 5.0]\n"
    ));
    let rows = read_rows(&run(&source, dir.path()).table);
    let draw_keys: Vec<&String> = rows[0]
        .keys()
        .filter(|k| k.starts_with("perturb.") || k.starts_with("task."))
        .collect();
    assert!(draw_keys.len() >= 15, "{draw_keys:?}");
    let first = |point: &str, trial: &str| {
        rows.iter()
            .find(|r| r["point"] == point && r["trial"] == trial)
            .unwrap()
    };
    for r in &rows {
        let same_point = first(&r["point"], &r["trial"]);
        let other_point = first(if r["point"] == "0" { "1" } else { "0" }, &r["trial"]);
        for k in &draw_keys {
            assert_eq!(r[*k], same_point[*k], "{k} differs between controllers");
            if *k != "perturb.normal_deg" {
                assert_eq!(r[*k], other_point[*k], "{k} differs between sweep points");
            }
        }
    }
}

/// The drawn perturbations reach the loop: a 30° rotation error changes the trajectory.
#[test]
fn perturbations_change_the_closed_loop() {
    let base = cone_campaign("\n[perturb]\ncamera_rotation_deg = 30.0\n");
    let exact = cone_campaign("");
    let (cfg_a, cfg_b) = (common::load(&base), common::load(&exact));
    let plan_a = campaign::plan::plan(&cfg_a, Path::new("a.toml"), &Overrides::default()).unwrap();
    let plan_b = campaign::plan::plan(&cfg_b, Path::new("b.toml"), &Overrides::default()).unwrap();
    for law in [Law::Alternate, Law::Epipolar, Law::Trifocal] {
        let a = replay::replay(&cfg_a, &plan_a, 0, 5, law, None).unwrap();
        let b = replay::replay(&cfg_b, &plan_b, 0, 5, law, None).unwrap();
        assert_eq!(a.scenario.start, b.scenario.start);
        assert_ne!(a.trajectory[50].z, b.trajectory[50].z, "{law}");
        assert_ne!(a.metrics.straightness_px, b.metrics.straightness_px);
    }
}

#[test]
fn robustness_config_separates_the_laws() {
    let dir = tempfile::tempdir().unwrap();
    let source = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/configs/robustness.toml"
    ))
    .unwrap();
    let cfg = LoadedConfig::parse(&source).unwrap();
    let over = Overrides {
        out: Some(dir.path().to_path_buf()),
        trials: Some(2000),
        ..Overrides::default()
    };
    let report = campaign::run(&cfg, Path::new("configs/robustness.toml"), &over, true).unwrap();
    let summary = report.summary.to_json();
    let point = &summary["points"][0];
    assert_eq!(point["controllers"]["trifocal"]["n"], 2000);
    let significant: Vec<String> = point["paired"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p["mcnemar_p"].as_f64().unwrap() < 0.01)
        .map(|p| format!("{} vs {}", p["a"], p["b"]))
        .collect();
    assert!(
        !significant.is_empty(),
        "no pair differs in success at p < 0.01"
    );
    // The verdict: standard and alternate identical, leading; the page opens with it.
    let verdict = report.summary.points[0].verdict.as_ref().unwrap();
    assert!(verdict.tested);
    assert!(
        verdict.statement.starts_with("standard ≡ alternate ("),
        "{}",
        verdict.statement
    );
    assert_eq!(verdict.ranking[0].group, verdict.ranking[1].group);
    let rates: Vec<f64> = verdict.ranking.iter().map(|r| r.success_rate).collect();
    assert!(rates.windows(2).all(|w| w[0] >= w[1]), "{rates:?}");
    let page = std::fs::read_to_string(dir.path().join("index.html")).unwrap();
    let verdict_at = page.find("<h2>Verdict</h2>").expect("a verdict section");
    assert!(verdict_at < page.find("<h2>Point 0").unwrap());
    assert!(page.contains(&verdict.statement.replace('>', "&gt;")));
    // Each law explained; a software adapter said to be one.
    for law in &report.summary.controllers {
        assert!(
            page.contains(&format!("<li><b>{law}</b>: {}", law.description())),
            "{law}"
        );
    }
    if let Some(a) = &report.summary.adapter {
        assert_eq!(
            a.device_type == laservs::internal::schema::summary::DeviceType::Cpu,
            page.contains("a software renderer on the CPU"),
            "{a:?}"
        );
    }
    // The perturbation classes all show up in the sensitivities.
    let sens = point["sensitivity"]["epipolar"].as_object().unwrap();
    for key in [
        "perturb.camera_rotation_deg[0]",
        "perturb.focal_scale[1]",
        "perturb.normal_deg",
        "perturb.distance_scale",
        "surface.radius",
    ] {
        assert!(sens.contains_key(key), "{key}");
    }
}

#[test]
fn config_without_campaign_runs_one_trial_per_controller() {
    let dir = tempfile::tempdir().unwrap();
    let report = run(&common::paper_source(), dir.path());
    let rows = read_rows(&report.table);
    assert_eq!(rows.len(), 6);
    let single = simulate(&common::load(&common::paper_source()), 0, false).unwrap();
    for (row, s) in rows.iter().zip(&single) {
        assert_eq!(row["controller"], s.law.name());
        assert_eq!(
            row["final_error_px"],
            s.metrics
                .final_error_px
                .map_or(String::new(), |v| v.to_string())
        );
    }
}

#[test]
fn cones_that_admit_nothing_are_an_error_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    // A tiny sphere far off-axis: no beam of the cone reaches it.
    let source = cone_campaign("").replace(
        "kind = \"plane\"\nnormal = [-0.29552020666133955, 0.0, 0.955336489125606]\ndistance = 28.66009467376818",
        "kind = \"sphere\"\ncenter = [20.0, 0.0, 30.0]\nradius = 1.0",
    );
    let over = Overrides {
        out: Some(dir.path().join("out")),
        ..Overrides::default()
    };
    let err = |source: &str| {
        campaign::run(&common::load(source), Path::new("t.toml"), &over, true)
            .err()
            .unwrap()
            .to_string()
    };
    // The pilot of the conditioned draws finds that the cone admits nothing.
    let e = err(&source);
    assert!(
        e.contains("`scenario.start_cone_deg`: admits 0.00 % of its draws")
            && e.contains("0 of 4096000 draws admitted"),
        "{e}"
    );
    assert!(!dir.path().join("out").exists(), "work was done");
    // Allowed to be conditioned, the first trial's loop finds no admissible beam.
    let allowed = source.replace("[campaign]\n", "[campaign]\nallow_conditioned = true\n");
    let e = err(&allowed);
    assert!(
        e.contains("scenario.start_cone_deg") && e.contains("no admissible task.start"),
        "{e}"
    );
    assert!(!dir.path().join("out").exists(), "work was done");
}

#[test]
fn bad_distributions_and_sweeps_are_rejected() {
    let cases = [
        (
            "\n[perturb]\nfocal_scale = { normal = { std = 0.5 } }\n",
            "perturb.focal_scale",
            "clamp",
        ),
        (
            "\n[[sweep]]\nkey = \"sim.gian\"\nvalues = [1.0]\n",
            "sweep[0].key",
            "not a numeric key",
        ),
        (
            "\n[[sweep]]\nkey = \"sensor.latency_frames\"\nvalues = [1.5]\n",
            "sweep[0].values",
            "integers",
        ),
        (
            "\n[[sweep]]\nkey = \"sim.gain\"\nvalues = [10.0, -1.0]\n",
            "sweep[0].values",
            "outside",
        ),
    ];
    for (extra, key, words) in cases {
        // A sweep key outside the registry is refused as the config is read; the rest when
        // the plan is made: either way before any trial.
        let err = match laservs::LoadedConfig::parse(&cone_campaign(extra)) {
            Err(e) => e.to_string(),
            Ok(cfg) => campaign::plan::plan(&cfg, Path::new("t.toml"), &Overrides::default())
                .err()
                .unwrap()
                .to_string(),
        };
        assert!(err.contains(key) && err.contains(words), "{err}");
        assert!(err.contains("line "), "{err}");
    }
    // A normal's draws end at mean ± 8.652 std: 10 ± 8.652 stays positive, 10 ± 17.3 does not.
    let accepted = common::load(&cone_campaign("").replace(
        "gain = 10.0",
        "gain = { normal = { mean = 10.0, std = 1.0 } }",
    ));
    assert!(campaign::plan::plan(&accepted, Path::new("t.toml"), &Overrides::default()).is_ok());
    let gain = common::load(&cone_campaign("").replace(
        "gain = 10.0",
        "gain = { normal = { mean = 10.0, std = 2.0 } }",
    ));
    let err = campaign::plan::plan(&gain, Path::new("t.toml"), &Overrides::default())
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("sim.gain") && err.contains("(0, ∞)"), "{err}");
    // One MCAP topic per recorded (point, trial, controller): at most 65 535.
    let record = common::load(
        &cone_campaign("").replace("trials = 40\n", "trials = 100000\nrecord = 20000\n"),
    );
    let err = campaign::plan::plan(&record, Path::new("t.toml"), &Overrides::default())
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.contains("campaign.record") && err.contains("65535") && err.contains("line "),
        "{err}"
    );
}

/// A run that fails while writing leaves no summary, page or recording (not even an earlier
/// one) and no temporary file.
#[test]
fn failed_run_leaves_no_report_that_looks_complete() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir_all(out.join("trials.csv")).unwrap();
    std::fs::write(out.join("trials.csv").join("x"), "blocks the rename").unwrap();
    std::fs::write(out.join("summary.json"), "{\"from\": \"an earlier run\"}").unwrap();
    std::fs::write(out.join("index.html"), "an earlier run").unwrap();
    std::fs::write(out.join("trajectories.mcap"), "an earlier run").unwrap();
    let cfg = common::load(&cone_campaign(""));
    // The earlier "report" is no campaign's: replacing it takes --force.
    let over = Overrides {
        out: Some(out.clone()),
        force: true,
        ..Overrides::default()
    };
    assert!(campaign::run(&cfg, Path::new("t.toml"), &over, true).is_err());
    let mut left: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    // What blocked the rename, and the directory's lock file: no temporary, no earlier report.
    assert_eq!(left, [".laservs.lock", "trials.csv"], "{left:?}");
}

/// Standard and alternate are one law under every estimate (docs/model.md, "Corrections"):
/// the summary says they are identical on every trial (their metrics differ by rounding only,
/// 7e-15 relative in one metric of one trial), and no other pair is. One value of alternate's
/// changed in the table by 1e-6 relative makes them differ. Holm's adjusted
/// p-values are at least the raw ones, at most 1, and the smallest is m times its raw p.
#[test]
fn identical_laws_are_detected_and_p_values_adjusted() {
    let dir = tempfile::tempdir().unwrap();
    let source = cone_campaign("table = \"csv\"\n");
    let report = run(&source, dir.path());
    let paired = &report.summary.points[0].paired;
    let laws = &report.summary.controllers;
    assert!(laws.contains(&Law::Standard) && laws.contains(&Law::Alternate));
    for q in paired {
        let pair = [q.a, q.b];
        let expected = pair.contains(&Law::Standard) && pair.contains(&Law::Alternate);
        assert_eq!(q.identical, expected, "{pair:?}");
    }
    let m = paired.len() as f64;
    for q in paired {
        assert!(q.mcnemar_p_holm >= q.mcnemar_p && q.mcnemar_p_holm <= 1.0);
    }
    let smallest = paired
        .iter()
        .min_by(|x, y| x.mcnemar_p.total_cmp(&y.mcnemar_p))
        .unwrap();
    assert_eq!(smallest.mcnemar_p_holm, (m * smallest.mcnemar_p).min(1.0));

    // Alternate's final error in trial 7, changed by 1e-6 relative.
    let table = dir.path().join("trials.csv");
    let text = std::fs::read_to_string(&table).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let column = header.iter().position(|h| *h == "final_error_px").unwrap();
    let mut changed = false;
    let edited: Vec<String> = text
        .lines()
        .map(|line| {
            let mut cells: Vec<String> = line.split(',').map(str::to_string).collect();
            if !changed && cells[1] == "7" && cells[2] == "alternate" {
                let v: f64 = cells[column].parse().unwrap();
                cells[column] = format!("{}", v * (1.0 + 1e-6));
                changed = true;
            }
            cells.join(",")
        })
        .collect();
    assert!(changed);
    std::fs::write(&table, edited.join("\n") + "\n").unwrap();
    let (plan, _) = campaign::prepare(
        &common::load(&source),
        Path::new("t.toml"),
        &Overrides {
            out: Some(dir.path().to_path_buf()),
            ..Overrides::default()
        },
    )
    .unwrap();
    let (points, _, _) = campaign::summarize_table(dir.path(), &plan, Precision::F64).unwrap();
    assert!(points[0].paired.iter().all(|q| !q.identical));
}

/// Settle times over all trials: a law that always fails settles "beyond the horizon"; where
/// every trial converged they are the converged-only quantiles; and the median over all trials
/// is computed here from the table's rows (the unsettled counted last).
#[test]
fn settle_times_over_all_trials_count_the_unsettled() {
    let dir = tempfile::tempdir().unwrap();
    let report = run(&cone_campaign("table = \"csv\"\n"), dir.path());
    let point = &report.summary.points[0];
    let rows = read_rows(&dir.path().join("trials.csv"));
    for (law, c) in &point.controllers {
        let all = c.settle_all_trials.as_ref().expect("a regulation task");
        assert_eq!(all.n, c.n);
        assert_eq!(all.settled, c.converged);
        let converged_p50 = c.metrics[&laservs::internal::model::Metric::SettleTimeS]
            .as_ref()
            .map(|m| m.p50);
        if c.converged == c.n {
            assert_eq!(all.p50.value, converged_p50, "{law}");
        }
        if c.converged == 0 {
            assert!(all.p50.beyond_horizon && all.p90.beyond_horizon, "{law}");
        }
        // The median of n values, unsettled last, by hand (n = 40: the mean of the 20th and
        // 21st).
        let mut times: Vec<f64> = rows
            .iter()
            .filter(|r| r["controller"] == law.name())
            .map(|r| {
                if r["converged"] == "true" {
                    num(r, "settle_time_s")
                } else {
                    f64::INFINITY
                }
            })
            .collect();
        times.sort_by(f64::total_cmp);
        assert_eq!(times.len(), 40);
        let median = (times[19] + times[20]) / 2.0;
        if median.is_finite() {
            assert!((all.p50.value.unwrap() - median).abs() < 1e-12, "{law}");
        } else {
            assert!(all.p50.beyond_horizon, "{law}");
        }
    }
    // Trifocal-printed never converges: its settle times are all beyond the horizon.
    assert!(point.controllers[&Law::TrifocalPrinted].converged == 0);
}

/// With exact calibration and no noise the image error decays as exp(-λ t) (docs/model.md), so
/// over a 0.2 s horizon every trial ends unconverged with a tail rate near λ. At λ = 10 /s the
/// tolerance is then a fraction of a second away, far within ten horizons (2 s): all slow. At
/// λ = 0.5 /s it is ln(e_N / 0.5) / 0.5 > 10 s away: all stalled. The split is also recounted
/// from the table's rows by its definition.
#[test]
fn tail_rates_tell_slow_from_stalled() {
    for (gain, slow) in [(10.0, true), (0.5, false)] {
        let dir = tempfile::tempdir().unwrap();
        let source = cone_campaign("table = \"csv\"\n")
            .replacen("steps = 1000", "steps = 200", 1)
            .replacen("gain = 10.0", &format!("gain = {gain}"), 1);
        let report = run(&source, dir.path());
        let rows = read_rows(&dir.path().join("trials.csv"));
        for (law, c) in &report.summary.points[0].controllers {
            if c.failures
                .get(&laservs::internal::model::Failure::NotConverged)
                != Some(&c.n)
            {
                continue; // a law that fails otherwise (trifocal-printed) is not the point here
            }
            let split = c.not_converged_split.expect("a split");
            let mut by_hand = (0, 0);
            for r in rows.iter().filter(|r| r["controller"] == law.name()) {
                let rate = num(r, "tail_rate_per_s");
                let e = num(r, "final_error_px");
                if matches!(law, Law::Standard | Law::Alternate | Law::Epipolar) {
                    assert!(
                        (rate - gain).abs() < 0.1 * gain,
                        "{law}: tail rate {rate} at λ = {gain}"
                    );
                }
                if rate > 0.0 && (e / 0.5).ln() / rate <= 10.0 * 0.2 {
                    by_hand.0 += 1;
                } else {
                    by_hand.1 += 1;
                }
            }
            assert_eq!((split.slow, split.stalled), by_hand, "{law}");
            if matches!(law, Law::Standard | Law::Alternate | Law::Epipolar) {
                let want = if slow { (40, 0) } else { (0, 40) };
                assert_eq!((split.slow, split.stalled), want, "{law} at λ = {gain}");
            }
        }
        // Not vacuous: the ideal laws all ran to the horizon unconverged.
        for law in [Law::Standard, Law::Alternate, Law::Epipolar] {
            let c = &report.summary.points[0].controllers[&law];
            assert_eq!(
                c.failures
                    .get(&laservs::internal::model::Failure::NotConverged),
                Some(&40),
                "{law}"
            );
        }
    }
}
