//! What a campaign will run, checked before any trial: its identity (name, seed, trials,
//! backend), its sweep grid, and the ranges every distribution and sweep value can take.

use super::progress::Watch;
use crate::config::{Backend, Config, ConfigError, LoadedConfig};
use crate::keys::{Domain, Key, SweepKey};
use crate::model::Law;
use crate::resolve;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A numeric key of the config that a distribution or a sweep may set.
#[derive(Clone, Debug)]
pub struct NumericKey {
    pub key: &'static str,
    pub id: Key,
    pub domain: Domain,
    /// The smallest interval holding every value the config can give it.
    pub support: (f64, f64),
    /// Given as a plain number (so not drawn, and not recorded unless swept).
    pub fixed: bool,
}

/// Every numeric key present in the config, with its domain, in the registry's order.
pub fn numeric_keys(c: &Config) -> Vec<NumericKey> {
    Key::ALL
        .into_iter()
        .filter_map(|k| {
            let p = k.param(c)?;
            Some(NumericKey {
                key: k.name(),
                id: k,
                domain: k.domain(),
                support: p.support(),
                fixed: p.is_fixed(),
            })
        })
        .collect()
}

pub use super::horizon::{Horizon, Point, Setting};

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
    /// The shard this run is, if it is one.
    pub shard: Option<Shard>,
    /// Trials per row group of the Parquet table.
    pub row_group_trials: usize,
    /// How the margins are computed (`[analysis]`).
    pub analysis: crate::config::settings::Settings,
    /// `[analysis] memory_mb`: the statistics' sorts' budget.
    pub memory_mb: f64,
    /// `--quiet`: no progress bars.
    pub quiet: bool,
    /// A front end's view of the run, and its way to stop it (see [`Watch`]).
    pub watch: Option<Arc<Watch>>,
    /// Per point, the tolerance and horizon (the slow/stalled split of `not_converged`).
    pub horizons: Vec<Horizon>,
    /// A Saltelli design (`[campaign] design = "saltelli"`): then `trials` is its runs per
    /// point, N (d + 2), and the design's `base` is the config's `trials`.
    pub design: Option<super::sobol::Design>,
    /// An adaptive campaign's rule (`[campaign] until`): then `trials` is `max_trials` until
    /// the campaign has run, and the final plan's `stopped` says what it did.
    pub until: Option<crate::config::settings::Until>,
    pub stopped: Option<crate::schema::summary::stopping::Stopped>,
    /// The trials a round of an adaptive campaign runs at every point (internal).
    pub window: Option<std::ops::Range<u32>>,
}

impl Plan {
    /// The trial runs this run makes: its trials at every point, for every controller.
    pub fn runs(&self) -> u64 {
        self.trial_range().len() as u64 * self.points.len() as u64 * self.controllers.len() as u64
    }

    /// The trials per controller and point that the statistics are computed from: every trial,
    /// or a Saltelli design's A runs (one per base sample).
    pub fn statistic_trials(&self) -> u32 {
        self.design.as_ref().map_or(self.trials, |d| d.base)
    }

    /// The trials this run runs at every point: all of them, or its shard's.
    pub fn trial_range(&self) -> std::ops::Range<u32> {
        if let Some(w) = &self.window {
            return w.clone();
        }
        self.shard.map_or(0..self.trials, |s| s.range(self.trials))
    }
}

/// MCAP channel ids are 16 bits: one channel per recorded (point, trial, controller).
pub const MAX_RECORDED: u64 = u16::MAX as u64;

/// Where a campaign's report goes without `--out`: `runs/<name>`, under the working directory.
/// Not `reports/`, where the repository keeps its committed reports, so that a default run
/// never rewrites them.
pub const DEFAULT_OUT_ROOT: &str = "runs";

