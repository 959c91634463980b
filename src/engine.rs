//! Which backend runs the trials: the f64 CPU reference or the WGSL program on an adapter.
//! `auto` takes a hardware GPU, else a software Vulkan adapter (lavapipe), else the CPU.

use crate::config::Backend;
use crate::cpu::metrics::Metrics;
use crate::cpu::trial::{StepRecord, run_trial};
use crate::gpu::GpuError;
use crate::gpu::device::{self, Choice};
use crate::gpu::layout::Trial;
use crate::gpu::runner::{Needs, Records, Runner};
use crate::gpu::shader;
use crate::model::Law;
use crate::scenario::Scenario;
use rayon::prelude::*;
use std::collections::VecDeque;
use std::ops::Range;
use std::sync::Mutex;

/// An error of a run on either backend.
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    /// The WGSL backend failed.
    #[error(transparent)]
    Gpu(#[from] GpuError),
    /// More scenarios than a run counts (a u32).
    #[error("{trials} trials: at most u32::MAX per run")]
    TooManyTrials { trials: usize },
    /// [`Engine::run_stream`] was asked for blocks of no trial.
    #[error("a block of 0 trials")]
    EmptyBlock,
    /// The GPU returned results for more blocks than were packed (a bug, not an input error).
    #[error("results without their block")]
    LostBlock,
    /// A recording of one scenario came back empty.
    #[error("the engine recorded nothing")]
    NothingRecorded,
}

/// Trials run together on the CPU: bounds memory and keeps every core busy.
pub const CPU_BLOCK: u32 = 4096;
/// Trials per GPU dispatch, at most (fewer where the device's limits say so).
pub const GPU_BATCH: u32 = 1 << 16;

/// A block's scenarios in trial order, in the chunks they were prepared in: handing the
/// chunks on as they are spares a copy of every scenario into one vector. Every chunk but the
/// last has the same length, so scenario `i` is found without a search.
#[derive(Clone, Debug, Default)]
pub struct Prepared {
    chunks: Vec<Vec<Scenario>>,
    chunk: usize,
    len: usize,
}

impl Prepared {
    /// Panics unless every chunk but the last has the first one's length.
    pub fn new(chunks: Vec<Vec<Scenario>>) -> Self {
        let chunk = chunks.first().map_or(1, Vec::len).max(1);
        let n = chunks.len();
        assert!(
            chunks
                .iter()
                .take(n.saturating_sub(1))
                .all(|c| c.len() == chunk)
                && chunks.last().is_none_or(|c| c.len() <= chunk),
            "chunks of one length, the last possibly shorter"
        );
        let len = chunks.iter().map(Vec::len).sum();
        Prepared { chunks, chunk, len }
    }

    /// Scenario `i` (in trial order).
    pub fn get(&self, i: usize) -> &Scenario {
        &self.chunks[i / self.chunk][i % self.chunk]
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The scenarios in trial order.
    pub fn iter(&self) -> impl Iterator<Item = &Scenario> {
        self.chunks.iter().flatten()
    }

    /// Every scenario with every law on the CPU reference: trial-major, law-minor.
    pub fn run_cpu(&self, laws: &[Law]) -> Vec<Metrics> {
        self.chunks
            .par_iter()
            .flat_map_iter(|chunk| {
                chunk
                    .iter()
                    .flat_map(|sc| laws.iter().map(|law| run_trial(sc, *law, &mut ())))
            })
            .collect()
    }

    /// The GPU's trial records written into `into` (one per scenario), in parallel, and what
    /// they need of the program.
    pub fn pack_into(&self, into: Records) -> Needs {
        pack_into(into, |i| self.get(i))
    }

    /// The GPU's trial records, packed in parallel straight into their places.
    pub fn pack(&self) -> Vec<Trial> {
        let mut out = Vec::new();
        (0..self.len)
            .into_par_iter()
            .map(|i| Trial::pack(self.get(i)))
            .collect_into_vec(&mut out);
        out
    }
}

impl From<Vec<Scenario>> for Prepared {
    fn from(scenarios: Vec<Scenario>) -> Self {
        Prepared::new(vec![scenarios])
    }
}

/// A run's trials, block by block, in the form each backend reads them.
pub trait Blocks: Sync {
    /// What the caller keeps of a block until its metrics come back (its draws, say).
    type Kept: Send;
    /// What preparing a block, or consuming its metrics, fails with: the error of the whole
    /// run, which the engine's own errors convert into (the GPU runner's directly, hence
    /// `From<GpuError>` beside `From<EngineError>`).
    type Error: From<EngineError> + From<GpuError> + Send;

