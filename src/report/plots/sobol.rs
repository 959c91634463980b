//! `p{p}_sobol_{controller}.svg`: a Saltelli design's Sobol' indices of one law at one point,
//! one panel per output (success on top, the censored settle time under it, so that the figure
//! keeps a column's width and the inputs' names are written once per panel): per input a bar for the
//! first-order index and one for the total, each with its 95 % bootstrap interval as a whisker
//! (a guide). An output whose indices are undefined is a panel saying why.

use super::canvas::{
    Area, Entry, FIRST_COLOUR, GRID_BOLD, GRID_LIGHT, Key, Panel, Span, WORST_COLOUR, drawing,
    file_part, frame, plain_tick, plot, point_label, text_style, text_width,
};
use super::error::PlotError;
use super::figure::Plot;
use super::font::{TEXT_PX, TICK_PX};
use crate::report::data::ReportData;
use plotters::prelude::*;
use serde_json::Value;

/// One output's bars: (first, its interval, total, its interval) per input.
type Bars = Vec<(f64, [f64; 2], f64, [f64; 2])>;

fn bars(output: &Value) -> Result<Bars, PlotError> {
    if let Some(why) = output["undefined"].as_str() {
        return Err(PlotError::Data(why.to_string()));
    }
    let number = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    let pair = |v: &Value| [number(&v[0]), number(&v[1])];
    Ok(output["indices"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|e| {
                    (
                        number(&e["first"]),
                        pair(&e["first_ci95"]),
                        number(&e["total"]),
                        pair(&e["total_ci95"]),
                    )
                })
                .collect()
        })
        .unwrap_or_default())
}

/// The plots of point `p` (none without a Saltelli design).
pub(super) fn sobol_bars(data: &ReportData, p: usize) -> Result<Vec<Plot>, PlotError> {
    let s = &data.summary;
    let Some(inputs) = s["sobol"]["inputs"].as_array() else {
        return Ok(Vec::new());
    };
    let labels: Vec<String> = inputs
        .iter()
        .map(|i| {
            i["label"]
                .as_str()
                .or(i["name"].as_str())
                .unwrap_or("?")
                .to_string()
        })
        .collect();
    let d = labels.len();
    let mut plots = Vec::new();
    for controller in data.controllers() {
        let outputs = &s["points"][p]["sobol"]["controllers"][&controller];
        if outputs.is_null() {
            continue;
        }
        let panels = [
            ("success", bars(&outputs["success"])),
            (
                "settle time, unsettled = horizon",
                bars(&outputs["settle_time_s"]),
            ),
        ];
        let panel_height = 100 + 28 * d as u32;
        let legend = [
            Entry::new("first order", Key::Swatch(FIRST_COLOUR)),
            Entry::new("total", Key::Swatch(WORST_COLOUR)),
        ];
        plots.push(plot(
            format!("p{p}_sobol_{}.svg", file_part(&controller)),
            format!(
                "{}: Sobol' indices of {}",
                point_label(data, p),
                data.legend_name(Some(p), &controller)
            ),
            Some(p),
            "sobol_bars",
            2 * panel_height,
            &legend,
            |area: &Area| {
                let mut metas = Vec::new();
                for (panel, (name, b)) in area.split_evenly((2, 1)).iter().zip(&panels) {
                    metas.push(bar_panel(panel, name, b, &labels)?);
                }
                Ok(metas)
            },
        )?);
    }
    Ok(plots)
}

/// One output's panel: per input its two bars and their whiskers, or the caption saying why
/// the output's indices are undefined.
fn bar_panel(
    area: &Area,
    output: &str,
    bars: &Result<Bars, PlotError>,
    labels: &[String],
) -> Result<Panel, PlotError> {
    let d = labels.len();
    let y = Span::new(-0.5, d as f64 - 0.5);
    let x = bar_span(bars);
    let caption = match bars {
        Ok(_) => output.to_string(),
        Err(why) => format!("{output}: undefined ({why})"),
    };
    // The inputs' names (tick labels) fit beside the bars, up to 62 % of the width.
    let mut widest = 0;
    for l in labels {
        widest = widest.max(text_width(l, TICK_PX)?);
    }
    let mut chart = ChartBuilder::on(area)
        .caption(&caption, text_style(TEXT_PX))
        .margin(8)
        .margin_right(16)
        .x_label_area_size(54)
        .y_label_area_size((widest as u32 + 16).min(area.dim_in_pixel().0 * 62 / 100))
        .build_cartesian_2d(x.range(), y.range())
        .map_err(drawing)?;
    // Input i is the row d − 1 − i: the first input at the top.
    let tick = |v: &f64| {
        let r = v.round();
        if (v - r).abs() > 1e-9 || r < 0.0 || r as usize >= d {
            return String::new();
        }
        labels[d - 1 - r as usize].clone()
    };
    // Every input labelled (plotters' default would label every other row): the mesh by hand,
    // as `canvas::axes` draws it otherwise, and its frame.
    chart
        .configure_mesh()
        .axis_style(TRANSPARENT)
        .bold_line_style(GRID_BOLD)
        .light_line_style(GRID_LIGHT)
        .max_light_lines(4)
        .y_labels(2 * d + 1)
        .x_labels(5)
        .label_style(text_style(TICK_PX))
        .axis_desc_style(text_style(TEXT_PX))
        .x_desc("index")
        .x_label_formatter(&plain_tick)
        .y_label_formatter(&tick)
        .draw()
        .map_err(drawing)?;
    frame(&chart)?;
    let guides = match bars {
        Ok(b) => draw_bars(&mut chart, b, d)?,
        Err(_) => 0,
    };
    Ok(Panel::new(x, y, &[], guides))
}

/// The index axis: every finite index and interval end, and 0 to 1.
fn bar_span(bars: &Result<Bars, PlotError>) -> Span {
    let values = match bars {
        Ok(b) => b
            .iter()
            .flat_map(|(f, fi, t, ti)| [*f, fi[0], fi[1], *t, ti[0], ti[1]])
            .filter(|v| v.is_finite())
            .collect::<Vec<_>>(),
        Err(_) => Vec::new(),
    };
    Span::of(values.iter().copied().chain([0.0, 1.0]))
        .unwrap_or(Span::new(0.0, 1.0))
        .padded()
}

/// Per input (input i of `d` on row d − 1 − i, the first at the top) its first-order bar
/// above its total one, each where finite, with its interval as a whisker where both ends are;
/// the whiskers (guides) drawn.
fn draw_bars<CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'_, SVGBackend<'_>, CT>,
    bars: &Bars,
    d: usize,
) -> Result<usize, PlotError> {
    let mut guides = 0;
    for (i, (first, fi, total, ti)) in bars.iter().enumerate() {
        for (offset, v, ci, c) in [
            (0.17, *first, *fi, FIRST_COLOUR),
            (-0.17, *total, *ti, WORST_COLOUR),
        ] {
            let at = (d - 1 - i) as f64 + offset;
            if v.is_finite() {
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(0.0, at - 0.14), (v, at + 0.14)],
                        c.mix(0.8).filled(),
                    )))
                    .map_err(drawing)?;
            }
            if ci.iter().all(|v| v.is_finite()) {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(ci[0], at), (ci[1], at)],
                        BLACK.stroke_width(2),
                    )))
                    .map_err(drawing)?;
                guides += 1;
            }
        }
    }
    Ok(guides)
}
