//! Lens distortion (docs/model.md, "Lens distortion"): laservs's plumb_bob projection and
//! undistortion against OpenCV's `projectPoints` and `undistortPoints`, over the whole image
//! and coefficients up to |k1| = 0.5, and the comparison's power to catch 1e-8 px; the WGSL
//! stage (`shaders/camera.wgsl`) against the CPU's, and whole closed loops with distortion on
//! both backends (`laservs check`), failures to undistort included.

mod common;

use common::harness;
use laservs::internal::cpu::camera::{Distortion, intrinsics, intrinsics_inverse};
use laservs::internal::gpu::layout::Trial;
use laservs::internal::gpu::runner::Runner;
use laservs::internal::model::Law;
use nalgebra::{Vector2, Vector3};

const MODULES: &str = "cv2, numpy";

/// Endoscope-like and harsher coefficients, barrel and pincushion, with tangential terms.
const COEFFICIENTS: [[f64; 5]; 5] = [
    [-0.5, 0.2, 1e-3, -1e-3, 0.0],
    [-0.3, 0.1, 1e-3, -2e-3, 0.01],
    [0.5, -0.1, 0.0, 0.0, 0.02],
    [0.2, 0.0, 3e-3, 2e-3, 0.0],
    [-0.1, 0.0, 0.0, 0.0, 0.0],
];

/// Raw pixels on a 24 x 18 grid over the whole 640 x 480 image, corners included.
fn raw_pixels() -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    for i in 0..24 {
        for j in 0..18 {
            out.push([639.0 * f64::from(i) / 23.0, 479.0 * f64::from(j) / 17.0]);
        }
    }
    out
}

/// The cases: per coefficient set, laservs's undistorted (ideal) pixel of every raw pixel and
/// its projection back; `nudge` moves one undistorted pixel by 1e-8 px.
fn cases(nudge: bool) -> serde_json::Value {
    let k = intrinsics(800.0, 800.0, 320.0, 240.0);
    let k_inv = intrinsics_inverse(&k);
    let mut cases = Vec::new();
    for (c, coefficients) in COEFFICIENTS.iter().enumerate() {
        let d = Distortion::from_coefficients(*coefficients);
        let raw = raw_pixels();
        let (mut ideal, mut projected) = (Vec::new(), Vec::new());
        for m in &raw {
            let xd = k_inv * Vector3::new(m[0], m[1], 1.0);
            let x = d
                .undistort(&Vector2::new(xd.x, xd.y))
                .unwrap_or_else(|e| panic!("{m:?} with {coefficients:?}: {e:?}"));
            let pixel = |p: Vector2<f64>| {
                let q = k * Vector3::new(p.x, p.y, 1.0);
                [q.x, q.y]
            };
            ideal.push(pixel(x));
            projected.push(pixel(d.distort(&x)));
        }
        if nudge && c == 1 {
            ideal[100][1] += 1e-8;
        }
        cases.push(serde_json::json!({
            "K": [k.row(0).iter().collect::<Vec<_>>(), k.row(1).iter().collect::<Vec<_>>(), k.row(2).iter().collect::<Vec<_>>()],
            "D": coefficients,
            "raw": raw,
            "ideal": ideal,
            "projected": projected,
        }));
    }
    serde_json::Value::Array(cases)
}

/// Every raw pixel of the image, five coefficient sets: undistortion and projection are
/// OpenCV's to 1e-9 px.
fn undistortion_and_projection_equal_opencv() {
    let out = common::python_on_json(MODULES, "distortion_opencv.py", &cases(false));
    assert!(
        out.status.success(),
        "OpenCV disagrees:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    eprintln!("{report}");
    assert_eq!(report["compared"], 5 * 24 * 18, "{report}");
}

/// The comparison catches an undistorted pixel 1e-8 px off, naming it.
fn an_undistorted_pixel_moved_by_1e_8_px_is_caught() {
    let out = common::python_on_json(MODULES, "distortion_opencv.py", &cases(true));
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("case 1") && err.contains("point 100") && err.contains("undistorted"),
        "{err}"
    );
}

