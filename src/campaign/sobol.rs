//! Sobol' indices from a Saltelli design (`[campaign] design = "saltelli"`).
//!
//! **The design.** `trials = N` base samples. Each has two independent draw sets, A and B:
//! the key streams of `sampler` keyed by trial 2j and 2j + 1 of the campaign's seed, so every
//! run is replayable from its row like any trial. The *inputs* are the trial's random sources:
//! each drawn key (per camera for the camera keys), the random direction of a perturbation
//! whose magnitude is fixed or swept, each beam drawn on a cone (its three components and its
//! attempts), the surface kind when it is a choice, and the per-step pixel and encoder noise
//! (`noise`), unless `[analysis] sobol_groups` joins some. With d inputs, base sample j is the
//! d + 2 runs `A, AB^1, …, AB^d, B` (AB^i: A with input i from B), in that order in the
//! table: run t = j (d + 2) + m. This is SALib's order, so the outputs of a point, read in
//! trial order, are what `SALib.analyze.sobol.analyze(..., calc_second_order=False)` takes.
//!
//! **Independence.** The estimators assume independent inputs. A draw that depends on another
//! drawn key is refused before any work: a surface key only some drawn surface kinds have,
//! and a cone (whose admissible draws depend on the surface, the mirror range, the path and
//! the horizon) while any of those is drawn.
//!
//! **The statistics.** The usual summary (success rates, paired tests, verdict, margins) is
//! computed from the A runs alone, N independent trials. The indices
//! ([`crate::stats::sobol_indices`]) are computed per law for success (0/1) and for the settle
//! time censored at the horizon (a trial that did not settle counts as the horizon), and, since
//! the runs are paired across laws, for the difference of two laws' outcomes: which input
//! drives the gap between them.

use super::horizon::{Horizon, TrialHorizons};
pub use crate::config::settings::DEFAULT_RESAMPLES;
use crate::config::{Config, ConfigError, LoadedConfig};
use crate::cpu::rng::NoiseKey;
use crate::keys::Key;
use crate::model::{Failure, Metric};
use crate::param::{Choice, Param};
use crate::sampler::{InputMap, Mix, per_camera_name, swept};
pub use crate::schema::summary::sobol::{
    Entry, Input, Output, Outputs, PairOutputs, PointSobol, SobolDesign,
};
use crate::stats::sobol_indices;
pub use crate::table::ARuns;
use crate::table::{Source, Want};
use indexmap::IndexMap;

/// The fewest resamples accepted: a 95 % percentile interval from fewer rests on a handful of
/// resamples in each tail.
pub const MIN_RESAMPLES: u32 = 200;
/// The input bits of a run are one `u64`.
pub const MAX_INPUTS: usize = 64;
/// The name of the per-step noise as an input.
pub const NOISE: &str = "noise";

/// An input's name in words: a key's label (`camera 0 rotation error (deg)`), a beam's, the
/// noise's, or a group's own name.
pub fn input_label(name: &str) -> String {
    match name {
        "task.start" => "start beam".into(),
        "task.target" => "target beam".into(),
        "task.center" => "path centre beam".into(),
        NOISE => "per-step pixel and encoder noise".into(),
        _ => crate::keys::column_label(name),
    }
}

/// A Saltelli design: N base samples, the inputs, and which input each source belongs to.
#[derive(Clone, Debug, PartialEq)]
pub struct Design {
    pub base: u32,
    pub inputs: Vec<Input>,
    pub map: InputMap,
    pub resamples: u32,
}

/// Where a source lives in the sampler.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Origin {
    Key(Key, usize),
    SurfaceKind,
    Start,
    Anchor,
    Noise,
}

/// The keys whose draws decide which cone draws are admissible.
fn cone_depends_on(key: Key) -> bool {
    matches!(
        key,
        Key::SurfaceDistance
            | Key::SurfaceRadius
            | Key::SurfaceAmplitude
            | Key::SurfaceWavelength
            | Key::MotionAmplitude
            | Key::MotionFrequency
            | Key::MotionPhase
            | Key::MirrorRangeDeg
            | Key::TaskRadiusMm
            | Key::TaskSpeedMmS
            | Key::TaskPhaseDeg
            | Key::SimDt
            | Key::SimSteps
    )
}

