//! Calibration by procedure (`[calibration] method = "estimate"`): the 8-point estimate and its
//! diagnostics against OpenCV (`tests/calibration_opencv.py`), with a changed F̂ caught;
//! noise-free calibration giving the metrics of exact beliefs on both backends; the calibrated
//! campaign under `check`'s bounds; `calibration_failed` through the table and the summary; the
//! scale error that cancels; and the configs that are refused before any work.

mod common;

use laservs::internal::campaign::run::Preparer;
use laservs::internal::campaign::{self, plan::Overrides};
use laservs::internal::check::Comparison;
use laservs::internal::config::{Backend, LoadedConfig};
use laservs::internal::engine::Engine;
use laservs::internal::model::{Failure, Law};
use laservs::internal::scenario::Scenario;
use std::path::{Path, PathBuf};

const MODULES: &str = "cv2, numpy";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `configs/calibration.toml` without its sweeps, with `edits` (from, to) applied and `extra`
/// appended.
fn source(edits: &[(&str, &str)], extra: &str) -> String {
    let full = std::fs::read_to_string(root().join("configs/calibration.toml")).unwrap();
    let mut s = full[..full.find("[[sweep]]").unwrap()].to_string();
    for (from, to) in edits {
        assert!(s.contains(from), "{from}");
        s = s.replacen(from, to, 1);
    }
    s + extra
}

fn plan_of(cfg: &LoadedConfig, trials: u32) -> campaign::plan::Plan {
    let over = Overrides {
        trials: Some(trials),
        backend: Some(Backend::Cpu),
        ..Default::default()
    };
    campaign::plan::plan(cfg, Path::new("t.toml"), &over).unwrap()
}

/// The scenarios of trials 0..n of point 0.
fn scenarios(source: &str, n: u32) -> Vec<Scenario> {
    let cfg = LoadedConfig::parse(source).unwrap();
    let plan = plan_of(&cfg, n);
    let prep = Preparer::new(&cfg, &plan).unwrap();
    (0..n).map(|t| prep.scenario(0, t).unwrap()).collect()
}

const LAWS: [Law; 4] = [Law::Standard, Law::Alternate, Law::Epipolar, Law::Trifocal];

fn gpu() -> Engine {
    Engine::select(Backend::Gpu).expect("the harness checked that there is an adapter")
}

/// Replays of calibrated trials on three rigs and three detection noises, as the OpenCV
/// script reads them.
fn opencv_cases() -> serde_json::Value {
    let rigs = [
        ("paper rig", vec![]),
        (
            "wide rig",
            vec![
                ("center = [8.0, -5.0, 0.0]", "center = [14.0, -3.0, 2.0]"),
                ("center = [-8.0, -5.0, 0.0]", "center = [-6.0, 9.0, -1.0]"),
            ],
        ),
        (
            "long focal",
            vec![
                ("f = 800.0", "f = 1400.0"),
                (
                    "principal_point = [320.0, 240.0]",
                    "principal_point = [300.0, 250.0]",
                ),
            ],
        ),
    ];
    let mut cases = Vec::new();
    for (rig, edits) in &rigs {
        for noise in ["0.0", "0.3", "1.0"] {
            let mut e = edits.clone();
            e.push((
                "pixel_noise_px = 0.3\nencoder",
                "pixel_noise_px = NOISE\nencoder",
            ));
            let src = source(&e, "").replace("NOISE", noise);
            let cfg = LoadedConfig::parse(&src).unwrap();
            let plan = plan_of(&cfg, 4);
            for trial in 0..4 {
                let r =
                    campaign::replay::replay(&cfg, &plan, 0, trial, Law::Trifocal, None).unwrap();
                cases.push(serde_json::json!({
                    "name": format!("{rig}, noise {noise} px, trial {trial}"),
                    "replay": campaign::replay::to_json(&r, 0, Law::Trifocal),
                }));
            }
        }
    }
    serde_json::Value::Array(cases)
}

fn opencv(cases: &serde_json::Value) -> std::process::Output {
    common::python_on_json(MODULES, "calibration_opencv.py", cases)
}

