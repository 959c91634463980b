//! Peak memory and wall time of a campaign's statistics against its rows (issue 37's
//! measurement): `configs/robustness.toml` at `steps = 10` run as one shard (`--shard 0/1`) of
//! TRIALS trials, then `laservs merge`, which runs no trial: it copies the table and computes
//! every statistic of `summary.json` from it, with the page. The merge runs under a second
//! process of this benchmark, whose RUSAGE_CHILDREN peak RSS is then the merge's alone.
//!
//!   cargo bench --profile release --bench statistics_memory             # 250 000 trials (10^6 rows)
//!   BENCH_TRIALS=5000000 cargo bench --profile release --bench statistics_memory   # 2·10^7 rows
//!   BENCH_CONFIG=configs/sobol.toml ...                                 # another campaign
//!   BENCH_BASELINE=/path/to/laservs ...           # the same merge by another build, beside
//!   BENCH_MEMORY_MB=256 ...                       # [analysis] memory_mb of the campaign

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
/// Set for the second process: the binary that merges, and the report it writes.
const MERGE_WITH: &str = "BENCH_MERGE_WITH";
const MERGE_OUT: &str = "BENCH_MERGE_OUT";

fn main() {
    if let Some(dir) = std::env::var_os(MERGE_IN) {
        let bin = std::env::var_os(MERGE_WITH).expect("the merging binary");
        let out = std::env::var_os(MERGE_OUT).expect("the merged report");
        let status = Command::new(bin)
            .arg("merge")
            .arg(out)
            .arg("shard")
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
    let mut cheap = source.replace("steps = 1000", "steps = 10");
    if let Ok(mb) = std::env::var("BENCH_MEMORY_MB") {
        cheap = with_memory(&cheap, &mb);
    }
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
    let (peak, merge_s, stats_s, rows) =
        merge(dir.path(), env!("CARGO_BIN_EXE_laservs"), "merged", trials);
    println!("{config} at steps = 10: {trials} trials, {rows} rows (run {run_s:.1} s)");
    report("merge", peak, merge_s, stats_s, rows);
    if let Some(baseline) = std::env::var_os("BENCH_BASELINE") {
        let (peak_b, merge_b, stats_b, _) =
            merge(dir.path(), baseline.to_str().unwrap(), "baseline", trials);
        report("baseline merge", peak_b, merge_b, stats_b, rows);
        println!(
            "ratios (this build / baseline): peak RSS {:.2}, statistics {:.2}",
            peak as f64 / peak_b as f64,
            stats_s / stats_b
        );
    }
}

/// `[analysis] memory_mb = MB` in the config `source`.
fn with_memory(source: &str, mb: &str) -> String {
    if source.contains("[analysis]") {
        source.replacen("[analysis]", &format!("[analysis]\nmemory_mb = {mb}"), 1)
    } else {
        format!("{source}\n[analysis]\nmemory_mb = {mb}\n")
    }
}

/// The merge of the shard in `dir` by `bin` into `out`, in a process of its own: its peak
/// RSS, wall time, statistics time and the rows it summarised.
fn merge(dir: &Path, bin: &str, out: &str, trials: u32) -> (u64, f64, f64, u64) {
    let started = Instant::now();
    let run = Command::new(std::env::current_exe().unwrap())
        .env(MERGE_IN, dir)
        .env(MERGE_WITH, bin)
        .env(MERGE_OUT, out)
        .output()
        .expect("the benchmark runs itself");
    assert!(run.status.success(), "the merge by {bin} failed");
    let merge_s = started.elapsed().as_secs_f64();
    let peak: u64 = String::from_utf8_lossy(&run.stdout).trim().parse().unwrap();
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join(out).join("summary.json")).unwrap())
            .unwrap();
    let laws = summary["controllers"].as_array().map_or(0, Vec::len) as u64;
    let points = summary["points"].as_array().map_or(0, Vec::len) as u64;
    let rows = u64::from(trials) * laws * points;
    let stats_s = summary["run"]["stages"]["statistics_s"]
        .as_f64()
        .unwrap_or(f64::NAN);
    (peak, merge_s, stats_s, rows)
}

fn report(what: &str, peak: u64, merge_s: f64, stats_s: f64, rows: u64) {
    println!(
        "{what}: peak RSS {:.0} MB ({:.1} B per row), {merge_s:.1} s wall, statistics {stats_s:.1} s ({:.0} ns per row)",
        peak as f64 / 1e6,
        peak as f64 / rows as f64,
        stats_s * 1e9 / rows as f64
    );
}
