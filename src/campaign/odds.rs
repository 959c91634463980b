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
use crate::table::{Source, Want};

/// The regression of each law's `success` on the key columns among draw columns `columns`
/// of point `p`, read block by block (the standardised rows on a tape in the budget); `None`
/// when no column is a key.
pub fn success_sensitivity(
    source: &mut dyn Source,
    p: u32,
    columns: &[usize],
    laws: &[Law],
    success: &[Bits],
    spill: &Spill,
) -> anyhow::Result<Option<SuccessSensitivity>> {
    let schema = source.schema().clone();
    let mut keys = Vec::new();
    let mut left_out = Vec::new();
    let mut kept = Vec::new();
    for &i in columns {
        let name = &schema.draws[i].name;
        let Some(key) = super::margins::key_of_column(name) else {
            continue;
        };
        let magnitude = key.direction() == Direction::Error;
        let Some((mean, sd)) = moments(source, p, i, magnitude)? else {
            left_out.push(name.to_string());
            continue;
        };
        kept.push(Standardise {
            column: i,
            magnitude,
            mean,
            sd,
        });
        keys.push(Standardised {
            key: name.to_string(),
            label: crate::keys::column_label(name),
            predictor: if magnitude { "|x|" } else { "x" }.into(),
            mean,
            sd,
        });
    }
    if keys.is_empty() && left_out.is_empty() {
        return Ok(None);
    }
    let rows = standardised_rows(source, p, &kept, spill)?;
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

/// The values of draw column `i` as predictors, block by block.
fn for_each_value(
    source: &mut dyn Source,
    p: u32,
    i: usize,
    magnitude: bool,
    f: &mut dyn FnMut(f64),
) -> anyhow::Result<()> {
    let want = Want {
        draws: vec![i],
        ..Default::default()
    };
    source.for_each_block(p, &want, &mut |block| {
        for v in block.draws[i].numbers() {
            f(if magnitude { v.abs() } else { v });
        }
        Ok(())
    })
}

/// The mean and the sample standard deviation (n − 1) of column `i`'s predictor over the
/// point's trials, each summed in trial order; `None` when a trial has none (NaN) or it is
/// constant.
fn moments(
    source: &mut dyn Source,
    p: u32,
    i: usize,
    magnitude: bool,
) -> anyhow::Result<Option<(f64, f64)>> {
    // As `Iterator::sum`, from −0.0.
    let (mut sum, mut n, mut nan) = (-0.0, 0u64, false);
    for_each_value(source, p, i, magnitude, &mut |v| {
        sum += v;
        n += 1;
        nan |= v.is_nan();
    })?;
    let n = n as f64;
    let mean = sum / n;
    let mut squares = -0.0;
    for_each_value(source, p, i, magnitude, &mut |v| {
        squares += (v - mean).powi(2)
    })?;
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

/// The kept columns standardised, read together block by block.
fn standardised_rows(
    source: &mut dyn Source,
    p: u32,
    kept: &[Standardise],
    spill: &Spill,
) -> anyhow::Result<StandardRows> {
    let want = Want {
        draws: kept.iter().map(|k| k.column).collect(),
        ..Default::default()
    };
    let mut tape = Tape::new(&spill.dir, spill.bytes / 2);
    let mut trials = 0;
    source.for_each_block(p, &want, &mut |block| {
        let columns: Vec<Vec<f64>> = kept
            .iter()
            .map(|k| block.draws[k.column].numbers())
            .collect();
        for t in 0..block.len {
            for (k, c) in kept.iter().zip(&columns) {
                let v = if k.magnitude { c[t].abs() } else { c[t] };
                tape.push((v - k.mean) / k.sd)?;
            }
        }
        trials += block.len;
        Ok(())
    })?;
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