/// The keys with a random direction beside their magnitude.
fn has_direction(key: Key) -> bool {
    matches!(
        key,
        Key::CameraRotationDeg | Key::CameraCenterMm | Key::PrincipalPointPx | Key::NormalDeg
    )
}

/// Where the design's errors point in the config.
const DESIGN_KEY: &str = "campaign.design";

/// Whether `surface.kind` is drawn (a choice).
fn kind_drawn(c: &Config) -> bool {
    matches!(c.surface.kind, Choice::Choice(_))
}

/// The beams drawn on a cone: (drawn, source name, origin, which beam in words).
fn cones(c: &Config) -> [(bool, &'static str, Origin, &'static str); 2] {
    crate::sampler::cones(c).map(|cone| {
        let (origin, which) = match cone.beam {
            crate::sampler::Beam::Start => (Origin::Start, "start"),
            crate::sampler::Beam::Anchor => (Origin::Anchor, "target"),
        };
        (cone.deg.is_some(), cone.beam_key, origin, which)
    })
}

/// The config's random sources, in the design's order: the surface kind where it is drawn,
/// each drawn key and random direction ([`key_sources`]), each beam drawn on a cone, and the
/// per-step noise unless it is zero. Also the drawn keys.
fn sources(c: &Config) -> (Vec<(String, Origin)>, Vec<Key>) {
    let mut sources: Vec<(String, Origin)> = Vec::new();
    if kind_drawn(c) {
        sources.push(("surface.kind".into(), Origin::SurfaceKind));
    }
    let drawn_keys = key_sources(c, &mut sources);
    for (drawn, name, source, _) in cones(c) {
        if drawn {
            sources.push((name.into(), source));
        }
    }
    let swept = |key: Key| c.sweeps.iter().any(|s| s.key.key == key);
    let quiet = |p: &Param, key: Key| matches!(p, Param::Fixed(v) if *v == 0.0) && !swept(key);
    if !(quiet(&c.sensor.pixel_noise_px, Key::SensorPixelNoisePx)
        && quiet(&c.sensor.encoder_noise_rad, Key::SensorEncoderNoiseRad))
    {
        sources.push((NOISE.into(), Origin::Noise));
    }
    (sources, drawn_keys)
}

/// Pushes onto `sources` each key that is drawn (neither fixed nor swept), and each random
/// direction of a magnitude that is drawn, swept or not zero; per camera for the camera keys.
/// Returns the drawn keys.
fn key_sources(c: &Config, sources: &mut Vec<(String, Origin)>) -> Vec<Key> {
    let cameras = c.cameras.len().min(crate::scenario::MAX_CAMERAS);
    let mut drawn_keys = Vec::new();
    for key in Key::ALL {
        let Some(p) = key.param(c) else { continue };
        let of = if key.per_camera() { 0..cameras } else { 0..1 };
        let mut any_drawn = false;
        for i in of {
            let p = p.at(i);
            let swept = swept(c, key, i);
            let drawn = !p.is_fixed() && !swept;
            let zero = matches!(p, crate::keys::ParamRef::Real(Param::Fixed(v)) if *v == 0.0);
            let direction = has_direction(key) && (drawn || swept || !zero);
            any_drawn |= drawn;
            if !(drawn || direction) {
                continue;
            }
            let name = if key.per_camera() {
                per_camera_name(key, i)
            } else {
                key.name().into()
            };
            sources.push((name, Origin::Key(key, i)));
        }
        if any_drawn {
            drawn_keys.push(key);
        }
    }
    drawn_keys
}

