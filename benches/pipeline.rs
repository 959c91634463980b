//! Host cost of a campaign, stage by stage, in CPU microseconds per (trial, controller) row:
//! the bench campaign (`configs/bench.toml`: one law, seven draw columns) with `steps = 10`, so
//! that the closed loop costs next to nothing and what remains is what the host does around it.
//!
//!   cargo bench --bench pipeline                 # 200 000 trials
//!   BENCH_TRIALS=1000000 cargo bench --bench pipeline
//!
//! Stages: prepare (draws, perturbations, admissibility, the block's draw columns), pack (the
//! GPU's trial records), loop (the CPU reference's 10 steps, for scale), table (Parquet, and
//! the CSV sink for comparison), statistics (summary.json's numbers, read back from the
//! Parquet file). Then `campaign::run` end to end on the CPU backend, which is all of them on
//! every core. CPU time is the process's user + system time (all threads), from /proc.

use laservs::campaign::{self, plan::Overrides, run};
use laservs::config::{Backend, LoadedConfig};
use laservs::gpu::layout::Trial;
use laservs::table::Format;
use rayon::prelude::*;
use std::path::Path;
use std::time::Instant;

/// User + system CPU seconds of this process so far.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").expect("/proc/self/stat");
    // The command name (field 2) may hold spaces: count fields after its closing parenthesis.
    let rest = &stat[stat.rfind(')').expect("a stat line") + 2..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = fields[11].parse::<f64>().unwrap() + fields[12].parse::<f64>().unwrap();
    // USER_HZ is 100 on Linux for /proc (it does not follow CONFIG_HZ).
    ticks / 100.0
}

struct Timed<T> {
    value: T,
    cpu_s: f64,
    wall_s: f64,
}

fn timed<T>(f: impl FnOnce() -> T) -> Timed<T> {
    let (c0, w0) = (cpu_seconds(), Instant::now());
    let value = f();
    Timed {
        value,
        cpu_s: cpu_seconds() - c0,
        wall_s: w0.elapsed().as_secs_f64(),
    }
}

fn main() {
    let trials: u32 = std::env::var("BENCH_TRIALS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200_000);
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let source = std::fs::read_to_string(root.join("configs/bench.toml"))
        .unwrap()
        .replacen("steps = 1000", "steps = 10", 1);
    let cfg = LoadedConfig::parse(&source).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let over = Overrides {
        out: Some(dir.path().join("e2e")),
        trials: Some(trials),
        backend: Some(Backend::Cpu),
        ..Default::default()
    };
    let (plan, schema) = campaign::prepare(&cfg, Path::new("bench.toml"), &over).unwrap();
    let preparer = run::Preparer::new(&cfg, &plan).unwrap();
    let rows = f64::from(trials) * plan.controllers.len() as f64;
    let block = laservs::engine::CPU_BLOCK;
    let ranges: Vec<std::ops::Range<u32>> = (0..trials.div_ceil(block))
        .map(|k| k * block..((k + 1) * block).min(trials))
        .collect();
    println!(
        "pipeline: {trials} trials x {} controller(s), {} draw columns, steps = 10, {} threads",
        plan.controllers.len(),
        schema.draws.len(),
        rayon::current_num_threads()
    );

    let prepared = timed(|| {
        ranges
            .iter()
            .map(|r| preparer.block(&schema, 0, r.clone()).unwrap())
            .collect::<Vec<_>>()
    });
    let packed = timed(|| {
        prepared
            .value
            .iter()
            .map(|(scs, _)| scs.par_iter().map(Trial::pack).collect::<Vec<_>>())
            .collect::<Vec<_>>()
    });
    drop(packed.value);
    let ran = timed(|| {
        prepared
            .value
            .into_iter()
            .map(|(scs, mut b)| {
                let metrics: Vec<_> = scs
                    .par_iter()
                    .flat_map_iter(|sc| run::run_prepared(sc, &plan.controllers, &mut ()))
                    .collect();
                run::fill_outcomes(&schema, &mut b, &metrics);
                b
            })
            .collect::<Vec<_>>()
    });
    let identity = campaign::identity_of(&cfg, &plan);
    let mut tables = Vec::new();
    for format in [Format::Parquet, Format::Csv] {
        let table_dir = dir.path().join(format.name());
        std::fs::create_dir_all(&table_dir).unwrap();
        let path = table_dir.join(format.file());
        let t = timed(|| {
            let file = std::fs::File::create(&path).unwrap();
            let mut sink = campaign::sink(format, file, &schema, &identity).unwrap();
            for b in &ran.value {
                sink.write(b).unwrap();
            }
            sink.finish().unwrap();
        });
        let bytes = std::fs::metadata(&path).unwrap().len();
        tables.push((format, t.cpu_s, t.wall_s, bytes, table_dir));
    }
    let stats = timed(|| campaign::summarize_table(&tables[0].4, &plan).unwrap());
    drop(stats.value);
    drop(ran.value);

    let us = |s: f64| s / rows * 1e6;
    println!("{:<28} {:>12} {:>10}", "stage", "cpu_us/row", "wall_s");
    let line = |name: &str, cpu: f64, wall: f64| {
        println!("{name:<28} {:>12.3} {wall:>10.2}", us(cpu));
    };
    line("prepare", prepared.cpu_s, prepared.wall_s);
    line("pack (GPU records)", packed.cpu_s, packed.wall_s);
    line("loop (CPU, 10 steps)", ran.cpu_s, ran.wall_s);
    for (format, cpu, wall, _, _) in &tables {
        line(&format!("table ({})", format.name()), *cpu, *wall);
    }
    line("statistics (from parquet)", stats.cpu_s, stats.wall_s);
    let host = prepared.cpu_s + packed.cpu_s + tables[0].1 + stats.cpu_s;
    line("host total (parquet)", host, f64::NAN);
    for (format, _, _, bytes, _) in &tables {
        println!(
            "{:<28} {:>12.1} B/row",
            format!("size ({})", format.name()),
            *bytes as f64 / rows
        );
    }

    let e2e = timed(|| campaign::run(&cfg, Path::new("bench.toml"), &over, true).unwrap());
    line("campaign::run, cpu backend", e2e.cpu_s, e2e.wall_s);
}