    /// The scenarios of trials `range`, for the CPU reference.
    fn scenarios(&self, range: Range<u32>) -> Result<(Prepared, Self::Kept), Self::Error>;

    /// The GPU records of trials `range` written into `into` (one per trial), and what they
    /// need of the program. By default packed from [`Blocks::scenarios`]; a campaign packs
    /// each trial as it is prepared and keeps no scenario.
    fn packed(&self, range: Range<u32>, into: Records) -> Result<(Needs, Self::Kept), Self::Error> {
        let (scenarios, kept) = self.scenarios(range)?;
        Ok((scenarios.pack_into(into), kept))
    }
}

/// Scenarios already in memory, as [`Blocks`].
struct InMemory<'a>(&'a [Scenario]);

impl Blocks for InMemory<'_> {
    type Kept = ();
    type Error = EngineError;

    fn scenarios(&self, r: Range<u32>) -> Result<(Prepared, ()), EngineError> {
        Ok((self.0[r.start as usize..r.end as usize].to_vec().into(), ()))
    }

    fn packed(&self, r: Range<u32>, into: Records) -> Result<(Needs, ()), EngineError> {
        let scenarios = &self.0[r.start as usize..r.end as usize];
        Ok((pack_into(into, |i| &scenarios[i]), ()))
    }
}

/// Scenario `i` packed into record `i` of `into`, for every record, in parallel pieces; and
/// what they need of the program.
fn pack_into<'s>(into: Records, scenario: impl Fn(usize) -> &'s Scenario + Sync) -> Needs {
    const PIECE: usize = 256;
    into.chunks(PIECE)
        .into_par_iter()
        .enumerate()
        .map(|(c, mut piece)| {
            (0..piece.len()).fold(Needs::default(), |needs, j| {
                needs.union(piece.pack(j, scenario(c * PIECE + j)))
            })
        })
        .reduce(Needs::default, Needs::union)
}

pub enum Engine {
    Cpu,
    Gpu(Box<Runner>),
}

/// The work, in trial runs (trials × laws × sweep points), from which `auto` takes a software
/// adapter (lavapipe, SwiftShader, WARP) over the CPU reference: below it the software
/// device's start-up (about a second) outweighs its speed, and it computes in f32.
/// docs/performance.md gives the measurement (1000-step trials) it comes from. A hardware
/// adapter is taken for any work.
pub const SOFTWARE_MIN_RUNS: u64 = 4_000;

/// What `auto` chose for a campaign, and the rule that chose it, in words.
#[derive(Clone, Debug, PartialEq)]
pub struct AutoChoice {
    pub backend: Backend,
    pub rule: String,
}

/// `auto` for a campaign of `runs` trial runs, given the adapters there are (best first as
/// [`device::select`] ranks them): a hardware adapter; a software one only from
/// [`SOFTWARE_MIN_RUNS`] on; else the CPU reference.
pub fn auto_choice(runs: u64, best: Option<&wgpu::AdapterInfo>) -> AutoChoice {
    let choice = |backend, rule: String| AutoChoice { backend, rule };
    match best {
        None => choice(
            Backend::Cpu,
            "auto: no GPU adapter, so the CPU reference".into(),
        ),
        Some(a) if device::is_hardware(a) => choice(
            Backend::Gpu,
            format!("auto: the hardware adapter {}", a.name),
        ),
        Some(a) if runs >= SOFTWARE_MIN_RUNS => choice(
            Backend::Gpu,
            format!(
                "auto: only a software adapter ({}), taken since the campaign's {runs} trial runs are at least {SOFTWARE_MIN_RUNS}",
                a.name
            ),
        ),
        Some(a) => choice(
            Backend::Cpu,
            format!(
                "auto: only a software adapter ({}), and the campaign's {runs} trial runs are below the {SOFTWARE_MIN_RUNS} from which it is faster, so the CPU reference",
                a.name
            ),
        ),
    }
}

