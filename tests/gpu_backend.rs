//! The WGSL backend against the f64 CPU reference: the reference table, trial-by-trial agreement
//! over every law, surface, noise and perturbation class, a deliberately wrong shader that the
//! comparison must catch, and campaign statistics that agree within their intervals.

mod common;

use laservs::internal::campaign::{self, plan::Overrides};
use laservs::internal::check::compare_backends;
use laservs::internal::config::{Backend, LoadedConfig};
use laservs::internal::engine::Engine;
use laservs::internal::model::{Failure, Law};
use std::path::Path;

/// The engine on the best adapter; the harness runs the tests that call this only where there
/// is one (in CI, `CI=true`, a missing adapter fails the harness).
fn gpu() -> Engine {
    Engine::select(Backend::Gpu).expect("the harness checked that there is an adapter")
}

/// Within 1e-3 relative, or 1e-3 px absolute: f32 pixels near 400 px carry ~3e-5 px of
/// rounding, so a final error of 0.01 px cannot be matched to 1e-5 px.
fn close(got: f64, want: f64) -> bool {
    (got - want).abs() <= 1e-3 * want.abs() + 1e-3
}

/// docs/model.md's reference numbers from the GPU: e(0.1 s) as the final error of a 100-step run.
fn reference_table_on_the_gpu() {
    let engine = gpu();
    let full = common::scenario(&common::paper_source());
    let short = common::scenario(&common::paper_with(&[("steps = 1000", "steps = 100")]));
    let laws: Vec<Law> = Law::ALL.to_vec();
    let m = engine.run(&[full, short], &laws).unwrap();
    for (law, _, e01, e1, straight, t90) in &common::REFERENCE_TABLE {
        let j = laws.iter().position(|l| l == law).unwrap();
        let (f, s) = (&m[0][j], &m[1][j]);
        assert!(
            close(s.final_error_px.unwrap(), *e01),
            "{law}: e(0.1 s) = {:?}",
            s.final_error_px
        );
        assert!(
            close(f.final_error_px.unwrap(), *e1),
            "{law}: e(1 s) = {:?}",
            f.final_error_px
        );
        assert!(
            close(f.straightness_px.unwrap(), *straight),
            "{law}: straightness {:?}",
            f.straightness_px
        );
        assert!(close(f.t90_s.unwrap(), *t90), "{law}: t90 {:?}", f.t90_s);
    }
    let j_printed = laws
        .iter()
        .position(|l| *l == Law::TrifocalPrinted)
        .unwrap();
    assert!(
        matches!(
            m[0][j_printed].failure,
            Failure::LeftFov | Failure::Diverged
        ),
        "{:?}",
        m[0][j_printed].failure
    );
}

fn check_plan(trials: u32) -> (LoadedConfig, campaign::plan::Plan) {
    let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/check.toml"));
    let cfg = LoadedConfig::read(path).unwrap();
    let over = Overrides {
        trials: Some(trials),
        ..Overrides::default()
    };
    let plan = campaign::plan::plan(&cfg, path, &over).unwrap();
    (cfg, plan)
}

/// 10^4 trials x six laws over all four surfaces with motion, pixel and encoder noise, latency
/// and every calibration error: the bounds of `check` hold, and every outcome split is a
/// trial whose final error sits near the tolerance or a surface-contact case.
fn backends_agree_trial_by_trial() {
    let engine = gpu();
    let (cfg, plan) = check_plan(10_000);
    let c = compare_backends(&cfg, &plan, &engine, 1.0, &|_| {}).unwrap();
    let report = c.result.report(c.tolerance_px);
    eprintln!("{report}");
    assert_eq!(c.result.pairs, 60_000);
    assert!(c.result.passes(), "{report}");
    // The campaign exercises what it claims to.
    assert!(
        c.result.both_converged > 10_000 && c.result.disagreements.len() < 60,
        "{report}"
    );
}