/// Command-line values that override the config's `[campaign]`.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    pub out: Option<PathBuf>,
    pub trials: Option<u32>,
    /// Overrides `campaign.record` (`--record`).
    pub record: Option<u32>,
    pub seed: Option<u64>,
    pub backend: Option<Backend>,
    pub table: Option<crate::table::Format>,
    /// Run one shard of the campaign (`--shard I/N`).
    pub shard: Option<Shard>,
    /// Continue the run that the output directory holds (`--resume`), if any.
    pub resume: bool,
    /// Replace a report of another campaign in the output directory (`--force`).
    pub force: bool,
    /// A front end's view of the run, and its way to stop it (the Python package's progress
    /// and Ctrl-C): no part of the campaign's identity.
    pub watch: Option<Arc<Watch>>,
}

/// Shard `index` of `count`: trials `[⌊index·T/count⌋, ⌊(index+1)·T/count⌋)` of every sweep
/// point, T the trials per point. Shards are independent; `laservs merge` joins them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    pub index: u32,
    pub count: u32,
}

impl Shard {
    /// The trials of this shard at every point of a campaign of `trials` per point.
    pub fn range(&self, trials: u32) -> std::ops::Range<u32> {
        let at = |i: u32| (u64::from(i) * u64::from(trials) / u64::from(self.count)) as u32;
        at(self.index)..at(self.index + 1)
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    /// `I/N`, with `0 <= I < N`.
    fn from_str(s: &str) -> Result<Shard, String> {
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| format!("`{s}`: a shard is I/N, e.g. 0/4"))?;
        let parse = |x: &str| {
            x.trim()
                .parse::<u32>()
                .map_err(|_| format!("`{s}`: `{x}` is not a whole number"))
        };
        let (index, count) = (parse(i)?, parse(n)?);
        if count == 0 || index >= count {
            return Err(format!("`{s}`: I/N needs 0 <= I < N"));
        }
        Ok(Shard { index, count })
    }
}

/// What every command checks of a config before any trial (`run`, `check`, `replay` through
/// [`plan`], `simulate` directly): the controllers, every distribution's support against its
/// key's domain, the sweep keys and values. Returns the controllers and the sweep grid.
pub fn validate(cfg: &LoadedConfig) -> Result<(Vec<Law>, Vec<Point>), ConfigError> {
    let c = &cfg.config;
    let controllers = resolve::controllers(cfg)?;
    let keys = numeric_keys(c);
    for k in &keys {
        let (lo, hi) = k.support;
        if !k.domain.holds(k.support) {
            let domain = k.domain.describe();
            let message = if lo == hi {
                // A constant (or a distribution of one value): said as the value it is.
                format!("is {lo}, outside {domain}")
            } else {
                format!(
                    "can take values in [{lo}, {hi}], outside {domain}; clamp the distribution or choose another"
                )
            };
            return Err(cfg.error(k.key, message));
        }
    }
    check_per_camera_lists(cfg)?;
    let mut points: Vec<Point> = vec![Vec::new()];
    for (i, sweep) in c.sweeps.iter().enumerate() {
        let at = format!("sweep[{i}].key");
        let Some(k) = keys.iter().find(|k| k.id == sweep.key.key) else {
            return Err(cfg.error(
                &at,
                format!("`{}` is not a numeric key of this config", sweep.key),
            ));
        };
        check_camera_index(cfg, &at, sweep.key)?;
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
                    q.push((sweep.key, *v));
                    q
                })
            })
            .collect();
    }
    Ok((controllers, points))
}

