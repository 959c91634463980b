//! The rig's `[[camera]]` tables: each camera's intrinsics and look-at pose, and the layouts
//! the configured laws cannot use.

use crate::config::{CameraConfig, ConfigError, LoadedConfig, RigToCamera};
use crate::cpu::camera::{Camera, CameraError, Distortion, intrinsics, look_at_rotation};
use crate::model::Law;
use crate::scenario::{MAX_CAMERAS, Rig};
use nalgebra::{Matrix3, Vector3};

/// The pivot may not lie within this angle (rad) of the line through the two camera centres.
pub const COLLINEAR_TOLERANCE_RAD: f64 = 1e-3;

type Result<T> = std::result::Result<T, ConfigError>;

/// The rig's cameras, refused where a configured law has no geometry to work with: a camera
/// at the pivot for the epipolar laws, and for the two-camera laws a shared centre or a pivot
/// on the baseline.
pub(super) fn cameras(cfg: &LoadedConfig, laws: &[Law]) -> Result<Rig<Camera>> {
    let list = &cfg.config.cameras;
    if list.is_empty() || list.len() > MAX_CAMERAS {
        return Err(cfg.error(
            "camera",
            format!(
                "the rig needs 1 or {MAX_CAMERAS} [[camera]] tables, got {}",
                list.len()
            ),
        ));
    }
    let first = camera(cfg, 0, &list[0], None)?;
    let cams = Rig::try_from_fn(list.len(), |i| match i {
        0 => Ok(first),
        _ => camera(cfg, i, &list[i], Some(&first)),
    })?;
    if laws.iter().any(|l| l.uses_epipolar_geometry())
        && let Some(i) = cams.iter().position(|c| c.c.norm() < 1e-9)
    {
        return Err(cfg.error(
            &format!("camera[{i}].center"),
            "a camera at the mirror pivot has no epipolar geometry with the laser",
        ));
    }
    if cams.len() == 2 && laws.iter().any(|l| l.cameras_used() == 2) {
        let (a, b) = (&cams[0].c, &cams[1].c);
        if (a - b).norm() < 1e-9 {
            return Err(cfg.error("camera[1].center", "both cameras have the same centre"));
        }
        let sin = a.normalize().cross(&b.normalize()).norm();
        if sin < COLLINEAR_TOLERANCE_RAD.sin() {
            return Err(cfg.error(
                "camera[1].center",
                format!(
                    "the mirror pivot lies within {:.1e} rad of the line through the camera \
                     centres: the trifocal law's epipolar planes coincide",
                    sin.asin()
                ),
            ));
        }
    }
    Ok(cams)
}

/// Camera `i` of the config (`first` is camera 0 for the others): its focal length as `f` or
/// `fx` and `fy`, its pose, its lens.
fn camera(
    cfg: &LoadedConfig,
    i: usize,
    cc: &CameraConfig,
    first: Option<&Camera>,
) -> Result<Camera> {
    let key = |k: &str| format!("camera[{i}].{k}");
    let (fx, fy) = match (cc.f, cc.fx, cc.fy) {
        (Some(f), None, None) => (f, f),
        (None, Some(fx), Some(fy)) => (fx, fy),
        (Some(_), _, _) => {
            return Err(cfg.error(&key("f"), "give either `f` or `fx` and `fy`, not both"));
        }
        _ => {
            return Err(cfg.error(
                &key("fx"),
                "give the focal length as `f` or as `fx` and `fy`",
            ));
        }
    };
    let (r, center) = pose(cfg, i, cc, first)?;
    let distortion = distortion(cfg, i, cc)?;
    let [cx, cy] = required(cfg, i, cc, "principal_point", cc.principal_point)?;
    let [w, h] = required(cfg, i, cc, "resolution", cc.resolution)?;
    Camera::new(
        intrinsics(fx, fy, cx, cy),
        r,
        center,
        f64::from(w),
        f64::from(h),
    )
    .map_err(|e| match e {
        CameraError::NonPositiveFocal => {
            let k = if cc.f.is_some() { "f" } else { "fx" };
            cfg.error(
                &key(k),
                format!("focal lengths must be positive, got ({fx}, {fy})"),
            )
        }
        _ => cfg.error(
            &key("resolution"),
            format!("must be at least 1 x 1, got {w} x {h}"),
        ),
    })
    .map(|cam| cam.with_distortion(distortion))
}

