//! Host cost of a campaign, stage by stage, in CPU microseconds per (trial, controller) row:
//! the bench campaign (`configs/bench.toml`: one law, seven draw columns) with `steps = 10`, so
//! that the closed loop costs next to nothing and what remains is what the host does around it.
//!
//!   cargo bench --bench pipeline                 # 200 000 trials
//!   BENCH_TRIALS=1000000 cargo bench --bench pipeline
//!
//! Stages: prepare (draws, perturbations, admissibility, the block's draw columns: the CPU
//! path's scenarios), pack (the GPU's trial records from those scenarios, for scale), prepare
//! and pack (the GPU path: each trial packed into its record as it is prepared, into a buffer
//! reused from block to block as the upload buffers are), loop (the CPU reference's 10 steps,
//! for scale), table (Parquet, and
//! the CSV sink for comparison), statistics (summary.json's numbers, read back from the
//! Parquet file; then again without the drawn keys' fits, `analysis.drawn_fits = false`,
//! which at `steps = 10` run on every drawn key since nearly every trial fails), calibration
//! (`[calibration] method = "estimate"`'s procedure per trial: 24 poses on three depth planes
//! seen by two cameras, and a 12-spot plane fit; in µs per trial, on every core). Then `campaign::run` end to end on the CPU backend, which is all of them on
//! every core. CPU time is the process's user + system time (all threads), from
//! clock_gettime(CLOCK_PROCESS_CPUTIME_ID); stages are timed block by block.

mod common;
use common::cpu_seconds;
use laservs::internal::campaign::summary::Precision;
use laservs::internal::campaign::{self, plan::Overrides, run};
use laservs::internal::config::{Backend, LoadedConfig};
use laservs::internal::gpu::layout::Trial;
use laservs::internal::gpu::runner::Records;
use laservs::internal::table::Format;
use std::path::Path;
use std::time::Instant;

struct Timed<T> {
    value: T,
    cpu_s: f64,
    wall_s: f64,
}

/// CPU and wall seconds summed over the blocks of one stage.
#[derive(Default)]
struct Stage {
    cpu_s: f64,
    wall_s: f64,
}

impl Stage {
    fn time<T>(&mut self, f: impl FnOnce() -> T) -> T {
        let t = timed(f);
        self.cpu_s += t.cpu_s;
        self.wall_s += t.wall_s;
        t.value
    }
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
    let block = laservs::internal::engine::CPU_BLOCK;
    let ranges: Vec<std::ops::Range<u32>> = (0..trials.div_ceil(block))
        .map(|k| k * block..((k + 1) * block).min(trials))
        .collect();
    println!(
        "pipeline: {trials} trials x {} controller(s), {} draw columns, steps = 10, {} threads",
        plan.controllers.len(),
        schema.draws.len(),
        rayon::current_num_threads()
    );

    // Block by block, as a campaign runs: prepare, pack, the GPU path's packed preparation
    // (in GPU-sized blocks), the CPU loop; only the finished blocks are kept, for the table
    // and statistics stages.
    let (mut prepare, mut pack, mut packed, mut run_loop) = (
        Stage::default(),
        Stage::default(),
        Stage::default(),
        Stage::default(),
    );
    let gpu_block = laservs::internal::engine::GPU_BATCH;
    let mut records = vec![<Trial as bytemuck::Zeroable>::zeroed(); gpu_block as usize];
    for k in 0..trials.div_ceil(gpu_block) {
        let r = k * gpu_block..((k + 1) * gpu_block).min(trials);
        let into = Records::of_mut(&mut records[..r.len()]);
        packed.time(|| preparer.packed_block(&schema, 0, r, into).unwrap());
    }
    let mut blocks = Vec::with_capacity(ranges.len());
    for r in &ranges {
        let (scs, mut b) = prepare.time(|| preparer.block(&schema, 0, r.clone()).unwrap());
        drop(pack.time(|| scs.pack()));
        let metrics = run_loop.time(|| scs.run_cpu(&plan.controllers));
        run::fill_outcomes(&schema, &mut b, &metrics);
        blocks.push(b);
    }
    let identity = campaign::identity_of(&cfg, &plan);
    let mut tables = Vec::new();
    for format in [Format::Parquet, Format::Csv] {
        let table_dir = dir.path().join(format.name());
        std::fs::create_dir_all(&table_dir).unwrap();
        let path = table_dir.join(format.file());
        let t = timed(|| {
            let file = std::fs::File::create(&path).unwrap();
            let plan = campaign::plan::Plan {
                table: format,
                ..plan.clone()
            };
            let mut sink = campaign::sink(&plan, file, &schema, &identity).unwrap();
            for b in &blocks {
                sink.write(b).unwrap();
            }
            sink.finish().unwrap();
        });
        let bytes = std::fs::metadata(&path).unwrap().len();
        tables.push((format, t.cpu_s, t.wall_s, bytes, table_dir));
    }
    let stats = timed(|| campaign::summarize_table(&tables[0].4, &plan, Precision::F64).unwrap());
    drop(stats.value);
    // The same statistics without the drawn keys' fits (`analysis.drawn_fits = false`): at
    // `steps = 10` nearly every trial fails, so the fits run on every drawn key.
    let unfitted = campaign::plan::Plan {
        analysis: campaign::margins::Settings {
            drawn_fits: false,
            ..plan.analysis
        },
        ..plan.clone()
    };
    let stats_unfitted =
        timed(|| campaign::summarize_table(&tables[0].4, &unfitted, Precision::F64).unwrap());
    drop(stats_unfitted.value);
    drop(blocks);

