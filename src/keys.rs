//! The registry of numeric config keys: every key a distribution or a sweep may set, defined
//! once with its name, unit, meaning, domain, whether it is drawn per camera, and where its
//! value sits in the config. Validation (`campaign::plan`), sampling (`sampler`), the table's
//! draw columns and docs/guide.md's key list all read it.

use crate::model::Law;
use crate::param::{IntParam, Param, PerCamera};
use crate::scenario::MAX_LATENCY_FRAMES;

/// The values a numeric key may take.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Domain {
    lo: f64,
    lo_open: bool,
    hi: f64,
    hi_open: bool,
    integer: bool,
}

impl Domain {
    pub const ANY: Domain = Domain {
        lo: f64::NEG_INFINITY,
        lo_open: true,
        hi: f64::INFINITY,
        hi_open: true,
        integer: false,
    };
    pub const POSITIVE: Domain = Domain {
        lo: 0.0,
        ..Domain::ANY
    };
    pub const NON_NEGATIVE: Domain = Domain {
        lo: 0.0,
        lo_open: false,
        ..Domain::ANY
    };
    pub const ABOVE_MINUS_ONE: Domain = Domain {
        lo: -1.0,
        ..Domain::ANY
    };
    pub const ANGLE_BELOW_90: Domain = Domain {
        lo: 0.0,
        hi: 90.0,
        ..Domain::ANY
    };

    pub const fn integers(lo: f64, hi: f64) -> Domain {
        Domain {
            lo,
            lo_open: false,
            hi,
            hi_open: false,
            integer: true,
        }
    }

    pub fn contains(&self, v: f64) -> bool {
        let above = if self.lo_open {
            v > self.lo
        } else {
            v >= self.lo
        };
        let below = if self.hi_open {
            v < self.hi
        } else {
            v <= self.hi
        };
        above && below && (!self.integer || v.fract() == 0.0)
    }

    /// Why `v` is not a finite value of this domain, in the words of a config error, or `None`
    /// when it is.
    pub fn problem(&self, v: f64) -> Option<String> {
        if self.contains(v) && v.is_finite() {
            None
        } else if *self == Domain::POSITIVE {
            Some(format!("must be positive, got {v}"))
        } else if *self == Domain::NON_NEGATIVE {
            Some(format!("must be zero or positive, got {v}"))
        } else {
            Some(format!("must be in {}, got {v}", self.describe()))
        }
    }

    /// Whether every value in the support `[lo, hi]` is in the domain. Infinite ends (an
    /// unclamped normal) are fine where the domain is unbounded on that side.
    pub fn holds(&self, (lo, hi): (f64, f64)) -> bool {
        let end = |v: f64, bound: f64| {
            if v.is_infinite() {
                v == bound
            } else {
                self.contains(v)
            }
        };
        end(lo, self.lo) && end(hi, self.hi)
    }

    pub fn describe(&self) -> String {
        let fmt = |v: f64| {
            if v.is_infinite() {
                "∞".to_string()
            } else {
                format!("{v}")
            }
        };
        let kind = if self.integer { "integers in " } else { "" };
        format!(
            "{kind}{}{}, {}{}",
            if self.lo_open { "(" } else { "[" },
            if self.lo == f64::NEG_INFINITY {
                "-∞".to_string()
            } else {
                fmt(self.lo)
            },
            fmt(self.hi),
            if self.hi_open { ")" } else { "]" }
        )
    }
}

