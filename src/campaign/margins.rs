//! Robustness margins: for each law and key, the key's value at which the fitted success rate
//! falls to `[analysis] margin_level` (an error key: the largest tolerable error) or rises to it
//! (a resource: the smallest sufficient one), with a one-sided bound at `margin_confidence` on
//! the conservative side. The a90/95 of probability-of-detection studies (MIL-HDBK-1823A), with
//! Fieller's bound instead of the delta method (`stats/glm.rs`).
//!
//! - A **swept** key is fitted over the sweep's points, one group per point, pooled over every
//!   other draw. With common random numbers trial i has the same draws at every point, so the
//!   covariance is cluster-robust by trial, from the joint success counts of every pair of
//!   points ([`Bits`]). The goodness of fit is the grouped deviance.
//! - A **drawn** key is fitted at each point on its own draws, one observation per trial, with
//!   the model-based covariance (each trial once). Goodness of fit: Hosmer–Lemeshow (10 bins).
//!
//! The predictor is the key's magnitude |x| for an error (a scale error of −0.1 is as large as
//! one of +0.1; perturbation magnitudes are non-negative anyway), its value otherwise, and its
//! logarithm with `margin_scale = "log"` (values ≤ 0 left out and counted). Both links are
//! fitted; `better` names the one with the smaller deviance (same number of parameters).

pub use crate::config::settings::{Scale, Settings};
use crate::keys::{Direction, Key};
use crate::model::Law;
pub use crate::schema::summary::margins::{
    Covariance, FitTest, KeyMargins, LinkFit, Margin, Margins,
};
use crate::stats::Group;
use crate::stats::{
    self, GoodnessOfFit, Grouped, Link, Mat2, Observations, ScanError, Shape, Side, Undefined,
};
use crate::table::spill::{Keyed, Pair, Spill, SpillSorter, Tape};
use indexmap::IndexMap;
use rayon::prelude::*;

/// The predictor of a key's value, or `None` when the value is left out.
fn predictor(direction: Direction, scale: Scale, v: f64) -> Option<f64> {
    let x = if direction == Direction::Error {
        v.abs()
    } else {
        v
    };
    match scale {
        _ if x.is_nan() => None,
        Scale::Linear => Some(x),
        Scale::Log => (x > 0.0).then(|| x.ln()),
    }
}

fn predictor_name(direction: Direction, scale: Scale) -> String {
    let x = if direction == Direction::Error {
        "|x|"
    } else {
        "x"
    };
    match scale {
        Scale::Linear => x.into(),
        Scale::Log => format!("ln {x}"),
    }
}

/// The range of the values (magnitudes, for an error) that entered a fit.
fn units_range(direction: Direction, values: impl Iterator<Item = f64>) -> Option<[f64; 2]> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values {
        let v = if direction == Direction::Error {
            v.abs()
        } else {
            v
        };
        lo = lo.min(v);
        hi = hi.max(v);
    }
    (lo <= hi).then_some([lo, hi])
}

/// The key's units of a predictor value.
fn to_units(scale: Scale, x: f64) -> f64 {
    match scale {
        Scale::Linear => x,
        Scale::Log => x.exp(),
    }
}