/// A sweep of one camera's value (`KEY[i]`) needs a per-camera key and a camera `i`; the
/// whole key and its per-camera parts are not swept together.
fn check_camera_index(cfg: &LoadedConfig, at: &str, key: SweepKey) -> Result<(), ConfigError> {
    let Some(i) = key.camera else {
        return Ok(());
    };
    let cameras = cfg.config.cameras.len();
    if !key.key.per_camera() {
        return Err(cfg.error(
            at,
            format!(
                "`{}` is one value for the rig, not one per camera: sweep `{}`",
                key,
                key.key.name()
            ),
        ));
    }
    if i >= cameras {
        return Err(cfg.error(
            at,
            format!("`{key}` names camera {i}, but the rig has {cameras} (numbered from 0)"),
        ));
    }
    let overlaps = |s: &crate::config::SweepConfig| {
        s.key.key == key.key && s.key != key && s.key.camera.is_none_or(|j| j == i)
    };
    if let Some(other) = cfg.config.sweeps.iter().find(|s| overlaps(s)) {
        return Err(cfg.error(
            at,
            format!("`{key}` and `{}` both set camera {i}'s value", other.key),
        ));
    }
    Ok(())
}

/// A per-camera key given as a list has one value per camera of the rig.
fn check_per_camera_lists(cfg: &LoadedConfig) -> Result<(), ConfigError> {
    let cameras = cfg.config.cameras.len();
    for key in Key::ALL.into_iter().filter(|k| k.per_camera()) {
        if let Some(crate::keys::ParamRef::PerCamera(crate::param::PerCamera::Each(v))) =
            key.param(&cfg.config)
            && v.len() != cameras
        {
            return Err(cfg.error(
                key.name(),
                format!(
                    "gives {} values, one per camera, but the rig has {cameras} camera{}",
                    v.len(),
                    if cameras == 1 { "" } else { "s" }
                ),
            ));
        }
    }
    Ok(())
}

/// `tune_gain`: a valid grid, on a campaign of fixed trials run whole.
fn check_tune(
    cfg: &LoadedConfig,
    over: &Overrides,
    t: &crate::config::settings::TuneGain,
    designed: bool,
) -> Result<(), ConfigError> {
    let key = "campaign.tune_gain";
    let [lo, hi] = t.range;
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        let m = format!("range = [{lo}, {hi}] must be two positive gains, the smaller first");
        return Err(cfg.error(key, m));
    }
    if !(2..=200).contains(&t.points) {
        let m = format!("points = {} must be 2 to 200", t.points);
        return Err(cfg.error(key, m));
    }
    if designed {
        return Err(cfg.error(
            key,
            "tunes a campaign of fixed trials: not with `design = \"saltelli\"` or `until`",
        ));
    }
    if over.shard.is_some() {
        return Err(cfg.error(key, "runs whole campaigns: run it without --shard"));
    }
    Ok(())
}

/// The most trials per level of `[rare]`: a level's inputs are held in memory.
const MAX_PER_LEVEL: u32 = 10_000_000;

/// `[rare]`: settings the estimators can work with.
fn check_rare(cfg: &LoadedConfig, r: &crate::config::settings::Rare) -> Result<(), ConfigError> {
    let bad = |key: &str, m: String| Err(cfg.error(&format!("rare.{key}"), m));
    if !(r.p0 > 0.0 && r.p0 <= 0.5) {
        return bad("p0", format!("= {} must be in (0, 0.5]", r.p0));
    }
    if r.per_level < 100 || (r.p0 * f64::from(r.per_level)) < 10.0 || r.per_level > MAX_PER_LEVEL {
        let m = format!(
            "= {} must be 100 to {MAX_PER_LEVEL} (a level's trials are held in memory), and p0 × per_level at least 10 (the chains of a level)",
            r.per_level
        );
        return bad("per_level", m);
    }
    if !(r.target_cov > 0.0 && r.target_cov.is_finite()) {
        return bad("target_cov", format!("= {} must be positive", r.target_cov));
    }
    if !(1..=50).contains(&r.max_levels) {
        return bad("max_levels", format!("= {} must be 1 to 50", r.max_levels));
    }
    if r.max_trials < u64::from(r.per_level) {
        let m = format!("= {} must be at least per_level", r.max_trials);
        return bad("max_trials", m);
    }
    Ok(())
}

