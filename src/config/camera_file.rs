//! `[[camera]] file`: a camera's calibration as OpenCV or ROS wrote it. A ROS `camera_info`
//! YAML (`camera_calibration`'s `ost.yaml`) or an OpenCV FileStorage YAML or JSON
//! (`calibrateCamera`, `stereoCalibrate`), read by a YAML parser (JSON is YAML), into the
//! values a `[[camera]]` table would give: intrinsics, resolution, the plumb_bob coefficients
//! and, from a stereo file, the second camera's pose relative to the first.

use super::{CameraConfig, RigToCamera};
use std::fmt;
use std::path::{Path, PathBuf};
use yaml_rust2::{Yaml, YamlLoader};

/// What a calibration file gives a camera. Every field is the file's; the config's keys beside
/// `file` take precedence over them.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraFile {
    pub fx: f64,
    pub fy: f64,
    pub principal_point: [f64; 2],
    /// `image_width`, `image_height`, where the file has them.
    pub resolution: Option<[u32; 2]>,
    /// plumb_bob `[k1, k2, p1, p2, k3]` (a file's four coefficients have k3 = 0).
    pub distortion: [f64; 5],
    /// A stereo file's `R`, `T` (OpenCV's convention: `c1P = R c0P + T`), read for a camera
    /// other than the first.
    pub from_camera0: Option<RigToCamera>,
    /// The file's SHA-256, hex: its bytes are part of the campaign's identity.
    pub sha256: String,
}

/// A calibration file refused: the file, the key in it and the reason.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraFileError {
    pub path: PathBuf,
    /// The key of the file (empty where the whole file is refused).
    pub key: String,
    pub reason: String,
}

impl fmt::Display for CameraFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let path = self.path.display();
        match self.key.as_str() {
            "" => write!(f, "{path}: {}", self.reason),
            key => write!(f, "{path}: `{key}`: {}", self.reason),
        }
    }
}

impl std::error::Error for CameraFileError {}

/// The distortion model this crate implements, as ROS names it.
pub const PLUMB_BOB: &str = "plumb_bob";

type FileResult<T> = std::result::Result<T, CameraFileError>;

/// Reads camera `camera`'s calibration from `path`: the first camera reads `camera_matrix`,
/// `K` or `M1` and `distortion_coefficients`, `D` or `D1`; the second also `M2`/`D2` and a
/// stereo file's `R` and `T`.
pub fn read(path: &Path, camera: usize) -> FileResult<CameraFile> {
    let refuse = |key: &str, reason: String| CameraFileError {
        path: path.to_path_buf(),
        key: key.into(),
        reason,
    };
    let bytes = std::fs::read(path).map_err(|e| refuse("", format!("cannot read it: {e}")))?;
    let text =
        std::str::from_utf8(&bytes).map_err(|e| refuse("", format!("not UTF-8 text: {e}")))?;
    let root = parse(text).map_err(|reason| refuse("", reason))?;
    let mut file = of_document(&root, camera).map_err(|(key, reason)| refuse(key, reason))?;
    file.sha256 = sha256_hex(&bytes);
    Ok(file)
}

/// The file's one document, a mapping. OpenCV 4 opens its YAML with `%YAML:1.0`, which is
/// not a YAML directive: that first line is blanked (keeping the line numbers of errors).
fn parse(text: &str) -> std::result::Result<Yaml, String> {
    let blanked;
    let text = match text.strip_prefix("%YAML:") {
        Some(rest) => {
            blanked = format!("\n{}", rest.split_once('\n').map_or("", |(_, after)| after));
            &blanked
        }
        None => text,
    };
    let docs = YamlLoader::load_from_str(text).map_err(|e| format!("not YAML or JSON: {e}"))?;
    match docs.into_iter().next() {
        Some(root @ Yaml::Hash(_)) => Ok(root),
        Some(_) | None => Err("holds no mapping of keys to values".into()),
    }
}

