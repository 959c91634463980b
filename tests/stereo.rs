//! The optimal stereo correction (`sensor.stereo_correction = "optimal"`, docs/model.md): the
//! WGSL stage against the f64 one, OpenCV's `correctMatches` against laservs on the CPU (F₀₁
//! computed in Python from `replay --json`'s believed cameras), the noise it removes against
//! its first-order prediction, and the closed loop with it on both backends.

mod common;

use common::harness;
use laservs::internal::config::LoadedConfig;
use laservs::internal::cpu::stereo::{self, StereoPair};
use laservs::internal::gpu::layout::Trial;
use laservs::internal::gpu::runner::Runner;
use laservs::internal::model::Law;
use laservs::internal::resolve::{Calibration, single};
use laservs::internal::scenario::Scenario;
use nalgebra::Vector2;

/// The paper rig with start and target cones and pixel noise, corrected; beliefs exact (the
/// symmetric rig, where one coefficient of the sextic vanishes) or perturbed.
fn config(perturbed: bool) -> LoadedConfig {
    let errors = if perturbed {
        "camera_rotation_deg = 2.0\ncamera_center_mm = 0.5\nfocal_scale = 0.02\nprincipal_point_px = 3.0"
    } else {
        ""
    };
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/configs/claims/incoherent.toml"
    ))
    .unwrap()
    .replace(
        "encoder_noise_rad = 5e-4",
        "encoder_noise_rad = 5e-4\nstereo_correction = \"optimal\"",
    )
    .replace("[task]", &format!("[perturb]\n{errors}\n\n[task]"));
    let cut = text.find("[[sweep]]").unwrap();
    LoadedConfig::parse(&text[..cut]).unwrap()
}

fn scenario(trial: u64, perturbed: bool) -> Scenario {
    single(&config(perturbed), trial, Calibration::Perturbed).unwrap()
}

/// Deterministic pseudo-random numbers in [-1, 1) (SplitMix64), for the test's pairs.
fn uniform(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E3779B97F4A7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
}

/// Pairs near corresponding points of the believed rig: a true spot's images, each moved by
/// up to `spread` px.
fn pairs(sc: &Scenario, n: usize, spread: f64, seed: u64) -> Vec<(Vector2<f64>, Vector2<f64>)> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            let p = nalgebra::Vector3::new(
                6.0 * uniform(&mut s),
                5.0 * uniform(&mut s),
                30.0 + 3.0 * uniform(&mut s),
            );
            let m = |i: usize, s: &mut u64| {
                let q = sc.cameras[i].project(&p).unwrap();
                Vector2::new(q.x + spread * uniform(s), q.y + spread * uniform(s))
            };
            (m(0, &mut s), m(1, &mut s))
        })
        .collect()
}

const STAGE_ENTRIES: &str = r#"
const ANY_LAW: u32 = 0xFFFFFFFFu;
@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> trials: array<Trial>;
@group(0) @binding(2) var<storage, read_write> results: array<TrialResult>;

// One correction per trial: the measured pair in start (u0, v0, u1, v1), in pixels; the
// corrected pair in metrics[0..4], whether it was corrected in metrics[4].
@compute @workgroup_size(64)
fn run_trials(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = gid.y * (nwg.x * 64u) + gid.x;
    if (i >= params.count) {
        return;
    }
    let t = trials[i];
    let s = t.stereo_e0.w;
    let o = t.stereo_origin;
    let pair = StereoPair(t.stereo_f, t.stereo_e0.xyz, t.stereo_e1.xyz);
    let c = correct(pair, (t.start.xy - o.xy) / s, (vec2<f32>(t.start.z, t.start.w) - o.zw) / s);
    var r: TrialResult;
    r.metrics[0] = c.m0.x * s + o.x;
    r.metrics[1] = c.m0.y * s + o.y;
    r.metrics[2] = c.m1.x * s + o.z;
    r.metrics[3] = c.m1.y * s + o.w;
    r.metrics[4] = select(0.0, 1.0, c.ok);
    results[i] = r;
}

"#;

fn stage_program() -> String {
    common::stand_in_program(&[include_str!("../shaders/stereo.wgsl")], STAGE_ENTRIES)
}

