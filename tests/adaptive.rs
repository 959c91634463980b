//! Adaptive sample size (`[campaign] until`): the campaign stops at the first block count where
//! every Wilson half-width meets the target (recomputed here from the fixed campaign's table by
//! the Wilson formula), its table and statistics are the fixed-size campaign's of that many
//! trials, it says why it stopped, and a bad rule is refused naming the key before any work.

mod common;

use laservs::internal::campaign::{self, adaptive::Reason, plan::Overrides};
use laservs::internal::config::{Backend, LoadedConfig};
use serde_json::Value;
use std::path::Path;

/// The rotation sweep (five points, four laws) at 300 steps.
fn sweep() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/configs/rotation_sweep.toml"
    ))
    .unwrap()
    .replacen("steps = 1000", "steps = 300", 1)
}

fn adaptive(rule: &str) -> String {
    sweep().replacen("trials = 500", &format!("until = {{ {rule} }}"), 1)
}

fn run(source: &str, out: &Path, trials: Option<u32>) -> anyhow::Result<campaign::Report> {
    let cfg = LoadedConfig::parse(source).unwrap();
    let over = Overrides {
        out: Some(out.to_path_buf()),
        trials,
        backend: Some(Backend::Cpu),
        table: Some(laservs::internal::table::Format::Csv),
        ..Default::default()
    };
    campaign::run(&cfg, Path::new("t.toml"), &over, true)
}

/// The Wilson score interval's half-width, written out (Wilson 1927).
fn wilson_halfwidth(k: u64, n: u64) -> f64 {
    let (z, n, p) = (1.959963984540054f64, n as f64, k as f64 / n as f64);
    z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / (1.0 + z * z / n)
}

#[test]
fn stops_at_the_first_block_that_meets_the_target_and_equals_the_fixed_campaign() {
    let dir = tempfile::tempdir().unwrap();
    let (target, block) = (0.06, 40u32);
    let report = run(
        &adaptive(&format!(
            "success_ci_halfwidth = {target}, max_trials = 2000, block = {block}"
        )),
        &dir.path().join("adaptive"),
        None,
    )
    .unwrap();
    let stopped = report.summary.until.clone().expect("an adaptive summary");
    assert_eq!(stopped.reason, Reason::TargetMet);
    let n = stopped.trials;
    assert_eq!(report.summary.trials, n);
    assert_eq!(n % block, 0);
    assert!(
        n > block,
        "stopped at the first block: the test would prove little"
    );

    // The fixed campaign of n trials, in blocks of row groups alike.
    let fixed_source = sweep().replacen(
        "trials = 500",
        &format!("trials = {n}\nrow_group_trials = {block}"),
        1,
    );
    let fixed = run(&fixed_source, &dir.path().join("fixed"), None).unwrap();
    let table = |d: &str| std::fs::read(dir.path().join(d).join("trials.csv")).unwrap();
    assert!(table("adaptive") == table("fixed"), "the tables differ");
    let points = |r: &campaign::Report| serde_json::to_value(&r.summary.points).unwrap();
    assert_eq!(points(&report), points(&fixed));

    // By hand, from the fixed table: the widest half-width over points and laws after each
    // block, the first at or below the target being n.
    let mut rows = csv::Reader::from_path(dir.path().join("fixed/trials.csv")).unwrap();
    let header = rows.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (point, trial, law, failure) = (
        col("point"),
        col("trial"),
        col("controller"),
        col("failure"),
    );
    let records: Vec<csv::StringRecord> = rows.records().map(|r| r.unwrap()).collect();
    let widest = |m: u32| -> f64 {
        let mut counts: std::collections::HashMap<(String, String), (u64, u64)> =
            Default::default();
        for r in records
            .iter()
            .filter(|r| r[trial].parse::<u32>().unwrap() < m)
        {
            let e = counts
                .entry((r[point].to_string(), r[law].to_string()))
                .or_default();
            e.0 += u64::from(&r[failure] == "none");
            e.1 += 1;
        }
        counts
            .values()
            .map(|&(k, n)| wilson_halfwidth(k, n))
            .fold(0.0, f64::max)
    };
    for m in (block..n).step_by(block as usize) {
        assert!(
            widest(m) > target,
            "the target was met at {m} trials already"
        );
    }
    assert!((widest(n) - stopped.widest.value).abs() < 1e-12);
    assert!(widest(n) <= target);
    assert_eq!(stopped.rounds, n / block);
    // The page says it.
    let page = std::fs::read_to_string(dir.path().join("adaptive/index.html")).unwrap();
    assert!(
        page.contains("adaptive"),
        "the page does not say the campaign was adaptive"
    );
}

#[test]
fn max_trials_ends_a_campaign_whose_target_is_out_of_reach() {
    let dir = tempfile::tempdir().unwrap();
    let report = run(
        &adaptive("success_ci_halfwidth = 0.001, max_trials = 90, block = 40"),
        dir.path(),
        None,
    )
    .unwrap();
    let stopped = report.summary.until.unwrap();
    assert_eq!(
        (stopped.reason, stopped.trials, stopped.rounds),
        (Reason::MaxTrials, 90, 3)
    );
    let summary: Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["until"]["reason"], "max_trials");
    assert_eq!(summary["points"][0]["controllers"]["standard"]["n"], 90);
}