/// Where a key's value sits in a parsed config: a real or an integer parameter.
#[derive(Clone, Copy, Debug)]
pub enum ParamRef<'a> {
    Real(&'a Param),
    Int(&'a IntParam),
    /// A per-camera key: one value for every camera, or one each.
    PerCamera(&'a PerCamera),
}

impl<'a> ParamRef<'a> {
    pub fn is_fixed(&self) -> bool {
        match self {
            ParamRef::Real(p) => p.is_fixed(),
            ParamRef::Int(p) => p.is_fixed(),
            ParamRef::PerCamera(p) => p.is_fixed(),
        }
    }

    /// The value, where the parameter is one number (for every camera).
    pub fn fixed_value(&self) -> Option<f64> {
        match self {
            ParamRef::Real(Param::Fixed(v))
            | ParamRef::PerCamera(PerCamera::All(Param::Fixed(v))) => Some(*v),
            ParamRef::Int(IntParam::Fixed(n)) => Some(f64::from(*n)),
            _ => None,
        }
    }

    /// The value or distribution in words ([`Param::in_words`]); a per-camera list camera by
    /// camera.
    pub fn in_words(&self) -> String {
        match *self {
            ParamRef::Real(p) | ParamRef::PerCamera(PerCamera::All(p)) => p.in_words(),
            ParamRef::Int(p) => p.in_words(),
            ParamRef::PerCamera(PerCamera::Each(v)) => {
                let each: Vec<String> = v.iter().map(Param::in_words).collect();
                format!("[{}]", each.join("; "))
            }
        }
    }

    /// Camera `i`'s parameter: the camera's own for a per-camera key, else the key's.
    pub fn at(self, i: usize) -> ParamRef<'a> {
        match self {
            ParamRef::PerCamera(p) => ParamRef::Real(p.of(i)),
            other => other,
        }
    }

    /// The smallest closed interval holding every value the parameter can take.
    pub fn support(&self) -> (f64, f64) {
        match self {
            ParamRef::Real(p) => p.support(),
            ParamRef::PerCamera(p) => p.support(),
            ParamRef::Int(p) => {
                let (lo, hi) = p.support();
                (f64::from(lo), f64::from(hi))
            }
        }
    }
}

macro_rules! keys {
    ($( $variant:ident = $name:literal, $label:literal, $unit:literal, $direction:ident,
        $domain:expr, $per_camera:literal, $meaning:literal; )*) => {
        /// A numeric config key, in the order of the table's draw columns.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        #[repr(u8)]
        pub enum Key { $($variant,)* }

        impl Key {
            pub const ALL: [Key; [$(Key::$variant),*].len()] = [$(Key::$variant),*];

            /// The dotted name the config and the table use.
            pub fn name(self) -> &'static str {
                match self { $(Key::$variant => $name,)* }
            }

            pub fn unit(self) -> &'static str {
                match self { $(Key::$variant => $unit,)* }
            }

            /// A human name for figures and tables, without the unit (per-camera keys begin
            /// with "camera", where [`column_label`] puts the camera's index).
            pub fn label(self) -> &'static str {
                match self { $(Key::$variant => $label,)* }
            }

            /// Which way success goes as the key grows (for margins: the largest tolerable
            /// error, the smallest sufficient resource).
            pub fn direction(self) -> Direction {
                match self { $(Key::$variant => Direction::$direction,)* }
            }

            pub fn domain(self) -> Domain {
                match self { $(Key::$variant => $domain,)* }
            }

            /// Drawn separately for each camera of the rig (recorded as `key[i]`).
            pub fn per_camera(self) -> bool {
                match self { $(Key::$variant => $per_camera,)* }
            }

            pub fn meaning(self) -> &'static str {
                match self { $(Key::$variant => $meaning,)* }
            }
        }
    };
}