/// shaders/stereo.wgsl's `correct` against cpu::stereo's, on pairs up to 2 px off, in f32:
/// within 1e-3 px (f32 pixels carry about 3e-5 px of rounding; the correction's own f32
/// arithmetic adds its share).
fn the_wgsl_stage_agrees_with_the_cpu() {
    for perturbed in [false, true] {
        stage_agrees(&scenario(3, perturbed));
    }
}

fn stage_agrees(sc: &Scenario) {
    let sc = sc.clone();
    let pair = sc.stereo.unwrap();
    let gpu = laservs::internal::gpu::device::select(laservs::internal::gpu::device::Choice::Auto)
        .unwrap()
        .unwrap();
    let runner = Runner::new(gpu, &stage_program()).unwrap_or_else(|e| panic!("{e}"));
    let cases = pairs(&sc, 500, 2.0, 11);
    let base = Trial::pack(&sc);
    let trials: Vec<Trial> = cases
        .iter()
        .map(|(m0, m1)| {
            // (Struct update syntax here hits a rustc ICE with the const-length arrays.)
            let mut t = base;
            t.start = [m0.x, m0.y, m1.x, m1.y].map(|x| x as f32);
            t
        })
        .collect();
    let out = runner.run(&trials, &[Law::Trifocal]).unwrap();
    let mut worst = 0.0_f64;
    for ((m0, m1), r) in cases.iter().zip(&out) {
        let (c0, c1) = stereo::correct(&pair, *m0, *m1).unwrap();
        assert_eq!(r.metrics[4], 1.0);
        let g0 = Vector2::new(f64::from(r.metrics[0]), f64::from(r.metrics[1]));
        let g1 = Vector2::new(f64::from(r.metrics[2]), f64::from(r.metrics[3]));
        let w = (g0 - c0).norm().max((g1 - c1).norm());
        if w > 1e-3 {
            println!(
                "m {m0:?} {m1:?} cpu {c0:?} {c1:?} gpu {g0:?} {g1:?} dcpu {} dgpu {}",
                (c0 - m0).norm_squared() + (c1 - m1).norm_squared(),
                (g0 - m0).norm_squared() + (g1 - m1).norm_squared()
            );
        }
        worst = worst.max(w);
    }
    assert!(worst < 1e-3, "largest difference {worst} px");
}

const MODULES: &str = "cv2, numpy";

/// The pairs the OpenCV comparison and the root test try: (trial, perturbed beliefs, how far
/// off consistency in px).
const CASES: [(u64, bool, f64); 4] = [
    (1, false, 0.5),
    (2, true, 2.0),
    (3, true, 20.0),
    (4, false, 60.0),
];

/// The measured and corrected pairs of `cases` (scenario, spread) as stereo_opencv.py reads
/// them; `tamper` moves one corrected coordinate by 1e-5 px.
fn opencv_cases(tamper: bool) -> serde_json::Value {
    let mut cases = Vec::new();
    for (trial, perturbed, spread) in CASES {
        let sc = scenario(trial, perturbed);
        let pair: StereoPair = sc.stereo.unwrap();
        let measured = pairs(&sc, 200, spread, trial);
        let mut corrected: Vec<[f64; 4]> = measured
            .iter()
            .map(|(m0, m1)| {
                let (c0, c1) = stereo::correct(&pair, *m0, *m1).unwrap();
                [c0.x, c0.y, c1.x, c1.y]
            })
            .collect();
        if tamper && trial == 3 {
            corrected[17][2] += 1e-5;
        }
        cases.push(serde_json::json!({
            "name": format!("trial {trial}, {} beliefs, pairs up to {spread} px off", if perturbed { "perturbed" } else { "exact" }),
            "scenario": laservs::internal::campaign::replay::scenario_json(&sc),
            "measured": measured.iter().map(|(a, b)| [a.x, a.y, b.x, b.y]).collect::<Vec<_>>(),
            "corrected": corrected,
        }));
    }
    serde_json::Value::Array(cases)
}

fn opencv(cases: &serde_json::Value) -> std::process::Output {
    common::python_on_json(MODULES, "stereo_opencv.py", cases)
}