/// A key the camera's table must give, or its calibration file.
fn required<T>(
    cfg: &LoadedConfig,
    i: usize,
    cc: &CameraConfig,
    k: &str,
    v: Option<T>,
) -> Result<T> {
    v.ok_or_else(|| {
        let message = match &cc.file {
            Some(f) => format!("is required: neither the table nor its file {f} gives it"),
            None => "is required (or a calibration `file` that gives it)".to_string(),
        };
        cfg.error(&format!("camera[{i}].{k}"), message)
    })
}

/// Camera `i`'s lens distortion, refused where a coefficient is not finite.
fn distortion(cfg: &LoadedConfig, i: usize, cc: &CameraConfig) -> Result<Distortion> {
    let key = format!("camera[{i}].distortion");
    if let Some(c) = cc.distortion().iter().find(|c| !c.is_finite()) {
        return Err(cfg.error(&key, format!("has a coefficient that is not finite ({c})")));
    }
    Ok(Distortion::from_coefficients(cc.distortion()))
}

/// Camera `i`'s pose, (R with the camera axes as columns, C), from one of: `center` with
/// `look_at` (and `down`), `center` with `rotation`, or `rig_to_camera` (docs/model.md,
/// "Cameras").
fn pose(
    cfg: &LoadedConfig,
    i: usize,
    cc: &CameraConfig,
    first: Option<&Camera>,
) -> Result<(Matrix3<f64>, Vector3<f64>)> {
    if let Some(x) = cc.from_camera0 {
        return stereo_pose(cfg, i, cc, x, first);
    }
    let key = |k: &str| format!("camera[{i}].{k}");
    let given = |k: &str, v: bool| v.then(|| key(k));
    let extra = |keys: &[(&str, bool)]| keys.iter().find_map(|(k, v)| given(k, *v));
    let (look_at, rotation, opencv) = (cc.look_at, cc.rotation, cc.rig_to_camera);
    match (look_at, rotation, opencv) {
        (Some(at), None, None) => {
            let center = Vector3::from(required_center(cfg, i, cc, "look_at")?);
            let down = Vector3::from(cc.down.unwrap_or([0.0, 1.0, 0.0]));
            let r = look_at_rotation(center, Vector3::from(at), down).map_err(|e| match e {
                CameraError::LookAtIsCenter => {
                    cfg.error(&key("look_at"), "equals the camera centre")
                }
                _ => cfg.error(
                    &key("down"),
                    "is parallel to the viewing direction (or zero)",
                ),
            })?;
            Ok((r, center))
        }
        (None, Some(rows), None) => {
            if let Some(k) = extra(&[("down", cc.down.is_some())]) {
                return Err(cfg.error(&k, "belongs to a look-at pose, not to `rotation`"));
            }
            let center = Vector3::from(required_center(cfg, i, cc, "rotation")?);
            Ok((rotation_of(cfg, &key("rotation"), rows)?, center))
        }
        (None, None, Some(x)) => {
            if let Some(k) = extra(&[("center", cc.center.is_some()), ("down", cc.down.is_some())])
            {
                return Err(cfg.error(&k, "`rig_to_camera` gives the whole pose"));
            }
            let r_cv = rotation_of(cfg, &key("rig_to_camera.rotation"), x.rotation)?;
            // cP = R P + t: the camera axes in R0 are Rᵀ's columns, the centre −Rᵀ t.
            Ok((
                r_cv.transpose(),
                -(r_cv.transpose() * Vector3::from(x.translation)),
            ))
        }
        (None, None, None) => Err(cfg.error(
            &key("look_at"),
            "give the camera's pose: `center` with `look_at`, `center` with `rotation`, \
             `rig_to_camera`, or for a second camera `from_camera0`",
        )),
        _ => Err(cfg.error(
            &key(if look_at.is_some() {
                "rotation"
            } else {
                "rig_to_camera"
            }),
            "give one pose: `look_at`, `rotation` or `rig_to_camera`",
        )),
    }
}

