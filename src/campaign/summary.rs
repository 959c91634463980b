//! `summary.json` and the per-point table: success rates with Wilson intervals, metric
//! quantiles over converged trials, paired tests between controllers (McNemar on success,
//! Wilcoxon on settle time) and Spearman sensitivities to each drawn parameter.

use super::plan::Plan;
use super::run::{FINAL_ERROR_PX, METRICS, PointData, SETTLE_TIME_S, TRACKING_METRICS};
use crate::model::Failure;
use crate::stats::{
    Z95, mcnemar_exact, spearman, summarize, wilcoxon_signed_rank, wilson_interval,
};
use serde_json::{Map, Value, json};

fn metric_names(tracking: bool) -> Vec<&'static str> {
    let mut names = METRICS.to_vec();
    if tracking {
        names.extend(TRACKING_METRICS);
    }
    names
}

fn number(v: Option<f64>) -> Value {
    v.filter(|x| x.is_finite())
        .map_or(Value::Null, |x| json!(x))
}

/// The `points[p]` entry of `summary.json`.
pub fn point_summary(
    plan: &Plan,
    p: usize,
    columns: &[String],
    data: &PointData,
    tracking: bool,
) -> Value {
    let laws = &plan.controllers;
    let names = metric_names(tracking);
    let converged: Vec<Vec<bool>> = data
        .failures
        .iter()
        .map(|f| f.iter().map(|x| *x == Failure::None).collect())
        .collect();

    let mut controllers = Map::new();
    for (c, law) in laws.iter().enumerate() {
        let n = data.failures[c].len() as u64;
        let ok = converged[c].iter().filter(|x| **x).count() as u64;
        let (lo, hi) = wilson_interval(ok, n, Z95);
        let mut failures = Map::new();
        for f in Failure::ALL.iter().filter(|f| **f != Failure::None) {
            let count = data.failures[c].iter().filter(|x| *x == f).count();
            if count > 0 {
                failures.insert(f.name().into(), json!(count));
            }
        }
        let mut metrics = Map::new();
        for (m, name) in names.iter().enumerate() {
            let mut values: Vec<f64> = data.metrics[c][m]
                .iter()
                .zip(&converged[c])
                .filter(|(v, ok)| **ok && !v.is_nan())
                .map(|(v, _)| *v)
                .collect();
            metrics.insert(
                (*name).into(),
                summarize(&mut values).map_or(Value::Null, |s| json!(s)),
            );
        }
        controllers.insert(
            law.name().into(),
            json!({
                "n": n,
                "converged": ok,
                "success_rate": if n > 0 { ok as f64 / n as f64 } else { 0.0 },
                "success_ci95": [lo, hi],
                "failures": failures,
                "metrics": metrics,
            }),
        );
    }

    let mut paired = Vec::new();
    for a in 0..laws.len() {
        for b in a + 1..laws.len() {
            let (mut both, mut only_a, mut only_b, mut neither) = (0u64, 0u64, 0u64, 0u64);
            let mut diffs = Vec::new();
            for (i, (ca, cb)) in converged[a].iter().zip(&converged[b]).enumerate() {
                match (ca, cb) {
                    (true, true) => {
                        both += 1;
                        diffs.push(
                            data.metrics[a][SETTLE_TIME_S][i] - data.metrics[b][SETTLE_TIME_S][i],
                        );
                    }
                    (true, false) => only_a += 1,
                    (false, true) => only_b += 1,
                    (false, false) => neither += 1,
                }
            }
            let w = wilcoxon_signed_rank(&diffs);
            paired.push(json!({
                "a": laws[a].name(),
                "b": laws[b].name(),
                "both": both,
                "only_a": only_a,
                "only_b": only_b,
                "neither": neither,
                "mcnemar_p": mcnemar_exact(only_a, only_b),
                "wilcoxon_p": number(w.as_ref().map(|w| w.p)),
                "median_diff_settle_s": number(w.as_ref().map(|w| w.median_diff)),
            }));
        }
    }

    let mut sensitivity = Map::new();
    for (c, law) in laws.iter().enumerate() {
        let mut per_param = Map::new();
        for (column, values) in columns.iter().zip(&data.draws) {
            if values.iter().all(|v| v.is_nan()) {
                continue;
            }
            let rho = |metric: usize| {
                let (x, y): (Vec<f64>, Vec<f64>) = values
                    .iter()
                    .zip(&data.metrics[c][metric])
                    .filter(|(x, y)| !x.is_nan() && !y.is_nan())
                    .map(|(x, y)| (*x, *y))
                    .unzip();
                number(spearman(&x, &y))
            };
            per_param.insert(
                column.clone(),
                json!({"final_error_px": rho(FINAL_ERROR_PX), "settle_time_s": rho(SETTLE_TIME_S)}),
            );
        }
        sensitivity.insert(law.name().into(), Value::Object(per_param));
    }

    let sweep: Map<String, Value> = plan.points[p]
        .iter()
        .map(|(k, v)| (k.clone(), json!(v)))
        .collect();
    json!({
        "sweep": sweep,
        "controllers": controllers,
        "paired": paired,
        "sensitivity": sensitivity,
    })
}

fn cell(v: &Value, digits: usize) -> String {
    v.as_f64()
        .map_or_else(|| "-".into(), |x| format!("{x:.digits$}"))
}

/// The table printed for one point: success rate with its interval, settle time p50 and p99,
/// p99 final error and the most frequent failure.
pub fn point_table(point: &Value) -> String {
    let sweep = point["sweep"].as_object().map(|m| {
        m.iter()
            .map(|(k, v)| format!("{k} = {v}"))
            .collect::<Vec<_>>()
            .join(", ")
    });
    let mut out = String::new();
    if let Some(s) = sweep.filter(|s| !s.is_empty()) {
        out += &format!("{s}\n");
    }
    let header = [
        "controller",
        "success",
        "ci95",
        "settle_p50_s",
        "settle_p99_s",
        "final_p99_px",
        "top_failure",
    ];
    let mut rows = Vec::new();
    for (law, c) in point["controllers"].as_object().into_iter().flatten() {
        let settle = &c["metrics"]["settle_time_s"];
        let top = c["failures"]
            .as_object()
            .and_then(|f| f.iter().max_by_key(|(_, n)| n.as_u64().unwrap_or(0)))
            .map_or("-".to_string(), |(k, n)| format!("{k} ({n})"));
        rows.push(vec![
            law.clone(),
            format!("{}/{}", c["converged"], c["n"]),
            format!(
                "[{}, {}]",
                cell(&c["success_ci95"][0], 4),
                cell(&c["success_ci95"][1], 4)
            ),
            cell(&settle["p50"], 4),
            cell(&settle["p99"], 4),
            cell(&c["metrics"]["final_error_px"]["p99"], 4),
            top,
        ]);
    }
    out += &crate::output::text_table(&header, &rows);
    out
}
