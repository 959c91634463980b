//! What every plot is drawn with: the SVG document and its metadata ([`plot`]), its title and
//! legend, axis ranges ([`Span`]), data lines ([`Series`]), axes, markers and dashes, colours
//! and labels.

use super::error::PlotError;
use super::figure::Plot;
use super::font::{self, FONT, TEXT_PX, TICK_PX, WIDTH};
use crate::report::data::ReportData;
use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use serde::Serialize;
use std::ops::Range;

/// The chart height of a single-chart figure (title and legend come on top of it).
pub(super) const CHART_HEIGHT: u32 = 330;
/// The stroke width of a law's data line: the one a law's dash is given to (see [`dash`]).
pub(super) const LAW_LINE: u32 = 2;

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
/// Grid lines, opaque: a translucent line costs the PDF a transparency group of its own.
pub(super) const GRID_BOLD: RGBColor = RGBColor(204, 204, 204);
pub(super) const GRID_LIGHT: RGBColor = RGBColor(235, 235, 235);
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
    /// The law's dash (`stroke-dasharray`, px) on the line, where it has one ("" is solid).
    #[serde(skip_serializing_if = "Option::is_none")]
    dash: Option<&'static str>,
    #[serde(skip)]
    law: Option<usize>,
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
    /// The controller (index in `summary.controllers`) whose marker and dash the line wears.
    law: Option<usize>,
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
            law: None,
        }
    }

    /// The series as controller `c`'s line: its marker along it and its dash (drawn with
    /// [`draw_law`]).
    pub(super) fn marked(self, c: usize) -> Self {
        Series {
            law: Some(c),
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
            marker: self.law.map(|c| Marker::of(c).name()),
            dash: self.law.map(dash),
            law: self.law,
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

// ---- the document: title, charts, legend ----

pub(super) fn drawing(e: impl std::fmt::Display) -> PlotError {
    PlotError::Drawing(e.to_string())
}

/// What a legend entry shows beside its name.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Key {
    /// Controller `c`'s line: its colour, dash and marker.
    Law(usize),
    /// A filled area or a bar of this colour.
    Swatch(RGBColor),
    /// A thin line (a guide, a path) of this colour.
    Line(RGBColor),
    /// A black dot (a start).
    Dot,
    /// A cross of this colour (a target, a stopped trial).
    Cross(RGBColor),
}

/// One legend entry.
pub(super) struct Entry {
    pub(super) name: String,
    pub(super) key: Key,
}

impl Entry {
    pub(super) fn new(name: impl Into<String>, key: Key) -> Entry {
        Entry {
            name: name.into(),
            key,
        }
    }
}

/// Space around the title, legend and charts, px.
const MARGIN: i32 = 8;
/// The height of a title or legend line, px.
const LINE_HEIGHT: i32 = 24;
/// The width of a legend key (line, swatch, marker), px.
const KEY_WIDTH: i32 = 32;

/// The style of text whose SVG `font-size` is `px`.
pub(super) fn text_style(px: f64) -> TextStyle<'static> {
    (FONT, font::size(px)).into_font().color(&BLACK)
}

/// The laid-out width of `text` at `px`, with the shipped font's metrics.
pub(super) fn text_width(text: &str, px: f64) -> Result<i32, PlotError> {
    font::register();
    let (w, _) = text_style(px).font.box_size(text).map_err(drawing)?;
    Ok(w as i32)
}

/// `text` broken at spaces into lines no wider than `width` (a word wider than that keeps a
/// line of its own): a long title wraps instead of shrinking below the print size.
fn wrap(text: &str, px: f64, width: i32) -> Result<Vec<String>, PlotError> {
    let mut lines = Vec::new();
    let mut line = String::new();
    // A lone `%` stays with its number ("95 %" never breaks).
    let mut words: Vec<String> = Vec::new();
    for word in text.split(' ') {
        match words.last_mut() {
            Some(last) if word.starts_with('%') => *last = format!("{last} {word}"),
            _ => words.push(word.to_string()),
        }
    }
    for word in &words {
        let longer = if line.is_empty() {
            word.clone()
        } else {
            format!("{line} {word}")
        };
        if !line.is_empty() && text_width(&longer, px)? > width {
            lines.push(std::mem::replace(&mut line, word.clone()));
        } else {
            line = longer;
        }
    }
    if !line.is_empty() {
        lines.push(line);
    }
    Ok(lines)
}