/// Camera `i`'s pose from camera 0's and the stereo extrinsics `c_iP = R c0P + T`: the
/// rig-to-camera map is `R R0ᵀ`, with translation `T − R R0ᵀ C0` (docs/model.md, "Cameras").
fn stereo_pose(
    cfg: &LoadedConfig,
    i: usize,
    cc: &CameraConfig,
    x: RigToCamera,
    first: Option<&Camera>,
) -> Result<(Matrix3<f64>, Vector3<f64>)> {
    let key = |k: &str| format!("camera[{i}].{k}");
    let Some(c0) = first else {
        return Err(cfg.error(
            &key("from_camera0"),
            "camera 0 is the reference of the stereo pose; give it a pose of its own",
        ));
    };
    let others = [
        ("center", cc.center.is_some()),
        ("look_at", cc.look_at.is_some()),
        ("down", cc.down.is_some()),
        ("rotation", cc.rotation.is_some()),
        ("rig_to_camera", cc.rig_to_camera.is_some()),
    ];
    if let Some((k, _)) = others.iter().find(|(_, given)| *given) {
        return Err(cfg.error(&key(k), "`from_camera0` gives the whole pose"));
    }
    let r = rotation_of(cfg, &key("from_camera0.rotation"), x.rotation)?;
    let rig_to_cam = r * c0.r.transpose();
    let t = Vector3::from(x.translation) - rig_to_cam * c0.c;
    Ok((rig_to_cam.transpose(), -(rig_to_cam.transpose() * t)))
}

fn required_center(
    cfg: &LoadedConfig,
    i: usize,
    cc: &CameraConfig,
    with: &str,
) -> Result<[f64; 3]> {
    cc.center.ok_or_else(|| {
        cfg.error(
            &format!("camera[{i}].center"),
            format!("`{with}` needs the camera's `center`"),
        )
    })
}

/// A rotation as written (rows), refused unless orthonormal to 1e-9 with determinant +1.
fn rotation_of(cfg: &LoadedConfig, key: &str, rows: [[f64; 3]; 3]) -> Result<Matrix3<f64>> {
    let r = Matrix3::from_fn(|a, b| rows[a][b]);
    let off = (r.transpose() * r - Matrix3::identity()).abs().max();
    if !(off <= ROTATION_TOLERANCE) {
        return Err(cfg.error(
            key,
            format!("is not orthonormal: RᵀR differs from the identity by {off:.1e} (at most {ROTATION_TOLERANCE:e})"),
        ));
    }
    let det = r.determinant();
    if !((det - 1.0).abs() <= ROTATION_TOLERANCE) {
        return Err(cfg.error(
            key,
            format!("has determinant {det}: a rotation's is +1 (this one reflects)"),
        ));
    }
    Ok(r)
}