/// Incoherent targets (`task.target_noise_px` up to 8 px per camera) on configs/check.toml: the
/// GPU gives each camera the same moved target as the CPU reference, trial by trial.
fn incoherent_targets_agree_between_backends() {
    let engine = gpu();
    let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/check.toml"));
    let source = std::fs::read_to_string(path).unwrap();
    assert!(source.contains("[task]\n"));
    let source = source.replacen(
        "[task]\n",
        "[task]\ntarget_noise_px = { uniform = [0.0, 8.0] }\n",
        1,
    );
    let cfg = LoadedConfig::parse(&source).unwrap();
    let over = Overrides {
        trials: Some(1000),
        ..Overrides::default()
    };
    let plan = campaign::plan::plan(&cfg, path, &over).unwrap();
    let c = compare_backends(&cfg, &plan, &engine, 1.0, &|_| {}).unwrap();
    let report = c.result.report(c.tolerance_px);
    eprintln!("{report}");
    assert_eq!(c.result.pairs, 6000);
    assert!(c.result.passes(), "{report}");
    // The metrics of incoherent targets were compared (every trial that ended without failure).
    assert!(c.result.incoherent_total >= 4000, "{report}");
    // The trifocal law cannot reach both given targets: fewer trials converge than without.
    let plain_cfg = LoadedConfig::read(path).unwrap();
    let plain_plan = campaign::plan::plan(&plain_cfg, path, &over).unwrap();
    let plain = compare_backends(&plain_cfg, &plain_plan, &engine, 1.0, &|_| {}).unwrap();
    assert!(
        c.result.both_converged + 300 < plain.result.both_converged,
        "{} converged with incoherent targets, {} without",
        c.result.both_converged,
        plain.result.both_converged
    );
}

/// A shader variant with λ scaled by 1.05 must fail the comparison: a check that cannot fail
/// is worse than none.
fn a_wrong_gain_on_the_gpu_is_caught() {
    let engine = gpu();
    let (cfg, plan) = check_plan(500);
    let good = compare_backends(&cfg, &plan, &engine, 1.0, &|_| {}).unwrap();
    assert!(good.result.passes(), "{}", good.result.report(0.5));
    let bad = compare_backends(&cfg, &plan, &engine, 1.05, &|_| {}).unwrap();
    assert!(
        !bad.result.passes(),
        "a 5 % gain error went unnoticed:\n{}",
        bad.result.report(0.5)
    );
    // The tail rate scales with the gain, so its own bound catches it too.
    assert!(
        bad.result.tail_total > 100
            && bad.result.tail_rate() < laservs::internal::check::TAIL_RATE_BOUND,
        "a 5 % gain error left the tail rates within their bound:\n{}",
        bad.result.report(0.5)
    );
    let flipped = compare_backends(&cfg, &plan, &engine, -1.0, &|_| {}).unwrap();
    assert!(!flipped.result.passes());
}

/// The same campaign on both backends: success rates agree within their 95 % intervals.
fn campaign_statistics_agree_between_backends() {
    let path = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/configs/robustness.toml"
    ));
    let cfg = LoadedConfig::read(path).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let run = |backend: Backend, out: &str| {
        let over = Overrides {
            out: Some(dir.path().join(out)),
            trials: Some(1000),
            backend: Some(backend),
            ..Overrides::default()
        };
        campaign::run(&cfg, path, &over, true)
            .unwrap()
            .summary
            .to_json()
    };
    let cpu = run(Backend::Cpu, "cpu");
    let gpu = run(Backend::Gpu, "gpu");
    assert_eq!(cpu["backend"], "cpu");
    assert_eq!(gpu["backend"], "gpu");
    assert!(gpu["adapter"]["name"].is_string());
    for law in ["standard", "alternate", "epipolar", "trifocal"] {
        let (a, b) = (
            &cpu["points"][0]["controllers"][law],
            &gpu["points"][0]["controllers"][law],
        );
        let (ra, rb) = (
            a["success_rate"].as_f64().unwrap(),
            b["success_rate"].as_f64().unwrap(),
        );
        let (lo, hi) = (
            a["success_ci95"][0].as_f64().unwrap(),
            a["success_ci95"][1].as_f64().unwrap(),
        );
        assert!(
            (lo..=hi).contains(&rb),
            "{law}: gpu {rb} outside cpu's [{lo}, {hi}] (cpu {ra})"
        );
        let (sa, sb) = (
            a["metrics"]["settle_time_s"]["p50"].as_f64().unwrap(),
            b["metrics"]["settle_time_s"]["p50"].as_f64().unwrap(),
        );
        assert!(
            (sa - sb).abs() <= 0.002,
            "{law}: median settle {sa} vs {sb}"
        );
    }
}