/// 800 pairs, from half a pixel to 60 px off consistency, exact and perturbed beliefs: laservs's
/// corrected pairs are OpenCV's `correctMatches` to 1e-6 px, with F₀₁ built in Python; where a
/// long correction leaves the cost flat, laservs's pair is on the constraint and no farther
/// (stereo_opencv.py says how).
fn corrections_equal_opencv() {
    let out = opencv(&opencv_cases(false));
    assert!(
        out.status.success(),
        "OpenCV disagrees:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    eprintln!("{report}");
    assert_eq!(report["compared"], 800, "{report}");
    // The flat pairs are the long corrections only: most pairs agree to 1e-6 px.
    assert!(report["flat"].as_u64().unwrap() < 300, "{report}");
}

/// The comparison catches 1e-5 px, naming the pair.
fn a_corrected_pair_moved_by_1e_5_px_is_caught() {
    let out = opencv(&opencv_cases(true));
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("trial 3") && err.contains("pair 17"), "{err}");
}

/// Noise-free pairs are left where they are, to 1e-9 px.
fn consistent_pairs_are_left_alone() {
    let sc = scenario(5, true);
    let pair = sc.stereo.unwrap();
    // Consistent for the believed rig: the images of points through the believed cameras.
    let k = sc.estimate.cameras;
    let mut s = 99;
    for _ in 0..100 {
        let p = nalgebra::Vector3::new(6.0 * uniform(&mut s), 5.0 * uniform(&mut s), 30.0);
        let image = |i: usize| {
            let q = k[i].k * (k[i].r.transpose() * (p - k[i].c));
            Vector2::new(q.x / q.z, q.y / q.z)
        };
        let (m0, m1) = (image(0), image(1));
        let (c0, c1) = stereo::correct(&pair, m0, m1).unwrap();
        assert!(
            (c0 - m0).norm() < 1e-9 && (c1 - m1).norm() < 1e-9,
            "{m0} {c0} {m1} {c1}"
        );
    }
}

/// The noise the correction removes, against its first-order prediction. To first order the
/// correction projects the four-dimensional pixel noise onto the three-dimensional tangent
/// space of the consistent pairs: with isotropic noise σ the corrected pair's squared error is
/// 3σ² against 4σ² measured, and image i keeps σ²(2 − |gᵢ|²/|g|²), g = (g0, g1) the gradient
/// of the constraint m̃1ᵀ F m̃0 in (m0, m1). 20 000 draws per pair, σ = 0.3 px.
fn the_noise_removed_is_the_first_order_prediction() {
    let sc = scenario(6, false);
    let pair = sc.stereo.unwrap();
    let sigma = 0.3;
    let mut s = 7;
    let mut normal = || {
        // Box-Muller from two uniforms in (0, 1].
        let u = 0.5 * (uniform(&mut s) + 1.0) + 1e-300;
        let v = 0.5 * (uniform(&mut s) + 1.0);
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    };
    for (t0, t1) in pairs(&sc, 3, 0.0, 6) {
        let g0 = (pair.f.transpose() * t1.push(1.0)).xy();
        let g1 = (pair.f * t0.push(1.0)).xy();
        let g2 = g0.norm_squared() + g1.norm_squared();
        let predicted =
            [2.0 - g0.norm_squared() / g2, 2.0 - g1.norm_squared() / g2].map(|x| x * sigma * sigma);
        let n = 20_000;
        let (mut e0, mut e1, mut raw) = (0.0, 0.0, 0.0);
        for _ in 0..n {
            let m0 = t0 + Vector2::new(normal(), normal()) * sigma;
            let m1 = t1 + Vector2::new(normal(), normal()) * sigma;
            let (c0, c1) = stereo::correct(&pair, m0, m1).unwrap();
            e0 += (c0 - t0).norm_squared() / n as f64;
            e1 += (c1 - t1).norm_squared() / n as f64;
            raw += ((m0 - t0).norm_squared() + (m1 - t1).norm_squared()) / n as f64;
        }
        // The mean of 20 000 squared errors has a relative standard error of about 1 %.
        assert!((raw / (4.0 * sigma * sigma) - 1.0).abs() < 0.03, "{raw}");
        assert!(
            ((e0 + e1) / (3.0 * sigma * sigma) - 1.0).abs() < 0.03,
            "{} {}",
            e0 + e1,
            3.0 * sigma * sigma
        );
        assert!(
            (e0 / predicted[0] - 1.0).abs() < 0.04,
            "{e0} {}",
            predicted[0]
        );
        assert!(
            (e1 / predicted[1] - 1.0).abs() < 0.04,
            "{e1} {}",
            predicted[1]
        );
    }
}