    let us = |s: f64| s / rows * 1e6;
    println!("{:<32} {:>12} {:>10}", "stage", "cpu_us/row", "wall_s");
    let line = |name: &str, cpu: f64, wall: f64| {
        println!("{name:<32} {:>12.3} {wall:>10.2}", us(cpu));
    };
    line("prepare", prepare.cpu_s, prepare.wall_s);
    line("pack (GPU records)", pack.cpu_s, pack.wall_s);
    line("prepare and pack (GPU path)", packed.cpu_s, packed.wall_s);
    line("loop (CPU, 10 steps)", run_loop.cpu_s, run_loop.wall_s);
    for (format, cpu, wall, _, _) in &tables {
        line(&format!("table ({})", format.name()), *cpu, *wall);
    }
    line("statistics (from parquet)", stats.cpu_s, stats.wall_s);
    line(
        "statistics, no drawn-key fits",
        stats_unfitted.cpu_s,
        stats_unfitted.wall_s,
    );
    let host = prepare.cpu_s + tables[0].1 + stats.cpu_s;
    line("host total (parquet), CPU path", host, f64::NAN);
    let host = packed.cpu_s + tables[0].1 + stats.cpu_s;
    line("host total (parquet), GPU path", host, f64::NAN);
    let host = packed.cpu_s + tables[0].1 + stats_unfitted.cpu_s;
    line("host total, GPU path, no fits", host, f64::NAN);
    for (format, _, _, bytes, _) in &tables {
        println!(
            "{:<32} {:>12.1} B/row",
            format!("size ({})", format.name()),
            *bytes as f64 / rows
        );
    }

    calibration(root, trials.min(50_000));

    let e2e = timed(|| campaign::run(&cfg, Path::new("bench.toml"), &over, true).unwrap());
    line("campaign::run, cpu backend", e2e.cpu_s, e2e.wall_s);
}

/// The calibration by procedure of `n` trials' rigs (`configs/calibration.toml`'s two
/// cameras), in parallel as the preparation runs it.
fn calibration(root: &Path, n: u32) {
    use laservs::internal::calibration::{Draw, Scene, Settings, calibrate};
    use laservs::internal::param::{key_stream, key_words_in};
    use rayon::prelude::*;
    let source = std::fs::read_to_string(root.join("configs/calibration.toml")).unwrap();
    let cfg = LoadedConfig::parse(&source).unwrap();
    let over = Overrides {
        trials: Some(n),
        ..Default::default()
    };
    let plan = campaign::plan::plan(&cfg, Path::new("calibration.toml"), &over).unwrap();
    let preparer = run::Preparer::new(&cfg, &plan).unwrap();
    let scenarios: Vec<_> = (0..n).map(|t| preparer.scenario(0, t).unwrap()).collect();
    let depths = [-5.0, 0.0, 5.0];
    let t = timed(|| {
        scenarios
            .par_iter()
            .map(|sc| {
                let settings = Settings {
                    points: 24,
                    cone_deg: 15.0,
                    scene: Scene::Planes {
                        base: sc.target_tangent_plane().unwrap(),
                        depths: &depths,
                    },
                    pixel_noise_px: 0.3,
                    encoder_noise_rad: 5e-4,
                    baseline_scale: 0.0,
                    plane_points: Some(12),
                    pair: false,
                };
                let words = |d: Draw, j| key_words_in(sc.noise, key_stream(d.name()), j);
                let out = calibrate(
                    &sc.cameras,
                    &sc.estimate.cameras,
                    &sc.surface,
                    &settings,
                    &words,
                    &mut (),
                );
                u64::from(out.beliefs.is_ok())
            })
            .sum::<u64>()
    });
    assert!(t.value > u64::from(n) / 2, "most calibrations succeed");
    println!(
        "{:<32} {:>12.3} {:>10.2}   ({n} trials, {} cameras)",
        "calibration, us/trial",
        t.cpu_s / f64::from(n) * 1e6,
        t.wall_s,
        scenarios[0].cameras.len()
    );
}