/// Where the legend's entries go: a grid of one to three columns, an entry wider than a column
/// spanning as many as it needs, the column count the one giving the fewest rows (the fewest
/// columns among those).
struct LegendLayout {
    /// Each entry's column and row.
    cells: Vec<(i32, i32)>,
    rows: i32,
    column_width: i32,
}

impl LegendLayout {
    fn of(entries: &[Entry]) -> Result<LegendLayout, PlotError> {
        let space = WIDTH as i32 - 2 * MARGIN;
        let widths = entries
            .iter()
            .map(|e| Ok(KEY_WIDTH + 8 + text_width(&e.name, TEXT_PX)? + 16))
            .collect::<Result<Vec<i32>, PlotError>>()?;
        let place = |columns: i32| {
            let column_width = space / columns;
            let (mut col, mut row) = (0, 0);
            let mut cells = Vec::new();
            for w in &widths {
                let span = (w + column_width - 1) / column_width;
                if col > 0 && col + span > columns {
                    (col, row) = (0, row + 1);
                }
                cells.push((col, row));
                col += span;
            }
            let rows = if cells.is_empty() { 0 } else { row + 1 };
            LegendLayout {
                cells,
                rows,
                column_width,
            }
        };
        Ok((1..=3)
            .map(place)
            .min_by_key(|l| l.rows)
            .expect("three layouts"))
    }

    fn height(&self) -> u32 {
        if self.rows == 0 {
            0
        } else {
            (self.rows * LINE_HEIGHT + MARGIN) as u32
        }
    }
}

