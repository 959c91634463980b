//! The plots drawn from the summary's counts and settle times: settle-time CDFs, success rate
//! against each sweep key and success heat maps, pooling trials over the other keys.

use super::canvas::{
    CHART_HEIGHT, CellMeta, Entry, Key, Panel, Series, Span, axes, axes_with, cell_ticks, chart,
    colour, draw_area, draw_law, drawing, file_part, plain_tick, plot, point_label, rate_colour,
    text_style, xs,
};
use super::error::PlotError;
use super::figure::Plot;
use super::font::TICK_PX;
use crate::report::data::{Recording, ReportData, SettleTimes};
use crate::stats::{Z95, wilson_interval};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use serde_json::Value;

/// `p{p}_settle_cdf.svg`: per controller, the fraction of its trials at point `p` settled by
/// time t; `recs` (the recordings there) only extend the time axis.
pub(super) fn settle_cdf(
    data: &ReportData,
    p: usize,
    recs: &[&Recording],
) -> Result<Plot, PlotError> {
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
        .map(|c| settle(c).map(|s| s.steps.last().copied()))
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
    let mut drawn = Vec::new();
    for (c, name) in controllers.iter().enumerate() {
        let s = settle(c)?;
        if s.converged > s.trials {
            return Err(PlotError::Data(format!(
                "{name} at point {p}: {} settle times for {} trials",
                s.converged, s.trials
            )));
        }
        // A law identical to an earlier one on every trial is drawn once, with it.
        let Some(label) = data.drawn_once_name(Some(p), name) else {
            continue;
        };
        let steps = cdf_steps(s, end);
        series.push(Series::new(label, steps.into_iter().map(Some)).marked(c));
        drawn.push(c);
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
        CHART_HEIGHT,
        &law_entries(&series, &drawn),
        |area| {
            let mut chart = chart(area, None, x.range(), y.range())?;
            axes(
                &mut chart,
                "t (s)",
                "fraction of trials settled",
                [None, None],
            )?;
            for s in &series {
                draw_law(&mut chart, s, 8)?;
            }
            Ok(vec![Panel::new(x, y, &series, 0)])
        },
    )
}

/// A legend entry per drawn law: `series[i]` is law `drawn[i]`'s line.
fn law_entries(series: &[Series], drawn: &[usize]) -> Vec<Entry> {
    series
        .iter()
        .zip(drawn)
        .map(|(s, &c)| Entry::new(s.name.clone(), Key::Law(c)))
        .collect()
}

/// The vertices of the step line of `#{times ≤ t} / trials`, from t = 0 to `end`.
///
/// With many settled trials it steps only at K ≤ [`crate::report::data::CDF_STEPS`] evenly
/// spaced order statistics
/// (the j-th smallest time, j = ⌈iM/K⌉, [`SettleTimes::steps`]): the line is still a step
/// function, exact at each step's top and below the full CDF by less than 1/K in between.
fn cdf_steps(s: &SettleTimes, end: f64) -> Vec<(f64, f64)> {
    let mut steps = vec![(0.0, 0.0)];
    let mut level = 0.0;
    for (j, t) in SettleTimes::positions(s.settled).zip(&s.steps) {
        steps.push((*t, level));
        level = j as f64 / s.trials as f64;
        steps.push((*t, level));
    }
    steps.push((end, level));
    steps
}

/// Converged and run trials.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Tally {
    converged: u64,
    n: u64,
}