/// Batches without bumps run a variant of the program without the bumps root finder; the
/// trials they share with a mixed batch get the same results from both variants.
fn specialised_and_general_programs_agree() {
    let Engine::Gpu(runner) = gpu() else {
        panic!("Backend::Gpu selects a GPU engine");
    };
    let (cfg, plan) = check_plan(400);
    let scenarios: Vec<_> = (0..400)
        .map(|t| campaign::run::prepare_trial(&cfg, &plan, 0, t).unwrap().0)
        .collect();
    let trials: Vec<_> = scenarios
        .iter()
        .map(laservs::internal::gpu::layout::Trial::pack)
        .collect();
    let (bumps, smooth): (Vec<_>, Vec<_>) = trials
        .iter()
        .partition(|t| t.surface.kind == laservs::internal::gpu::layout::SURFACE_BUMPS);
    assert!(!bumps.is_empty() && smooth.len() > 100);
    let mixed: Vec<_> = smooth.iter().chain(&bumps[..1]).copied().copied().collect();
    let smooth: Vec<_> = smooth.into_iter().copied().collect();
    let laws = [Law::Epipolar, Law::Trifocal];
    let alone = runner.run(&smooth, &laws).unwrap();
    let together = runner.run(&mixed, &laws).unwrap();
    assert_eq!(alone[..], together[..alone.len()]);
}

/// Tracking runs in its own variant of the program: a circle and a line on the GPU agree with
/// the CPU, and a regulation trial gets the same result alone or batched with a tracking one.
fn tracking_on_the_gpu() {
    let engine = gpu();
    let circle = common::scenario(&common::paper_with(&[(
        "target = [0.10, -0.08, 1.0]",
        "kind = \"tracking\"\npath = \"circle\"\ncenter = [0.0, 0.0, 1.0]\nradius_mm = 3.0\nspeed_mm_s = 10.0",
    )]));
    let line = common::scenario(&common::paper_with(&[(
        "target = [0.10, -0.08, 1.0]",
        "kind = \"tracking\"\npath = \"line\"\ntarget = [-0.05, 0.0, 1.0]\ndirection = [1.0, 0.2, 0.0]\nspeed_mm_s = 4.0",
    )]));
    let regulation = common::scenario(&common::paper_source());
    let laws = [Law::Standard, Law::Epipolar, Law::Trifocal];
    let gpu = engine
        .run(&[circle.clone(), line.clone(), regulation.clone()], &laws)
        .unwrap();
    let cpu = Engine::Cpu
        .run(&[circle, line, regulation.clone()], &laws)
        .unwrap();
    for i in 0..2 {
        for j in 0..laws.len() {
            let (g, c) = (&gpu[i][j], &cpu[i][j]);
            assert_eq!(g.failure, c.failure, "{i} {}: {g:?} vs {c:?}", laws[j]);
            // The epipolar law lags a moving target by more than the tolerance (its in-plane
            // term is a projection): it never settles, on either backend.
            assert_eq!(g.tracking_rms_px.is_some(), c.tracking_rms_px.is_some());
            if let (Some(gr), Some(cr)) = (g.tracking_rms_px, c.tracking_rms_px) {
                assert!(
                    (gr - cr).abs() <= 1e-3 + 1e-3 * cr,
                    "{i} {}: rms {gr} vs {cr}",
                    laws[j]
                );
            }
            assert!((g.final_error_px.unwrap() - c.final_error_px.unwrap()).abs() < 1e-3);
        }
    }
    let alone = engine.run(&[regulation], &laws).unwrap();
    assert_eq!(alone[0], gpu[2]);
}

