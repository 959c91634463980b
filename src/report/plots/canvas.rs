//! What every plot is drawn with: the SVG document and its metadata ([`plot`]), axis ranges
//! ([`Span`]), data lines ([`Series`]), axes, legends, colours and labels.

use super::Plot;
use crate::report::data::ReportData;
use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::element::IntoDynElement;
use plotters::prelude::*;
use serde::Serialize;
use std::ops::Range;

pub(super) const SIZE: (u32, u32) = (760, 500);
pub(super) const FONT: &str = "sans-serif";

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
pub(super) const FIRST_COLOUR: RGBColor = PALETTE[0];
pub(super) const WORST_COLOUR: RGBColor = PALETTE[3];
pub(super) const GUIDE_COLOUR: RGBColor = PALETTE[7];

pub(super) type Area<'b> = DrawingArea<SVGBackend<'b>, Shift>;
type Chart<'a, 'b, X, Y> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<X, Y>>;
/// A tick-label formatter replacing plotters' own.
type TickLabels<'f> = Option<&'f dyn Fn(&f64) -> String>;

#[derive(Serialize)]
struct Meta {
    kind: &'static str,
    panels: Vec<Panel>,
}

#[derive(Serialize)]
pub(super) struct Panel {
    pub(super) x_range: [f64; 2],
    pub(super) y_range: [f64; 2],
    pub(super) log_y: bool,
    pub(super) y_down: bool,
    pub(super) series: Vec<SeriesMeta>,
    pub(super) guides: usize,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub(super) cells: Vec<CellMeta>,
    /// The plotting area in pixels, where its aspect matters (image panels: the image at its
    /// true proportions).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) plot_px: Option<[u32; 2]>,
}

impl Panel {
    pub(super) fn new(x: Span, y: Span, series: &[Series], guides: usize) -> Self {
        Panel {
            x_range: x.bounds(),
            y_range: y.bounds(),
            log_y: false,
            y_down: false,
            series: series.iter().map(Series::meta).collect(),
            guides,
            cells: Vec::new(),
            plot_px: None,
        }
    }
}

#[derive(Serialize)]
pub(super) struct SeriesMeta {
    name: String,
    points: usize,
    pieces: usize,
    /// The law's marker drawn along the line, where it has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    marker: Option<&'static str>,
}

/// A heat-map cell in the metadata: where it is and how many trials it pools. Plain counts, so
/// that this layer knows nothing of where they come from (`outcomes` fills them in).
#[derive(Serialize)]
pub(super) struct CellMeta {
    /// Column and row, ascending values of the first and second key.
    pub(super) i: usize,
    pub(super) j: usize,
    pub(super) x: f64,
    pub(super) y: f64,
    /// Converged and run trials pooled in the cell.
    pub(super) converged: u64,
    pub(super) n: u64,
}

/// A closed interval of data values: an axis range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Span {
    pub(super) lo: f64,
    pub(super) hi: f64,
}

impl Span {
    pub(super) const fn new(lo: f64, hi: f64) -> Span {
        Span { lo, hi }
    }

    /// The smallest span holding every finite value; `None` if there is none.
    pub(super) fn of(values: impl IntoIterator<Item = f64>) -> Option<Span> {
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
    pub(super) fn padded(self) -> Span {
        let m = if self.hi > self.lo {
            0.04 * (self.hi - self.lo)
        } else {
            (0.05 * self.lo.abs()).max(0.5)
        };
        Span::new(self.lo - m, self.hi + m)
    }

    /// `padded` for a log axis (`lo > 0`): a factor instead of a margin.
    pub(super) fn padded_log(self) -> Span {
        Span::new(self.lo / 1.5, self.hi * 1.5)
    }

    /// `self`, widened to hold `data` if it does not already.
    pub(super) fn cover(self, data: Option<Span>) -> Span {
        match data {
            Some(d) if !self.contains(d) => self.union(d).padded(),
            _ => self,
        }
    }

    pub(super) fn range(self) -> Range<f64> {
        self.lo..self.hi
    }

    fn bounds(self) -> [f64; 2] {
        [self.lo, self.hi]
    }
}

/// One data line, split into the unbroken pieces it is drawn as.
pub(super) struct Series {
    pub(super) name: String,
    pieces: Vec<Vec<(f64, f64)>>,
    marker: Option<Marker>,
}

impl Series {
    /// Breaks the line at every `None` and every non-finite point.
    pub(super) fn new(name: String, points: impl IntoIterator<Item = Option<(f64, f64)>>) -> Self {
        let points: Vec<_> = points.into_iter().map(|p| p.filter(finite)).collect();
        let pieces = points
            .split(Option::is_none)
            .filter(|piece| !piece.is_empty())
            .map(|piece| piece.iter().flatten().copied().collect())
            .collect();
        Series {
            name,
            pieces,
            marker: None,
        }
    }

