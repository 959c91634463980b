//! The report's plots: SVG documents drawn with plotters from a campaign's [`ReportData`], and
//! their PDFs.
//!
//! [`render`] returns, in this order:
//!
//! 1. `p{p}_image_paths_{controller}.svg`, for each point and each controller recorded there:
//!    one panel per camera the law reads, the image with v pointing down, and for up to
//!    [`MAX_PATHS`] recorded trials (every `worst` one, then the first ones) the true spot's path,
//!    the straight segment from its start to the target, a start dot and a target cross.
//! 2. `p{p}_error_vs_time.svg`, for each point with recordings: the image error against time,
//!    log y axis, one colour per controller: per law the median (a series) and 5-95 % band (a
//!    `<polygon>`) of its first recorded trials, its worst and first few trials as paths (one
//!    series each), a cross where a failure stopped a recorded trial, and the tolerance (a
//!    guide) when the point has one number for it.
//! 3. `p{p}_settle_cdf.svg`, for each point: per controller, the fraction of all its trials
//!    settled by time t. It tops out at the success rate.
//! 4. `success_vs_{key}.svg`, for each sweep key: success rate against the key's values with
//!    95 % Wilson intervals (bars, guides) and a shaded Wilson band per law (a `<polygon>`, once
//!    for identical laws), pooled over the other keys.
//! 5. `margin_{key}.svg`, for each sweep key with a fitted robustness margin in the summary:
//!    per law the fitted success curve (the better link) with its pointwise 95 % band (a
//!    `<polygon>`), the pooled rates with Wilson intervals, the level, and the margin and its
//!    one-sided bound as guides.
//! 6. `success_heatmap_{controller}.svg`, with two sweep keys or more: success rate over the
//!    first two keys (pooled over the others), printed in each cell.
//! 7. `p{p}_sobol_{controller}.svg`, for a Saltelli design, per point and controller: the
//!    first-order and total Sobol' index of every input as bars with their 95 % intervals as
//!    whiskers (guides), a panel for success and one for the censored settle time.
//!
//! Names are sanitised for file names: anything outside `[A-Za-z0-9_-]` becomes `_`.
//!
//! 1 and 2 are drawn from recordings in `trajectories`, 3 to 6 from the summary's counts and
//! settle times in `outcomes`; `canvas` holds what they share: the document and its metadata,
//! axis ranges, data lines, axes, legends and colours.
//!
//! # Metadata
//!
//! Right after its opening `<svg ...>` tag every document carries
//! `<metadata id="laservs-plot">JSON</metadata>` (the JSON with `&`, `<`, `>` escaped):
//!
//! ```text
//! {"kind": "image_paths" | "error_vs_time" | "settle_cdf" | "success_vs_key" | "margin_fit"
//!          | "success_heatmap" | "sobol_bars",
//!  "panels": [{"x_range": [lo, hi], "y_range": [lo, hi], "log_y": bool, "y_down": bool,
//!              "series": [{"name": "...", "points": N, "pieces": K, "marker": "disc",
//!                          "dash": "9 4"}], "guides": G,
//!              "cells": [{"i": .., "j": .., "x": .., "y": .., "converged": .., "n": ..}],
//!              "plot_px": [w, h]}]}
//! ```
//!
//! There is always a `panels` array, one entry per chart, left to right (a camera each for
//! image paths, one otherwise). `x_range` and `y_range` are the axis ranges as drawn, low value
//! first even where `y_down` (image convention, v growing downwards) reverses the axis; every
//! plotted value lies inside them. `series` are the data lines (paths, error curves, CDFs,
//! success curves): `points` is how many data vertices a series has (its `<polyline>`s drop those
//! within half a pixel of the line through the vertices kept, see `canvas::draw_lines`) and `pieces` how many unbroken runs
//! they make (a path breaks where the spot is not seen, an error curve where it is not finite;
//! errors at or below zero are drawn at a floor, see [`ERROR_FLOOR_PX`]). `guides` counts the
//! straight helper segments (start-to-target segments and error bars).
//!
//! `plot_px` (image panels only) is the plotting area in pixels: its aspect is the data's, so the
//! image is drawn at its true proportions (with its border, a `<rect>`).
//!
//! `cells` only appears in heat maps, whose axes count cells: cell (i, j) is centred on (i, j)
//! and spans ± 0.5, whatever the spacing of the sweep values (ticks are labelled with them), so
//! `x_range` is `[-0.5, nx - 0.5]`. Each cell gives its indices, its values `x` and `y` of the
//! first two keys, and the trials pooled there; cells without trials are left out.
//!
//! # Polylines
//!
//! The document has exactly `Σ pieces + Σ guides` `<polyline>` elements over all panels: each
//! piece and each guide is one plotters `PathElement`, which the SVG backend writes as one
//! `<polyline>` (a guide's has two points). Nothing else is: plotters draws axis lines and tick
//! marks as paths too, so they are made transparent (the backend then writes nothing) and the
//! plot is framed by a `<rect>`; grid lines are `<line>`, markers `<circle>` (dots) or `<line>`
//! (crosses), legend keys (lines and dashes included) and heat-map cells `<rect>`, labels
//! `<text>`. (plotters 0.3 does not re-export what a custom element drawing a `<line>` would need
//! to name.) A law's line (a series with a `marker`) also has a `dash` in the metadata: its
//! pieces' `<polyline>`s carry it as `stroke-dasharray` (none for "", solid).
//!
//! # Layout and print sizes
//!
//! Every document is [`font::WIDTH`] (480) px wide: the title on top (wrapped), the charts, the
//! legend under them. Text is measured with the shipped font ([`font`]); its sizes are chosen
//! for a 3.5-inch column (see [`font::TICK_PX`]). [`Plot::pdf`] gives the PDF of a document.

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

/// Renders every plot of the report (see the module documentation for the list and order).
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
