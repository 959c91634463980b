//! Calibration files (`[[camera]] file`, docs/guide.md "Calibration files"): OpenCV
//! FileStorage YAML and JSON and a ROS camera_info, written by OpenCV and PyYAML themselves,
//! give the rig their numbers give typed into the config; a stereo file's R and T place the
//! second camera; keys beside `file` override it; the report records the values used and the
//! file's bytes are part of the campaign's identity; bad files are refused naming the file,
//! the key and the reason.

mod common;

use common::harness;
use laservs::internal::campaign::{campaign_config_hash, config_hash};
use laservs::internal::config::LoadedConfig;
use laservs::internal::scenario::Scenario;
use nalgebra::Matrix3;
use std::path::Path;

const MODULES: &str = "cv2, numpy, yaml";

/// The two cameras' intrinsics and lenses: unequal focal lengths, a principal point off the
/// centre, radial and tangential terms.
const K0: [[f64; 3]; 3] = [
    [812.25, 0.0, 318.5],
    [0.0, 806.75, 243.125],
    [0.0, 0.0, 1.0],
];
const D0: [f64; 5] = [-0.3, 0.1, 1e-3, -2e-3, 0.01];
const K1: [[f64; 3]; 3] = [[790.5, 0.0, 322.0], [0.0, 791.0, 238.5], [0.0, 0.0, 1.0]];
const D1: [f64; 5] = [-0.25, 0.08, -5e-4, 1e-3, 0.0];

/// configs/paper.toml's tables before its cameras, and after them.
fn paper_around_cameras() -> (String, String) {
    let paper = common::paper_source();
    let cams = paper
        .find("[[camera]]")
        .expect("configs/paper.toml has cameras");
    let task = paper.find("[task]").expect("configs/paper.toml has [task]");
    (paper[..cams].to_string(), paper[task..].to_string())
}

fn pose(i: usize) -> &'static str {
    [
        "center = [8.0, -5.0, 0.0]\nlook_at = [0.0, 0.0, 30.0]\n",
        "center = [-8.0, -5.0, 0.0]\nlook_at = [0.0, 0.0, 30.0]\n",
    ][i]
}

fn typed_keys(k: [[f64; 3]; 3], d: [f64; 5]) -> String {
    format!(
        "fx = {:?}\nfy = {:?}\nprincipal_point = [{:?}, {:?}]\nresolution = [640, 480]\n\
         distortion = {d:?}\n",
        k[0][0], k[1][1], k[0][2], k[1][2]
    )
}

/// A config of two `[[camera]]` tables and configs/paper.toml's other tables.
fn config(cam0: &str, cam1: &str) -> String {
    let (before, after) = paper_around_cameras();
    format!("{before}[[camera]]\n{cam0}\n[[camera]]\n{cam1}\n{after}")
}

fn typed_config() -> String {
    config(
        &format!("{}{}", pose(0), typed_keys(K0, D0)),
        &format!("{}{}", pose(1), typed_keys(K1, D1)),
    )
}

fn scenario_in(dir: &Path, source: &str) -> Scenario {
    let cfg = LoadedConfig::parse_in(source, dir).unwrap_or_else(|e| panic!("{e}"));
    laservs::internal::resolve::single(&cfg, 0, laservs::internal::resolve::Calibration::Exact)
        .unwrap_or_else(|e| panic!("{e}"))
}

/// camera 1's stereo extrinsics relative to camera 0 of the typed rig: c1P = R c0P + T.
fn stereo_of_typed() -> (Matrix3<f64>, nalgebra::Vector3<f64>) {
    let s = common::scenario(&typed_config());
    let (c0, c1) = (&s.cameras[0], &s.cameras[1]);
    (c1.r.transpose() * c0.r, c1.r.transpose() * (c0.c - c1.c))
}

fn rows(r: &Matrix3<f64>) -> [[f64; 3]; 3] {
    std::array::from_fn(|a| std::array::from_fn(|b| r[(a, b)]))
}