impl Tally {
    fn of(data: &ReportData, p: usize, controller: &str) -> Result<Tally, PlotError> {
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
            return Err(PlotError::Data(format!(
                "summary.json: {controller} at point {p} converged {} times in {} trials",
                t.converged, t.n
            )));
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
pub(super) fn sweep_values(points: &[Value], keys: &[String]) -> Result<Vec<Vec<f64>>, PlotError> {
    points
        .iter()
        .enumerate()
        .map(|(p, point)| {
            keys.iter()
                .map(|k| {
                    point["sweep"][k].as_f64().ok_or_else(|| {
                        PlotError::Data(format!(
                            "summary.json: points[{p}].sweep has no number for `{k}`"
                        ))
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
) -> Result<Tally, PlotError> {
    let mut sum = Tally::default();
    for (p, point) in values.iter().enumerate() {
        if at.iter().all(|&(k, v)| point[k] == v) {
            sum = sum.add(Tally::of(data, p, controller)?);
        }
    }
    Ok(sum)
}

/// `success_vs_{key}.svg` for sweep key `k`, pooled over the other keys.
pub(super) fn success_vs_key(
    data: &ReportData,
    keys: &[String],
    values: &[Vec<f64>],
    k: usize,
) -> Result<Plot, PlotError> {
    let controllers = data.controllers();
    let xs_k = distinct(values.iter().map(|v| v[k]));
    // `bars[c]`: (value, low, high) of each drawn point of controller c. `shown`: the line of
    // each law in `drawn`, laws identical on every trial at every point drawn once, named for
    // all of them (the line joins the values that have trials).
    let mut bars: Vec<Vec<(f64, f64, f64)>> = Vec::new();
    let (mut shown, mut drawn) = (Vec::new(), Vec::new());
    for (c, name) in controllers.iter().enumerate() {
        let (mut b, mut pts) = (Vec::new(), Vec::new());
        for &v in &xs_k {
            let t = pooled(data, values, name, &[(k, v)])?;
            if t.n > 0 {
                let (lo, hi) = wilson_interval(t.converged, t.n, Z95);
                b.push((v, lo, hi));
                pts.push(Some((v, t.rate())));
            }
        }
        if let Some(label) = data.drawn_once_name(None, name) {
            shown.push(Series::new(label, pts).marked(c));
            drawn.push(c);
        }
        bars.push(b);
    }
    let key = &keys[k];
    // Figures name a key by its label and unit; the file keeps the config's name.
    let label = crate::keys::column_label(key);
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
        format!("Success rate vs {label}{pooled_note}, 95 % Wilson intervals and band"),
        None,
        "success_vs_key",
        CHART_HEIGHT,
        &law_entries(&shown, &drawn),
        |area| {
            let mut chart = chart(area, None, x.range(), y.range())?;
            axes(&mut chart, &label, "success rate", [None, None])?;
            // The Wilson band, shaded, under every line (once for laws identical on every
            // trial): a `<polygon>` per law with two values or more.
            for (c, b) in bars.iter().enumerate() {
                if b.len() < 2 || data.identical_to(None, &controllers[c]).is_some() {
                    continue;
                }
                let mut outline: Vec<(f64, f64)> = b.iter().map(|&(v, _, hi)| (v, hi)).collect();
                outline.extend(b.iter().rev().map(|&(v, lo, _)| (v, lo)));
                draw_area(&mut chart, &outline, colour(c).mix(0.15).filled())?;
            }
            let mut guides = 0;
            for (s, &c) in shown.iter().zip(&drawn) {
                let b = &bars[c];
                chart
                    .draw_series(b.iter().map(|&(v, lo, hi)| {
                        PathElement::new(vec![(v, lo), (v, hi)], colour(c).stroke_width(1))
                    }))
                    .map_err(drawing)?;
                guides += b.len();
                draw_law(&mut chart, s, usize::MAX)?;
            }
            Ok(vec![Panel::new(x, y, &shown, guides)])
        },
    )
}

/// Vertices of each fitted curve.
const CURVE_POINTS: usize = 120;

/// One law's fitted curve on a swept key, as the summary's `margins` gives it.
struct Fitted {
    link: crate::stats::Link,
    beta: [f64; 2],
    cov: crate::stats::Mat2,
    margin: Option<f64>,
    bound: Option<f64>,
}

impl Fitted {
    fn of(margin: &Value) -> Option<Fitted> {
        let link: crate::stats::Link = serde_json::from_value(margin["better"].clone()).ok()?;
        let fit = &margin[link.name()];
        Some(Fitted {
            link,
            beta: serde_json::from_value(fit["coefficients"].clone()).ok()?,
            cov: serde_json::from_value(fit["covariance"].clone()).ok()?,
            margin: margin["margin"].as_f64(),
            bound: margin["bound"].as_f64(),
        })
    }

    /// The fitted success rate at each value of `grid`, broken where it has no predictor.
    fn curve(&self, name: String, grid: &[f64], predictor: Predictor) -> Series {
        let rate = |x: f64| {
            predictor
                .of(x)
                .map(|z| (x, self.link.mean(self.beta[0] + self.beta[1] * z)))
        };
        Series::new(name, grid.iter().map(|x| rate(*x)))
    }

    /// The pointwise 95 % band, (x, low, high), at each value of `grid` that has a predictor.
    fn band(&self, grid: &[f64], predictor: Predictor) -> Vec<(f64, f64, f64)> {
        grid.iter()
            .filter_map(|x| predictor.of(*x).map(|z| (z, *x)))
            .map(|(z, x)| {
                let (lo, hi) = crate::stats::band(self.link, self.beta, self.cov, z, 0.95);
                (x, lo, hi)
            })
            .collect()
    }
}

/// How a swept key's value becomes the fits' predictor (the summary's `margins` settings).
#[derive(Clone, Copy)]
struct Predictor {
    /// The fits read the logarithm of the value (none for values at or below zero).
    log: bool,
    /// The key is an error whose sign does not matter: the fits read its magnitude.
    magnitude: bool,
}

impl Predictor {
    fn of(self, x: f64) -> Option<f64> {
        let x = if self.magnitude { x.abs() } else { x };
        if self.log {
            (x > 0.0).then(|| x.ln())
        } else {
            Some(x)
        }
    }
}

/// `margin_{key}.svg` for swept key `k`, when the summary has fitted margins on it: per law the
/// fitted success curve with its pointwise 95 % band, the pooled empirical rates with Wilson
/// intervals, the level as a horizontal guide, and the margin (a vertical guide up to the
/// level) with its bound (a horizontal guide from the bound to the margin, at the level).
pub(super) fn margin_fit(
    data: &ReportData,
    keys: &[String],
    values: &[Vec<f64>],
    k: usize,
) -> Result<Option<Plot>, PlotError> {
    let key = &keys[k];
    let Some(entry) = swept_margins(&data.summary, key) else {
        return Ok(None);
    };
    let controllers = data.controllers();
    let fitted: Vec<Option<Fitted>> = controllers
        .iter()
        .map(|c| Fitted::of(&entry["laws"][c]))
        .collect();
    if fitted.iter().all(Option::is_none) {
        return Ok(None);
    }
    let settings = &data.summary["margins"]["settings"];
    let level = settings["level"].as_f64().unwrap_or(0.95);
    let predictor = Predictor {
        log: settings["scale"].as_str() == Some("log"),
        magnitude: entry["direction"].as_str() == Some("error"),
    };
    let xs_k = distinct(values.iter().map(|v| v[k]));
    let x = margin_span(&xs_k, &fitted);
    let y = Span::new(0.0, 1.0).padded();
    let curves = Curves::of(data, &controllers, &fitted, predictor, x);
    // Empirical rates, pooled over the other keys.
    let rates = curves
        .drawn
        .iter()
        .map(|&c| pooled_rates(data, values, &controllers[c], k, &xs_k))
        .collect::<Result<Vec<_>, _>>()?;
    let label = crate::keys::column_label(key);
    plot(
        format!("margin_{}.svg", file_part(key)),
        format!(
            "Fitted success vs {label}: {} crossing per law, 95 % band, one-sided bound",
            plain_tick(&level)
        ),
        None,
        "margin_fit",
        CHART_HEIGHT,
        &law_entries(&curves.series, &curves.drawn),
        |area| {
            let mut chart = chart(area, None, x.range(), y.range())?;
            axes(&mut chart, &label, "success rate", [None, None])?;
            let mut guides = draw_level(&mut chart, x, level)?;
            for (i, &c) in curves.drawn.iter().enumerate() {
                draw_fit(&mut chart, c, &curves.bands[i], &curves.series[i])?;
                guides += draw_rates(&mut chart, c, &rates[i])?;
                let f = fitted[c].as_ref().expect("drawn");
                guides += draw_margin(&mut chart, c, f, level, y.lo)?;
            }
            Ok(vec![Panel::new(x, y, &curves.series, guides)])
        },
    )
    .map(Some)
}

/// The summary's margins fitted on `key`, if any.
fn swept_margins<'s>(summary: &'s Value, key: &str) -> Option<&'s Value> {
    summary["margins"]["swept"]
        .as_array()
        .and_then(|a| a.iter().find(|m| m["key"].as_str() == Some(key)))
}

/// The margin plot's x axis: the key's values `xs_k`, and every law's margin and bound.
fn margin_span(xs_k: &[f64], fitted: &[Option<Fitted>]) -> Span {
    let marks = fitted
        .iter()
        .flatten()
        .flat_map(|f| [f.margin, f.bound])
        .flatten();
    Span::of(xs_k.iter().copied().chain(marks))
        .unwrap_or(Span::new(0.0, 1.0))
        .padded()
}

/// The fitted curves and bands of the laws with a fit, over the x axis.
struct Curves {
    /// Per drawn law its curve, named for the law and its link.
    series: Vec<Series>,
    /// Per drawn law its band, (x, low, high).
    bands: Vec<Vec<(f64, f64, f64)>>,
    /// The drawn laws' indices.
    drawn: Vec<usize>,
}

impl Curves {
    fn of(
        data: &ReportData,
        controllers: &[String],
        fitted: &[Option<Fitted>],
        predictor: Predictor,
        x: Span,
    ) -> Curves {
        let grid: Vec<f64> = (0..CURVE_POINTS)
            .map(|i| x.lo + (x.hi - x.lo) * i as f64 / (CURVE_POINTS - 1) as f64)
            .collect();
        let mut curves = Curves {
            series: Vec::new(),
            bands: Vec::new(),
            drawn: Vec::new(),
        };
        for (c, f) in fitted.iter().enumerate() {
            let Some(f) = f else { continue };
            let name = format!(
                "{} ({})",
                data.legend_name(None, &controllers[c]),
                f.link.name()
            );
            curves
                .series
                .push(f.curve(name, &grid, predictor).marked(c));
            curves.bands.push(f.band(&grid, predictor));
            curves.drawn.push(c);
        }
        curves
    }
}

/// `controller`'s success rate at each value of key `k` with trials, pooled over the other
/// keys: (value, rate, 95 % Wilson low, high).
fn pooled_rates(
    data: &ReportData,
    values: &[Vec<f64>],
    controller: &str,
    k: usize,
    xs_k: &[f64],
) -> Result<Vec<(f64, f64, f64, f64)>, PlotError> {
    let mut r = Vec::new();
    for &v in xs_k {
        let t = pooled(data, values, controller, &[(k, v)])?;
        if t.n > 0 {
            let (lo, hi) = wilson_interval(t.converged, t.n, Z95);
            r.push((v, t.rate(), lo, hi));
        }
    }
    Ok(r)
}

/// The level across the whole x axis; the guides drawn.
fn draw_level<CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'_, SVGBackend<'_>, CT>,
    x: Span,
    level: f64,
) -> Result<usize, PlotError> {
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![(x.lo, level), (x.hi, level)],
            BLACK.mix(0.4).stroke_width(1),
        )))
        .map_err(drawing)?;
    Ok(1)
}

/// Law `c`'s band, shaded, and its fitted curve over it.
fn draw_fit<CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'_, SVGBackend<'_>, CT>,
    c: usize,
    band: &[(f64, f64, f64)],
    curve: &Series,
) -> Result<(), PlotError> {
    let mut outline: Vec<(f64, f64)> = band.iter().map(|(x, _, hi)| (*x, *hi)).collect();
    outline.extend(band.iter().rev().map(|(x, lo, _)| (*x, *lo)));
    draw_area(chart, &outline, colour(c).mix(0.15).filled())?;
    draw_law(chart, curve, 4)
}

