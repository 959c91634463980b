//! The report's plots: SVG documents drawn with plotters from a campaign's [`ReportData`].
//!
//! [`render`] returns, in this order:
//!
//! 1. `p{p}_image_paths_{controller}.svg`, for each point and each controller recorded there:
//!    one panel per camera the law reads, the image with v pointing down, and for up to
//!    [`MAX_PATHS`] recorded trials (every `worst` one, then the first ones) the true spot's path,
//!    the straight segment from its start to the target, a start dot and a target cross.
//! 2. `p{p}_error_vs_time.svg`, for each point with recordings: the image error of every
//!    recorded trial against time, log y axis, one colour per controller.
//! 3. `p{p}_settle_cdf.svg`, for each point: per controller, the fraction of all its trials
//!    settled by time t. It tops out at the success rate.
//! 4. `success_vs_{key}.svg`, for each sweep key: success rate against the key's values with
//!    95 % Wilson intervals, pooled over the other keys.
//! 5. `success_heatmap_{controller}.svg`, with two sweep keys or more: success rate over the
//!    first two keys (pooled over the others), printed in each cell.
//!
//! Names are sanitised for file names: anything outside `[A-Za-z0-9_-]` becomes `_`.
//!
//! # Metadata
//!
//! Right after its opening `<svg ...>` tag every document carries
//! `<metadata id="laservs-plot">JSON</metadata>` (the JSON with `&`, `<`, `>` escaped):
//!
//! ```text
//! {"kind": "image_paths" | "error_vs_time" | "settle_cdf" | "success_vs_key" | "success_heatmap",
//!  "panels": [{"x_range": [lo, hi], "y_range": [lo, hi], "log_y": bool, "y_down": bool,
//!              "series": [{"name": "...", "points": N, "pieces": K}], "guides": G,
//!              "cells": [{"i": .., "j": .., "x": .., "y": .., "converged": .., "n": ..}]}]}
//! ```
//!
//! There is always a `panels` array, one entry per chart, left to right (a camera each for
//! image paths, one otherwise). `x_range` and `y_range` are the axis ranges as drawn, low value
//! first even where `y_down` (image convention, v growing downwards) reverses the axis; every
//! plotted value lies inside them. `series` are the data lines (paths, error curves, CDFs,
//! success curves): `points` is how many vertices are drawn and `pieces` how many unbroken runs
//! they make (a path breaks where the spot is not seen, an error curve where it is not finite;
//! errors at or below zero are drawn at a floor, see [`ERROR_FLOOR_PX`]). `guides` counts the
//! straight helper segments (start-to-target segments and error bars).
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
//! (crosses), legend swatches and heat-map cells `<rect>`, labels `<text>`. (plotters 0.3 does
//! not re-export what a custom element drawing a `<line>` would need to name.)

use super::data::{Recording, ReportData};
use super::step::{CameraStep, Pixel, StepMessage};
use crate::model::Law;
use crate::stats::{Z95, wilson_interval};
use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::element::IntoDynElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use serde::Serialize;
use serde_json::Value;
use std::ops::Range;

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

/// Most trials drawn in one image-path panel; more would hide each other.
pub const MAX_PATHS: usize = 12;
/// Most vertices of one settle-time CDF line, whatever the number of trials.
pub const CDF_MAX_POINTS: usize = 1000;
/// The lowest error drawn on the log axis of the error plots: below it (zero included) errors are
/// drawn at a floor a decade below the smallest positive error, but never lower than this.
pub const ERROR_FLOOR_PX: f64 = 1e-6;

const SIZE: (u32, u32) = (760, 500);
/// One image-path panel (one camera).
const PANEL_SIZE: (u32, u32) = (500, 520);
const FONT: &str = "sans-serif";

/// Tableau 10: one colour per controller, by its index in `summary.controllers`.
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];
const FIRST_COLOUR: RGBColor = PALETTE[0];
const WORST_COLOUR: RGBColor = PALETTE[3];
const GUIDE_COLOUR: RGBColor = PALETTE[7];

type Area<'b> = DrawingArea<SVGBackend<'b>, Shift>;
type Chart<'a, 'b, X, Y> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<X, Y>>;
/// A tick-label formatter replacing plotters' own.
type TickLabels<'f> = Option<&'f dyn Fn(&f64) -> String>;

#[derive(Serialize)]
struct Meta {
    kind: &'static str,
    panels: Vec<Panel>,
}

#[derive(Serialize)]
struct Panel {
    x_range: [f64; 2],
    y_range: [f64; 2],
    log_y: bool,
    y_down: bool,
    series: Vec<SeriesMeta>,
    guides: usize,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    cells: Vec<CellMeta>,
}

impl Panel {
    fn new(x: Span, y: Span, series: &[Series], guides: usize) -> Self {
        Panel {
            x_range: x.bounds(),
            y_range: y.bounds(),
            log_y: false,
            y_down: false,
            series: series.iter().map(Series::meta).collect(),
            guides,
            cells: Vec::new(),
        }
    }
}

#[derive(Serialize)]
struct SeriesMeta {
    name: String,
    points: usize,
    pieces: usize,
}

#[derive(Serialize)]
struct CellMeta {
    /// Column and row, ascending values of the first and second key.
    i: usize,
    j: usize,
    x: f64,
    y: f64,
    #[serde(flatten)]
    tally: Tally,
}

/// A closed interval of data values: an axis range.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Span {
    lo: f64,
    hi: f64,
}

impl Span {
    const fn new(lo: f64, hi: f64) -> Span {
        Span { lo, hi }
    }

    /// The smallest span holding every finite value; `None` if there is none.
    fn of(values: impl IntoIterator<Item = f64>) -> Option<Span> {
        values
            .into_iter()
            .filter(|v| v.is_finite())
            .fold(None, |s, v| {
                Some(s.map_or(Span::new(v, v), |s: Span| s.union(Span::new(v, v))))
            })
    }

    fn union(self, o: Span) -> Span {
        Span::new(self.lo.min(o.lo), self.hi.max(o.hi))
    }

    fn contains(self, o: Span) -> bool {
        self.lo <= o.lo && o.hi <= self.hi
    }

    /// Widened on both sides, so that no data sits on the frame and a single value still gets
    /// an axis of non-zero length (plotters maps everything to the middle of an empty range).
    fn padded(self) -> Span {
        let m = if self.hi > self.lo {
            0.04 * (self.hi - self.lo)
        } else {
            (0.05 * self.lo.abs()).max(0.5)
        };
        Span::new(self.lo - m, self.hi + m)
    }

    /// `padded` for a log axis (`lo > 0`): a factor instead of a margin.
    fn padded_log(self) -> Span {
        Span::new(self.lo / 1.5, self.hi * 1.5)
    }

