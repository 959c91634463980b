//! The trial's scalar settings (`[sim]`, `[mirror]`, `[sensor]`): each value drawn and held to
//! its key's domain, and the checks the scenario's fixed sizes add.

use crate::config::{ConfigError, LoadedConfig};
use crate::keys::Key;
use crate::param::Param;
use crate::sampler::Sampler;
use crate::scenario::{MAX_LATENCY_FRAMES, MirrorLimits, Sensor, Sim};

type Result<T> = std::result::Result<T, ConfigError>;

/// `key`'s value for this trial if it lies in the key's domain (the registry's), else an
/// error naming the key.
pub(super) fn drawn(cfg: &LoadedConfig, sampler: &mut Sampler, key: Key, p: &Param) -> Result<f64> {
    let v = sampler.value(key, p);
    match key.domain().problem(v) {
        None => Ok(v),
        Some(why) => Err(cfg.error(key.name(), why)),
    }
}

/// The trial's integration settings: at least one step.
pub(super) fn sim(cfg: &LoadedConfig, sampler: &mut Sampler) -> Result<Sim> {
    let s = &cfg.config.sim;
    let sim = Sim {
        dt: drawn(cfg, sampler, Key::SimDt, &s.dt)?,
        steps: sampler.int(Key::SimSteps, &s.steps),
        gain: drawn(cfg, sampler, Key::SimGain, &s.gain)?,
        tolerance_px: drawn(cfg, sampler, Key::SimTolerancePx, &s.tolerance_px)?,
    };
    if sim.steps == 0 {
        return Err(cfg.error("sim.steps", "must be at least 1"));
    }
    Ok(sim)
}

/// The mirror's rate limit and range (given in degrees).
pub(super) fn mirror(cfg: &LoadedConfig, sampler: &mut Sampler) -> Result<MirrorLimits> {
    let m = &cfg.config.mirror;
    let range_deg = drawn(cfg, sampler, Key::MirrorRangeDeg, &m.range_deg)?;
    Ok(MirrorLimits::new(
        drawn(cfg, sampler, Key::MirrorMaxRate, &m.max_rate)?,
        range_deg.to_radians(),
    ))
}

/// The sensor's noise and latency: no more latency than the delay line holds.
pub(super) fn sensor(cfg: &LoadedConfig, sampler: &mut Sampler) -> Result<Sensor> {
    let s = &cfg.config.sensor;
    let sensor = Sensor {
        pixel_noise_px: drawn(cfg, sampler, Key::SensorPixelNoisePx, &s.pixel_noise_px)?,
        latency_frames: sampler.int(Key::SensorLatencyFrames, &s.latency_frames),
        encoder_noise_rad: drawn(
            cfg,
            sampler,
            Key::SensorEncoderNoiseRad,
            &s.encoder_noise_rad,
        )?,
    };
    if sensor.latency_frames > MAX_LATENCY_FRAMES {
        return Err(cfg.error(
            "sensor.latency_frames",
            format!(
                "at most {MAX_LATENCY_FRAMES} frames, got {}",
                sensor.latency_frames
            ),
        ));
    }
    Ok(sensor)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::TEST_RIG;
    use crate::cpu::rng::NoiseKey;
    use crate::sampler::DrawPlan;

    /// `f` on trial 0 of `TEST_RIG` with `extra` appended.
    fn with_sampler<T>(extra: &str, f: impl FnOnce(&LoadedConfig, &mut Sampler) -> T) -> T {
        let cfg = LoadedConfig::parse(&format!("{TEST_RIG}{extra}")).unwrap();
        let plan = DrawPlan::new(&cfg);
        let mut row = plan.row();
        let noise = NoiseKey { seed: 0, trial: 0 };
        f(&cfg, &mut Sampler::new(noise, &plan, &mut row))
    }

    #[test]
    fn a_value_outside_its_domain_names_its_key() {
        // sim.dt's domain is (0, inf): docs/model.md's wording "must be positive".
        let e = with_sampler("[sim]\ndt = -0.001\n", sim).unwrap_err();
        assert_eq!(e.key, "sim.dt");
        assert_eq!(e.message, "must be positive, got -0.001");
        let e = with_sampler("[sim]\nsteps = 0\n", sim).unwrap_err();
        assert_eq!(
            (e.key.as_str(), e.message.as_str()),
            ("sim.steps", "must be at least 1")
        );
    }

    #[test]
    fn fixed_values_are_taken_as_given() {
        let s = with_sampler("[sim]\ndt = 0.002\nsteps = 7\ngain = 3.5\n", sim).unwrap();
        assert_eq!((s.dt, s.steps, s.gain), (0.002, 7, 3.5));
        let s = with_sampler("[sensor]\nlatency_frames = 32\n", sensor).unwrap();
        assert_eq!(s.latency_frames, 32);
    }

    #[test]
    fn the_latency_is_bounded_by_the_delay_line() {
        let e = with_sampler("[sensor]\nlatency_frames = 33\n", sensor).unwrap_err();
        assert_eq!(e.key, "sensor.latency_frames");
        assert_eq!(e.message, "at most 32 frames, got 33");
    }

    #[test]
    fn the_mirror_range_is_turned_to_radians() {
        // 20 deg = pi/9 rad; cos 20 deg = 0.939692620785908 (tables).
        let m = with_sampler("[mirror]\nrange_deg = 20.0\n", mirror).unwrap();
        assert!((m.range_rad() - std::f64::consts::PI / 9.0).abs() < 1e-15);
        assert!((m.cos_range() - 0.939_692_620_785_908).abs() < 1e-14);
    }
}
