//! `[rare]`: each law's failure probability at each sweep point by rare-event estimation,
//! beside the campaign's crude trials (docs/rare.md).
//!
//! A trial's random inputs become independent standard normals (`sampler::InputLayout`): each
//! drawn key through its distribution's inverse CDF, each auxiliary draw (perturbation
//! directions, the cones' beams, the calibration procedure's draws) as uniform words, one
//! attempt per cone (a beam outside the admissible set makes the point inadmissible: redrawn
//! from the prior, rejected in a chain). The per-step pixel and encoder noise is one more input,
//! a label that names the trial's noise key: a proposal keeps it or redraws it, so the noise
//! stays random in the estimate. The performance value (`Metric::Performance`, above 1 exactly
//! when the trial fails) is computed by the campaign's engine, CPU or GPU, batch by batch.
//!
//! Each (point, law) has its own seed, so its estimate is the same whichever process makes it:
//! shards split the pairs and `merge` joins them into the unsharded summary.

use super::plan::{Plan, Shard};
use crate::config::LoadedConfig;
use crate::config::settings::{Rare, RareMethod};
use crate::cpu::rng::NoiseKey;
use crate::engine::Engine;
use crate::model::{Law, Metric};
use crate::resolve::{Calibration, Resolver};
use crate::sampler::{DrawPlan, Drawn, InputLayout, Sampler};
use crate::scenario::Scenario;
use crate::schema::summary::rare::{
    InputShift, InputValue, PointRare, RareEstimate, RareLevel, SeparatingInput, Separation,
};
use crate::stats::{self, Space, SubsetError, SubsetSettings};
use anyhow::anyhow;
use indexmap::IndexMap;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::cell::RefCell;

/// Mixed into the campaign's seed for the rare-event estimates' chains and noise keys.
const RARE_SALT: u64 = 0x7261_7265_5f65_7665;
/// Trials of the pilot that finds which inputs a trial draws.
const PILOT: u32 = 256;
/// Prior points whose admissibility gives importance sampling's P(admissible).
const ADMISSIBLE_DRAWS: u32 = 4096;
/// Prior draws that give each input's prior mean and standard deviation.
const PRIOR_DRAWS: u32 = 2000;
/// Inputs whose means among two laws' failures differ by at least this many prior standard
/// deviations separate the laws' rare regions.
const SEPARATES_SD: f64 = 0.5;

/// One (point, law)'s estimate, as a shard's manifest carries it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    pub point: usize,
    pub law: Law,
    pub estimate: RareEstimate,
}

/// The pairs (point, law) a run estimates: all of them, or a shard's share (pair k goes to
/// shard k mod N), point-major, law-minor.
pub fn pairs(plan: &Plan, shard: Option<Shard>) -> Vec<(usize, Law)> {
    let all = (0..plan.points.len()).flat_map(|p| plan.controllers.iter().map(move |&l| (p, l)));
    all.enumerate()
        .filter(|(k, _)| shard.is_none_or(|s| *k as u32 % s.count == s.index))
        .map(|(_, pair)| pair)
        .collect()
}

/// The estimates of `pairs` on `engine`.
pub fn estimate(
    cfg: &LoadedConfig,
    plan: &Plan,
    engine: &Engine,
    pairs: &[(usize, Law)],
    quiet: bool,
) -> anyhow::Result<Vec<Entry>> {
    let Some(settings) = cfg.config.rare else {
        return Ok(Vec::new());
    };
    let resolver = Resolver::new(cfg, Calibration::Perturbed).map_err(anyhow::Error::msg)?;
    let base = DrawPlan::new(cfg);
    let mut out = Vec::with_capacity(pairs.len());
    for &(point, law) in pairs {
        let started = std::time::Instant::now();
        let problem = Problem::new(&resolver, base.at(&plan.points[point]), plan.seed, engine);
        let estimate = problem.estimate(law, point, &settings)?;
        if !quiet {
            eprintln!(
                "rare: point {point} {law}: {} from {} trials in {:.1} s",
                in_words(&estimate),
                estimate.trials,
                started.elapsed().as_secs_f64()
            );
        }
        out.push(Entry {
            point,
            law,
            estimate,
        });
    }
    Ok(out)
}

/// An estimate in words: `p = 1.2e-6 (CoV 0.21, 95 % [6.1e-7, 2.3e-6])`.
pub fn in_words(e: &RareEstimate) -> String {
    let bound = if e.reached {
        ""
    } else {
        " (levels exhausted: an upper bound)"
    };
    match (e.cov, e.ci95) {
        (Some(cov), Some([lo, hi])) => {
            format!(
                "p = {:.2e} (CoV {cov:.2}, 95 % [{lo:.2e}, {hi:.2e}]){bound}",
                e.p
            )
        }
        _ => format!("p = {:.2e}, no failure found{bound}", e.p),
    }
}