keys! {
    SimDt = "sim.dt", "step length", "s", Setting,
        Domain::POSITIVE, false,
        "step length";
    SimSteps = "sim.steps", "steps", "", Resource,
        Domain::integers(1.0, u32::MAX as f64), false,
        "number of steps N (metrics use k = 0 … N)";
    SimGain = "sim.gain", "gain λ", "1/s", Setting,
        Domain::POSITIVE, false,
        "the gain λ of every law";
    GainStandard = "sim.gains.standard", "standard's gain λ", "1/s", Setting,
        Domain::POSITIVE, false,
        "the standard law's own gain, instead of sim.gain";
    GainAlternate = "sim.gains.alternate", "alternate's gain λ", "1/s", Setting,
        Domain::POSITIVE, false,
        "the alternate law's own gain, instead of sim.gain";
    GainEpipolar = "sim.gains.epipolar", "epipolar's gain λ", "1/s", Setting,
        Domain::POSITIVE, false,
        "the epipolar law's own gain, instead of sim.gain";
    GainEpipolarPrinted = "sim.gains.epipolar-printed", "epipolar-printed's gain λ", "1/s", Setting,
        Domain::POSITIVE, false,
        "the printed epipolar law's own gain, instead of sim.gain";
    GainTrifocal = "sim.gains.trifocal", "trifocal's gain λ", "1/s", Setting,
        Domain::POSITIVE, false,
        "the trifocal law's own gain, instead of sim.gain";
    GainTrifocalPrinted = "sim.gains.trifocal-printed", "trifocal-printed's gain λ", "1/s", Setting,
        Domain::POSITIVE, false,
        "the printed trifocal law's own gain, instead of sim.gain";
    GainStandardDesired = "sim.gains.standard-desired", "standard-desired's gain λ", "1/s", Setting,
        Domain::POSITIVE, false,
        "the standard-desired law's own gain, instead of sim.gain";
    GainStandardMean = "sim.gains.standard-mean", "standard-mean's gain λ", "1/s", Setting,
        Domain::POSITIVE, false,
        "the standard-mean law's own gain, instead of sim.gain";
    SimTolerancePx = "sim.tolerance_px", "settling tolerance", "px", Resource,
        Domain::POSITIVE, false,
        "image error below which a trial has settled";
    MirrorMaxRate = "mirror.max_rate", "mirror rate limit", "rad/s", Resource,
        Domain::POSITIVE, false,
        "largest mirror rate |ω|";
    MirrorRangeDeg = "mirror.range_deg", "mirror range", "deg", Resource,
        Domain::ANGLE_BELOW_90, false,
        "half-angle of the reachable cone around z_nom";
    SensorPixelNoisePx = "sensor.pixel_noise_px", "pixel noise", "px", Error,
        Domain::NON_NEGATIVE, false,
        "standard deviation of the pixel noise, per axis";
    SensorLatencyFrames = "sensor.latency_frames", "measurement latency", "frames", Error,
        Domain::integers(0.0, MAX_LATENCY_FRAMES as f64), false,
        "delay of the camera measurements";
    SensorEncoderNoiseRad = "sensor.encoder_noise_rad", "encoder noise", "rad", Error,
        Domain::NON_NEGATIVE, false,
        "standard deviation of the encoder noise";
    CameraRotationDeg = "perturb.camera_rotation_deg", "camera rotation error", "deg", Error,
        Domain::ANY, true,
        "rotation error of a camera about a uniformly random axis";
    CameraCenterMm = "perturb.camera_center_mm", "camera centre error", "mm", Error,
        Domain::ANY, true,
        "centre error of a camera in a uniformly random direction";
    FocalScale = "perturb.focal_scale", "camera focal length error", "", Error,
        Domain::ABOVE_MINUS_ONE, true,
        "s in f̂ = f (1 + s)";
    PrincipalPointPx = "perturb.principal_point_px", "camera principal point error", "px", Error,
        Domain::ANY, true,
        "principal point offset in a uniformly random image direction";
    NormalDeg = "perturb.normal_deg", "plane normal error", "deg", Error,
        Domain::ANY, false,
        "tilt of the estimated plane's normal about a random axis";
    DistanceScale = "perturb.distance_scale", "plane distance error", "", Error,
        Domain::ABOVE_MINUS_ONE, false,
        "s in δ̂ = δ (1 + s)";
    DistortionK1 = "perturb.distortion_k1", "camera k1 error", "", Error,
        Domain::ANY, true,
        "signed error of the believed radial coefficient k1 (k̂1 = k1 + δ)";
    DistortionK2 = "perturb.distortion_k2", "camera k2 error", "", Error,
        Domain::ANY, true,
        "signed error of the believed radial coefficient k2";
    DistortionP1 = "perturb.distortion_p1", "camera p1 error", "", Error,
        Domain::ANY, true,
        "signed error of the believed tangential coefficient p1";
    DistortionP2 = "perturb.distortion_p2", "camera p2 error", "", Error,
        Domain::ANY, true,
        "signed error of the believed tangential coefficient p2";
    DistortionK3 = "perturb.distortion_k3", "camera k3 error", "", Error,
        Domain::ANY, true,
        "signed error of the believed radial coefficient k3";
    CalibrationPoints = "calibration.points", "calibration poses", "", Resource,
        Domain::integers(crate::scenario::MIN_POSES as f64, crate::scenario::MAX_POSES as f64), false,
        "beam poses of the calibration (method = \"estimate\")";
    CalibrationConeDeg = "calibration.cone_deg", "calibration cone", "deg", Resource,
        Domain::ANGLE_BELOW_90, false,
        "half-angle of the cap of calibration poses (default: half the mirror range)";
    CalibrationPixelNoisePx = "calibration.pixel_noise_px", "calibration spot noise", "px", Error,
        Domain::NON_NEGATIVE, false,
        "standard deviation of the spot detection during calibration, per axis";
    CalibrationEncoderNoiseRad = "calibration.encoder_noise_rad", "calibration encoder noise", "rad", Error,
        Domain::NON_NEGATIVE, false,
        "standard deviation of the encoder during calibration";
    CalibrationBaselineScale = "calibration.baseline_scale", "baseline length error", "", Error,
        Domain::ABOVE_MINUS_ONE, false,
        "s in |Ĉ| = |C| (1 + s), the measured metric scale of each camera";
    CalibrationPlanePoints = "calibration.plane_points", "plane-fit spots", "", Resource,
        Domain::integers(crate::scenario::MIN_PLANE_SPOTS as f64, crate::scenario::MAX_POSES as f64), false,
        "spots on the tissue triangulated for the plane fit (plane = \"fit\")";
    SurfaceDistance = "surface.distance", "surface distance", "mm", Setting,
        Domain::ANY, false,
        "distance of a plane (or bumps) from the pivot";
    SurfaceRadius = "surface.radius", "surface radius", "mm", Setting,
        Domain::POSITIVE, false,
        "radius of a sphere or cylinder";
    SurfaceAmplitude = "surface.amplitude", "bump height", "mm", Setting,
        Domain::ANY, false,
        "height of the bumps";
    SurfaceWavelength = "surface.wavelength", "bump wavelength", "mm", Setting,
        Domain::POSITIVE, false,
        "wavelength of the bumps";
    TaskRadiusMm = "task.radius_mm", "path radius", "mm", Setting,
        Domain::POSITIVE, false,
        "radius of a circular tracking path";
    TaskSpeedMmS = "task.speed_mm_s", "path speed", "mm/s", Error,
        Domain::NON_NEGATIVE, false,
        "speed along a tracking path";
    TaskPhaseDeg = "task.phase_deg", "path phase", "deg", Setting,
        Domain::ANY, false,
        "starting phase on a circular path";
    TargetNoisePx = "task.target_noise_px", "camera target incoherence", "px", Error,
        Domain::ANY, true,
        "offset of camera i's given target from the image of the target point, in a uniformly random image direction";
    MotionAmplitude = "surface.motion.amplitude", "surface motion amplitude", "mm", Error,
        Domain::ANY, false,
        "amplitude of the surface's sinusoidal motion";
    MotionFrequency = "surface.motion.frequency", "surface motion frequency", "Hz", Error,
        Domain::ANY, false,
        "frequency of the surface's motion";
    MotionPhase = "surface.motion.phase", "surface motion phase", "rad", Setting,
        Domain::ANY, false,
        "phase of the surface's motion";
}