/// Builds the plan: [`validate`], then the campaign's identity, sample size and outputs.
pub fn plan(cfg: &LoadedConfig, config_path: &Path, over: &Overrides) -> Result<Plan, ConfigError> {
    let (controllers, points) = validate(cfg)?;
    let campaign = cfg.config.campaign.as_ref();
    let name = name_of(cfg, config_path)?;
    let (trials, row_group_trials) = sample_size(cfg, over)?;
    let analysis = analysis_of(cfg)?;
    // A Saltelli design runs N (d + 2) trials per point for its N base samples.
    let design = match campaign.map(|c| c.design).unwrap_or_default() {
        crate::config::DesignKind::Fixed => None,
        crate::config::DesignKind::Saltelli => Some(super::sobol::Design::new(cfg, trials)?),
    };
    let until = campaign.and_then(|c| c.until);
    if let Some(u) = until {
        check_until(cfg, over, u, design.as_ref())?;
    }
    if let Some(t) = campaign.and_then(|c| c.tune_gain) {
        check_tune(cfg, over, &t, design.is_some() || until.is_some())?;
    }
    if let Some(r) = &cfg.config.rare {
        check_rare(cfg, r)?;
    }
    // An adaptive campaign is planned at its largest; its blocks are the row groups.
    let design = match (design, until) {
        (Some(_), Some(u)) => Some(super::sobol::Design::new(cfg, u.max_trials)?),
        (d, _) => d,
    };
    let trials = until.map_or(trials, |u| u.max_trials);
    let step = design.as_ref().map_or(1, |d| d.step());
    let row_group_trials = until.map_or(row_group_trials, |u| (u.block * step) as usize);
    let record = record_of(cfg, over, trials, controllers.len(), points.len())?;
    let trials = design.as_ref().map_or(trials, |d| d.runs());
    let horizons = points.iter().map(|p| Horizon::at(cfg, p)).collect();
    Ok(Plan {
        out_dir: over
            .out
            .clone()
            .unwrap_or_else(|| Path::new(DEFAULT_OUT_ROOT).join(&name)),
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
        shard: over.shard,
        row_group_trials,
        analysis,
        memory_mb: cfg.config.analysis.memory_mb,
        quiet: false,
        watch: over.watch.clone(),
        horizons,
        design,
        until,
        stopped: None,
        window: None,
    })
}

/// The campaign's name (`campaign.name`, or the config file's stem), which names its
/// directory under [`DEFAULT_OUT_ROOT`].
fn name_of(cfg: &LoadedConfig, config_path: &Path) -> Result<String, ConfigError> {
    let campaign = cfg.config.campaign.as_ref();
    let name = campaign.and_then(|c| c.name.clone()).unwrap_or_else(|| {
        config_path
            .file_stem()
            .map_or("campaign".into(), |s| s.to_string_lossy().into_owned())
    });
    if name.is_empty() || name.contains(['/', '\\']) || name == "." || name == ".." {
        return Err(cfg.error("campaign.name", format!("`{name}` is not a directory name")));
    }
    Ok(name)
}

/// The trials per point (`--trials` or `campaign.trials`) and per row group of the Parquet
/// table, as the config gives them.
fn sample_size(cfg: &LoadedConfig, over: &Overrides) -> Result<(u32, usize), ConfigError> {
    let campaign = cfg.config.campaign.as_ref();
    let trials = over.trials.or(campaign.map(|c| c.trials)).unwrap_or(1);
    if trials == 0 {
        return Err(cfg.error("campaign.trials", "must be at least 1"));
    }
    let row_group_trials = campaign
        .and_then(|c| c.row_group_trials)
        .map_or(crate::table::parquet::ROW_GROUP_TRIALS, |n| n as usize);
    if row_group_trials == 0 {
        return Err(cfg.error("campaign.row_group_trials", "must be at least 1"));
    }
    Ok((trials, row_group_trials))
}

