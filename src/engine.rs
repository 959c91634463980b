//! Which backend runs the trials: the f64 CPU reference or the WGSL program on an adapter.
//! `auto` takes a hardware GPU, else a software Vulkan adapter (lavapipe), else the CPU.

use crate::config::Backend;
use crate::cpu::metrics::Metrics;
use crate::cpu::trial::{StepRecord, run_trial};
use crate::gpu::device::{self, Choice};
use crate::gpu::layout::Trial;
use crate::gpu::runner::Runner;
use crate::gpu::shader;
use crate::model::Law;
use crate::scenario::Scenario;
use rayon::prelude::*;
use serde_json::{Value, json};

pub enum Engine {
    Cpu,
    Gpu(Box<Runner>),
}

impl Engine {
    /// The engine for `backend`; `Backend::Gpu` without an adapter is an error.
    pub fn select(backend: Backend) -> Result<Engine, String> {
        let choice = match backend {
            Backend::Cpu => return Ok(Engine::Cpu),
            Backend::Auto => Choice::Auto,
            Backend::Gpu => Choice::Gpu,
        };
        match device::select(choice)? {
            None => Ok(Engine::Cpu),
            Some(gpu) => {
                let program = shader::source(shader::Integers::of(&gpu.device));
                Ok(Engine::Gpu(Box::new(Runner::new(gpu, &program)?)))
            }
        }
    }

    pub fn name(&self) -> &'static str {
        match self {
            Engine::Cpu => "cpu",
            Engine::Gpu(_) => "gpu",
        }
    }

    /// One line for stderr: which backend and which adapter.
    pub fn describe(&self) -> String {
        match self {
            Engine::Cpu => "cpu (f64 reference)".into(),
            Engine::Gpu(r) => format!("gpu: {}", device::describe(&r.gpu().info)),
        }
    }

    /// The adapter, for `summary.json` (`null` on the CPU).
    pub fn adapter_json(&self) -> Value {
        match self {
            Engine::Cpu => Value::Null,
            Engine::Gpu(r) => {
                let info = &r.gpu().info;
                json!({
                    "name": info.name,
                    "driver": info.driver,
                    "driver_info": info.driver_info,
                    "backend": format!("{:?}", info.backend),
                    "device_type": format!("{:?}", info.device_type),
                })
            }
        }
    }

    /// The metrics of every scenario with every law: `out[i][j]` is scenario i with law j.
    pub fn run(&self, scenarios: &[Scenario], laws: &[Law]) -> Result<Vec<Vec<Metrics>>, String> {
        self.run_with_gain_factor(scenarios, laws, 1.0)
    }

    /// As [`Engine::run`], with λ multiplied by `gain_factor` on the GPU: a deliberately wrong
    /// variant, for the test that proves `check` can fail. The CPU ignores it.
    pub fn run_with_gain_factor(
        &self,
        scenarios: &[Scenario],
        laws: &[Law],
        gain_factor: f32,
    ) -> Result<Vec<Vec<Metrics>>, String> {
        match self {
            Engine::Cpu => Ok(scenarios
                .par_iter()
                .map(|sc| {
                    laws.iter()
                        .map(|law| run_trial(sc, *law, &mut ()))
                        .collect()
                })
                .collect()),
            Engine::Gpu(runner) => {
                let trials: Vec<Trial> = scenarios.par_iter().map(Trial::pack).collect();
                let results = runner.run(&trials, laws, gain_factor)?;
                Ok(results
                    .chunks(laws.len())
                    .map(|c| c.iter().map(|r| r.metrics()).collect())
                    .collect())
            }
        }
    }

    /// Each scenario with `law`, recorded step by step on this engine (in f32 on the GPU): its
    /// metrics and its trajectory.
    pub fn record(
        &self,
        scenarios: &[Scenario],
        law: Law,
    ) -> Result<Vec<(Metrics, Vec<StepRecord>)>, String> {
        match self {
            Engine::Cpu => Ok(scenarios
                .par_iter()
                .map(|sc| {
                    let mut trajectory = Vec::with_capacity(sc.sim.steps as usize + 1);
                    let metrics = run_trial(sc, law, &mut trajectory);
                    (metrics, trajectory)
                })
                .collect()),
            Engine::Gpu(runner) => {
                let trials: Vec<Trial> = scenarios.par_iter().map(Trial::pack).collect();
                Ok(runner
                    .record(&trials, &[law])?
                    .into_iter()
                    .map(|(r, steps)| (r.metrics(), steps.iter().map(|s| s.to_cpu()).collect()))
                    .collect())
            }
        }
    }
}
