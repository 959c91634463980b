//! Rare-event estimation against crude Monte Carlo: `configs/rare.toml`'s `standard` law
//! (p ≈ 1e-6) by its `[rare]` section, its trials and wall time, beside the trials crude Monte
//! Carlo would need for the same CoV, (1 − p) / (p CoV²), and their wall time at the crude rate
//! measured in the same run on the same backend.
//!
//!   cargo bench --bench rare                       # the CPU reference
//!   BENCH_BACKEND=gpu cargo bench --bench rare     # the GPU (lavapipe where there is no GPU)
//!   BENCH_LAW=standard-desired cargo bench --bench rare

use laservs::internal::campaign::{self, plan::Overrides};
use laservs::internal::config::{Backend, LoadedConfig};
use laservs::internal::engine::Engine;
use laservs::internal::model::Law;
use std::path::Path;
use std::time::Instant;

/// Crude trials timed for the rate.
const CRUDE: u32 = 20_000;

fn main() {
    let backend = match std::env::var("BENCH_BACKEND").as_deref() {
        Ok("gpu") => Backend::Gpu,
        _ => Backend::Cpu,
    };
    let law: Law = serde_json::from_value(serde_json::Value::String(
        std::env::var("BENCH_LAW").unwrap_or_else(|_| "standard".into()),
    ))
    .expect("BENCH_LAW names a law");
    let path = Path::new("configs/rare.toml");
    let cfg = LoadedConfig::read(path).expect("configs/rare.toml");
    let over = Overrides {
        trials: Some(CRUDE),
        backend: Some(backend),
        ..Overrides::default()
    };
    let plan = campaign::plan::plan(&cfg, path, &over).expect("a valid plan");
    let engine = Engine::select(backend).expect("the backend");
    println!("backend: {}", engine.describe());

    let prep = campaign::run::Preparer::new(&cfg, &plan).expect("trials");
    let scenarios: Vec<_> = (0..CRUDE).map(|t| prep.scenario(0, t).unwrap()).collect();
    let started = Instant::now();
    let crude = engine.run(&scenarios, &[law]).expect("crude trials");
    let crude_rate = f64::from(CRUDE) / started.elapsed().as_secs_f64();
    let failed = crude.iter().filter(|m| !m[0].converged).count();
    println!("crude: {failed} of {CRUDE} trials of {law} fail; {crude_rate:.0} trials/s");

    let started = Instant::now();
    let entries =
        campaign::rare::estimate(&cfg, &plan, &engine, &[(0, law)], false).expect("the estimate");
    let wall = started.elapsed().as_secs_f64();
    let e = &entries[0].estimate;
    let cov = e.cov.expect("a failure was found");
    let equal = (1.0 - e.p) / (e.p * cov * cov);
    println!(
        "rare ({}): p = {:.3e}, CoV {cov:.3}, from {} trials in {wall:.1} s ({} runs)",
        cfg.config.rare.map_or("", |r| r.method.name()),
        e.p,
        e.trials,
        e.runs
    );
    println!(
        "crude Monte Carlo for CoV {cov:.3}: {equal:.3e} trials, {:.0} s at {crude_rate:.0} trials/s: {:.0}x the trials, {:.0}x the time",
        equal / crude_rate,
        equal / e.trials as f64,
        equal / crude_rate / wall
    );
    println!(
        "issue 35's bar (CoV <= 0.3 from at most 2e5 trials): {}",
        if cov <= 0.3 && e.trials <= 200_000 {
            "met"
        } else {
            "not met"
        }
    );
}
