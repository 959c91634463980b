//! Rare failures (`[rare]`, docs/rare.md) on the simulator: the performance value is above 1
//! exactly when a trial fails, on both backends alike; subset simulation and importance
//! sampling agree with a million crude trials at p ≈ 1e-3 (a z-test on ln p) for fewer
//! trials; the CPU and GPU estimates agree; shards split the (point, law) pairs and merge to
//! the unsharded estimates exactly. The estimators themselves are tested against exact answers
//! in `src/stats/subset.rs` and `src/stats/importance.rs`.

mod common;

use common::harness;
use laservs::internal::campaign;
use laservs::internal::config::Backend;
use laservs::internal::engine::Engine;
use laservs::internal::model::{Law, Metric};
use laservs::internal::scenario::Scenario;
use serde_json::Value;
use std::path::Path;

/// configs/rare.toml made cheap: a 20° rotation error (p ≈ 1e-3) and steps of 10 ms.
fn cheap_rare(trials: u32, rare: &str) -> String {
    let source = std::fs::read_to_string("configs/rare.toml").unwrap();
    let (head, _) = source.split_once("\n[rare]\n").unwrap();
    head.replace("std = 13.0, clamp", "std = 20.0, clamp")
        .replace("dt = 0.002\nsteps = 500", "dt = 0.01\nsteps = 100")
        .replace("trials = 10000", &format!("trials = {trials}"))
        .replace(
            "controllers = [\"standard\", \"alternate\", \"standard-desired\", \"standard-mean\"]",
            "controllers = [\"standard\"]",
        )
        + "\n[rare]\n"
        + rare
}

/// (p, ln p's standard deviation) of a point's law in a summary.
fn rare_of(summary: &Value, point: usize, law: &str) -> (f64, f64, u64) {
    let r = &summary["points"][point]["rare"]["controllers"][law];
    let cov = r["cov"].as_f64().expect("an estimate with a CoV");
    (
        r["p"].as_f64().unwrap(),
        (1.0 + cov * cov).ln().sqrt(),
        r["trials"].as_u64().unwrap(),
    )
}

fn summary(dir: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap()
}

/// Runs `source` (written as `dir/NAME.toml`) into `dir/NAME` with `args`.
fn run(dir: &Path, name: &str, source: &str, args: &[&str]) -> Value {
    std::fs::write(dir.join(format!("{name}.toml")), source).unwrap();
    let config = format!("{name}.toml");
    let mut all = vec!["run", config.as_str(), "--out", name, "--record", "0"];
    all.extend(args);
    common::laservs_in(dir, &all);
    summary(&dir.join(name))
}

/// Trials of configs/check.toml (every surface, noise, latency, every class of calibration
/// error, failures of every kind) that compute their performance value.
fn scenarios(trials: u32) -> (Vec<Scenario>, Vec<Law>) {
    let source = std::fs::read_to_string("configs/check.toml").unwrap();
    let cfg = common::load(&source);
    let over = campaign::plan::Overrides {
        trials: Some(trials),
        ..Default::default()
    };
    let plan = campaign::plan::plan(&cfg, Path::new("configs/check.toml"), &over).unwrap();
    let prep = campaign::run::Preparer::new(&cfg, &plan).unwrap();
    let scenarios = (0..trials)
        .map(|t| {
            let mut sc = prep.scenario(0, t).unwrap();
            sc.sim.performance = true;
            sc
        })
        .collect();
    (scenarios, plan.controllers.clone())
}

/// Every trial's performance value is defined, and above 1 exactly when it failed.
fn check_exceeds_one_when_failed(engine: &Engine, scenarios: &[Scenario], laws: &[Law]) {
    let metrics = engine.run(scenarios, laws).unwrap();
    let mut failed = 0;
    for (t, per_law) in metrics.iter().enumerate() {
        for (m, law) in per_law.iter().zip(laws) {
            let g = m.get(Metric::Performance).expect("performance computed");
            assert_eq!(
                g > 1.0,
                !m.converged,
                "trial {t} {law} ({}): performance {g}",
                m.failure
            );
            failed += usize::from(!m.converged);
        }
    }
    // The check campaign fails in several ways: the test covers them.
    assert!(failed > 20, "only {failed} failures");
}