/// How the margins are computed, from `[analysis]`.
fn analysis_of(cfg: &LoadedConfig) -> Result<crate::config::settings::Settings, ConfigError> {
    let a = &cfg.config.analysis;
    if !(a.margin_level > 0.0 && a.margin_level < 1.0) {
        return Err(cfg.error(
            "analysis.margin_level",
            format!("must be in (0, 1), got {}", a.margin_level),
        ));
    }
    if !(a.memory_mb > 0.0 && a.memory_mb.is_finite()) {
        return Err(cfg.error(
            "analysis.memory_mb",
            format!("must be a positive number of MB, got {}", a.memory_mb),
        ));
    }
    if !(a.margin_confidence > 0.5 && a.margin_confidence < 1.0) {
        return Err(cfg.error(
            "analysis.margin_confidence",
            format!("must be in (0.5, 1), got {}", a.margin_confidence),
        ));
    }
    Ok(crate::config::settings::Settings {
        level: a.margin_level,
        confidence: a.margin_confidence,
        scale: a.margin_scale,
        drawn_fits: a.drawn_fits,
    })
}

/// Checks an adaptive campaign's rule `u` (with the Saltelli `design` it stops on, if any):
/// the rule itself, the overrides it cannot take, and its blocks as the table's row groups.
fn check_until(
    cfg: &LoadedConfig,
    over: &Overrides,
    u: crate::config::settings::Until,
    design: Option<&super::sobol::Design>,
) -> Result<(), ConfigError> {
    let refuse = |why: String| cfg.error("campaign.until", why);
    until_rule(u, design.is_some()).map_err(refuse)?;
    until_overrides(over).map_err(refuse)?;
    let step = design.map_or(1, |d| d.step());
    let rows = u
        .block
        .checked_mul(step)
        .filter(|_| u.max_trials.checked_mul(step).is_some());
    let Some(rows) = rows else {
        return Err(refuse(format!(
            "{} base samples of {step} runs are more than a table holds",
            u.max_trials
        )));
    };
    if cfg
        .config
        .campaign
        .as_ref()
        .and_then(|c| c.row_group_trials)
        .is_some_and(|r| r != rows)
    {
        return Err(cfg.error(
            "campaign.row_group_trials",
            format!("an adaptive campaign's row groups are its blocks ({rows} trials)"),
        ));
    }
    Ok(())
}

/// Why the rule `u` is not one (`saltelli`: the campaign has a Saltelli design): one rule, in
/// its range, and `1 <= block <= max_trials`.
fn until_rule(u: crate::config::settings::Until, saltelli: bool) -> Result<(), String> {
    match (u.success_ci_halfwidth, u.sobol_ci_width) {
        (Some(h), None) if !(h > 0.0 && h < 0.5) => {
            return Err(format!("success_ci_halfwidth must be in (0, 0.5), got {h}"));
        }
        (None, Some(w)) if !(w > 0.0) => {
            return Err(format!("sobol_ci_width must be positive, got {w}"));
        }
        (None, Some(_)) if !saltelli => {
            return Err(
                "sobol_ci_width needs a Saltelli design (campaign.design = \"saltelli\")".into(),
            );
        }
        (Some(_), None) | (None, Some(_)) => {}
        _ => return Err("needs one rule: success_ci_halfwidth or sobol_ci_width".into()),
    }
    if u.block == 0 || u.max_trials < u.block {
        return Err(format!(
            "needs 1 <= block <= max_trials, got block = {} and max_trials = {}",
            u.block, u.max_trials
        ));
    }
    Ok(())
}

/// Why an adaptive campaign cannot be run with `over`: it sets its own trials, and stops on
/// every point's counts.
fn until_overrides(over: &Overrides) -> Result<(), String> {
    if over.trials.is_some() {
        return Err("sets the number of trials; --trials would contradict it".into());
    }
    if over.shard.is_some() {
        return Err("stops on every point's counts, which no shard has: run it whole".into());
    }
    if over.resume {
        return Err("cannot be resumed yet: run it again".into());
    }
    Ok(())
}

