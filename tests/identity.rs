//! Refactors change no result: every config under `configs/` (and the configs of the committed
//! reports) is run on the CPU at a small trial count through the command line, and its table
//! and `summary.json` (without `run`, which holds the machine's timings) must equal, byte for
//! byte, what the code wrote when the goldens in `tests/identity/` were taken.
//!
//! `LASERVS_BLESS=1 cargo test --release --test identity` writes the goldens afresh; do that
//! only for a change that is meant to change results, and say so in its commit.

use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Each config's name, file, trials and further arguments.
type Run = (String, PathBuf, (u32, &'static [&'static str]));

/// Every config the identity is held for, with a name for its golden and its trial count.
fn configs() -> Vec<Run> {
    let mut out = Vec::new();
    for (dir, prefix) in [
        ("configs", ""),
        ("configs/claims", "claims-"),
        ("reports/claims/configs", "report-claims-"),
    ] {
        let mut files: Vec<PathBuf> = std::fs::read_dir(root().join(dir))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        files.sort();
        for f in files {
            let stem = f.file_stem().unwrap().to_string_lossy().into_owned();
            // A Saltelli design runs N (d + 2) trials per point: a smaller base keeps it quick.
            let trials = if stem == "sobol" { 12 } else { 40 };
            // Rare-event estimation runs trials of its own: fewer keep it quick.
            let edits: &[&str] = if stem == "rare" {
                &[
                    "--set",
                    "rare.per_level=200",
                    "--set",
                    "rare.max_trials=2000",
                ]
            } else {
                &[]
            };
            out.push((format!("{prefix}{stem}"), f, (trials, edits)));
        }
    }
    out
}

/// `summary.json` without `run`, pretty-printed (the key order is the file's).
fn summary_without_run(dir: &Path) -> String {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v.as_object_mut().unwrap().remove("run");
    serde_json::to_string_pretty(&v).unwrap() + "\n"
}

fn sha256_hex(path: &Path) -> String {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// `run.spilled_mb` of the summary in `dir`.
fn spilled_mb(dir: &Path) -> f64 {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    // Absent where nothing spilled.
    v["run"]["spilled_mb"].as_f64().unwrap_or(0.0)
}

/// Runs `config` and returns (summary without `run`, the table's SHA-256).
fn run(config: &Path, trials: (u32, &[&str]), out: &Path) -> (String, String) {
    run_with(config, trials, &[], out)
}

/// [`run`] with `more` arguments.
fn run_with(
    config: &Path,
    (trials, edits): (u32, &[&str]),
    more: &[&str],
    out: &Path,
) -> (String, String) {
    let status = Command::new(env!("CARGO_BIN_EXE_laservs"))
        .arg("run")
        .arg(config)
        .args(["--backend", "cpu", "--quiet", "--trials"])
        .arg(trials.to_string())
        .args(edits)
        .args(more)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "laservs run {} failed:\n{}",
        config.display(),
        String::from_utf8_lossy(&status.stderr)
    );
    (
        summary_without_run(out),
        sha256_hex(&out.join("trials.parquet")),
    )
}

/// The first line where two texts differ, for a readable failure.
fn first_difference(a: &str, b: &str) -> String {
    for (i, (x, y)) in a.lines().zip(b.lines()).enumerate() {
        if x != y {
            return format!("line {}: golden `{x}`, now `{y}`", i + 1);
        }
    }
    format!(
        "lengths differ: {} and {} lines",
        a.lines().count(),
        b.lines().count()
    )
}

/// Compares one run with its golden; `Err` names what differs.
fn compare(golden: &Path, name: &str, summary: &str, table: &str) -> Result<(), String> {
    let want_summary = std::fs::read_to_string(golden.join(format!("{name}.summary.json")))
        .map_err(|e| format!("{name}: no golden ({e}); LASERVS_BLESS=1 writes it"))?;
    let want_table = std::fs::read_to_string(golden.join(format!("{name}.table.sha256")))
        .map_err(|e| format!("{name}: no golden table hash ({e})"))?;
    if want_summary != summary {
        return Err(format!(
            "{name}: summary.json differs, {}",
            first_difference(&want_summary, summary)
        ));
    }
    if want_table.trim() != table {
        return Err(format!(
            "{name}: trials.parquet differs (SHA-256 {table}, golden {})",
            want_table.trim()
        ));
    }
    Ok(())
}

