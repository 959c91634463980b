//! A campaign's statistics from its table: every point's summary, the trials to record, and
//! the swept keys' margins.

use super::plan::{Plan, Point};
use super::summary::{self, PointResult, PointSummary};
use super::{margins, record, sobol};
use crate::table;
use std::path::Path;

/// Every point's statistics, the trials to record, and the swept keys' margins.
pub type Statistics = (
    Vec<PointSummary>,
    Vec<record::Selected>,
    Option<margins::Margins>,
);

/// Every point's statistics from the table in `dir`, and the trials to record.
pub fn summarize_table(
    dir: &Path,
    plan: &Plan,
    precision: summary::Precision,
) -> anyhow::Result<Statistics> {
    summarize_source(table::open(dir)?, dir, plan, precision)
}

/// [`summarize_table`] of the table `source` of the campaign in `dir`.
pub(super) fn summarize_source(
    mut source: Box<dyn table::Source>,
    dir: &Path,
    plan: &Plan,
    precision: summary::Precision,
) -> anyhow::Result<Statistics> {
    if source.points() as usize != plan.points.len() {
        return Err(anyhow::anyhow!(
            "{}: the table has {} points, the campaign {}",
            dir.display(),
            source.points(),
            plan.points.len()
        ));
    }
    let spill = super::metric_pass::Spill::new(dir, plan.memory_mb);
    let stages = plan.points.len() * (source.schema().draws.len() + 2);
    let bar = super::progress::stage_bar(stages as u64, plan.quiet);
    let mut points = Vec::new();
    let mut selected = Vec::new();
    let mut successes = Vec::new();
    if let Some(w) = &plan.watch {
        w.begin_statistics();
    }
    for (p, sweep) in plan.points.iter().enumerate() {
        super::progress::check_stop(plan.watch.as_deref(), dir)?;
        let result = point_statistics(&mut *source, (&spill, &bar), plan, precision, p, sweep)?;
        check_trials(dir, plan, p, &result)?;
        points.push(result.summary);
        selected.extend(result.selected);
        successes.push(result.successes);
    }
    bar.finish_and_clear();
    let margins = swept_margins(plan, &points, &successes);
    Ok((points, selected, Some(margins)))
}

/// The statistics of point `p` (at `sweep`), with a Saltelli design's indices.
fn point_statistics(
    source: &mut dyn table::Source,
    (spill, bar): (&super::metric_pass::Spill, &indicatif::ProgressBar),
    plan: &Plan,
    precision: summary::Precision,
    p: usize,
    sweep: &Point,
) -> anyhow::Result<PointResult> {
    // A Saltelli design's usual statistics come from its A runs, its indices from all.
    let step = plan.design.as_ref().map_or(1, |d| d.step());
    let mut a_runs;
    let usual: &mut dyn table::Source = if step > 1 {
        a_runs = sobol::ARuns {
            inner: &mut *source,
            step: step as usize,
        };
        &mut a_runs
    } else {
        &mut *source
    };
    let context = summary::Context {
        record: plan.record,
        precision,
        analysis: &plan.analysis,
        horizon: &plan.horizons[p],
        spill,
        progress: bar,
    };
    let mut result = summary::point_summary(usual, p as u32, sweep, &context)?;
    if let Some(d) = &plan.design {
        // The trials to record are named by their run in the table.
        for s in result.selected.iter_mut() {
            s.trial *= step;
        }
        result.summary.sobol = Some(sobol::point(
            source,
            p as u32,
            d,
            &plan.horizons[p],
            plan.seed,
        )?);
    }
    Ok(result)
}

/// Refuses a table whose point `p` does not hold the campaign's trials of every controller.
fn check_trials(dir: &Path, plan: &Plan, p: usize, result: &PointResult) -> anyhow::Result<()> {
    if let Some((law, c)) = result
        .summary
        .controllers
        .iter()
        .find(|(_, c)| c.n != u64::from(plan.statistic_trials()))
    {
        return Err(anyhow::anyhow!(
            "{}: {} trials of {law} at point {p}, the campaign has {}",
            dir.display(),
            c.n,
            plan.statistic_trials()
        ));
    }
    Ok(())
}

/// The swept keys' margins, from every point's successes.
fn swept_margins(
    plan: &Plan,
    points: &[PointSummary],
    successes: &[Vec<margins::Bits>],
) -> margins::Margins {
    let keys: Vec<String> = plan
        .points
        .first()
        .map(|p| p.iter().map(|(k, _)| k.to_string()).collect())
        .unwrap_or_default();
    let values: Vec<Vec<f64>> = plan
        .points
        .iter()
        .map(|p| p.iter().map(|(_, v)| *v).collect())
        .collect();
    // The table's controllers, in the order of each point's successes.
    let laws: Vec<crate::model::Law> = points
        .first()
        .map(|p| p.controllers.keys().copied().collect())
        .unwrap_or_default();
    margins::Margins {
        settings: plan.analysis,
        bound_method: "fieller".into(),
        swept: margins::swept(&plan.analysis, &keys, &values, &laws, successes),
    }
}
