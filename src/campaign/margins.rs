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
use crate::stats::{self, GoodnessOfFit, Grouped, Link, Mat2, Side, Undefined};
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
    data: &Grouped,
    range: Option<[f64; 2]>,
    excluded: u64,
    covariance: &dyn Fn(&stats::Fit) -> Mat2,
    fit_test: &dyn Fn(&stats::Fit) -> Option<GoodnessOfFit>,
) -> Margin {
    let mut out = Margin {
        n: data.trials() as u64,
        successes: data.successes() as u64,
        excluded,
        range,
        margin: None,
        bound: None,
        undefined: data.degenerate(),
        better: None,
        logit: None,
        probit: None,
    };
    if out.undefined.is_some() {
        return out;
    }
    let side = match direction {
        Direction::Error => Some(Side::Falling),
        Direction::Resource => Some(Side::Rising),
        Direction::Setting => None,
    };
    let observed = data.range().expect("not degenerate");
    for link in Link::ALL {
        let Some(f) = stats::fit(link, data) else {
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
            goodness_of_fit: fit_test(&f),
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
    out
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

/// The margins of a drawn column at one point: `values` per trial, `success[c]` per law.
/// `None` when the column is not a registry key, or constant.
pub fn drawn(
    settings: &Settings,
    column: &str,
    values: &stats::Ordered,
    laws: &[Law],
    success: &[Bits],
) -> Option<KeyMargins> {
    let (by_value, values) = (values.order(), values.values());
    let key = key_of_column(column)?;
    let direction = key.direction();
    let x: Vec<f64> = values
        .iter()
        .map(|v| predictor(direction, settings.scale, *v).unwrap_or(f64::NAN))
        .collect();
    let first = x.iter().find(|v| !v.is_nan())?;
    if x.iter().all(|v| v.is_nan() || v == first) {
        return None;
    }
    let excluded = x.iter().filter(|v| v.is_nan()).count() as u64;
    let range = units_range(
        direction,
        values
            .iter()
            .zip(&x)
            .filter(|(_, p)| !p.is_nan())
            .map(|(v, _)| *v),
    );
    // The column in predictor order once for every law, from its value order.
    let order = predictor_order(direction, &x, values, by_value);
    let sorted: Vec<f64> = order.iter().map(|i| x[*i]).collect();
    let fitted = per_distinct(success, |s| {
        let data = Grouped::of_sorted(&sorted, order.iter().map(|i| s.get(*i)));
        margin(
            settings,
            direction,
            &data,
            range,
            excluded,
            &|f| f.covariance,
            &|f| f.hosmer_lemeshow(&data, 10),
        )
    });
    let laws = laws.iter().copied().zip(fitted).collect();
    Some(KeyMargins {
        key: column.to_string(),
        label: crate::keys::column_label(column),
        direction,
        predictor: predictor_name(direction, settings.scale),
        covariance: Covariance::Model,
        fit_test: FitTest::HosmerLemeshow,
        laws,
    })
}

/// The items whose predictor `x` is defined, in ascending order of it, from `by_value` (the
/// items in [`f64::total_cmp`] order of their values): the predictor increases with the value,
/// or for an error's magnitude decreases below 0 and increases above, so a merge of the two
/// runs replaces a sort (the order within ties, which the grouping merges, aside).
fn predictor_order(
    direction: Direction,
    x: &[f64],
    values: &[f64],
    by_value: &[u32],
) -> Vec<usize> {
    let defined = by_value
        .iter()
        .map(|&i| i as usize)
        .filter(|&i| !x[i].is_nan());
    if direction != Direction::Error {
        return defined.collect();
    }
    let (mut below, above): (Vec<usize>, Vec<usize>) =
        defined.partition(|&i| values[i].is_sign_negative());
    below.reverse();
    let mut out: Vec<usize> = Vec::with_capacity(below.len() + above.len());
    let (mut a, mut b) = (below.iter().peekable(), above.iter().peekable());
    loop {
        let next = match (a.peek(), b.peek()) {
            (Some(&&i), Some(&&j)) if x[i].total_cmp(&x[j]).is_le() => a.next(),
            (Some(_), Some(_)) => b.next(),
            (Some(_), None) => a.next(),
            (None, Some(_)) => b.next(),
            (None, None) => break,
        };
        out.extend(next.copied());
    }
    debug_assert!(out.windows(2).all(|w| x[w[0]].total_cmp(&x[w[1]]).is_le()));
    out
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
                &|f| f.grouped_deviance_test(points.len()),
            );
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

    #[test]
    fn a_setting_is_fitted_without_a_margin() {
        let x: Vec<f64> = (0..200).map(|i| f64::from(i % 10)).collect();
        let s: Vec<bool> = (0..200).map(|i| (i * 7919) % 10 > i % 10 / 3).collect();
        let x = stats::Ordered::new(&x);
        let s = Bits::of(&s);
        let m = drawn(&Settings::default(), "sim.gain", &x, &[Law::Standard], &[s]).expect("a key");
        let law = &m.laws[&Law::Standard];
        assert!(law.logit.is_some() && law.probit.is_some());
        assert_eq!(law.undefined, Some(Undefined::NoDirection));
        assert_eq!(law.margin, None);
    }

    /// The predictor order taken from the values' order is the order a sort of the predictors
    /// gives, for magnitudes (negative values, both zeros) and for values, on both scales.
    #[test]
    fn predictor_order_is_the_predictors_sort() {
        let values = [0.3, -0.5, f64::NAN, -0.0, 0.0, 0.5, -0.3, 1.2, -2.0, 0.3];
        let ordered = stats::Ordered::new(&values);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for direction in [Direction::Error, Direction::Resource] {
            for scale in [Scale::Linear, Scale::Log] {
                let x: Vec<f64> = values
                    .iter()
                    .map(|v| predictor(direction, scale, *v).unwrap_or(f64::NAN))
                    .collect();
                let got: Vec<f64> = predictor_order(direction, &x, &values, ordered.order())
                    .iter()
                    .map(|i| x[*i])
                    .collect();
                let mut want: Vec<f64> = x.iter().copied().filter(|v| !v.is_nan()).collect();
                want.sort_by(f64::total_cmp);
                assert_eq!(bits(&got), bits(&want), "{direction:?} {scale:?}");
            }
        }
    }
}
