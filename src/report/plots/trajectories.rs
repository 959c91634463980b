//! The plots drawn from recorded trials: image paths (one panel per camera) and image error
//! against time.

use super::canvas::{
    Area, CHART_HEIGHT, Entry, FIRST_COLOUR, GUIDE_COLOUR, Key, Panel, Series, Span, WORST_COLOUR,
    axes, axes_with, chart, colour, decades, draw_area, draw_law, draw_lines, drawing, file_part,
    finite, log_tick, plot, point_label, text_style, xs, ys,
};
use super::error::PlotError;
use super::figure::{ERROR_FLOOR_PX, MAX_PATHS, Plot};
use super::font::TEXT_PX;
use crate::model::Law;
use crate::report::data::{Recording, ReportData};
use crate::report::step::{CameraStep, Pixel, StepMessage};
use plotters::prelude::*;

/// Sample paths per law in the error plot (beside its worst trial and its band).
pub(super) const SAMPLE_PATHS: usize = 3;

/// The height of one image-path panel (one camera); panels are stacked, so that the figure
/// keeps a column's width.
const PANEL_HEIGHT: u32 = 400;

/// `p{p}_image_paths_{controller}.svg`: `controller`'s trials recorded at point `p`.
pub(super) fn image_paths(
    data: &ReportData,
    p: usize,
    controller: &str,
    recs: &[&Recording],
) -> Result<Plot, PlotError> {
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
    let mut legend = Vec::new();
    if chosen.iter().any(|r| !r.is_worst()) {
        legend.push(Entry::new("first trials", Key::Line(FIRST_COLOUR)));
    }
    if chosen.iter().any(|r| r.is_worst()) {
        legend.push(Entry::new("worst trial", Key::Line(WORST_COLOUR)));
    }
    legend.extend([
        Entry::new("straight to target", Key::Line(GUIDE_COLOUR)),
        Entry::new("start", Key::Dot),
        Entry::new("target", Key::Cross(BLACK)),
    ]);
    plot(
        format!("p{p}_image_paths_{}.svg", file_part(controller)),
        title,
        Some(p),
        "image_paths",
        PANEL_HEIGHT * cameras as u32,
        &legend,
        |area| {
            let mut panels = Vec::new();
            for (cam, (panel, &[width, height])) in area
                .split_evenly((cameras, 1))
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

/// Camera `cam`'s panel of an image of `width` × `height` px: the image's border, the trials'
/// paths, their start-to-target segments, starts and targets.
fn image_panel(
    area: &Area,
    cam: usize,
    [width, height]: [f64; 2],
    recs: &[&Recording],
) -> Result<Panel, PlotError> {
    let marks = ImageMarks::of(cam, recs);
    let ends = marks.starts.iter().chain(&marks.targets);
    let x =
        Span::new(0.0, width).cover(Span::of(xs(&marks.paths).chain(ends.clone().map(|p| p.0))));
    let y = Span::new(0.0, height).cover(Span::of(ys(&marks.paths).chain(ends.map(|p| p.1))));
    let titled = area
        .titled(&format!("camera {cam}"), text_style(TEXT_PX))
        .map_err(drawing)?;
    let inner = at_data_aspect(&titled, x, y)?;
    let mut chart = chart(&inner, None, x.range(), y.hi..y.lo)?;
    axes(&mut chart, "u (px)", "v (px)", [None, None])?;
    // The image's border.
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(0.0, 0.0), (width, height)],
            BLACK.stroke_width(1),
        )))
        .map_err(drawing)?;
    let plot_px = chart.plotting_area().dim_in_pixel();
    marks.draw(&mut chart, recs)?;
    Ok(Panel {
        y_down: true,
        plot_px: Some([plot_px.0, plot_px.1]),
        ..Panel::new(x, y, &marks.paths, marks.guides.len())
    })
}

/// `titled` narrowed by margins until its plotting area has the aspect of the data `x` × `y`,
/// so that the image is drawn at its true proportions: it measures the plotting area a chart
/// of the whole panel would get (building a chart draws nothing without a caption).
fn at_data_aspect<'b>(titled: &Area<'b>, x: Span, y: Span) -> Result<Area<'b>, PlotError> {
    let (pw, ph) = chart(titled, None, x.range(), y.hi..y.lo)?
        .plotting_area()
        .dim_in_pixel();
    let aspect = (x.hi - x.lo) / (y.hi - y.lo);
    let (pw, ph) = (f64::from(pw), f64::from(ph));
    let (mx, my) = if pw / ph > aspect {
        (((pw - ph * aspect) / 2.0).round() as u32, 0)
    } else {
        (0, ((ph - pw / aspect) / 2.0).round() as u32)
    };
    Ok(titled.margin(my, my, mx, mx))
}