    /// `self`, widened to hold `data` if it does not already.
    fn cover(self, data: Option<Span>) -> Span {
        match data {
            Some(d) if !self.contains(d) => self.union(d).padded(),
            _ => self,
        }
    }

    fn range(self) -> Range<f64> {
        self.lo..self.hi
    }

    fn bounds(self) -> [f64; 2] {
        [self.lo, self.hi]
    }
}

/// One data line, split into the unbroken pieces it is drawn as.
struct Series {
    name: String,
    pieces: Vec<Vec<(f64, f64)>>,
}

impl Series {
    /// Breaks the line at every `None` and every non-finite point.
    fn new(name: String, points: impl IntoIterator<Item = Option<(f64, f64)>>) -> Self {
        let points: Vec<_> = points.into_iter().map(|p| p.filter(finite)).collect();
        let pieces = points
            .split(Option::is_none)
            .filter(|piece| !piece.is_empty())
            .map(|piece| piece.iter().flatten().copied().collect())
            .collect();
        Series { name, pieces }
    }

    fn points(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.pieces.iter().flatten().copied()
    }

    fn meta(&self) -> SeriesMeta {
        SeriesMeta {
            name: self.name.clone(),
            points: self.pieces.iter().map(Vec::len).sum(),
            pieces: self.pieces.len(),
        }
    }
}

fn finite(p: &(f64, f64)) -> bool {
    p.0.is_finite() && p.1.is_finite()
}

fn xs(series: &[Series]) -> impl Iterator<Item = f64> + '_ {
    series.iter().flat_map(|s| s.points().map(|p| p.0))
}

fn ys(series: &[Series]) -> impl Iterator<Item = f64> + '_ {
    series.iter().flat_map(|s| s.points().map(|p| p.1))
}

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
    if keys.len() >= 2 {
        for name in &controllers {
            plots.push(success_heatmap(data, &keys, &values, name)?);
        }
    }
    Ok(plots)
}

fn image_paths(
    data: &ReportData,
    p: usize,
    controller: &str,
    recs: &[&Recording],
) -> Result<Plot, String> {
    let law = Law::ALL
        .iter()
        .find(|l| l.name() == controller)
        .ok_or_else(|| format!("unknown controller `{controller}`"))?;
    let cameras = law.cameras_used();
    let sizes = data.image_sizes.get(..cameras).ok_or_else(|| {
        format!("{controller} reads {cameras} cameras, but no image size is known for each")
    })?;
    let chosen = choose_paths(recs);
    let title = format!("{}: image paths, {controller}", point_label(data, p));
    let size = (PANEL_SIZE.0 * cameras as u32, PANEL_SIZE.1);
    plot(
        format!("p{p}_image_paths_{}.svg", file_part(controller)),
        title,
        Some(p),
        "image_paths",
        size,
        |area| {
            let mut panels = Vec::new();
            for (cam, (panel, &[width, height])) in area
                .split_evenly((1, cameras))
                .iter()
                .zip(sizes)
                .enumerate()
            {
                panels.push(image_panel(panel, cam, [width, height], &chosen)?);
            }
            Ok(panels)
        },
    )
}

/// Every `worst` trial and then the first ones, at most [`MAX_PATHS`], the worst ones last so
/// that they are drawn on top.
fn choose_paths<'r>(recs: &[&'r Recording]) -> Vec<&'r Recording> {
    let worst = recs.iter().filter(|r| r.is_worst());
    let others = recs.iter().filter(|r| !r.is_worst());
    let mut chosen: Vec<&Recording> = worst.chain(others).take(MAX_PATHS).copied().collect();
    chosen.sort_by_key(|r| r.is_worst());
    chosen
}

fn image_panel(
    area: &Area,
    cam: usize,
    [width, height]: [f64; 2],
    recs: &[&Recording],
) -> Result<Panel, String> {
    let seen = |s: &StepMessage, which: fn(&CameraStep) -> Option<Pixel>| {
        s.cameras
            .get(cam)
            .and_then(which)
            .map(|p| (p.u, p.v))
            .filter(finite)
    };
    let paths: Vec<Series> = recs
        .iter()
        .map(|r| {
            let name = format!("trial {} ({})", r.trial, r.reasons.join("+"));
            Series::new(name, r.steps.iter().map(|s| seen(s, |c| c.truth)))
        })
        .collect();
    let first = |r: &Recording, which: fn(&CameraStep) -> Option<Pixel>| {
        r.steps.first().and_then(|s| seen(s, which))
    };
    let starts: Vec<_> = recs.iter().filter_map(|r| first(r, |c| c.truth)).collect();
    let targets: Vec<_> = recs.iter().filter_map(|r| first(r, |c| c.target)).collect();
    // Start-to-target segments, where both ends are seen.
    let guides: Vec<_> = recs
        .iter()
        .filter_map(|r| Some((first(r, |c| c.truth)?, first(r, |c| c.target)?)))
        .collect();

    let marks = starts.iter().chain(&targets);
    let x = Span::new(0.0, width).cover(Span::of(xs(&paths).chain(marks.clone().map(|p| p.0))));
    let y = Span::new(0.0, height).cover(Span::of(ys(&paths).chain(marks.map(|p| p.1))));
    let mut chart = chart(area, Some(&format!("camera {cam}")), x.range(), y.hi..y.lo)?;
    axes(&mut chart, "u (px)", "v (px)", [None, None])?;

    let guide_style = GUIDE_COLOUR.mix(0.8).stroke_width(1);
    chart
        .draw_series(
            guides
                .iter()
                .map(|&(a, b)| PathElement::new(vec![a, b], guide_style)),
        )
        .map_err(drawing)?;
    for (path, r) in paths.iter().zip(recs) {
        let style = if r.is_worst() {
            WORST_COLOUR.stroke_width(2)
        } else {
            FIRST_COLOUR.mix(0.8).stroke_width(1)
        };
        draw_lines(&mut chart, path, style)?;
    }
    chart
        .draw_series(starts.iter().map(|&p| Circle::new(p, 3, BLACK.filled())))
        .map_err(drawing)?;
    chart
        .draw_series(
            targets
                .iter()
                .map(|&p| Cross::new(p, 5, BLACK.stroke_width(2))),
        )
        .map_err(drawing)?;

    // One legend, in the first panel: the others show the same trials.
    if cam == 0 {
        if recs.iter().any(|r| !r.is_worst()) {
            legend_entry(&mut chart, "first trials", swatch(FIRST_COLOUR))?;
        }
        if recs.iter().any(|r| r.is_worst()) {
            legend_entry(&mut chart, "worst trial", swatch(WORST_COLOUR))?;
        }
        legend_entry(&mut chart, "straight to target", swatch(GUIDE_COLOUR))?;
        legend_entry(&mut chart, "start", |(x, y)| {
            Circle::new((x + 7, y), 3, BLACK.filled())
        })?;
        legend_entry(&mut chart, "target", |(x, y)| {
            Cross::new((x + 7, y), 4, BLACK.stroke_width(2))
        })?;
        legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    }
    Ok(Panel {
        y_down: true,
        ..Panel::new(x, y, &paths, guides.len())
    })
}

