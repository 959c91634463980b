//! Where each registry key's value is in a parsed config: the other half of the key table of
//! `keys.rs`, which names and describes the keys without reading a config.

use super::{Config, PlaneBelief};
use crate::keys::Key;
use crate::keys::ParamRef::{self, Int, PerCamera, Real};

/// The parameter of a per-law gain that only a sweep sets.
static SWEPT_ONLY: crate::param::Param = crate::param::Param::Fixed(10.0);

impl Key {
    /// The key's parameter in `c`, or `None` where the config does not give it (an optional
    /// key: a surface or task key of another kind, no surface motion).
    pub fn param(self, c: &Config) -> Option<ParamRef<'_>> {
        match self {
            Key::SimDt => Some(Real(&c.sim.dt)),
            Key::SimSteps => Some(Int(&c.sim.steps)),
            Key::SimGain => c.sim.gain.constant().map(Real),
            Key::GainStandard
            | Key::GainAlternate
            | Key::GainEpipolar
            | Key::GainEpipolarPrinted
            | Key::GainTrifocal
            | Key::GainTrifocalPrinted
            | Key::GainStandardDesired
            | Key::GainStandardMean => {
                let given = self.law().and_then(|l| c.sim.gains.get(l));
                // Swept without a value of its own: the sweep gives every value, so what
                // stands in for the config's is never drawn.
                let swept = c.sweeps.iter().any(|s| s.key.key == self);
                given.or(swept.then_some(&SWEPT_ONLY)).map(Real)
            }
            Key::SimTolerancePx => Some(Real(&c.sim.tolerance_px)),
            Key::MirrorMaxRate => Some(Real(&c.mirror.max_rate)),
            Key::MirrorRangeDeg => Some(Real(&c.mirror.range_deg)),
            Key::SensorPixelNoisePx => Some(Real(&c.sensor.pixel_noise_px)),
            Key::SensorLatencyFrames => Some(Int(&c.sensor.latency_frames)),
            Key::SensorEncoderNoiseRad => Some(Real(&c.sensor.encoder_noise_rad)),
            Key::CameraRotationDeg => Some(PerCamera(&c.perturb.camera_rotation_deg)),
            Key::CameraCenterMm => Some(PerCamera(&c.perturb.camera_center_mm)),
            Key::FocalScale => Some(PerCamera(&c.perturb.focal_scale)),
            Key::PrincipalPointPx => Some(PerCamera(&c.perturb.principal_point_px)),
            Key::NormalDeg => Some(Real(&c.perturb.normal_deg)),
            Key::DistanceScale => Some(Real(&c.perturb.distance_scale)),
            Key::DistortionK1 => Some(PerCamera(&c.perturb.distortion_k1)),
            Key::DistortionK2 => Some(PerCamera(&c.perturb.distortion_k2)),
            Key::DistortionP1 => Some(PerCamera(&c.perturb.distortion_p1)),
            Key::DistortionP2 => Some(PerCamera(&c.perturb.distortion_p2)),
            Key::DistortionK3 => Some(PerCamera(&c.perturb.distortion_k3)),
            Key::CalibrationPoints => c
                .calibration
                .estimates()
                .then_some(Int(&c.calibration.points)),
            Key::CalibrationConeDeg => c
                .calibration
                .cone_deg
                .as_ref()
                .filter(|_| c.calibration.estimates())
                .map(Real),
            Key::CalibrationPixelNoisePx => c
                .calibration
                .estimates()
                .then_some(Real(&c.calibration.pixel_noise_px)),
            Key::CalibrationEncoderNoiseRad => c
                .calibration
                .estimates()
                .then_some(Real(&c.calibration.encoder_noise_rad)),
            Key::CalibrationBaselineScale => c
                .calibration
                .estimates()
                .then_some(Real(&c.calibration.baseline_scale)),
            Key::CalibrationPlanePoints => (c.calibration.estimates()
                && c.calibration.plane == PlaneBelief::Fit)
                .then_some(Int(&c.calibration.plane_points)),
            Key::SurfaceDistance => c.surface.distance.as_ref().map(Real),
            Key::SurfaceRadius => c.surface.radius.as_ref().map(Real),
            Key::SurfaceAmplitude => c.surface.amplitude.as_ref().map(Real),
            Key::SurfaceWavelength => c.surface.wavelength.as_ref().map(Real),
            Key::TaskRadiusMm => c.task.radius_mm.as_ref().map(Real),
            Key::TaskSpeedMmS => c.task.speed_mm_s.as_ref().map(Real),
            Key::TaskPhaseDeg => c.task.phase_deg.as_ref().map(Real),
            Key::TargetNoisePx => c.task.target_noise_px.as_ref().map(PerCamera),
            Key::MotionAmplitude => c.surface.motion.as_ref().map(|m| Real(&m.amplitude)),
            Key::MotionFrequency => c.surface.motion.as_ref().map(|m| Real(&m.frequency)),
            Key::MotionPhase => c.surface.motion.as_ref().map(|m| Real(&m.phase)),
        }
    }
}

impl super::Config {
    /// This config with every registry key that has a default at its default, and the keys
    /// that have none (the surface's sizes, a tracking path's, the motion) absent: what a
    /// config's [`Key::param`] is compared with to say which settings it changed.
    pub fn with_defaults(&self) -> super::Config {
        let mut d = self.clone();
        d.sim = Default::default();
        d.mirror = Default::default();
        d.sensor = super::SensorConfig {
            stereo_correction: self.sensor.stereo_correction,
            ..Default::default()
        };
        d.perturb = Default::default();
        d.calibration = super::CalibrationConfig {
            method: self.calibration.method,
            plane: self.calibration.plane,
            ..Default::default()
        };
        let s = &mut d.surface;
        (s.distance, s.radius, s.amplitude, s.wavelength, s.motion) =
            (None, None, None, None, None);
        let t = &mut d.task;
        (t.radius_mm, t.speed_mm_s, t.phase_deg, t.target_noise_px) = (None, None, None, None);
        d
    }
}