/// The files OpenCV and PyYAML write, in a fresh directory.
fn files() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let (r, t) = stereo_of_typed();
    let case = serde_json::json!({
        "dir": dir.path(), "size": [640, 480],
        "K0": K0, "D0": D0, "K1": K1, "D1": D1, "R": rows(&r), "T": [t.x, t.y, t.z],
    });
    let out = common::python_on_json(MODULES, "camera_files_opencv.py", &case);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    dir
}

fn files_give_the_typed_rig() {
    let dir = files();
    let typed = common::scenario(&typed_config());
    let cases = [
        ("file = \"left.yaml\"", "file = \"right.yaml\""),
        ("file = \"left.json\"", "file = \"right.yaml\""),
        ("file = \"stereo.yml\"", "file = \"right.yaml\""),
    ];
    for (f0, f1) in cases {
        let source = config(&format!("{}{f0}\n", pose(0)), &format!("{}{f1}\n", pose(1)));
        let got = scenario_in(dir.path(), &source);
        assert_eq!(got, typed, "{f0}, {f1}");
    }
    // OpenCV 4's header.
    let yaml = std::fs::read_to_string(dir.path().join("left.yaml")).unwrap();
    assert!(
        yaml.starts_with("%YAML 1.2\n") || yaml.starts_with("%YAML:1.0\n"),
        "{yaml}"
    );
    let v4 = yaml.replacen("%YAML 1.2\n", "%YAML:1.0\n", 1);
    std::fs::write(dir.path().join("v4.yaml"), v4).unwrap();
    let source = config(&format!("{}file = \"v4.yaml\"\n", pose(0)), &typed_cam1());
    assert_eq!(scenario_in(dir.path(), &source), typed);
}

fn typed_cam1() -> String {
    format!("{}{}", pose(1), typed_keys(K1, D1))
}

fn a_stereo_file_places_the_second_camera() {
    let dir = files();
    let typed = common::scenario(&typed_config());
    let source = config(
        &format!("{}file = \"stereo.yml\"\n", pose(0)),
        "file = \"stereo.yml\"\n",
    );
    let got = scenario_in(dir.path(), &source);
    let (a, b) = (&got.cameras[1], &typed.cameras[1]);
    assert_eq!((a.k, a.distortion), (b.k, b.distortion));
    assert!((a.r - b.r).abs().max() < 1e-14, "{} {}", a.r, b.r);
    assert!((a.c - b.c).norm() < 1e-12, "{} {}", a.c, b.c);
    // The same R and T typed in give the same camera, bit for bit.
    let (r, t) = stereo_of_typed();
    let from = format!(
        "from_camera0 = {{ rotation = {:?}, translation = [{:?}, {:?}, {:?}] }}\n{}",
        rows(&r),
        t.x,
        t.y,
        t.z,
        typed_keys(K1, D1)
    );
    let by_hand = scenario_in(
        dir.path(),
        &config(&format!("{}file = \"stereo.yml\"\n", pose(0)), &from),
    );
    assert_eq!(by_hand.cameras[1], got.cameras[1]);
    // A file whose T is in metres, scaled.
    let metres = |extra: &str| {
        config(
            &format!("{}file = \"stereo.yml\"\n", pose(0)),
            &format!("file = \"stereo_m.yml\"\nresolution = [640, 480]\n{extra}"),
        )
    };
    let scaled = scenario_in(dir.path(), &metres("translation_scale = 1000.0\n"));
    assert!(
        (scaled.cameras[1].c - b.c).norm() < 1e-9,
        "{}",
        scaled.cameras[1].c
    );
    let translation = |source: &str| {
        let cfg = LoadedConfig::parse_in(source, dir.path()).unwrap();
        cfg.config.cameras[1].from_camera0.unwrap().translation
    };
    let (mm, m) = (
        translation(&metres("translation_scale = 1000.0\n")),
        translation(&metres("")),
    );
    assert!(
        (0..3).all(|i| (mm[i] - 1000.0 * m[i]).abs() < 1e-12 && mm[i] != m[i]),
        "{mm:?} {m:?}"
    );
    // A scale that scales nothing is refused.
    let posed = config(
        &format!(
            "{}file = \"left.yaml\"\ntranslation_scale = 1000.0\n",
            pose(0)
        ),
        &typed_cam1(),
    );
    let e = LoadedConfig::parse_in(&posed, dir.path()).unwrap_err();
    assert_eq!(e.key, "camera[0].translation_scale", "{e}");
}

