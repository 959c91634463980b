//! The table pipeline against the landed 0.1 code: `tests/golden/<name>/` holds the
//! `summary.json` (without its `run` key), `trials.csv` and printed tables that laservs 0.1.0
//! wrote on the CPU backend before the columnar table replaced its in-memory statistics. The
//! new path must give the same text and the same numbers to the last digit, from either table.

mod common;

use laservs::internal::campaign::summary::Precision;
use laservs::internal::campaign::{self, plan::Overrides};
use laservs::internal::config::Backend;
use laservs::internal::table::Format;
use serde_json::Value;
use std::path::{Path, PathBuf};

struct Golden {
    name: &'static str,
    config: &'static str,
    trials: Option<u32>,
}

const GOLDEN: [Golden; 4] = [
    Golden {
        name: "robustness",
        config: "configs/robustness.toml",
        trials: Some(300),
    },
    Golden {
        name: "rotation_sweep",
        config: "configs/rotation_sweep.toml",
        trials: Some(60),
    },
    Golden {
        name: "tracking",
        config: "tests/golden/tracking/config.toml",
        trials: None,
    },
    Golden {
        name: "paper",
        config: "configs/paper.toml",
        trials: None,
    },
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn golden_dir(g: &Golden) -> PathBuf {
    root().join("tests/golden").join(g.name)
}

fn run(g: &Golden, table: Format, out: &Path) -> campaign::Report {
    let path = root().join(g.config);
    let cfg = laservs::internal::config::LoadedConfig::read(&path).unwrap();
    let over = Overrides {
        out: Some(out.to_path_buf()),
        trials: g.trials,
        backend: Some(Backend::Cpu),
        table: Some(table),
        ..Default::default()
    };
    campaign::run(&cfg, &path, &over, true).unwrap()
}

/// Fields of `summary.json` added after the landed code the goldens come from (the paired
/// comparisons' identity flag and Holm-adjusted p-values, the settle times over all trials, the
/// verdict:
/// `tests/campaign.rs`).
const ADDED: [&str; 20] = [
    "conditions",
    "conditioned",
    "settle_all_later",
    "wilcoxon_final_error_p",
    "wilcoxon_final_error_p_holm",
    "median_diff_final_error_px",
    "final_error_larger",
    "tail_rate_per_s",
    "not_converged_split",
    "identical",
    "mcnemar_p_holm",
    "wilcoxon_p_holm",
    "settle_all_trials",
    "verdict",
    "margins",
    "success_sensitivity",
    "difference",
    "difference_ci95",
    "wilcoxon_all_p",
    "wilcoxon_all_p_holm",
];

/// Metric columns added to the table after the landed code (checked by their own tests).
const ADDED_COLUMNS: [&str; 1] = ["tail_rate_per_s"];

/// The CSV text without the added columns: what the landed code wrote, if the rest is right.
fn landed_columns(csv: &[u8]) -> Vec<u8> {
    let text = std::str::from_utf8(csv).expect("CSV is UTF-8");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let keep: Vec<bool> = header.iter().map(|h| !ADDED_COLUMNS.contains(h)).collect();
    assert!(
        keep.iter().filter(|k| !**k).count() == ADDED_COLUMNS.len(),
        "the table lacks an added column"
    );
    let mut out = String::new();
    for line in std::iter::once(header.join(",").as_str()).chain(text.lines().skip(1)) {
        let cells: Vec<&str> = line
            .split(',')
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|(c, _)| c)
            .collect();
        out += &cells.join(",");
        out.push('\n');
    }
    out.into_bytes()
}

/// The first difference between two JSON values, as a pointer, for a readable failure.
fn first_difference(a: &Value, b: &Value, at: &str) -> Option<String> {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            // The summary's fields added since the landed code are checked by their own tests;
            // every other field is the golden one.
            let kept = x.keys().filter(|k| !ADDED.contains(&k.as_str()));
            if kept.ne(y.keys()) {
                return Some(format!("{at}: keys {:?} vs {:?}", x.keys(), y.keys()));
            }
            y.iter()
                .find_map(|(k, w)| first_difference(&x[k], w, &format!("{at}/{k}")))
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => x
            .iter()
            .zip(y)
            .enumerate()
            .find_map(|(i, (v, w))| first_difference(v, w, &format!("{at}/{i}"))),
        _ => (a != b).then(|| format!("{at}: {a} vs {b}")),
    }
}