/// Each point's rare-event section from the entries of every pair.
pub fn by_point(cfg: &LoadedConfig, plan: &Plan, entries: &[Entry]) -> Vec<Option<PointRare>> {
    let Some(settings) = cfg.config.rare else {
        return vec![None; plan.points.len()];
    };
    (0..plan.points.len())
        .map(|p| {
            let controllers: IndexMap<Law, RareEstimate> = plan
                .controllers
                .iter()
                .filter_map(|&law| {
                    let e = entries.iter().find(|e| e.point == p && e.law == law)?;
                    Some((law, e.estimate.clone()))
                })
                .collect();
            let separating = separations(&controllers);
            Some(PointRare {
                method: settings.method.name().into(),
                settings,
                controllers,
                separating,
            })
        })
        .collect()
}

/// One point's problem: its draws, the layout of its inputs, and the engine.
struct Problem<'a> {
    resolver: &'a Resolver<'a>,
    draws: DrawPlan,
    layout: InputLayout,
    noise_seed: u64,
    engine: &'a Engine,
}

/// Why a point of the input space gives no trial.
enum NoTrial {
    /// A beam drawn on a cone is outside the admissible set.
    Inadmissible,
    Error(anyhow::Error),
}

impl<'a> Problem<'a> {
    fn new(resolver: &'a Resolver<'a>, draws: DrawPlan, seed: u64, engine: &'a Engine) -> Self {
        let noise_seed = seed ^ RARE_SALT;
        let layout = RefCell::new(InputLayout::default());
        for trial in 0..PILOT {
            let mut row = draws.row();
            let rest = NoiseKey {
                seed: noise_seed.rotate_left(17),
                trial,
            };
            // A pilot trial only names the inputs it asks for; its outcome does not matter.
            let _ = resolver.trial(&mut Sampler::recording(&layout, rest, &draws, &mut row));
        }
        Problem {
            resolver,
            draws,
            layout: layout.into_inner(),
            noise_seed,
            engine,
        }
    }

    /// The space: the layout's normals, then the noise's label.
    fn space(&self) -> Space {
        let d = self.layout.dim();
        Space {
            dim: d + 1,
            redrawn: std::iter::once(d..d + 1).collect(),
        }
    }

    /// The trial's noise key named by the label `z`.
    fn rest(&self, z: f64) -> NoiseKey {
        let bits = z.to_bits();
        NoiseKey {
            seed: self.noise_seed,
            trial: (bits ^ (bits >> 32)) as u32,
        }
    }

    /// The scenario of the point `x` of the input space, its draws written to `row`.
    fn scenario(&self, x: &[f64], row: &mut [Option<Drawn>]) -> Result<Scenario, NoTrial> {
        let d = self.layout.dim();
        let mut sampler =
            Sampler::normals(&self.layout, &x[..d], self.rest(x[d]), &self.draws, row);
        match self.resolver.trial(&mut sampler) {
            Ok(mut sc) => {
                sc.sim.performance = true;
                Ok(sc)
            }
            Err(_)
                if sampler
                    .cones
                    .iter()
                    .any(|c| c.attempts > 0 && c.beam.is_none()) =>
            {
                Err(NoTrial::Inadmissible)
            }
            Err(e) => Err(NoTrial::Error(anyhow::Error::msg(e))),
        }
    }

    /// The drawn values at `x`, by column.
    fn values(&self, x: &[f64]) -> Vec<(String, f64)> {
        let mut row = self.draws.row();
        let _ = self.scenario(x, &mut row);
        self.draws
            .named(&row)
            .into_iter()
            .filter_map(|(name, v)| v.as_f64().map(|v| (name, v)))
            .collect()
    }

    /// The performance value of each point with `law` (NaN: inadmissible).
    fn performance(&self, law: Law, xs: &[Vec<f64>]) -> anyhow::Result<Vec<f64>> {
        let scenarios: Vec<Result<Scenario, NoTrial>> = xs
            .par_iter()
            .map(|x| self.scenario(x, &mut self.draws.row()))
            .collect();
        let mut runnable = Vec::with_capacity(xs.len());
        for s in &scenarios {
            match s {
                Ok(sc) => runnable.push(sc.clone()),
                Err(NoTrial::Inadmissible) => {}
                Err(NoTrial::Error(e)) => return Err(anyhow!("{e}")),
            }
        }
        let metrics = self.engine.run(&runnable, &[law])?;
        let mut values = metrics.into_iter().map(|m| {
            m[0].get(Metric::Performance)
                .expect("a rare-event trial computes its performance value")
        });
        Ok(scenarios
            .iter()
            .map(|s| match s {
                Ok(_) => values.next().unwrap_or(f64::NAN),
                Err(_) => f64::NAN,
            })
            .collect())
    }