/// The margin from grouped data (x the predictor; `range` that of the key's values that
/// entered, in its units), with the covariance and goodness of fit the caller's design gives.
fn margin(
    settings: &Settings,
    direction: Direction,
    data: &dyn Observations,
    range: Option<[f64; 2]>,
    excluded: u64,
    covariance: &dyn Fn(&stats::Fit) -> Mat2,
    fit_test: &dyn Fn(&stats::Fit) -> Result<Option<GoodnessOfFit>, ScanError>,
) -> Result<Margin, ScanError> {
    let shape = Shape::of(data)?;
    let mut out = Margin {
        n: shape.trials as u64,
        successes: shape.successes as u64,
        excluded,
        range,
        margin: None,
        bound: None,
        undefined: shape.degenerate(),
        better: None,
        logit: None,
        probit: None,
    };
    if out.undefined.is_some() {
        return Ok(out);
    }
    let side = match direction {
        Direction::Error => Some(Side::Falling),
        Direction::Resource => Some(Side::Rising),
        Direction::Setting => None,
    };
    let observed = shape.range.expect("not degenerate");
    for link in Link::ALL {
        let Some(f) = stats::fit_observations(link, data)? else {
            continue;
        };
        let cov = covariance(&f);
        let crossing = match side {
            None => Err(Undefined::NoDirection),
            Some(side) => stats::crossing(
                link,
                f.beta,
                cov,
                settings.level,
                settings.confidence,
                side,
                observed,
            ),
        };
        let fitted = LinkFit {
            coefficients: f.beta,
            covariance: cov,
            deviance: f.deviance,
            iterations: f.iterations,
            goodness_of_fit: fit_test(&f)?,
            margin: crossing.ok().map(|c| to_units(settings.scale, c.x)),
            bound: crossing.ok().map(|c| to_units(settings.scale, c.bound)),
            undefined: crossing.err(),
        };
        match link {
            Link::Logit => out.logit = Some(fitted),
            Link::Probit => out.probit = Some(fitted),
        }
    }
    let better = match (&out.logit, &out.probit) {
        (Some(l), Some(p)) => Some(if p.deviance < l.deviance {
            Link::Probit
        } else {
            Link::Logit
        }),
        (Some(_), None) => Some(Link::Logit),
        (None, Some(_)) => Some(Link::Probit),
        (None, None) => None,
    };
    out.better = better;
    match better.and_then(|b| out.fit(b).cloned()) {
        Some(f) => {
            out.margin = f.margin;
            out.bound = f.bound;
            out.undefined = f.undefined;
        }
        None => out.undefined = Some(Undefined::NotConverged),
    }
    Ok(out)
}

impl Margin {
    pub fn fit(&self, link: Link) -> Option<&LinkFit> {
        match link {
            Link::Logit => self.logit.as_ref(),
            Link::Probit => self.probit.as_ref(),
        }
    }
}

/// The registry key of a draw column (`perturb.camera_rotation_deg[1]` → its key), if any.
pub(crate) fn key_of_column(column: &str) -> Option<Key> {
    let base = column
        .strip_suffix(']')
        .and_then(|c| c.rsplit_once('['))
        .map_or(column, |(base, _)| base);
    Key::from_name(base)
}

/// A drawn key's column at one point, taken trial by trial for its margins: each defined
/// predictor with the trial's successes (bit c for law c), sorted in bounded memory.
pub struct DrawnColumn {
    direction: Direction,
    scale: Scale,
    sorter: SpillSorter<Keyed<1>>,
    excluded: u64,
    /// The range of the values that entered, in the key's units (magnitudes for an error).
    units: (f64, f64),
    first: Option<f64>,
    varies: bool,
}

impl DrawnColumn {
    /// The column `column`'s, `None` when it is not a registry key.
    pub fn new(settings: &Settings, column: &str, spill: &Spill) -> Option<DrawnColumn> {
        let key = key_of_column(column)?;
        Some(DrawnColumn {
            direction: key.direction(),
            scale: settings.scale,
            sorter: SpillSorter::new(&spill.dir, spill.bytes / 2),
            excluded: 0,
            units: (f64::INFINITY, f64::NEG_INFINITY),
            first: None,
            varies: false,
        })
    }

    /// The next trial's value and successes.
    pub fn push(&mut self, v: f64, successes: u8) -> anyhow::Result<()> {
        let Some(x) = predictor(self.direction, self.scale, v) else {
            self.excluded += 1;
            return Ok(());
        };
        let first = *self.first.get_or_insert(x);
        self.varies |= x != first;
        let u = if self.direction == Direction::Error {
            v.abs()
        } else {
            v
        };
        self.units = (self.units.0.min(u), self.units.1.max(u));
        self.sorter.push(Keyed {
            key: x,
            values: [i32::from(successes)],
        })
    }

