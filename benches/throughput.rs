//! Trial-steps per second of each backend on the same campaign, measured in one run: the
//! epipolar and trifocal laws on the paper's plane with 0.5 px pixel noise, 1000 steps per
//! trial, at 10^4, 10^5 and 10^6 trials (or the sizes given), and the GPU/CPU ratio.
//!
//! The GPU runs `BENCH_REPEAT` times (default 3) per size and law and the median is reported
//! with the range: on a shared machine one run can be 15 % off. The CPU reference, ten times
//! slower, runs once.
//!
//! Then, with a GPU, the end-to-end row: `laservs run` of the bench campaign
//! (`configs/bench.toml`: epipolar, start and target cones, a camera rotation error; 1000
//! steps) at `BENCH_E2E_TRIALS` trials (default 10^6; 0 skips it), against the kernel alone
//! on the same packed trials (prepared once, before timing), `BENCH_E2E_REPEAT` interleaved
//! runs of each (default 5): the medians, their ratio, and the CPU seconds of each.
//!
//! `cargo bench --bench throughput [-- SIZE ...]`

mod common;
use common::cpu_seconds;
use laservs::internal::campaign::{self, plan::Overrides, run::Preparer};
use laservs::internal::config::{Backend, LoadedConfig};
use laservs::internal::cpu::trial::run_trial;
use laservs::internal::engine::Engine;
use laservs::internal::gpu::layout::Trial;
use laservs::internal::gpu::runner::Runner;
use laservs::internal::model::Law;
use laservs::internal::resolve::Calibration;
use laservs::internal::scenario::Scenario;
use rayon::prelude::*;
use std::time::Instant;

fn main() {
    let mut sizes: Vec<u32> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    if sizes.is_empty() {
        sizes = vec![10_000, 100_000, 1_000_000];
    }
    let source =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/paper.toml"))
            .unwrap()
            .replace(
                "pixel_noise_px = 0.0",
                &format!(
                    "pixel_noise_px = {}",
                    std::env::var("BENCH_NOISE").unwrap_or("0.5".into())
                ),
            );
    let cfg = LoadedConfig::parse(&source).unwrap();
    let base = laservs::internal::resolve::single(&cfg, 1, Calibration::Exact).unwrap();
    let steps = f64::from(base.sim.steps);
    let repeat: usize = std::env::var("BENCH_REPEAT")
        .map_or(3, |r| r.parse().expect("BENCH_REPEAT: a number of runs"))
        .max(1);
    let gpu = Engine::select(Backend::Gpu).ok();
    println!("cpu: {} threads", rayon::current_num_threads());
    if let Some(g) = &gpu {
        println!("{}", g.describe());
    }
    println!("gpu: median and range of {repeat} runs; cpu: one run");
    println!(
        "{:<10} {:>9} {:>14} {:>14} {:>19} {:>9}",
        "law", "trials", "cpu steps/s", "gpu steps/s", "gpu range", "gpu/cpu"
    );
    let e2e_trials: u32 = std::env::var("BENCH_E2E_TRIALS").map_or(1_000_000, |r| {
        r.parse().expect("BENCH_E2E_TRIALS: a number of trials")
    });
    for &n in &sizes {
        for law in [Law::Epipolar, Law::Trifocal] {
            let start = Instant::now();
            let cpu_converged: u32 = (0..n)
                .into_par_iter()
                .map(|trial| {
                    let mut sc = base.clone();
                    sc.noise.trial = trial;
                    u32::from(run_trial(&sc, law, &mut ()).converged)
                })
                .sum();
            let cpu_rate = f64::from(n) * steps / start.elapsed().as_secs_f64();
            let gpu_rates = gpu.as_ref().map(|g| {
                let Engine::Gpu(runner) = g else {
                    unreachable!("selected with Backend::Gpu")
                };
                // The driver may compile the pipeline on its first dispatch: not part of the rate.
                runner.run(&[Trial::pack(&base)], &[law]).unwrap();
                let mut rates: Vec<f64> = (0..repeat)
                    .map(|_| {
                        let (rate, converged) = gpu_run(runner, &base, law, n);
                        assert!(
                            converged.abs_diff(cpu_converged) <= n / 1000 + 1,
                            "{converged} vs {cpu_converged}"
                        );
                        rate
                    })
                    .collect();
                rates.sort_by(f64::total_cmp);
                rates
            });
            let (g, range, ratio) = gpu_rates.map_or(("-".into(), "-".into(), "-".into()), |r| {
                let median = r[r.len() / 2];
                (
                    format!("{median:.3e}"),
                    format!("{:.2e}-{:.2e}", r[0], r[r.len() - 1]),
                    format!("{:.1}", median / cpu_rate),
                )
            });
            println!(
                "{:<10} {n:>9} {cpu_rate:>14.3e} {g:>14} {range:>19} {ratio:>9}",
                law.name()
            );
        }
    }
    if let (Some(Engine::Gpu(runner)), true) = (&gpu, e2e_trials > 0) {
        end_to_end(runner, e2e_trials);
    }
}