fn assert_summary_is_golden(g: &Golden, summary: &Path) {
    let want = common::summary_without_run(&golden_dir(g).join("summary.json"));
    let got = common::summary_without_run(summary);
    if let Some(d) = first_difference(&got, &want, "") {
        panic!(
            "{}: summary.json differs from the golden one at {d}",
            g.name
        );
    }
}

#[test]
fn csv_table_summary_and_printed_tables_equal_the_landed_code() {
    for g in &GOLDEN {
        let dir = tempfile::tempdir().unwrap();
        let report = run(g, Format::Csv, dir.path());
        let csv = landed_columns(&std::fs::read(dir.path().join("trials.csv")).unwrap());
        let want = std::fs::read(golden_dir(g).join("trials.csv")).unwrap();
        assert!(
            csv == want,
            "{}: trials.csv differs from the golden one",
            g.name
        );
        assert_summary_is_golden(g, &report.summary_json);
        let printed: String = report.tables.iter().map(|t| format!("{t}\n")).collect();
        let want = std::fs::read_to_string(golden_dir(g).join("stdout.txt")).unwrap();
        assert_eq!(printed, want, "{}: printed tables", g.name);
    }
}

#[test]
fn parquet_table_gives_the_same_summary_and_exports_the_same_csv() {
    for g in &GOLDEN {
        let dir = tempfile::tempdir().unwrap();
        let report = run(g, Format::Parquet, dir.path());
        assert!(dir.path().join("trials.parquet").is_file());
        assert!(!dir.path().join("trials.csv").exists());
        assert_summary_is_golden(g, &report.summary_json);
        let exported = dir.path().join("exported.csv");
        laservs::internal::table::export_csv(dir.path(), &exported).unwrap();
        let want = std::fs::read(golden_dir(g).join("trials.csv")).unwrap();
        assert!(
            landed_columns(&std::fs::read(&exported).unwrap()) == want,
            "{}: export --csv differs from the golden trials.csv",
            g.name
        );
    }
}

/// The negative test: a table with one row fewer, or one metric changed in its last digit,
/// gives a summary that is not the golden one (or an error), so the comparison above can fail.
#[test]
fn a_tampered_table_is_caught() {
    let g = &GOLDEN[0];
    let dir = tempfile::tempdir().unwrap();
    let report = run(g, Format::Csv, dir.path());
    let csv = std::fs::read_to_string(dir.path().join("trials.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();

    // One trial's rows removed (the last trial, every controller): the counts change.
    let n = report.plan.controllers.len();
    let shorter = lines[..lines.len() - n].join("\n") + "\n";
    std::fs::write(dir.path().join("trials.csv"), &shorter).unwrap();
    let err = campaign::summarize_table(dir.path(), &report.plan, Precision::F64)
        .expect_err("a table one trial short is an error")
        .to_string();
    assert!(err.contains("299 trials"), "{err}");

    // One settle time one step later: the summary differs from the golden one.
    let header: Vec<&str> = lines[0].split(',').collect();
    let col = header.iter().position(|h| *h == "settle_time_s").unwrap();
    let row = 1 + lines[1..]
        .iter()
        .position(|l| l.split(',').nth(col).is_some_and(|c| !c.is_empty()))
        .unwrap();
    let mut cells: Vec<String> = lines[row].split(',').map(str::to_string).collect();
    let t: f64 = cells[col].parse().unwrap();
    cells[col] = format!("{}", t + 0.001);
    let mut tampered: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    tampered[row] = cells.join(",");
    std::fs::write(dir.path().join("trials.csv"), tampered.join("\n") + "\n").unwrap();
    let (points, _, _) =
        campaign::summarize_table(dir.path(), &report.plan, Precision::F64).unwrap();
    let mut got = serde_json::to_value(&report.summary).unwrap();
    got["points"] = serde_json::to_value(&points).unwrap();
    got.as_object_mut().unwrap().shift_remove("run");
    let want = common::summary_without_run(&golden_dir(g).join("summary.json"));
    assert!(
        first_difference(&got, &want, "").is_some(),
        "a settle time one step later went unnoticed"
    );
}