type KeyResult<T> = std::result::Result<T, (&'static str, String)>;

/// The camera's values in a parsed file.
fn of_document(root: &Yaml, camera: usize) -> KeyResult<CameraFile> {
    model(root)?;
    let second = camera > 0;
    let k_keys = if second {
        ["camera_matrix", "K", "M2"]
    } else {
        ["camera_matrix", "K", "M1"]
    };
    let d_keys = if second {
        ["distortion_coefficients", "D", "D2"]
    } else {
        ["distortion_coefficients", "D", "D1"]
    };
    let (k_key, k) = required(root, &k_keys)?;
    let (fx, fy, principal_point) = intrinsics(k_key, &matrix(k_key, k, Some((3, 3)))?)?;
    let (d_key, d) = required(root, &d_keys)?;
    let distortion = coefficients(d_key, &matrix(d_key, d, None)?)?;
    let from_camera0 = if second { stereo(root)? } else { None };
    Ok(CameraFile {
        fx,
        fy,
        principal_point,
        resolution: resolution(root)?,
        distortion,
        from_camera0,
        sha256: String::new(),
    })
}

/// Refuses a distortion model other than plumb_bob, by name (ROS's `distortion_model`).
fn model(root: &Yaml) -> KeyResult<()> {
    match &root["distortion_model"] {
        Yaml::BadValue => Ok(()),
        Yaml::String(m) if m == PLUMB_BOB => Ok(()),
        Yaml::String(m) => Err((
            "distortion_model",
            format!(
                "is `{m}`; laservs models `{PLUMB_BOB}` only (OpenCV's k1, k2, p1, p2, k3), \
                 so a lens calibrated as `{m}` cannot be simulated as it is"
            ),
        )),
        other => Err((
            "distortion_model",
            format!("is {other:?}, not a model's name"),
        )),
    }
}

/// The first of `keys` the file has.
fn required<'a>(root: &'a Yaml, keys: &[&'static str]) -> KeyResult<(&'static str, &'a Yaml)> {
    keys.iter()
        .find_map(|k| match &root[*k] {
            Yaml::BadValue => None,
            v => Some((*k, v)),
        })
        .ok_or_else(|| {
            (
                keys[0],
                format!(
                    "missing: the file has none of {}",
                    keys.iter()
                        .map(|k| format!("`{k}`"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        })
}

/// A matrix as OpenCV (`!!opencv-matrix`, or JSON's `"type_id": "opencv-matrix"`) and ROS
/// write it: `rows`, `cols` and `data` in row-major order; `size` the shape it must have.
fn matrix(key: &'static str, node: &Yaml, size: Option<(usize, usize)>) -> KeyResult<Vec<f64>> {
    let refuse = |reason: String| (key, reason);
    if !matches!(node, Yaml::Hash(_)) {
        return Err(refuse(
            "is not a matrix (a mapping with `rows`, `cols` and `data`)".into(),
        ));
    }
    let dim = |name: &str| match &node[name] {
        Yaml::Integer(n) if *n >= 0 => Ok(*n as usize),
        Yaml::BadValue => Err(refuse(format!("has no `{name}`"))),
        v => Err(refuse(format!("has `{name}` = {v:?}, not a count"))),
    };
    let (rows, cols) = (dim("rows")?, dim("cols")?);
    let Yaml::Array(data) = &node["data"] else {
        return Err(refuse("has no `data` list".into()));
    };
    let values = data
        .iter()
        .map(|v| {
            number(v).ok_or_else(|| refuse(format!("has {v:?} in `data`, not a finite number")))
        })
        .collect::<KeyResult<Vec<f64>>>()?;
    if values.len() != rows * cols {
        return Err(refuse(format!(
            "is {rows} x {cols} but its `data` has {} numbers",
            values.len()
        )));
    }
    if let Some((r, c)) = size
        && (rows, cols) != (r, c)
    {
        return Err(refuse(format!("is {rows} x {cols}; it must be {r} x {c}")));
    }
    if size.is_none() && rows != 1 && cols != 1 {
        return Err(refuse(format!(
            "is {rows} x {cols}; it must be one row or one column"
        )));
    }
    Ok(values)
}

/// A finite number of the file (an integer or a real).
fn number(v: &Yaml) -> Option<f64> {
    match v {
        Yaml::Integer(n) => Some(*n as f64),
        Yaml::Real(_) => v.as_f64().filter(|x| x.is_finite()),
        _ => None,
    }
}

/// (fx, fy, principal point) of a camera matrix, refused unless it is a pinhole's: no skew,
/// last row (0, 0, 1).
fn intrinsics(key: &'static str, k: &[f64]) -> KeyResult<(f64, f64, [f64; 2])> {
    if k[1] != 0.0 {
        return Err((
            key,
            format!("has skew K[0][1] = {}; laservs's cameras have none", k[1]),
        ));
    }
    if k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 || k[8] != 1.0 {
        return Err((
            key,
            format!(
                "is not a camera matrix: its lower entries are ({}, {}, {}, {}), not (0, 0, 0, 1)",
                k[3], k[6], k[7], k[8]
            ),
        ));
    }
    Ok((k[0], k[4], [k[2], k[5]]))
}

/// plumb_bob `[k1, k2, p1, p2, k3]` from 4 or 5 coefficients; OpenCV's longer vectors are
/// other models, refused by name.
fn coefficients(key: &'static str, d: &[f64]) -> KeyResult<[f64; 5]> {
    match d.len() {
        4 => Ok([d[0], d[1], d[2], d[3], 0.0]),
        5 => Ok([d[0], d[1], d[2], d[3], d[4]]),
        n @ (8 | 12 | 14) => Err((
            key,
            format!(
                "has {n} coefficients, OpenCV's {} model; laservs models `{PLUMB_BOB}` \
                 (4 or 5 coefficients)",
                match n {
                    8 => "rational (ROS's `rational_polynomial`)",
                    12 => "thin-prism",
                    _ => "tilted",
                }
            ),
        )),
        n => Err((
            key,
            format!("has {n} coefficients; `{PLUMB_BOB}` has 4 or 5 (k1, k2, p1, p2[, k3])"),
        )),
    }
}

/// `image_width` and `image_height`, both or neither.
fn resolution(root: &Yaml) -> KeyResult<Option<[u32; 2]>> {
    let size = |key: &'static str| match &root[key] {
        Yaml::BadValue => Ok(None),
        Yaml::Integer(n) if *n >= 1 && *n <= i64::from(u32::MAX) => Ok(Some(*n as u32)),
        v => Err((key, format!("is {v:?}, not a whole number of pixels ≥ 1"))),
    };
    match (size("image_width")?, size("image_height")?) {
        (Some(w), Some(h)) => Ok(Some([w, h])),
        (None, None) => Ok(None),
        (Some(_), None) => Err((
            "image_height",
            "missing, though `image_width` is given".into(),
        )),
        (None, Some(_)) => Err((
            "image_width",
            "missing, though `image_height` is given".into(),
        )),
    }
}

/// A stereo file's `R` (3 x 3) and `T` (3 x 1), both or neither.
fn stereo(root: &Yaml) -> KeyResult<Option<RigToCamera>> {
    match (&root["R"], &root["T"]) {
        (Yaml::BadValue, Yaml::BadValue) => Ok(None),
        (Yaml::BadValue, _) => Err(("R", "missing, though `T` is given".into())),
        (_, Yaml::BadValue) => Err(("T", "missing, though `R` is given".into())),
        (r, t) => {
            let r = matrix("R", r, Some((3, 3)))?;
            let t = matrix("T", t, None)?;
            if t.len() != 3 {
                return Err(("T", format!("has {} entries; a translation has 3", t.len())));
            }
            Ok(Some(RigToCamera {
                rotation: [[r[0], r[1], r[2]], [r[3], r[4], r[5]], [r[6], r[7], r[8]]],
                translation: [t[0], t[1], t[2]],
            }))
        }
    }
}

fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Fills the keys `cc` leaves out from `file`: the focal lengths unless the table gives `f`,
/// `fx` or `fy`, the principal point, the resolution and the distortion, and, for a camera
/// whose table gives no pose, the file's stereo pose with `T` times `translation_scale`.
/// Refuses a `translation_scale` that is not a positive number or that scales nothing.
pub fn fill(cc: &mut CameraConfig, file: &CameraFile) -> Result<(), String> {
    if cc.f.is_none() && cc.fx.is_none() && cc.fy.is_none() {
        cc.fx = Some(file.fx);
        cc.fy = Some(file.fy);
    }
    cc.principal_point.get_or_insert(file.principal_point);
    if cc.resolution.is_none() {
        cc.resolution = file.resolution;
    }
    cc.distortion.get_or_insert(file.distortion);
    let posed = cc.center.is_some()
        || cc.look_at.is_some()
        || cc.rotation.is_some()
        || cc.rig_to_camera.is_some()
        || cc.from_camera0.is_some();
    let scale = cc.translation_scale.unwrap_or(1.0);
    if !(scale > 0.0 && scale.is_finite()) {
        return Err(format!(
            "must be a positive number of mm per unit, got {scale}"
        ));
    }
    match (posed, file.from_camera0) {
        (false, Some(x)) => {
            cc.from_camera0 = Some(RigToCamera {
                rotation: x.rotation,
                translation: x.translation.map(|t| t * scale),
            });
        }
        _ if cc.translation_scale.is_some() => {
            return Err(
                "scales the file's stereo `T`, but the camera does not take its pose from it"
                    .into(),
            );
        }
        _ => {}
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What OpenCV 5's `cv::FileStorage` writes for `calibrateCamera`'s K and D (OpenCV 4
    /// opens it with `%YAML:1.0` instead).
    const OPENCV_YAML: &str = "%YAML 1.2
---
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 800., 0., 320., 0., 810.5, 240.25, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -0.29999999999999999, 0.10000000000000001, 0.001, -0.002, 0. ]
";

    fn of_text(text: &str, camera: usize) -> KeyResult<CameraFile> {
        of_document(&parse(text).map_err(|e| ("", e))?, camera)
    }

    fn expected() -> CameraFile {
        CameraFile {
            fx: 800.0,
            fy: 810.5,
            principal_point: [320.0, 240.25],
            resolution: Some([640, 480]),
            distortion: [-0.3, 0.1, 0.001, -0.002, 0.0],
            from_camera0: None,
            sha256: String::new(),
        }
    }

    #[test]
    fn opencv_yaml_of_either_version_gives_its_numbers() {
        assert_eq!(of_text(OPENCV_YAML, 0).unwrap(), expected());
        let v4 = OPENCV_YAML.replace("%YAML 1.2", "%YAML:1.0");
        assert_eq!(of_text(&v4, 0).unwrap(), expected());
    }

    #[test]
    fn opencv_json_and_ros_camera_info_give_the_same_numbers() {
        let json = r#"{
    "image_width": 640,
    "image_height": 480,
    "camera_matrix": {
        "type_id": "opencv-matrix",
        "rows": 3,
        "cols": 3,
        "dt": "d",
        "data": [ 800.0, 0.0, 320.0, 0.0, 810.5, 240.25, 0.0, 0.0, 1.0 ]
    },
    "distortion_coefficients": {
        "type_id": "opencv-matrix",
        "rows": 1,
        "cols": 5,
        "dt": "d",
        "data": [ -0.29999999999999999, 0.10000000000000001, 0.001,
            -0.002, 0.0 ]
    }
}"#;
        assert_eq!(of_text(json, 0).unwrap(), expected());
        let ros = "image_width: 640
image_height: 480
camera_name: left
camera_matrix:
  rows: 3
  cols: 3
  data: [800, 0, 320, 0, 810.5, 240.25, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.3, 0.1, 0.001, -0.002, 0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
";
        assert_eq!(of_text(ros, 0).unwrap(), expected());
        let fisheye = ros.replace("plumb_bob", "equidistant");
        let (key, reason) = of_text(&fisheye, 0).unwrap_err();
        assert_eq!(key, "distortion_model");
        assert!(reason.contains("`equidistant`"), "{reason}");
    }

    #[test]
    fn a_stereo_file_gives_each_camera_its_own_and_the_second_its_pose() {
        let stereo = "%YAML:1.0
M1: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 800., 0., 320., 0., 810.5, 240.25, 0., 0., 1. ]
D1: !!opencv-matrix
   rows: 1
   cols: 4
   dt: d
   data: [ -0.3, 0.1, 0.001, -0.002 ]
M2: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 700., 0., 300., 0., 700., 200., 0., 0., 1. ]
D2: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ 0.01, 0., 0., 0., 0.002 ]
R: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 0., -1., 0., 1., 0., 0., 0., 0., 1. ]
T: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -16., 0.5, 0. ]
";
        let first = of_text(stereo, 0).unwrap();
        assert_eq!(first.resolution, None);
        assert_eq!(first.distortion, [-0.3, 0.1, 0.001, -0.002, 0.0]);
        assert_eq!(first.from_camera0, None);
        let second = of_text(stereo, 1).unwrap();
        assert_eq!((second.fx, second.principal_point), (700.0, [300.0, 200.0]));
        assert_eq!(second.distortion, [0.01, 0.0, 0.0, 0.0, 0.002]);
        assert_eq!(
            second.from_camera0,
            Some(RigToCamera {
                rotation: [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
                translation: [-16.0, 0.5, 0.0],
            })
        );
    }

    #[test]
    fn bad_files_name_the_key_and_the_reason() {
        let cases = [
            (
                OPENCV_YAML.replace("rows: 3\n   cols: 3", "rows: 3\n   cols: 4"),
                "camera_matrix",
                "3 x 4 but its `data` has 9",
            ),
            (
                OPENCV_YAML
                    .replace("cols: 5", "cols: 8")
                    .replace(", 0. ]", ", 0., 0., 0., 0. ]"),
                "distortion_coefficients",
                "rational",
            ),
            (
                OPENCV_YAML.replace("camera_matrix", "intrinsics"),
                "camera_matrix",
                "missing",
            ),
            (
                OPENCV_YAML.replace("distortion_coefficients", "dist"),
                "distortion_coefficients",
                "missing",
            ),
            (
                OPENCV_YAML.replace("0., 810.5", "2., 810.5"),
                "camera_matrix",
                "lower entries",
            ),
            (
                OPENCV_YAML.replace("800., 0.,", "800., 1.,"),
                "camera_matrix",
                "skew",
            ),
            (
                OPENCV_YAML.replace("image_height: 480\n", ""),
                "image_height",
                "missing",
            ),
            (
                OPENCV_YAML.replace("0.001", ".nan"),
                "distortion_coefficients",
                "not a finite number",
            ),
            (
                OPENCV_YAML.replace("data: [ 800.", "data: [ 800., 1."),
                "camera_matrix",
                "has 10 numbers",
            ),
            ("camera_matrix: [1, 2\n".to_string(), "", "not YAML or JSON"),
            ("- 1\n- 2\n".to_string(), "", "no mapping"),
        ];
        for (text, key, reason) in cases {
            let (k, r) = of_text(&text, 0).unwrap_err();
            assert_eq!(k, key, "{r}");
            assert!(r.contains(reason), "{key}: {r}");
        }
    }

    #[test]
    fn a_file_that_cannot_be_read_is_named() {
        let e = read(Path::new("/nonexistent/left.yaml"), 0).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("/nonexistent/left.yaml: cannot read it"),
            "{e}"
        );
    }
}
