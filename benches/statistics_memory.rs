//! Peak memory and wall time of a campaign's statistics against its rows (issue 37's
//! measurement): `configs/robustness.toml` at `steps = 10` run as one shard (`--shard 0/1`) of
//! TRIALS trials, then `laservs merge`, which runs no trial: it copies the table and computes
//! every statistic of `summary.json` from it, with the page. The merge runs under a second
//! process of this benchmark, whose RUSAGE_CHILDREN peak RSS is then the merge's alone.
//!
//!   cargo bench --profile release --bench statistics_memory             # 250 000 trials (10^6 rows)
//!   BENCH_TRIALS=5000000 cargo bench --profile release --bench statistics_memory   # 2·10^7 rows
//!   BENCH_CONFIG=configs/sobol.toml ...                                 # another campaign

use std::path::Path;
use std::process::Command;
use std::time::Instant;

fn laservs(args: &[&str], dir: &Path) {
    let status = Command::new(env!("CARGO_BIN_EXE_laservs"))
        .args(args)
        .current_dir(dir)
        .status()
        .expect("laservs runs");
    assert!(status.success(), "laservs {args:?} failed");
}

/// The largest resident set of the children waited for so far, bytes.
fn children_peak_rss() -> u64 {
    // SAFETY: getrusage writes one rusage through a valid pointer.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    let rc = unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut u) };
    assert_eq!(rc, 0, "getrusage(RUSAGE_CHILDREN)");
    u.ru_maxrss as u64 * 1024
}

/// Set for the second process: the directory whose shard it merges.
const MERGE_IN: &str = "BENCH_MERGE_IN";

fn main() {
    if let Some(dir) = std::env::var_os(MERGE_IN) {
        let status = Command::new(env!("CARGO_BIN_EXE_laservs"))
            .args(["merge", "merged", "shard"])
            .current_dir(Path::new(&dir))
            .stdout(std::process::Stdio::null())
            .status()
            .expect("laservs runs");
        assert!(status.success(), "laservs merge failed");
        println!("{}", children_peak_rss());
        return;
    }
    let trials: u32 = std::env::var("BENCH_TRIALS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(250_000);
    let config = std::env::var("BENCH_CONFIG").unwrap_or_else(|_| "configs/robustness.toml".into());
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().expect("a temporary directory");
    let source = std::fs::read_to_string(root.join(&config)).expect("the config");
    let cheap = source.replace("steps = 1000", "steps = 10");
    std::fs::write(dir.path().join("c.toml"), cheap).unwrap();
    let n = trials.to_string();
    let started = Instant::now();
    laservs(
        &[
            "run", "c.toml", "--shard", "0/1", "--out", "shard", "--trials", &n, "--record", "0",
            "--quiet",
        ],
        dir.path(),
    );
    let run_s = started.elapsed().as_secs_f64();
    let started = Instant::now();
    let out = Command::new(std::env::current_exe().unwrap())
        .env(MERGE_IN, dir.path())
        .output()
        .expect("the benchmark runs itself");
    assert!(out.status.success(), "the merge failed");
    let merge_s = started.elapsed().as_secs_f64();
    let peak: u64 = String::from_utf8_lossy(&out.stdout).trim().parse().unwrap();
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("merged/summary.json")).unwrap())
            .unwrap();
    let laws = summary["controllers"].as_array().map_or(0, Vec::len) as u64;
    let points = summary["points"].as_array().map_or(0, Vec::len) as u64;
    let rows = u64::from(trials) * laws * points;
    let stats_s = summary["run"]["stages"]["statistics_s"]
        .as_f64()
        .unwrap_or(f64::NAN);
    println!("{config} at steps = 10: {trials} trials, {rows} rows (run {run_s:.1} s)");
    println!(
        "merge: peak RSS {:.0} MB ({:.0} B per row), {merge_s:.1} s wall, statistics {stats_s:.1} s ({:.0} ns per row)",
        peak as f64 / 1e6,
        peak as f64 / rows as f64,
        stats_s * 1e9 / rows as f64
    );
}