/// `laservs run` of the bench campaign on the GPU against the kernel alone on the same packed
/// trials, interleaved.
fn end_to_end(runner: &Runner, n: u32) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = root.join("configs/bench.toml");
    let cfg = LoadedConfig::parse(&std::fs::read_to_string(&config).unwrap()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let over = Overrides {
        out: Some(dir.path().join("e2e")),
        trials: Some(n),
        backend: Some(Backend::Gpu),
        ..Default::default()
    };
    let (plan, schema) = campaign::prepare(&cfg, &config, &over).unwrap();
    let laws = plan.controllers.clone();
    let steps = f64::from(cfg.config.sim.steps.sample([0; 4]));
    let batch = runner.batch_capacity(laws.len() as u32).min(1 << 16);
    let preparer = Preparer::new(&cfg, &plan).unwrap();
    let packed: Vec<Trial> = (0..n.div_ceil(batch))
        .flat_map(|k| {
            let r = k * batch..((k + 1) * batch).min(n);
            let (scs, _) = preparer.block(&schema, 0, r).unwrap();
            scs.pack()
        })
        .collect();
    runner.run(&packed[..1], &laws).unwrap();
    let repeat: usize = std::env::var("BENCH_E2E_REPEAT")
        .map_or(5, |r| {
            r.parse().expect("BENCH_E2E_REPEAT: a number of runs")
        })
        .max(1);
    let (mut kernel, mut e2e) = (Vec::new(), Vec::new());
    for _ in 0..repeat {
        let (c0, w0) = (cpu_seconds(), Instant::now());
        runner
            .run_streamed::<laservs::internal::gpu::GpuError>(
                n,
                &laws,
                batch,
                |r, mut into| Ok(into.fill(&packed[r.start as usize..r.end as usize])),
                |_, _| Ok(()),
            )
            .unwrap();
        kernel.push((w0.elapsed().as_secs_f64(), cpu_seconds() - c0));
        let (c0, w0) = (cpu_seconds(), Instant::now());
        campaign::run(&cfg, &config, &over, true).unwrap();
        e2e.push((w0.elapsed().as_secs_f64(), cpu_seconds() - c0));
    }
    let median = |v: &mut Vec<(f64, f64)>| {
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
        v[v.len() / 2]
    };
    let (k, e) = (median(&mut kernel), median(&mut e2e));
    let rate = |wall: f64| f64::from(n) * steps * laws.len() as f64 / wall;
    println!(
        "end to end: configs/bench.toml, {n} trials, {} steps, median of {repeat} interleaved runs",
        steps
    );
    println!(
        "{:<22} {:>14} {:>9} {:>9}",
        "", "steps/s", "wall_s", "cpu_s"
    );
    println!(
        "{:<22} {:>14.3e} {:>9.2} {:>9.2}",
        "kernel (packed trials)",
        rate(k.0),
        k.0,
        k.1
    );
    println!(
        "{:<22} {:>14.3e} {:>9.2} {:>9.2}",
        "laservs run",
        rate(e.0),
        e.0,
        e.1
    );
    println!("end to end / kernel: {:.1} %", 100.0 * k.0 / e.0);
    // On a software device (lavapipe) the kernel and the host share the cores: however well
    // the host's work were overlapped with the kernel's, the run takes at least its CPU
    // seconds spread over every core, which bounds the ratio.
    if runner.gpu().info.device_type == wgpu::DeviceType::Cpu {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get()) as f64;
        println!(
            "at most {:.1} % with these CPU seconds on {cores} cores (a software device)",
            100.0 * k.0 / (e.1 / cores)
        );
    }
}

/// One streamed run of `n` trials of `law` on the GPU, trials packed on the CPU batch by batch
/// as a campaign does: trial-steps per second and the number converged.
fn gpu_run(runner: &Runner, base: &Scenario, law: Law, n: u32) -> (f64, u32) {
    let batch = runner.batch_capacity(1).min(1 << 16);
    let mut converged = 0u32;
    let start = Instant::now();
    runner
        .run_streamed::<laservs::internal::gpu::GpuError>(
            n,
            &[law],
            batch,
            |range, mut into| {
                let trials: Vec<Trial> = range
                    .into_par_iter()
                    .map(|trial| {
                        let mut t = Trial::pack(base);
                        t.key[2] = trial;
                        t
                    })
                    .collect();
                Ok(into.fill(&trials))
            },
            |_, results| {
                converged += results.iter().map(|r| r.converged).sum::<u32>();
                Ok(())
            },
        )
        .unwrap();
    let rate = f64::from(n) * f64::from(base.sim.steps) / start.elapsed().as_secs_f64();
    (rate, converged)
}
