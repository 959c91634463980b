//! Lens distortion (docs/model.md, "Lens distortion"): laservs's plumb_bob projection and
//! undistortion against OpenCV's `projectPoints` and `undistortPoints`, over the whole image
//! and coefficients up to |k1| = 0.5; and the comparison's power to catch 1e-8 px.

mod common;

use common::harness;
use laservs::internal::cpu::camera::{Distortion, intrinsics, intrinsics_inverse};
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

fn main() -> std::process::ExitCode {
    harness::prepare();
    let python = common::python_need(MODULES);
    let tests = tests![
        undistortion_and_projection_equal_opencv,
        an_undistorted_pixel_moved_by_1e_8_px_is_caught
    ]
    .into_iter()
    .map(|t| t.needs(&python))
    .collect();
    harness::run(tests)
}