    /// Independent estimates of `law`'s failure probability, averaged until the CoV reaches
    /// `target_cov` or the next would pass `max_trials`.
    fn estimate(&self, law: Law, point: usize, s: &Rare) -> anyhow::Result<RareEstimate> {
        let settings = SubsetSettings {
            p0: s.p0,
            per_level: s.per_level as usize,
            max_levels: s.max_levels as usize,
        };
        let mut runs: Vec<Run> = Vec::new();
        loop {
            let seed = run_seed(self.noise_seed, point, law, runs.len() as u32);
            runs.push(self.run(law, s.method, settings, seed)?);
            let (p, cov) = combined(&runs);
            let spent: u64 = runs.iter().map(|r| r.evaluations).sum();
            let next = spent / runs.len() as u64;
            let unreached = runs.last().is_some_and(|r| !r.reached);
            if unreached || p > 0.0 && cov <= s.target_cov || spent + next > s.max_trials {
                break;
            }
        }
        Ok(self.summarise(law, &runs))
    }

    /// One estimate on `seed`.
    fn run(
        &self,
        law: Law,
        method: RareMethod,
        settings: SubsetSettings,
        seed: u64,
    ) -> anyhow::Result<Run> {
        let space = self.space();
        let g = |xs: &[Vec<f64>]| self.performance(law, xs);
        let failed = |e: SubsetError<anyhow::Error>| match e {
            SubsetError::Evaluate(e) => e,
            SubsetError::Inadmissible { rounds } => anyhow!(
                "rare: after {rounds} rounds, draws from the prior still give beams outside the admissible set"
            ),
        };
        match method {
            RareMethod::Subset => {
                stats::subset_simulation(&space, g, settings, seed).map_err(failed)
            }
            RareMethod::Importance => {
                let r = stats::importance_sampling(&space, g, settings, seed).map_err(failed)?;
                Ok(self.conditioned(r, seed))
            }
        }
    }

    /// Importance sampling's P(fails and admissible) divided by P(admissible), the fraction of
    /// [`ADMISSIBLE_DRAWS`] prior points whose beams fall in the cones' admissible sets (no
    /// trial run), its sampling error added to the CoV.
    fn conditioned(&self, mut r: Run, seed: u64) -> Run {
        let mut rng = stats_stream(seed ^ 0x6164_6d69);
        let dim = self.space().dim;
        let admitted = (0..ADMISSIBLE_DRAWS)
            .filter(|_| {
                self.scenario(&rng.point(dim), &mut self.draws.row())
                    .is_ok()
            })
            .count();
        let a = admitted as f64 / f64::from(ADMISSIBLE_DRAWS);
        if a >= 1.0 || a <= 0.0 {
            return r;
        }
        r.p /= a;
        r.cov = (r.cov * r.cov + (1.0 - a) / (a * f64::from(ADMISSIBLE_DRAWS))).sqrt();
        r.ci95 = stats::lognormal_interval(r.p, r.cov);
        r
    }

    /// The summary's entry from the runs: the average, the first run's levels, the nearest
    /// failure of every run, and the inputs among every run's failures against their prior.
    fn summarise(&self, law: Law, runs: &[Run]) -> RareEstimate {
        let (p, cov) = combined(runs);
        let space = self.space();
        let design = space.nearest(runs.iter().filter_map(|r| r.design_point.as_ref()));
        let design_performance = design.as_ref().and_then(|x| {
            self.performance(law, std::slice::from_ref(x))
                .ok()
                .map(|v| v[0])
        });
        let failures: Vec<(&Vec<f64>, f64)> = runs
            .iter()
            .flat_map(|r| r.failures.iter().zip(r.weights.iter().copied()))
            .collect();
        let defined = p > 0.0 && cov.is_finite();
        RareEstimate {
            p,
            cov: defined.then_some(cov),
            ci95: defined.then(|| stats::lognormal_interval(p, cov)),
            trials: runs.iter().map(|r| r.evaluations).sum(),
            runs: runs.len() as u32,
            reached: runs.iter().all(|r| r.reached),
            levels: levels(&runs[0].levels),
            ess: runs[0].ess,
            design_point: design.map_or_else(Vec::new, |x| labelled(self.values(&x))),
            design_performance,
            failures: self.shifts(&failures),
        }
    }