/// Law `c`'s pooled rates: a Wilson bar (a guide) and a dot each; the guides drawn.
fn draw_rates<CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'_, SVGBackend<'_>, CT>,
    c: usize,
    rates: &[(f64, f64, f64, f64)],
) -> Result<usize, PlotError> {
    let col = colour(c);
    chart
        .draw_series(
            rates.iter().map(|&(v, _, lo, hi)| {
                PathElement::new(vec![(v, lo), (v, hi)], col.stroke_width(1))
            }),
        )
        .map_err(drawing)?;
    chart
        .draw_series(
            rates
                .iter()
                .map(|&(v, r, _, _)| Circle::new((v, r), 3, col.filled())),
        )
        .map_err(drawing)?;
    Ok(rates.len())
}

/// Law `c`'s margin, a guide from the axis's foot `bottom` up to the level, and its bound, a
/// guide at the level from the bound to the margin; the guides drawn.
fn draw_margin<CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'_, SVGBackend<'_>, CT>,
    c: usize,
    f: &Fitted,
    level: f64,
    bottom: f64,
) -> Result<usize, PlotError> {
    let Some(m) = f.margin else {
        return Ok(0);
    };
    let mut marks = vec![vec![(m, bottom), (m, level)]];
    if let Some(b) = f.bound {
        marks.push(vec![(b, level), (m, level)]);
    }
    let guides = marks.len();
    chart
        .draw_series(
            marks
                .into_iter()
                .map(|m| PathElement::new(m, colour(c).stroke_width(3))),
        )
        .map_err(drawing)?;
    Ok(guides)
}