/// Draws a titled SVG document of width [`WIDTH`]: the title (wrapped) on top, `draw`'s
/// charts in an area `chart_height` high, the legend under them (outside every chart, so it
/// never hides data); and inserts the metadata of the panels `draw` returns.
pub(super) fn plot(
    file: String,
    title: String,
    point: Option<usize>,
    kind: &'static str,
    chart_height: u32,
    legend: &[Entry],
    draw: impl FnOnce(&Area) -> Result<Vec<Panel>, PlotError>,
) -> Result<Plot, PlotError> {
    font::register();
    let lines = wrap(&title, TEXT_PX, WIDTH as i32 - 2 * MARGIN)?;
    let title_height = (lines.len() as i32 * LINE_HEIGHT + MARGIN) as u32;
    let layout = LegendLayout::of(legend)?;
    let size = (WIDTH, title_height + chart_height + layout.height());
    let mut svg = String::new();
    let panels = {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(drawing)?;
        let centred = text_style(TEXT_PX).pos(Pos::new(HPos::Center, VPos::Center));
        for (i, line) in lines.iter().enumerate() {
            let y = MARGIN / 2 + i as i32 * LINE_HEIGHT + LINE_HEIGHT / 2;
            root.draw_text(line, &centred, (WIDTH as i32 / 2, y))
                .map_err(drawing)?;
        }
        let (_, rest) = root.split_vertically(title_height);
        let (charts, strip) = rest.split_vertically(chart_height);
        draw_legend(&strip, legend, &layout)?;
        let panels = draw(&charts)?;
        root.present().map_err(drawing)?;
        panels
    };
    let mut svg = with_dashes(svg, &panels);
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

fn draw_legend(strip: &Area, entries: &[Entry], layout: &LegendLayout) -> Result<(), PlotError> {
    let style = text_style(TEXT_PX).pos(Pos::new(HPos::Left, VPos::Center));
    for (e, &(col, row)) in entries.iter().zip(&layout.cells) {
        let x = MARGIN + col * layout.column_width;
        let y = row * LINE_HEIGHT + LINE_HEIGHT / 2;
        draw_key(strip, e.key, (x, y))?;
        strip
            .draw_text(&e.name, &style, (x + KEY_WIDTH + 8, y))
            .map_err(drawing)?;
    }
    Ok(())
}

/// A legend key with its left end at `(x, y)`. Lines are thin rectangles (see "Polylines" in
/// `docs/figures.md`), a law's in its dash.
fn draw_key(area: &Area, key: Key, (x, y): (i32, i32)) -> Result<(), PlotError> {
    let draw = |e: Rectangle<(i32, i32)>| area.draw(&e).map_err(drawing);
    let middle = (x + KEY_WIDTH / 2, y);
    match key {
        Key::Law(c) => {
            let col = colour(c);
            // Solid is one dash as long as the key. (Every dash length is positive.)
            let pattern: Vec<i32> = match dash(c) {
                "" => vec![KEY_WIDTH],
                d => d
                    .split(' ')
                    .map(|n| n.parse().expect("a dash length"))
                    .collect(),
            };
            let (mut at, mut on) = (x, true);
            for len in pattern.iter().cycle() {
                if at >= x + KEY_WIDTH {
                    break;
                }
                let end = (at + len).min(x + KEY_WIDTH);
                if on {
                    draw(Rectangle::new([(at, y - 1), (end, y + 1)], col.filled()))?;
                }
                (at, on) = (end, !on);
            }
            draw_marker(area, Marker::of(c), middle, col)
        }
        Key::Swatch(col) => draw(Rectangle::new(
            [(x, y - 6), (x + KEY_WIDTH, y + 6)],
            col.mix(0.5).filled(),
        )),
        Key::Line(col) => draw(Rectangle::new(
            [(x, y), (x + KEY_WIDTH, y + 1)],
            col.filled(),
        )),
        Key::Dot => area
            .draw(&Circle::new(middle, 3, BLACK.filled()))
            .map_err(drawing),
        Key::Cross(col) => area
            .draw(&Cross::new(middle, 5, col.stroke_width(2)))
            .map_err(drawing),
    }
}

// ---- charts ----

/// A chart filling `area`, its tick labels and axis names at print size.
pub(super) fn chart<'a, 'b, X: AsRangedCoord, Y: AsRangedCoord>(
    area: &'a Area<'b>,
    caption: Option<&str>,
    x: X,
    y: Y,
) -> Result<Chart<'a, 'b, X::CoordDescType, Y::CoordDescType>, PlotError> {
    let mut builder = ChartBuilder::on(area);
    if let Some(c) = caption {
        builder.caption(c, text_style(TEXT_PX));
    }
    builder
        .margin(MARGIN as u32)
        .margin_right(2 * MARGIN as u32)
        .x_label_area_size(54)
        .y_label_area_size(84)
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
) -> Result<(), PlotError>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    axes_with(chart, x_desc, y_desc, ticks, [5, 6])
}

/// The y ticks of a log axis over `y`: one per decade. plotters labels every power of ten when
/// asked for at least as many labels as there are decades (and fewer than ten per decade,
/// which would add the 2, 3, … between them).
pub(super) fn decades(y: Span) -> usize {
    let (lo, hi) = (y.lo.log10().ceil(), y.hi.log10().floor());
    if hi >= lo { (hi - lo) as usize + 1 } else { 1 }
}

/// [`axes`] with about `labels[0]` x and `labels[1]` y tick labels.
pub(super) fn axes_with<X, Y>(
    chart: &mut Chart<'_, '_, X, Y>,
    x_desc: &str,
    y_desc: &str,
    ticks: [TickLabels; 2],
    labels: [usize; 2],
) -> Result<(), PlotError>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    // Axis lines and tick marks would be `<polyline>`s, which are kept for data (see "Polylines"
    // in `docs/figures.md`): transparent, the SVG backend skips them; a rectangle frames the plot.
    let mut mesh = chart.configure_mesh();
    mesh.axis_style(TRANSPARENT)
        .bold_line_style(GRID_BOLD)
        .light_line_style(GRID_LIGHT)
        .max_light_lines(4)
        // Print-size labels: about five per axis by default, so that they never touch.
        .x_labels(labels[0])
        .y_labels(labels[1])
        .label_style(text_style(TICK_PX))
        .axis_desc_style(text_style(TEXT_PX))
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
pub(super) fn frame<X: Ranged, Y: Ranged>(chart: &Chart<'_, '_, X, Y>) -> Result<(), PlotError> {
    let frame = chart.plotting_area().strip_coord_spec();
    let (w, h) = frame.dim_in_pixel();
    frame
        .draw(&Rectangle::new(
            [(0, 0), (w as i32 - 1, h as i32 - 1)],
            BLACK,
        ))
        .map_err(drawing)
}

