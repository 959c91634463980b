//! The plots drawn from recorded trials: image paths (one panel per camera) and image error
//! against time.

use super::canvas::{
    Area, FIRST_COLOUR, GUIDE_COLOUR, Panel, SIZE, Series, Span, WORST_COLOUR, axes, chart, colour,
    draw_lines, drawing, file_part, finite, legend, legend_entry, log_tick, plot, point_label,
    swatch, xs, ys,
};
use super::{ERROR_FLOOR_PX, MAX_PATHS, Plot};
use crate::model::Law;
use crate::report::data::{Recording, ReportData};
use crate::report::step::{CameraStep, Pixel, StepMessage};
use plotters::prelude::*;

/// One image-path panel (one camera).
const PANEL_SIZE: (u32, u32) = (500, 520);

/// `p{p}_image_paths_{controller}.svg`: `controller`'s trials recorded at point `p`.
pub(super) fn image_paths(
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

/// `p{p}_error_vs_time.svg`: every trial recorded at point `p`.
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

pub(super) fn error_vs_time(
    data: &ReportData,
    p: usize,
    recs: &[&Recording],
) -> Result<Plot, String> {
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
        format!(
            "{}: image error vs time, {}",
            point_label(data, p),
            which_trials(recs)
        ),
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
                    legend_entry(
                        &mut chart,
                        &data.legend_name(Some(p), name),
                        swatch(colour(c)),
                    )?;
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

fn index_of(controllers: &[String], name: &str) -> Result<usize, String> {
    controllers
        .iter()
        .position(|c| c == name)
        .ok_or_else(|| format!("controller `{name}` is not in summary.json"))
}
