//! The report's plots: SVG documents drawn with plotters from a campaign's [`ReportData`], and
//! their PDFs ([`Plot::pdf`]). [`render`] draws every figure of a report, in a fixed order;
//! `trajectories` draws those of the recorded trials, `outcomes` and `sobol` those of the
//! summary, `canvas` what they share. The figures, the `<metadata>` JSON each SVG carries and
//! the rules its `<polyline>`s follow are specified in `docs/figures.md`.

mod canvas;
mod error;
mod figure;
pub mod font;
mod outcomes;
mod sobol;
#[cfg(test)]
mod tests;
mod trajectories;

use super::data::{Recording, ReportData};
pub use error::PlotError;
pub use figure::{CDF_MAX_POINTS, ERROR_FLOOR_PX, MAX_PATHS, Plot};
use outcomes::{margin_fit, settle_cdf, success_heatmap, success_vs_key, sweep_values};
use trajectories::{error_vs_time, image_paths};

/// Renders every plot of the report (see `docs/figures.md` for the list and order).
pub fn render(data: &ReportData) -> Result<Vec<Plot>, PlotError> {
    let controllers = data.controllers();
    let points = data.points();
    for r in &data.recordings {
        if r.point >= points.len() {
            return Err(PlotError::Data(format!(
                "recording {} is at point {}, but summary.json has {} points",
                r.topic(),
                r.point,
                points.len()
            )));
        }
        if !controllers.contains(&r.controller) {
            return Err(PlotError::Data(format!(
                "recording {}: controller `{}` is not in summary.json",
                r.topic(),
                r.controller
            )));
        }
    }
    let at_point =
        |p: usize| -> Vec<&Recording> { data.recordings.iter().filter(|r| r.point == p).collect() };

    let mut plots = Vec::new();
    for p in 0..points.len() {
        for name in &controllers {
            let recs: Vec<&Recording> = at_point(p)
                .into_iter()
                .filter(|r| &r.controller == name)
                .collect();
            if !recs.is_empty() {
                plots.push(image_paths(data, p, name, &recs)?);
            }
        }
    }
    for p in 0..points.len() {
        let recs = at_point(p);
        if !recs.is_empty() {
            plots.push(error_vs_time(data, p, &recs)?);
        }
    }
    for p in 0..points.len() {
        plots.push(settle_cdf(data, p, &at_point(p))?);
    }
    let keys = data.sweep_keys();
    let values = sweep_values(points, &keys)?;
    for k in 0..keys.len() {
        plots.push(success_vs_key(data, &keys, &values, k)?);
    }
    for k in 0..keys.len() {
        plots.extend(margin_fit(data, &keys, &values, k)?);
    }
    if keys.len() >= 2 {
        for name in &controllers {
            plots.push(success_heatmap(data, &keys, &values, name)?);
        }
    }
    for p in 0..points.len() {
        plots.extend(sobol::sobol_bars(data, p)?);
    }
    Ok(plots)
}
