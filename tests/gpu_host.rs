//! The wgpu host side: adapter selection, the Philox generator on the GPU against the CPU,
//! batching and ordering of `run_trials` results, and shader errors as `Err`.
//!
//! Needs a Vulkan adapter; lavapipe (`mesa-vulkan-drivers`) is enough. Without one each test
//! that needs it is reported `ignored` (`tests/common/harness.rs`), except in CI (`CI=true`)
//! where that is a failure.

mod common;

use laservs::internal::cpu::rng::philox4x32_10;
use laservs::internal::gpu::device::{self, Choice, Gpu};
use laservs::internal::gpu::layout::{Trial, TrialResult};
use laservs::internal::gpu::runner::{Needs, Records, Runner};
use laservs::internal::model::Law;
use std::sync::Mutex;

/// The adapter; the harness runs the tests that call this only where there is one.
fn open_gpu() -> Gpu {
    device::select(Choice::Auto)
        .expect("adapter selection")
        .expect("the harness checked that there is an adapter")
}

/// A stand-in for the real program: the real layout and generator, the real `rng_test`, and
/// a `run_trials` that only reports which trial and law it saw, so that the host's batching
/// and indexing can be checked exactly.
const TEST_ENTRIES: &str = r#"
const ANY_LAW: u32 = 0xFFFFFFFFu;
@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> trials: array<Trial>;
@group(0) @binding(2) var<storage, read_write> results: array<TrialResult>;

// The real program's protocol: with LAW set, one invocation per trial and a dispatch per law.
@compute @workgroup_size(64)
fn run_trials(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let item = gid.y * (nwg.x * 64u) + gid.x;
    var i = item / params.n_laws;
    var j = item % params.n_laws;
    if (LAW == ANY_LAW) {
        if (item >= params.count * params.n_laws) {
            return;
        }
    } else {
        if (item >= params.count) {
            return;
        }
        i = item;
        for (var s = 0u; s < params.n_laws; s = s + 1u) {
            if (params.laws[s / 4u][s % 4u] == LAW) {
                j = s;
            }
        }
    }
    let t = trials[i];
    var r: TrialResult;
    // key.z is the trial's global number: this is the global item index.
    r.failure = t.key.z * params.n_laws + j;
    r.converged = params.laws[j / 4u][j % 4u];
    r.present = t.key.z;
    r.recorded = params.n_laws;
    r.metrics[0] = f32(params.n_laws) * t.sim.x + f32(params.reserved);
    r.metrics[1] = f32(j);
    results[i * params.n_laws + j] = r;
}

"#;

fn test_wgsl() -> String {
    common::stand_in_program(&[], TEST_ENTRIES)
}

fn test_runner() -> Runner {
    Runner::new(open_gpu(), &test_wgsl()).unwrap()
}

const LAWS: [Law; 3] = [Law::Epipolar, Law::Standard, Law::TrifocalPrinted];

fn trial(i: u32) -> Trial {
    Trial {
        sim: [i as f32 * 0.5, 0.0, 0.0, 0.0],
        key: [7, 0, i, 0],
        ..Trial::default()
    }
}

fn trials(n: u32) -> Vec<Trial> {
    (0..n).map(trial).collect()
}

/// What the test `run_trials` writes for (trial i, law j).
fn expected(n: u32, laws: &[Law]) -> Vec<TrialResult> {
    let n_laws = laws.len() as u32;
    let mut out = Vec::new();
    for i in 0..n {
        for (j, law) in laws.iter().enumerate() {
            let mut metrics = [0.0; laservs::internal::model::Metric::ALL.len()];
            metrics[0] = n_laws as f32 * (i as f32 * 0.5);
            metrics[1] = j as f32;
            out.push(TrialResult {
                failure: i * n_laws + j as u32,
                converged: *law as u32,
                present: i,
                recorded: n_laws,
                metrics,
            });
        }
    }
    out
}

use laservs::internal::cpu::rng::PHILOX_KNOWN_ANSWERS as KAT;

/// 10 000 (counter, key) cases whose words come from the CPU generator itself.
fn random_cases() -> Vec<([u32; 4], [u32; 2])> {
    (0..10_000u32)
        .map(|i| {
            let a = philox4x32_10([i, 0xC0FFEE, 0, 1], [0x1234_5678, 0x9abc_def0]);
            let b = philox4x32_10([i, 0xC0FFEE, 0, 2], [0x1234_5678, 0x9abc_def0]);
            (a, [b[0], b[1]])
        })
        .collect()
}