/// Every camera of 36 calibrated trials: F̂ equals OpenCV's FM_8POINT on the same
/// correspondences to 1e-6, and the diagnostics their definitions. (The largest difference,
/// about 3e-7, is OpenCV's: it rounds the points to f32 before its f64 arithmetic, which a
/// check in Python confirms: f32-rounded inputs give it bit-identical results.)
fn eight_point_equals_opencv() {
    let out = opencv(&opencv_cases());
    assert!(
        out.status.success(),
        "OpenCV disagrees:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    eprintln!("{report}");
    assert_eq!(report["compared"], 72, "{report}");
}

/// The same comparison with one entry of one F̂ moved by 1e-5 (of a unit-norm matrix) fails,
/// naming the case.
fn opencv_check_catches_a_changed_f() {
    let mut cases = opencv_cases();
    let f = &mut cases[7]["replay"]["scenario"]["calibration"]["cameras"][1]["F"][0][2];
    *f = serde_json::json!(f.as_f64().unwrap() + 1e-5);
    let out = opencv(&cases);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "a changed F went unnoticed");
    assert!(
        err.contains("paper rig, noise 0.3 px, trial 3: camera 1: F differs"),
        "{err}"
    );
}

/// Exact beliefs (`perturb` with no error) and a noise-free calibration of the same trials.
fn exact_and_noise_free() -> (Vec<Scenario>, Vec<Scenario>) {
    let noise_free = source(
        &[
            (
                "focal_scale = { normal = { std = 0.01, clamp = [-0.05, 0.05] } }\n",
                "",
            ),
            ("principal_point_px = { uniform = [0.0, 3.0] }\n", ""),
            (
                "pixel_noise_px = 0.3\nencoder_noise_rad = 5e-4\nplane",
                "pixel_noise_px = 0.0\nencoder_noise_rad = 0.0\nplane",
            ),
        ],
        "",
    );
    let exact = noise_free.replace("method = \"estimate\"", "method = \"perturb\"");
    let exact = exact[..exact.find("points = 24").unwrap()].to_string();
    (scenarios(&exact, 300), scenarios(&noise_free, 300))
}

/// Compares two runs of the same trials with `check`'s bounds.
fn compare(
    a: &[Vec<laservs::internal::cpu::metrics::Metrics>],
    b: &[Vec<laservs::internal::cpu::metrics::Metrics>],
) -> Comparison {
    let mut c = Comparison::default();
    for (t, (ra, rb)) in a.iter().zip(b).enumerate() {
        for (j, law) in LAWS.iter().enumerate() {
            c.add(0, t as u32, *law, ra[j], rb[j], 0.001);
        }
    }
    c
}

/// Noise-free calibration on planar tissue with a fitted plane believes the truth to about
/// 1e-10, so every law's metrics equal those of exact beliefs: on the CPU every outcome and
/// settle step is the same and every final error within 1e-6 px; on the GPU (f32) within
/// `check`'s bounds.
fn noise_free_calibration_gives_the_exact_metrics() {
    let (exact, estimated) = exact_and_noise_free();
    for (a, b) in exact.iter().zip(&estimated) {
        for (ca, cb) in a.estimate.cameras.iter().zip(&b.estimate.cameras) {
            assert!((ca.r - cb.r).norm() < 1e-9 && (ca.c - cb.c).norm() < 1e-8);
        }
        assert!((a.estimate.plane.normal - b.estimate.plane.normal).norm() < 1e-9);
    }
    let cpu = Engine::Cpu;
    let (ma, mb) = (
        cpu.run(&exact, &LAWS).unwrap(),
        cpu.run(&estimated, &LAWS).unwrap(),
    );
    for (t, (ra, rb)) in ma.iter().zip(&mb).enumerate() {
        for j in 0..LAWS.len() {
            let (x, y) = (ra[j], rb[j]);
            assert_eq!(
                (x.failure, x.converged),
                (y.failure, y.converged),
                "trial {t}"
            );
            assert_eq!(x.settle_time_s, y.settle_time_s, "trial {t}");
            let (ex, ey) = (x.final_error_px.unwrap(), y.final_error_px.unwrap());
            assert!(
                (ex - ey).abs() < 1e-6,
                "trial {t} {}: {ex} vs {ey}",
                LAWS[j]
            );
        }
    }
    assert!(ma.iter().flatten().filter(|m| m.converged).count() > 1000);
}