/// Refuses inputs that are not independent: a drawn surface key that only some of the drawn
/// surface kinds have, and a cone while anything deciding its admissible beams is drawn.
fn check_independent(cfg: &LoadedConfig, drawn_keys: &[Key]) -> Result<(), ConfigError> {
    let c = &cfg.config;
    let kind_drawn = kind_drawn(c);
    let surface_keys = [
        Key::SurfaceDistance,
        Key::SurfaceRadius,
        Key::SurfaceAmplitude,
        Key::SurfaceWavelength,
    ];
    if kind_drawn && let Some(k) = drawn_keys.iter().find(|k| surface_keys.contains(k)) {
        return Err(cfg.error(
            DESIGN_KEY,
            format!(
                "a Saltelli design needs independent inputs, but `{}` applies only to some of the drawn `surface.kind`s; fix `surface.kind` or `{}`",
                k.name(),
                k.name()
            ),
        ));
    }
    for (drawn, _, _, which) in cones(c) {
        if !drawn {
            continue;
        }
        let on = drawn_keys
            .iter()
            .find(|k| cone_depends_on(**k))
            .map(|k| k.name())
            .or(kind_drawn.then_some("surface.kind"));
        if let Some(k) = on {
            return Err(cfg.error(
                DESIGN_KEY,
                format!(
                    "a Saltelli design needs independent inputs, but which {which} beams the cone admits depends on `{k}`, which is drawn too; fix `{k}` or give the {which} beam"
                ),
            ));
        }
    }
    Ok(())
}

/// The group (`[analysis] sobol_groups`) of each source, if it is in one. A member names a
/// source, or a per-camera key's sources all together; a source is in one group at most.
fn groups_of(
    cfg: &LoadedConfig,
    sources: &[(String, Origin)],
) -> Result<Vec<Option<usize>>, ConfigError> {
    let groups = &cfg.config.analysis.sobol_groups;
    let mut group_of: Vec<Option<usize>> = vec![None; sources.len()];
    for (g, (name, members)) in groups.iter().enumerate() {
        let at = format!("analysis.sobol_groups.{name}");
        if members.is_empty() {
            return Err(cfg.error(&at, "an empty group"));
        }
        for m in members {
            let matched = members_named(sources, m);
            if matched.is_empty() {
                let names: Vec<&str> = sources.iter().map(|(s, _)| s.as_str()).collect();
                return Err(cfg.error(
                    &at,
                    format!(
                        "`{m}` is no input of this design (its inputs: {})",
                        names.join(", ")
                    ),
                ));
            }
            for i in matched {
                if let Some(other) = group_of[i].filter(|o| *o != g) {
                    return Err(cfg.error(
                        &at,
                        format!(
                            "`{}` is in group `{}` already",
                            sources[i].0,
                            groups.get_index(other).expect("a group").0
                        ),
                    ));
                }
                group_of[i] = Some(g);
            }
        }
    }
    Ok(group_of)
}

/// The sources that the group member `m` names: the source `m`, or those of the per-camera
/// key `m` (`m[0]`, `m[1]`, …).
fn members_named(sources: &[(String, Origin)], m: &str) -> Vec<usize> {
    sources
        .iter()
        .enumerate()
        .filter(|(_, (s, _))| s == m || s.strip_prefix(m).is_some_and(|r| r.starts_with('[')))
        .map(|(i, _)| i)
        .collect()
}

/// The design's inputs, in the order of their first source (a group's name for a group, the
/// source's own otherwise), and the sampler's map from each source to its input.
fn inputs_of(
    groups: &IndexMap<String, Vec<String>>,
    sources: &[(String, Origin)],
    group_of: &[Option<usize>],
) -> (Vec<Input>, InputMap) {
    let mut inputs: Vec<Input> = Vec::new();
    let mut input_of_group: Vec<Option<usize>> = vec![None; groups.len()];
    let mut map = InputMap::default();
    for (i, (name, source)) in sources.iter().enumerate() {
        let k = match group_of[i] {
            Some(g) => *input_of_group[g].get_or_insert_with(|| {
                let name = groups.get_index(g).expect("a group").0.clone();
                inputs.push(Input {
                    label: name.clone(),
                    name,
                    members: Vec::new(),
                });
                inputs.len() - 1
            }),
            None => {
                inputs.push(Input {
                    name: name.clone(),
                    label: input_label(name),
                    members: Vec::new(),
                });
                inputs.len() - 1
            }
        };
        inputs[k].members.push(name.clone());
        let id = u8::try_from(k).ok();
        match source {
            Origin::Key(key, cam) => map.keys[*key as usize][*cam] = id,
            Origin::SurfaceKind => map.surface_kind = id,
            Origin::Start => map.start = id,
            Origin::Anchor => map.anchor = id,
            Origin::Noise => map.noise = id,
        }
    }
    (inputs, map)
}

