//! Controllers beyond the paper (docs/model.md, "The control laws", 7 and 8): the interaction
//! matrix at the target and the mean of both, against an independent numpy implementation of
//! the paper rig's nominal loop (`tests/laws_numpy.py`), which also reproduces the standard
//! law's reference row; the reference table holds the same numbers.

mod common;

use common::harness;
use laservs::internal::model::Law;
use laservs::internal::simulate::simulate;
use std::collections::BTreeMap;

/// Within 0.5 %, or 1e-4 px where the reference is near 0 (the reference table's tolerance).
fn close(got: f64, want: f64) -> bool {
    if want.abs() < 1e-3 {
        (got - want).abs() <= 1e-4
    } else {
        ((got - want) / want).abs() <= 5e-3
    }
}

/// numpy's rows: (law, [e0, e(0.1 s), e(1 s), straightness, t90]).
fn numpy_rows() -> Vec<(Law, [f64; 5])> {
    let out = common::python_on_json("numpy", "laws_numpy.py", &serde_json::json!({}));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
    rows.iter()
        .map(|r| {
            let law: Law = serde_json::from_value(r["law"].clone()).unwrap();
            let f = |k: &str| r[k].as_f64().unwrap();
            (
                law,
                [f("e0"), f("e_0.1"), f("e_1"), f("straightness"), f("t90")],
            )
        })
        .collect()
}

fn laservs_row(law: Law) -> [f64; 5] {
    let runs = simulate(&common::load(&common::paper_with_every_law()), 0, true).unwrap();
    let run = runs.iter().find(|r| r.law == law).unwrap();
    let (t, m) = (&run.trajectory, &run.metrics);
    [
        t[0].error_px,
        t[100].error_px,
        m.final_error_px.unwrap(),
        m.straightness_px.unwrap(),
        m.t90_s.unwrap(),
    ]
}

fn the_interaction_matrix_choices_equal_numpys() {
    let rows = numpy_rows();
    assert_eq!(rows.len(), 3);
    for (law, want) in rows {
        let got = laservs_row(law);
        for (i, (g, w)) in got.iter().zip(want).enumerate() {
            assert!(close(*g, w), "{law}: quantity {i}: laservs {g}, numpy {w}");
        }
        let table = common::REFERENCE_TABLE.iter().find(|r| r.0 == law).unwrap();
        let tabled = [table.1, table.2, table.3, table.4, table.5];
        for (t, w) in tabled.iter().zip(want) {
            assert!(
                close(*t, w),
                "{law}: the reference table's {t} is not numpy's {w}"
            );
        }
    }
}

/// The comparison can fail: the desired law's numbers are not the standard law's.
fn a_law_swapped_for_another_is_caught() {
    let rows = numpy_rows();
    let desired = rows.iter().find(|r| r.0 == Law::StandardDesired).unwrap().1;
    let standard = laservs_row(Law::Standard);
    assert!(!close(standard[1], desired[1]), "{standard:?} {desired:?}");
}

/// configs/robustness.toml's campaign at 60 trials (errors, noise, latency, plane and sphere)
/// with `laws`, and `sim` (keys of `[sim]`) in place of its gain.
fn robustness_with(laws: &str, sim: &str) -> String {
    let source = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/configs/robustness.toml"
    ))
    .unwrap();
    let line = source
        .lines()
        .find(|l| l.starts_with("controllers = "))
        .unwrap();
    let source = source.replacen(line, &format!("controllers = [{laws}]"), 1);
    assert!(
        source.contains("\ngain = 10.0\n"),
        "configs/robustness.toml's [sim] has gain 10"
    );
    source.replacen("\ngain = 10.0\n", &format!("\n{sim}"), 1)
}

/// The rows of `config` on the CPU, by law: each law's CSV lines (the law column included).
fn rows_by_law(dir: &std::path::Path, name: &str, config: &str) -> BTreeMap<String, Vec<String>> {
    let csv = common::cpu_rows_csv(dir, name, config, 60);
    let mut by_law = BTreeMap::new();
    for row in common::csv_rows(&csv) {
        let mut line: Vec<(String, String)> = row.into_iter().collect();
        line.sort();
        let law = line
            .iter()
            .find(|(k, _)| k == "controller")
            .unwrap()
            .1
            .clone();
        let cells: Vec<String> = line.iter().map(|(k, v)| format!("{k}={v}")).collect();
        by_law
            .entry(law)
            .or_insert_with(Vec::new)
            .push(cells.join(","));
    }
    by_law
}

