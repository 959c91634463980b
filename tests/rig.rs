//! The rig as calibrated (docs/model.md, "Cameras"): a camera given by its rotation and centre,
//! or by OpenCV's extrinsics, is the camera given by look-at: the same trials, row for row.

mod common;

use laservs::internal::cpu::camera::look_at_rotation;
use nalgebra::Vector3;
use std::path::Path;
use std::process::Command;

fn run_rows(dir: &Path, name: &str, config: &str) -> String {
    std::fs::read_to_string(common::cpu_rows_csv(dir, name, config, 12)).unwrap()
}

/// `[[a, b, c], ...]` in TOML, each number as Rust writes it back exactly.
fn toml_rows(r: &nalgebra::Matrix3<f64>) -> String {
    let row = |a: usize| format!("[{:?}, {:?}, {:?}]", r[(a, 0)], r[(a, 1)], r[(a, 2)]);
    format!("[{}, {}, {}]", row(0), row(1), row(2))
}

#[test]
fn a_calibrated_pose_gives_the_rows_of_the_look_at_pose() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let paper = common::paper_source().replace("name = \"paper\"", "name = \"pose\"");
    let look_at = "center = [8.0, -5.0, 0.0]\nlook_at = [0.0, 0.0, 30.0]\n";
    assert!(paper.contains(look_at));
    let c = Vector3::new(8.0, -5.0, 0.0);
    let r = look_at_rotation(c, Vector3::new(0.0, 0.0, 30.0), Vector3::y()).unwrap();
    let rotation = paper.replacen(
        look_at,
        &format!("center = [8.0, -5.0, 0.0]\nrotation = {}\n", toml_rows(&r)),
        1,
    );
    let base = run_rows(dir, "look_at", &paper);
    assert_eq!(run_rows(dir, "rotation", &rotation), base);
    // OpenCV's extrinsics: R_cv = Rᵀ, t = −R_cv C. Its centre −R_cvᵀ t rounds in the last
    // bits, so the trials agree in their outcomes, not to the bit.
    let r_cv = r.transpose();
    let t = -(r_cv * c);
    let opencv = paper.replacen(
        look_at,
        &format!(
            "rig_to_camera = {{ rotation = {}, translation = [{:?}, {:?}, {:?}] }}\n",
            toml_rows(&r_cv),
            t.x,
            t.y,
            t.z
        ),
        1,
    );
    let rows = run_rows(dir, "opencv", &opencv);
    let outcome = |csv: &str| -> Vec<String> {
        csv.lines()
            .map(|l| l.split(',').take(5).collect::<Vec<_>>().join(","))
            .collect()
    };
    assert_eq!(outcome(&rows), outcome(&base));
    // A reflection is refused, naming the key.
    let flipped = rotation.replacen("rotation = [[", "rotation = [[-", 1);
    std::fs::write(dir.join("bad.toml"), &flipped).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_laservs"))
        .args(["run", "bad.toml", "--backend", "cpu"])
        .current_dir(dir)
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && e.contains("camera[0].rotation"),
        "{e}"
    );
}