/// Refuses a design of no input, of more inputs than a run's bits, or of more runs per point
/// (`base` base samples of `inputs` + 2 runs) than a table holds.
fn check_inputs(cfg: &LoadedConfig, base: u32, inputs: usize) -> Result<(), ConfigError> {
    if inputs == 0 {
        return Err(cfg.error(
            DESIGN_KEY,
            "a Saltelli design needs at least one drawn input; this config draws nothing",
        ));
    }
    if inputs > MAX_INPUTS {
        return Err(cfg.error(
            DESIGN_KEY,
            format!(
                "{inputs} inputs; a Saltelli design takes at most {MAX_INPUTS} (join some with `[analysis] sobol_groups`)"
            ),
        ));
    }
    let runs = u64::from(base) * (inputs as u64 + 2);
    if runs > u64::from(u32::MAX) || 2 * u64::from(base) > u64::from(u32::MAX) {
        return Err(cfg.error(
            "campaign.trials",
            format!(
                "{base} base samples make {runs} runs per point with {inputs} inputs, more than a table holds"
            ),
        ));
    }
    Ok(())
}

impl Design {
    /// The design of `cfg` with `base` base samples, or why it cannot be one.
    pub fn new(cfg: &LoadedConfig, base: u32) -> Result<Design, ConfigError> {
        let c = &cfg.config;
        let (sources, drawn_keys) = sources(c);
        check_independent(cfg, &drawn_keys)?;
        let group_of = groups_of(cfg, &sources)?;
        let (inputs, map) = inputs_of(&c.analysis.sobol_groups, &sources, &group_of);
        check_inputs(cfg, base, inputs.len())?;
        let resamples = c.analysis.sobol_resamples;
        if resamples < MIN_RESAMPLES {
            return Err(cfg.error(
                "analysis.sobol_resamples",
                format!("at least {MIN_RESAMPLES}, got {resamples}"),
            ));
        }
        Ok(Design {
            base,
            inputs,
            map,
            resamples,
        })
    }

    /// Runs per base sample: d + 2.
    pub fn step(&self) -> u32 {
        self.inputs.len() as u32 + 2
    }

    /// Runs per point: N (d + 2).
    pub fn runs(&self) -> u32 {
        self.base * self.step()
    }

    /// Where run `t`'s draws come from: A is trial 2j of the seed, B trial 2j + 1.
    pub fn mix(&self, seed: u64, t: u32) -> Mix {
        let (j, m) = (t / self.step(), t % self.step());
        let d = self.inputs.len() as u32;
        Mix {
            a: NoiseKey { seed, trial: 2 * j },
            b: NoiseKey {
                seed,
                trial: 2 * j + 1,
            },
            from_b: match m {
                0 => 0,
                m if m == d + 1 => u64::MAX >> (64 - d),
                m => 1 << (m - 1),
            },
        }
    }

    /// What run `t` is, in words: `A`, `B` or `AB[input]`, of base sample j.
    pub fn describe(&self, t: u32) -> String {
        let (j, m) = (t / self.step(), t % self.step());
        let d = self.inputs.len() as u32;
        match m {
            0 => format!("A of base sample {j}"),
            m if m == d + 1 => format!("B of base sample {j}"),
            m => format!(
                "AB of base sample {j} with `{}` from B",
                self.inputs[(m - 1) as usize].name
            ),
        }
    }
}

impl Design {
    pub fn summary(&self) -> SobolDesign {
        SobolDesign {
            base_samples: self.base,
            runs_per_point: self.runs(),
            inputs: self.inputs.clone(),
            resamples: self.resamples,
            estimators: "first order: Saltelli 2010; total: Jansen 1999; outputs centred by their mean over all runs (as SALib); 95 % bootstrap percentile intervals over the base samples".into(),
        }
    }
}