impl Engine {
    /// The engine for `backend`; `Backend::Gpu` without an adapter is an error.
    pub fn select(backend: Backend) -> Result<Engine, GpuError> {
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

    /// What `auto` chooses for a campaign of `runs` trial runs on this machine's adapters.
    pub fn auto_for(runs: u64) -> AutoChoice {
        let mut found = device::adapters();
        found.sort_by_key(|a| !device::is_hardware(a));
        auto_choice(runs, found.first())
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

    /// The adapter, for `summary.json` (`None` on the CPU).
    pub fn adapter(&self) -> Option<crate::schema::summary::Adapter> {
        match self {
            Engine::Cpu => None,
            Engine::Gpu(r) => {
                let info = &r.gpu().info;
                Some(crate::schema::summary::Adapter {
                    name: info.name.clone(),
                    driver: info.driver.clone(),
                    driver_info: info.driver_info.clone(),
                    backend: device::graphics_api(info.backend),
                    device_type: device::device_type(info.device_type),
                })
            }
        }
    }

    /// Trials per block of [`Engine::run_stream`] with `n_laws` laws: one GPU dispatch, or a
    /// CPU block.
    pub fn block_size(&self, n_laws: usize) -> u32 {
        match self {
            Engine::Cpu => CPU_BLOCK,
            Engine::Gpu(r) => r.batch_capacity(n_laws as u32).min(GPU_BATCH),
        }
    }

    /// The production path, used by `run`, `check` and the benchmarks: trials `0..n_trials`
    /// with every law, in consecutive blocks of `block` trials, taken from `blocks`;
    /// `consume(range, kept, metrics)` gets what the caller kept of each block back with its
    /// metrics (`range.len() * laws.len()`, trial-major, law-minor), block by block, in order.
    ///
    /// On the GPU the next blocks are packed, in place, while the device runs the current one
    /// (see `Runner::run_streamed`); on the CPU each block's trials run in parallel. The first
    /// error of `blocks`, of `consume` or of the engine stops the run and is its result.
    pub fn run_stream<B: Blocks>(
        &self,
        n_trials: u32,
        laws: &[Law],
        block: u32,
        blocks: &B,
        mut consume: impl FnMut(Range<u32>, B::Kept, Vec<Metrics>) -> Result<(), B::Error>,
    ) -> Result<(), B::Error> {
        if block == 0 {
            return Err(EngineError::EmptyBlock.into());
        }
        match self {
            Engine::Cpu => {
                let mut first = 0;
                while first < n_trials {
                    let last = first.saturating_add(block).min(n_trials);
                    let (scenarios, kept) = blocks.scenarios(first..last)?;
                    let metrics = scenarios.run_cpu(laws);
                    consume(first..last, kept, metrics)?;
                    first = last;
                }
                Ok(())
            }
            Engine::Gpu(runner) => {
                // Blocks are packed a block or two ahead of `consume`: what is kept of them
                // waits in a queue for their results.
                let queue = Mutex::new(VecDeque::new());
                runner.run_streamed(
                    n_trials,
                    laws,
                    block,
                    |range, into| {
                        let (needs, kept) = blocks.packed(range, into)?;
                        queue
                            .lock()
                            .unwrap_or_else(|e| e.into_inner())
                            .push_back(kept);
                        Ok(needs)
                    },
                    |range, results| {
                        let kept = queue
                            .lock()
                            .unwrap_or_else(|e| e.into_inner())
                            .pop_front()
                            .ok_or(EngineError::LostBlock)?;
                        consume(range, kept, results.iter().map(|r| r.metrics()).collect())
                    },
                )
            }
        }
    }

    /// The metrics of every scenario with every law: `out[i][j]` is scenario i with law j.
    pub fn run(
        &self,
        scenarios: &[Scenario],
        laws: &[Law],
    ) -> Result<Vec<Vec<Metrics>>, EngineError> {
        let n = u32::try_from(scenarios.len()).map_err(|_| EngineError::TooManyTrials {
            trials: scenarios.len(),
        })?;
        let mut out = Vec::with_capacity(scenarios.len());
        self.run_stream(
            n,
            laws,
            self.block_size(laws.len()),
            &InMemory(scenarios),
            |_, (), metrics| {
                out.extend(metrics.chunks(laws.len()).map(<[Metrics]>::to_vec));
                Ok(())
            },
        )?;
        Ok(out)
    }

    /// Each scenario with `law`, recorded step by step on this engine (in f32 on the GPU): its
    /// metrics and its trajectory.
    pub fn record(
        &self,
        scenarios: &[Scenario],
        law: Law,
    ) -> Result<Vec<(Metrics, Vec<StepRecord>)>, EngineError> {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{LoadedConfig, TEST_RIG};
    use crate::resolve::{Calibration, single};

    fn adapter(ty: wgpu::DeviceType, name: &str) -> wgpu::AdapterInfo {
        let mut info = wgpu::AdapterInfo::new(ty, wgpu::Backend::Vulkan);
        info.name = name.into();
        info
    }

    #[test]
    fn auto_takes_hardware_always_and_software_only_for_large_campaigns() {
        let hw = adapter(wgpu::DeviceType::DiscreteGpu, "card");
        let sw = adapter(wgpu::DeviceType::Cpu, "llvmpipe");
        assert_eq!(auto_choice(1, Some(&hw)).backend, Backend::Gpu);
        assert_eq!(auto_choice(1, None).backend, Backend::Cpu);
        let small = auto_choice(SOFTWARE_MIN_RUNS - 1, Some(&sw));
        assert_eq!(small.backend, Backend::Cpu);
        assert!(
            small.rule.contains("llvmpipe") && small.rule.contains("below"),
            "{}",
            small.rule
        );
        let large = auto_choice(SOFTWARE_MIN_RUNS, Some(&sw));
        assert_eq!(large.backend, Backend::Gpu);
        assert!(
            large.rule.contains("software adapter (llvmpipe)"),
            "{}",
            large.rule
        );
    }

    /// Uneven chunks give what one flat vector gives, in trial order.
    #[test]
    fn chunks_pack_and_run_in_trial_order() {
        let source = format!("{TEST_RIG}[sim]\nsteps = 50\n[sensor]\npixel_noise_px = 0.5\n");
        let cfg = LoadedConfig::parse(&source).unwrap();
        let flat: Vec<Scenario> = (0..6)
            .map(|seed| single(&cfg, seed, Calibration::Exact).unwrap())
            .collect();
        let chunked = Prepared::new(vec![
            flat[..2].to_vec(),
            flat[2..4].to_vec(),
            flat[4..5].to_vec(),
        ]);
        assert_eq!(chunked.len(), 5);
        let flat = &flat[..5];
        assert!(chunked.iter().eq(flat.iter()));
        let packed: Vec<Trial> = flat.iter().map(Trial::pack).collect();
        assert_eq!(chunked.pack(), packed);
        let laws = [Law::Epipolar, Law::Standard];
        let metrics: Vec<Metrics> = flat
            .iter()
            .flat_map(|sc| laws.iter().map(|law| run_trial(sc, *law, &mut ())))
            .collect();
        assert_eq!(chunked.run_cpu(&laws), metrics);
        // The seeds differ, so the order is tested: swapped chunks do not pack the same.
        let swapped = Prepared::new(vec![flat[2..4].to_vec(), flat[..2].to_vec()]);
        assert_ne!(swapped.pack(), packed[..4]);
        // Chunks of different lengths (but the last) are refused.
        let uneven = std::panic::catch_unwind(|| {
            Prepared::new(vec![flat[..1].to_vec(), flat[1..3].to_vec()])
        });
        assert!(uneven.is_err());
    }
}