    /// The series with the marker of controller `c` along it.
    pub(super) fn marked(self, c: usize) -> Self {
        Series {
            marker: Some(Marker::of(c)),
            ..self
        }
    }

    pub(super) fn points(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.pieces.iter().flatten().copied()
    }

    fn meta(&self) -> SeriesMeta {
        SeriesMeta {
            name: self.name.clone(),
            points: self.pieces.iter().map(Vec::len).sum(),
            pieces: self.pieces.len(),
            marker: self.marker.map(Marker::name),
        }
    }
}

pub(super) fn finite(p: &(f64, f64)) -> bool {
    p.0.is_finite() && p.1.is_finite()
}

pub(super) fn xs(series: &[Series]) -> impl Iterator<Item = f64> + '_ {
    series.iter().flat_map(|s| s.points().map(|p| p.0))
}

pub(super) fn ys(series: &[Series]) -> impl Iterator<Item = f64> + '_ {
    series.iter().flat_map(|s| s.points().map(|p| p.1))
}

// ---- drawing helpers shared by the plots ----

pub(super) fn drawing(e: impl std::fmt::Display) -> String {
    format!("drawing a plot: {e}")
}

/// Draws a titled SVG document with `draw` and inserts the metadata of the panels it returns.
pub(super) fn plot(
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

pub(super) fn chart<'a, 'b, X: AsRangedCoord, Y: AsRangedCoord>(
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
pub(super) fn axes<X, Y>(
    chart: &mut Chart<'_, '_, X, Y>,
    x_desc: &str,
    y_desc: &str,
    ticks: [TickLabels; 2],
) -> Result<(), String>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    // Axis lines and tick marks would be `<polyline>`s, which are kept for data (see "Polylines" in
    // the `plots` module documentation): transparent, the SVG backend skips them; a rectangle frames the plot.
    let mut mesh = chart.configure_mesh();
    mesh.axis_style(TRANSPARENT)
        .max_light_lines(4)
        .x_desc(x_desc)
        .y_desc(y_desc);
    // Plotters' own labels keep a decimal the data do not have ("0.0, 50.0"): by default, the
    // shortest decimal of the tick, without trailing zeros.
    mesh.x_label_formatter(ticks[0].unwrap_or(&plain_tick));
    mesh.y_label_formatter(ticks[1].unwrap_or(&plain_tick));
    mesh.draw().map_err(drawing)?;
    frame(chart)
}

/// The plot's frame, a rectangle (axis lines would be `<polyline>`s).
pub(super) fn frame<X: Ranged, Y: Ranged>(chart: &Chart<'_, '_, X, Y>) -> Result<(), String> {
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
pub(super) fn draw_lines<CT: CoordTranslate<From = (f64, f64)>>(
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
pub(super) fn legend_entry<'a, 'b, CT, E>(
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

/// A legend swatch: a rectangle, not a line (see "Polylines" in the `plots` module
/// documentation).
pub(super) fn swatch(c: RGBColor) -> impl Fn((i32, i32)) -> Rectangle<(i32, i32)> {
    move |(x, y)| Rectangle::new([(x, y - 3), (x + 14, y + 3)], c.filled())
}

pub(super) fn legend<'a, 'b: 'a, CT: CoordTranslate>(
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

// ---- markers: a law's shape, so that its lines read in greyscale too ----

/// A marker shape. None is a `<polyline>` or a `<polygon>` (see "Polylines" in the `plots`
/// module documentation): circles, rectangles and crossed lines.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Marker {
    Disc,
    Square,
    Cross,
    Ring,
    Box,
    Dot,
}

impl Marker {
    const ALL: [Marker; 6] = [
        Marker::Disc,
        Marker::Square,
        Marker::Cross,
        Marker::Ring,
        Marker::Box,
        Marker::Dot,
    ];

    /// The marker of the controller at index `c` of `summary.controllers`.
    pub(super) fn of(c: usize) -> Marker {
        Marker::ALL[c % Marker::ALL.len()]
    }

    pub(super) fn name(self) -> &'static str {
        match self {
            Marker::Disc => "disc",
            Marker::Square => "square",
            Marker::Cross => "cross",
            Marker::Ring => "ring",
            Marker::Box => "box",
            Marker::Dot => "dot",
        }
    }
}

/// Marker radius, px.
const MARKER_R: i32 = 4;

/// Markers along a drawn line: `count` of its vertices, evenly spaced and shifted by the
/// controller's index so that the markers of lines on top of each other do not coincide.
pub(super) fn draw_markers<CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'_, SVGBackend<'_>, CT>,
    series: &Series,
    c: usize,
    count: usize,
) -> Result<(), String> {
    let points: Vec<(f64, f64)> = series.points().collect();
    if points.is_empty() {
        return Ok(());
    }
    let step = (points.len() / count.max(1)).max(1);
    let offset = (c * step / Marker::ALL.len()).min(step - 1);
    let at: Vec<(f64, f64)> = points.into_iter().skip(offset).step_by(step).collect();
    let (col, r) = (colour(c), MARKER_R);
    let square = |p: (f64, f64), style: ShapeStyle| {
        EmptyElement::at(p) + Rectangle::new([(-r, -r), (r, r)], style)
    };
    let drawn = match Marker::of(c) {
        Marker::Disc => chart
            .draw_series(at.iter().map(|p| Circle::new(*p, r, col.filled())))
            .map(|_| ()),
        Marker::Square => chart
            .draw_series(at.iter().map(|p| square(*p, col.filled())))
            .map(|_| ()),
        Marker::Cross => chart
            .draw_series(at.iter().map(|p| Cross::new(*p, r, col.stroke_width(2))))
            .map(|_| ()),
        Marker::Ring => chart
            .draw_series(at.iter().map(|p| Circle::new(*p, r, col.stroke_width(2))))
            .map(|_| ()),
        Marker::Box => chart
            .draw_series(at.iter().map(|p| square(*p, col.stroke_width(2))))
            .map(|_| ()),
        Marker::Dot => chart
            .draw_series(at.iter().map(|p| Circle::new(*p, r / 2 + 1, col.filled())))
            .map(|_| ()),
    };
    drawn.map_err(drawing)
}

/// A law's legend entry: its colour as a swatch with its marker on it.
pub(super) fn law_legend<'a, 'b: 'a, CT>(
    chart: &mut ChartContext<'a, SVGBackend<'b>, CT>,
    name: &str,
    c: usize,
) -> Result<(), String>
where
    CT: CoordTranslate<From = (f64, f64)>,
{
    let (col, r) = (colour(c), MARKER_R);
    let bar = move |(x, y): (i32, i32)| {
        EmptyElement::at((x, y)) + Rectangle::new([(0, -2), (16, 2)], col.filled())
    };
    match Marker::of(c) {
        Marker::Disc => legend_entry(chart, name, move |p| {
            bar(p) + Circle::new((8, 0), r, col.filled())
        }),
        Marker::Square => legend_entry(chart, name, move |p| {
            bar(p) + Rectangle::new([(8 - r, -r), (8 + r, r)], col.filled())
        }),
        Marker::Cross => legend_entry(chart, name, move |p| {
            bar(p) + Cross::new((8, 0), r, col.stroke_width(2))
        }),
        Marker::Ring => legend_entry(chart, name, move |p| {
            bar(p) + Circle::new((8, 0), r, col.stroke_width(2))
        }),
        Marker::Box => legend_entry(chart, name, move |p| {
            bar(p) + Rectangle::new([(8 - r, -r), (8 + r, r)], col.stroke_width(2))
        }),
        Marker::Dot => legend_entry(chart, name, move |p| {
            bar(p) + Circle::new((8, 0), r / 2 + 1, col.filled())
        }),
    }
}