/// What one camera's panel draws of the recorded trials.
struct ImageMarks {
    /// The true spot's path of each trial, in the order of the recordings.
    paths: Vec<Series>,
    /// The true spot at the first step, where it is seen.
    starts: Vec<(f64, f64)>,
    /// The target at the first step, where it is seen.
    targets: Vec<(f64, f64)>,
    /// Start-to-target segments, where both ends are seen.
    guides: Vec<((f64, f64), (f64, f64))>,
}

impl ImageMarks {
    fn of(cam: usize, recs: &[&Recording]) -> ImageMarks {
        let seen = |s: &StepMessage, which: fn(&CameraStep) -> Option<Pixel>| {
            s.cameras
                .get(cam)
                .and_then(which)
                .map(|p| (p.u, p.v))
                .filter(finite)
        };
        let paths = recs
            .iter()
            .map(|r| {
                let name = format!("trial {} ({})", r.trial, r.reasons.join("+"));
                Series::new(name, r.steps.iter().map(|s| seen(s, |c| c.truth)))
            })
            .collect();
        let first = |r: &Recording, which: fn(&CameraStep) -> Option<Pixel>| {
            r.steps.first().and_then(|s| seen(s, which))
        };
        ImageMarks {
            paths,
            starts: recs.iter().filter_map(|r| first(r, |c| c.truth)).collect(),
            targets: recs.iter().filter_map(|r| first(r, |c| c.target)).collect(),
            guides: recs
                .iter()
                .filter_map(|r| Some((first(r, |c| c.truth)?, first(r, |c| c.target)?)))
                .collect(),
        }
    }

    /// The segments under the paths (the worst trials' bold), then the start dots and target
    /// crosses on top.
    fn draw<CT: CoordTranslate<From = (f64, f64)>>(
        &self,
        chart: &mut ChartContext<'_, SVGBackend<'_>, CT>,
        recs: &[&Recording],
    ) -> Result<(), PlotError> {
        let guide_style = GUIDE_COLOUR.mix(0.8).stroke_width(1);
        chart
            .draw_series(
                self.guides
                    .iter()
                    .map(|&(a, b)| PathElement::new(vec![a, b], guide_style)),
            )
            .map_err(drawing)?;
        for (path, r) in self.paths.iter().zip(recs) {
            let style = if r.is_worst() {
                WORST_COLOUR.stroke_width(2)
            } else {
                FIRST_COLOUR.mix(0.8).stroke_width(1)
            };
            draw_lines(chart, path, style)?;
        }
        chart
            .draw_series(
                self.starts
                    .iter()
                    .map(|&p| Circle::new(p, 3, BLACK.filled())),
            )
            .map_err(drawing)?;
        chart
            .draw_series(
                self.targets
                    .iter()
                    .map(|&p| Cross::new(p, 5, BLACK.stroke_width(2))),
            )
            .map_err(drawing)?;
        Ok(())
    }
}

/// Which recorded trials a plot covers, for its title: "trials 0-9 and each law's worst".
pub(super) fn which_trials(recs: &[&Recording]) -> String {
    let first: std::collections::BTreeSet<u32> = recs
        .iter()
        .filter(|r| r.reasons.iter().any(|x| x == "first"))
        .map(|r| r.trial)
        .collect();
    let worst = recs.iter().any(|r| r.reasons.iter().any(|x| x == "worst"));
    let first = match (first.first(), first.last()) {
        (Some(a), Some(b)) if a == b => Some(format!("trial {a}")),
        (Some(a), Some(b)) => Some(format!("trials {a}-{b}")),
        _ => None,
    };
    match (first, worst) {
        (Some(f), true) => format!("{f} and each law's worst"),
        (Some(f), false) => f,
        (None, true) => "each law's worst trial".into(),
        (None, false) => "the recorded trials".into(),
    }
}

