//! Running the WGSL program: trials in batches, with the upload and preparation of the next
//! batch overlapping the GPU's work on the current one, and the `rng_test` entry point.
//!
//! Errors of wgpu (validation, out of memory, a lost device) become [`GpuError::Reported`]: the
//! device's uncaptured-error handler records them instead of panicking, and the runner checks
//! the record after every wait.

use super::device::{Gpu, describe};
use super::error::{GpuError, ProgramError, Report};
use super::layout::{MAX_LAWS, Params, StepRecordGpu, Trial, TrialResult};
use crate::model::Law;
use bytemuck::Pod;
use std::collections::HashMap;
use std::mem::size_of;
use std::ops::Range;
use std::sync::{Arc, Mutex, mpsc};

/// `@workgroup_size` of both entry points.
const WORKGROUP: u32 = 64;
/// The largest buffer the runner allocates, whatever the device allows.
const BUFFER_BUDGET: u64 = 256 << 20;
/// Items per dispatch: the shader's item index is a u32, and the rounded-up 2D grid must not
/// wrap it around onto real items.
const MAX_ITEMS: u64 = 1 << 31;
const TRIAL_SIZE: u64 = size_of::<Trial>() as u64;
const RESULT_SIZE: u64 = size_of::<TrialResult>() as u64;
const RECORD_SIZE: u64 = size_of::<StepRecordGpu>() as u64;
/// One `rng_test` case: counter and key in, four words out.
const RNG_IN_SIZE: u64 = 32;
const RNG_OUT_SIZE: u64 = 16;

type Errors = Arc<Mutex<Vec<Report>>>;

fn record(errors: &Errors, report: Report) {
    errors
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .push(report);
}

/// What the trials of a batch need compiled in. On lavapipe every branch runs masked on both
/// sides, whether its condition is uniform or not, so what a batch does not need is compiled
/// out: bumps surfaces and tracking (2-3x each), sphere and cylinder intersections, surface
/// motion, the noise draws and the latency ring.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Needs {
    bumps: bool,
    sphere: bool,
    cylinder: bool,
    motion: bool,
    tracking: bool,
    pixel_noise: bool,
    encoder_noise: bool,
    latency: bool,
    stereo: bool,
    distortion: bool,
    performance: bool,
}

impl Needs {
    const EVERYTHING: Needs = Needs {
        bumps: true,
        sphere: true,
        cylinder: true,
        motion: true,
        tracking: true,
        pixel_noise: true,
        encoder_noise: true,
        latency: true,
        stereo: true,
        distortion: true,
        performance: true,
    };

    /// What one trial needs.
    pub fn of_trial(t: &Trial) -> Needs {
        use crate::gpu::layout::{SURFACE_BUMPS, SURFACE_CYLINDER, SURFACE_SPHERE, TARGET_FIXED};
        Needs {
            bumps: t.surface.kind == SURFACE_BUMPS,
            sphere: t.surface.kind == SURFACE_SPHERE,
            cylinder: t.surface.kind == SURFACE_CYLINDER,
            motion: t.surface.motion[0] != 0.0,
            tracking: t.target_path.kind != TARGET_FIXED,
            pixel_noise: t.sensor[0] > 0.0,
            encoder_noise: t.sensor[1] > 0.0,
            latency: t.ints[1] > 0,
            stereo: t.stereo_e0[3] > 0.0,
            distortion: t.cameras.iter().any(|c| c.d2[2] != 0.0)
                || t.law_cameras.iter().any(|c| c.d2[1] != 0.0),
            performance: t.sim[1] != 0.0,
        }
    }

    /// What either needs.
    pub fn union(self, o: Needs) -> Needs {
        Needs {
            bumps: self.bumps || o.bumps,
            sphere: self.sphere || o.sphere,
            cylinder: self.cylinder || o.cylinder,
            motion: self.motion || o.motion,
            tracking: self.tracking || o.tracking,
            pixel_noise: self.pixel_noise || o.pixel_noise,
            encoder_noise: self.encoder_noise || o.encoder_noise,
            latency: self.latency || o.latency,
            stereo: self.stereo || o.stereo,
            distortion: self.distortion || o.distortion,
            performance: self.performance || o.performance,
        }
    }

    /// What a batch of trials needs.
    pub fn of(trials: &[Trial]) -> Needs {
        trials
            .iter()
            .fold(Needs::default(), |n, t| n.union(Needs::of_trial(t)))
    }
}