fn error_vs_time(data: &ReportData, p: usize, recs: &[&Recording]) -> Result<Plot, String> {
    let controllers = data.controllers();
    // A log axis has no place for errors at or below zero: they sit on the floor, at the bottom.
    let smallest = recs
        .iter()
        .flat_map(|r| &r.steps)
        .map(|s| s.error_px)
        .filter(|e| e.is_finite() && *e > 0.0)
        .fold(f64::INFINITY, f64::min);
    let floor = if smallest.is_finite() {
        (smallest / 10.0).max(ERROR_FLOOR_PX)
    } else {
        ERROR_FLOOR_PX
    };
    let series: Vec<Series> = recs
        .iter()
        .map(|r| {
            let pts = r.steps.iter().map(|s| {
                // A non-finite error breaks the line.
                s.error_px
                    .is_finite()
                    .then_some((s.t, s.error_px.max(floor)))
            });
            Series::new(format!("{} trial {}", r.controller, r.trial), pts)
        })
        .collect();
    let x = Span::of(xs(&series))
        .unwrap_or(Span::new(0.0, 1.0))
        .padded();
    let y = Span::of(ys(&series))
        .unwrap_or(Span::new(floor, 1.0))
        .padded_log();
    plot(
        format!("p{p}_error_vs_time.svg"),
        format!("{}: image error vs time", point_label(data, p)),
        Some(p),
        "error_vs_time",
        SIZE,
        |area| {
            let mut chart = chart(area, None, x.range(), y.range().log_scale())?;
            axes(
                &mut chart,
                "t (s)",
                "error px (log)",
                [None, Some(&log_tick)],
            )?;
            for (s, r) in series.iter().zip(recs) {
                let c = index_of(&controllers, &r.controller)?;
                draw_lines(&mut chart, s, colour(c).mix(0.8).stroke_width(1))?;
            }
            for (c, name) in controllers.iter().enumerate() {
                if recs.iter().any(|r| &r.controller == name) {
                    legend_entry(&mut chart, name, swatch(colour(c)))?;
                }
            }
            legend(&mut chart, SeriesLabelPosition::UpperRight)?;
            Ok(vec![Panel {
                log_y: true,
                ..Panel::new(x, y, &series, 0)
            }])
        },
    )
}

fn settle_cdf(data: &ReportData, p: usize, recs: &[&Recording]) -> Result<Plot, String> {
    let controllers = data.controllers();
    let row = data
        .settle
        .get(p)
        .ok_or_else(|| format!("no settle times for point {p}"))?;
    let settle = |c: usize| {
        row.get(c)
            .ok_or_else(|| format!("no settle times for {} at point {p}", controllers[c]))
    };
    // The simulated duration, as far as the data tell: the latest settle time or recorded step.
    let times = (0..controllers.len())
        .map(|c| settle(c).map(|s| s.times.iter().copied()))
        .collect::<Result<Vec<_>, _>>()?;
    let last_steps = recs.iter().filter_map(|r| r.steps.last().map(|s| s.t));
    let end = times
        .into_iter()
        .flatten()
        .chain(last_steps)
        .filter(|t| t.is_finite())
        .fold(0.0, f64::max);
    let end = if end > 0.0 { end } else { 1.0 };
    let mut series = Vec::new();
    for (c, name) in controllers.iter().enumerate() {
        let s = settle(c)?;
        if s.times.len() as u64 > s.trials {
            return Err(format!(
                "{name} at point {p}: {} settle times for {} trials",
                s.times.len(),
                s.trials
            ));
        }
        let steps = cdf_steps(&s.times, s.trials, end);
        series.push(Series::new(name.clone(), steps.into_iter().map(Some)));
    }
    let x = Span::of(xs(&series))
        .unwrap_or(Span::new(0.0, end))
        .padded();
    let y = Span::new(0.0, 1.0).padded();
    plot(
        format!("p{p}_settle_cdf.svg"),
        format!(
            "{}: fraction of trials settled by time t",
            point_label(data, p)
        ),
        Some(p),
        "settle_cdf",
        SIZE,
        |area| {
            let mut chart = chart(area, None, x.range(), y.range())?;
            axes(
                &mut chart,
                "t (s)",
                "fraction of trials settled",
                [None, None],
            )?;
            for (c, s) in series.iter().enumerate() {
                draw_lines(&mut chart, s, colour(c).stroke_width(2))?;
                legend_entry(&mut chart, &s.name, swatch(colour(c)))?;
            }
            legend(&mut chart, SeriesLabelPosition::LowerRight)?;
            Ok(vec![Panel::new(x, y, &series, 0)])
        },
    )
}