    /// The margins of the column (named `column`) for each law (`success[c]` its successes):
    /// `None` when the predictor is constant or nowhere defined.
    pub fn margins(
        self,
        settings: &Settings,
        column: &str,
        laws: &[Law],
        success: &[Bits],
        spill: &Spill,
    ) -> anyhow::Result<Option<KeyMargins>> {
        if !self.varies {
            return Ok(None);
        }
        let range = (self.units.0 <= self.units.1).then_some([self.units.0, self.units.1]);
        let (direction, excluded) = (self.direction, self.excluded);
        let groups = self.groups(success, spill)?;
        let fitted = per_distinct(success, |s| {
            let c = success.iter().position(|x| x == s).expect("a law's");
            let data = groups[c]
                .as_ref()
                .expect("grouped for the first of its kind");
            margin(
                settings,
                direction,
                data,
                range,
                excluded,
                &|f| f.covariance,
                &|f| f.hosmer_lemeshow_of(data, 10),
            )
            // A copy for each law with the same successes: the error as its message.
            .map_err(|e| e.to_string())
        });
        let fitted = fitted
            .into_iter()
            .collect::<Result<Vec<_>, String>>()
            .map_err(|e| anyhow::anyhow!(e))?;
        Ok(Some(KeyMargins {
            key: column.to_string(),
            label: crate::keys::column_label(column),
            direction,
            predictor: predictor_name(direction, settings.scale),
            covariance: Covariance::Model,
            fit_test: FitTest::HosmerLemeshow,
            laws: laws.iter().copied().zip(fitted).collect(),
        }))
    }

    /// The trials grouped by predictor value (ascending), for each law the first with its
    /// successes (`None` for the others).
    fn groups(self, success: &[Bits], spill: &Spill) -> anyhow::Result<Vec<Option<Spilled>>> {
        let first = |c: usize| success.iter().position(|s| *s == success[c]) == Some(c);
        let share = spill.bytes / (2 * success.len()).max(1);
        let mut out: Vec<Option<Spilled>> = (0..success.len())
            .map(|c| {
                first(c).then(|| {
                    let sort = Spill {
                        dir: spill.dir.clone(),
                        bytes: share,
                    };
                    Spilled(Tape::new(&spill.dir, share), sort)
                })
            })
            .collect();
        let mut group: Option<(f64, f64, Vec<f64>)> = None;
        let close = |g: &(f64, f64, Vec<f64>), out: &mut [Option<Spilled>]| {
            for (t, k) in out.iter_mut().zip(&g.2) {
                if let Some(t) = t {
                    t.0.push(Group {
                        x: g.0,
                        m: g.1,
                        k: *k,
                    })?;
                }
            }
            anyhow::Ok(())
        };
        let mut sorted = self.sorter.sorted()?;
        while let Some(item) = sorted.next_value()? {
            // `==`, as `Grouped::of_sorted`: −0.0 and 0.0 are one value.
            if group.as_ref().is_some_and(|g| g.0 != item.key) {
                close(group.as_ref().expect("a group"), &mut out)?;
                group = None;
            }
            let g = group.get_or_insert_with(|| (item.key, 0.0, vec![0.0; success.len()]));
            g.1 += 1.0;
            for (c, k) in g.2.iter_mut().enumerate() {
                *k += f64::from((item.values[0] >> c) & 1);
            }
        }
        if let Some(g) = &group {
            close(g, &mut out)?;
        }
        for t in out.iter_mut().flatten() {
            t.0.seal()?;
        }
        Ok(out)
    }
}

/// A fit's groups on a tape ([`Observations`] read from it), sorted in the budget of `spill`.
struct Spilled(Tape<Group>, Spill);

impl Observations for Spilled {
    fn scan(&self, f: &mut dyn FnMut(&[Group])) -> Result<(), ScanError> {
        Ok(self.0.runs(f)?)
    }