const STAGE_ENTRIES: &str = r#"
const ANY_LAW: u32 = 0xFFFFFFFFu;
@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> trials: array<Trial>;
@group(0) @binding(2) var<storage, read_write> results: array<TrialResult>;

// One case per trial: D = (plane, sim.x), a distorted point in start.xy, a point to distort in
// start.zw; its undistortion in metrics[0..2], ok in metrics[2], the distorted point in
// metrics[3..5].
@compute @workgroup_size(64)
fn run_trials(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = gid.y * (nwg.x * 64u) + gid.x;
    if (i >= params.count) {
        return;
    }
    let t = trials[i];
    let u = undistort(t.plane, t.sim.x, t.start.xy);
    let dx = distort(t.plane, t.sim.x, t.start.zw);
    var r: TrialResult;
    r.metrics[0] = u.x.x;
    r.metrics[1] = u.x.y;
    r.metrics[2] = select(0.0, 1.0, u.ok);
    r.metrics[3] = dx.x;
    r.metrics[4] = dx.y;
    results[i] = r;
}
"#;

/// shaders/camera.wgsl's `undistort` and `distort` against the CPU's, on the grid of
/// [`raw_pixels`] for every coefficient set, in f32: the undistorted and distorted points
/// within 1e-3 px at f = 800 (the f32 tolerance of the undistortion is 4e-7 normalised, about
/// 3e-4 px; the coordinates' own rounding about 3e-5 px).
fn the_wgsl_stage_agrees_with_the_cpu() {
    let worst = wgsl_against_cpu(include_str!("../shaders/camera.wgsl"));
    eprintln!(
        "worst: undistorted {:.2e} px, distorted {:.2e} px",
        worst[0], worst[1]
    );
    assert!(worst[0] < 1e-3 && worst[1] < 1e-3, "{worst:?}");
}

/// The comparison catches a stage whose k1 is 0.1 % off.
fn a_wgsl_stage_with_k1_off_by_a_thousandth_is_caught() {
    let stage = include_str!("../shaders/camera.wgsl");
    let wrong = stage.replace("1.0 + r2 * (d.x + ", "1.0 + r2 * (1.001 * d.x + ");
    assert_ne!(wrong, stage);
    let worst = wgsl_against_cpu(&wrong);
    assert!(worst[1] > 1e-3, "{worst:?}");
}

/// The largest distance (px at f = 800) between the stage `camera_wgsl`'s undistorted and
/// distorted points and the CPU's.
fn wgsl_against_cpu(camera_wgsl: &str) -> [f64; 2] {
    let gpu = laservs::internal::gpu::device::select(laservs::internal::gpu::device::Choice::Auto)
        .unwrap()
        .unwrap();
    let program = common::stand_in_program(&[camera_wgsl], STAGE_ENTRIES);
    let runner = Runner::new(gpu, &program).unwrap_or_else(|e| panic!("{e}"));
    let k = intrinsics(800.0, 800.0, 320.0, 240.0);
    let k_inv = intrinsics_inverse(&k);
    let mut worst = [0.0_f64; 2];
    for coefficients in COEFFICIENTS {
        let d = Distortion::from_coefficients(coefficients);
        let points: Vec<(Vector2<f64>, Vector2<f64>)> = raw_pixels()
            .iter()
            .map(|m| {
                let xd = k_inv * Vector3::new(m[0], m[1], 1.0);
                let xd = Vector2::new(xd.x, xd.y);
                (xd, d.undistort(&xd).unwrap())
            })
            .collect();
        let trials: Vec<Trial> = points
            .iter()
            .map(|(xd, x)| {
                let mut t: Trial = bytemuck::Zeroable::zeroed();
                t.plane = [
                    coefficients[0],
                    coefficients[1],
                    coefficients[2],
                    coefficients[3],
                ]
                .map(|c| c as f32);
                t.sim[0] = coefficients[4] as f32;
                t.start = [xd.x, xd.y, x.x, x.y].map(|c| c as f32);
                t
            })
            .collect();
        let out = runner.run(&trials, &[Law::Standard]).unwrap();
        for ((_, x), r) in points.iter().zip(&out) {
            let m = &r.metrics;
            if m[2] != 1.0 {
                worst[0] = f64::INFINITY;
            }
            let ux = Vector2::new(f64::from(m[0]), f64::from(m[1]));
            let dx = Vector2::new(f64::from(m[3]), f64::from(m[4]));
            worst[0] = worst[0].max(800.0 * (ux - x).norm());
            worst[1] = worst[1].max(800.0 * (dx - d.distort(x)).norm());
        }
    }
    worst
}