/// `success_heatmap_{controller}.svg`: over the first two sweep keys, pooled over the others.
pub(super) fn success_heatmap(
    data: &ReportData,
    keys: &[String],
    values: &[Vec<f64>],
    controller: &str,
) -> Result<Plot, PlotError> {
    let (xv, yv) = (
        distinct(values.iter().map(|v| v[0])),
        distinct(values.iter().map(|v| v[1])),
    );
    let (cells, rates) = heat_cells(data, values, controller, &xv, &yv)?;
    // Cell i spans i ± 0.5 whatever the spacing of the values (sweeps are often uneven).
    let cell_span = |n: usize| Span::new(-0.5, n as f64 - 0.5);
    let (x, y) = (cell_span(xv.len()), cell_span(yv.len()));
    let labels = [0, 1].map(|k| crate::keys::column_label(&keys[k]));
    let pooled_note = if keys.len() > 2 {
        " (pooled over the other keys)"
    } else {
        ""
    };
    plot(
        format!("success_heatmap_{}.svg", file_part(controller)),
        format!(
            "Success rate of {controller} over {} and {}{pooled_note}",
            labels[0], labels[1]
        ),
        None,
        "success_heatmap",
        CHART_HEIGHT + 40,
        &[],
        |area| {
            let mut chart = chart(area, None, x.range(), y.range())?;
            let (x_ticks, y_ticks) = (cell_ticks(&xv), cell_ticks(&yv));
            // A label per cell.
            axes_with(
                &mut chart,
                &labels[0],
                &labels[1],
                [Some(&x_ticks), Some(&y_ticks)],
                [xv.len(), yv.len()],
            )?;
            draw_cells(&mut chart, &cells, &rates)?;
            Ok(vec![Panel {
                cells,
                ..Panel::new(x, y, &[], 0)
            }])
        },
    )
}