fn check_philox(runner: &Runner) {
    let cases: Vec<_> = KAT.iter().map(|&(c, k, _)| (c, k)).collect();
    let want: Vec<_> = KAT.iter().map(|&(_, _, w)| w).collect();
    assert_eq!(
        runner.philox(&cases).unwrap(),
        want,
        "Random123 known answers"
    );
    for (c, k, w) in KAT {
        assert_eq!(philox4x32_10(c, k), w);
    }
    let cases = random_cases();
    let gpu = runner.philox(&cases).unwrap();
    assert_eq!(gpu.len(), cases.len());
    for (i, (&(c, k), g)) in cases.iter().zip(&gpu).enumerate() {
        assert_eq!(
            *g,
            philox4x32_10(c, k),
            "case {i}: counter {c:08x?} key {k:08x?}"
        );
    }
    assert_eq!(runner.philox(&[]).unwrap(), Vec::<[u32; 4]>::new());
}

fn select_finds_an_adapter_here() {
    let Ok(Some(gpu)) = device::select(Choice::Auto) else {
        // Without an adapter, a required GPU is an error that says what to install.
        let e = device::select(Choice::Gpu)
            .err()
            .expect("Choice::Gpu without an adapter")
            .to_string();
        assert!(e.contains("mesa-vulkan-drivers"), "{e}");
        return;
    };
    let all = device::adapters();
    assert!(
        all.iter().any(|a| a.name == gpu.info.name),
        "{:?} not among {all:?}",
        gpu.info
    );
    eprintln!("adapter: {}", device::describe(&gpu.info));
    let text = device::describe(&gpu.info);
    assert!(
        text.starts_with(&gpu.info.name) && text.contains(&format!("{:?}", gpu.info.backend)),
        "{text}"
    );
    // Hardware is preferred: a software adapter is chosen only when there is no hardware one.
    if !device::is_hardware(&gpu.info) {
        assert!(
            all.iter().all(|a| !device::is_hardware(a)),
            "software chosen over hardware: {all:?}"
        );
    }
    drop(gpu);
    let required = device::select(Choice::Gpu).unwrap();
    assert!(required.is_some());
    assert!(required.unwrap().limits.max_storage_buffer_binding_size >= 128 << 20);
}

fn philox_on_the_gpu_equals_the_cpu() {
    let runner = test_runner();
    check_philox(&runner);
}

/// The real program, in the variant the device gets and in the 32-bit one: each compiles on
/// this device and its generator is bit-exact with the CPU's.
fn real_program_compiles_and_its_philox_matches() {
    use laservs::internal::gpu::shader::{Integers, source};
    let gpu = open_gpu();
    let best = Integers::of(&gpu.device);
    if best == Integers::Int32 {
        eprintln!("NOTE: this device has no SHADER_INT64; only the 32-bit generator is tested");
    }
    let runner = Runner::new(gpu, &source(best)).unwrap_or_else(|e| panic!("{e}"));
    check_philox(&runner);
    if best == Integers::Int64 {
        let gpu = open_gpu();
        let runner = Runner::new(gpu, &source(Integers::Int32)).unwrap_or_else(|e| panic!("{e}"));
        check_philox(&runner);
    }
}

fn batching_keeps_every_item_in_order() {
    let runner = test_runner();
    let n = 1000;
    let input = trials(n);
    let want = expected(n, &LAWS);
    let capacity = runner.batch_capacity(LAWS.len() as u32);
    assert!(capacity >= n, "capacity {capacity}");
    let all = runner.run(&input, &LAWS).unwrap();
    assert_eq!(all.len(), input.len() * LAWS.len());
    assert_eq!(all, want);
    for batch in [1, 7, 64, 1000, capacity] {
        let got = runner.run_batched(&input, &LAWS, batch).unwrap();
        assert!(
            got == want,
            "batch {batch}: first difference at {:?}",
            got.iter().zip(&want).position(|(a, b)| a != b)
        );
    }
    // The number of laws and every law code arrive, in any order; a law listed twice is refused
    // (each law's dispatch writes its own slot).
    let six = [
        Law::TrifocalPrinted,
        Law::Trifocal,
        Law::EpipolarPrinted,
        Law::Epipolar,
        Law::Alternate,
        Law::Standard,
    ];
    assert_eq!(
        runner.run_batched(&input[..100], &six, 33).unwrap(),
        expected(100, &six)
    );
    let twice = runner
        .run(&input[..10], &[Law::Epipolar, Law::Epipolar])
        .unwrap_err()
        .to_string();
    assert!(twice.contains("twice"), "{twice}");
    assert_eq!(runner.run(&[], &LAWS).unwrap(), vec![]);
}

