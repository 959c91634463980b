//! Foxglove-native topics beside each recorded trial's `laservs.Step`, so that a recording
//! opens ready in Foxglove's Image and Plot panels. Per camera `i` of a trial `/p…/trial_…/law`:
//!
//! - `…/camera_i/calibration`: one `foxglove.CameraCalibration` (K, resolution, frame id) at
//!   the first step;
//! - `…/camera_i/image`: one blank `foxglove.CompressedImage` (a 1-bit PNG of the camera's
//!   resolution) at the first step: the Image panel draws annotations over an image, so it
//!   gets one to draw them on;
//! - `…/camera_i/annotations`: one `foxglove.ImageAnnotations` per step: the true spot and the
//!   measured one as points, the target as a circle (pixel coordinates);
//! - `…/camera_i/path`: the true path so far as a line strip, at most [`PATH_MESSAGES`] times
//!   per trial with its vertices decimated alike (republishing the whole path at every step
//!   would grow as N²).
//!
//! The schemas are Foxglove's own, vendored in `schemas/foxglove/` (their source, licence and
//! SHA-256 are recorded there and tested) and written to the MCAP byte for byte.

use super::step::{Pixel, StepMessage};
use crate::config::CameraConfig;
use serde::Serialize;

/// The vendored schemas: (schema name, file name, the file's bytes).
pub const SCHEMAS: [(&str, &str, &str); 3] = [
    (
        "foxglove.CameraCalibration",
        "CameraCalibration.json",
        include_str!("../../schemas/foxglove/CameraCalibration.json"),
    ),
    (
        "foxglove.CompressedImage",
        "CompressedImage.json",
        include_str!("../../schemas/foxglove/CompressedImage.json"),
    ),
    (
        "foxglove.ImageAnnotations",
        "ImageAnnotations.json",
        include_str!("../../schemas/foxglove/ImageAnnotations.json"),
    ),
];

/// The most `path` messages of one camera in one trial.
pub const PATH_MESSAGES: usize = 50;
/// The layout a report ships beside its recording.
pub const LAYOUT_FILE: &str = "foxglove-layout.json";

/// A camera's intrinsics, resolution and true lens distortion, as the config (with its calibration
/// file) gives them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraInfo {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub width: u32,
    pub height: u32,
    /// The true lens's plumb_bob coefficients.
    pub d: [f64; 5],
}

impl CameraInfo {
    /// From a `[[camera]]` table (validated before any recording is written).
    pub fn of_config(c: &CameraConfig) -> CameraInfo {
        CameraInfo {
            fx: c.f.or(c.fx).unwrap_or(f64::NAN),
            fy: c.f.or(c.fy).unwrap_or(f64::NAN),
            cx: c.principal_point.map_or(f64::NAN, |p| p[0]),
            cy: c.principal_point.map_or(f64::NAN, |p| p[1]),
            width: c.resolution.map_or(0, |r| r[0]),
            height: c.resolution.map_or(0, |r| r[1]),
            d: c.distortion(),
        }
    }
}

/// Which of the topics of a camera.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Topic {
    Calibration,
    Image,
    Annotations,
    Path,
}

impl Topic {
    pub const ALL: [Topic; 4] = [
        Topic::Calibration,
        Topic::Image,
        Topic::Annotations,
        Topic::Path,
    ];

    /// The topic of camera `camera` of the trial recorded on `trial_topic`.
    pub fn of(self, trial_topic: &str, camera: usize) -> String {
        let what = match self {
            Topic::Calibration => "calibration",
            Topic::Image => "image",
            Topic::Annotations => "annotations",
            Topic::Path => "path",
        };
        format!("{trial_topic}/camera_{camera}/{what}")
    }