/// A specialisation of `run_trials` by its override constants.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Variant {
    /// Everything compiled in, and the recorder; each invocation reads its law from the params.
    Recording,
    /// One law (one instead of six), and what the batch needs.
    Specialised(Law, Needs),
}

impl Variant {
    fn constants(&self) -> Vec<(&'static str, f64)> {
        let (needs, recording) = match self {
            Variant::Recording => (Needs::EVERYTHING, true),
            Variant::Specialised(_, needs) => (*needs, false),
        };
        let mut c = vec![
            ("WITH_BUMPS", f64::from(needs.bumps)),
            ("WITH_SPHERE", f64::from(needs.sphere)),
            ("WITH_CYLINDER", f64::from(needs.cylinder)),
            ("WITH_MOTION", f64::from(needs.motion)),
            ("WITH_TRACKING", f64::from(needs.tracking)),
            ("WITH_PIXEL_NOISE", f64::from(needs.pixel_noise)),
            ("WITH_ENCODER_NOISE", f64::from(needs.encoder_noise)),
            ("WITH_LATENCY", f64::from(needs.latency)),
            ("WITH_STEREO", f64::from(needs.stereo)),
            ("WITH_DISTORTION", f64::from(needs.distortion)),
            ("WITH_PERFORMANCE", f64::from(needs.performance)),
            ("WITH_RECORDING", f64::from(recording)),
        ];
        if let Variant::Specialised(law, _) = self {
            c.push(("LAW", f64::from(*law as u32)));
        }
        c
    }
}

/// The compiled program on one device.
pub struct Runner {
    gpu: Gpu,
    /// `run_trials` per [`Variant`], each compiled on first use: a campaign needs a few of the
    /// hundreds possible.
    trials_pipelines: Mutex<HashMap<Variant, wgpu::ComputePipeline>>,
    /// The most general variant (the recorder's), compiled on a thread of its own from
    /// [`Runner::new`] on; joined ([`Runner::ready`]) before a run reads its first result.
    general: Mutex<General>,
    trials_layout: wgpu::BindGroupLayout,
    module: wgpu::ShaderModule,
    pipeline_layout: wgpu::PipelineLayout,
    rng_pipeline: wgpu::ComputePipeline,
    rng_layout: wgpu::BindGroupLayout,
    errors: Errors,
}

/// The most general variant's compilation.
enum General {
    Compiling(std::thread::JoinHandle<Result<wgpu::ComputePipeline, ProgramError>>),
    Ready,
    Failed(ProgramError),
}

/// The buffers of one batch in flight; [`Runner::run_streamed`] alternates between two.
struct Slot {
    params: wgpu::Buffer,
    trials: wgpu::Buffer,
    results: wgpu::Buffer,
    readback: wgpu::Buffer,
    /// The step records and their readback, in recording slots; else one unused record.
    records: wgpu::Buffer,
    records_readback: Option<wgpu::Buffer>,
    /// Records per (trial, law), 0 when not recording.
    record_stride: u32,
    bind: wgpu::BindGroup,
}

/// Where a batch's trial records are written: a mapped upload buffer, in place, or host
/// memory. Write-only: mapped memory may be write-combining, where reads crawl.
pub struct Records<'a>(wgpu::WriteOnly<'a, [u8]>);

const TRIAL_BYTES: usize = size_of::<Trial>();

// SAFETY: `WriteOnly<[u8]>` is an exclusive pointer to bytes, as `&mut [u8]` is, which is
// Send; wgpu's own `Send` for `WriteOnly<T: Send>` leaves out unsized `T` only because its
// bound is implicitly `Sized`.
unsafe impl Send for Records<'_> {}

impl<'a> Records<'a> {
    /// Records written into host memory.
    pub fn of_mut(trials: &'a mut [Trial]) -> Self {
        Records(wgpu::WriteOnly::from_mut(bytemuck::cast_slice_mut(trials)))
    }

    pub fn len(&self) -> usize {
        self.0.len() / TRIAL_BYTES
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The first `n` records and the rest.
    pub fn split_at(self, n: usize) -> (Records<'a>, Records<'a>) {
        let (a, b) = self.0.split_at(n * TRIAL_BYTES);
        (Records(a), Records(b))
    }

    /// Pieces of `n` records in order, the last possibly shorter.
    pub fn chunks(self, n: usize) -> Vec<Records<'a>> {
        let mut rest = self;
        let mut out = Vec::with_capacity(rest.len().div_ceil(n.max(1)));
        while !rest.is_empty() {
            let take = n.max(1).min(rest.len());
            let (a, b) = rest.split_at(take);
            out.push(a);
            rest = b;
        }
        out
    }