/// Which way success goes as a key grows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// An error or a disturbance: success falls as its magnitude grows (a perturbation's sign
    /// is a direction drawn at random, so its magnitude is what matters).
    Error,
    /// A resource: success grows with it (more steps, a wider tolerance, a faster mirror).
    Resource,
    /// A setting with no expected direction (the gain, the surface's shape).
    Setting,
}

impl Key {
    pub fn from_name(name: &str) -> Option<Key> {
        Key::ALL.into_iter().find(|k| k.name() == name)
    }

    /// The key of `law`'s own gain, `sim.gains.<law>`.
    pub fn gain_of(law: Law) -> Key {
        match law {
            Law::Standard => Key::GainStandard,
            Law::Alternate => Key::GainAlternate,
            Law::Epipolar => Key::GainEpipolar,
            Law::EpipolarPrinted => Key::GainEpipolarPrinted,
            Law::Trifocal => Key::GainTrifocal,
            Law::TrifocalPrinted => Key::GainTrifocalPrinted,
            Law::StandardDesired => Key::GainStandardDesired,
            Law::StandardMean => Key::GainStandardMean,
        }
    }

    /// The law whose own gain this key is.
    pub fn law(self) -> Option<Law> {
        Law::ALL.into_iter().find(|l| Key::gain_of(*l) == self)
    }

    /// The label with its unit: `camera rotation error (deg)`.
    pub fn label_with_unit(self) -> String {
        with_unit(self.label(), self.unit())
    }
}