/// The stage's iteration limit is the CPU's, and its f32 tolerance is looser than f32's own
/// rounding of |x| ≈ 0.5 (6e-8) yet within 1e-3 px at f = 800.
fn the_stage_constants_are_the_cpus() {
    let stage = include_str!("../shaders/camera.wgsl");
    let value = |name: &str| -> String {
        let line = stage
            .lines()
            .find(|l| l.starts_with(&format!("const {name}:")))
            .unwrap_or_else(|| panic!("shaders/camera.wgsl lacks {name}"));
        line.split('=')
            .nth(1)
            .unwrap()
            .trim()
            .trim_end_matches(';')
            .to_string()
    };
    assert_eq!(
        value("UNDISTORT_ITERATIONS"),
        format!("{}u", laservs::internal::cpu::camera::UNDISTORT_ITERATIONS)
    );
    let tolerance: f64 = value("UNDISTORT_TOLERANCE_F32").parse().unwrap();
    assert!(tolerance > 6e-8 && 800.0 * tolerance < 1e-3, "{tolerance}");
}

/// configs/distortion.toml at no belief error and at k̂1 = k1 − 4, where a third of the
/// trials fail to undistort: both backends agree within `check`'s bounds.
fn closed_loops_with_distortion_agree_on_both_backends() {
    let source = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/configs/distortion.toml"
    ))
    .unwrap();
    let values = "values = [-0.3, -0.1, -0.03, 0.0, 0.03, 0.1, 0.3]";
    assert!(source.contains(values));
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("lens.toml");
    std::fs::write(&config, source.replace(values, "values = [0.0, -4.0]")).unwrap();
    let laservs = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_laservs"))
            .args(args)
            .current_dir(dir.path())
            .output()
            .unwrap()
    };
    let out = common::stdout_of_success(&laservs(&["check", "lens.toml", "--trials", "200"]));
    assert!(out.contains("check passed"), "{out}");
    common::stdout_of_success(&laservs(&[
        "run",
        "lens.toml",
        "--backend",
        "cpu",
        "--trials",
        "200",
        "--quiet",
        "--out",
        "r",
    ]));
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("r/summary.json")).unwrap()).unwrap();
    let standard = &summary["points"][1]["controllers"]["standard"];
    let failed = standard["failures"]["undistort_failed"]
        .as_u64()
        .unwrap_or(0);
    let converged = standard["converged"].as_u64().unwrap();
    assert!(failed > 20 && converged > 20, "{standard}");
    let nominal = &summary["points"][0]["controllers"]["standard"]["failures"];
    assert!(nominal.get("undistort_failed").is_none(), "{nominal}");
}

fn main() -> std::process::ExitCode {
    harness::prepare();
    let python = common::python_need(MODULES);
    let gpu = common::gpu_need();
    let mut tests = tests![the_stage_constants_are_the_cpus];
    tests.extend(
        tests![
            undistortion_and_projection_equal_opencv,
            an_undistorted_pixel_moved_by_1e_8_px_is_caught
        ]
        .into_iter()
        .map(|t| t.needs(&python)),
    );
    tests.extend(
        tests![
            the_wgsl_stage_agrees_with_the_cpu,
            a_wgsl_stage_with_k1_off_by_a_thousandth_is_caught,
            closed_loops_with_distortion_agree_on_both_backends
        ]
        .into_iter()
        .map(|t| t.needs(&gpu)),
    );
    harness::run(tests)
}
