//! Which beliefs each law reads, measured rather than read off its code (the paper's claims 2, 3
//! and 5: "without any matrix inversion nor estimation of the 3D scene", "relieving us from
//! estimating the normal to the surface", "does not need any proprioceptive sensing").
//!
//! For each probe (one perturbation key at a fixed non-zero value, every other belief exact and
//! no measurement noise) every law runs the same trials as in the nominal run (common random
//! numbers: the same start, target and random directions), on the f64 CPU reference, and its
//! trajectory is compared with the nominal one step by step, bitwise: the beam at every step and
//! the rate sent. A law whose trajectories are all identical does not read that belief.

use crate::config::{ConfigError, LoadedConfig};
use crate::cpu::trial::{StepRecord, run_trial};
use crate::keys::Key;
use crate::model::Law;
use crate::param::Param;
use crate::resolve::{Calibration, single};

/// Why a measurement could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReadsError {
    /// A probe of a key that is not a belief nor the encoder's noise.
    #[error("no probe for `{key}`")]
    NoProbe { key: &'static str },
    /// A probed config does not resolve into a scenario.
    #[error(transparent)]
    Config(#[from] ConfigError),
}

/// A belief perturbed on its own: the key, and the value it is given.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Probe {
    pub key: Key,
    pub value: f64,
}

/// One probe per calibration belief and the encoder: the camera's pose (rotation, centre), its
/// intrinsics (focal length, principal point, lens distortion), the plane (normal, distance)
/// and the mirror's encoder.
pub const PROBES: [Probe; 8] = [
    Probe {
        key: Key::CameraRotationDeg,
        value: 1.0,
    },
    Probe {
        key: Key::CameraCenterMm,
        value: 1.0,
    },
    Probe {
        key: Key::FocalScale,
        value: 0.02,
    },
    Probe {
        key: Key::PrincipalPointPx,
        value: 3.0,
    },
    Probe {
        key: Key::DistortionK1,
        value: 0.05,
    },
    Probe {
        key: Key::NormalDeg,
        value: 3.0,
    },
    Probe {
        key: Key::DistanceScale,
        value: 0.05,
    },
    Probe {
        key: Key::SensorEncoderNoiseRad,
        value: 1e-3,
    },
];

/// What was measured: `changed[l][p]` trials of `trials` in which law `laws[l]`'s trajectory
/// differs from its nominal one under probe `probes[p]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Reads {
    pub probes: Vec<Probe>,
    pub laws: Vec<Law>,
    pub trials: u32,
    pub changed: Vec<Vec<u32>>,
}

impl Reads {
    /// The table as text: a row per law, a column per probe, `changed/trials` in each cell.
    pub fn table(&self) -> String {
        let width = self
            .probes
            .iter()
            .map(|p| p.key.name().len())
            .max()
            .unwrap_or(0);
        let mut out = format!("{:<width$}", "belief perturbed alone");
        for law in &self.laws {
            out += &format!("  {:>16}", law.name());
        }
        out.push('\n');
        for (p, probe) in self.probes.iter().enumerate() {
            out += &format!("{:<width$}", probe.key.name());
            for row in &self.changed {
                out += &format!("  {:>16}", format!("{}/{}", row[p], self.trials));
            }
            out.push('\n');
        }
        out
    }

    /// Whether law `law` reads the belief of probe `key`: its trajectory changed in some trial.
    pub fn reads(&self, law: Law, key: &str) -> Option<bool> {
        let l = self.laws.iter().position(|x| *x == law)?;
        let p = self.probes.iter().position(|x| x.key.name() == key)?;
        Some(self.changed[l][p] > 0)
    }
}

/// `cfg` with every belief exact and no measurement noise, then `probe`'s key set. The probes
/// are `[perturb]` beliefs: a config with calibration by procedure is measured with
/// `method = "perturb"` (the procedure would replace what the probe perturbs, and every law
/// would look blind to it).
fn probed(cfg: &LoadedConfig, probe: Option<Probe>) -> Result<LoadedConfig, ReadsError> {
    let mut c = cfg.clone();
    c.config.calibration.method = crate::config::CalibrationMethod::Perturb;
    let zero = Param::Fixed(0.0);
    // Every belief exact.
    c.config.perturb = Default::default();
    c.config.sensor.pixel_noise_px = zero.clone();
    c.config.sensor.encoder_noise_rad = zero;
    if let Some(probe) = probe {
        let v = Param::Fixed(probe.value);
        let p = &mut c.config.perturb;
        let camera = match probe.key {
            Key::CameraRotationDeg => Some(&mut p.camera_rotation_deg),
            Key::CameraCenterMm => Some(&mut p.camera_center_mm),
            Key::FocalScale => Some(&mut p.focal_scale),
            Key::PrincipalPointPx => Some(&mut p.principal_point_px),
            Key::DistortionK1 => Some(&mut p.distortion_k1),
            Key::DistortionK2 => Some(&mut p.distortion_k2),
            Key::DistortionP1 => Some(&mut p.distortion_p1),
            Key::DistortionP2 => Some(&mut p.distortion_p2),
            Key::DistortionK3 => Some(&mut p.distortion_k3),
            _ => None,
        };
        if let Some(slot) = camera {
            *slot = v.into();
            return Ok(c);
        }
        let p = &mut c.config.perturb;
        let slot = match probe.key {
            Key::NormalDeg => &mut p.normal_deg,
            Key::DistanceScale => &mut p.distance_scale,
            Key::SensorEncoderNoiseRad => &mut c.config.sensor.encoder_noise_rad,
            other => return Err(ReadsError::NoProbe { key: other.name() }),
        };
        *slot = v;
    }
    Ok(c)
}

/// Two trajectories are the same when every step's beam and rate are bitwise equal.
pub fn same_trajectory(a: &[StepRecord], b: &[StepRecord]) -> bool {
    let bits = |v: &nalgebra::Vector3<f64>| v.map(f64::to_bits);
    a.len() == b.len()
        && a.iter().zip(b).all(|(x, y)| {
            bits(&x.z) == bits(&y.z) && x.omega.map(|o| bits(&o)) == y.omega.map(|o| bits(&o))
        })
}

fn trajectory(cfg: &LoadedConfig, seed: u64, law: Law) -> Result<Vec<StepRecord>, ReadsError> {
    let sc = single(cfg, seed, Calibration::Perturbed)?;
    let mut steps = Vec::new();
    run_trial(&sc, law, &mut steps);
    Ok(steps)
}

/// Measures every law of `cfg` under every probe of `probes` on `trials` trials (seeds 0 …
/// trials − 1; give `cfg` start and target cones so that they differ).
pub fn measure(cfg: &LoadedConfig, probes: &[Probe], trials: u32) -> Result<Reads, ReadsError> {
    let laws: Vec<Law> = cfg.config.controllers.clone();
    let nominal = probed(cfg, None)?;
    let variants = probes
        .iter()
        .map(|p| probed(cfg, Some(*p)))
        .collect::<Result<Vec<_>, _>>()?;
    let mut changed = vec![vec![0u32; probes.len()]; laws.len()];
    for seed in 0..u64::from(trials) {
        for (l, &law) in laws.iter().enumerate() {
            let base = trajectory(&nominal, seed, law)?;
            for (p, v) in variants.iter().enumerate() {
                if !same_trajectory(&base, &trajectory(v, seed, law)?) {
                    changed[l][p] += 1;
                }
            }
        }
    }
    Ok(Reads {
        probes: probes.to_vec(),
        laws,
        trials,
        changed,
    })
}