/// The median and the 5-95 % band of the image error over a law's first recorded trials, step
/// by step. A trial stopped early by a failure counts as an infinite error from then on (as does
/// a non-finite error): it stays in the band's denominator instead of leaving it.
pub(super) struct Band {
    pub(super) trials: usize,
    /// Per step: time, 5 %, 50 % and 95 % quantiles (type 7); infinite where lost trials reach
    /// that quantile.
    pub(super) rows: Vec<[f64; 4]>,
}

/// The band of `firsts`, or `None` with fewer than two trials or steps that are not at the same
/// times in each (a drawn step length).
pub(super) fn band(firsts: &[&Recording]) -> Option<Band> {
    if firsts.len() < 2 {
        return None;
    }
    let longest = firsts.iter().max_by_key(|r| r.steps.len())?;
    let aligned = firsts.iter().all(|r| {
        r.steps
            .iter()
            .zip(&longest.steps)
            .all(|(a, b)| (a.t - b.t).abs() <= 1e-12 * (1.0 + b.t.abs()))
    });
    if !aligned {
        return None;
    }
    let mut values = Vec::with_capacity(firsts.len());
    let rows = longest
        .steps
        .iter()
        .enumerate()
        .map(|(k, s)| {
            values.clear();
            values.extend(firsts.iter().map(|r| match r.steps.get(k) {
                Some(step) if step.error_px.is_finite() => step.error_px,
                _ => f64::INFINITY,
            }));
            values.sort_by(f64::total_cmp);
            let q = |q| crate::stats::quantile_sorted(&values, q).unwrap_or(f64::NAN);
            [s.t, q(0.05), q(0.5), q(0.95)]
        })
        .collect();
    Some(Band {
        trials: firsts.len(),
        rows,
    })
}

/// Whether the trial ended on a failure that stopped it before the horizon.
fn stopped_early(r: &Recording) -> bool {
    r.steps
        .last()
        .is_some_and(|s| !matches!(s.state.as_str(), "converged" | "not_converged" | "running"))
}

/// `p{p}_error_vs_time.svg`: per law, the median and 5-95 % band of the image error over the
/// first recorded trials at point `p` (not the worst ones, which would bias it), its worst
/// trial and first [`SAMPLE_PATHS`] trials as thin paths, a cross where a failure stopped any
/// recorded trial, and the tolerance.
pub(super) fn error_vs_time(
    data: &ReportData,
    p: usize,
    recs: &[&Recording],
) -> Result<Plot, PlotError> {
    let controllers = data.controllers();
    let layers = ErrorLayers::gather(data, p, &controllers, recs)?;
    // The axes hold every recorded trial, drawn or not (its failure is marked).
    let x = Span::of(xs(&layers.series).chain(xs(&layers.every)))
        .unwrap_or(Span::new(0.0, 1.0))
        .padded();
    let tolerance = data.tolerance_px.get(p).copied().flatten();
    let y = Span::of(ys(&layers.series).chain(ys(&layers.every)).chain(tolerance))
        .unwrap_or(Span::new(layers.floor, 1.0))
        .padded_log();
    let legend = error_legend(data, p, &controllers, recs, &layers, tolerance);
    plot(
        format!("p{p}_error_vs_time.svg"),
        error_title(data, p, recs, &layers.bands),
        Some(p),
        "error_vs_time",
        CHART_HEIGHT,
        &legend,
        |area| {
            let mut chart = chart(area, None, x.range(), y.range().log_scale())?;
            axes_with(
                &mut chart,
                "t (s)",
                "error px (log)",
                [None, Some(&log_tick)],
                [5, decades(y)],
            )?;
            draw_bands(&mut chart, &layers.bands, y, layers.floor)?;
            draw_error_lines(&mut chart, &controllers, recs, &layers)?;
            draw_stops(&mut chart, &controllers, recs, &layers.every)?;
            let guides = draw_tolerance(&mut chart, x, tolerance)?;
            Ok(vec![Panel {
                log_y: true,
                ..Panel::new(x, y, &layers.series, guides)
            }])
        },
    )
}