/// What the GPU does instead of every root (`nearest_root`) picks the full search's root on
/// every pair of the OpenCV cases, up to 60 px off consistency.
fn the_root_nearest_the_first_order_one_is_the_minimum() {
    for (trial, perturbed, spread) in CASES {
        let sc = scenario(trial, perturbed);
        let pair = sc.stereo.unwrap();
        for (m0, m1) in pairs(&sc, 200, spread, trial) {
            let full = stereo::correct(&pair, m0, m1).unwrap();
            let near = stereo::correct_nearest(&pair, m0, m1).unwrap();
            assert!(
                (full.0 - near.0).norm() < 1e-9 && (full.1 - near.1).norm() < 1e-9,
                "{m0} {m1}"
            );
        }
    }
}

/// The config of `config(true)` as text, with `sensor.stereo_correction` set to `mode`.
fn text_with(mode: &str, noise: f64, latency: u32) -> String {
    let cfg = config(true);
    cfg.source
        .replace(
            "stereo_correction = \"optimal\"",
            &format!("stereo_correction = \"{mode}\""),
        )
        .replace("pixel_noise_px = 0.3", &format!("pixel_noise_px = {noise}"))
        .replace("latency_frames = 0", &format!("latency_frames = {latency}"))
}

fn run_cpu(text: &str, trials: u32) -> laservs::internal::campaign::Report {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("c.toml");
    std::fs::write(&path, text).unwrap();
    let cfg = LoadedConfig::parse(text).unwrap();
    let over = laservs::internal::campaign::plan::Overrides {
        out: Some(dir.path().join("out")),
        trials: Some(trials),
        record: Some(0),
        backend: Some(laservs::internal::config::Backend::Cpu),
        table: Some(laservs::internal::table::Format::Csv),
        ..Default::default()
    };
    let report = laservs::internal::campaign::run(&cfg, &path, &over, true).unwrap();
    // Keep the directory alive with the report: leak it (a test process).
    std::mem::forget(dir);
    report
}

/// Without pixel noise and with exact beliefs, the measured pairs are consistent: the
/// correction leaves every trial as it was (same outcomes and settle steps, final errors within
/// 1e-9 px), and counts no uncorrected step.
fn without_noise_the_correction_changes_nothing() {
    let exact = |mode: &str| {
        text_with(mode, 0.0, 0)
            .replace("camera_rotation_deg = 2.0", "")
            .replace("camera_center_mm = 0.5", "")
            .replace("focal_scale = 0.02", "")
            .replace("principal_point_px = 3.0", "")
    };
    let on = run_cpu(&exact("optimal"), 50);
    let off = run_cpu(&exact("none"), 50);
    let rows = |r: &laservs::internal::campaign::Report| common::csv_rows(&r.table);
    let (a, b) = (rows(&on), rows(&off));
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x["failure"], y["failure"]);
        assert_eq!(x["settle_time_s"], y["settle_time_s"]);
        let e = |r: &std::collections::HashMap<String, String>| {
            r["final_error_px"].parse::<f64>().unwrap()
        };
        assert!((e(x) - e(y)).abs() < 1e-9, "{x:?} {y:?}");
        let stereo = matches!(x["controller"].as_str(), "trifocal");
        assert_eq!(
            x["stereo_degenerate_steps"],
            if stereo { "0" } else { "" },
            "{x:?}"
        );
        assert!(
            !y.contains_key("stereo_degenerate_steps"),
            "the column exists with the correction only"
        );
    }
}