/// One key of the registry, as a front end lists it (`laservs.keys()` in Python).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct KeyInfo {
    pub name: &'static str,
    pub label: &'static str,
    pub unit: &'static str,
    pub direction: Direction,
    /// The values it may take, in words: `(0, ∞)`, `integers in [1, 4294967295]`.
    pub domain: String,
    /// The domain's ends (`None` where unbounded) and whether each is included.
    pub low: Option<f64>,
    pub low_included: bool,
    pub high: Option<f64>,
    pub high_included: bool,
    pub integer: bool,
    /// Drawn separately for each camera (`KEY[i]` sets camera i's).
    pub per_camera: bool,
    pub meaning: &'static str,
}

impl Key {
    /// The key as [`KeyInfo`].
    pub fn info(self) -> KeyInfo {
        let d = self.domain();
        let end = |v: f64| v.is_finite().then_some(v);
        KeyInfo {
            name: self.name(),
            label: self.label(),
            unit: self.unit(),
            direction: self.direction(),
            domain: d.describe(),
            low: end(d.lo),
            low_included: !d.lo_open,
            high: end(d.hi),
            high_included: !d.hi_open,
            integer: d.integer,
            per_camera: self.per_camera(),
            meaning: self.meaning(),
        }
    }
}

/// The registry as docs/guide.md's table of labels and directions (a test holds the guide to
/// it): key, label, unit, direction.
pub fn markdown_table() -> String {
    let mut out = String::from("| key | label | unit | direction |\n|---|---|---|---|\n");
    for k in Key::ALL {
        let direction = match k.direction() {
            Direction::Error => "error: success falls as it grows",
            Direction::Resource => "resource: success grows with it",
            Direction::Setting => "setting",
        };
        let unit = if k.unit().is_empty() { "–" } else { k.unit() };
        out += &format!(
            "| `{}` | {} | {unit} | {direction} |\n",
            k.name(),
            k.label()
        );
    }
    out
}

fn with_unit(label: &str, unit: &str) -> String {
    if unit.is_empty() {
        label.to_string()
    } else {
        format!("{label} ({unit})")
    }
}

/// The human name, with its unit, of a table column or sweep key: a key's label
/// (`perturb.camera_rotation_deg[1]` → `camera 1 rotation error (deg)`), a beam drawn on a cone
/// (`task.start.x` → `start beam x`), `surface.kind` → `surface kind`; any other name as it is.
pub fn column_label(column: &str) -> String {
    let (base, camera) = match column.strip_suffix(']').and_then(|c| c.rsplit_once('[')) {
        Some((base, i)) if i.parse::<u32>().is_ok() => (base, Some(i)),
        _ => (column, None),
    };
    if let Some(k) = Key::from_name(base) {
        let label = match (camera, k.label().strip_prefix("camera ")) {
            (Some(i), Some(rest)) => format!("camera {i} {rest}"),
            (Some(i), None) => format!("{} [camera {i}]", k.label()),
            (None, _) => k.label().to_string(),
        };
        return with_unit(&label, k.unit());
    }
    for (beam, name) in [
        ("task.start.", "start beam"),
        ("task.target.", "target beam"),
    ] {
        if let Some(axis) = column.strip_prefix(beam)
            && ["x", "y", "z"].contains(&axis)
        {
            return format!("{name} {axis}");
        }
    }
    if column == "surface.kind" {
        return "surface kind".into();
    }
    column.to_string()
}

/// A sweep key at a value, for a title: `camera rotation error = 20 deg`, `surface kind = 1`
/// (a key without a unit, or a name outside the registry, gets no unit).
pub fn value_label(key: &str, value: f64) -> String {
    let unit = Key::from_name(key).map_or("", Key::unit);
    let label = column_label(key);
    let label = label.strip_suffix(&format!(" ({unit})")).unwrap_or(&label);
    // f64's Display is the shortest decimal that reads back (`20`, not `20.0`).
    if unit.is_empty() {
        format!("{label} = {value}")
    } else {
        format!("{label} = {value} {unit}")
    }
}

