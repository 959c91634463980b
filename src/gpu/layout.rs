//! The structs shared with `shaders/layout.wgsl`, `#[repr(C)]` + `Pod`, and the packing of a
//! [`Scenario`] (f64) into them (f32). A test compares every member offset with naga's layout
//! of the WGSL structs.

use crate::cpu::laws::LawCamera;
use crate::cpu::metrics::Metrics;
use crate::cpu::surface::Shape;
use crate::cpu::target::TargetPath;
use crate::cpu::trial::StepRecord;
use crate::model::{Failure, Law, Metric};
use crate::scenario::{MAX_CAMERAS, Scenario};
use bytemuck::{Pod, Zeroable};
use nalgebra::{Matrix3, Vector2, Vector3};

/// `Surface.kind` and `Target.kind` codes (the SURFACE_* and TARGET_* constants of the WGSL).
pub const SURFACE_PLANE: u32 = 0;
pub const SURFACE_SPHERE: u32 = 1;
pub const SURFACE_CYLINDER: u32 = 2;
pub const SURFACE_BUMPS: u32 = 3;
pub const TARGET_FIXED: u32 = 0;
pub const TARGET_CIRCLE: u32 = 1;
pub const TARGET_LINE: u32 = 2;

pub type Vec4 = [f32; 4];
/// `mat3x3<f32>`: three columns, each padded to 16 bytes.
pub type Mat3 = [Vec4; 3];

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Camera {
    pub r: Mat3,
    pub c: Vec4,
    pub k: Vec4,
    pub size: Vec4,
    /// (k1, k2, p1, p2)
    pub d: Vec4,
    /// (k3, the fold radius squared or 0 for none, 1 when distorted, 0)
    pub d2: Vec4,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct LawCameraGpu {
    pub r: Mat3,
    pub e: Mat3,
    pub f: Mat3,
    pub k: Vec4,
    pub k_inv: Vec4,
    pub c: Vec4,
    /// (k1, k2, p1, p2)
    pub d: Vec4,
    /// (k3, 1 when distorted, 0, 0)
    pub d2: Vec4,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Surface {
    pub kind: u32,
    pub _pad: [u32; 3],
    pub a: Vec4,
    pub b: Vec4,
    pub e2: Vec4,
    pub p: Vec4,
    pub motion: Vec4,
    pub direction: Vec4,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Target {
    pub kind: u32,
    pub _pad: [u32; 3],
    pub a: Vec4,
    pub e1: Vec4,
    pub e2: Vec4,
    pub p: Vec4,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Trial {
    pub cameras: [Camera; MAX_CAMERAS],
    pub law_cameras: [LawCameraGpu; MAX_CAMERAS],
    pub surface: Surface,
    pub target_path: Target,
    pub plane: Vec4,
    pub start: Vec4,
    pub sim: Vec4,
    pub sensor: Vec4,
    pub ints: [u32; 4],
    pub key: [u32; 4],
    /// The given targets' offsets from the target's images (u0, v0, u1, v1).
    pub target_offset: Vec4,
    /// The stereo correction's pair in normalised coordinates (`stereo_pair`).
    pub stereo_f: Mat3,
    pub stereo_e0: Vec4,
    pub stereo_e1: Vec4,
    pub stereo_origin: Vec4,
    /// Camera 0's image of the trifocal fixed point (xy; z = 1 when there is one), w = 1 when
    /// the metrics of incoherent targets apply.
    pub fixed_point: Vec4,
    /// Each law's gain schedule by its code: (a, b, λ∞, 0), λ(x) = a e^(−b x) + λ∞.
    pub gains: [Vec4; MAX_LAWS],
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct TrialResult {
    pub failure: u32,
    pub converged: u32,
    pub present: u32,
    /// Steps written to the records (recording dispatches only).
    pub recorded: u32,
    pub metrics: [f32; Metric::ALL.len()],
}

/// One recorded step; see `StepRecord` in `shaders/layout.wgsl` for the flags.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct StepRecordGpu {
    pub k: u32,
    pub flags: u32,
    pub _pad: [u32; 2],
    pub errors: Vec4,
    pub p_true: Vec4,
    pub p_meas: Vec4,
    pub p_target: Vec4,
    pub z: Vec4,
    pub omega: Vec4,
}

impl StepRecordGpu {
    /// Back to the CPU's form.
    pub fn to_cpu(&self) -> StepRecord {
        let flag = |bit: u32| self.flags >> bit & 1 == 1;
        let pixels = |p: &Vec4, present: [bool; 2]| {
            [0, 1].map(|i| {
                present[i].then(|| Vector2::new(f64::from(p[2 * i]), f64::from(p[2 * i + 1])))
            })
        };
        let v3 = |v: &Vec4| Vector3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2]));
        let sees = [flag(1), flag(2)];
        StepRecord {
            k: self.k,
            t: f64::from(self.errors[0]),
            error_px: f64::from(self.errors[1]),
            error_mm: f64::from(self.errors[2]),
            p_true: pixels(&self.p_true, sees),
            p_meas: pixels(&self.p_meas, sees),
            p_target: pixels(&self.p_target, [flag(3), flag(4)]),
            z: v3(&self.z),
            omega: flag(0).then(|| v3(&self.omega)),
        }
    }
}

/// Laws a single dispatch can run on each trial.
pub const MAX_LAWS: usize = 16;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Params {
    pub count: u32,
    pub n_laws: u32,
    /// 0 (keeps `laws` where WGSL puts it).
    pub reserved: u32,
    /// Records per (trial, law) in recording dispatches, else 0.
    pub record_stride: u32,
    pub laws: [[u32; 4]; MAX_LAWS / 4],
}

impl Params {
    pub fn new(count: u32, laws: &[Law]) -> Self {
        assert!(
            laws.len() <= MAX_LAWS,
            "at most {MAX_LAWS} laws per dispatch"
        );
        let mut codes = [[0u32; 4]; MAX_LAWS / 4];
        for (i, law) in laws.iter().enumerate() {
            codes[i / 4][i % 4] = *law as u32;
        }
        Self {
            count,
            n_laws: laws.len() as u32,
            reserved: 0,
            record_stride: 0,
            laws: codes,
        }
    }
}

fn v4(v: &Vector3<f64>) -> Vec4 {
    [v.x as f32, v.y as f32, v.z as f32, 0.0]
}

fn m3(m: &Matrix3<f64>) -> Mat3 {
    [0, 1, 2].map(|c| v4(&m.column(c).into()))
}

fn camera(cam: &crate::cpu::camera::Camera) -> Camera {
    let k = &cam.k;
    Camera {
        r: m3(&cam.r),
        c: v4(&cam.c),
        k: [k[(0, 0)], k[(1, 1)], k[(0, 2)], k[(1, 2)]].map(|x| x as f32),
        size: [cam.width as f32, cam.height as f32, 0.0, 0.0],
        d: distortion_of(&cam.distortion),
        d2: if cam.distortion.is_zero() {
            [0.0; 4]
        } else {
            // An infinite fold radius is written 0: the shader then checks no fold.
            let fold2 = if cam.fold_radius2.is_finite() {
                cam.fold_radius2 as f32
            } else {
                0.0
            };
            [cam.distortion.k3 as f32, fold2, 1.0, 0.0]
        },
    }
}

/// (k1, k2, p1, p2) of a lens, f32.
fn distortion_of(d: &crate::cpu::camera::Distortion) -> Vec4 {
    [d.k1, d.k2, d.p1, d.p2].map(|x| x as f32)
}

fn law_camera(cam: &LawCamera) -> LawCameraGpu {
    let (k, ki) = (&cam.k, &cam.k_inv);
    LawCameraGpu {
        r: m3(&cam.r),
        e: m3(&cam.e),
        f: m3(&cam.f),
        k: [k[(0, 0)], k[(1, 1)], k[(0, 2)], k[(1, 2)]].map(|x| x as f32),
        k_inv: [ki[(0, 0)], ki[(1, 1)], ki[(0, 2)], ki[(1, 2)]].map(|x| x as f32),
        c: v4(&cam.c),
        d: distortion_of(&cam.distortion),
        d2: if cam.distortion.is_zero() {
            [0.0; 4]
        } else {
            [cam.distortion.k3 as f32, 1.0, 0.0, 0.0]
        },
    }
}

fn surface(sc: &Scenario) -> Surface {
    let s = &sc.surface;
    let mut out = Surface {
        motion: [s.motion.amplitude, s.motion.frequency, s.motion.phase, 0.0].map(|x| x as f32),
        direction: v4(&s.direction),
        ..Surface::default()
    };
    match s.shape {
        Shape::Plane(p) => {
            out.kind = SURFACE_PLANE;
            out.a = v4(&p.normal);
            out.p[0] = p.distance as f32;
        }
        Shape::Sphere { center, radius } => {
            out.kind = SURFACE_SPHERE;
            out.a = v4(&center);
            out.p[0] = radius as f32;
        }
        Shape::Cylinder {
            point,
            axis,
            radius,
        } => {
            out.kind = SURFACE_CYLINDER;
            out.a = v4(&point);
            out.b = v4(&axis);
            out.p[0] = radius as f32;
        }
        Shape::Bumps {
            base,
            amplitude,
            wavelength,
            e1,
            e2,
        } => {
            out.kind = SURFACE_BUMPS;
            out.a = v4(&base.normal);
            out.b = v4(&e1);
            out.e2 = v4(&e2);
            out.p = [
                base.distance as f32,
                amplitude as f32,
                wavelength as f32,
                0.0,
            ];
        }
    }
    out
}

fn target(path: &TargetPath) -> Target {
    match *path {
        TargetPath::Fixed { beam } => Target {
            kind: TARGET_FIXED,
            a: v4(&beam),
            ..Target::default()
        },
        TargetPath::Circle {
            center,
            e1,
            e2,
            radius,
            speed,
            phase,
        } => Target {
            kind: TARGET_CIRCLE,
            a: v4(&center),
            e1: v4(&e1),
            e2: v4(&e2),
            p: [radius as f32, speed as f32, phase as f32, 0.0],
            ..Target::default()
        },
        TargetPath::Line {
            origin,
            direction,
            speed,
        } => Target {
            kind: TARGET_LINE,
            a: v4(&origin),
            e1: v4(&direction),
            p: [0.0, speed as f32, 0.0, 0.0],
            ..Target::default()
        },
    }
}

impl Trial {
    /// The scenario in f32, as the shader reads it.
    pub fn pack(sc: &Scenario) -> Self {
        let mut t = Trial {
            surface: surface(sc),
            target_path: target(&sc.target),
            plane: {
                let mut p = v4(&sc.estimate.plane.normal);
                p[3] = sc.estimate.plane.distance as f32;
                p
            },
            start: v4(&sc.start),
            sim: [
                sc.sim.dt,
                f64::from(u8::from(sc.sim.performance)),
                sc.sim.tolerance_px,
                sc.mirror.max_rate,
            ]
            .map(|x| x as f32),
            sensor: [
                sc.sensor.pixel_noise_px,
                sc.sensor.encoder_noise_rad,
                sc.mirror.cos_range(),
                sc.mirror.range_rad(),
            ]
            .map(|x| x as f32),
            ints: [
                sc.sim.steps,
                sc.sensor.latency_frames,
                sc.cameras.len() as u32,
                sc.failed.map_or(Failure::None as u32, |f| f as u32),
            ],
            key: [
                sc.noise.seed as u32,
                (sc.noise.seed >> 32) as u32,
                sc.noise.trial,
                0,
            ],
            target_offset: {
                let o = &sc.target_offset_px;
                [o[0].x, o[0].y, o[1].x, o[1].y].map(|x| x as f32)
            },
            ..Trial::default()
        };
        for (i, cam) in sc.cameras.iter().enumerate() {
            t.cameras[i] = camera(cam);
        }
        for (i, cam) in sc.estimate.cameras.iter().enumerate() {
            t.law_cameras[i] = law_camera(cam);
        }
        for (slot, g) in t.gains.iter_mut().zip(&sc.sim.gains) {
            *slot = [g.a, g.b, g.at_infinity, 0.0].map(|x| x as f32);
        }
        if let Some(pair) = &sc.stereo {
            stereo_pair(&mut t, pair, sc);
        }
        if sc.incoherent {
            t.fixed_point = match sc.fixed_point_px {
                Some(f) => [f.x as f32, f.y as f32, 1.0, 1.0],
                None => [0.0, 0.0, 0.0, 1.0],
            };
        }
        t
    }
}

/// The stereo pair in normalised image coordinates `n = (m − o_i) / s`: `o_i` the principal
/// point of camera i, `s` camera 0's focal length, one scale for both images (a common scale
/// and a translation per image leave the optimal pair the same). In pixels F₀₁'s entries span
/// six decades, and the epipolar residual that decides the correction (about 1e-4 of terms of
/// size 1 for 0.3 px of noise) would lose 1e-4 of itself to f32 rounding; normalised, the
/// entries are of one size and the rounding stays at the pixels' own.
fn stereo_pair(t: &mut Trial, pair: &crate::cpu::stereo::StereoPair, sc: &Scenario) {
    let k = |i: usize| sc.cameras[i].k;
    let s = k(0)[(0, 0)];
    let o = |i: usize| Vector2::new(k(i)[(0, 2)], k(i)[(1, 2)]);
    // N maps pixels to normalised coordinates; F_n = N1⁻ᵀ F N0⁻¹, e_n = N e.
    let n_inv = |i: usize| Matrix3::new(s, 0.0, o(i).x, 0.0, s, o(i).y, 0.0, 0.0, 1.0);
    let n = |i: usize| n_inv(i).try_inverse().expect("s > 0");
    let f = n_inv(1).transpose() * pair.f * n_inv(0);
    let f = f / f.norm();
    let e = |i: usize, e: &Vector3<f64>| {
        let v = n(i) * e;
        v / v.norm()
    };
    t.stereo_f = m3(&f);
    t.stereo_e0 = v4(&e(0, &pair.e0));
    t.stereo_e0[3] = s as f32;
    t.stereo_e1 = v4(&e(1, &pair.e1));
    t.stereo_origin = [o(0).x, o(0).y, o(1).x, o(1).y].map(|x| x as f32);
}

impl TrialResult {
    /// Back to the CPU's form: absent metrics are `None`.
    pub fn metrics(&self) -> Metrics {
        let mut m = Metrics::empty(
            self.converged == 1,
            Failure::ALL
                .get(self.failure as usize)
                .copied()
                .unwrap_or(Failure::NonFinite),
        );
        for metric in Metric::ALL {
            let i = metric as usize;
            m.set(
                metric,
                (self.present >> i & 1 == 1).then(|| f64::from(self.metrics[i])),
            );
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{offset_of, size_of};

    /// naga's layout of the WGSL struct `name`: (member name, offset) and size.
    fn wgsl_layout(name: &str) -> (Vec<(String, u32)>, u32) {
        let module =
            naga::front::wgsl::parse_str(include_str!("../../shaders/layout.wgsl")).unwrap();
        let ty = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(name))
            .unwrap()
            .1;
        match &ty.inner {
            naga::TypeInner::Struct { members, span } => (
                members
                    .iter()
                    .map(|m| (m.name.clone().unwrap(), m.offset))
                    .collect(),
                *span,
            ),
            _ => panic!("{name} is not a struct"),
        }
    }

    macro_rules! same_layout {
        ($rust:ty, $wgsl:expr, [$($field:ident),*]) => {{
            let (members, span) = wgsl_layout($wgsl);
            assert_eq!(size_of::<$rust>() as u32, span, "size of {}", $wgsl);
            let rust: Vec<(&str, u32)> = vec![$((stringify!($field), offset_of!($rust, $field) as u32)),*];
            let wgsl: Vec<(&str, u32)> = members.iter().filter(|(n, _)| !n.starts_with("_pad")).map(|(n, o)| (n.as_str(), *o)).collect();
            assert_eq!(rust, wgsl, "members of {}", $wgsl);
        }};
    }

    #[test]
    fn rust_structs_match_the_wgsl_layout() {
        same_layout!(Camera, "Camera", [r, c, k, size, d, d2]);
        same_layout!(LawCameraGpu, "LawCamera", [r, e, f, k, k_inv, c, d, d2]);
        same_layout!(Surface, "Surface", [kind, a, b, e2, p, motion, direction]);
        same_layout!(Target, "Target", [kind, a, e1, e2, p]);
        same_layout!(
            Trial,
            "Trial",
            [
                cameras,
                law_cameras,
                surface,
                target_path,
                plane,
                start,
                sim,
                sensor,
                ints,
                key,
                target_offset,
                stereo_f,
                stereo_e0,
                stereo_e1,
                stereo_origin,
                fixed_point,
                gains
            ]
        );
        same_layout!(
            TrialResult,
            "TrialResult",
            [failure, converged, present, recorded, metrics]
        );
        same_layout!(
            StepRecordGpu,
            "StepRecord",
            [k, flags, errors, p_true, p_meas, p_target, z, omega]
        );
        same_layout!(
            Params,
            "Params",
            [count, n_laws, reserved, record_stride, laws]
        );
    }

    #[test]
    fn result_round_trip() {
        let r = TrialResult {
            failure: 3,
            converged: 0,
            present: 0b10_0010,
            recorded: 0,
            metrics: [
                0.0, 1.5, 0.0, 0.0, 0.0, 7.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
            ],
        };
        let m = r.metrics();
        assert_eq!(m.failure, Failure::LeftFov);
        assert_eq!(
            (m.final_error_px, m.rate, m.settle_time_s),
            (Some(1.5), Some(7.0), None)
        );
        let p = Params::new(10, &[Law::Epipolar, Law::Trifocal]);
        assert_eq!((p.n_laws, p.laws[0][0], p.laws[0][1]), (2, 2, 4));
    }
}
