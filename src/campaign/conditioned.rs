//! Draws a rejection loop conditions: a start or target beam drawn on a cone is redrawn until
//! the rig can reach it, so the beams a campaign runs are not the cone it asked for. A pilot
//! of [`PILOT_TRIALS`] trials per sweep point, made at setup, measures each loop's acceptance
//! and the widest beam it admits; a campaign whose loop admits under [`MIN_ACCEPTANCE`] of its
//! draws, or whose widest admitted beam falls short of [`MIN_WIDEST`] of the half-angle asked,
//! is refused before any report is written, unless `[campaign] allow_conditioned = true`. The
//! summary reports the pilot beside the range the campaign's own beams realised (from the
//! table's `task.start.*` and `task.target.*` / `task.center.*` columns).

use super::plan::Plan;
use crate::config::{ConfigError, LoadedConfig};
use crate::cpu::rng::NoiseKey;
use crate::resolve::{Calibration, Resolver};
use crate::sampler::{Beam, DrawPlan, Mix, Sampler};
use crate::schema::summary::Conditioned;
use rayon::prelude::*;
use std::path::Path;

/// Trials drawn per sweep point by the pilot.
pub const PILOT_TRIALS: u32 = 4096;
/// The least fraction of a cone's draws its loop may admit.
pub const MIN_ACCEPTANCE: f64 = 0.05;
/// The widest admitted beam lies at least this fraction of the cone's half-angle from z_nom.
/// Unconditioned, 4 096 uniform draws on a cap reach 95 % of its half-angle but with a
/// probability below 1e-150: a shortfall is the rig's doing.
pub const MIN_WIDEST: f64 = 0.95;

/// The cones of `cfg` its beams are drawn on: key, beam, its [`Beam`] and half-angle.
fn cones(cfg: &LoadedConfig) -> Vec<(&'static str, &'static str, Beam, f64)> {
    crate::sampler::cones(&cfg.config)
        .into_iter()
        .filter_map(|c| Some((c.key, c.beam_key, c.beam, c.deg?)))
        .collect()
}

/// The angle of a beam from z_nom, deg.
fn angle_deg(z: &nalgebra::Vector3<f64>) -> f64 {
    (z.z / z.norm()).clamp(-1.0, 1.0).acos().to_degrees()
}

/// What one trial's loops did: per cone, the draws made and the admitted beam's angle.
type TrialDraws = Vec<(u64, Option<f64>)>;

/// The pilot of every cone at every sweep point (empty without cones).
pub fn pilot(cfg: &LoadedConfig, plan: &Plan) -> Result<Vec<Vec<Conditioned>>, ConfigError> {
    let cones = cones(cfg);
    if cones.is_empty() {
        return Ok(vec![Vec::new(); plan.points.len()]);
    }
    let resolver = Resolver::new(cfg, Calibration::Perturbed)?;
    let base = DrawPlan::new(cfg);
    let points = plan.points.iter().map(|point| {
        let draws = base.at(point);
        let trials: Vec<TrialDraws> = (0..PILOT_TRIALS)
            .into_par_iter()
            .map(|trial| {
                let mut row = draws.row();
                let mix = Mix::single(NoiseKey {
                    seed: plan.seed,
                    trial,
                });
                let mut s = Sampler::mixed(trial, mix, &draws, &mut row);
                // A trial with no admissible beam in the loop's draws counts its draws.
                let _ = resolver.beams(&mut s);
                cones
                    .iter()
                    .map(|c| {
                        let d = s.cones[c.2 as usize];
                        (u64::from(d.attempts), d.beam.as_ref().map(angle_deg))
                    })
                    .collect()
            })
            .collect();
        cones
            .iter()
            .enumerate()
            .map(|(i, &(key, beam, _, deg))| summary_of(key, beam, deg, &trials, i))
            .collect()
    });
    Ok(points.collect())
}

fn summary_of(key: &str, beam: &str, deg: f64, trials: &[TrialDraws], i: usize) -> Conditioned {
    let draws: u64 = trials.iter().map(|t| t[i].0).sum();
    let admitted: Vec<f64> = trials.iter().filter_map(|t| t[i].1).collect();
    Conditioned {
        key: key.into(),
        beam: beam.into(),
        cone_deg: deg,
        pilot_trials: PILOT_TRIALS,
        pilot_draws: draws,
        acceptance: admitted.len() as f64 / draws.max(1) as f64,
        pilot_widest_deg: admitted.iter().copied().fold(0.0, f64::max),
        realised_deg: None,
    }
}

/// Refuses a campaign whose draws are conditioned beyond the floors, naming the key and the
/// figures, unless the config allows it.
pub fn check(cfg: &LoadedConfig, pilots: &[Vec<Conditioned>]) -> Result<(), ConfigError> {
    if cfg
        .config
        .campaign
        .as_ref()
        .is_some_and(|c| c.allow_conditioned)
    {
        return Ok(());
    }
    for (p, c) in pilots
        .iter()
        .enumerate()
        .flat_map(|(p, v)| v.iter().map(move |c| (p, c)))
    {
        let at = if pilots.len() > 1 {
            format!(" at sweep point {p}")
        } else {
            String::new()
        };
        let why = if c.acceptance < MIN_ACCEPTANCE {
            format!(
                "admits {:.2} % of its draws{at} (the floor is {} %)",
                100.0 * c.acceptance,
                100.0 * MIN_ACCEPTANCE
            )
        } else if c.pilot_widest_deg < MIN_WIDEST * c.cone_deg {
            format!(
                "asks for beams up to {}° from z_nom, but the widest the rig admits{at} is {:.1}° (under {} % of it)",
                c.cone_deg,
                c.pilot_widest_deg,
                100.0 * MIN_WIDEST
            )
        } else {
            continue;
        };
        return Err(cfg.error(
            &c.key,
            format!(
                "{why}: {} is redrawn until the rig reaches it ({} of {} draws admitted in a pilot of {} trials), so the campaign would not run the cone it asks for; narrow the cone, or set `[campaign] allow_conditioned = true` to run the conditioned draws",
                c.beam,
                (c.acceptance * c.pilot_draws as f64).round(),
                c.pilot_draws,
                c.pilot_trials
            ),
        ));
    }
    Ok(())
}