/// Each cell with trials over the values `xv` of the first key and `yv` of the second: its
/// metadata and its success rate, which colours it and is printed in it.
fn heat_cells(
    data: &ReportData,
    values: &[Vec<f64>],
    controller: &str,
    xv: &[f64],
    yv: &[f64],
) -> Result<(Vec<CellMeta>, Vec<f64>), PlotError> {
    let mut cells = Vec::new();
    let mut rates = Vec::new();
    for (i, &x) in xv.iter().enumerate() {
        for (j, &y) in yv.iter().enumerate() {
            let t = pooled(data, values, controller, &[(0, x), (1, y)])?;
            if t.n > 0 {
                cells.push(CellMeta {
                    i,
                    j,
                    x,
                    y,
                    converged: t.converged,
                    n: t.n,
                });
                rates.push(t.rate());
            }
        }
    }
    Ok((cells, rates))
}

/// The cells coloured by their rates, then each rate printed in its cell.
fn draw_cells<CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'_, SVGBackend<'_>, CT>,
    cells: &[CellMeta],
    rates: &[f64],
) -> Result<(), PlotError> {
    chart
        .draw_series(cells.iter().zip(rates).map(|(c, &rate)| {
            let (x, y) = (c.i as f64, c.j as f64);
            Rectangle::new(
                [(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)],
                rate_colour(rate).filled(),
            )
        }))
        .map_err(drawing)?;
    let text = text_style(TICK_PX).pos(Pos::new(HPos::Center, VPos::Center));
    chart
        .draw_series(cells.iter().zip(rates).map(|(c, rate)| {
            let at = (c.i as f64, c.j as f64);
            Text::new(format!("{rate:.3}"), at, text.clone())
        }))
        .map_err(drawing)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::plots::render;
    use crate::report::plots::tests::{parse, synthetic};
    use serde_json::json;

    #[test]
    fn cdf_is_a_step_function_capped_in_size() {
        use super::super::figure::CDF_MAX_POINTS;
        // Distinct times in scrambled order, 90 % of the trials settled.
        let m = 100_000usize;
        let times: Vec<f64> = (0..m).map(|i| ((i * 7919) % m) as f64 * 1e-5).collect();
        let trials = (m as u64 * 10) / 9;
        let steps = cdf_steps(&SettleTimes::of(&times, trials), 2.0);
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
            cdf_steps(&SettleTimes::of(&[0.5, 0.2], 4), 1.0),
            [
                (0.0, 0.0),
                (0.2, 0.0),
                (0.2, 0.25),
                (0.5, 0.25),
                (0.5, 0.5),
                (1.0, 0.5)
            ]
        );
        assert_eq!(
            cdf_steps(&SettleTimes::of(&[], 4), 1.0),
            [(0.0, 0.0), (1.0, 0.0)]
        );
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
}