    /// The index of its schema in [`SCHEMAS`].
    pub fn schema(self) -> usize {
        match self {
            Topic::Calibration => 0,
            Topic::Image => 1,
            Topic::Annotations | Topic::Path => 2,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Timestamp {
    pub sec: u32,
    pub nsec: u32,
}

impl Timestamp {
    /// The step's time as MCAP's `log_time` (ns) and as a Foxglove timestamp.
    pub fn of(t: f64) -> (u64, Timestamp) {
        let ns = (t * 1e9).round().max(0.0) as u64;
        let ts = Timestamp {
            sec: (ns / 1_000_000_000) as u32,
            nsec: (ns % 1_000_000_000) as u32,
        };
        (ns, ts)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
struct Color {
    r: f64,
    g: f64,
    b: f64,
    a: f64,
}

const TRUE_SPOT: Color = Color {
    r: 0.1,
    g: 0.8,
    b: 0.2,
    a: 1.0,
};
const MEASURED: Color = Color {
    r: 1.0,
    g: 0.6,
    b: 0.0,
    a: 1.0,
};
const TARGET: Color = Color {
    r: 0.9,
    g: 0.1,
    b: 0.1,
    a: 1.0,
};
const NONE: Color = Color {
    r: 0.0,
    g: 0.0,
    b: 0.0,
    a: 0.0,
};

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
struct Point2 {
    x: f64,
    y: f64,
}

impl From<Pixel> for Point2 {
    fn from(p: Pixel) -> Self {
        Point2 { x: p.u, y: p.v }
    }
}

/// `foxglove.PointsAnnotation` types.
const POINTS: u8 = 1;
const LINE_STRIP: u8 = 3;

#[derive(Clone, Debug, PartialEq, Serialize)]
struct PointsAnnotation {
    timestamp: Timestamp,
    #[serde(rename = "type")]
    kind: u8,
    points: Vec<Point2>,
    outline_color: Color,
    outline_colors: Vec<Color>,
    fill_color: Color,
    thickness: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
struct CircleAnnotation {
    timestamp: Timestamp,
    position: Point2,
    diameter: f64,
    thickness: f64,
    fill_color: Color,
    outline_color: Color,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
struct ImageAnnotations {
    circles: Vec<CircleAnnotation>,
    points: Vec<PointsAnnotation>,
    texts: Vec<serde_json::Value>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[allow(non_snake_case)]
struct CameraCalibration {
    timestamp: Timestamp,
    frame_id: String,
    width: u32,
    height: u32,
    distortion_model: &'static str,
    D: Vec<f64>,
    K: [f64; 9],
    R: [f64; 9],
    P: [f64; 12],
}

#[derive(Clone, Debug, PartialEq, Serialize)]
struct CompressedImage {
    timestamp: Timestamp,
    frame_id: String,
    data: String,
    format: &'static str,
}

/// One message to write: its topic kind, camera, log time (ns) and JSON payload.
pub struct Message {
    pub topic: Topic,
    pub camera: usize,
    pub log_time: u64,
    pub data: Vec<u8>,
}

fn point(ts: Timestamp, p: Pixel, color: Color, thickness: f64) -> PointsAnnotation {
    PointsAnnotation {
        timestamp: ts,
        kind: POINTS,
        points: vec![p.into()],
        outline_color: color,
        outline_colors: Vec::new(),
        fill_color: color,
        thickness,
    }
}

/// Every Foxglove message of one recorded trial, camera by camera, in time order per topic.
pub fn messages(steps: &[StepMessage], cameras: &[CameraInfo]) -> Vec<Message> {
    let mut out = Vec::new();
    let Some(first) = steps.first() else {
        return out;
    };
    let stride = steps.len().div_ceil(PATH_MESSAGES).max(1);
    for (i, cam) in cameras.iter().enumerate().take(first.cameras.len()) {
        let frame_id = format!("camera_{i}");
        let (t0, ts0) = Timestamp::of(first.t);
        let calibration = CameraCalibration {
            timestamp: ts0,
            frame_id: frame_id.clone(),
            width: cam.width,
            height: cam.height,
            distortion_model: "plumb_bob",
            D: cam.d.to_vec(),
            K: [cam.fx, 0.0, cam.cx, 0.0, cam.fy, cam.cy, 0.0, 0.0, 1.0],
            R: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            P: [
                cam.fx, 0.0, cam.cx, 0.0, 0.0, cam.fy, cam.cy, 0.0, 0.0, 0.0, 1.0, 0.0,
            ],
        };
        out.push(Message {
            topic: Topic::Calibration,
            camera: i,
            log_time: t0,
            data: json(&calibration),
        });
        let image = CompressedImage {
            timestamp: ts0,
            frame_id,
            data: base64(&blank_png(cam.width, cam.height)),
            format: "png",
        };
        out.push(Message {
            topic: Topic::Image,
            camera: i,
            log_time: t0,
            data: json(&image),
        });
        let mut path: Vec<Point2> = Vec::new();
        for (j, s) in steps.iter().enumerate() {
            let (t, ts) = Timestamp::of(s.t);
            let c = &s.cameras[i];
            let mut points = Vec::new();
            if let Some(p) = c.truth {
                points.push(point(ts, p, TRUE_SPOT, 6.0));
            }
            if let Some(p) = c.measured {
                points.push(point(ts, p, MEASURED, 4.0));
            }
            let circles = c
                .target
                .map(|p| CircleAnnotation {
                    timestamp: ts,
                    position: p.into(),
                    diameter: 12.0,
                    thickness: 2.0,
                    fill_color: NONE,
                    outline_color: TARGET,
                })
                .into_iter()
                .collect();
            out.push(Message {
                topic: Topic::Annotations,
                camera: i,
                log_time: t,
                data: json(&ImageAnnotations {
                    circles,
                    points,
                    texts: Vec::new(),
                }),
            });
            let last = j + 1 == steps.len();
            if let Some(p) = c.truth
                && (j % stride == 0 || last)
            {
                path.push(p.into());
            }
            if (j + 1) % stride == 0 || last {
                let strip = PointsAnnotation {
                    timestamp: ts,
                    kind: LINE_STRIP,
                    points: path.clone(),
                    outline_color: TRUE_SPOT,
                    outline_colors: Vec::new(),
                    fill_color: NONE,
                    thickness: 1.5,
                };
                out.push(Message {
                    topic: Topic::Path,
                    camera: i,
                    log_time: t,
                    data: json(&ImageAnnotations {
                        circles: Vec::new(),
                        points: vec![strip],
                        texts: Vec::new(),
                    }),
                });
            }
        }
    }
    out
}

fn json<T: Serialize>(v: &T) -> Vec<u8> {
    serde_json::to_vec(v).expect("plain data serialises")
}

/// A black `width` x `height` PNG, 1 bit per pixel, its image data in stored (uncompressed)
/// deflate blocks: a few kB that the MCAP's zstd chunks compress to almost nothing.
pub fn blank_png(width: u32, height: u32) -> Vec<u8> {
    let row = 1 + width.div_ceil(8) as usize;
    let raw = vec![0u8; row * height as usize];
    let mut zlib = vec![0x78, 0x01];
    let blocks: Vec<&[u8]> = raw.chunks(65_535).collect();
    for (k, block) in blocks.iter().enumerate() {
        zlib.push(u8::from(k + 1 == blocks.len()));
        let len = block.len() as u16;
        zlib.extend(len.to_le_bytes());
        zlib.extend((!len).to_le_bytes());
        zlib.extend_from_slice(block);
    }
    zlib.extend(adler32(&raw).to_be_bytes());
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = Vec::new();
    ihdr.extend(width.to_be_bytes());
    ihdr.extend(height.to_be_bytes());
    // Bit depth 1, greyscale, deflate, no filter method beyond 0, no interlace.
    ihdr.extend([1, 0, 0, 0, 0]);
    chunk(&mut png, b"IHDR", &ihdr);
    chunk(&mut png, b"IDAT", &zlib);
    chunk(&mut png, b"IEND", &[]);
    png
}

fn chunk(png: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
    png.extend((data.len() as u32).to_be_bytes());
    let start = png.len();
    png.extend_from_slice(kind);
    png.extend_from_slice(data);
    let crc = crc32(&png[start..]);
    png.extend(crc.to_be_bytes());
}

/// CRC-32 (ISO 3309, as PNG uses it), bit by bit: a few kB per trial.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in bytes {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 == 1 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

fn adler32(bytes: &[u8]) -> u32 {
    let (mut a, mut b) = (1u32, 0u32);
    for &x in bytes {
        a = (a + u32::from(x)) % 65_521;
        b = (b + a) % 65_521;
    }
    (b << 16) | a
}

/// Standard base64 with padding.
pub fn base64(bytes: &[u8]) -> String {
    const ABC: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for group in bytes.chunks(3) {
        let n = (u32::from(group[0]) << 16)
            | (u32::from(*group.get(1).unwrap_or(&0)) << 8)
            | u32::from(*group.get(2).unwrap_or(&0));
        for k in 0..4 {
            if k <= group.len() {
                out.push(ABC[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// A Foxglove message path for `field` of `topic`, the topic quoted where it holds characters
/// a bare path may not.
fn message_path(topic: &str, field: &str) -> String {
    if topic
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/')
    {
        format!("{topic}.{field}")
    } else {
        format!("\"{topic}\".{field}")
    }
}

/// The layout a user imports (Layouts → Import from file): an Image panel per camera of the
/// first recorded trial (its image, calibration, annotations and path), and a Plot panel of
/// `error_px` against time for every recorded trial (`trials`: each trial topic with its
/// camera count).
pub fn layout(trials: &[(String, usize)]) -> serde_json::Value {
    use serde_json::json;
    let mut config = serde_json::Map::new();
    let mut images = Vec::new();
    if let Some((topic, cameras)) = trials.first() {
        for i in 0..*cameras {
            let id = format!("Image!camera{i}");
            config.insert(
                id.clone(),
                json!({
                    "imageMode": {
                        "imageTopic": Topic::Image.of(topic, i),
                        "calibrationTopic": Topic::Calibration.of(topic, i),
                        "annotations": {
                            Topic::Annotations.of(topic, i): {"visible": true},
                            Topic::Path.of(topic, i): {"visible": true},
                        },
                    },
                }),
            );
            images.push(id);
        }
    }
    let paths: Vec<serde_json::Value> = trials
        .iter()
        .map(|(topic, _)| {
            json!({"value": message_path(topic, "error_px"), "enabled": true, "timestampMethod": "receiveTime", "label": topic})
        })
        .collect();
    config.insert(
        "Plot!error".into(),
        json!({"title": "image error in camera 0 (px)", "paths": paths, "showLegend": true, "xAxisVal": "timestamp"}),
    );
    let images_node = match images.len() {
        0 => json!(null),
        1 => json!(images[0]),
        _ => json!({"direction": "column", "first": images[0], "second": images[1]}),
    };
    let layout = if images_node.is_null() {
        json!("Plot!error")
    } else {
        json!({"direction": "row", "first": images_node, "second": "Plot!error", "splitPercentage": 60})
    };
    json!({
        "configById": config,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1},
        "layout": layout,
    })
}

/// Every topic a layout names (image, calibration and annotation topics, and the topic of
/// each plotted path).
pub fn layout_topics(layout: &serde_json::Value) -> Vec<String> {
    let mut out = Vec::new();
    let Some(config) = layout["configById"].as_object() else {
        return out;
    };
    for panel in config.values() {
        let m = &panel["imageMode"];
        for key in ["imageTopic", "calibrationTopic"] {
            if let Some(t) = m[key].as_str() {
                out.push(t.to_string());
            }
        }
        if let Some(a) = m["annotations"].as_object() {
            out.extend(a.keys().cloned());
        }
        for p in panel["paths"].as_array().into_iter().flatten() {
            if let Some(v) = p["value"].as_str() {
                let topic = match v.strip_prefix('"') {
                    Some(rest) => rest.split('"').next().unwrap_or(""),
                    None => v.rsplit_once('.').map_or(v, |(t, _)| t),
                };
                out.push(topic.to_string());
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use sha2::{Digest, Sha256};

    /// The vendored schemas are the files whose SHA-256 was recorded from the upstream
    /// package when they were vendored (`schemas/foxglove/SOURCE.json`).
    #[test]
    fn vendored_schemas_have_their_recorded_hashes() {
        let source: serde_json::Value =
            serde_json::from_str(include_str!("../../schemas/foxglove/SOURCE.json")).unwrap();
        for (name, file, text) in SCHEMAS {
            let hash = crate::campaign::hex(&Sha256::digest(text.as_bytes()));
            assert_eq!(source["sha256"][file], hash.as_str(), "{file}");
            let doc: serde_json::Value = serde_json::from_str(text).unwrap();
            assert_eq!(doc["title"], name);
        }
        assert_eq!(source["sha256"].as_object().unwrap().len(), SCHEMAS.len());
    }

    #[test]
    fn a_blank_png_is_well_formed() {
        let png = blank_png(13, 3);
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        // IHDR: length 13, then width 13 and height 3, bit depth 1, greyscale.
        assert_eq!(&png[8..16], &[0, 0, 0, 13, b'I', b'H', b'D', b'R']);
        assert_eq!(&png[16..24], &[0, 0, 0, 13, 0, 0, 0, 3]);
        assert_eq!(&png[24..26], &[1, 0]);
        assert!(png.ends_with(&[0, 0, 0, 0, b'I', b'E', b'N', b'D', 0xAE, 0x42, 0x60, 0x82]));
    }

    #[test]
    fn base64_by_the_rfc_examples() {
        // RFC 4648, section 10.
        for (plain, coded) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(plain.as_bytes()), coded);
        }
    }

    #[test]
    fn crc_and_adler_by_their_check_values() {
        // The CRC-32 check value of "123456789", and Adler-32 of "Wikipedia" (0x11E60398).
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(adler32(b"Wikipedia"), 0x11E6_0398);
    }

    #[test]
    fn message_paths_quote_what_needs_it() {
        assert_eq!(
            message_path("/p0/trial_000001/epipolar", "error_px"),
            "/p0/trial_000001/epipolar.error_px"
        );
        assert_eq!(
            message_path("/p0/trial_000001/epipolar-printed", "error_px"),
            "\"/p0/trial_000001/epipolar-printed\".error_px"
        );
        let l = layout(&[("/p0/trial_000000/epipolar-printed".into(), 2)]);
        let topics = layout_topics(&l);
        assert!(topics.contains(&"/p0/trial_000000/epipolar-printed".to_string()));
        assert!(topics.contains(&"/p0/trial_000000/epipolar-printed/camera_1/path".to_string()));
        assert_eq!(topics.len(), 9);
    }
}