/// The vertices of the step line of `#{times ≤ t} / trials`, from t = 0 to `end`.
///
/// With many settled trials it steps only at K ≤ ([`CDF_MAX_POINTS`] − 2) / 2 evenly spaced
/// order statistics (the j-th smallest time, j = ⌈iM/K⌉): the line is still a step function,
/// exact at each step's top and below the full CDF by less than 1/K in between.
fn cdf_steps(times: &[f64], trials: u64, end: f64) -> Vec<(f64, f64)> {
    let mut sorted: Vec<f64> = times.iter().copied().filter(|t| t.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let m = sorted.len();
    let k = m.min((CDF_MAX_POINTS - 2) / 2);
    let mut steps = vec![(0.0, 0.0)];
    let mut level = 0.0;
    for i in 1..=k {
        let j = (i * m).div_ceil(k);
        let t = sorted[j - 1];
        steps.push((t, level));
        level = j as f64 / trials as f64;
        steps.push((t, level));
    }
    steps.push((end, level));
    steps
}

/// Converged and run trials.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
struct Tally {
    converged: u64,
    n: u64,
}

impl Tally {
    fn of(data: &ReportData, p: usize, controller: &str) -> Result<Tally, String> {
        let c = &data.points()[p]["controllers"][controller];
        let count = |field: &str| {
            c[field].as_u64().ok_or_else(|| {
                format!("summary.json: points[{p}].controllers.{controller}.{field} is not a count")
            })
        };
        let t = Tally {
            converged: count("converged")?,
            n: count("n")?,
        };
        if t.converged > t.n {
            return Err(format!(
                "summary.json: {controller} at point {p} converged {} times in {} trials",
                t.converged, t.n
            ));
        }
        Ok(t)
    }

    fn add(self, o: Tally) -> Tally {
        Tally {
            converged: self.converged + o.converged,
            n: self.n + o.n,
        }
    }

    fn rate(self) -> f64 {
        self.converged as f64 / self.n as f64
    }
}

/// `values[p][k]`: the value of sweep key `k` at point `p`.
fn sweep_values(points: &[Value], keys: &[String]) -> Result<Vec<Vec<f64>>, String> {
    points
        .iter()
        .enumerate()
        .map(|(p, point)| {
            keys.iter()
                .map(|k| {
                    point["sweep"][k].as_f64().ok_or_else(|| {
                        format!("summary.json: points[{p}].sweep has no number for `{k}`")
                    })
                })
                .collect()
        })
        .collect()
}

/// The distinct values, ascending.
fn distinct(values: impl IntoIterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = values.into_iter().collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// `controller`'s trials summed over the points where each key `k` of `at` has value `v`.
fn pooled(
    data: &ReportData,
    values: &[Vec<f64>],
    controller: &str,
    at: &[(usize, f64)],
) -> Result<Tally, String> {
    let mut sum = Tally::default();
    for (p, point) in values.iter().enumerate() {
        if at.iter().all(|&(k, v)| point[k] == v) {
            sum = sum.add(Tally::of(data, p, controller)?);
        }
    }
    Ok(sum)
}

fn success_vs_key(
    data: &ReportData,
    keys: &[String],
    values: &[Vec<f64>],
    k: usize,
) -> Result<Plot, String> {
    let controllers = data.controllers();
    let xs_k = distinct(values.iter().map(|v| v[k]));
    let mut series = Vec::new();
    // `bars[c]`: (value, low, high) of each drawn point of controller c.
    let mut bars: Vec<Vec<(f64, f64, f64)>> = Vec::new();
    for name in &controllers {
        let (mut pts, mut b) = (Vec::new(), Vec::new());
        for &v in &xs_k {
            let t = pooled(data, values, name, &[(k, v)])?;
            if t.n == 0 {
                pts.push(None);
                continue;
            }
            let (lo, hi) = wilson_interval(t.converged, t.n, Z95);
            pts.push(Some((v, t.rate())));
            b.push((v, lo, hi));
        }
        series.push(Series::new(name.clone(), pts));
        bars.push(b);
    }
    let key = &keys[k];
    let pooled_note = if keys.len() > 1 {
        " (pooled over the other keys)"
    } else {
        ""
    };
    let x = Span::of(xs_k.iter().copied())
        .unwrap_or(Span::new(0.0, 1.0))
        .padded();
    let y = Span::new(0.0, 1.0).padded();
    plot(
        format!("success_vs_{}.svg", file_part(key)),
        format!("Success rate vs {key}{pooled_note}, 95 % Wilson intervals"),
        None,
        "success_vs_key",
        SIZE,
        |area| {
            let mut chart = chart(area, None, x.range(), y.range())?;
            axes(&mut chart, key, "success rate", [None, None])?;
            for (c, (s, b)) in series.iter().zip(&bars).enumerate() {
                chart
                    .draw_series(b.iter().map(|&(v, lo, hi)| {
                        PathElement::new(vec![(v, lo), (v, hi)], colour(c).stroke_width(1))
                    }))
                    .map_err(drawing)?;
                draw_lines(&mut chart, s, colour(c).stroke_width(2))?;
                chart
                    .draw_series(s.points().map(|p| Circle::new(p, 3, colour(c).filled())))
                    .map_err(drawing)?;
                legend_entry(&mut chart, &s.name, swatch(colour(c)))?;
            }
            legend(&mut chart, SeriesLabelPosition::LowerLeft)?;
            let guides = bars.iter().map(Vec::len).sum();
            Ok(vec![Panel::new(x, y, &series, guides)])
        },
    )
}

fn success_heatmap(
    data: &ReportData,
    keys: &[String],
    values: &[Vec<f64>],
    controller: &str,
) -> Result<Plot, String> {
    let (xv, yv) = (
        distinct(values.iter().map(|v| v[0])),
        distinct(values.iter().map(|v| v[1])),
    );
    let mut cells = Vec::new();
    for (i, &x) in xv.iter().enumerate() {
        for (j, &y) in yv.iter().enumerate() {
            let t = pooled(data, values, controller, &[(0, x), (1, y)])?;
            if t.n > 0 {
                cells.push(CellMeta {
                    i,
                    j,
                    x,
                    y,
                    tally: t,
                });
            }
        }
    }
    // Cell i spans i ± 0.5 whatever the spacing of the values (sweeps are often uneven).
    let cell_span = |n: usize| Span::new(-0.5, n as f64 - 0.5);
    let (x, y) = (cell_span(xv.len()), cell_span(yv.len()));
    let pooled_note = if keys.len() > 2 {
        " (pooled over the other keys)"
    } else {
        ""
    };
    plot(
        format!("success_heatmap_{}.svg", file_part(controller)),
        format!(
            "Success rate of {controller} over {} and {}{pooled_note}",
            keys[0], keys[1]
        ),
        None,
        "success_heatmap",
        SIZE,
        |area| {
            let mut chart = chart(area, None, x.range(), y.range())?;
            let (x_ticks, y_ticks) = (cell_ticks(&xv), cell_ticks(&yv));
            axes(
                &mut chart,
                &keys[0],
                &keys[1],
                [Some(&x_ticks), Some(&y_ticks)],
            )?;
            chart
                .draw_series(cells.iter().map(|c| {
                    let (x, y) = (c.i as f64, c.j as f64);
                    Rectangle::new(
                        [(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)],
                        rate_colour(c.tally.rate()).filled(),
                    )
                }))
                .map_err(drawing)?;
            let text = (FONT, 14)
                .into_font()
                .color(&BLACK)
                .pos(Pos::new(HPos::Center, VPos::Center));
            chart
                .draw_series(cells.iter().map(|c| {
                    let at = (c.i as f64, c.j as f64);
                    Text::new(format!("{:.3}", c.tally.rate()), at, text.clone())
                }))
                .map_err(drawing)?;
            Ok(vec![Panel {
                cells,
                ..Panel::new(x, y, &[], 0)
            }])
        },
    )
}

/// Tick labels of a heat-map axis: the value at each cell index, nothing between cells.
fn cell_ticks(values: &[f64]) -> impl Fn(&f64) -> String + '_ {
    |v| {
        let i = v.round();
        match values.get(i as usize) {
            Some(value) if (v - i).abs() < 1e-9 && i >= 0.0 => format!("{value}"),
            _ => String::new(),
        }
    }
}

/// Tick labels of a log axis: plotters prints its powers of ten as computed (9.999999999e-5).
fn log_tick(v: &f64) -> String {
    if (1e-3..1e4).contains(&v.abs()) {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.0e}")
    }
}