fn keys_beside_the_file_override_it() {
    let dir = files();
    let source = config(
        &format!(
            "{}file = \"left.yaml\"\nf = 700.0\nprincipal_point = [300.0, 200.0]\ndistortion = [0.0, 0.0, 0.0, 0.0, 0.0]\n",
            pose(0)
        ),
        &typed_cam1(),
    );
    let cam = scenario_in(dir.path(), &source).cameras[0];
    assert_eq!((cam.k[(0, 0)], cam.k[(1, 1)]), (700.0, 700.0));
    assert_eq!((cam.k[(0, 2)], cam.k[(1, 2)]), (300.0, 200.0));
    assert!(cam.distortion.is_zero());
    assert_eq!((cam.width, cam.height), (640.0, 480.0));
}

/// The report's config.toml carries the values read (and no file), reruns to the same rows,
/// and the summary's conditions name the file and the lens.
fn the_report_records_what_the_file_gave() {
    let dir = files();
    let source = config(&format!("{}file = \"left.yaml\"\n", pose(0)), &typed_cam1()).replacen(
        "pixel_noise_px = 0.0",
        "pixel_noise_px = 0.3",
        1,
    );
    std::fs::write(dir.path().join("rig.toml"), &source).unwrap();
    let run = ["--quiet", "--backend", "cpu", "--trials", "6"];
    common::laservs_in(
        dir.path(),
        &[&["run", "rig.toml", "--out", "a"][..], &run].concat(),
    );
    let as_run = std::fs::read_to_string(dir.path().join("a/config.toml")).unwrap();
    assert!(!as_run.contains("file = "), "{as_run}");
    assert!(
        as_run.contains("# read from left.yaml (SHA-256 "),
        "{as_run}"
    );
    let cam0: toml::Table = toml::from_str(&as_run).unwrap();
    let cam0 = &cam0["camera"].as_array().unwrap()[0];
    assert_eq!(cam0["fx"].as_float(), Some(K0[0][0]));
    assert_eq!(
        cam0["distortion"].as_array().unwrap()[4].as_float(),
        Some(D0[4])
    );
    // The config as run reproduces the rows, from a directory without the file.
    let elsewhere = tempfile::tempdir().unwrap();
    std::fs::copy(
        dir.path().join("a/config.toml"),
        elsewhere.path().join("as_run.toml"),
    )
    .unwrap();
    let rerun = [&["run", "as_run.toml", "--out", "b"][..], &run].concat();
    common::laservs_in(elsewhere.path(), &rerun);
    let csv = |d: &Path, name: &str| {
        common::laservs_in(d, &["export", name, "--csv", "--out", "rows.csv"]);
        std::fs::read_to_string(d.join("rows.csv")).unwrap()
    };
    assert_eq!(csv(dir.path(), "a"), csv(elsewhere.path(), "b"));
    // Foxglove's CameraCalibration carries the true lens.
    let mcap = std::fs::read(dir.path().join("a/trajectories.mcap")).unwrap();
    let calibrations: Vec<serde_json::Value> = mcap::MessageStream::new(&mcap)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic.ends_with("/camera_0/calibration"))
        .map(|m| serde_json::from_slice(&m.data).unwrap())
        .collect();
    assert!(!calibrations.is_empty());
    for c in &calibrations {
        assert_eq!(c["D"], serde_json::json!(D0), "{c}");
        assert_eq!(c["K"][0].as_f64(), Some(K0[0][0]), "{c}");
    }
    let summary = common::summary_without_run(&dir.path().join("a/summary.json"));
    let conditions = summary["conditions"].to_string();
    assert!(conditions.contains("\"camera[0].file\""), "{conditions}");
    assert!(
        conditions.contains("k1 = -0.3, k2 = 0.1, p1 = 0.001, p2 = -0.002, k3 = 0.01"),
        "{conditions}"
    );
}