    fn sorted_by(
        &self,
        key: &mut dyn FnMut(f64) -> f64,
        f: &mut dyn FnMut(f64, f64),
    ) -> Result<(), ScanError> {
        let mut sorter = SpillSorter::<Pair>::new(&self.1.dir, self.1.bytes);
        let mut failed = Ok(());
        self.0.runs(&mut |run| {
            for g in run {
                if failed.is_ok() {
                    failed = sorter.push(Pair {
                        key: key(g.x),
                        value: g.m,
                    });
                }
            }
        })?;
        failed?;
        let mut sorted = sorter.sorted()?;
        while let Some(p) = sorted.next_value()? {
            f(p.key, p.value);
        }
        Ok(())
    }
}

/// `fit` of each law's successes, in parallel, computed once per distinct success vector: a
/// law with the same outcomes as an earlier one (standard and alternate) gets a copy of its
/// result.
pub(crate) fn per_distinct<T: Clone + Send>(
    success: &[Bits],
    fit: impl Fn(&Bits) -> T + Sync,
) -> Vec<T> {
    let first = |c: usize| {
        success
            .iter()
            .position(|s| *s == success[c])
            .expect("itself")
    };
    let computed: Vec<Option<T>> = (0..success.len())
        .into_par_iter()
        .map(|c| (first(c) == c).then(|| fit(&success[c])))
        .collect();
    (0..success.len())
        .map(|c| computed[first(c)].clone().expect("computed for the first"))
        .collect()
}

/// Successes of one law at one point, one bit per trial.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Bits {
    words: Vec<u64>,
    len: usize,
}

impl Bits {
    /// Appends the next trial's bit.
    pub fn push(&mut self, v: bool) {
        if self.len.is_multiple_of(64) {
            self.words.push(0);
        }
        *self.words.last_mut().expect("a word") |= u64::from(v) << (self.len % 64);
        self.len += 1;
    }

    /// Gives back the room grown for bits not pushed.
    pub fn shrink_to_fit(&mut self) {
        self.words.shrink_to_fit();
    }