/// What the error plot of one point draws, gathered before any of it is.
struct ErrorLayers {
    /// Where errors at or below zero are drawn.
    floor: f64,
    /// Every recorded trial's line, in the order of the recordings: the axes hold them all, and
    /// the crosses sit at their ends.
    every: Vec<Series>,
    /// The recordings (indices) drawn as paths; `series` starts with their lines.
    drawn: Vec<usize>,
    /// The paths drawn, then each banded law's median.
    series: Vec<Series>,
    /// Per banded law, its index in the controllers and its band.
    bands: Vec<(usize, Band)>,
}

impl ErrorLayers {
    fn gather(
        data: &ReportData,
        p: usize,
        controllers: &[String],
        recs: &[&Recording],
    ) -> Result<ErrorLayers, PlotError> {
        let floor = error_floor(recs);
        let every = recs.iter().map(|r| error_line(r, floor)).collect();
        let drawn = sample_paths(data, p, controllers, recs)?;
        let mut series: Vec<Series> = drawn.iter().map(|i| error_line(recs[*i], floor)).collect();
        let (medians, bands) = median_bands(data, p, controllers, recs, floor);
        series.extend(medians);
        Ok(ErrorLayers {
            floor,
            every,
            drawn,
            series,
            bands,
        })
    }
}

/// Where errors at or below zero are drawn: a log axis has no place for them, so they sit on
/// the floor, at the bottom.
fn error_floor(recs: &[&Recording]) -> f64 {
    let smallest = recs
        .iter()
        .flat_map(|r| &r.steps)
        .map(|s| s.error_px)
        .filter(|e| e.is_finite() && *e > 0.0)
        .fold(f64::INFINITY, f64::min);
    if smallest.is_finite() {
        (smallest / 10.0).max(ERROR_FLOOR_PX)
    } else {
        ERROR_FLOOR_PX
    }
}

/// The image error of one trial against time, at least `floor`.
fn error_line(r: &Recording, floor: f64) -> Series {
    let pts = r.steps.iter().map(|s| {
        // A non-finite error breaks the line.
        s.error_px
            .is_finite()
            .then_some((s.t, s.error_px.max(floor)))
    });
    Series::new(format!("{} trial {}", r.controller, r.trial), pts)
}

/// The recordings drawn as paths (their indices): each law's worst trial and its first
/// [`SAMPLE_PATHS`], not every recorded trial.
fn sample_paths(
    data: &ReportData,
    p: usize,
    controllers: &[String],
    recs: &[&Recording],
) -> Result<Vec<usize>, PlotError> {
    let mut shown = vec![0usize; controllers.len()];
    let mut drawn = Vec::new();
    for (i, r) in recs.iter().enumerate() {
        let c = index_of(controllers, &r.controller)?;
        let first = r.reasons.iter().any(|x| x == "first");
        // A law identical to an earlier one on every trial here has the same paths: drawn once.
        let repeated = data.identical_to(Some(p), &r.controller).is_some();
        if !repeated && (r.is_worst() || (first && shown[c] < SAMPLE_PATHS)) {
            shown[c] += usize::from(first);
            drawn.push(i);
        }
    }
    Ok(drawn)
}

/// Per law with two first trials or more: its median as a series, and its band (with the
/// law's index). A law identical to an earlier one on every trial is drawn once, under the
/// earlier one's name.
fn median_bands(
    data: &ReportData,
    p: usize,
    controllers: &[String],
    recs: &[&Recording],
    floor: f64,
) -> (Vec<Series>, Vec<(usize, Band)>) {
    let mut medians = Vec::new();
    let mut bands = Vec::new();
    for (c, name) in controllers.iter().enumerate() {
        if data.identical_to(Some(p), name).is_some() {
            continue;
        }
        let firsts: Vec<&Recording> = recs
            .iter()
            .copied()
            .filter(|r| &r.controller == name && r.reasons.iter().any(|x| x == "first"))
            .collect();
        if let Some(b) = band(&firsts) {
            let median = b.rows.iter().map(|r| Some((r[0], r[2].max(floor))));
            medians.push(Series::new(format!("{name} median"), median).marked(c));
            bands.push((c, b));
        }
    }
    (medians, bands)
}

/// The error plot's title: what its bands cover, or which trials it shows without bands.
fn error_title(
    data: &ReportData,
    p: usize,
    recs: &[&Recording],
    bands: &[(usize, Band)],
) -> String {
    match bands.first().map(|(_, b)| b.trials) {
        Some(n) => format!(
            "{}: image error, median and 5-95 % of the first {n} trials per law, sample paths",
            point_label(data, p)
        ),
        None => format!(
            "{}: image error vs time, {}",
            point_label(data, p),
            which_trials(recs)
        ),
    }
}