fn the_performance_value_exceeds_one_exactly_when_a_trial_fails() {
    let (scenarios, laws) = scenarios(2000);
    check_exceeds_one_when_failed(&Engine::Cpu, &scenarios, &laws);
    // A trial that does not ask for it has none: the table's campaigns are as before.
    let mut plain = scenarios[0].clone();
    plain.sim.performance = false;
    let m = Engine::Cpu.run(&[plain], &laws).unwrap();
    assert_eq!(m[0][0].get(Metric::Performance), None);
}

/// The GPU's performance values: above 1 exactly when failed, and the CPU's within the f32
/// loop's rounding where both backends agree on the outcome; a tolerance off by 1 % on the
/// GPU's side is caught.
fn the_gpu_computes_the_same_performance_value() {
    let (scenarios, laws) = scenarios(2000);
    let gpu = Engine::select(Backend::Gpu).unwrap();
    check_exceeds_one_when_failed(&gpu, &scenarios, &laws);
    let cpu = Engine::Cpu.run(&scenarios, &laws).unwrap();
    let close = |gpu_scenarios: &[Scenario]| {
        let g = gpu.run(gpu_scenarios, &laws).unwrap();
        let (mut agree, mut within) = (0usize, 0usize);
        for (c, g) in cpu.iter().flatten().zip(g.iter().flatten()) {
            if c.converged == g.converged {
                agree += 1;
                let (a, b) = (
                    c.get(Metric::Performance).unwrap(),
                    g.get(Metric::Performance).unwrap(),
                );
                // About ten settle steps of configs/check.toml's 1000, or 1e-3 relative.
                within += usize::from((a - b).abs() <= 0.011 + 1e-3 * a.abs());
            }
        }
        (agree, within)
    };
    let (agree, within) = close(&scenarios);
    let n = scenarios.len() * laws.len();
    assert!(agree as f64 >= 0.995 * n as f64, "{agree} of {n} agree");
    assert!(
        within as f64 >= 0.99 * agree as f64,
        "{within} of {agree} close"
    );
    let off: Vec<Scenario> = scenarios
        .iter()
        .map(|s| {
            let mut s = s.clone();
            s.sim.tolerance_px *= 1.01;
            s
        })
        .collect();
    let (agree_off, within_off) = close(&off);
    assert!(
        (within_off as f64) < 0.99 * agree_off as f64,
        "a 1 % tolerance error was not caught: {within_off} of {agree_off} close"
    );
}

/// ln p̂ of two estimates agree: |z| ≤ 3.
fn agree(a: (f64, f64), b: (f64, f64)) -> f64 {
    let z = (a.0.ln() - b.0.ln()) / (a.1 * a.1 + b.1 * b.1).sqrt();
    assert!(z.abs() <= 3.0, "z = {z}: {a:?} against {b:?}");
    z
}

/// A million crude trials of the cheap config against subset simulation and importance
/// sampling in the same campaign.
fn the_estimates_agree_with_a_million_crude_trials() {
    let dir = tempfile::tempdir().unwrap();
    let n = 1_000_000u32;
    let rare = "per_level = 2000\ntarget_cov = 0.1\nmax_trials = 200000\n";
    let s = run(
        dir.path(),
        "crude",
        &cheap_rare(n, rare),
        &["--backend", "cpu"],
    );
    let c = &s["points"][0]["controllers"]["standard"];
    let failed = n as f64 - c["converged"].as_f64().unwrap();
    let p_crude = failed / f64::from(n);
    let cov_crude = ((1.0 - p_crude) / failed).sqrt();
    assert!((3e-4..3e-3).contains(&p_crude), "p = {p_crude}");
    let crude = (p_crude, (1.0 + cov_crude * cov_crude).ln().sqrt());
    let (p, sd, trials) = rare_of(&s, 0, "standard");
    let z = agree((p, sd), crude);
    // Crude Monte Carlo's trials for the subset estimate's CoV: (1 - p) / (p CoV²).
    let cov = ((sd * sd).exp() - 1.0).sqrt();
    let crude_equal = (1.0 - p) / (p * cov * cov);
    eprintln!(
        "crude {failed}/{n} = {p_crude:.3e}; subset {p:.3e} (CoV {cov:.3}, z = {z:.2}) from {trials} trials, crude needs {crude_equal:.0} for that CoV ({:.1}x)",
        crude_equal / trials as f64
    );
    assert!(crude_equal > 2.0 * trials as f64);
    let is = run(
        dir.path(),
        "importance",
        &cheap_rare(10, &format!("method = \"importance\"\n{rare}")),
        &["--backend", "cpu"],
    );
    let (p_is, sd_is, _) = rare_of(&is, 0, "standard");
    agree((p_is, sd_is), crude);
}