/// Red (0) through yellow (0.5) to green (1), ColorBrewer's RdYlGn ends.
fn rate_colour(rate: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 3] = [
        (215.0, 48.0, 39.0),
        (254.0, 224.0, 139.0),
        (26.0, 152.0, 80.0),
    ];
    let r = rate.clamp(0.0, 1.0) * 2.0;
    let (a, b, f) = if r <= 1.0 {
        (STOPS[0], STOPS[1], r)
    } else {
        (STOPS[1], STOPS[2], r - 1.0)
    };
    let mix = |a: f64, b: f64| (a + (b - a) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

// ---- drawing helpers shared by the plots ----

fn drawing(e: impl std::fmt::Display) -> String {
    format!("drawing a plot: {e}")
}

/// Draws a titled SVG document with `draw` and inserts the metadata of the panels it returns.
fn plot(
    file: String,
    title: String,
    point: Option<usize>,
    kind: &'static str,
    size: (u32, u32),
    draw: impl FnOnce(&Area) -> Result<Vec<Panel>, String>,
) -> Result<Plot, String> {
    let mut svg = String::new();
    let panels = {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(drawing)?;
        // A long sweep description must still fit: the title shrinks to the width.
        let (width, _) = root
            .estimate_text_size(&title, &(FONT, 20).into_font().into())
            .map_err(drawing)?;
        let font =
            (20.0 * f64::from(size.0.saturating_sub(20)) / f64::from(width.max(1))).min(20.0);
        let area = root.titled(&title, (FONT, font)).map_err(drawing)?;
        let panels = draw(&area)?;
        root.present().map_err(drawing)?;
        panels
    };
    let json = serde_json::to_string(&Meta { kind, panels }).map_err(drawing)?;
    let json = json
        .replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;");
    // Attribute values are escaped, so the first `>` closes the `<svg ...>` tag.
    let end = svg.find('>').ok_or("plotters wrote no <svg> tag")? + 1;
    svg.insert_str(
        end,
        &format!("\n<metadata id=\"laservs-plot\">{json}</metadata>"),
    );
    Ok(Plot {
        file,
        title,
        point,
        svg,
    })
}

fn chart<'a, 'b, X: AsRangedCoord, Y: AsRangedCoord>(
    area: &'a Area<'b>,
    caption: Option<&str>,
    x: X,
    y: Y,
) -> Result<Chart<'a, 'b, X::CoordDescType, Y::CoordDescType>, String> {
    let mut builder = ChartBuilder::on(area);
    if let Some(c) = caption {
        builder.caption(c, (FONT, 16));
    }
    builder
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(65)
        .build_cartesian_2d(x, y)
        .map_err(drawing)
}

/// Grid, tick labels (plotters' own unless `ticks` gives x and y formatters) and axis
/// descriptions, and a frame.
fn axes<X, Y>(
    chart: &mut Chart<'_, '_, X, Y>,
    x_desc: &str,
    y_desc: &str,
    ticks: [TickLabels; 2],
) -> Result<(), String>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    // Axis lines and tick marks would be `<polyline>`s, which are kept for data (see the module
    // documentation): transparent, the SVG backend skips them; a rectangle frames the plot.
    let mut mesh = chart.configure_mesh();
    mesh.axis_style(TRANSPARENT)
        .max_light_lines(4)
        .x_desc(x_desc)
        .y_desc(y_desc);
    if let Some(x) = ticks[0] {
        mesh.x_label_formatter(x);
    }
    if let Some(y) = ticks[1] {
        mesh.y_label_formatter(y);
    }
    mesh.draw().map_err(drawing)?;
    let frame = chart.plotting_area().strip_coord_spec();
    let (w, h) = frame.dim_in_pixel();
    frame
        .draw(&Rectangle::new(
            [(0, 0), (w as i32 - 1, h as i32 - 1)],
            BLACK,
        ))
        .map_err(drawing)
}

/// One `<polyline>` per piece.
fn draw_lines<CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'_, SVGBackend<'_>, CT>,
    series: &Series,
    style: ShapeStyle,
) -> Result<(), String> {
    chart
        .draw_series(
            series
                .pieces
                .iter()
                .map(|p| PathElement::new(p.clone(), style)),
        )
        .map_err(drawing)?;
    Ok(())
}

/// A legend entry of its own (an empty series), so that the legend does not depend on which
/// data series happen to be drawn first.
fn legend_entry<'a, 'b, CT, E>(
    chart: &mut ChartContext<'a, SVGBackend<'b>, CT>,
    name: &str,
    glyph: impl Fn((i32, i32)) -> E + 'a,
) -> Result<(), String>
where
    CT: CoordTranslate<From = (f64, f64)>,
    E: IntoDynElement<'a, SVGBackend<'b>, (i32, i32)>,
{
    chart
        .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
        .map_err(drawing)?
        .label(name)
        .legend(glyph);
    Ok(())
}

/// A legend swatch: a rectangle, not a line (see "Polylines" in the module documentation).
fn swatch(c: RGBColor) -> impl Fn((i32, i32)) -> Rectangle<(i32, i32)> {
    move |(x, y)| Rectangle::new([(x, y - 3), (x + 14, y + 3)], c.filled())
}

fn legend<'a, 'b: 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, SVGBackend<'b>, CT>,
    at: SeriesLabelPosition,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .position(at)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, 13))
        .draw()
        .map_err(drawing)
}

fn colour(controller: usize) -> RGBColor {
    PALETTE[controller % PALETTE.len()]
}

fn index_of(controllers: &[String], name: &str) -> Result<usize, String> {
    controllers
        .iter()
        .position(|c| c == name)
        .ok_or_else(|| format!("controller `{name}` is not in summary.json"))
}

/// `point 3 (key = 0.5, other = 2)`.
fn point_label(data: &ReportData, p: usize) -> String {
    let sweep: Vec<String> = data.points()[p]["sweep"]
        .as_object()
        .into_iter()
        .flatten()
        .map(|(k, v)| format!("{k} = {v}"))
        .collect();
    if sweep.is_empty() {
        format!("Point {p}")
    } else {
        format!("Point {p} ({})", sweep.join(", "))
    }
}

