//! The sensitivity of success: at each point, per law, a multivariable logistic regression of
//! success on every drawn numeric key, standardised, so each key's odds ratio per standard
//! deviation says how strongly it drives failure with the others held fixed. Unlike Spearman's
//! ρ with the final error of the trials that did not fail, it sees the failures themselves.
//!
//! A key's predictor is as for the margins ([`super::margins`]): its magnitude for an error,
//! its value otherwise; standardised by the mean and the sample standard deviation (n − 1) over
//! the point's trials. Keys not defined in every trial (a sphere's radius when the surface kind
//! is drawn) are left out and named, as are constant ones.

use super::margins::Bits;
use crate::keys::Direction;
use crate::model::Law;
pub use crate::schema::summary::odds::{OddsRatio, Standardised, SuccessModel, SuccessSensitivity};
use crate::stats::{self, Undefined};
use crate::table::spill::{Spill, Tape};

/// A drawn key's column at one point, its values by trial on a tape.
pub struct KeyColumn {
    pub name: String,
    pub values: Tape<f64>,
}

/// The regression of each law's `success` on the key `columns` (the standardised rows on a
/// tape in the budget); `None` when there is none.
pub fn success_sensitivity(
    mut columns: Vec<KeyColumn>,
    laws: &[Law],
    success: &[Bits],
    spill: &Spill,
) -> anyhow::Result<Option<SuccessSensitivity>> {
    let mut keys = Vec::new();
    let mut left_out = Vec::new();
    let mut kept = Vec::new();
    for (c, column) in columns.iter_mut().enumerate() {
        let Some(key) = super::margins::key_of_column(&column.name) else {
            continue;
        };
        let magnitude = key.direction() == Direction::Error;
        let Some((mean, sd)) = moments(&mut column.values, magnitude)? else {
            left_out.push(column.name.clone());
            continue;
        };
        kept.push(Standardise {
            column: c,
            magnitude,
            mean,
            sd,
        });
        keys.push(Standardised {
            key: column.name.clone(),
            label: crate::keys::column_label(&column.name),
            predictor: if magnitude { "|x|" } else { "x" }.into(),
            mean,
            sd,
        });
    }
    if keys.is_empty() && left_out.is_empty() {
        return Ok(None);
    }
    let trials = success.first().map_or(0, Bits::len);
    let rows = standardised_rows(&mut columns, &kept, trials, spill)?;
    // Standard and alternate have the same outcomes: one fit serves both.
    let models = super::margins::per_distinct(success, |s| {
        model(&keys, &rows, s).map_err(|e| e.to_string())
    });
    let models = models
        .into_iter()
        .collect::<Result<Vec<_>, String>>()
        .map_err(|e| anyhow::anyhow!(e))?;
    Ok(Some(SuccessSensitivity {
        keys,
        left_out,
        laws: laws.iter().copied().zip(models).collect(),
    }))
}

/// How a kept column's values become a predictor: its magnitude for an error, standardised.
struct Standardise {
    column: usize,
    magnitude: bool,
    mean: f64,
    sd: f64,
}

/// The values on `values` as predictors, in trial order.
fn for_each_value(
    values: &mut Tape<f64>,
    magnitude: bool,
    f: &mut dyn FnMut(f64),
) -> anyhow::Result<()> {
    values.seal()?;
    values.runs(&mut |run| {
        for v in run {
            f(if magnitude { v.abs() } else { *v });
        }
    })
}

/// The mean and the sample standard deviation (n − 1) of a column's predictor over the
/// point's trials, each summed in trial order; `None` when a trial has none (NaN) or it is
/// constant.
fn moments(values: &mut Tape<f64>, magnitude: bool) -> anyhow::Result<Option<(f64, f64)>> {
    // As `Iterator::sum`, from −0.0.
    let (mut sum, mut n, mut nan) = (-0.0, 0u64, false);
    for_each_value(values, magnitude, &mut |v| {
        sum += v;
        n += 1;
        nan |= v.is_nan();
    })?;
    let n = n as f64;
    let mean = sum / n;
    let mut squares = -0.0;
    for_each_value(values, magnitude, &mut |v| squares += (v - mean).powi(2))?;
    let sd = (squares / (n - 1.0)).sqrt();
    Ok((!nan && sd > 0.0).then_some((mean, sd)))
}

/// The standardised predictors of every trial, row by row, on a tape.
struct StandardRows {
    tape: Tape<f64>,
    width: usize,
    trials: usize,
}

impl stats::Rows for StandardRows {
    fn width(&self) -> usize {
        self.width
    }
    fn scan(&self, f: &mut dyn FnMut(&[f64])) -> Result<(), stats::ScanError> {
        let mut row = vec![0.0; self.width];
        let mut r = self.tape.read_sealed()?;
        for _ in 0..self.trials {
            for v in row.iter_mut() {
                *v = r.next_value()?.expect("a full row");
            }
            f(&row);
        }
        Ok(())
    }
}

/// The kept columns standardised, row by row, from their tapes read together.
fn standardised_rows(
    columns: &mut [KeyColumn],
    kept: &[Standardise],
    trials: usize,
    spill: &Spill,
) -> anyhow::Result<StandardRows> {
    let mut tape = Tape::new(&spill.dir, spill.bytes / 2);
    {
        let mut readers = Vec::new();
        for c in columns.iter_mut() {
            c.values.seal()?;
        }
        for k in kept {
            readers.push(columns[k.column].values.read_sealed()?);
        }
        for _ in 0..trials {
            for (k, r) in kept.iter().zip(readers.iter_mut()) {
                let v = r.next_value()?.expect("a value per trial");
                let v = if k.magnitude { v.abs() } else { v };
                tape.push((v - k.mean) / k.sd)?;
            }
        }
    }
    tape.seal()?;
    Ok(StandardRows {
        tape,
        width: kept.len(),
        trials,
    })
}

fn model(
    keys: &[Standardised],
    x: &StandardRows,
    y: &Bits,
) -> Result<SuccessModel, stats::ScanError> {
    let successes = y.count() as usize;
    let undefined = if successes == y.len() {
        Some(Undefined::AllSucceeded)
    } else if successes == 0 {
        Some(Undefined::NoneSucceeded)
    } else {
        None
    };
    let empty = |u: Undefined| SuccessModel {
        undefined: Some(u),
        coefficients: Vec::new(),
        covariance: Vec::new(),
        deviance: None,
        iterations: 0,
        odds_ratios: Vec::new(),
    };
    if let Some(u) = undefined {
        return Ok(empty(u));
    }
    let Some(fit) = stats::logistic_rows(x, &|i| y.get(i), y.len())? else {
        return Ok(empty(Undefined::NotConverged));
    };
    let odds_ratios = keys
        .iter()
        .enumerate()
        .map(|(j, k)| {
            let b = fit.beta[j + 1];
            let se = fit.covariance[j + 1][j + 1].sqrt();
            OddsRatio {
                key: k.key.clone(),
                ratio: b.exp(),
                ci95: [(b - stats::Z95 * se).exp(), (b + stats::Z95 * se).exp()],
                p: 2.0 * stats::normal_cdf(-(b / se).abs()),
            }
        })
        .collect();
    Ok(SuccessModel {
        undefined: None,
        coefficients: fit.beta,
        covariance: fit.covariance,
        deviance: Some(fit.deviance),
        iterations: fit.iterations,
        odds_ratios,
    })
}
