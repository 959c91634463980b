//! Trial-steps per second of each backend on the same campaign, measured in one run: the
//! epipolar and trifocal laws on the paper's plane with 0.5 px pixel noise, 1000 steps per
//! trial, at 10^4, 10^5 and 10^6 trials (or the sizes given), and the GPU/CPU ratio.
//!
//! The GPU runs `BENCH_REPEAT` times (default 3) per size and law and the median is reported
//! with the range: on a shared machine one run can be 15 % off. The CPU reference, ten times
//! slower, runs once.
//!
//! `cargo bench --bench throughput [-- SIZE ...]`

use laservs::config::{Backend, LoadedConfig};
use laservs::cpu::trial::run_trial;
use laservs::engine::Engine;
use laservs::gpu::layout::Trial;
use laservs::gpu::runner::Runner;
use laservs::model::Law;
use laservs::resolve::Calibration;
use laservs::scenario::Scenario;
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
    let base = laservs::resolve::single(&cfg, 1, Calibration::Exact).unwrap();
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
                runner.run(&[Trial::pack(&base)], &[law], 1.0).unwrap();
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
}

/// One streamed run of `n` trials of `law` on the GPU, trials packed on the CPU batch by batch
/// as a campaign does: trial-steps per second and the number converged.
fn gpu_run(runner: &Runner, base: &Scenario, law: Law, n: u32) -> (f64, u32) {
    let batch = runner.batch_capacity(1).min(1 << 16);
    let mut converged = 0u32;
    let start = Instant::now();
    runner
        .run_streamed(
            n,
            &[law],
            1.0,
            batch,
            |range| {
                Ok(range
                    .into_par_iter()
                    .map(|trial| {
                        let mut t = Trial::pack(base);
                        t.key[2] = trial;
                        t
                    })
                    .collect())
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