/// The same estimate on the CPU reference and on the GPU, within their intervals.
fn the_cpu_and_the_gpu_estimates_agree() {
    let dir = tempfile::tempdir().unwrap();
    let source = cheap_rare(10, "per_level = 2000\ntarget_cov = 0.15\n");
    let cpu = run(dir.path(), "cpu", &source, &["--backend", "cpu"]);
    let gpu = run(dir.path(), "gpu", &source, &["--backend", "gpu"]);
    let (a, b) = (rare_of(&cpu, 0, "standard"), rare_of(&gpu, 0, "standard"));
    agree((a.0, a.1), (b.0, b.1));
}

/// Two shards estimate their share of four (point, law) pairs; merged, the summary's
/// estimates are the unsharded run's, number for number.
fn shards_merge_to_the_unsharded_estimates() {
    let dir = tempfile::tempdir().unwrap();
    let source = cheap_rare(20, "per_level = 500\nmax_trials = 1000\n").replace(
        "controllers = [\"standard\"]",
        "controllers = [\"standard\", \"standard-mean\"]",
    ) + "[[sweep]]\nkey = \"perturb.focal_scale\"\nvalues = [0.0, 0.1]\n";
    let whole = run(dir.path(), "whole", &source, &["--backend", "cpu"]);
    for i in 0..2 {
        let shard = format!("{i}/2");
        let out = format!("shard{i}");
        std::fs::write(dir.path().join("s.toml"), &source).unwrap();
        common::laservs_in(
            dir.path(),
            &[
                "run",
                "s.toml",
                "--shard",
                &shard,
                "--out",
                &out,
                "--record",
                "0",
                "--backend",
                "cpu",
            ],
        );
    }
    common::laservs_in(dir.path(), &["merge", "merged", "shard0", "shard1"]);
    let merged = summary(&dir.path().join("merged"));
    for p in 0..2 {
        let (w, m) = (&whole["points"][p]["rare"], &merged["points"][p]["rare"]);
        assert!(w["controllers"]["standard"]["p"].as_f64().unwrap() > 0.0);
        assert_eq!(w, m, "point {p}");
    }
}

/// Settings the estimators cannot work with are refused before any trial, naming the key.
fn bad_settings_are_refused_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    for (rare, key) in [
        ("p0 = 0.7\n", "rare.p0"),
        ("per_level = 50\n", "rare.per_level"),
        ("per_level = 4000000000\n", "rare.per_level"),
        ("target_cov = 0.0\n", "rare.target_cov"),
        ("max_levels = 0\n", "rare.max_levels"),
        ("method = \"splitting\"\n", "method"),
    ] {
        std::fs::write(dir.path().join("bad.toml"), cheap_rare(10, rare)).unwrap();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_laservs"))
            .args(["run", "bad.toml", "--out", "bad"])
            .current_dir(dir.path())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(key), "{rare}: {err}");
        assert!(!dir.path().join("bad").exists(), "{rare}: wrote a report");
    }
}

fn main() -> std::process::ExitCode {
    harness::prepare();
    let gpu = common::gpu_need();
    let mut tests = tests![
        the_performance_value_exceeds_one_exactly_when_a_trial_fails,
        the_estimates_agree_with_a_million_crude_trials,
        shards_merge_to_the_unsharded_estimates,
        bad_settings_are_refused_naming_the_key
    ];
    tests.extend(
        tests![
            the_gpu_computes_the_same_performance_value,
            the_cpu_and_the_gpu_estimates_agree
        ]
        .into_iter()
        .map(|t| t.needs(&gpu)),
    );
    harness::run(tests)
}