const LAWS: &str = "\"standard\", \"epipolar\", \"trifocal\", \"standard-mean\"";

/// λ0 = λ∞ = 10 is the constant gain 10, row for row and bit for bit; a per-law gain changes
/// that law's rows and no other's.
fn gains_change_exactly_the_rows_they_should() {
    let dir = tempfile::tempdir().unwrap();
    let base = rows_by_law(dir.path(), "base", &robustness_with(LAWS, "gain = 10.0\n"));
    assert_eq!(base.len(), 4);
    let flat =
        "gain = { adaptive = { at_zero = 10.0, at_infinity = 10.0, slope_at_zero = 2.0 } }\n";
    let flat = rows_by_law(dir.path(), "flat", &robustness_with(LAWS, flat));
    assert_eq!(flat, base);
    let own = rows_by_law(
        dir.path(),
        "own",
        &robustness_with(LAWS, "gain = 10.0\ngains.epipolar = 14.0\n"),
    );
    for (law, rows) in &own {
        if law == "epipolar" {
            assert_ne!(rows, &base[law], "{law}");
        } else {
            assert_eq!(rows, &base[law], "{law}");
        }
    }
    let adaptive =
        "gain = { adaptive = { at_zero = 30.0, at_infinity = 5.0, slope_at_zero = 2.0 } }\n";
    let adaptive = rows_by_law(dir.path(), "adaptive", &robustness_with(LAWS, adaptive));
    assert!(adaptive.iter().all(|(law, rows)| rows != &base[law]));
}

/// Both backends agree with an adaptive schedule, a per-law gain and a swept one.
fn gain_schedules_agree_on_both_backends() {
    let dir = tempfile::tempdir().unwrap();
    let sim = "gain = { adaptive = { at_zero = 30.0, at_infinity = 5.0, slope_at_zero = 2.0 } }\n\
               gains.epipolar = 14.0\n";
    let source = format!(
        "{}\n[[sweep]]\nkey = \"sim.gains.trifocal\"\nvalues = [6.0, 20.0]\n",
        robustness_with(LAWS, sim)
    );
    std::fs::write(dir.path().join("gains.toml"), source).unwrap();
    let out = common::laservs_in(dir.path(), &["check", "gains.toml", "--trials", "150"]);
    assert!(out.contains("check passed"), "{out}");
}

fn main() -> std::process::ExitCode {
    harness::prepare();
    let python = common::python_need("numpy");
    let gpu = common::gpu_need();
    let mut tests = tests![
        gains_change_exactly_the_rows_they_should,
        tune_gain_reports_the_grid_and_the_campaign_at_the_best_gains
    ];
    tests.extend(
        tests![
            the_interaction_matrix_choices_equal_numpys,
            a_law_swapped_for_another_is_caught
        ]
        .into_iter()
        .map(|t| t.needs(&python)),
    );
    tests.extend(
        tests![gain_schedules_agree_on_both_backends]
            .into_iter()
            .map(|t| t.needs(&gpu)),
    );
    harness::run(tests)
}