/// The pilot, with each beam's realised range over the campaign's own trials, from the table
/// in `dir`.
pub fn with_realised(
    cfg: &LoadedConfig,
    plan: &Plan,
    dir: &Path,
) -> anyhow::Result<Vec<Vec<Conditioned>>> {
    let mut pilots = pilot(cfg, plan).map_err(|e| anyhow::anyhow!("{e}"))?;
    if pilots.iter().all(Vec::is_empty) {
        return Ok(pilots);
    }
    let mut source = crate::table::open(dir)?;
    let names: Vec<String> = source
        .schema()
        .draws
        .iter()
        .map(|d| d.name.clone())
        .collect();
    for (p, point) in pilots.iter_mut().enumerate() {
        for c in point.iter_mut() {
            let column = |axis: &str| {
                names
                    .iter()
                    .position(|n| *n == format!("{}.{axis}", c.beam))
            };
            let (Some(x), Some(y), Some(z)) = (column("x"), column("y"), column("z")) else {
                continue;
            };
            // Block by block: the beams' columns are never held whole.
            let want = crate::table::Want {
                draws: vec![x, y, z],
                ..Default::default()
            };
            let mut realised: Option<[f64; 2]> = None;
            source.for_each_block(p as u32, &want, &mut |block| {
                let [xs, ys, zs] = [x, y, z].map(|i| block.draws[i].numbers());
                let angles = xs
                    .iter()
                    .zip(&ys)
                    .zip(&zs)
                    .map(|((x, y), z)| angle_deg(&nalgebra::Vector3::new(*x, *y, *z)))
                    .filter(|a| a.is_finite());
                realised = angles.fold(realised, |r, a| {
                    Some(r.map_or([a, a], |[lo, hi]| [lo.min(a), hi.max(a)]))
                });
                Ok(())
            })?;
            c.realised_deg = realised;
        }
    }
    Ok(pilots)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::TEST_RIG;

    fn drawn(acceptance: f64, widest: f64) -> Conditioned {
        Conditioned {
            key: "scenario.start_cone_deg".into(),
            beam: "task.start".into(),
            cone_deg: 20.0,
            pilot_trials: PILOT_TRIALS,
            pilot_draws: 100_000,
            acceptance,
            pilot_widest_deg: widest,
            realised_deg: None,
        }
    }

    #[test]
    fn the_floors_refuse_with_the_key_and_the_figures_unless_allowed() {
        let cfg = LoadedConfig::parse(TEST_RIG).unwrap();
        let allowed =
            LoadedConfig::parse(&format!("{TEST_RIG}[campaign]\nallow_conditioned = true\n"))
                .unwrap();
        // 5 % admitted and 95 % of the 20° reached pass; just under either is refused.
        assert!(check(&cfg, &[vec![drawn(0.05, 19.0)]]).is_ok());
        let e = check(&cfg, &[vec![drawn(0.0499, 20.0)]]).unwrap_err();
        assert_eq!(e.key, "scenario.start_cone_deg");
        assert!(
            e.message.contains("admits 4.99 % of its draws"),
            "{}",
            e.message
        );
        assert!(e.message.contains("4990 of 100000 draws"), "{}", e.message);
        let e = check(&cfg, &[vec![], vec![drawn(0.5, 18.9)]]).unwrap_err();
        assert!(
            e.message
                .contains("the widest the rig admits at sweep point 1 is 18.9°"),
            "{}",
            e.message
        );
        assert!(
            e.message.contains("allow_conditioned = true"),
            "{}",
            e.message
        );
        assert!(check(&allowed, &[vec![drawn(0.0, 0.0)]]).is_ok());
    }

    #[test]
    fn an_unconditioned_cone_admits_every_draw_and_reaches_its_rim() {
        // TEST_RIG's plane in front of both cameras admits every beam within 3° of z_nom.
        let cfg = LoadedConfig::parse(
            &(TEST_RIG.replace("start = [0.0, 0.0, 1.0]\n", "")
                + "[scenario]\nstart_cone_deg = 3\n"),
        )
        .unwrap();
        let plan =
            crate::campaign::plan::plan(&cfg, Path::new("t.toml"), &Default::default()).unwrap();
        let pilots = pilot(&cfg, &plan).unwrap();
        let c = &pilots[0][0];
        assert_eq!(
            (c.pilot_draws, c.acceptance),
            (u64::from(PILOT_TRIALS), 1.0)
        );
        assert!(c.pilot_widest_deg <= 3.0 && c.pilot_widest_deg > MIN_WIDEST * 3.0);
        assert!(check(&cfg, &pilots).is_ok());
    }
}
