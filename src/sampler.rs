//! Where one trial's values come from: the config's fixed numbers, a sweep point's overrides,
//! and draws of the config's distributions from the trial's counter-based generator.

use crate::cpu::rng::NoiseKey;
use crate::param::{Choice, IntParam, Param, key_words};

/// A value a trial drew (or had set by a sweep), under its config key.
#[derive(Clone, Debug, PartialEq)]
pub enum Drawn {
    Number(f64),
    Name(&'static str),
}

impl Drawn {
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Drawn::Number(v) => Some(*v),
            Drawn::Name(_) => None,
        }
    }
}

impl std::fmt::Display for Drawn {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Drawn::Number(v) => write!(f, "{v}"),
            Drawn::Name(s) => f.write_str(s),
        }
    }
}

pub struct Sampler<'a> {
    pub noise: NoiseKey,
    /// Sweep overrides: (config key, value).
    overrides: &'a [(String, f64)],
    /// Every drawn or overridden value, by key, in the order the scenario asked for them.
    pub draws: Vec<(String, Drawn)>,
}

impl<'a> Sampler<'a> {
    pub fn new(noise: NoiseKey, overrides: &'a [(String, f64)]) -> Self {
        Self {
            noise,
            overrides,
            draws: Vec::new(),
        }
    }

    fn overridden(&self, key: &str) -> Option<f64> {
        self.overrides
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| *v)
    }

    /// The value of a real key. `name` is the key as recorded (with `[i]` for per-camera keys);
    /// `key` the config key a sweep overrides.
    fn real(&mut self, key: &str, name: &str, p: &Param) -> f64 {
        let v = match self.overridden(key) {
            Some(v) => v,
            None if p.is_fixed() => return p.sample([0; 4]),
            None => p.sample(key_words(self.noise, name, 0)),
        };
        self.draws.push((name.to_string(), Drawn::Number(v)));
        v
    }

    pub fn value(&mut self, key: &str, p: &Param) -> f64 {
        self.real(key, key, p)
    }

    /// A key drawn separately for each camera, recorded as `key[camera]`.
    pub fn per_camera(&mut self, key: &str, camera: usize, p: &Param) -> f64 {
        match per_camera_name(key, camera) {
            Some(name) => self.real(key, name, p),
            None => self.real(key, &format!("{key}[{camera}]"), p),
        }
    }

    pub fn int(&mut self, key: &str, p: &IntParam) -> u32 {
        let v = match self.overridden(key) {
            // Sweep values of integer keys are checked to be integers before any work.
            Some(v) => v as u32,
            None if p.is_fixed() => return p.sample([0; 4]),
            None => p.sample(key_words(self.noise, key, 0)),
        };
        self.draws
            .push((key.to_string(), Drawn::Number(f64::from(v))));
        v
    }

    pub fn choice<T: Copy>(
        &mut self,
        key: &str,
        c: &Choice<T>,
        name: impl Fn(T) -> &'static str,
    ) -> T {
        let v = c.sample(key_words(self.noise, key, 0));
        if matches!(c, Choice::Choice(_)) {
            self.draws.push((key.to_string(), Drawn::Name(name(v))));
        }
        v
    }

    /// Raw words for a draw that is not a config value (a rotation axis, a rejection attempt).
    pub fn words(&self, name: &str, j: u32) -> [u32; 4] {
        key_words(self.noise, name, j)
    }

    /// Records a drawn value that is not a scalar key (e.g. a component of a drawn start beam).
    pub fn record(&mut self, name: String, v: f64) {
        self.draws.push((name, Drawn::Number(v)));
    }
}

/// `key[camera]` and its derived stream names for the per-camera keys, spelled out so that
/// preparing a trial formats no string (it is done for every camera of every trial).
const PER_CAMERA: [(&str, [&str; 2]); 4] = [
    (
        "perturb.camera_rotation_deg",
        [
            "perturb.camera_rotation_deg[0]",
            "perturb.camera_rotation_deg[1]",
        ],
    ),
    (
        "perturb.camera_center_mm",
        ["perturb.camera_center_mm[0]", "perturb.camera_center_mm[1]"],
    ),
    (
        "perturb.focal_scale",
        ["perturb.focal_scale[0]", "perturb.focal_scale[1]"],
    ),
    (
        "perturb.principal_point_px",
        [
            "perturb.principal_point_px[0]",
            "perturb.principal_point_px[1]",
        ],
    ),
];

/// The recorded name `key[camera]` of a per-camera key, without formatting, where known.
pub fn per_camera_name(key: &str, camera: usize) -> Option<&'static str> {
    PER_CAMERA
        .iter()
        .find(|(k, _)| *k == key)
        .and_then(|(_, names)| names.get(camera).copied())
}

#[cfg(test)]
mod tests {
    #[test]
    fn per_camera_names_are_key_and_index() {
        for (key, names) in super::PER_CAMERA {
            for (i, name) in names.iter().enumerate() {
                assert_eq!(*name, format!("{key}[{i}]"));
            }
        }
    }

    use super::*;

    #[test]
    fn fixed_values_are_not_recorded_and_distributions_are() {
        let mut s = Sampler::new(NoiseKey { seed: 1, trial: 0 }, &[]);
        assert_eq!(s.value("sim.gain", &Param::Fixed(10.0)), 10.0);
        let v = s.value("sensor.pixel_noise_px", &Param::Uniform(0.0, 1.0));
        assert!((0.0..1.0).contains(&v));
        assert_eq!(
            s.draws,
            vec![("sensor.pixel_noise_px".to_string(), Drawn::Number(v))]
        );
    }

    #[test]
    fn overrides_win_and_are_recorded() {
        let overrides = vec![("perturb.focal_scale".to_string(), 0.05)];
        let mut s = Sampler::new(NoiseKey { seed: 1, trial: 0 }, &overrides);
        let p = Param::Normal {
            mean: 0.0,
            std: 1.0,
            clamp: None,
        };
        assert_eq!(s.per_camera("perturb.focal_scale", 1, &p), 0.05);
        assert_eq!(s.draws[0].0, "perturb.focal_scale[1]");
    }

    #[test]
    fn per_camera_draws_are_independent_and_reproducible() {
        let p = Param::Uniform(0.0, 1.0);
        let mut a = Sampler::new(NoiseKey { seed: 9, trial: 4 }, &[]);
        let (a0, a1) = (a.per_camera("k", 0, &p), a.per_camera("k", 1, &p));
        assert_ne!(a0, a1);
        let mut b = Sampler::new(NoiseKey { seed: 9, trial: 4 }, &[]);
        // Asking in another order gives the same values: draws are keyed by name.
        assert_eq!(b.per_camera("k", 1, &p), a1);
        assert_eq!(b.per_camera("k", 0, &p), a0);
    }
}
