//! The registry of numeric config keys: every key a distribution or a sweep may set, defined
//! once with its name, unit, meaning, domain, whether it is drawn per camera, and where its
//! value sits in the config. Validation (`campaign::plan`), sampling (`sampler`), the table's
//! draw columns and the README's key list all read it.

use crate::config::Config;
use crate::param::{IntParam, Param};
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
}

impl ParamRef<'_> {
    pub fn is_fixed(&self) -> bool {
        match self {
            ParamRef::Real(p) => p.is_fixed(),
            ParamRef::Int(p) => p.is_fixed(),
        }
    }

    /// The smallest closed interval holding every value the parameter can take.
    pub fn support(&self) -> (f64, f64) {
        match self {
            ParamRef::Real(p) => p.support(),
            ParamRef::Int(p) => {
                let (lo, hi) = p.support();
                (f64::from(lo), f64::from(hi))
            }
        }
    }
}

macro_rules! keys {
    ($( $variant:ident = $name:literal, $unit:literal, $domain:expr, $per_camera:literal,
        |$c:ident| $param:expr, $meaning:literal; )*) => {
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

            /// The key's parameter in `c`, or `None` where the config does not give it (an
            /// optional key: a surface or task key of another kind, no surface motion).
            pub fn param(self, c: &Config) -> Option<ParamRef<'_>> {
                match self { $(Key::$variant => { let $c = c; $param })* }
            }
        }
    };
}

use ParamRef::{Int, Real};

keys! {
    SimDt = "sim.dt", "s", Domain::POSITIVE, false,
        |c| Some(Real(&c.sim.dt)), "step length";
    SimSteps = "sim.steps", "", Domain::integers(1.0, u32::MAX as f64), false,
        |c| Some(Int(&c.sim.steps)), "number of steps N (metrics use k = 0 … N)";
    SimGain = "sim.gain", "1/s", Domain::POSITIVE, false,
        |c| Some(Real(&c.sim.gain)), "the gain λ of every law";
    SimTolerancePx = "sim.tolerance_px", "px", Domain::POSITIVE, false,
        |c| Some(Real(&c.sim.tolerance_px)), "image error below which a trial has settled";
    MirrorMaxRate = "mirror.max_rate", "rad/s", Domain::POSITIVE, false,
        |c| Some(Real(&c.mirror.max_rate)), "largest mirror rate |ω|";
    MirrorRangeDeg = "mirror.range_deg", "deg", Domain::ANGLE_BELOW_90, false,
        |c| Some(Real(&c.mirror.range_deg)), "half-angle of the reachable cone around z_nom";
    SensorPixelNoisePx = "sensor.pixel_noise_px", "px", Domain::NON_NEGATIVE, false,
        |c| Some(Real(&c.sensor.pixel_noise_px)), "standard deviation of the pixel noise, per axis";
    SensorLatencyFrames = "sensor.latency_frames", "frames",
        Domain::integers(0.0, MAX_LATENCY_FRAMES as f64), false,
        |c| Some(Int(&c.sensor.latency_frames)), "delay of the camera measurements";
    SensorEncoderNoiseRad = "sensor.encoder_noise_rad", "rad", Domain::NON_NEGATIVE, false,
        |c| Some(Real(&c.sensor.encoder_noise_rad)), "standard deviation of the encoder noise";
    CameraRotationDeg = "perturb.camera_rotation_deg", "deg", Domain::ANY, true,
        |c| Some(Real(&c.perturb.camera_rotation_deg)),
        "rotation error of a camera about a uniformly random axis";
    CameraCenterMm = "perturb.camera_center_mm", "mm", Domain::ANY, true,
        |c| Some(Real(&c.perturb.camera_center_mm)),
        "centre error of a camera in a uniformly random direction";
    FocalScale = "perturb.focal_scale", "", Domain::ABOVE_MINUS_ONE, true,
        |c| Some(Real(&c.perturb.focal_scale)), "s in f̂ = f (1 + s)";
    PrincipalPointPx = "perturb.principal_point_px", "px", Domain::ANY, true,
        |c| Some(Real(&c.perturb.principal_point_px)),
        "principal point offset in a uniformly random image direction";
    NormalDeg = "perturb.normal_deg", "deg", Domain::ANY, false,
        |c| Some(Real(&c.perturb.normal_deg)),
        "tilt of the estimated plane's normal about a random axis";
    DistanceScale = "perturb.distance_scale", "", Domain::ABOVE_MINUS_ONE, false,
        |c| Some(Real(&c.perturb.distance_scale)), "s in δ̂ = δ (1 + s)";
    SurfaceDistance = "surface.distance", "mm", Domain::ANY, false,
        |c| c.surface.distance.as_ref().map(Real), "distance of a plane (or bumps) from the pivot";
    SurfaceRadius = "surface.radius", "mm", Domain::POSITIVE, false,
        |c| c.surface.radius.as_ref().map(Real), "radius of a sphere or cylinder";
    SurfaceAmplitude = "surface.amplitude", "mm", Domain::ANY, false,
        |c| c.surface.amplitude.as_ref().map(Real), "height of the bumps";
    SurfaceWavelength = "surface.wavelength", "mm", Domain::POSITIVE, false,
        |c| c.surface.wavelength.as_ref().map(Real), "wavelength of the bumps";
    TaskRadiusMm = "task.radius_mm", "mm", Domain::POSITIVE, false,
        |c| c.task.radius_mm.as_ref().map(Real), "radius of a circular tracking path";
    TaskSpeedMmS = "task.speed_mm_s", "mm/s", Domain::NON_NEGATIVE, false,
        |c| c.task.speed_mm_s.as_ref().map(Real), "speed along a tracking path";
    TaskPhaseDeg = "task.phase_deg", "deg", Domain::ANY, false,
        |c| c.task.phase_deg.as_ref().map(Real), "starting phase on a circular path";
    MotionAmplitude = "surface.motion.amplitude", "mm", Domain::ANY, false,
        |c| c.surface.motion.as_ref().map(|m| Real(&m.amplitude)),
        "amplitude of the surface's sinusoidal motion";
    MotionFrequency = "surface.motion.frequency", "Hz", Domain::ANY, false,
        |c| c.surface.motion.as_ref().map(|m| Real(&m.frequency)),
        "frequency of the surface's motion";
    MotionPhase = "surface.motion.phase", "rad", Domain::ANY, false,
        |c| c.surface.motion.as_ref().map(|m| Real(&m.phase)), "phase of the surface's motion";
}

impl Key {
    pub fn from_name(name: &str) -> Option<Key> {
        Key::ALL.into_iter().find(|k| k.name() == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_round_trip() {
        for (i, k) in Key::ALL.iter().enumerate() {
            assert_eq!(*k as usize, i);
            assert_eq!(Key::from_name(k.name()), Some(*k));
            assert!(Key::ALL[..i].iter().all(|o| o.name() != k.name()));
        }
        assert_eq!(Key::from_name("sim.gains"), None);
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