    /// Writes record `i`.
    pub fn write(&mut self, i: usize, t: &Trial) {
        self.0
            .slice(i * TRIAL_BYTES..(i + 1) * TRIAL_BYTES)
            .copy_from_slice(bytemuck::bytes_of(t));
    }

    /// Scenario `sc` packed into record `i`; what it needs of the program.
    pub fn pack(&mut self, i: usize, sc: &crate::scenario::Scenario) -> Needs {
        let t = Trial::pack(sc);
        self.write(i, &t);
        Needs::of_trial(&t)
    }

    /// Writes every record (`trials` has [`Records::len`] of them); what they need.
    pub fn fill(&mut self, trials: &[Trial]) -> Needs {
        self.0.copy_from_slice(bytemuck::cast_slice(trials));
        Needs::of(trials)
    }
}

/// Where a batch's trial records come from.
#[derive(Clone, Copy)]
enum Source<'a> {
    /// Host memory, written through the queue (recording: a few trials).
    Host(&'a [Trial]),
    /// An upload buffer the host wrote in place: `count` records, which need `needs`.
    Upload {
        buffer: &'a wgpu::Buffer,
        count: u32,
        needs: Needs,
    },
}

/// A submitted batch: where its results are and how many.
struct InFlight {
    index: wgpu::SubmissionIndex,
    items: u64,
}