/// Trajectories recorded on the GPU follow the CPU reference's step by step: the paper rig
/// with every law, and a noisy, late, perturbed trial of `check.toml` per surface kind (so the
/// recorded measurements carry the same Philox noise). The recorded metrics (the general
/// program) equal those of the specialised programs, batched and alone.
fn gpu_trajectories_follow_the_reference() {
    let engine = gpu();
    let (cfg, plan) = check_plan(40);
    let mut scenarios = vec![common::scenario(&common::paper_source())];
    scenarios.extend((0..40).map(|t| campaign::run::prepare_trial(&cfg, &plan, 0, t).unwrap().0));
    assert!(
        scenarios
            .iter()
            .any(|s| s.sensor.pixel_noise_px > 0.0 && s.sensor.latency_frames > 0)
    );
    let near = |a: f64, b: f64, tol: f64| (a - b).abs() <= tol * (1.0 + b.abs());
    let mut compared = 0;
    for law in Law::ALL {
        let gpu = engine.record(&scenarios, law).unwrap();
        let cpu = Engine::Cpu.record(&scenarios, law).unwrap();
        let plain = engine.run(&scenarios, &[law]).unwrap();
        for (i, ((gm, gt), (cm, ct))) in gpu.iter().zip(&cpu).enumerate() {
            assert_eq!(
                *gm, plain[i][0],
                "{law} trial {i}: recording changed the metrics"
            );
            // Alone, a trial runs on the program specialised for it alone (no noise, latency
            // or bumps code unless it has them): still the same metrics.
            if i < 8 {
                let alone = engine
                    .run(std::slice::from_ref(&scenarios[i]), &[law])
                    .unwrap();
                assert_eq!(*gm, alone[0][0], "{law} trial {i} alone");
            }
            if gm.failure != cm.failure {
                continue; // an outcome split, which `check` accounts for
            }
            assert_eq!(gt.len(), ct.len(), "{law} trial {i}");
            for (g, c) in gt.iter().zip(ct) {
                let at = format!("{law} trial {i} step {}", c.k);
                assert_eq!((g.k, g.omega.is_some()), (c.k, c.omega.is_some()), "{at}");
                assert!(near(g.t, c.t, 1e-6), "{at}");
                // A diverging law amplifies f32 rounding; compare while the error is bounded.
                if c.error_px > 50.0 * ct[0].error_px.max(1.0) {
                    break;
                }
                assert!(
                    near(g.error_px, c.error_px, 2e-3),
                    "{at}: {} vs {}",
                    g.error_px,
                    c.error_px
                );
                for cam in 0..2 {
                    for (name, gp, cp) in [
                        ("true", g.p_true[cam], c.p_true[cam]),
                        ("measured", g.p_meas[cam], c.p_meas[cam]),
                        ("target", g.p_target[cam], c.p_target[cam]),
                    ] {
                        assert_eq!(gp.is_some(), cp.is_some(), "{at}: {name} {cam}");
                        if let (Some(gp), Some(cp)) = (gp, cp) {
                            assert!((gp - cp).norm() < 0.05, "{at}: {name} {cam}: {gp} vs {cp}");
                        }
                    }
                }
                assert!((g.z - c.z).norm() < 1e-5, "{at}: z");
                if let (Some(gw), Some(cw)) = (g.omega, c.omega) {
                    assert!(
                        (gw - cw).norm() <= 1e-3 * (1.0 + cw.norm()),
                        "{at}: omega {gw} vs {cw}"
                    );
                }
                compared += 1;
            }
        }
    }
    assert!(compared > 100_000, "{compared} steps compared");
}

