//! The conformance suite (docs/laws.md, "What every law must pass"): every law of the registry
//! (`Law::ALL`) passes the same checks, with no code of its own here.
//!
//! 1. Both backends agree on the check campaign (configs/check.toml, the law alone) within
//!    `laservs check`'s bounds.
//! 2. On the paper rig, nominal, it converges, unless the registry marks it a negative control
//!    (then it must not); its rate and straightness are printed.
//! 3. Its `reads` row, measured, is what the registry declares: every law reads the cameras'
//!    pose, intrinsics and lens; the plane only if `Law::reads_plane`, the encoder only if
//!    `Law::reads_encoder`.
//! 4. With exact beliefs and no noise it converges from every start and to every target on
//!    8° cones (negative controls excepted).
//!
//! A law that returns NaN, a test-only WGSL variant of `standard-mean`, fails check 1 and is
//! reported as `non_finite` (never as converged).

mod common;

use common::{harness, with_controllers};
use laservs::internal::campaign::plan::{Overrides, plan};
use laservs::internal::campaign::run::Preparer;
use laservs::internal::check::compare_backends;
use laservs::internal::claims::reads::{PROBES, measure};
use laservs::internal::config::LoadedConfig;
use laservs::internal::engine::Engine;
use laservs::internal::model::{Failure, Law};
use std::path::Path;

/// 1: CPU and `gpu` agree on the check campaign for `law`.
fn backends_agree(law: Law, gpu: &Engine) -> Result<(), String> {
    let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/check.toml"));
    let source = std::fs::read_to_string(path).unwrap();
    let cfg = common::load(&with_controllers(&source, &[law]));
    let over = Overrides {
        trials: Some(2000),
        ..Overrides::default()
    };
    let plan = plan(&cfg, path, &over).map_err(|e| e.to_string())?;
    let c = compare_backends(&cfg, &plan, gpu, 1.0, &|_| {}).map_err(|e| format!("{e:#}"))?;
    if c.result.passes() {
        Ok(())
    } else {
        Err(format!(
            "backends disagree:\n{}",
            c.result.report(c.tolerance_px)
        ))
    }
}

/// 2: nominal on the paper rig, on `engine`.
fn nominal(law: Law, engine: &Engine) -> Result<(), String> {
    let cfg = common::load(&with_controllers(&common::paper_source(), &[law]));
    let sc =
        laservs::internal::resolve::single(&cfg, 0, laservs::internal::resolve::Calibration::Exact)
            .map_err(|e| e.to_string())?;
    let m = engine.run(&[sc], &[law]).map_err(|e| e.to_string())?[0][0];
    eprintln!(
        "{law}: nominal {:?}, rate {:?} /s, straightness {:?} px",
        m.failure, m.rate, m.straightness_px
    );
    match (law.is_negative_control(), m.converged) {
        (false, true) | (true, false) => Ok(()),
        (false, false) => Err(format!("does not converge nominally: {:?}", m.failure)),
        (true, true) => Err("a negative control converges".into()),
    }
}

/// 3: the measured reads row against the registry's declaration.
fn reads_as_declared(law: Law) -> Result<(), String> {
    let source = common::paper_on_cones(&with_controllers(&common::paper_source(), &[law]));
    let reads = measure(&common::load(&source), &PROBES, 12).map_err(|e| e.to_string())?;
    for (p, probe) in reads.probes.iter().enumerate() {
        let key = probe.key.name();
        let declared = match key {
            "perturb.normal_deg" | "perturb.distance_scale" => law.reads_plane(),
            "sensor.encoder_noise_rad" => law.reads_encoder(),
            _ => true,
        };
        let changed = reads.changed[0][p];
        if declared != (changed > 0) {
            return Err(format!(
                "{key}: changed {changed}/12 trials, but the registry says it is {}read",
                if declared { "" } else { "not " }
            ));
        }
    }
    Ok(())
}