/// A swept key: a registry [`Key`] and, for a per-camera key, the camera it is swept for
/// (written `perturb.camera_rotation_deg[0]`). The config, the plan and the summary's sweep
/// columns name it by its [`Display`](std::fmt::Display) text.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SweepKey {
    pub key: Key,
    pub camera: Option<usize>,
}

impl SweepKey {
    /// The whole key (every camera's value, for a per-camera key).
    pub fn whole(key: Key) -> SweepKey {
        SweepKey { key, camera: None }
    }
}

impl std::fmt::Display for SweepKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.camera {
            None => f.write_str(self.key.name()),
            Some(i) => write!(f, "{}[{i}]", self.key.name()),
        }
    }
}

/// Levenshtein's edit distance between `a` and `b`, in characters.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let above = row[j + 1];
            row[j + 1] = (diagonal + usize::from(ca != *cb))
                .min(row[j] + 1)
                .min(above + 1);
            diagonal = above;
        }
    }
    row[b.len()]
}

/// The candidate nearest to `word` by edit distance, if it is near enough to be a typing
/// error (at most a third of the word's length, and at least one edit allowed); for "did you
/// mean" in error messages.
pub fn nearest<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let most = (word.chars().count() / 3).max(1);
    candidates
        .into_iter()
        .map(|c| (edit_distance(word, c), c))
        .filter(|(d, _)| *d <= most)
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

impl std::str::FromStr for SweepKey {
    type Err = String;

    /// `name` or `name[i]`; the message of an `Err` names the text.
    fn from_str(text: &str) -> Result<SweepKey, String> {
        let (name, camera) = match text.strip_suffix(']').and_then(|t| t.split_once('[')) {
            Some((name, i)) => (name, i.parse::<usize>().ok()),
            None => (text, None),
        };
        let indexed = name.len() != text.len();
        match Key::from_name(name) {
            Some(key) if !indexed || camera.is_some() => Ok(SweepKey { key, camera }),
            _ => Err(match nearest(name, Key::ALL.iter().map(|k| k.name())) {
                Some(near) => format!("`{text}` is not a numeric key; did you mean `{near}`?"),
                None => format!("`{text}` is not a numeric key"),
            }),
        }
    }
}

impl serde::Serialize for SweepKey {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for SweepKey {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<SweepKey, D::Error> {
        let text = String::deserialize(d)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sweep_key_reads_as_it_is_written() {
        for key in Key::ALL {
            let k: SweepKey = key.name().parse().unwrap();
            assert_eq!(k, SweepKey::whole(key));
            assert_eq!(k.to_string(), key.name());
        }
        let k: SweepKey = "perturb.camera_rotation_deg[1]".parse().unwrap();
        assert_eq!((k.key, k.camera), (Key::CameraRotationDeg, Some(1)));
        assert_eq!(k.to_string(), "perturb.camera_rotation_deg[1]");
        for bad in ["perturb.camera_rotation", "sim.dt[", "sim.dt[x]", "", "[0]"] {
            let e = bad.parse::<SweepKey>().unwrap_err();
            assert!(
                e.starts_with(&format!("`{bad}` is not a numeric key")),
                "{e}"
            );
        }
    }

    #[test]
    fn edit_distances_are_levenshteins() {
        // By hand: kitten → sitten → sittin → sitting.
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("gain", "gain"), 0);
        assert_eq!(
            nearest("pixel_nosie_px", ["latency_frames", "pixel_noise_px"]),
            Some("pixel_noise_px")
        );
        assert_eq!(nearest("zzz", ["latency_frames", "pixel_noise_px"]), None);
    }

    #[test]
    fn a_value_reads_with_its_label_and_unit() {
        assert_eq!(
            value_label("perturb.camera_rotation_deg", 20.0),
            "camera rotation error = 20 deg"
        );
        assert_eq!(
            value_label("perturb.camera_rotation_deg", 0.25),
            "camera rotation error = 0.25 deg"
        );
        assert_eq!(value_label("noise px", 2.0), "noise px = 2");
    }

    #[test]
    fn names_are_unique_and_round_trip() {
        for (i, k) in Key::ALL.iter().enumerate() {
            assert_eq!(*k as usize, i);
            assert_eq!(Key::from_name(k.name()), Some(*k));
            assert!(Key::ALL[..i].iter().all(|o| o.name() != k.name()));
        }
        assert_eq!(Key::from_name("sim.gains"), None);
        let e = "sim.gains".parse::<SweepKey>().unwrap_err();
        assert_eq!(
            e,
            "`sim.gains` is not a numeric key; did you mean `sim.gain`?"
        );
        let e = "warp.speed".parse::<SweepKey>().unwrap_err();
        assert_eq!(e, "`warp.speed` is not a numeric key");
    }