fn noise_free_calibration_gives_the_exact_metrics_on_the_gpu() {
    let (exact, estimated) = exact_and_noise_free();
    let gpu = gpu();
    let (ma, mb) = (
        gpu.run(&exact, &LAWS).unwrap(),
        gpu.run(&estimated, &LAWS).unwrap(),
    );
    let c = compare(&ma, &mb);
    assert!(c.passes(), "{}", c.report(0.5));
    assert!(c.both_converged > 1000);
}

/// `check` on a calibrated campaign (detection noise, small intrinsic errors): the GPU agrees
/// with the CPU trial by trial within today's bounds.
fn a_calibrated_campaign_passes_check() {
    let src = source(&[("points = 24", "points = 12")], "");
    let cfg = LoadedConfig::parse(&src).unwrap();
    let plan = plan_of(&cfg, 1000);
    let c = laservs::internal::check::compare_backends(&cfg, &plan, &gpu(), 1.0, &|_| {}).unwrap();
    let report = c.result.report(c.tolerance_px);
    eprintln!("{report}");
    assert_eq!(c.result.pairs, 4000);
    assert!(c.result.passes(), "{report}");
}

/// Poses that miss the calibration scene leave 7 of 14: every trial fails as
/// `calibration_failed` on both backends, and the table and summary say so.
fn too_few_poses_fail_every_law() {
    let src = source(
        &[
            ("points = 24", "points = 14"),
            ("depths_mm = [-5.0, 0.0, 5.0]", "depths_mm = [-1000.0, 0.0]"),
        ],
        "",
    );
    let dir = tempfile::tempdir().unwrap();
    let cfg = LoadedConfig::parse(&src).unwrap();
    let over = Overrides {
        out: Some(dir.path().to_path_buf()),
        trials: Some(20),
        backend: Some(Backend::Cpu),
        ..Default::default()
    };
    let report = campaign::run(&cfg, Path::new("t.toml"), &over, true).unwrap();
    let point = &report.summary.points[0];
    for law in LAWS {
        let s = &point.controllers[&law];
        assert_eq!(s.converged, 0);
        assert_eq!(
            s.failures.get(&Failure::CalibrationFailed),
            Some(&20),
            "{law}"
        );
    }
    assert_eq!(point.calibration["calibration.poses_used"].max, 7.0);
    assert!(!point.calibration.contains_key("calibration.f_error_deg[0]"));
    let csv = dir.path().join("t.csv");
    laservs::internal::table::export_csv(dir.path(), &csv).unwrap();
    let rows = common::csv_rows(&csv);
    assert_eq!(rows.len(), 80);
    assert!(rows.iter().all(|r| r["failure"] == "calibration_failed"));
    if common::gpu_need().is_ok() {
        let scs = scenarios(&src, 5);
        let m = gpu().run(&scs, &LAWS).unwrap();
        assert!(
            m.iter()
                .flatten()
                .all(|m| m.failure == Failure::CalibrationFailed && !m.converged)
        );
    }
}

/// With a fitted plane a global scale error cancels (Ĉ and the plane scale together): the
/// standard and alternate laws do the same with `baseline_scale = 0.3`. With
/// `plane = "perturb"` it does not cancel.
fn baseline_scale_cancels_only_with_a_fitted_plane() {
    let cpu = Engine::Cpu;
    let run = |src: &str| cpu.run(&scenarios(src, 100), &[Law::Standard]).unwrap();
    let base = source(&[], "");
    let scaled = base.replace("plane = \"fit\"", "plane = \"fit\"\nbaseline_scale = 0.3");
    let (a, b) = (run(&base), run(&scaled));
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x[0].failure, y[0].failure);
        assert_eq!(x[0].settle_time_s, y[0].settle_time_s);
        let (ex, ey) = (x[0].final_error_px, y[0].final_error_px);
        assert!((ex.unwrap() - ey.unwrap()).abs() < 1e-9);
    }
    let perturb = base.replace("plane = \"fit\"\nplane_points = 12", "plane = \"perturb\"");
    let perturb_scaled = perturb.replace(
        "plane = \"perturb\"",
        "plane = \"perturb\"\nbaseline_scale = 0.3",
    );
    let (c, d) = (run(&perturb), run(&perturb_scaled));
    let moved = c
        .iter()
        .zip(&d)
        .filter(|(x, y)| x[0].settle_time_s != y[0].settle_time_s)
        .count();
    assert!(
        moved > 50,
        "baseline_scale changed only {moved} of 100 settle times"
    );
}