/// 4: exact beliefs, no noise, starts and targets on 8° cones: every trial converges.
fn exact_calibration_converges(law: Law) -> Result<(), String> {
    if law.is_negative_control() {
        return Ok(());
    }
    let source = common::paper_on_cones(&with_controllers(&common::paper_source(), &[law]));
    let cfg: LoadedConfig = common::load(&source);
    let over = Overrides {
        trials: Some(60),
        ..Overrides::default()
    };
    let plan = plan(&cfg, Path::new("exact.toml"), &over).map_err(|e| e.to_string())?;
    let preparer = Preparer::new(&cfg, &plan).map_err(|e| e.to_string())?;
    let scenarios: Vec<_> = (0..60)
        .map(|t| preparer.scenario(0, t))
        .collect::<Result<_, _>>()
        .map_err(|e| e.to_string())?;
    let m = Engine::Cpu
        .run(&scenarios, &[law])
        .map_err(|e| e.to_string())?;
    let failed: Vec<_> = m
        .iter()
        .filter(|r| !r[0].converged)
        .map(|r| r[0].failure)
        .collect();
    match failed.is_empty() {
        true => Ok(()),
        false => Err(format!(
            "{} of 60 exact trials fail: {failed:?}",
            failed.len()
        )),
    }
}

/// Every check for `law`, with `gpu` as the GPU backend: the failures, named.
fn conformance(law: Law, gpu: &Engine) -> Vec<String> {
    let checks: [(&str, Result<(), String>); 5] = [
        ("backends agree", backends_agree(law, gpu)),
        ("nominal on the CPU", nominal(law, &Engine::Cpu)),
        ("nominal on the GPU", nominal(law, gpu)),
        ("reads as declared", reads_as_declared(law)),
        (
            "exact calibration converges",
            exact_calibration_converges(law),
        ),
    ];
    checks
        .into_iter()
        .filter_map(|(name, r)| r.err().map(|e| format!("{law}: {name}: {e}")))
        .collect()
}

fn gpu() -> Engine {
    Engine::select(laservs::internal::config::Backend::Gpu).unwrap()
}

fn every_law_of_the_registry_conforms() {
    let gpu = gpu();
    let failures: Vec<String> = Law::ALL
        .iter()
        .flat_map(|&l| conformance(l, &gpu))
        .collect();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The shipped program with `standard-mean` returning NaN.
fn broken_standard_mean() -> Engine {
    use laservs::internal::gpu::{device, runner::Runner, shader};
    let gpu = device::select(device::Choice::Gpu)
        .unwrap()
        .expect("a GPU adapter");
    let shipped = shader::source(shader::Integers::of(&gpu.device));
    let call = "return LawResult(standard_mean(z_hat, m0, goal0, pd0, cam0, plane), FAILURE_NONE);";
    assert_eq!(
        shipped.matches(call).count(),
        1,
        "the standard-mean case moved"
    );
    let variant = shipped.replace(
        call,
        "let nan = bitcast<f32>(0x7fc00000u); return LawResult(vec3<f32>(nan), FAILURE_NONE);",
    );
    Engine::Gpu(Box::new(Runner::new(gpu, &variant).unwrap()))
}

fn a_law_that_returns_nan_fails_the_suite() {
    let broken = broken_standard_mean();
    let failures = conformance(Law::StandardMean, &broken);
    assert!(
        failures.iter().any(|f| f.contains("backends agree")),
        "{failures:?}"
    );
    assert!(
        failures.iter().any(|f| f.contains("nominal on the GPU")),
        "{failures:?}"
    );
    let sc = common::scenario(&common::paper_source());
    let m = broken.run(&[sc], &[Law::StandardMean]).unwrap()[0][0];
    assert_eq!((m.failure, m.converged), (Failure::NonFinite, false));
    // The other laws of the variant program are untouched.
    assert!(conformance(Law::Standard, &broken).is_empty());
}

fn nominal_runs_use_the_cpu_too() {
    // Without a GPU the CPU-only checks still hold every law (and CI has lavapipe).
    for law in Law::ALL {
        nominal(law, &Engine::Cpu).unwrap_or_else(|e| panic!("{law}: {e}"));
        reads_as_declared(law).unwrap_or_else(|e| panic!("{law}: {e}"));
    }
}

fn main() -> std::process::ExitCode {
    harness::prepare();
    let gpu = common::gpu_need();
    let mut tests = tests![nominal_runs_use_the_cpu_too];
    tests.extend(
        tests![
            every_law_of_the_registry_conforms,
            a_law_that_returns_nan_fails_the_suite
        ]
        .into_iter()
        .map(|t| t.needs(&gpu)),
    );
    harness::run(tests)
}