/// With a small `max_compute_workgroups_per_dimension` every dispatch is a 2D grid, and
/// with a small storage binding limit the capacity follows the buffer sizes.
fn two_dimensional_grid_and_small_limits() {
    let mut gpu = open_gpu();
    gpu.limits.max_compute_workgroups_per_dimension = 4;
    let runner = Runner::new(gpu, &test_wgsl()).unwrap();
    // 4 x 4 workgroups of 64: 1024 items, 341 trials of 3 laws.
    assert_eq!(runner.batch_capacity(3), 341);
    assert_eq!(runner.batch_capacity(1), 1024);
    let input = trials(1000);
    let want = expected(1000, &LAWS);
    assert_eq!(runner.run(&input, &LAWS).unwrap(), want);
    for batch in [5, 100, 341] {
        assert_eq!(
            runner.run_batched(&input, &LAWS, batch).unwrap(),
            want,
            "batch {batch}"
        );
    }
    assert!(runner.run_batched(&input, &LAWS, 342).is_err());

    let mut gpu = open_gpu();
    let trial_size = std::mem::size_of::<Trial>() as u64;
    gpu.limits.max_storage_buffer_binding_size = 10 * trial_size + 5;
    let runner = Runner::new(gpu, &test_wgsl()).unwrap();
    assert_eq!(runner.batch_capacity(1), 10);
    // Results (at most 8 x 48 bytes a trial) never bind before trials (864 bytes).
    assert_eq!(runner.batch_capacity(8), 10);
    assert_eq!(runner.run(&input, &LAWS).unwrap(), want);
}

fn default_capacity_respects_the_budget() {
    let runner = test_runner();
    let l = &runner.gpu().limits;
    let per_buffer = l
        .max_storage_buffer_binding_size
        .min(l.max_buffer_size)
        .min(256 << 20);
    for n_laws in 1..=8u32 {
        let cap = u64::from(runner.batch_capacity(n_laws));
        assert!(cap >= 1);
        assert!(cap * std::mem::size_of::<Trial>() as u64 <= per_buffer);
        assert!(cap * u64::from(n_laws) * std::mem::size_of::<TrialResult>() as u64 <= per_buffer);
        let cap1 = cap + 1;
        let fits = cap1 * (std::mem::size_of::<Trial>() as u64) <= per_buffer
            && cap1 * u64::from(n_laws) * std::mem::size_of::<TrialResult>() as u64 <= per_buffer;
        assert!(!fits, "capacity {cap} for {n_laws} laws is not the largest");
    }
}

#[derive(Debug, PartialEq)]
enum Event {
    Prepare(std::ops::Range<u32>),
    Consume(std::ops::Range<u32>),
}

/// `prepare` of batch k+1 happens before batch k is consumed; every range comes once, in order.
/// Writes the test trials of `r` into `into`.
fn write(r: std::ops::Range<u32>, into: &mut Records) -> anyhow::Result<Needs> {
    let trials: Vec<Trial> = r.map(trial).collect();
    Ok(into.fill(&trials))
}