fn the_files_bytes_are_part_of_the_identity() {
    let dir = files();
    let source = config(&format!("{}file = \"left.yaml\"\n", pose(0)), &typed_cam1());
    let a = LoadedConfig::parse_in(&source, dir.path()).unwrap();
    let path = dir.path().join("left.yaml");
    let mut bytes = std::fs::read_to_string(&path).unwrap();
    bytes.push_str("# recalibrated\n");
    std::fs::write(&path, bytes).unwrap();
    let b = LoadedConfig::parse_in(&source, dir.path()).unwrap();
    assert_eq!(a.config.cameras[0].fx, b.config.cameras[0].fx);
    assert_ne!(campaign_config_hash(&a), campaign_config_hash(&b));
    assert_ne!(campaign_config_hash(&a), config_hash(&a.given));
    let typed = common::load(&typed_config());
    assert_eq!(campaign_config_hash(&typed), config_hash(&typed.given));
}

fn bad_files_are_refused_naming_file_key_and_reason() {
    let dir = files();
    let yaml = std::fs::read_to_string(dir.path().join("left.yaml")).unwrap();
    let info = std::fs::read_to_string(dir.path().join("right.yaml")).unwrap();
    let cases = [
        (
            "malformed.yaml",
            yaml.replacen("rows: 3", "rows: [3", 1),
            "",
            "not YAML or JSON",
        ),
        (
            "missing.yaml",
            yaml.replace("camera_matrix", "intrinsic"),
            "camera_matrix",
            "missing",
        ),
        (
            "size.yaml",
            yaml.replacen("rows: 3", "rows: 4", 1),
            "camera_matrix",
            "is 4 x 3 but its `data` has 9 numbers",
        ),
        (
            "model.yaml",
            info.replace("plumb_bob", "rational_polynomial"),
            "distortion_model",
            "`rational_polynomial`; laservs models `plumb_bob` only",
        ),
    ];
    for (name, text, key, reason) in cases {
        assert_ne!(
            text,
            if name == "model.yaml" {
                info.clone()
            } else {
                yaml.clone()
            },
            "{name}"
        );
        std::fs::write(dir.path().join(name), text).unwrap();
        let source = config(&format!("{}file = \"{name}\"\n", pose(0)), &typed_cam1());
        let e = LoadedConfig::parse_in(&source, dir.path()).unwrap_err();
        assert_eq!(e.key, "camera[0].file", "{e}");
        assert_eq!(
            e.line,
            laservs::internal::config::locate(&source, "camera[0].file")
        );
        let path = dir.path().join(name);
        let named = match key {
            "" => format!("{}: ", path.display()),
            k => format!("{}: `{k}`: ", path.display()),
        };
        assert!(e.message.starts_with(&named), "{name}: {e}");
        assert!(e.message.contains(reason), "{name}: {e}");
    }
    let source = config(
        &format!("{}file = \"absent.yaml\"\n", pose(0)),
        &typed_cam1(),
    );
    let e = LoadedConfig::parse_in(&source, dir.path()).unwrap_err();
    assert!(e.message.contains("absent.yaml: cannot read it"), "{e}");
}

fn main() -> std::process::ExitCode {
    harness::prepare();
    let python = common::python_need(MODULES);
    let tests = tests![
        files_give_the_typed_rig,
        a_stereo_file_places_the_second_camera,
        keys_beside_the_file_override_it,
        the_report_records_what_the_file_gave,
        the_files_bytes_are_part_of_the_identity,
        bad_files_are_refused_naming_file_key_and_reason
    ];
    harness::run(tests.into_iter().map(|t| t.needs(&python)).collect())
}