/// The trials recorded at each point (`--record` or `campaign.record`, at most `trials`),
/// checked against the topics of one MCAP file.
fn record_of(
    cfg: &LoadedConfig,
    over: &Overrides,
    trials: u32,
    controllers: usize,
    points: usize,
) -> Result<u32, ConfigError> {
    let campaign = cfg.config.campaign.as_ref();
    let record = over
        .record
        .or(campaign.map(|c| c.record))
        .unwrap_or(0)
        .min(trials);
    // The first `record` trials and the worst trial, per point and controller.
    let recorded = (u64::from(record) + 1) * controllers as u64 * points as u64;
    if recorded > MAX_RECORDED {
        return Err(cfg.error(
            "campaign.record",
            format!(
                "{recorded} recorded trials (with the worst of each controller and point) exceed the {MAX_RECORDED} topics of one MCAP file"
            ),
        ));
    }
    Ok(record)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::TEST_RIG;

    fn plan_of(extra: &str) -> Result<Plan, ConfigError> {
        let cfg = LoadedConfig::parse(&format!("{TEST_RIG}{extra}")).unwrap();
        plan(&cfg, Path::new("t.toml"), &Overrides::default())
    }

    /// A normal is accepted when mean ± z_max·std (z_max = 8.652) stays in the key's domain.
    /// Shards tile the trials: consecutive, disjoint, every trial once, sizes within one.
    #[test]
    fn shards_tile_the_trials() {
        for (trials, count) in [(10, 3), (7, 7), (5, 7), (100_000, 8), (u32::MAX, 3)] {
            let ranges: Vec<_> = (0..count)
                .map(|index| Shard { index, count }.range(trials))
                .collect();
            assert_eq!(ranges[0].start, 0);
            assert_eq!(ranges[count as usize - 1].end, trials);
            for w in ranges.windows(2) {
                assert_eq!(w[0].end, w[1].start);
            }
            let (lo, hi) = ranges.iter().fold((u32::MAX, 0), |(lo, hi), r| {
                (lo.min(r.len() as u32), hi.max(r.len() as u32))
            });
            assert!(hi - lo <= 1, "{trials} / {count}: {ranges:?}");
        }
        // By hand: 10 trials in 3 shards are 0..3, 3..6, 6..10.
        assert_eq!(Shard { index: 1, count: 3 }.range(10), 3..6);
        assert_eq!(
            "2/3".parse::<Shard>().unwrap(),
            Shard { index: 2, count: 3 }
        );
        for bad in ["3/3", "1/0", "1", "a/2", "-1/2"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }

    #[test]
    fn a_normal_is_held_to_the_tails_the_generator_can_draw() {
        // focal_scale's domain is (-1, inf): 0.05 × 8.652 = 0.43, 0.1 × 8.652 = 0.87.
        for std in [0.05, 0.1] {
            let extra = format!("[perturb]\nfocal_scale = {{ normal = {{ std = {std} }} }}\n");
            assert!(plan_of(&extra).is_ok(), "std {std}");
        }
        // 0.12 × 8.652 = 1.04 reaches -1; so does the mean moved down.
        for (mean, std) in [(0.0, 0.12), (-0.6, 0.05)] {
            let extra = format!(
                "[perturb]\nfocal_scale = {{ normal = {{ mean = {mean}, std = {std} }} }}\n"
            );
            let e = plan_of(&extra).unwrap_err();
            assert_eq!(e.key, "perturb.focal_scale", "{e}");
        }
        // A positive key (sim.gain, (0, inf)) takes a normal far enough from 0.
        assert!(plan_of("[sim]\ngain = { normal = { mean = 10, std = 1 } }\n").is_ok());
        assert!(plan_of("[sim]\ngain = { normal = { mean = 10, std = 1.2 } }\n").is_err());
    }
}
