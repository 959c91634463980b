//! The sensitivity of success: at each point, per law, a multivariable logistic regression of
//! success on every drawn numeric key, standardised, so each key's odds ratio per standard
//! deviation says how strongly it drives failure with the others held fixed. Unlike Spearman's
//! ρ with the final error of the trials that did not fail, it sees the failures themselves.
//!
//! A key's predictor is as for the margins ([`super::margins`]): its magnitude for an error,
//! its value otherwise; standardised by the mean and the sample standard deviation (n − 1) over
//! the point's trials. Keys not defined in every trial (a sphere's radius when the surface kind
//! is drawn) are left out and named, as are constant ones.

use crate::keys::Direction;
use crate::model::Law;
pub use crate::schema::summary::odds::{OddsRatio, Standardised, SuccessModel, SuccessSensitivity};
use crate::stats::{self, Undefined};
use indexmap::IndexMap;

/// A drawn column offered to the regression: its name and values per trial.
pub struct Column<'a> {
    pub name: &'a str,
    pub values: Vec<f64>,
}

/// The regression of each law's `success` on the key columns among `columns`; `None` when no
/// column is a key.
pub fn success_sensitivity(
    columns: &[Column<'_>],
    laws: &[Law],
    success: &[super::margins::Bits],
) -> Option<SuccessSensitivity> {
    let mut keys = Vec::new();
    let mut left_out = Vec::new();
    let mut x: Vec<Vec<f64>> = Vec::new();
    for column in columns {
        let Some(key) = super::margins::key_of_column(column.name) else {
            continue;
        };
        let magnitude = key.direction() == Direction::Error;
        let values: Vec<f64> = column
            .values
            .iter()
            .map(|v| if magnitude { v.abs() } else { *v })
            .collect();
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let sd = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        if values.iter().any(|v| v.is_nan()) || !(sd > 0.0) {
            left_out.push(column.name.to_string());
            continue;
        }
        x.push(values.iter().map(|v| (v - mean) / sd).collect());
        keys.push(Standardised {
            key: column.name.to_string(),
            label: crate::keys::column_label(column.name),
            predictor: if magnitude { "|x|" } else { "x" }.into(),
            mean,
            sd,
        });
    }
    if keys.is_empty() && left_out.is_empty() {
        return None;
    }
    // Standard and alternate have the same outcomes: one fit serves both.
    let models = super::margins::per_distinct(success, |s| model(&keys, &x, s));
    let out: IndexMap<Law, SuccessModel> = laws.iter().copied().zip(models).collect();
    Some(SuccessSensitivity {
        keys,
        left_out,
        laws: out,
    })
}

fn model(keys: &[Standardised], x: &[Vec<f64>], y: &super::margins::Bits) -> SuccessModel {
    let y: Vec<bool> = (0..y.len()).map(|i| y.get(i)).collect();
    let successes = y.iter().filter(|s| **s).count();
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
        return empty(u);
    }
    let Some(fit) = stats::logistic(x, &y) else {
        return empty(Undefined::NotConverged);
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
    SuccessModel {
        undefined: None,
        coefficients: fit.beta,
        covariance: fit.covariance,
        deviance: Some(fit.deviance),
        iterations: fit.iterations,
        odds_ratios,
    }
}