/// Visibility during calibration uses every camera of the rig: adding the trifocal law does
/// not change what the standard law believes.
fn the_controller_list_does_not_change_the_calibration() {
    let base = source(&[], "");
    let alone = base.replace(
        "controllers = [\"standard\", \"alternate\", \"epipolar\", \"trifocal\"]",
        "controllers = [\"standard\"]",
    );
    for (a, b) in scenarios(&alone, 50).iter().zip(&scenarios(&base, 50)) {
        assert_eq!(a.estimate, b.estimate);
    }
}

/// Configs the procedure cannot run are refused before any work, naming the key.
fn impossible_calibrations_are_refused() {
    let cases: Vec<(String, &str, &str)> = vec![
        (
            source(
                &[("depths_mm = [-5.0, 0.0, 5.0]", "depths_mm = [2.0, 2.0]")],
                "",
            ),
            "calibration.depths_mm",
            "do not determine F",
        ),
        (
            source(&[("scene = \"planes\"", "scene = \"surface\"")], ""),
            "calibration.scene",
            "planar surface",
        ),
        (
            source(&[], "").replace("[perturb]\n", "[perturb]\ncamera_rotation_deg = 2.0\n"),
            "perturb.camera_rotation_deg",
            "estimates",
        ),
        (
            source(&[], "").replace("[perturb]\n", "[perturb]\nnormal_deg = 1.0\n"),
            "perturb.normal_deg",
            "estimates",
        ),
        (
            source(
                &[("scene = \"planes\"", "scene = \"planes\"\ncone_deg = 95.0")],
                "",
            ),
            "calibration.cone_deg",
            "outside (0, 90)",
        ),
        (
            source(
                &[("scene = \"planes\"", "scene = \"planes\"\ncone_deg = 35.0")],
                "",
            ),
            "calibration.cone_deg",
            "beyond the mirror range",
        ),
        (
            source(&[("points = 24", "points = 5")], ""),
            "calibration.points",
            "integers in [8, 512]",
        ),
    ];
    for (src, key, words) in cases {
        let cfg = LoadedConfig::parse(&src).unwrap();
        let err = (|| {
            let plan = campaign::plan::plan(&cfg, Path::new("t.toml"), &Overrides::default())?;
            Preparer::new(&cfg, &plan)?.scenario(0, 0).map(|_| ())
        })()
        .unwrap_err();
        assert_eq!(err.key, key, "{err}");
        assert!(err.message.contains(words), "{key}: {err}");
    }
    // normal_deg is fine when the plane is not fitted.
    let src = source(
        &[("plane = \"fit\"\nplane_points = 12", "plane = \"perturb\"")],
        "",
    )
    .replace("[perturb]\n", "[perturb]\nnormal_deg = 1.0\n");
    assert_eq!(scenarios(&src, 2).len(), 2);
}

fn main() -> std::process::ExitCode {
    common::harness::prepare();
    let python = common::python_need(MODULES);
    let gpu = common::gpu_need();
    let mut tests: Vec<_> =
        crate::tests![eight_point_equals_opencv, opencv_check_catches_a_changed_f]
            .into_iter()
            .map(|t| t.needs(&python))
            .collect();
    tests.extend(
        crate::tests![
            noise_free_calibration_gives_the_exact_metrics_on_the_gpu,
            a_calibrated_campaign_passes_check,
        ]
        .into_iter()
        .map(|t| t.needs(&gpu)),
    );
    tests.extend(crate::tests![
        noise_free_calibration_gives_the_exact_metrics,
        too_few_poses_fail_every_law,
        baseline_scale_cancels_only_with_a_fitted_plane,
        the_controller_list_does_not_change_the_calibration,
        impossible_calibrations_are_refused,
    ]);
    common::harness::run(tests)
}