#[test]
fn every_config_gives_the_golden_table_and_summary() {
    let golden = root().join("tests/identity");
    let bless = std::env::var_os("LASERVS_BLESS").is_some();
    let tmp = tempfile::tempdir().unwrap();
    let mut failures = Vec::new();
    for (name, config, trials) in configs() {
        let out = tmp.path().join(&name);
        let (summary, table) = run(&config, trials, &out);
        // A small campaign's sorts fit in the default budget.
        assert_eq!(spilled_mb(&out), 0.0, "{name}");
        if bless {
            std::fs::create_dir_all(&golden).unwrap();
            std::fs::write(golden.join(format!("{name}.summary.json")), &summary).unwrap();
            std::fs::write(golden.join(format!("{name}.table.sha256")), table + "\n").unwrap();
        } else if let Err(e) = compare(&golden, &name, &summary, &table) {
            failures.push(e);
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The statistics out of core: with a budget of 2 kB every sort spills (a few values per run),
/// and every config's summary is still the golden one to the last digit (the budget changes
/// where the work is done, never a number: only the edit that set it differs).
#[test]
fn every_config_gives_the_golden_summary_when_its_statistics_spill() {
    let golden = root().join("tests/identity");
    let tmp = tempfile::tempdir().unwrap();
    let mut failures = Vec::new();
    let edit = "--set analysis.memory_mb=0.002";
    for (name, config, trials) in configs() {
        let out = tmp.path().join(&name);
        let more = ["--set", "analysis.memory_mb=0.002"];
        let (summary, table) = run_with(&config, trials, &more, &out);
        assert!(spilled_mb(&out) > 0.0, "{name}: nothing spilled");
        // The edit that set the budget, the last one, taken out of the text (the key order
        // is the file's).
        let alone = format!("  \"edits\": [\n    \"{edit}\"\n  ],\n");
        let after = format!(",\n    \"{edit}\"");
        assert!(
            summary.contains(&alone) || summary.contains(&after),
            "{name}: the edit is not recorded"
        );
        let summary = summary.replace(&alone, "").replace(&after, "");
        if let Err(e) = compare(&golden, &name, &summary, &table) {
            failures.push(e);
        }
        let left: Vec<_> = std::fs::read_dir(&out)
            .unwrap()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().contains("spill"))
            .collect();
        assert!(left.is_empty(), "{name}: spill files left: {left:?}");
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The comparison catches a change: one digit of a summary, one byte of a table.
#[test]
fn a_changed_summary_or_table_is_caught() {
    let golden = root().join("tests/identity");
    let name = "paper";
    let summary = std::fs::read_to_string(golden.join(format!("{name}.summary.json"))).unwrap();
    let table = std::fs::read_to_string(golden.join(format!("{name}.table.sha256"))).unwrap();
    let table = table.trim();
    assert!(compare(&golden, name, &summary, table).is_ok());
    let i = summary.find(|c: char| c.is_ascii_digit()).unwrap();
    let mut changed = summary.clone();
    let digit = if &summary[i..=i] == "1" { "2" } else { "1" };
    changed.replace_range(i..=i, digit);
    let e = compare(&golden, name, &changed, table).unwrap_err();
    assert!(e.contains("summary.json differs"), "{e}");
    let mut other = table.to_string();
    other.replace_range(0..1, if table.starts_with('0') { "1" } else { "0" });
    let e = compare(&golden, name, &summary, &other).unwrap_err();
    assert!(e.contains("trials.parquet differs"), "{e}");
}