#[test]
fn bad_rules_are_refused_before_any_work() {
    let ok = "success_ci_halfwidth = 0.01, max_trials = 100, block = 10";
    let cases = [
        (
            adaptive("success_ci_halfwidth = 0.6, max_trials = 100, block = 10"),
            None,
            "success_ci_halfwidth must be in (0, 0.5)",
        ),
        (
            adaptive("success_ci_halfwidth = 0.01, max_trials = 100, block = 0"),
            None,
            "1 <= block <= max_trials",
        ),
        (
            adaptive("success_ci_halfwidth = 0.01, max_trials = 5, block = 10"),
            None,
            "1 <= block <= max_trials",
        ),
        (adaptive(ok), Some(50), "--trials would contradict it"),
        (
            adaptive(ok).replacen(
                "backend = \"auto\"",
                "backend = \"auto\"\nrow_group_trials = 7",
                1,
            ),
            None,
            "row groups are its blocks",
        ),
        (
            adaptive("sobol_ci_width = 0.1, max_trials = 100, block = 10"),
            None,
            "sobol_ci_width needs a Saltelli design",
        ),
        (
            adaptive(
                "success_ci_halfwidth = 0.01, sobol_ci_width = 0.1, max_trials = 100, block = 10",
            ),
            None,
            "needs one rule",
        ),
        (
            adaptive("max_trials = 100, block = 10"),
            None,
            "needs one rule",
        ),
    ];
    for (source, trials, words) in cases {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let err = run(&source, &out, trials)
            .err()
            .unwrap_or_else(|| panic!("accepted: {words}"))
            .to_string();
        assert!(err.contains(words) && err.contains("campaign."), "{err}");
        assert!(!out.exists(), "{words}: work was done");
    }
    // An unknown field of the rule is named.
    let source = adaptive("success_ci_halfwidth = 0.01, max_trials = 100, block = 10, sobol = 1");
    let Err(e) = LoadedConfig::parse(&source) else {
        panic!("an unknown field was accepted")
    };
    assert!(e.to_string().contains("sobol"), "{e}");
}

/// The widest 95 % interval of any settle-time Sobol' index in a summary.
fn widest_settle_interval(summary: &laservs::internal::campaign::summary::Summary) -> f64 {
    let mut widest: f64 = 0.0;
    for p in &summary.points {
        for o in p.sobol.as_ref().expect("indices").controllers.values() {
            for e in &o.settle_time_s.indices {
                for ci in [e.index.first_ci95, e.index.total_ci95] {
                    widest = widest.max(ci[1] - ci[0]);
                }
            }
        }
    }
    widest
}

/// A Saltelli design with OpenTURNS' rule: blocks of base samples until every settle-time
/// index's interval is at most 0.8 wide. Its table and indices are the fixed design's of that
/// many base samples, the interval it stopped on is the summary's widest, and one block fewer
/// had a wider one.
#[test]
fn a_saltelli_design_stops_when_its_indices_are_narrow_enough() {
    let sobol = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/sobol.toml"))
        .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let (width, block) = (0.8, 50u32);
    let source = sobol.replacen(
        "trials = 2000",
        &format!("until = {{ sobol_ci_width = {width}, max_trials = 400, block = {block} }}"),
        1,
    );
    let report = run(&source, &dir.path().join("adaptive"), None).unwrap();
    let stopped = report.summary.until.clone().unwrap();
    assert_eq!(stopped.reason, Reason::TargetMet);
    let n = stopped.trials;
    assert!(
        stopped.rounds >= 2 && n == stopped.rounds * block,
        "{stopped:?}"
    );
    let design = report.summary.sobol.clone().unwrap();
    assert_eq!((design.base_samples, report.summary.trials), (n, n));
    assert!((widest_settle_interval(&report.summary) - stopped.widest.value).abs() < 1e-12);
    assert!(stopped.widest.value <= width);
    let step = design.inputs.len() as u32 + 2;
    let fixed = |base: u32, out: &str| {
        let source = sobol.replacen(
            "trials = 2000",
            &format!("trials = {base}\nrow_group_trials = {}", block * step),
            1,
        );
        run(&source, &dir.path().join(out), None).unwrap()
    };
    let same = fixed(n, "fixed");
    let table = |d: &str| std::fs::read(dir.path().join(d).join("trials.csv")).unwrap();
    assert!(table("adaptive") == table("fixed"), "the tables differ");
    assert_eq!(
        serde_json::to_value(&report.summary.points).unwrap(),
        serde_json::to_value(&same.summary.points).unwrap()
    );
    let earlier = fixed(n - block, "earlier");
    assert!(widest_settle_interval(&earlier.summary) > width);
}
