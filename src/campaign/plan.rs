//! What a campaign will run, checked before any trial: its identity (name, seed, trials,
//! backend), its sweep grid, and the ranges every distribution and sweep value can take.

use crate::config::{Backend, Config, ConfigError, LoadedConfig};
use crate::model::Law;
use crate::param::{IntParam, Param};
use crate::resolve;
use crate::scenario::MAX_LATENCY_FRAMES;
use std::path::{Path, PathBuf};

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
    const ANY: Domain = Domain {
        lo: f64::NEG_INFINITY,
        lo_open: true,
        hi: f64::INFINITY,
        hi_open: true,
        integer: false,
    };
    const POSITIVE: Domain = Domain {
        lo: 0.0,
        ..Domain::ANY
    };
    const NON_NEGATIVE: Domain = Domain {
        lo: 0.0,
        lo_open: false,
        ..Domain::ANY
    };
    const ABOVE_MINUS_ONE: Domain = Domain {
        lo: -1.0,
        ..Domain::ANY
    };
    const ANGLE_BELOW_90: Domain = Domain {
        lo: 0.0,
        hi: 90.0,
        ..Domain::ANY
    };

    const fn integers(lo: f64, hi: f64) -> Domain {
        Domain {
            lo,
            lo_open: false,
            hi,
            hi_open: false,
            integer: true,
        }
    }

    fn contains(&self, v: f64) -> bool {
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

    /// Whether every value in the support `[lo, hi]` is in the domain. Infinite ends (an
    /// unclamped normal) are fine where the domain is unbounded on that side.
    fn holds(&self, (lo, hi): (f64, f64)) -> bool {
        let end = |v: f64, bound: f64| {
            if v.is_infinite() {
                v == bound
            } else {
                self.contains(v)
            }
        };
        end(lo, self.lo) && end(hi, self.hi)
    }

    fn describe(&self) -> String {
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

/// A numeric key of the config that a distribution or a sweep may set.
#[derive(Clone, Debug)]
pub struct NumericKey {
    pub key: &'static str,
    pub domain: Domain,
    /// The smallest interval holding every value the config can give it.
    pub support: (f64, f64),
    /// Given as a plain number (so not drawn, and not recorded unless swept).
    pub fixed: bool,
}

fn real(key: &'static str, p: &Param, domain: Domain) -> NumericKey {
    NumericKey {
        key,
        domain,
        support: p.support(),
        fixed: p.is_fixed(),
    }
}

fn int(key: &'static str, p: &IntParam, domain: Domain) -> NumericKey {
    let (lo, hi) = p.support();
    NumericKey {
        key,
        domain,
        support: (f64::from(lo), f64::from(hi)),
        fixed: p.is_fixed(),
    }
}

/// Every numeric key present in the config, with its domain.
pub fn numeric_keys(c: &Config) -> Vec<NumericKey> {
    let mut keys = vec![
        real("sim.dt", &c.sim.dt, Domain::POSITIVE),
        int(
            "sim.steps",
            &c.sim.steps,
            Domain::integers(1.0, f64::from(u32::MAX)),
        ),
        real("sim.gain", &c.sim.gain, Domain::POSITIVE),
        real("sim.tolerance_px", &c.sim.tolerance_px, Domain::POSITIVE),
        real("mirror.max_rate", &c.mirror.max_rate, Domain::POSITIVE),
        real(
            "mirror.range_deg",
            &c.mirror.range_deg,
            Domain::ANGLE_BELOW_90,
        ),
        real(
            "sensor.pixel_noise_px",
            &c.sensor.pixel_noise_px,
            Domain::NON_NEGATIVE,
        ),
        int(
            "sensor.latency_frames",
            &c.sensor.latency_frames,
            Domain::integers(0.0, f64::from(MAX_LATENCY_FRAMES)),
        ),
        real(
            "sensor.encoder_noise_rad",
            &c.sensor.encoder_noise_rad,
            Domain::NON_NEGATIVE,
        ),
        real(
            "perturb.camera_rotation_deg",
            &c.perturb.camera_rotation_deg,
            Domain::ANY,
        ),
        real(
            "perturb.camera_center_mm",
            &c.perturb.camera_center_mm,
            Domain::ANY,
        ),
        real(
            "perturb.focal_scale",
            &c.perturb.focal_scale,
            Domain::ABOVE_MINUS_ONE,
        ),
        real(
            "perturb.principal_point_px",
            &c.perturb.principal_point_px,
            Domain::ANY,
        ),
        real("perturb.normal_deg", &c.perturb.normal_deg, Domain::ANY),
        real(
            "perturb.distance_scale",
            &c.perturb.distance_scale,
            Domain::ABOVE_MINUS_ONE,
        ),
    ];
    let s = &c.surface;
    let optional: [(&'static str, &Option<Param>, Domain); 4] = [
        ("surface.distance", &s.distance, Domain::ANY),
        ("surface.radius", &s.radius, Domain::POSITIVE),
        ("surface.amplitude", &s.amplitude, Domain::ANY),
        ("surface.wavelength", &s.wavelength, Domain::POSITIVE),
    ];
    let t = &c.task;
    let task: [(&'static str, &Option<Param>, Domain); 3] = [
        ("task.radius_mm", &t.radius_mm, Domain::POSITIVE),
        ("task.speed_mm_s", &t.speed_mm_s, Domain::NON_NEGATIVE),
        ("task.phase_deg", &t.phase_deg, Domain::ANY),
    ];
    for (key, p, domain) in optional.into_iter().chain(task) {
        if let Some(p) = p {
            keys.push(real(key, p, domain));
        }
    }
    if let Some(m) = &s.motion {
        keys.push(real("surface.motion.amplitude", &m.amplitude, Domain::ANY));
        keys.push(real("surface.motion.frequency", &m.frequency, Domain::ANY));
        keys.push(real("surface.motion.phase", &m.phase, Domain::ANY));
    }
    keys
}

/// One point of the sweep grid: the value of each swept key.
pub type Point = Vec<(String, f64)>;

/// A campaign ready to run.
#[derive(Clone, Debug)]
pub struct Plan {
    pub name: String,
    pub seed: u64,
    pub trials: u32,
    pub backend: Backend,
    pub controllers: Vec<Law>,
    pub points: Vec<Point>,
    pub out_dir: PathBuf,
    /// The first `record` trials of each point are recorded (at most `trials`).
    pub record: u32,
    /// The table's format.
    pub table: crate::table::Format,
}

/// MCAP channel ids are 16 bits: one channel per recorded (point, trial, controller).
pub const MAX_RECORDED: u64 = u16::MAX as u64;

/// Command-line values that override the config's `[campaign]`.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    pub out: Option<PathBuf>,
    pub trials: Option<u32>,
    pub seed: Option<u64>,
    pub backend: Option<Backend>,
    pub table: Option<crate::table::Format>,
}

/// Builds the plan and makes every check that does not need a trial: controllers, cones,
/// distribution supports against their keys' domains, sweep keys and values.
pub fn plan(cfg: &LoadedConfig, config_path: &Path, over: &Overrides) -> Result<Plan, ConfigError> {
    let c = &cfg.config;
    let controllers = resolve::controllers(cfg)?;
    let keys = numeric_keys(c);
    for k in &keys {
        let (lo, hi) = k.support;
        if !k.domain.holds(k.support) {
            return Err(cfg.error(
                k.key,
                format!(
                    "can take values in [{lo}, {hi}], outside {}; clamp the distribution or choose another",
                    k.domain.describe()
                ),
            ));
        }
    }
    let mut points: Vec<Point> = vec![Vec::new()];
    for (i, sweep) in c.sweeps.iter().enumerate() {
        let at = format!("sweep[{i}].key");
        let Some(k) = keys.iter().find(|k| k.key == sweep.key) else {
            return Err(cfg.error(
                &at,
                format!("`{}` is not a numeric key of this config", sweep.key),
            ));
        };
        if c.sweeps[..i].iter().any(|s| s.key == sweep.key) {
            return Err(cfg.error(&at, format!("`{}` is swept twice", sweep.key)));
        }
        if sweep.values.is_empty() {
            return Err(cfg.error(&format!("sweep[{i}].values"), "needs at least one value"));
        }
        if let Some(v) = sweep.values.iter().find(|v| !k.domain.contains(**v)) {
            return Err(cfg.error(
                &format!("sweep[{i}].values"),
                format!(
                    "{v} is outside the domain of `{}`: {}",
                    sweep.key,
                    k.domain.describe()
                ),
            ));
        }
        points = points
            .into_iter()
            .flat_map(|p| {
                sweep.values.iter().map(move |v| {
                    let mut q = p.clone();
                    q.push((sweep.key.clone(), *v));
                    q
                })
            })
            .collect();
    }
    let campaign = c.campaign.as_ref();
    let name = campaign.and_then(|c| c.name.clone()).unwrap_or_else(|| {
        config_path
            .file_stem()
            .map_or("campaign".into(), |s| s.to_string_lossy().into_owned())
    });
    if name.is_empty() || name.contains(['/', '\\']) || name == "." || name == ".." {
        return Err(cfg.error("campaign.name", format!("`{name}` is not a directory name")));
    }
    let trials = over.trials.or(campaign.map(|c| c.trials)).unwrap_or(1);
    if trials == 0 {
        return Err(cfg.error("campaign.trials", "must be at least 1"));
    }
    let record = campaign.map_or(0, |c| c.record).min(trials);
    // The first `record` trials and the worst trial, per point and controller.
    let recorded = (u64::from(record) + 1) * controllers.len() as u64 * points.len() as u64;
    if recorded > MAX_RECORDED {
        return Err(cfg.error(
            "campaign.record",
            format!(
                "{recorded} recorded trials (with the worst of each controller and point) exceed the {MAX_RECORDED} topics of one MCAP file"
            ),
        ));
    }
    Ok(Plan {
        out_dir: over
            .out
            .clone()
            .unwrap_or_else(|| Path::new("reports").join(&name)),
        name,
        seed: over.seed.or(campaign.map(|c| c.seed)).unwrap_or(0),
        trials,
        backend: over
            .backend
            .or(campaign.map(|c| c.backend))
            .unwrap_or_default(),
        controllers,
        points,
        record,
        table: over
            .table
            .or(campaign.and_then(|c| c.table))
            .unwrap_or_default(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