/// With noise, latency and perturbed beliefs the correction changes the trifocal law's trials
/// and no other law's (they read one camera).
fn the_correction_reaches_the_two_camera_laws_only() {
    let on = run_cpu(&text_with("optimal", 0.3, 2), 40);
    let off = run_cpu(&text_with("none", 0.3, 2), 40);
    let (a, b) = (common::csv_rows(&on.table), common::csv_rows(&off.table));
    let mut changed = std::collections::HashMap::<String, usize>::new();
    for (x, y) in a.iter().zip(&b) {
        if x["final_error_px"] != y["final_error_px"] {
            *changed.entry(x["controller"].clone()).or_default() += 1;
        }
    }
    assert_eq!(changed.get("trifocal"), Some(&40), "{changed:?}");
    assert_eq!(changed.len(), 1, "{changed:?}");
}

/// Both backends agree trial by trial with the correction on (noise, latency, perturbed
/// beliefs; and calibration by procedure from 24 poses, where F̂₀₁ comes from the poses'
/// pairs), within `check`'s bounds.
fn the_backends_agree_with_the_correction() {
    let engine =
        laservs::internal::engine::Engine::select(laservs::internal::config::Backend::Gpu).unwrap();
    let procedure = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/configs/claims/calibration.toml"
    ))
    .unwrap()
    .replacen(
        "[sensor]\n",
        "[sensor]\nstereo_correction = \"optimal\"\n",
        1,
    )
    // 24 poses: at the minimum of 8 the calibrations are so poor that a few trials sit on a
    // failure threshold whichever the correction (`check` fails on them without it too).
    .replace("values = [8, 24]", "values = [24]");
    assert!(procedure.contains("stereo_correction"));
    for (text, trials) in [(text_with("optimal", 0.3, 2), 1000), (procedure, 200)] {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.toml");
        std::fs::write(&path, &text).unwrap();
        let cfg = LoadedConfig::parse(&text).unwrap();
        let over = laservs::internal::campaign::plan::Overrides {
            trials: Some(trials),
            ..Default::default()
        };
        let plan = laservs::internal::campaign::plan::plan(&cfg, &path, &over).unwrap();
        let c =
            laservs::internal::check::compare_backends(&cfg, &plan, &engine, 1.0, &|_| {}).unwrap();
        let report = c.result.report(c.tolerance_px);
        eprintln!("{report}");
        assert!(c.result.passes(), "{report}");
        assert!(c.result.stereo_total >= u64::from(trials), "{report}");
    }
}

/// A rig of one camera, or an unknown mode, is refused naming the key.
fn bad_stereo_configs_are_refused() {
    let one_camera = {
        let t = text_with("optimal", 0.3, 0);
        let second = t.rfind("[[camera]]").unwrap();
        let end = t[second..].find("\n\n").map_or(t.len(), |e| second + e);
        format!("{}{}", &t[..second], &t[end..]).replace(", \"trifocal\"]", "]")
    };
    let err = laservs::internal::resolve::Resolver::new(
        &LoadedConfig::parse(&one_camera).unwrap(),
        Calibration::Perturbed,
    )
    .err()
    .map(|e| e.to_string())
    .unwrap_or_default();
    assert!(
        err.contains("sensor.stereo_correction") && err.contains("has 1"),
        "{err}"
    );
    let err = LoadedConfig::parse(&text_with("best", 0.3, 0))
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(err.contains("sensor.stereo_correction"), "{err}");
}

fn main() -> std::process::ExitCode {
    harness::prepare();
    let gpu = common::gpu_need();
    let python = common::python_need(MODULES);
    let mut tests = tests![
        without_noise_the_correction_changes_nothing,
        the_correction_reaches_the_two_camera_laws_only,
        bad_stereo_configs_are_refused,
        consistent_pairs_are_left_alone,
        the_noise_removed_is_the_first_order_prediction,
        the_root_nearest_the_first_order_one_is_the_minimum,
    ];
    tests.extend(
        tests![
            the_wgsl_stage_agrees_with_the_cpu,
            the_backends_agree_with_the_correction
        ]
        .into_iter()
        .map(|t| t.needs(&gpu)),
    );
    tests.extend(
        tests![
            corrections_equal_opencv,
            a_corrected_pair_moved_by_1e_5_px_is_caught
        ]
        .into_iter()
        .map(|t| t.needs(&python)),
    );
    harness::run(tests)
}