    /// Trial `i`'s bit.
    pub fn get(&self, i: usize) -> bool {
        debug_assert!(i < self.len);
        self.words[i / 64] >> (i % 64) & 1 == 1
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn of(values: &[bool]) -> Bits {
        let mut words = vec![0u64; values.len().div_ceil(64)];
        for (i, v) in values.iter().enumerate() {
            words[i / 64] |= u64::from(*v) << (i % 64);
        }
        Bits {
            words,
            len: values.len(),
        }
    }

    pub fn count(&self) -> u64 {
        self.words.iter().map(|w| u64::from(w.count_ones())).sum()
    }

    /// Trials set in both.
    pub fn both(&self, other: &Bits) -> u64 {
        self.words
            .iter()
            .zip(&other.words)
            .map(|(a, b)| u64::from((a & b).count_ones()))
            .sum()
    }
}

/// The margins of every swept key, pooled over the sweep's points: `values[p]` the point's
/// swept values (in sweep order), `success[p][c]` law c's successes at point p.
pub fn swept(
    settings: &Settings,
    keys: &[String],
    values: &[Vec<f64>],
    laws: &[Law],
    success: &[Vec<Bits>],
) -> Vec<KeyMargins> {
    let mut out = Vec::new();
    for (s, name) in keys.iter().enumerate() {
        let Some(key) = Key::from_name(name) else {
            continue;
        };
        let direction = key.direction();
        // The points that enter: those whose value has a predictor.
        let points: Vec<(usize, f64)> = values
            .iter()
            .enumerate()
            .filter_map(|(p, v)| predictor(direction, settings.scale, v[s]).map(|x| (p, x)))
            .collect();
        let mut by_law = IndexMap::new();
        for (c, law) in laws.iter().enumerate() {
            let trials = success.first().map_or(0, |p| p[c].len) as f64;
            let excluded = (values.len() - points.len()) as u64 * trials as u64;
            let data = Grouped {
                x: points.iter().map(|(_, x)| *x).collect(),
                m: vec![trials; points.len()],
                k: points
                    .iter()
                    .map(|(p, _)| success[*p][c].count() as f64)
                    .collect(),
            };
            let joint: Vec<Vec<f64>> = points
                .iter()
                .map(|(p, _)| {
                    points
                        .iter()
                        .map(|(q, _)| success[*p][c].both(&success[*q][c]) as f64)
                        .collect()
                })
                .collect();
            let range = units_range(direction, points.iter().map(|(p, _)| values[*p][s]));
            let m = margin(
                settings,
                direction,
                &data,
                range,
                excluded,
                &|f| f.cluster_covariance(&data, &joint, trials),
                &|f| Ok(f.grouped_deviance_test(&data, points.len())),
            )
            .expect("observations in memory");
            by_law.insert(*law, m);
        }
        out.push(KeyMargins {
            key: name.clone(),
            label: crate::keys::column_label(name),
            direction,
            predictor: predictor_name(direction, settings.scale),
            covariance: Covariance::ClusterByTrial,
            fit_test: FitTest::GroupedDeviance,
            laws: by_law,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bits_count_and_intersect() {
        let a: Vec<bool> = (0..130).map(|i| i % 3 == 0).collect();
        let b: Vec<bool> = (0..130).map(|i| i % 2 == 0).collect();
        assert_eq!(Bits::of(&a).count(), 44);
        let mut pushed = Bits::default();
        for v in &a {
            pushed.push(*v);
        }
        assert_eq!(pushed, Bits::of(&a));
        assert!((0..a.len()).all(|i| pushed.get(i) == a[i]));
        // Multiples of 6 below 130: 0, 6, ..., 126.
        assert_eq!(Bits::of(&a).both(&Bits::of(&b)), 22);
    }

    #[test]
    fn predictors() {
        assert_eq!(predictor(Direction::Error, Scale::Linear, -0.1), Some(0.1));
        assert_eq!(
            predictor(Direction::Resource, Scale::Linear, -2.0),
            Some(-2.0)
        );
        assert_eq!(predictor(Direction::Error, Scale::Log, 0.0), None);
        assert_eq!(predictor(Direction::Error, Scale::Log, -1.0), Some(0.0));
        assert_eq!(predictor(Direction::Error, Scale::Linear, f64::NAN), None);
        assert_eq!(predictor_name(Direction::Error, Scale::Log), "ln |x|");
    }

    fn column(
        settings: &Settings,
        name: &str,
        x: &[f64],
        s: &[&[bool]],
        bytes: usize,
        dir: &std::path::Path,
    ) -> Option<KeyMargins> {
        let spill = Spill {
            dir: dir.to_path_buf(),
            bytes,
        };
        let mut c = DrawnColumn::new(settings, name, &spill).expect("a key");
        for (t, v) in x.iter().enumerate() {
            let bits = s
                .iter()
                .enumerate()
                .fold(0u8, |b, (l, s)| b | u8::from(s[t]) << l);
            c.push(*v, bits).unwrap();
        }
        let success: Vec<Bits> = s.iter().map(|s| Bits::of(s)).collect();
        let laws = &Law::ALL[..s.len()];
        c.margins(settings, name, laws, &success, &spill).unwrap()
    }

    #[test]
    fn a_setting_is_fitted_without_a_margin() {
        let dir = tempfile::tempdir().unwrap();
        let x: Vec<f64> = (0..200).map(|i| f64::from(i % 10)).collect();
        let s: Vec<bool> = (0..200).map(|i| (i * 7919) % 10 > i % 10 / 3).collect();
        let m = column(
            &Settings::default(),
            "sim.gain",
            &x,
            &[&s],
            1 << 20,
            dir.path(),
        );
        let m = m.expect("varies");
        let law = &m.laws[&Law::Standard];
        assert!(law.logit.is_some() && law.probit.is_some());
        assert_eq!(law.undefined, Some(Undefined::NoDirection));
        assert_eq!(law.margin, None);
        // A constant column has no margins.
        let constant = vec![1.0; 200];
        assert!(
            column(
                &Settings::default(),
                "sim.gain",
                &constant,
                &[&s],
                64,
                dir.path()
            )
            .is_none()
        );
    }

    /// The margins of a column sorted and grouped out of core (a few values per run, the
    /// groups on tapes) are those of the groups made in memory, for an error's magnitude with
    /// both zeros and negative values, on both scales, and a law with another's successes.
    #[test]
    fn spilled_groups_give_the_in_memory_margins() {
        let dir = tempfile::tempdir().unwrap();
        let n = 600;
        let x: Vec<f64> = (0..n)
            .map(|i| match i % 50 {
                0 => -0.0,
                1 => 0.0,
                2 => f64::NAN,
                _ => ((i * 7919) % 997) as f64 / 100.0 - 5.0,
            })
            .collect();
        let a: Vec<bool> = (0..n)
            .map(|i| x[i].abs() < 3.0 + ((i * 31) % 7) as f64 / 3.0)
            .collect();
        let b: Vec<bool> = (0..n).map(|i| x[i].abs() < 4.0 || i % 9 == 0).collect();
        let name = "perturb.camera_rotation_deg[0]";
        for scale in [Scale::Linear, Scale::Log] {
            let settings = Settings {
                scale,
                ..Settings::default()
            };
            let spilled = column(&settings, name, &x, &[&a, &b, &a], 96, dir.path()).unwrap();
            let direction = Direction::Error;
            let p: Vec<f64> = x
                .iter()
                .map(|v| predictor(direction, scale, *v).unwrap_or(f64::NAN))
                .collect();
            let excluded = p.iter().filter(|v| v.is_nan()).count() as u64;
            let kept: Vec<f64> = x
                .iter()
                .zip(&p)
                .filter(|(_, q)| !q.is_nan())
                .map(|(v, _)| v.abs())
                .collect();
            let range = Some([
                kept.iter().copied().fold(f64::INFINITY, f64::min),
                kept.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            ]);
            for (law, s) in Law::ALL.iter().zip([&a, &b, &a]) {
                let data = Grouped::of_trials(&p, s);
                let want = margin(
                    &settings,
                    direction,
                    &data,
                    range,
                    excluded,
                    &|f| f.covariance,
                    &|f| Ok(f.hosmer_lemeshow(&data, 10)),
                )
                .unwrap();
                assert_eq!(spilled.laws[law], want, "{law:?} {scale:?}");
                assert!(want.logit.is_some(), "a fit to compare");
            }
        }
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    /// Spilled groups sort by a key as the groups in memory do, through runs of a few items.
    #[test]
    fn spilled_groups_sort_by_a_key_as_in_memory() {
        let dir = tempfile::tempdir().unwrap();
        let spill = Spill {
            dir: dir.path().to_path_buf(),
            bytes: 64,
        };
        let groups: Vec<Group> = (0..500)
            .map(|i| Group {
                x: f64::from(i) * 0.01,
                m: f64::from(1 + i % 3),
                k: f64::from(i % 2),
            })
            .collect();
        let mut tape = Tape::new(&spill.dir, 48);
        for g in &groups {
            tape.push(*g).unwrap();
        }
        tape.seal().unwrap();
        let spilled = Spilled(tape, spill);
        let grouped = Grouped {
            x: groups.iter().map(|g| g.x).collect(),
            m: groups.iter().map(|g| g.m).collect(),
            k: groups.iter().map(|g| g.k).collect(),
        };
        let sorted = |data: &dyn Observations| {
            let mut out = Vec::new();
            let mut key = |x: f64| (x * 7.3).sin();
            data.sorted_by(&mut key, &mut |k, m| out.push((k, m)))
                .unwrap();
            out
        };
        let (a, b) = (sorted(&spilled), sorted(&grouped));
        assert_eq!(a.len(), 500);
        assert!(a.windows(2).all(|w| w[0].0 <= w[1].0), "not sorted");
        assert_eq!(a, b);
        drop(spilled);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}