fn streaming_overlaps_and_keeps_order() {
    let runner = test_runner();
    let n = 103;
    let events = Mutex::new(Vec::new());
    let mut got = Vec::new();
    runner
        .run_streamed(
            n,
            &LAWS,
            10,
            |r, mut into| {
                events.lock().unwrap().push(Event::Prepare(r.clone()));
                assert_eq!(into.len(), r.len(), "one record per trial of {r:?}");
                write(r, &mut into)
            },
            |r, results| {
                assert_eq!(results.len(), r.len() * LAWS.len());
                events.lock().unwrap().push(Event::Consume(r));
                got.extend(results);
                Ok(())
            },
        )
        .unwrap();
    assert_eq!(got, expected(n, &LAWS));
    let events = events.into_inner().unwrap();
    let ranges: Vec<_> = (0..11).map(|k| k * 10..(k * 10 + 10).min(n)).collect();
    let prepared: Vec<_> = events
        .iter()
        .filter_map(|e| {
            if let Event::Prepare(r) = e {
                Some(r.clone())
            } else {
                None
            }
        })
        .collect();
    let consumed: Vec<_> = events
        .iter()
        .filter_map(|e| {
            if let Event::Consume(r) = e {
                Some(r.clone())
            } else {
                None
            }
        })
        .collect();
    assert_eq!(prepared, ranges);
    assert_eq!(consumed, ranges);
    let at = |e: Event| events.iter().position(|x| *x == e).unwrap();
    for k in 0..10 {
        assert!(
            at(Event::Prepare(ranges[k + 1].clone())) < at(Event::Consume(ranges[k].clone())),
            "batch {k}: {events:?}"
        );
    }
}

fn closure_and_argument_errors_are_err() {
    let runner = test_runner();
    let ok = |r: std::ops::Range<u32>, mut into: Records| write(r, &mut into);
    let e = runner.run_streamed(
        50,
        &LAWS,
        10,
        |r, into| {
            if r.start == 20 {
                Err(anyhow::anyhow!("boom"))
            } else {
                ok(r, into)
            }
        },
        |_, _| Ok(()),
    );
    assert_eq!(e.map_err(|e| e.to_string()), Err("boom".to_string()));
    let e = runner.run_streamed(50, &LAWS, 10, ok, |r, _| {
        if r.start == 30 {
            Err(anyhow::anyhow!("full"))
        } else {
            Ok(())
        }
    });
    assert_eq!(e.map_err(|e| e.to_string()), Err("full".to_string()));
    assert!(
        runner
            .run_streamed(50, &LAWS, 0, ok, |_, _| Ok(()))
            .is_err()
    );
    assert!(runner.run_streamed(50, &[], 10, ok, |_, _| Ok(())).is_err());
    assert!(
        runner
            .run_streamed(50, &[Law::Standard; 9], 10, ok, |_, _| Ok(()))
            .is_err()
    );
    // The runner is still usable afterwards.
    assert_eq!(runner.run(&trials(20), &LAWS).unwrap(), expected(20, &LAWS));
}

fn shader_errors_are_err_not_panics() {
    let gpu = open_gpu();
    let broken = test_wgsl().replace("let i = gid.x;", "let i = gid.x");
    let e = Runner::new(gpu, &broken)
        .err()
        .expect("a syntax error must be an Err")
        .to_string();
    eprintln!("{e}");
    assert!(
        e.contains("rng_test") || e.to_lowercase().contains("expected"),
        "{e}"
    );

    let gpu = open_gpu();
    let no_entry = test_wgsl().replace("fn rng_test(", "fn rng_other(");
    let e = Runner::new(gpu, &no_entry)
        .err()
        .expect("a missing entry point must be an Err");
    eprintln!("{e}");

    // run_trials' general variant is compiled on a thread of its own: its rejection is an
    // Err of the first run (before any result), or of `new`, never a panic or a result.
    let gpu = open_gpu();
    let no_trials = test_wgsl().replace("fn run_trials(", "fn run_other(");
    assert_ne!(no_trials, test_wgsl());
    let e = Runner::new(gpu, &no_trials)
        .and_then(|r| r.run(&trials(3), &[Law::Standard]))
        .expect_err("a missing run_trials must be an Err")
        .to_string();
    eprintln!("{e}");
    assert!(e.contains("run_trials") || e.contains("rejected"), "{e}");
}

fn main() -> std::process::ExitCode {
    common::harness::prepare();
    let gpu = common::gpu_need();
    let mut tests = crate::tests![
        philox_on_the_gpu_equals_the_cpu,
        real_program_compiles_and_its_philox_matches,
        batching_keeps_every_item_in_order,
        two_dimensional_grid_and_small_limits,
        default_capacity_respects_the_budget,
        streaming_overlaps_and_keeps_order,
        closure_and_argument_errors_are_err,
        shader_errors_are_err_not_panics,
    ]
    .into_iter()
    .map(|t| t.needs(&gpu))
    .collect::<Vec<_>>();
    // It checks the error without an adapter, and the adapter with one: it always runs.
    tests.extend(crate::tests![select_finds_an_adapter_here]);
    common::harness::run(tests)
}