// ---- colours ----

pub(super) fn colour(controller: usize) -> RGBColor {
    PALETTE[controller % PALETTE.len()]
}

/// Red (0) through yellow (0.5) to green (1), ColorBrewer's RdYlGn ends.
pub(super) fn rate_colour(rate: f64) -> RGBColor {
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

// ---- labels ----

/// `point 3 (key = 0.5, other = 2)`.
pub(super) fn point_label(data: &ReportData, p: usize) -> String {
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
pub(super) fn file_part(s: &str) -> String {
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

/// Tick labels of a heat-map axis: the value at each cell index, nothing between cells.
pub(super) fn cell_ticks(values: &[f64]) -> impl Fn(&f64) -> String + '_ {
    |v| {
        let i = v.round();
        match values.get(i as usize) {
            Some(value) if (v - i).abs() < 1e-9 && i >= 0.0 => format!("{value}"),
            _ => String::new(),
        }
    }
}

/// Tick labels of a log axis: plotters prints its powers of ten as computed (9.999999999e-5).
/// A tick on a linear axis: at most six decimals, trailing zeros dropped (`50`, `0.25`, `1e-7`
/// rounds to `0`).
pub(super) fn plain_tick(v: &f64) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

pub(super) fn log_tick(v: &f64) -> String {
    if (1e-3..1e4).contains(&v.abs()) {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.0e}")
    }
}