    /// Each drawn value's mean and standard deviation among the failures (weighted) and under
    /// its prior (draws of standard normals, no trial run).
    fn shifts(&self, failures: &[(&Vec<f64>, f64)]) -> Vec<InputShift> {
        let mut rng = stats_stream(self.noise_seed);
        let dim = self.space().dim;
        let prior: Vec<(Vec<(String, f64)>, f64)> = (0..PRIOR_DRAWS)
            .map(|_| (self.values(&rng.point(dim)), 1.0))
            .collect();
        let among: Vec<(Vec<(String, f64)>, f64)> =
            failures.iter().map(|(x, w)| (self.values(x), *w)).collect();
        let prior = moments(&prior);
        let among = moments(&among);
        prior
            .into_iter()
            .filter(|(_, (_, sd))| *sd > 0.0)
            .filter_map(|(name, (m, sd))| {
                let (fm, fsd) = *among.get(&name)?;
                Some(InputShift {
                    label: crate::keys::column_label(&name),
                    name,
                    prior_mean: m,
                    prior_sd: sd,
                    failures_mean: fm,
                    failures_sd: fsd,
                    shift_sd: (fm - m) / sd,
                })
            })
            .collect()
    }
}

/// One run's estimate.
type Run = stats::FailureEstimate;

fn levels(levels: &[stats::Level]) -> Vec<RareLevel> {
    levels
        .iter()
        .map(|l| RareLevel {
            threshold: l.threshold,
            p: l.p,
            acceptance: l.acceptance,
            trials: l.evaluations,
        })
        .collect()
}

/// The average of independent estimates and its CoV (a run that did not reach the failures
/// ends the runs: its bound alone is reported).
fn combined(runs: &[Run]) -> (f64, f64) {
    if let Some(r) = runs.iter().find(|r| !r.reached) {
        return (r.p, r.cov);
    }
    let k = runs.len() as f64;
    let p = runs.iter().map(|r| r.p).sum::<f64>() / k;
    let var = runs.iter().map(|r| (r.cov * r.p).powi(2)).sum::<f64>() / (k * k);
    let cov = if p > 0.0 {
        var.sqrt() / p
    } else {
        f64::INFINITY
    };
    (p, cov)
}

/// The seed of run `run` of `law` at `point`.
fn run_seed(noise_seed: u64, point: usize, law: Law, run: u32) -> u64 {
    let mut x = noise_seed
        ^ (point as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (law as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ u64::from(run).wrapping_mul(0x1656_67B1_9E37_79F9);
    // splitmix64's finaliser
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

fn stats_stream(seed: u64) -> stats::NormalStream {
    stats::NormalStream::new(seed.rotate_left(29), 7)
}

/// Each column's weighted mean and standard deviation over `rows`.
fn moments(rows: &[(Vec<(String, f64)>, f64)]) -> IndexMap<String, (f64, f64)> {
    let mut sums: IndexMap<String, (f64, f64, f64)> = IndexMap::new();
    for (row, w) in rows {
        for (name, v) in row {
            let s = sums.entry(name.clone()).or_insert((0.0, 0.0, 0.0));
            s.0 += w;
            s.1 += w * v;
            s.2 += w * v * v;
        }
    }
    sums.into_iter()
        .filter(|(_, (w, _, _))| *w > 0.0)
        .map(|(name, (w, s1, s2))| {
            let mean = s1 / w;
            (name, (mean, (s2 / w - mean * mean).max(0.0).sqrt()))
        })
        .collect()
}

fn labelled(values: Vec<(String, f64)>) -> Vec<InputValue> {
    values
        .into_iter()
        .map(|(name, value)| InputValue {
            label: crate::keys::column_label(&name),
            name,
            value,
        })
        .collect()
}

/// Per pair of laws, the inputs whose means among their failures differ by at least
/// [`SEPARATES_SD`] prior standard deviations, largest first.
fn separations(controllers: &IndexMap<Law, RareEstimate>) -> Vec<Separation> {
    let laws: Vec<(&Law, &RareEstimate)> = controllers.iter().collect();
    let mut out = Vec::new();
    for (i, (a, ea)) in laws.iter().enumerate() {
        for (b, eb) in &laws[i + 1..] {
            let mut inputs: Vec<SeparatingInput> = ea
                .failures
                .iter()
                .filter_map(|fa| {
                    let fb = eb.failures.iter().find(|f| f.name == fa.name)?;
                    let d = (fa.failures_mean - fb.failures_mean) / fa.prior_sd;
                    (d.abs() >= SEPARATES_SD).then(|| SeparatingInput {
                        name: fa.name.clone(),
                        label: fa.label.clone(),
                        difference_sd: d,
                    })
                })
                .collect();
            inputs.sort_by(|x, y| y.difference_sd.abs().total_cmp(&x.difference_sd.abs()));
            if !inputs.is_empty() {
                out.push(Separation {
                    a: **a,
                    b: **b,
                    inputs,
                });
            }
        }
    }
    out
}