    #[test]
    fn labels_name_every_key_and_column() {
        for k in Key::ALL {
            assert!(!k.label().is_empty() && !k.label().contains('.'), "{k:?}");
            // A per-camera key's label says "camera", where the index goes.
            assert_eq!(k.per_camera(), k.label().starts_with("camera "), "{k:?}");
        }
        assert_eq!(
            column_label("perturb.camera_rotation_deg[0]"),
            "camera 0 rotation error (deg)"
        );
        assert_eq!(
            column_label("perturb.camera_rotation_deg"),
            "camera rotation error (deg)"
        );
        assert_eq!(
            column_label("perturb.focal_scale[1]"),
            "camera 1 focal length error"
        );
        assert_eq!(column_label("sensor.pixel_noise_px"), "pixel noise (px)");
        assert_eq!(column_label("task.target.z"), "target beam z");
        assert_eq!(column_label("surface.kind"), "surface kind");
        assert_eq!(column_label("something.else[2]"), "something.else[2]");
    }

    #[test]
    fn errors_are_errors() {
        // Every calibration perturbation and every sensor disturbance is an error.
        for k in Key::ALL {
            let perturbation = k.name().starts_with("perturb.")
                || k.name().starts_with("sensor.")
                || k.name().ends_with("noise_px")
                || k.name().ends_with("noise_rad");
            if perturbation {
                assert_eq!(k.direction(), Direction::Error, "{k:?}");
            }
        }
        assert_eq!(Key::SimSteps.direction(), Direction::Resource);
        assert_eq!(Key::SimGain.direction(), Direction::Setting);
    }

    #[test]
    fn domains() {
        assert!(Domain::POSITIVE.contains(1e-9) && !Domain::POSITIVE.contains(0.0));
        assert!(Domain::NON_NEGATIVE.contains(0.0) && !Domain::NON_NEGATIVE.contains(-1e-9));
        assert!(!Domain::ANGLE_BELOW_90.contains(90.0) && Domain::ANGLE_BELOW_90.contains(89.9));
        let lat = Domain::integers(0.0, 32.0);
        assert!(lat.contains(32.0) && !lat.contains(33.0) && !lat.contains(1.5));
        assert!(!Domain::ANY.contains(f64::NAN));
        assert_eq!(Domain::POSITIVE.describe(), "(0, ∞)");
        assert!(Domain::ANY.holds((f64::NEG_INFINITY, f64::INFINITY)));
        assert!(!Domain::POSITIVE.holds((f64::NEG_INFINITY, 2.0)));
        assert!(
            !Domain::POSITIVE.holds((0.0, 2.0)) && Domain::POSITIVE.holds((0.5, f64::INFINITY))
        );
    }

    #[test]
    fn problems_are_worded_as_the_config_errors() {
        assert_eq!(Domain::POSITIVE.problem(1e-3), None);
        assert_eq!(
            Domain::POSITIVE.problem(-0.001).as_deref(),
            Some("must be positive, got -0.001")
        );
        assert_eq!(
            Domain::NON_NEGATIVE.problem(f64::INFINITY).as_deref(),
            Some("must be zero or positive, got inf")
        );
        assert_eq!(
            Domain::ANGLE_BELOW_90.problem(90.0).as_deref(),
            Some("must be in (0, 90), got 90")
        );
    }

    #[test]
    fn domains_hold_what_the_model_allows() {
        assert!(Key::SimDt.domain().contains(1e-3));
        assert!(!Key::SimDt.domain().contains(0.0));
        assert!(Key::SensorPixelNoisePx.domain().contains(0.0));
        assert!(!Key::FocalScale.domain().contains(-1.0));
        assert!(!Key::MirrorRangeDeg.domain().contains(90.0));
        assert!(Key::SensorLatencyFrames.domain().contains(32.0));
        assert!(!Key::SensorLatencyFrames.domain().contains(33.0));
        assert!(!Key::SimSteps.domain().contains(1.5));
    }
}