/// How far from orthonormal (each entry of RᵀR − I) and from determinant 1 a rotation may be.
pub const ROTATION_TOLERANCE: f64 = 1e-9;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::TEST_RIG;

    fn rig() -> LoadedConfig {
        LoadedConfig::parse(TEST_RIG).unwrap()
    }

    /// TEST_RIG's camera 0, as its table gives it.
    fn camera_0() -> CameraConfig {
        CameraConfig {
            center: Some([8.0, -5.0, 0.0]),
            look_at: Some([0.0, 0.0, 30.0]),
            down: None,
            rotation: None,
            rig_to_camera: None,
            f: Some(800.0),
            fx: None,
            fy: None,
            from_camera0: None,
            principal_point: Some([320.0, 240.0]),
            distortion: None,
            resolution: Some([640, 480]),
            file: None,
            translation_scale: None,
        }
    }

    /// A camera resolved without reference to another.
    fn single(cfg: &LoadedConfig, i: usize, cc: &CameraConfig) -> Result<Camera> {
        camera(cfg, i, cc, None)
    }

    fn close(a: Vector3<f64>, b: Vector3<f64>) -> bool {
        (a - b).norm() < 1e-12
    }

    #[test]
    fn a_look_at_camera_points_its_axis_at_its_target() {
        let cam = single(&rig(), 0, &camera_0()).unwrap();
        // z_c = unit((0, 0, 30) - (8, -5, 0)) = (-8, 5, 30) / sqrt(989); with down = (0, 1, 0),
        // x_c = unit(down x z_c) = unit((30, 0, 8)) = (30, 0, 8) / sqrt(964).
        let z = Vector3::new(-8.0, 5.0, 30.0) / 989f64.sqrt();
        let x = Vector3::new(30.0, 0.0, 8.0) / 964f64.sqrt();
        assert!(close(cam.r.column(2).into_owned(), z), "{}", cam.r);
        assert!(close(cam.r.column(0).into_owned(), x), "{}", cam.r);
        assert_eq!(cam.c, Vector3::new(8.0, -5.0, 0.0));
        // K = [[f, 0, cx], [0, f, cy], [0, 0, 1]].
        assert_eq!(cam.k[(0, 0)], 800.0);
        assert_eq!(cam.k[(1, 1)], 800.0);
        assert_eq!((cam.k[(0, 2)], cam.k[(1, 2)]), (320.0, 240.0));
        assert_eq!((cam.width, cam.height), (640.0, 480.0));
    }

    fn rows(r: &Matrix3<f64>) -> [[f64; 3]; 3] {
        std::array::from_fn(|a| std::array::from_fn(|b| r[(a, b)]))
    }

    #[test]
    fn a_calibrated_pose_is_the_look_at_pose_it_writes_down() {
        let cfg = rig();
        let look = single(&cfg, 0, &camera_0()).unwrap();
        let rotation = CameraConfig {
            look_at: None,
            rotation: Some(rows(&look.r)),
            ..camera_0()
        };
        assert_eq!(single(&cfg, 0, &rotation).unwrap(), look);
        // OpenCV's extrinsics: R_cv = Rᵀ, t = −R_cv C.
        let r_cv = look.r.transpose();
        let t = -(r_cv * look.c);
        let opencv = CameraConfig {
            center: None,
            look_at: None,
            rig_to_camera: Some(crate::config::RigToCamera {
                rotation: rows(&r_cv),
                translation: [t.x, t.y, t.z],
            }),
            ..camera_0()
        };
        let cam = single(&cfg, 0, &opencv).unwrap();
        assert!((cam.r - look.r).abs().max() < 1e-15 && (cam.c - look.c).norm() < 1e-12);
        // The same point projects to the same pixel.
        let p = Vector3::new(1.0, -2.0, 29.0);
        assert!((cam.project(&p).unwrap() - look.project(&p).unwrap()).norm() < 1e-9);
    }

    #[test]
    fn a_rotation_that_is_not_one_is_refused() {
        let cfg = rig();
        let with = |r: [[f64; 3]; 3]| CameraConfig {
            look_at: None,
            rotation: Some(r),
            ..camera_0()
        };
        let e = single(
            &cfg,
            0,
            &with([[1.0, 0.0, 0.0], [0.0, 1.0, 1e-8], [0.0, 0.0, 1.0]]),
        )
        .unwrap_err();
        assert_eq!(e.key, "camera[0].rotation");
        assert!(e.message.contains("not orthonormal"), "{e}");
        // Within 1e-9 it is a rotation.
        assert!(
            single(
                &cfg,
                0,
                &with([[1.0, 0.0, 0.0], [0.0, 1.0, 1e-10], [0.0, -1e-10, 1.0]])
            )
            .is_ok()
        );
        let e = single(
            &cfg,
            0,
            &with([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]]),
        )
        .unwrap_err();
        assert!(e.message.contains("determinant -1"), "{e}");
        // One pose only, and each with what it needs.
        let both = CameraConfig {
            rotation: Some([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
            ..camera_0()
        };
        assert!(
            single(&cfg, 0, &both)
                .unwrap_err()
                .message
                .contains("give one pose")
        );
        let no_center = CameraConfig {
            center: None,
            ..camera_0()
        };
        assert_eq!(
            single(&cfg, 0, &no_center).unwrap_err().key,
            "camera[0].center"
        );
        let none = CameraConfig {
            look_at: None,
            ..camera_0()
        };
        assert!(
            single(&cfg, 0, &none)
                .unwrap_err()
                .message
                .contains("give the camera's pose")
        );
    }

    #[test]
    fn a_stereo_pose_places_the_second_camera_where_its_extrinsics_say() {
        let cfg = rig();
        let c0 = single(&cfg, 0, &camera_0()).unwrap();
        let one = CameraConfig {
            center: Some([-8.0, -5.0, 0.0]),
            ..camera_0()
        };
        let c1 = single(&cfg, 1, &one).unwrap();
        // stereoCalibrate's R and T: c1P = R c0P + T, with c_iP = R_iᵀ (P − C_i).
        let r = c1.r.transpose() * c0.r;
        let t = c1.r.transpose() * (c0.c - c1.c);
        let stereo = CameraConfig {
            center: None,
            look_at: None,
            from_camera0: Some(crate::config::RigToCamera {
                rotation: rows(&r),
                translation: [t.x, t.y, t.z],
            }),
            ..camera_0()
        };
        let got = camera(&cfg, 1, &stereo, Some(&c0)).unwrap();
        assert!((got.r - c1.r).abs().max() < 1e-15, "{} {}", got.r, c1.r);
        assert!((got.c - c1.c).norm() < 1e-12, "{} {}", got.c, c1.c);
        // Camera 0 is the reference; a second pose beside it is refused.
        let e = camera(&cfg, 0, &stereo, None).unwrap_err();
        assert_eq!(e.key, "camera[0].from_camera0");
        let both = CameraConfig {
            center: Some([1.0, 0.0, 0.0]),
            ..stereo
        };
        let e = camera(&cfg, 1, &both, Some(&c0)).unwrap_err();
        assert_eq!(e.key, "camera[1].center");
    }

    #[test]
    fn bad_camera_values_name_their_key() {
        let cfg = rig();
        let both = CameraConfig {
            fx: Some(800.0),
            fy: Some(800.0),
            ..camera_0()
        };
        assert_eq!(single(&cfg, 1, &both).unwrap_err().key, "camera[1].f");
        let at_center = CameraConfig {
            look_at: Some([8.0, -5.0, 0.0]),
            ..camera_0()
        };
        assert_eq!(
            single(&cfg, 0, &at_center).unwrap_err().key,
            "camera[0].look_at"
        );
        let negative = CameraConfig {
            f: Some(-1.0),
            ..camera_0()
        };
        let e = single(&cfg, 0, &negative).unwrap_err();
        assert_eq!(e.key, "camera[0].f");
        assert_eq!(e.message, "focal lengths must be positive, got (-1, -1)");
    }

    #[test]
    fn two_camera_laws_refuse_a_pivot_on_the_baseline() {
        // Centres (8, 0, 0) and (-8, 0, 0): the pivot (origin) lies on their line, sin = 0.
        let source = TEST_RIG
            .replace("center = [8.0, -5.0, 0.0]", "center = [8.0, 0.0, 0.0]")
            .replace("center = [-8.0, -5.0, 0.0]", "center = [-8.0, 0.0, 0.0]");
        let cfg = LoadedConfig::parse(&source).unwrap();
        let e = cameras(&cfg, &[Law::Trifocal]).unwrap_err();
        assert_eq!(e.key, "camera[1].center");
        assert!(e.message.contains("line through the camera centres"), "{e}");
        // A one-camera law has no baseline to mind.
        assert_eq!(cameras(&cfg, &[Law::Epipolar]).unwrap().len(), 2);
    }

    #[test]
    fn epipolar_laws_refuse_a_camera_at_the_pivot() {
        let source = TEST_RIG.replace("center = [-8.0, -5.0, 0.0]", "center = [0.0, 0.0, 0.0]");
        let cfg = LoadedConfig::parse(&source).unwrap();
        let e = cameras(&cfg, &[Law::Epipolar]).unwrap_err();
        assert_eq!(e.key, "camera[1].center");
        assert!(cameras(&cfg, &[Law::Standard]).is_ok());
    }
}