/// `s` with everything outside `[A-Za-z0-9_-]` replaced by `_`.
fn file_part(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::data::SettleTimes;
    use crate::report::step::Xyz;
    use serde_json::json;

    const CONTROLLERS: [&str; 2] = ["standard", "trifocal"];
    const SIZES: [[f64; 2]; 2] = [[640.0, 480.0], [800.0, 600.0]];
    const A: [f64; 2] = [0.0, 1.0];
    const B: [f64; 3] = [0.1, 0.5, 2.0];

    fn px(p: Option<(f64, f64)>) -> Option<Pixel> {
        p.map(|(u, v)| Pixel { u, v })
    }

    /// 40 steps from `start` towards `target` in each camera; `tweak` edits each step.
    fn recording(
        point: usize,
        trial: u32,
        controller: &str,
        reasons: &[&str],
        start: [(f64, f64); 2],
        tweak: impl Fn(&mut StepMessage),
    ) -> Recording {
        let target = [(320.0, 240.0), (400.0, 300.0)];
        let steps = (0..40u32)
            .map(|k| {
                let t = f64::from(k) * 0.02;
                let f = 1.0 - (-6.0 * t).exp();
                let at = |c: usize| {
                    let (s, g) = (start[c], target[c]);
                    // A curved path: the paper's laws do not all move in a straight line.
                    let bow = 30.0 * f * (1.0 - f);
                    (s.0 + (g.0 - s.0) * f + bow, s.1 + (g.1 - s.1) * f - bow)
                };
                let mut s = StepMessage {
                    k,
                    t,
                    error_px: 200.0 * (-6.0 * t).exp(),
                    error_mm: 0.0,
                    cameras: (0..2)
                        .map(|c| CameraStep {
                            truth: px(Some(at(c))),
                            measured: px(Some(at(c))),
                            target: px(Some(target[c])),
                        })
                        .collect(),
                    z: Xyz {
                        x: 0.0,
                        y: 0.0,
                        z: 1.0,
                    },
                    omega: None,
                    state: "running".into(),
                };
                tweak(&mut s);
                s
            })
            .collect();
        Recording {
            point,
            trial,
            controller: controller.into(),
            reasons: reasons.iter().map(|r| r.to_string()).collect(),
            steps,
        }
    }

    /// Two controllers, a 2 x 3 sweep over `perturb.a` and `noise px`, recordings at points 0
    /// and 4: paths broken where the spot is unseen or not finite, errors at and below zero.
    fn synthetic() -> ReportData {
        let mut points = Vec::new();
        let mut settle = Vec::new();
        for (i, a) in A.iter().enumerate() {
            for (j, b) in B.iter().enumerate() {
                let p = 3 * i + j;
                let mut cs = serde_json::Map::new();
                let mut row = Vec::new();
                for (c, name) in CONTROLLERS.iter().enumerate() {
                    let n = 20 + p as u64;
                    let converged = n - (2 * p + 5 * c) as u64;
                    cs.insert(
                        name.to_string(),
                        json!({"n": n, "converged": converged,
                               "success_rate": converged as f64 / n as f64}),
                    );
                    row.push(SettleTimes {
                        trials: n,
                        times: (0..converged)
                            .map(|k| 0.2 + 0.013 * k as f64 + 0.1 * c as f64)
                            .collect(),
                    });
                }
                points.push(json!({"sweep": {"perturb.a": a, "noise px": b}, "controllers": cs}));
                settle.push(row);
            }
        }
        let mut recordings = Vec::new();
        for point in [0, 4] {
            for name in CONTROLLERS {
                let start = [(100.0, 80.0), (700.0, 90.0)];
                recordings.push(recording(point, 0, name, &["first"], start, |s| {
                    if s.k == 10 {
                        s.cameras[0].truth = None;
                        s.error_px = f64::NAN;
                    }
                    if s.k == 20 {
                        s.cameras[1].truth = px(Some((f64::NAN, 3.0)));
                    }
                }));
                recordings.push(recording(
                    point,
                    1,
                    name,
                    &["first"],
                    [(500.0, 400.0), (50.0, 500.0)],
                    |s| {
                        if s.k == 39 {
                            s.error_px = 0.0;
                        }
                    },
                ));
                recordings.push(recording(
                    point,
                    9,
                    name,
                    &["worst"],
                    [(20.0, 460.0), (780.0, 580.0)],
                    |s| {
                        if s.k == 38 {
                            s.error_px = -1.0;
                        }
                    },
                ));
            }
        }
        ReportData {
            summary: json!({"controllers": CONTROLLERS, "points": points}),
            recordings,
            settle,
            image_sizes: SIZES.to_vec(),
        }
    }

    struct Parsed {
        meta: Value,
        polylines: usize,
        texts: Vec<String>,
    }

    fn parse(plot: &Plot) -> Parsed {
        let doc = roxmltree::Document::parse(&plot.svg)
            .unwrap_or_else(|e| panic!("{}: not XML: {e}", plot.file));
        let root = doc.root_element();
        let meta = root.first_element_child().expect("a child");
        assert_eq!(meta.tag_name().name(), "metadata", "{}", plot.file);
        assert_eq!(meta.attribute("id"), Some("laservs-plot"));
        let meta: Value = serde_json::from_str(meta.text().expect("JSON")).expect("valid JSON");
        let named = |n: &'static str| root.descendants().filter(move |e| e.has_tag_name(n));
        Parsed {
            meta,
            polylines: named("polyline").count(),
            texts: named("text")
                .filter_map(|t| t.text())
                .map(|t| t.trim().to_string())
                .collect(),
        }
    }

    fn range(v: &Value) -> [f64; 2] {
        [v[0].as_f64().expect("lo"), v[1].as_f64().expect("hi")]
    }

    /// Asserts that `r` holds every finite value of `values`; returns how many it checked.
    fn holds(r: &Value, values: impl IntoIterator<Item = f64>, what: &str) -> usize {
        let [lo, hi] = range(r);
        assert!(lo < hi, "{what}: empty range [{lo}, {hi}]");
        let mut n = 0;
        for v in values.into_iter().filter(|v| v.is_finite()) {
            assert!(lo <= v && v <= hi, "{what}: {v} outside [{lo}, {hi}]");
            n += 1;
        }
        n
    }

    #[test]
    fn renders_the_expected_files_in_order() {
        let plots = render(&synthetic()).unwrap();
        let mut expected = Vec::new();
        for p in [0, 4] {
            for c in CONTROLLERS {
                expected.push(format!("p{p}_image_paths_{c}.svg"));
            }
        }
        expected.extend([0, 4].map(|p| format!("p{p}_error_vs_time.svg")));
        expected.extend((0..6).map(|p| format!("p{p}_settle_cdf.svg")));
        expected.extend([
            "success_vs_perturb_a.svg".into(),
            "success_vs_noise_px.svg".into(),
        ]);
        expected.extend(CONTROLLERS.map(|c| format!("success_heatmap_{c}.svg")));
        let files: Vec<&str> = plots.iter().map(|p| p.file.as_str()).collect();
        assert_eq!(files, expected);
        for plot in &plots {
            let per_point = !plot.file.starts_with("success_");
            assert_eq!(plot.point.is_some(), per_point, "{}", plot.file);
        }
    }

    #[test]
    fn every_svg_is_well_formed_labelled_and_counts_its_polylines() {
        let data = synthetic();
        for plot in render(&data).unwrap() {
            let parsed = parse(&plot);
            let panels = parsed.meta["panels"].as_array().expect("panels");
            let counted: u64 = panels
                .iter()
                .map(|p| {
                    let pieces: u64 = p["series"]
                        .as_array()
                        .expect("series")
                        .iter()
                        .map(|s| s["pieces"].as_u64().expect("pieces"))
                        .sum();
                    pieces + p["guides"].as_u64().expect("guides")
                })
                .sum();
            assert_eq!(parsed.polylines as u64, counted, "{}", plot.file);
            assert_eq!(
                plot.svg.matches("http").count(),
                1,
                "{}: only xmlns",
                plot.file
            );
            assert!(parsed.texts.contains(&plot.title), "{}: title", plot.file);
            let label = |l: &str| parsed.texts.iter().any(|t| t == l);
            let (x, y) = match parsed.meta["kind"].as_str().expect("kind") {
                "image_paths" => ("u (px)", "v (px)"),
                "error_vs_time" => ("t (s)", "error px (log)"),
                "settle_cdf" => ("t (s)", "fraction of trials settled"),
                "success_vs_key" => ("", "success rate"),
                "success_heatmap" => ("perturb.a", "noise px"),
                k => panic!("unknown kind {k}"),
            };
            assert!(x.is_empty() || label(x), "{}: x label", plot.file);
            assert!(label(y), "{}: y label", plot.file);
            let legend: &[&str] = match parsed.meta["kind"].as_str() {
                Some("image_paths") => &["first trials", "worst trial", "start", "target"],
                Some("error_vs_time" | "settle_cdf" | "success_vs_key") => &CONTROLLERS,
                _ => &[],
            };
            for l in legend {
                assert!(label(l), "{}: legend entry {l}", plot.file);
            }
        }
    }

    #[test]
    fn ranges_hold_every_plotted_input_value() {
        let data = synthetic();
        let recs = |p: usize, c: Option<&'static str>| {
            data.recordings
                .iter()
                .filter(move |r| r.point == p && c.is_none_or(|c| r.controller == c))
        };
        let mut checked = 0;
        for plot in render(&data).unwrap() {
            let meta = parse(&plot).meta;
            let panels = meta["panels"].as_array().unwrap();
            let f = &plot.file;
            match meta["kind"].as_str().unwrap() {
                "image_paths" => {
                    let p = plot.point.unwrap();
                    let c = CONTROLLERS
                        .iter()
                        .find(|c| f.ends_with(&format!("_{c}.svg")))
                        .unwrap();
                    let cams = if *c == "trifocal" { 2 } else { 1 };
                    assert_eq!(panels.len(), cams, "{f}");
                    for (cam, panel) in panels.iter().enumerate() {
                        assert_eq!(panel["y_down"], true);
                        let pixels: Vec<Pixel> = recs(p, Some(c))
                            .flat_map(|r| &r.steps)
                            .flat_map(|s| [s.cameras[cam].truth, s.cameras[cam].target])
                            .flatten()
                            .collect();
                        let [w, h] = SIZES[cam];
                        checked += holds(
                            &panel["x_range"],
                            pixels.iter().map(|p| p.u).chain([0.0, w]),
                            f,
                        );
                        checked += holds(
                            &panel["y_range"],
                            pixels.iter().map(|p| p.v).chain([0.0, h]),
                            f,
                        );
                        assert_eq!(
                            panel["series"].as_array().unwrap().len(),
                            recs(p, Some(c)).count()
                        );
                    }
                }
                "error_vs_time" => {
                    let p = plot.point.unwrap();
                    let [panel] = panels.as_slice() else {
                        panic!("{f}: one panel")
                    };
                    assert_eq!(panel["log_y"], true, "{f}");
                    let steps = || recs(p, None).flat_map(|r| &r.steps);
                    checked += holds(&panel["x_range"], steps().map(|s| s.t), f);
                    let positive = || steps().map(|s| s.error_px).filter(|e| *e > 0.0);
                    checked += holds(&panel["y_range"], positive(), f);
                    // Errors at or below zero are drawn a decade below the smallest positive one.
                    assert!(steps().any(|s| s.error_px <= 0.0));
                    let smallest = positive().fold(f64::INFINITY, f64::min);
                    let [lo, _] = range(&panel["y_range"]);
                    assert!(0.0 < lo && lo <= smallest / 10.0, "{f}: {lo}");
                    assert_eq!(
                        panel["series"].as_array().unwrap().len(),
                        recs(p, None).count()
                    );
                }
                "settle_cdf" => {
                    let p = plot.point.unwrap();
                    let [panel] = panels.as_slice() else {
                        panic!("{f}: one panel")
                    };
                    let times = data.settle[p].iter().flat_map(|s| s.times.iter().copied());
                    checked += holds(&panel["x_range"], times.chain([0.0]), f);
                    let rates = data.points()[p]["controllers"]
                        .as_object()
                        .unwrap()
                        .values()
                        .map(|c| c["success_rate"].as_f64().unwrap());
                    checked += holds(&panel["y_range"], rates.chain([0.0]), f);
                    assert_eq!(panel["series"].as_array().unwrap().len(), CONTROLLERS.len());
                }
                "success_vs_key" => {
                    let [panel] = panels.as_slice() else {
                        panic!("{f}: one panel")
                    };
                    let key = if f.contains("perturb") {
                        "perturb.a"
                    } else {
                        "noise px"
                    };
                    let values = data
                        .points()
                        .iter()
                        .map(|p| p["sweep"][key].as_f64().unwrap());
                    checked += holds(&panel["x_range"], values, f);
                    checked += holds(&panel["y_range"], [0.0, 1.0], f);
                    let guides = panel["guides"].as_u64().unwrap() as usize;
                    let n_values = if key == "perturb.a" { A.len() } else { B.len() };
                    assert_eq!(
                        guides,
                        CONTROLLERS.len() * n_values,
                        "{f}: one bar per point"
                    );
                }
                "success_heatmap" => {
                    let [panel] = panels.as_slice() else {
                        panic!("{f}: one panel")
                    };
                    // The axes count cells: every index of the grid, each ± 0.5.
                    let ends = |n: usize| [-0.5, n as f64 - 0.5];
                    checked += holds(&panel["x_range"], ends(A.len()), f);
                    checked += holds(&panel["y_range"], ends(B.len()), f);
                    let cells = panel["cells"].as_array().unwrap();
                    assert_eq!(cells.len(), A.len() * B.len());
                    for c in cells {
                        let (i, j) = (c["i"].as_u64().unwrap(), c["j"].as_u64().unwrap());
                        assert_eq!(c["x"], A[i as usize]);
                        assert_eq!(c["y"], B[j as usize]);
                    }
                }
                k => panic!("unknown kind {k}"),
            }
        }
        assert!(checked > 1000, "only {checked} values checked");
    }

    #[test]
    fn a_path_leaving_the_image_widens_its_panel() {
        let mut data = synthetic();
        // Camera 0 is 640 x 480: this path starts left of and below the image.
        data.recordings = vec![recording(
            2,
            3,
            "standard",
            &["worst"],
            [(-150.0, 900.0), (0.0, 0.0)],
            |_| {},
        )];
        let plot = render(&data).unwrap().remove(0);
        assert_eq!(plot.file, "p2_image_paths_standard.svg");
        let meta = parse(&plot).meta;
        let panel = &meta["panels"][0];
        let [x0, x1] = range(&panel["x_range"]);
        let [y0, y1] = range(&panel["y_range"]);
        assert!(x0 < -150.0 && x1 >= 640.0, "x range [{x0}, {x1}]");
        assert!(y0 <= 0.0 && y1 > 900.0, "y range [{y0}, {y1}]");
        // ...and an image that holds every path is drawn exactly at its bounds.
        let plot = render(&synthetic()).unwrap().remove(0);
        let panel = &parse(&plot).meta["panels"][0];
        assert_eq!(range(&panel["x_range"]), [0.0, 640.0]);
        assert_eq!(range(&panel["y_range"]), [0.0, 480.0]);
    }

    #[test]
    fn broken_paths_and_errors_count_their_pieces() {
        let plots = render(&synthetic()).unwrap();
        let meta = |file: &str| parse(plots.iter().find(|p| p.file == file).unwrap()).meta;
        let series = |m: &Value, panel: usize, s: usize| m["panels"][panel]["series"][s].clone();
        // Trial 0 loses camera 0 at step 10 and has a NaN pixel in camera 1 at step 20.
        let m = meta("p0_image_paths_trifocal.svg");
        assert_eq!(series(&m, 0, 0)["pieces"], 2);
        assert_eq!(series(&m, 0, 0)["points"], 39);
        assert_eq!(series(&m, 1, 0)["pieces"], 2);
        assert_eq!(series(&m, 0, 1)["pieces"], 1);
        assert_eq!(m["panels"][0]["guides"], 3);
        // The worst trial is drawn last, on top.
        assert_eq!(series(&m, 0, 2)["name"], "trial 9 (worst)");
        // Its NaN error at step 10 breaks trial 0's error curve; zero and -1 stay, on the floor.
        let m = meta("p0_error_vs_time.svg");
        assert_eq!(series(&m, 0, 0)["pieces"], 2);
        assert_eq!(series(&m, 0, 1)["points"], 40);
        assert_eq!(series(&m, 0, 2)["points"], 40);
    }

    #[test]
    fn cdf_is_a_step_function_capped_in_size() {
        // Distinct times in scrambled order, 90 % of the trials settled.
        let m = 100_000usize;
        let times: Vec<f64> = (0..m).map(|i| ((i * 7919) % m) as f64 * 1e-5).collect();
        let trials = (m as u64 * 10) / 9;
        let steps = cdf_steps(&times, trials, 2.0);
        assert!(steps.len() <= CDF_MAX_POINTS);
        assert_eq!(steps[0], (0.0, 0.0));
        assert_eq!(*steps.last().unwrap(), (2.0, m as f64 / trials as f64));
        let mut sorted = times.clone();
        sorted.sort_by(f64::total_cmp);
        for w in steps.windows(2) {
            assert!(w[0].0 <= w[1].0 && w[0].1 <= w[1].1, "not monotone: {w:?}");
        }
        // Every vertical rises to the exact CDF at its time.
        for w in steps[1..steps.len() - 1].chunks(2) {
            assert_eq!(w[0].0, w[1].0);
            let settled = sorted.partition_point(|t| *t <= w[1].0);
            assert_eq!(w[1].1, settled as f64 / trials as f64);
        }
        // Few trials: every one is a step; none: a flat line at zero.
        assert_eq!(
            cdf_steps(&[0.5, 0.2], 4, 1.0),
            [
                (0.0, 0.0),
                (0.2, 0.0),
                (0.2, 0.25),
                (0.5, 0.25),
                (0.5, 0.5),
                (1.0, 0.5)
            ]
        );
        assert_eq!(cdf_steps(&[], 4, 1.0), [(0.0, 0.0), (1.0, 0.0)]);
    }

    #[test]
    fn success_is_pooled_over_the_other_keys() {
        let data = synthetic();
        let keys = data.sweep_keys();
        let values = sweep_values(data.points(), &keys).unwrap();
        let t = pooled(&data, &values, "trifocal", &[(1, 0.5)]).unwrap();
        // Points 1 and 4 have `noise px` = 0.5: n = 21 + 24, converged = (21 - 7) + (24 - 13).
        assert_eq!(
            t,
            Tally {
                converged: 25,
                n: 45
            }
        );
        let plots = render(&data).unwrap();
        let heat = plots
            .iter()
            .find(|p| p.file == "success_heatmap_standard.svg")
            .unwrap();
        let cells = parse(heat).meta["panels"][0]["cells"].clone();
        let cell = |i, j, x, y, converged, n| json!({"i": i, "j": j, "x": x, "y": y, "converged": converged, "n": n});
        assert_eq!(cells[0], cell(0, 0, 0.0, 0.1, 20, 20));
        assert_eq!(cells[5], cell(1, 2, 1.0, 2.0, 15, 25));
        // Each rate is printed in its cell.
        let texts = parse(heat).texts;
        assert!(texts.contains(&"0.600".to_string()), "15/25 printed");
    }

    #[test]
    fn output_is_deterministic() {
        assert_eq!(render(&synthetic()).unwrap(), render(&synthetic()).unwrap());
    }

    #[test]
    fn inconsistent_input_is_an_error() {
        let mut data = synthetic();
        data.summary["points"][2]["controllers"]["standard"]["converged"] = json!(1000);
        assert!(
            render(&data)
                .unwrap_err()
                .contains("converged 1000 times in 22 trials")
        );

        let mut data = synthetic();
        data.recordings[0].controller = "nonesuch".into();
        assert!(render(&data).unwrap_err().contains("nonesuch"));

        let mut data = synthetic();
        data.settle[3][1].times.extend([1.0; 40]);
        assert!(render(&data).unwrap_err().contains("settle times for"));

        let mut data = synthetic();
        data.image_sizes.pop();
        assert!(
            render(&data)
                .unwrap_err()
                .contains("trifocal reads 2 cameras")
        );
    }
}