/// The error plot's legend: the tolerance, each recorded law (its line where its median is
/// drawn, its colour where only its paths are), the crosses.
fn error_legend(
    data: &ReportData,
    p: usize,
    controllers: &[String],
    recs: &[&Recording],
    layers: &ErrorLayers,
    tolerance: Option<f64>,
) -> Vec<Entry> {
    let mut legend = Vec::new();
    if let Some(tol) = tolerance {
        legend.push(Entry::new(
            format!("tolerance {tol} px"),
            Key::Line(GUIDE_COLOUR),
        ));
    }
    for (c, name) in controllers.iter().enumerate() {
        // One entry for laws drawn once: `standard ≡ alternate`.
        let Some(label) = data.drawn_once_name(Some(p), name) else {
            continue;
        };
        if recs.iter().any(|r| &r.controller == name) {
            let key = if layers.bands.iter().any(|(b, _)| *b == c) {
                Key::Law(c)
            } else {
                Key::Line(colour(c))
            };
            legend.push(Entry::new(label, key));
        }
    }
    let stops = layers
        .every
        .iter()
        .zip(recs)
        .any(|(s, r)| stopped_early(r) && s.points().last().is_some());
    if stops {
        legend.push(Entry::new("a failure stopped the trial", Key::Cross(BLACK)));
    }
    legend
}

/// Each law's band, shaded; infinite quantiles (lost trials) are clipped to the top of `y`.
fn draw_bands<CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'_, SVGBackend<'_>, CT>,
    bands: &[(usize, Band)],
    y: Span,
    floor: f64,
) -> Result<(), PlotError> {
    for (c, b) in bands {
        let clip = |v: f64| v.clamp(y.lo, y.hi);
        let mut outline: Vec<(f64, f64)> = b.rows.iter().map(|r| (r[0], clip(r[3]))).collect();
        outline.extend(b.rows.iter().rev().map(|r| (r[0], clip(r[1].max(floor)))));
        draw_area(chart, &outline, colour(*c).mix(0.18).filled())?;
    }
    Ok(())
}

/// The sample paths, thin and pale, then each banded law's median on top of them.
fn draw_error_lines<CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'_, SVGBackend<'_>, CT>,
    controllers: &[String],
    recs: &[&Recording],
    layers: &ErrorLayers,
) -> Result<(), PlotError> {
    for (s, i) in layers.series.iter().zip(&layers.drawn) {
        let c = index_of(controllers, &recs[*i].controller)?;
        draw_lines(chart, s, colour(c).mix(0.45).stroke_width(1))?;
    }
    for s in &layers.series[layers.drawn.len()..] {
        draw_law(chart, s, 8)?;
    }
    Ok(())
}

/// A cross in the law's colour at the end of every recorded trial a failure stopped.
fn draw_stops<CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'_, SVGBackend<'_>, CT>,
    controllers: &[String],
    recs: &[&Recording],
    every: &[Series],
) -> Result<(), PlotError> {
    for (s, r) in every.iter().zip(recs) {
        if let (true, Some(end)) = (stopped_early(r), s.points().last()) {
            let c = index_of(controllers, &r.controller)?;
            chart
                .draw_series(std::iter::once(Cross::new(
                    end,
                    5,
                    colour(c).stroke_width(2),
                )))
                .map_err(drawing)?;
        }
    }
    Ok(())
}

/// The tolerance across the whole time axis, where the point has one; the guides drawn.
fn draw_tolerance<CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'_, SVGBackend<'_>, CT>,
    x: Span,
    tolerance: Option<f64>,
) -> Result<usize, PlotError> {
    let Some(tol) = tolerance else {
        return Ok(0);
    };
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![(x.lo, tol), (x.hi, tol)],
            GUIDE_COLOUR.stroke_width(1),
        )))
        .map_err(drawing)?;
    Ok(1)
}

fn index_of(controllers: &[String], name: &str) -> Result<usize, PlotError> {
    controllers
        .iter()
        .position(|c| c == name)
        .ok_or_else(|| format!("controller `{name}` is not in summary.json").into())
}