/// One `<polyline>` per piece, simplified at the drawing's resolution ([`simplified`]).
pub(super) fn draw_lines<CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'_, SVGBackend<'_>, CT>,
    series: &Series,
    style: ShapeStyle,
) -> Result<(), PlotError> {
    let pieces: Vec<Vec<(f64, f64)>> = series.pieces.iter().map(|p| simplified(chart, p)).collect();
    chart
        .draw_series(pieces.into_iter().map(|p| PathElement::new(p, style)))
        .map_err(drawing)?;
    Ok(())
}

/// A filled area (a band) with outline `outline`, simplified like a line.
pub(super) fn draw_area<CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'_, SVGBackend<'_>, CT>,
    outline: &[(f64, f64)],
    style: ShapeStyle,
) -> Result<(), PlotError> {
    let outline = simplified(chart, outline);
    chart
        .draw_series(std::iter::once(Polygon::new(outline, style)))
        .map_err(drawing)?;
    Ok(())
}

/// How far (px) a dropped vertex may lie from the drawn line: half a pixel, the rounding the
/// SVG's integer coordinates make anyway (a pixel is 0.53 pt in a 3.5-inch column).
const SIMPLIFY_PX: f64 = 0.5;

/// `points` without the vertices that lie within [`SIMPLIFY_PX`] of the line through the kept
/// ones, measured where the chart draws them (Ramer-Douglas-Peucker): a recorded trial's 1000
/// steps become the few dozen vertices that its picture needs, and a figure's files shrink by
/// as much. The first and last vertices are always kept.
pub(super) fn simplified<CT: CoordTranslate<From = (f64, f64)>>(
    chart: &ChartContext<'_, SVGBackend<'_>, CT>,
    points: &[(f64, f64)],
) -> Vec<(f64, f64)> {
    if points.len() <= 2 {
        return points.to_vec();
    }
    let px: Vec<(f64, f64)> = points
        .iter()
        .map(|p| {
            let (x, y) = chart.as_coord_spec().translate(p);
            (f64::from(x), f64::from(y))
        })
        .collect();
    let mut keep = vec![false; px.len()];
    keep[0] = true;
    keep[px.len() - 1] = true;
    let mut stack = vec![(0, px.len() - 1)];
    while let Some((a, b)) = stack.pop() {
        let ((ax, ay), (bx, by)) = (px[a], px[b]);
        let (dx, dy) = (bx - ax, by - ay);
        let len = dx.hypot(dy);
        let distance = |&(x, y): &(f64, f64)| {
            if len == 0.0 {
                (x - ax).hypot(y - ay)
            } else {
                (dy * (x - ax) - dx * (y - ay)).abs() / len
            }
        };
        let far = (a + 1..b)
            .map(|i| (i, distance(&px[i])))
            .max_by(|x, y| x.1.total_cmp(&y.1));
        if let Some((i, d)) = far
            && d > SIMPLIFY_PX
        {
            keep[i] = true;
            stack.push((a, i));
            stack.push((i, b));
        }
    }
    points
        .iter()
        .zip(keep)
        .filter_map(|(p, k)| k.then_some(*p))
        .collect()
}

