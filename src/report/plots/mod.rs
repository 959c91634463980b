//! The report's plots: SVG documents drawn with plotters from a campaign's [`ReportData`], and
//! their PDFs ([`Plot::pdf`]). [`render`] draws every figure of a report, in a fixed order;
//! `trajectories` draws those of the recorded trials, `outcomes` and `sobol` those of the
//! summary, `canvas` what they share. The figures, the `<metadata>` JSON each SVG carries and
//! the rules its `<polyline>`s follow are specified in `docs/figures.md`.

mod canvas;
pub mod font;
mod outcomes;
mod sobol;
#[cfg(test)]
mod tests;
mod trajectories;

use super::data::{Recording, ReportData};
use outcomes::{margin_fit, settle_cdf, success_heatmap, success_vs_key, sweep_values};
use trajectories::{error_vs_time, image_paths};

/// One rendered plot.
#[derive(Clone, Debug, PartialEq)]
pub struct Plot {
    /// File name, e.g. `p0_error_vs_time.svg`.
    pub file: String,
    pub title: String,
    /// The sweep point it shows; `None` for plots over the whole sweep.
    pub point: Option<usize>,
    /// The SVG document, metadata included.
    pub svg: String,
}

impl Plot {
    /// The PDF's file name: `file` with `.pdf` for `.svg`.
    pub fn pdf_file(&self) -> String {
        let stem = self.file.strip_suffix(".svg").unwrap_or(&self.file);
        format!("{stem}.pdf")
    }

    /// The figure as PDF (see [`font::pdf`]).
    pub fn pdf(&self) -> Result<Vec<u8>, String> {
        font::pdf(&self.svg).map_err(|e| format!("{}: {e}", self.file))
    }
}

/// Most trials drawn in one image-path panel; more would hide each other.
pub const MAX_PATHS: usize = 12;
/// Most vertices of one settle-time CDF line, whatever the number of trials.
pub const CDF_MAX_POINTS: usize = 1000;
/// The lowest error drawn on the log axis of the error plots: below it (zero included) errors are
/// drawn at a floor a decade below the smallest positive error, but never lower than this.
pub const ERROR_FLOOR_PX: f64 = 1e-6;

/// Renders every plot of the report (see `docs/figures.md` for the list and order).
pub fn render(data: &ReportData) -> Result<Vec<Plot>, String> {
    let controllers = data.controllers();
    let points = data.points();
    for r in &data.recordings {
        if r.point >= points.len() {
            return Err(format!(
                "recording {} is at point {}, but summary.json has {} points",
                r.topic(),
                r.point,
                points.len()
            ));
        }
        if !controllers.contains(&r.controller) {
            return Err(format!(
                "recording {}: controller `{}` is not in summary.json",
                r.topic(),
                r.controller
            ));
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