impl Runner {
    /// Compiles `wgsl` (the whole program, normally [`crate::gpu::shader::source`]) and builds
    /// the `rng_test` pipeline, and the general `run_trials` one on a thread of its own. A WGSL
    /// or pipeline error is an `Err` with wgpu's message, never a panic: of `new`, or (for
    /// `run_trials`) of the first run.
    pub fn new(gpu: Gpu, wgsl: &str) -> Result<Self, GpuError> {
        let errors: Errors = Arc::default();
        {
            let errors = errors.clone();
            gpu.device
                .on_uncaptured_error(Arc::new(move |e: wgpu::Error| record(&errors, e.into())));
        }
        {
            let errors = errors.clone();
            gpu.device.set_device_lost_callback(move |reason, message| {
                record(&errors, Report::Lost { reason, message });
            });
        }
        let device = &gpu.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("laservs"),
            source: wgpu::ShaderSource::Wgsl(wgsl.into()),
        });
        // Every variant of run_trials shares one explicit layout, so one bind group serves all.
        let entry = |binding: u32, ty: wgpu::BufferBindingType| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let trials_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("run_trials"),
            entries: &[
                entry(0, wgpu::BufferBindingType::Uniform),
                entry(1, wgpu::BufferBindingType::Storage { read_only: true }),
                entry(2, wgpu::BufferBindingType::Storage { read_only: false }),
                entry(5, wgpu::BufferBindingType::Storage { read_only: false }),
            ],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("run_trials"),
            bind_group_layouts: &[Some(&trials_layout)],
            immediate_size: 0,
        });
        let described = describe(&gpu.info);
        let rejected = move |e: wgpu::Error| ProgramError::Rejected {
            device: described.clone(),
            message: e.to_string(),
        };
        // The most general variant on a thread of its own, in its own error scope (scopes are
        // per thread): on a CPU device (lavapipe) its compilation takes a core for a few
        // tenths of a second, while the first batches are prepared on the others. A program
        // the device rejects is still an error before any trial runs (`ready`), and the WGSL
        // itself is validated here, with the module.
        let general = {
            let (device, module, layout) = (device.clone(), module.clone(), layout.clone());
            let rejected = rejected.clone();
            std::thread::spawn(move || {
                let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
                let general = pipeline(
                    &device,
                    &module,
                    "run_trials",
                    Some(&layout),
                    &Variant::Recording.constants(),
                );
                match pollster::block_on(scope.pop()) {
                    Some(e) => Err(rejected(e)),
                    None => Ok(general),
                }
            })
        };
        let rng_pipeline = pipeline(device, &module, "rng_test", None, &[]);
        let rng_layout = rng_pipeline.get_bind_group_layout(0);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(rejected(e).into());
        }
        let runner = Self {
            gpu,
            trials_pipelines: Mutex::new(HashMap::new()),
            general: Mutex::new(General::Compiling(general)),
            trials_layout,
            module,
            pipeline_layout: layout,
            rng_pipeline,
            rng_layout,
            errors,
        };
        runner.check()?;
        Ok(runner)
    }

    /// Waits for the most general variant's compilation; its error, if the device rejected it.
    fn ready(&self) -> Result<(), GpuError> {
        let mut general = self.general.lock().unwrap_or_else(|e| e.into_inner());
        *general = match std::mem::replace(&mut *general, General::Ready) {
            General::Compiling(handle) => match handle.join() {
                Ok(Ok(p)) => {
                    self.trials_pipelines
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .insert(Variant::Recording, p);
                    General::Ready
                }
                Ok(Err(e)) => General::Failed(e),
                Err(_) => General::Failed(ProgramError::Panicked),
            },
            done => done,
        };
        match &*general {
            General::Failed(e) => Err(e.clone().into()),
            _ => Ok(()),
        }
    }

    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }

    fn trials_pipeline(&self, variant: Variant) -> wgpu::ComputePipeline {
        self.trials_pipelines
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .entry(variant)
            .or_insert_with(|| {
                pipeline(
                    &self.gpu.device,
                    &self.module,
                    "run_trials",
                    Some(&self.pipeline_layout),
                    &variant.constants(),
                )
            })
            .clone()
    }

    /// The errors wgpu reported since the last check, as one `Err`.
    fn check(&self) -> Result<(), GpuError> {
        let mut errors = self.errors.lock().unwrap_or_else(|e| e.into_inner());
        if errors.is_empty() {
            Ok(())
        } else {
            Err(GpuError::Reported {
                device: describe(&self.gpu.info),
                reports: std::mem::take(&mut *errors),
            })
        }
    }

    /// The largest buffer the runner may create on this device.
    fn buffer_limit(&self) -> u64 {
        let l = &self.gpu.limits;
        l.max_storage_buffer_binding_size
            .min(l.max_buffer_size)
            .min(BUFFER_BUDGET)
    }

    /// (x, y) workgroups covering `items` invocations; the shader's item index is
    /// `gid.y * (num_workgroups.x * 64) + gid.x`.
    fn grid(&self, items: u64) -> (u32, u32) {
        let groups = items.div_ceil(u64::from(WORKGROUP)).max(1);
        let x = groups.min(u64::from(
            self.gpu.limits.max_compute_workgroups_per_dimension,
        ));
        (x as u32, groups.div_ceil(x) as u32)
    }

    /// The most trials one dispatch of `n_laws` laws can take: the trial and result buffers fit
    /// the device's storage binding and buffer size limits and 256 MiB, and the 2D grid fits
    /// `max_compute_workgroups_per_dimension` in both dimensions. At least 1.
    pub fn batch_capacity(&self, n_laws: u32) -> u32 {
        let n_laws = u64::from(n_laws.max(1));
        let per_buffer = self.buffer_limit();
        let by_trials = per_buffer / TRIAL_SIZE;
        let by_results = per_buffer / (RESULT_SIZE * n_laws);
        let dim = u64::from(self.gpu.limits.max_compute_workgroups_per_dimension);
        let by_grid = (dim * dim * u64::from(WORKGROUP)).min(MAX_ITEMS) / n_laws;
        by_trials
            .min(by_results)
            .min(by_grid)
            .clamp(1, u64::from(u32::MAX)) as u32
    }

    fn buffer(&self, label: &str, size: u64, usage: wgpu::BufferUsages) -> wgpu::Buffer {
        self.gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size,
            usage,
            mapped_at_creation: false,
        })
    }

    /// The buffers of a batch; `record_stride` records per (trial, law) when recording.
    fn slot(&self, batch: u32, n_laws: u32, record_stride: u32) -> Slot {
        use wgpu::BufferUsages as U;
        let items = u64::from(batch) * u64::from(n_laws);
        let results_size = items * RESULT_SIZE;
        let params = self.buffer(
            "params",
            size_of::<Params>() as u64,
            U::UNIFORM | U::COPY_DST,
        );
        let trials = self.buffer(
            "trials",
            u64::from(batch) * TRIAL_SIZE,
            U::STORAGE | U::COPY_DST,
        );
        let results = self.buffer("results", results_size, U::STORAGE | U::COPY_SRC);
        let readback = self.buffer("results readback", results_size, U::MAP_READ | U::COPY_DST);
        let records_size = (items * u64::from(record_stride)).max(1) * RECORD_SIZE;
        let records = self.buffer("records", records_size, U::STORAGE | U::COPY_SRC);
        let records_readback = (record_stride > 0)
            .then(|| self.buffer("records readback", records_size, U::MAP_READ | U::COPY_DST));
        let bind = self
            .gpu
            .device
            .create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("run_trials"),
                layout: &self.trials_layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: params.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: trials.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: results.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 5,
                        resource: records.as_entire_binding(),
                    },
                ],
            });
        Slot {
            params,
            trials,
            results,
            readback,
            records,
            records_readback,
            record_stride,
            bind,
        }
    }

    /// Uploads one batch into `slot` and submits its dispatch and the copy of its results to
    /// the slot's readback buffer.
    fn submit(&self, slot: &Slot, source: Source, laws: &[Law]) -> InFlight {
        let (count, needs) = match source {
            Source::Host(trials) => (trials.len() as u32, Needs::of(trials)),
            Source::Upload { count, needs, .. } => (count, needs),
        };
        let queue = &self.gpu.queue;
        let params = Params {
            record_stride: slot.record_stride,
            ..Params::new(count, laws)
        };
        queue.write_buffer(&slot.params, 0, bytemuck::bytes_of(&params));
        let items = u64::from(count) * laws.len() as u64;
        let mut encoder = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("run_trials"),
            });
        match source {
            Source::Host(trials) => {
                queue.write_buffer(&slot.trials, 0, bytemuck::cast_slice(trials));
            }
            Source::Upload { buffer, .. } => {
                let bytes = u64::from(count) * TRIAL_SIZE;
                encoder.copy_buffer_to_buffer(buffer, 0, &slot.trials, 0, bytes);
            }
        }
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("run_trials"),
                timestamp_writes: None,
            });
            pass.set_bind_group(0, &slot.bind, &[]);
            if slot.records_readback.is_some() {
                pass.set_pipeline(&self.trials_pipeline(Variant::Recording));
                let (x, y) = self.grid(items);
                pass.dispatch_workgroups(x, y, 1);
            } else {
                // One dispatch per law, each on its own specialised program.
                let (x, y) = self.grid(u64::from(count));
                for law in laws {
                    pass.set_pipeline(&self.trials_pipeline(Variant::Specialised(*law, needs)));
                    pass.dispatch_workgroups(x, y, 1);
                }
            }
        }
        encoder.copy_buffer_to_buffer(&slot.results, 0, &slot.readback, 0, items * RESULT_SIZE);
        if let Some(readback) = &slot.records_readback {
            let bytes = items * u64::from(slot.record_stride) * RECORD_SIZE;
            encoder.copy_buffer_to_buffer(&slot.records, 0, readback, 0, bytes);
        }
        InFlight {
            index: queue.submit([encoder.finish()]),
            items,
        }
    }

    /// Waits for submission `index` and reads the first `bytes` of `readback` (which it copied
    /// into), leaving the buffer unmapped.
    fn read_back<T: Pod>(
        &self,
        readback: &wgpu::Buffer,
        index: wgpu::SubmissionIndex,
        bytes: u64,
    ) -> Result<Vec<T>, GpuError> {
        self.map(
            readback,
            wgpu::MapMode::Read,
            bytes,
            index,
            "results buffer",
        )?;
        let out = {
            let view = readback
                .get_mapped_range(..bytes)
                .map_err(|cause| GpuError::View {
                    access: "reading",
                    what: "results buffer",
                    cause,
                })?;
            bytemuck::pod_collect_to_vec(&view)
        };
        readback.unmap();
        Ok(out)
    }

    /// Maps the first `bytes` of `buffer` (the `what` of errors) for `mode`, waiting for
    /// submission `after`, its last user.
    fn map(
        &self,
        buffer: &wgpu::Buffer,
        mode: wgpu::MapMode,
        bytes: u64,
        after: wgpu::SubmissionIndex,
        what: &'static str,
    ) -> Result<(), GpuError> {
        let (tx, rx) = mpsc::channel();
        buffer.map_async(mode, ..bytes, move |r| {
            let _ = tx.send(r);
        });
        let device = &self.gpu.device;
        let poll_error = |cause| GpuError::Wait {
            device: describe(&self.gpu.info),
            cause,
        };
        device
            .poll(wgpu::PollType::Wait {
                submission_index: Some(after),
                timeout: None,
            })
            .map_err(poll_error)?;
        let mapped = match rx.try_recv() {
            Ok(r) => r,
            // Not expected: the map resolves with the submission that last used the buffer.
            // Waiting for everything submitted is still correct, only less overlapped.
            Err(_) => {
                device
                    .poll(wgpu::PollType::wait_indefinitely())
                    .map_err(poll_error)?;
                rx.try_recv().map_err(|_| GpuError::NeverMapped { what })?
            }
        };
        self.check()?;
        mapped.map_err(|cause| GpuError::Map { what, cause })
    }

    /// Runs every trial with every law, in batches of [`Self::batch_capacity`]; the result of
    /// (trial i, law j) is at `i * laws.len() + j`.
    pub fn run(&self, trials: &[Trial], laws: &[Law]) -> Result<Vec<TrialResult>, GpuError> {
        self.run_batched(trials, laws, self.batch_capacity(laws.len() as u32))
    }

    /// [`Self::run`] with `batch` trials per dispatch (the results do not depend on it).
    pub fn run_batched(
        &self,
        trials: &[Trial],
        laws: &[Law],
        batch: u32,
    ) -> Result<Vec<TrialResult>, GpuError> {
        let n = u32::try_from(trials.len()).map_err(|_| GpuError::TooManyTrials {
            trials: trials.len(),
        })?;
        let mut out = Vec::with_capacity(trials.len() * laws.len());
        self.run_streamed::<GpuError>(
            n,
            laws,
            batch,
            |r, mut into| Ok(into.fill(&trials[r.start as usize..r.end as usize])),
            |_, results| {
                out.extend(results);
                Ok(())
            },
        )?;
        Ok(out)
    }

    /// A buffer the host writes a batch's trial records into, mapped.
    fn upload(&self, batch: u32) -> wgpu::Buffer {
        use wgpu::BufferUsages as U;
        self.gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("trials upload"),
            size: u64::from(batch) * TRIAL_SIZE,
            usage: U::MAP_WRITE | U::COPY_SRC,
            mapped_at_creation: true,
        })
    }

    /// The production path: trials `0..n_trials` in consecutive batches of `batch` (at most
    /// [`Self::batch_capacity`]), `prepare(range, into)` writing the trials of a batch into
    /// `into` (one record per trial of `range`) and saying what they need of the program, and
    /// `consume(range, results)` receiving its results (`range.len() * laws.len()` of them,
    /// trial-major, law-minor), in order.
    ///
    /// Two sets of device buffers alternate so that the GPU always has the next batch queued:
    /// while the GPU runs batch k, batch k+1 is already uploaded and submitted, and `prepare`
    /// for batch k+2 runs on a second thread while this one waits for k, reads it back and
    /// calls `consume`. `prepare` writes straight into a mapped upload buffer, one of three in
    /// turn (the one for batch k+2 was last read by batch k-1, which is done): no batch is
    /// copied on the host, and no staging memory is allocated per batch. `prepare` is called
    /// once per batch, in order; an error of either closure, or of wgpu, stops the run. The
    /// closures fail with the caller's error type `E`, which the runner's own errors convert
    /// into.
    pub fn run_streamed<E: From<GpuError> + Send>(
        &self,
        n_trials: u32,
        laws: &[Law],
        batch: u32,
        prepare: impl Fn(Range<u32>, Records) -> Result<Needs, E> + Sync,
        mut consume: impl FnMut(Range<u32>, Vec<TrialResult>) -> Result<(), E>,
    ) -> Result<(), E> {
        check_laws(laws)?;
        let n_laws = laws.len() as u32;
        let capacity = self.batch_capacity(n_laws);
        if batch == 0 || batch > capacity {
            return Err(GpuError::BatchSize {
                batch,
                capacity,
                laws: n_laws,
            }
            .into());
        }
        if n_trials == 0 {
            return Ok(());
        }
        let batch = batch.min(n_trials);
        let n_batches = n_trials.div_ceil(batch);
        // k * batch < n_trials for every batch k, so only the end can overflow.
        let range = |k: u32| k * batch..(k * batch).saturating_add(batch).min(n_trials);
        let uploads: Vec<wgpu::Buffer> =
            (0..n_batches.min(3)).map(|_| self.upload(batch)).collect();
        let upload = |k: u32| &uploads[(k % 3) as usize];
        // The mapped view of batch k's upload buffer, and its records.
        let view = |k: u32| -> Result<wgpu::BufferViewMut, GpuError> {
            upload(k)
                .get_mapped_range_mut(..range(k).len() as u64 * TRIAL_SIZE)
                .map_err(|cause| GpuError::View {
                    access: "writing",
                    what: "upload buffer",
                    cause,
                })
        };
        let fill = |k: u32, records: Records| prepare(range(k), records);
        // Batch k's upload buffer, written and unmapped, as the source of its submission.
        let source = |k: u32, needs: Needs| Source::Upload {
            buffer: upload(k),
            count: range(k).len() as u32,
            needs,
        };

        let slots: Vec<Slot> = (0..n_batches.min(2))
            .map(|_| self.slot(batch, n_laws, 0))
            .collect();
        // Batch 0, then batch 1 packed while batch 0's program is compiled (on first use of
        // its variant: a core's work, with the other one idle otherwise) and submitted.
        let needs = fill(0, Records(view(0)?.slice(..)))?;
        upload(0).unmap();
        let mut in_flight: Vec<InFlight> = Vec::with_capacity(2);
        if let [first, second] = &slots[..] {
            let mut next_view = view(1)?;
            let records = Records(next_view.slice(..));
            let (submitted, next) = std::thread::scope(|s| {
                let next = s.spawn(move || fill(1, records));
                let submitted = self.submit(first, source(0, needs), laws);
                let next = next.join().unwrap_or_else(|p| std::panic::resume_unwind(p));
                (submitted, next)
            });
            in_flight.push(submitted);
            let needs = next?;
            drop(next_view);
            upload(1).unmap();
            in_flight.push(self.submit(second, source(1, needs), laws));
        } else {
            in_flight.push(self.submit(&slots[0], source(0, needs), laws));
        }
        // The general variant compiled meanwhile: a program the device rejects stops the run
        // before any result is read.
        self.ready()?;
        self.check()?;
        for k in 0..n_batches {
            let i = (k % 2) as usize;
            let slot = &slots[i];
            let InFlight { index, items } = &in_flight[i];
            let ahead = k + 2 < n_batches;
            let mut next_view = ahead.then(|| view(k + 2)).transpose()?;
            let (next, done) = std::thread::scope(|s| {
                let next = next_view
                    .as_mut()
                    .map(|v| Records(v.slice(..)))
                    .map(|records| s.spawn(move || fill(k + 2, records)));
                let done = self
                    .read_back::<TrialResult>(&slot.readback, index.clone(), items * RESULT_SIZE)
                    .map_err(E::from)
                    .and_then(|results| consume(range(k), results));
                let next = next.map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)));
                (next, done)
            });
            done?;
            let done_with = index.clone();
            if let Some(needs) = next {
                let needs = needs?;
                drop(next_view);
                upload(k + 2).unmap();
                in_flight[i] = self.submit(slot, source(k + 2, needs), laws);
            }
            // Batch k is done with its upload buffer: batch k+3 writes into it.
            if k + 3 < n_batches {
                let bytes = u64::from(batch) * TRIAL_SIZE;
                self.map(
                    upload(k),
                    wgpu::MapMode::Write,
                    bytes,
                    done_with,
                    "upload buffer",
                )?;
            }
        }
        Ok(self.check()?)
    }

    /// Runs every trial with every law on the recording variant of `run_trials`: per (trial,
    /// law), trial-major and law-minor, its result and its recorded steps. Batches are sized so
    /// that the records fit the device's buffer limits.
    pub fn record(
        &self,
        trials: &[Trial],
        laws: &[Law],
    ) -> Result<Vec<(TrialResult, Vec<StepRecordGpu>)>, GpuError> {
        self.ready()?;
        check_laws(laws)?;
        let n_laws = laws.len() as u32;
        let Some(stride) = trials.iter().map(|t| t.ints[0].saturating_add(1)).max() else {
            return Ok(Vec::new());
        };
        let per_trial = u64::from(n_laws) * u64::from(stride) * RECORD_SIZE;
        let by_records = self.buffer_limit() / per_trial;
        if by_records == 0 {
            return Err(GpuError::RecordsTooLarge {
                steps: stride,
                laws: n_laws,
                bytes: per_trial,
                device: describe(&self.gpu.info),
            });
        }
        let batch = by_records.min(u64::from(self.batch_capacity(n_laws))) as usize;
        let mut out = Vec::with_capacity(trials.len() * laws.len());
        for chunk in trials.chunks(batch) {
            let slot = self.slot(chunk.len() as u32, n_laws, stride);
            let InFlight { index, items } = self.submit(&slot, Source::Host(chunk), laws);
            let results: Vec<TrialResult> =
                self.read_back(&slot.readback, index.clone(), items * RESULT_SIZE)?;
            let records: Vec<StepRecordGpu> = self.read_back(
                slot.records_readback.as_ref().expect("a recording slot"),
                index,
                items * u64::from(stride) * RECORD_SIZE,
            )?;
            for (r, steps) in results.into_iter().zip(records.chunks(stride as usize)) {
                let n = (r.recorded as usize).min(steps.len());
                out.push((r, steps[..n].to_vec()));
            }
        }
        self.check()?;
        Ok(out)
    }

    /// Philox4x32-10 of each (counter, key) on the GPU, through the `rng_test` entry point.
    pub fn philox(&self, cases: &[([u32; 4], [u32; 2])]) -> Result<Vec<[u32; 4]>, GpuError> {
        use wgpu::BufferUsages as U;
        let dim = u64::from(self.gpu.limits.max_compute_workgroups_per_dimension);
        let chunk = (self.buffer_limit() / RNG_IN_SIZE)
            .min(dim * u64::from(WORKGROUP))
            .max(1) as usize;
        let mut out = Vec::with_capacity(cases.len());
        for cases in cases.chunks(chunk) {
            let n = cases.len() as u64;
            let input: Vec<[u32; 4]> = cases
                .iter()
                .flat_map(|&(c, k)| [c, [k[0], k[1], 0, 0]])
                .collect();
            let rng_in = self.buffer("rng_in", n * RNG_IN_SIZE, U::STORAGE | U::COPY_DST);
            let rng_out = self.buffer("rng_out", n * RNG_OUT_SIZE, U::STORAGE | U::COPY_SRC);
            let readback = self.buffer("rng readback", n * RNG_OUT_SIZE, U::MAP_READ | U::COPY_DST);
            self.gpu
                .queue
                .write_buffer(&rng_in, 0, bytemuck::cast_slice(&input));
            let bind = self
                .gpu
                .device
                .create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("rng_test"),
                    layout: &self.rng_layout,
                    entries: &[
                        wgpu::BindGroupEntry {
                            binding: 3,
                            resource: rng_in.as_entire_binding(),
                        },
                        wgpu::BindGroupEntry {
                            binding: 4,
                            resource: rng_out.as_entire_binding(),
                        },
                    ],
                });
            let mut encoder =
                self.gpu
                    .device
                    .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                        label: Some("rng_test"),
                    });
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("rng_test"),
                    timestamp_writes: None,
                });
                pass.set_pipeline(&self.rng_pipeline);
                pass.set_bind_group(0, &bind, &[]);
                pass.dispatch_workgroups(n.div_ceil(u64::from(WORKGROUP)) as u32, 1, 1);
            }
            encoder.copy_buffer_to_buffer(&rng_out, 0, &readback, 0, n * RNG_OUT_SIZE);
            let index = self.gpu.queue.submit([encoder.finish()]);
            out.extend(self.read_back::<[u32; 4]>(&readback, index, n * RNG_OUT_SIZE)?);
        }
        Ok(out)
    }
}

/// A dispatch runs 1 to [`MAX_LAWS`] laws, each once: each law's specialised program writes
/// the result slot of its law.
fn check_laws(laws: &[Law]) -> Result<(), GpuError> {
    if laws.is_empty() || laws.len() > MAX_LAWS {
        return Err(GpuError::LawCount { laws: laws.len() });
    }
    match laws
        .iter()
        .enumerate()
        .find(|(i, l)| laws[..*i].contains(l))
    {
        Some((_, law)) => Err(GpuError::LawTwice { law: *law }),
        None => Ok(()),
    }
}

fn pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    entry: &str,
    layout: Option<&wgpu::PipelineLayout>,
    constants: &[(&str, f64)],
) -> wgpu::ComputePipeline {
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(entry),
        layout,
        module,
        entry_point: Some(entry),
        compilation_options: wgpu::PipelineCompilationOptions {
            constants,
            ..Default::default()
        },
        cache: None,
    })
}