/// Three shards on the GPU, merged, give the unsharded GPU run's table and summary.
fn gpu_shards_merge_to_the_unsharded_run() {
    use laservs::internal::campaign::plan::Shard;
    use laservs::internal::campaign::shard;
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/rotation_sweep.toml");
    let cfg = LoadedConfig::read(&path).unwrap();
    let root = tempfile::tempdir().unwrap();
    let over = |out: &Path, shard| Overrides {
        out: Some(out.to_path_buf()),
        trials: Some(40),
        backend: Some(Backend::Gpu),
        shard,
        ..Overrides::default()
    };
    let whole = root.path().join("whole");
    campaign::run(&cfg, &path, &over(&whole, None), true).unwrap();
    let dirs: Vec<_> = (0..3)
        .map(|index| {
            let dir = root.path().join(format!("s{index}"));
            shard::run(
                &cfg,
                &path,
                &over(&dir, Some(Shard { index, count: 3 })),
                true,
            )
            .unwrap();
            dir
        })
        .collect();
    let merged = root.path().join("merged");
    shard::merge(&merged, &dirs, false).unwrap();
    assert!(
        std::fs::read(merged.join("trials.parquet")).unwrap()
            == std::fs::read(whole.join("trials.parquet")).unwrap()
    );
    let summary = |dir: &Path| common::summary_without_run(&dir.join("summary.json"));
    assert_eq!(summary(&merged), summary(&whole));
    assert_eq!(summary(&merged)["backend"], "gpu");
}

/// A GPU run killed part way (the fault hook, after 7 of 25 parts: inside point 1) and
/// resumed on the GPU writes the table of an uninterrupted GPU run, byte for byte: a trial's
/// f32 results do not depend on the block it ran in.
fn a_killed_gpu_run_resumes_to_the_same_table() {
    let root = tempfile::tempdir().unwrap();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/rotation_sweep.toml");
    let source = std::fs::read_to_string(&path).unwrap().replacen(
        "trials = 500",
        "trials = 500\nrow_group_trials = 8",
        1,
    );
    let cfg = root.path().join("rotation_sweep.toml");
    std::fs::write(&cfg, source).unwrap();
    let run = |out: &Path, extra: &[&str], fault: Option<&str>| {
        let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_laservs"));
        c.arg("run")
            .arg(&cfg)
            .arg("--out")
            .arg(out)
            .args(["--trials", "40", "--backend", "gpu", "--quiet"])
            .args(extra)
            .env_remove(laservs::internal::output::FAULT);
        if let Some(f) = fault {
            c.env(laservs::internal::output::FAULT, f);
        }
        c.output().unwrap()
    };
    let whole = root.path().join("whole");
    let o = run(&whole, &[], None);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let killed = root.path().join("killed");
    assert!(!run(&killed, &[], Some("part:7")).status.success());
    let o = run(&killed, &["--resume"], None);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("7 of 25 parts"));
    assert!(
        std::fs::read(killed.join("trials.parquet")).unwrap()
            == std::fs::read(whole.join("trials.parquet")).unwrap()
    );
    let summary = |dir: &Path| common::summary_without_run(&dir.join("summary.json"));
    assert_eq!(summary(&killed), summary(&whole));
}

fn main() -> std::process::ExitCode {
    common::harness::prepare();
    let gpu = common::gpu_need();
    common::harness::run(
        crate::tests![
            reference_table_on_the_gpu,
            backends_agree_trial_by_trial,
            incoherent_targets_agree_between_backends,
            a_wrong_gain_on_the_gpu_is_caught,
            campaign_statistics_agree_between_backends,
            specialised_and_general_programs_agree,
            tracking_on_the_gpu,
            gpu_trajectories_follow_the_reference,
            gpu_shards_merge_to_the_unsharded_run,
            a_killed_gpu_run_resumes_to_the_same_table,
        ]
        .into_iter()
        .map(|t| t.needs(&gpu))
        .collect(),
    )
}