/// The indices of one output `y` (every run of point `p`, in table order): analysis `k` of the
/// point (1, 2 the first law's success and settle time, …, then the pairs' differences), whose
/// bootstrap key is the seed, the point and `k`. The adaptive rule uses it too, so the
/// intervals it stops on are the summary's.
pub fn analyze_output(y: &[f64], design: &Design, seed: u64, p: u32, k: u64) -> Output {
    let d = design.inputs.len();
    let key = seed ^ (u64::from(p) << 40) ^ (k << 20) ^ 0x50b0_1000_0000_0000;
    let varied = y
        .chunks(d + 2)
        .filter(|runs| runs.iter().any(|v| *v != runs[0]))
        .count() as u64;
    match sobol_indices(y, d, design.resamples, key) {
        Ok(indices) => Output {
            undefined: None,
            varied,
            indices: indices
                .into_iter()
                .zip(&design.inputs)
                .map(|(index, input)| Entry {
                    input: input.name.clone(),
                    index,
                })
                .collect(),
        },
        Err(u) => Output {
            undefined: Some(u),
            varied,
            indices: Vec::new(),
        },
    }
}

/// The outputs of one law's runs: success (0/1) and the settle time, a run that did not settle
/// counting as its horizon (`horizon(t)`, run t's, in s).
pub fn outputs_of(
    failure: &[Failure],
    settle: &[f64],
    horizon: impl Fn(usize) -> f64,
) -> [Vec<f64>; 2] {
    let success = failure
        .iter()
        .map(|f| f64::from(u8::from(*f == Failure::None)))
        .collect();
    let settle = failure
        .iter()
        .zip(settle)
        .enumerate()
        .map(|(t, (f, s))| {
            if *f == Failure::None && s.is_finite() {
                *s
            } else {
                horizon(t)
            }
        })
        .collect();
    [success, settle]
}

/// The indices at point `p` from the whole table (every run), for `laws` in the table's order.
pub fn point(
    source: &mut dyn Source,
    p: u32,
    design: &Design,
    horizon: &Horizon,
    seed: u64,
) -> anyhow::Result<PointSobol> {
    let schema = source.schema().clone();
    let laws = schema.controllers.clone();
    let block = source.read(
        p,
        &Want {
            outcomes: true,
            metrics: vec![Metric::SettleTimeS],
            ..Default::default()
        },
    )?;
    anyhow::ensure!(
        block.len == design.runs() as usize,
        "point {p}: {} runs in the table, the design has {}",
        block.len,
        design.runs()
    );
    let horizons = TrialHorizons::read(source, p, horizon)?;
    let settle_at = schema
        .metrics()
        .iter()
        .position(|m| *m == Metric::SettleTimeS)
        .expect("a settle-time column");
    let outputs: Vec<[Vec<f64>; 2]> = block
        .outcomes
        .iter()
        .map(|o| outputs_of(&o.failure, &o.metrics[settle_at], |t| horizons.of(t).1))
        .collect();
    let analyze = |y: &[f64], k: u64| analyze_output(y, design, seed, p, k);
    let mut k = 0u64;
    let mut next = || {
        k += 1;
        k
    };
    let mut controllers = IndexMap::new();
    for (c, law) in laws.iter().enumerate() {
        controllers.insert(
            *law,
            Outputs {
                success: analyze(&outputs[c][0], next()),
                settle_time_s: analyze(&outputs[c][1], next()),
            },
        );
    }
    let mut differences = Vec::new();
    for a in 0..laws.len() {
        for b in a + 1..laws.len() {
            let diff = |o: usize| -> Vec<f64> {
                outputs[a][o]
                    .iter()
                    .zip(&outputs[b][o])
                    .map(|(x, y)| x - y)
                    .collect()
            };
            differences.push(PairOutputs {
                a: laws[a],
                b: laws[b],
                outputs: Outputs {
                    success: analyze(&diff(0), next()),
                    settle_time_s: analyze(&diff(1), next()),
                },
            });
        }
    }
    Ok(PointSobol {
        controllers,
        differences,
    })
}