/// `[campaign] tune_gain`: the grid's numbers are the campaign's own at each gain on the
/// tuning seed (the same trials at every gain), the best gain is the grid's best, and the
/// comparison at the best gains is the campaign run with them.
fn tune_gain_reports_the_grid_and_the_campaign_at_the_best_gains() {
    let dir = tempfile::tempdir().unwrap();
    let laws = "\"standard\", \"epipolar\"";
    let tuned = robustness_with(laws, "gain = 10.0\n").replacen(
        "[campaign]\n",
        "[campaign]\ntune_gain = { range = [3.0, 30.0], points = 4 }\n",
        1,
    );
    assert!(tuned.contains("tune_gain"));
    rows_by_law(dir.path(), "t", &tuned);
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("t/summary.json")).unwrap()).unwrap();
    let tune = &summary["tune_gain"];
    let seed = tune["seed"].as_u64().unwrap();
    assert_ne!(seed, summary["seed"].as_u64().unwrap());
    for law in ["standard", "epipolar"] {
        let c = &tune["controllers"][law];
        let grid = c["grid"].as_array().unwrap();
        assert_eq!(grid.len(), 4);
        // 3, 3·10^(1/3), 3·10^(2/3), 30.
        let gains: Vec<f64> = grid.iter().map(|g| g["gain"].as_f64().unwrap()).collect();
        for (g, want) in gains.iter().zip([3.0, 6.463304, 13.924767, 30.0]) {
            assert!((g - want).abs() < 1e-5, "{gains:?}");
        }
        let best = c["best_gain"].as_f64().unwrap();
        let top = grid
            .iter()
            .map(|g| g["success"].as_f64().unwrap())
            .fold(0.0, f64::max);
        let at_best = grid
            .iter()
            .find(|g| g["gain"].as_f64() == Some(best))
            .unwrap();
        assert_eq!(at_best["success"].as_f64(), Some(top));
        // The grid point at the second gain is the campaign at that gain on the tuning seed.
        let again = robustness_with(laws, &format!("gain = {:?}\n", gains[1])).replacen(
            "seed = 7",
            &format!("seed = {seed}"),
            1,
        );
        assert!(again.contains(&format!("seed = {seed}")));
        let name = format!("g_{law}");
        rows_by_law(dir.path(), &name, &again);
        let s: serde_json::Value = serde_json::from_slice(
            &std::fs::read(dir.path().join(format!("{name}/summary.json"))).unwrap(),
        )
        .unwrap();
        let rate = s["points"][0]["controllers"][law]["success_rate"].as_f64();
        assert_eq!(rate, grid[1]["success"].as_f64(), "{law}");
    }
    // The comparison at the best gains is the tuned report's, beside the campaign's own.
    let tuned_summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("t/tuned/summary.json")).unwrap())
            .unwrap();
    let at_best = &tune["at_best_gain"]["points"][0];
    assert_eq!(
        at_best["verdict"],
        tuned_summary["points"][0]["verdict"]["statement"]
    );
    // The page shows the grid, each number with its place in the summary.
    let page = std::fs::read_to_string(dir.path().join("t/index.html")).unwrap();
    assert!(page.contains("<h2>Each law at its best gain</h2>"));
    let best = tune["controllers"]["epipolar"]["best_gain"]
        .as_f64()
        .unwrap();
    assert!(
        page.contains(&format!(
            "data-path=\"/tune_gain/controllers/epipolar/best_gain\" data-value=\"{best:?}\""
        )),
        "{page}"
    );
    // A grid the wrong way round, and an adaptive campaign, are refused naming the key.
    for (bad, why) in [
        (
            "tune_gain = { range = [30.0, 3.0], points = 4 }",
            "two positive gains",
        ),
        (
            "tune_gain = { range = [3.0, 30.0], points = 1 }",
            "2 to 200",
        ),
        (
            "tune_gain = { range = [3.0, 30.0], points = 4 }\nuntil = { success_ci_halfwidth = 0.1, max_trials = 100, block = 50 }",
            "fixed trials",
        ),
    ] {
        let source = robustness_with(laws, "gain = 10.0\n").replacen(
            "[campaign]\n",
            &format!("[campaign]\n{bad}\n"),
            1,
        );
        let cfg = common::load(&source);
        let e = laservs::internal::campaign::plan::plan(
            &cfg,
            std::path::Path::new("t.toml"),
            &Default::default(),
        )
        .unwrap_err();
        assert_eq!(e.key, "campaign.tune_gain", "{e}");
        assert!(e.message.contains(why), "{e}");
    }
    let at_common = &tune["at_common_gain"]["points"][0];
    assert_eq!(
        at_common["verdict"],
        summary["points"][0]["verdict"]["statement"]
    );
    assert_eq!(
        at_common["controllers"]["standard"]["gain"].as_f64(),
        Some(10.0)
    );
}