/// A law's line (a [`Series::marked`] one): in its colour at [`LAW_LINE`] (which gets its
/// dash), with `markers` of its markers along it.
pub(super) fn draw_law<CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'_, SVGBackend<'_>, CT>,
    series: &Series,
    markers: usize,
) -> Result<(), PlotError> {
    let c = series.law.ok_or("a law's line without its law")?;
    draw_lines(chart, series, colour(c).stroke_width(LAW_LINE))?;
    draw_markers(chart, series, c, markers)
}

// ---- dashes: a law's line pattern, so that its lines read in greyscale too ----

/// `stroke-dasharray` of each law, by index (px; "" is solid).
const DASHES: [&str; 6] = ["", "9 4", "2 3", "9 3 2 3", "14 4", "5 5"];

/// The dash of the controller at index `c` of `summary.controllers`.
pub(super) fn dash(c: usize) -> &'static str {
    DASHES[c % DASHES.len()]
}

/// `svg` with each law's dash on its lines. plotters' SVG backend has no dashes: a law's line
/// is the only `<polyline>` in its exact colour, opaque, at [`LAW_LINE`] (everything else of
/// its colour is translucent or of another width), so the attribute is added there.
fn with_dashes(svg: String, panels: &[Panel]) -> String {
    let mut laws: Vec<usize> = panels
        .iter()
        .flat_map(|p| &p.series)
        .filter_map(|s| s.law)
        .collect();
    laws.sort_unstable();
    laws.dedup();
    laws.into_iter()
        .filter(|&c| !dash(c).is_empty())
        .fold(svg, |svg, c| {
            let RGBColor(r, g, b) = colour(c);
            let tag = format!(
                "<polyline fill=\"none\" opacity=\"1\" stroke=\"#{r:02X}{g:02X}{b:02X}\" \
                 stroke-width=\"{LAW_LINE}\" "
            );
            svg.replace(&tag, &format!("{tag}stroke-dasharray=\"{}\" ", dash(c)))
        })
}

// ---- markers: a law's shape, so that its lines read in greyscale too ----

/// A marker shape. None is a `<polyline>` or a `<polygon>` (see "Polylines" in
/// `docs/figures.md`): circles, rectangles and crossed lines.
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

/// One marker at `p`, in any coordinates (a chart's data or a legend's pixels).
fn draw_marker<CT>(
    area: &DrawingArea<SVGBackend<'_>, CT>,
    m: Marker,
    p: CT::From,
    col: RGBColor,
) -> Result<(), PlotError>
where
    CT: CoordTranslate,
    CT::From: Clone,
{
    let r = MARKER_R;
    let square =
        |style: ShapeStyle| EmptyElement::at(p.clone()) + Rectangle::new([(-r, -r), (r, r)], style);
    match m {
        Marker::Disc => area.draw(&Circle::new(p.clone(), r, col.filled())),
        Marker::Square => area.draw(&square(col.filled())),
        Marker::Cross => area.draw(&Cross::new(p.clone(), r, col.stroke_width(2))),
        Marker::Ring => area.draw(&Circle::new(p.clone(), r, col.stroke_width(2))),
        Marker::Box => area.draw(&square(col.stroke_width(2))),
        Marker::Dot => area.draw(&Circle::new(p.clone(), r / 2 + 1, col.filled())),
    }
    .map_err(drawing)
}

/// Markers along a drawn line: `count` of its vertices, evenly spaced and shifted by the
/// controller's index so that the markers of lines on top of each other do not coincide.
pub(super) fn draw_markers<CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'_, SVGBackend<'_>, CT>,
    series: &Series,
    c: usize,
    count: usize,
) -> Result<(), PlotError> {
    let points: Vec<(f64, f64)> = series.points().collect();
    if points.is_empty() {
        return Ok(());
    }
    let step = (points.len() / count.max(1)).max(1);
    let offset = (c * step / Marker::ALL.len()).min(step - 1);
    for p in points.into_iter().skip(offset).step_by(step) {
        draw_marker(chart.plotting_area(), Marker::of(c), p, colour(c))?;
    }
    Ok(())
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
        .map(|(k, v)| match v.as_f64() {
            Some(x) => crate::keys::value_label(k, x),
            None => format!("{k} = {v}"),
        })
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
