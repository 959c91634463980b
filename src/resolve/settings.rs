//! The trial's scalar settings (`[sim]`, `[mirror]`, `[sensor]`): each value drawn and held to
//! its key's domain, and the checks the scenario's fixed sizes add.

use crate::config::{AdaptiveGain, ConfigError, Gain, LoadedConfig};
use crate::keys::{Key, ParamRef};
use crate::model::Law;
use crate::param::Param;
use crate::sampler::Sampler;
use crate::scenario::{GainSchedule, MAX_LATENCY_FRAMES, MirrorLimits, Sensor, Sim};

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
        gains: gains(cfg, sampler)?,
        tolerance_px: drawn(cfg, sampler, Key::SimTolerancePx, &s.tolerance_px)?,
        performance: false,
    };
    if sim.steps == 0 {
        return Err(cfg.error("sim.steps", "must be at least 1"));
    }
    Ok(sim)
}

/// Each law's gain: `sim.gain` (a constant, drawn or not, or an adaptive schedule), or the
/// law's own `sim.gains.<law>` where the config gives or sweeps it.
fn gains(cfg: &LoadedConfig, sampler: &mut Sampler) -> Result<[GainSchedule; Law::ALL.len()]> {
    let common = match &cfg.config.sim.gain {
        Gain::Constant(p) => GainSchedule::constant(drawn(cfg, sampler, Key::SimGain, p)?),
        Gain::Adaptive(a) => adaptive(cfg, a)?,
    };
    let mut gains = [common; Law::ALL.len()];
    for law in Law::ALL {
        let key = Key::gain_of(law);
        if let Some(ParamRef::Real(p)) = key.param(&cfg.config) {
            gains[law as usize] = GainSchedule::constant(drawn(cfg, sampler, key, p)?);
        }
    }
    Ok(gains)
}

/// An adaptive schedule, refused unless both gains are positive and it falls (or stays) as
/// the error grows (`b ≥ 0`).
fn adaptive(cfg: &LoadedConfig, g: &AdaptiveGain) -> Result<GainSchedule> {
    let key = |k: &str| format!("sim.gain.adaptive.{k}");
    for (k, v) in [("at_zero", g.at_zero), ("at_infinity", g.at_infinity)] {
        if !(v > 0.0 && v.is_finite()) {
            return Err(cfg.error(&key(k), format!("must be a positive gain (1/s), got {v}")));
        }
    }
    let s = GainSchedule::adaptive(g.at_zero, g.at_infinity, g.slope_at_zero);
    if !(s.b >= 0.0 && s.b.is_finite()) {
        return Err(cfg.error(
            &key("slope_at_zero"),
            format!(
                "gives b = slope_at_zero / (at_zero − at_infinity) = {}; the schedule must not grow                  with the error (b ≥ 0)",
                s.b
            ),
        ));
    }
    Ok(s)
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
        assert_eq!((s.dt, s.steps), (0.002, 7));
        assert!(
            Law::ALL
                .iter()
                .all(|&l| s.gain(l) == GainSchedule::constant(3.5))
        );
        let s = with_sampler("[sensor]\nlatency_frames = 32\n", sensor).unwrap();
        assert_eq!(s.latency_frames, 32);
    }

    #[test]
    fn a_law_s_own_gain_replaces_the_common_one_for_that_law_only() {
        let s = with_sampler("[sim]\ngain = 4.0\n[sim.gains]\ntrifocal = 12.0\n", sim).unwrap();
        for law in Law::ALL {
            let want = if law == Law::Trifocal { 12.0 } else { 4.0 };
            assert_eq!(s.gain(law), GainSchedule::constant(want), "{law}");
        }
        let e = with_sampler("[sim.gains]\ntrifocal = -1.0\n", sim).unwrap_err();
        assert_eq!(e.key, "sim.gains.trifocal");
    }

    #[test]
    fn an_adaptive_gain_is_visps_schedule() {
        let cfg = "[sim]\ngain = { adaptive = { at_zero = 40.0, at_infinity = 4.0, slope_at_zero = 3.0 } }\n";
        let s = with_sampler(cfg, sim).unwrap();
        let g = s.gain(Law::Standard);
        // a = 40 − 4 = 36, b = 3 / 36 = 1/12: λ(x) = 36 e^(−x/12) + 4.
        assert_eq!((g.a, g.b, g.at_infinity), (36.0, 3.0 / 36.0, 4.0));
        for (x, want) in [
            (0.0, 40.0),
            (12.0, 36.0 / std::f64::consts::E + 4.0),
            (120.0, 36.0 * (-10f64).exp() + 4.0),
        ] {
            assert!(
                (g.at(x) - want).abs() < 1e-12,
                "λ({x}) = {}, by hand {want}",
                g.at(x)
            );
        }
        // λ'(0) = −a b = −λ'0: the slope ViSP names, falling.
        let h = 1e-6;
        assert!(((g.at(h) - g.at(0.0)) / h + 3.0).abs() < 1e-4);
        // λ0 = λ∞: the constant gain, bit for bit at every x.
        let flat = with_sampler(
            "[sim]\ngain = { adaptive = { at_zero = 10.0, at_infinity = 10.0, slope_at_zero = 5.0 } }\n",
            sim,
        )
        .unwrap();
        assert_eq!(flat.gain(Law::Trifocal), GainSchedule::constant(10.0));
        // A schedule that grows with the error, and a gain that is not positive, are refused.
        let grows = "[sim]\ngain = { adaptive = { at_zero = 4.0, at_infinity = 40.0, slope_at_zero = 3.0 } }\n";
        let e = with_sampler(grows, sim).unwrap_err();
        assert_eq!(e.key, "sim.gain.adaptive.slope_at_zero", "{e}");
        let zero = "[sim]\ngain = { adaptive = { at_zero = 0.0, at_infinity = 4.0, slope_at_zero = 0.0 } }\n";
        assert_eq!(
            with_sampler(zero, sim).unwrap_err().key,
            "sim.gain.adaptive.at_zero"
        );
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
