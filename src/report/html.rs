//! `index.html`: one self-contained page (no network: the SVGs are inline) with the campaign's
//! identity, the per-point tables of `summary.json`, the paired comparisons in words, and the
//! plots. Every number taken from the summary carries its JSON pointer in `data-path`, so a
//! test can check the page shows what the summary says.

use super::data::ReportData;
use super::plots::Plot;
use crate::config::settings::Scale;
use crate::model::{Law, Metric};
use crate::schema::summary::margins::{LinkFit, Margin};
use crate::schema::summary::odds::{Standardised, SuccessModel};
use crate::schema::summary::sobol::{Entry, Output, Outputs, PointSobol, SobolDesign};
use crate::schema::summary::stopping::Reason;
use crate::schema::summary::verdict::{ALPHA, MIN_TRIALS, Ranked, Separation};
use crate::schema::summary::{
    Censored, ControllerSummary, DeviceType, Paired, PointSummary, SLOW_WITHIN_HORIZONS,
    SettleAllTrials, Summary,
};
use crate::stats::{self, Link, Undefined};
use serde_json::Number;
use std::fmt::Write;

pub(crate) const STYLE: &str = "body{font-family:sans-serif;max-width:80em;margin:2em auto;padding:0 1em;color:#222}\
table{border-collapse:collapse;margin:0.5em 0 1.5em}td,th{border:1px solid #ccc;padding:0.25em 0.6em;text-align:right;white-space:nowrap}\
th{background:#f3f3f3}td:first-child,th:first-child{text-align:left}figure{display:inline-block;margin:0.5em;vertical-align:top}\
figcaption{font-size:0.9em;color:#555}code{background:#f3f3f3;padding:0 0.2em}.muted{color:#777}";

pub(crate) fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A JSON pointer segment (RFC 6901).
fn segment(s: &str) -> String {
    s.replace('~', "~0").replace('/', "~1")
}

/// `v` with four significant digits, in plain or scientific notation, whichever is shorter to
/// read.
pub(crate) fn significant(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let exponent = v.abs().log10().floor() as i32;
    if (-3..5).contains(&exponent) {
        let decimals = (3 - exponent).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.3e}")
    }
}

/// Below this a p-value is shown as "< 1e-10".
const P_FLOOR: f64 = 1e-10;

/// The keys shown per controller in the sensitivity tables.
const SHOWN: usize = 5;

/// Whether the summary's value at `path` is a p-value (`mcnemar_p`, `wilcoxon_p_holm`, a
/// goodness of fit's or an odds ratio's `p`, ...).
fn is_p_value(path: &str) -> bool {
    let last = path.rsplit('/').next().unwrap_or("");
    last == "p" || last.ends_with("_p") || last.ends_with("_p_holm") || last == "p_holm"
}

/// A field of the summary as `summary.json` holds it: the number serde_json writes for it, so
/// that `data-value` is the file's text (an integer without a decimal point, a float in its
/// shortest round-trip form), or `None` where the file has `null` (a non-finite float, an
/// absent value).
trait JsonNumber: Copy {
    fn to_number(self) -> Option<Number>;
}

impl JsonNumber for f64 {
    fn to_number(self) -> Option<Number> {
        Number::from_f64(self)
    }
}

impl JsonNumber for u64 {
    fn to_number(self) -> Option<Number> {
        Some(self.into())
    }
}

impl JsonNumber for u32 {
    fn to_number(self) -> Option<Number> {
        Some(self.into())
    }
}

impl JsonNumber for usize {
    fn to_number(self) -> Option<Number> {
        Some(self.into())
    }
}

impl<T: JsonNumber> JsonNumber for Option<T> {
    fn to_number(self) -> Option<Number> {
        self.and_then(JsonNumber::to_number)
    }
}

/// `v` where it is a number in `summary.json` (a non-finite float is `null` there).
fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// The name serde gives `value` in `summary.json` (an enum's variant, as the file spells it).
fn json_name<T: serde::Serialize>(value: &T) -> String {
    serde_json::to_value(value)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

fn dash(tag: &str) -> String {
    format!("<{tag} class=\"muted\">–</{tag}>")
}

/// The summary's number `value`, at `path` in it, in a `tag` element, or a dash where it has
/// none.
fn number(path: &str, value: impl JsonNumber, tag: &str) -> String {
    let Some(n) = value.to_number() else {
        return dash(tag);
    };
    let v = n.as_f64().unwrap_or(f64::NAN);
    let text = match n.as_u64() {
        Some(i) => i.to_string(),
        // A p-value this small says only that it is small.
        None if is_p_value(path) && v < P_FLOOR => format!("&lt; {P_FLOOR:e}"),
        None => significant(v),
    };
    // The exact value beside the rounded one: a reader (or a test) gets every digit.
    format!(
        "<{tag} data-path=\"{}\" data-value=\"{n}\">{text}</{tag}>",
        escape(path)
    )
}

fn td(path: &str, value: impl JsonNumber) -> String {
    number(path, value, "td")
}

fn span(path: &str, value: impl JsonNumber) -> String {
    number(path, value, "span")
}

/// "key{separator}value, ..." over `entries`, each value a span at `{pointer}/{key}`; `None`
/// when there are none.
fn keyed_spans<K: AsRef<str>, V: JsonNumber>(
    pointer: &str,
    entries: impl IntoIterator<Item = (K, V)>,
    separator: &str,
) -> Option<String> {
    let list = entries
        .into_iter()
        .map(|(k, v)| {
            let k = k.as_ref();
            let value = span(&format!("{pointer}/{}", segment(k)), v);
            format!("{}{separator}{value}", escape(k))
        })
        .collect::<Vec<_>>()
        .join(", ");
    (!list.is_empty()).then_some(list)
}

/// Point `p`'s swept values, "key = value, ..."; `None` without a sweep.
fn sweep_spans(point: &PointSummary, p: usize) -> Option<String> {
    keyed_spans(
        &format!("/points/{p}/sweep"),
        point.sweep.iter().map(|(k, v)| (k, *v)),
        " = ",
    )
}

/// The SVG as an element of the page: the XML declaration and namespace declarations dropped
/// (HTML puts `<svg>` in its namespace), so the page has no URL in it.
fn inline_svg(svg: &str) -> String {
    let start = svg.find("<svg").unwrap_or(0);
    svg[start..]
        .replacen(" xmlns=\"http://www.w3.org/2000/svg\"", "", 1)
        .replacen(" xmlns:xlink=\"http://www.w3.org/1999/xlink\"", "", 1)
}

fn figures(out: &mut String, plots: &[&Plot]) {
    for plot in plots {
        let _ = writeln!(
            out,
            "<figure id=\"{}\">{}<figcaption>{} (<code>plots/{}</code>)</figcaption></figure>",
            escape(&plot.file),
            inline_svg(&plot.svg),
            escape(&plot.title),
            escape(&plot.file)
        );
    }
}

/// The adapter the campaign ran on, in words.
fn adapter_words(s: &Summary) -> String {
    let Some(a) = &s.adapter else {
        return "none (CPU reference)".to_string();
    };
    // A software renderer (lavapipe's llvmpipe) runs the same WGSL on the CPU, so its results
    // stand for a hardware GPU's; the reader should not think otherwise.
    let software = if a.device_type == DeviceType::Cpu {
        "; a software renderer on the CPU: the WGSL program a hardware GPU runs, in f32, results equal up to rounding; only the speed differs"
    } else {
        ""
    };
    format!(
        "{} ({}, {}{software})",
        a.name,
        json_name(&a.backend),
        a.driver
    )
}

/// The trials per controller and point, and for an adaptive campaign how it came to them.
fn trials_words(s: &Summary) -> String {
    let trials = span("/trials", s.trials);
    let Some(u) = &s.until else {
        return trials;
    };
    let target = span(
        "/until/rule/success_ci_halfwidth",
        u.rule.success_ci_halfwidth,
    );
    let stop = match u.reason {
        Reason::TargetMet => format!("stopped when every half-width was at most {target}"),
        Reason::MaxTrials => format!(
            "stopped at max_trials = {}, the target {target} not met",
            span("/until/rule/max_trials", u.rule.max_trials)
        ),
    };
    // The summary has no `/until/widest/halfwidth` (the width is `widest.value`), so this is
    // a dash; showing `value` would change the page.
    let widest = span("/until/widest/halfwidth", None::<f64>);
    format!(
        "{trials} (adaptive: {} rounds of {}, {stop}; the widest Wilson half-width {widest} for {} at point {}; intervals after a data-dependent stop are approximate)",
        span("/until/rounds", u.rounds),
        span("/until/rule/block", u.rule.block),
        escape(u.widest.controller.name()),
        span("/until/widest/point", u.widest.point),
    )
}

/// What the campaign tested, first: `conditions` of the summary.
fn conditions(out: &mut String, s: &Summary) {
    out.push_str(
        "<h2>Conditions</h2>\n<p>Every setting other than its default, every drawn key and every \
         swept key (the rest of the config is the rig: <a href=\"config.toml\">config.toml</a>).</p>\n\
         <table>\n<tr><th>setting</th><th>key</th><th></th><th>value</th></tr>\n",
    );
    for c in &s.conditions {
        let _ = writeln!(
            out,
            "<tr><td>{}</td><td><code>{}</code></td><td>{}</td><td>{}</td></tr>",
            escape(&c.label),
            escape(&c.key),
            json_name(&c.how),
            escape(&c.value)
        );
    }
    out.push_str("</table>\n");
    conditioned(out, s);
}

/// The beams a rejection loop conditions: what the pilot admitted and the range the
/// campaign's beams realised.
fn conditioned(out: &mut String, s: &Summary) {
    if s.points.iter().all(|p| p.conditioned.is_empty()) {
        return;
    }
    out.push_str(
        "<p>Beams drawn on a cone are redrawn until the rig reaches them: the fraction of draws \
         admitted (a pilot at setup) and the angles from z_nom the campaign's beams realised.</p>\n\
         <table>\n<tr><th>point</th><th>beam</th><th>cone, °</th><th>admitted</th>\
         <th>pilot's widest, °</th><th>realised, °</th></tr>\n",
    );
    for (p, point) in s.points.iter().enumerate() {
        for (i, c) in point.conditioned.iter().enumerate() {
            let at = format!("/points/{p}/conditioned/{i}");
            let realised = match c.realised_deg {
                Some(_) => format!(
                    "<td>{} – {}</td>",
                    span(
                        &format!("{at}/realised_deg/0"),
                        c.realised_deg.map(|r| r[0])
                    ),
                    span(
                        &format!("{at}/realised_deg/1"),
                        c.realised_deg.map(|r| r[1])
                    )
                ),
                None => "<td>–</td>".into(),
            };
            let _ = writeln!(
                out,
                "<tr><td>{p}</td><td><code>{}</code></td>{}{}{}{realised}</tr>",
                escape(&c.beam),
                td(&format!("{at}/cone_deg"), c.cone_deg),
                td(&format!("{at}/acceptance"), c.acceptance),
                td(&format!("{at}/pilot_widest_deg"), c.pilot_widest_deg),
            );
        }
    }
    out.push_str("</table>\n");
}

fn identity(out: &mut String, s: &Summary, recordings: usize) {
    let rows = [
        ("campaign", escape(&s.name)),
        (
            "config SHA-256",
            format!("<code>{}</code>", escape(&s.config_hash)),
        ),
        ("seed", span("/seed", s.seed)),
        ("trials per controller and point", trials_words(s)),
        ("sweep points", s.points.len().to_string()),
        ("laservs version", escape(&s.version)),
        ("backend", escape(&s.backend)),
        ("adapter", escape(&adapter_words(s))),
        ("run time, s", span("/run/elapsed_s", s.run.elapsed_s)),
        (
            "recorded trials",
            format!(
                "{recordings} in <code>trajectories.mcap</code> (open it in Foxglove), recorded on the {} backend",
                escape(&s.trajectory_backend)
            ),
        ),
    ];
    out.push_str("<table>\n");
    for (k, v) in rows {
        let _ = writeln!(out, "<tr><th>{k}</th><td>{v}</td></tr>");
    }
    out.push_str("</table>\n");
}

fn point_table(out: &mut String, point: &PointSummary, p: usize, controllers: &[Law]) {
    out.push_str(
        "<table>\n<tr><th>controller</th><th>trials</th><th>converged</th><th>success rate</th>\
         <th>95 % interval</th><th>settle p50, s, all trials</th><th>settle p90, s, all trials</th>\
         <th>settle p50, s, converged only</th><th>settle p90, s, converged only</th>\
         <th>final error p50, px</th><th>final error p99, px</th><th>failures</th></tr>\n",
    );
    for &c in controllers {
        let base = format!("/points/{p}/controllers/{}", segment(c.name()));
        let _ = writeln!(
            out,
            "{}",
            controller_row(&base, c, point.controllers.get(&c))
        );
    }
    out.push_str("</table>\n");
    let _ = writeln!(
        out,
        "<p>A <code>not_converged</code> trial is <em>slow</em> when its error still decays and, \
         at its tail rate (<code>tail_rate_per_s</code>, over the last 20 % of the steps), would \
         reach the tolerance within {} horizons; otherwise <em>stalled</em>. A longer horizon \
         rescues the slow ones only.</p>",
        SLOW_WITHIN_HORIZONS
    );
}

/// Law `c`'s row of a point's table, its numbers at `base` (dashes where the point has no such
/// law).
fn controller_row(base: &str, c: Law, cs: Option<&ControllerSummary>) -> String {
    let metric = |m: Metric, q: &str, quantile: fn(&stats::Summary) -> f64| {
        let summary = cs.and_then(|c| c.metrics.get(&m)).and_then(Option::as_ref);
        td(
            &format!("{base}/metrics/{}/{q}", m.name()),
            summary.map(quantile),
        )
    };
    let all = |q: &str, quantile: fn(&SettleAllTrials) -> Censored| {
        let settle = cs.and_then(|c| c.settle_all_trials.as_ref());
        settle_all_cell(
            &format!("{base}/settle_all_trials/{q}"),
            settle.map(quantile),
        )
    };
    format!(
        "<tr><td>{}</td>{}{}{}<td>[{}, {}]</td>{}{}{}{}{}{}<td>{}</td></tr>",
        escape(c.name()),
        td(&format!("{base}/n"), cs.map(|c| c.n)),
        td(&format!("{base}/converged"), cs.map(|c| c.converged)),
        td(&format!("{base}/success_rate"), cs.map(|c| c.success_rate)),
        span(
            &format!("{base}/success_ci95/0"),
            cs.map(|c| c.success_ci95[0])
        ),
        span(
            &format!("{base}/success_ci95/1"),
            cs.map(|c| c.success_ci95[1])
        ),
        all("p50", |a| a.p50),
        all("p90", |a| a.p90),
        metric(Metric::SettleTimeS, "p50", |q| q.p50),
        metric(Metric::SettleTimeS, "p90", |q| q.p90),
        metric(Metric::FinalErrorPx, "p50", |q| q.p50),
        metric(Metric::FinalErrorPx, "p99", |q| q.p99),
        failures_words(base, cs),
    )
}

/// A settle-time quantile over every trial (at `at`), a trial that did not settle counting as
/// later than the horizon.
fn settle_all_cell(at: &str, quantile: Option<Censored>) -> String {
    match quantile {
        Some(q) if q.beyond_horizon => "<td>&gt; horizon</td>".to_string(),
        Some(q) => td(&format!("{at}/value"), q.value),
        None => "<td>–</td>".to_string(),
    }
}

/// The count of each failure, and how the `not_converged` ones split.
fn failures_words(base: &str, cs: Option<&ControllerSummary>) -> String {
    let Some(cs) = cs else {
        return "–".into();
    };
    let counts = cs.failures.iter().map(|(f, n)| (f.name(), *n));
    let mut failures =
        keyed_spans(&format!("{base}/failures"), counts, " ").unwrap_or_else(|| "–".into());
    if let Some(split) = cs.not_converged_split
        && split.slow + split.stalled > 0
    {
        let _ = write!(
            failures,
            " (slow {}, stalled {})",
            split.slow, split.stalled
        );
    }
    failures
}

/// The paired comparisons of a point as one table: for each pair, the trials both, only a,
/// only b and neither converged, McNemar's p on success and Wilcoxon's on the settle times
/// where both converged, each with its Holm adjustment. Identical pairs are said so instead of
/// tested, and below [`MIN_TRIALS`] trials no test is shown (the counts still are).
fn paired(out: &mut String, s: &Summary, point: &PointSummary, p: usize) {
    if point.paired.is_empty() {
        return;
    }
    let n = u64::from(s.trials);
    let tested = n >= MIN_TRIALS;
    let _ = writeln!(
        out,
        "<p>Paired comparisons, on the same trials: where both laws, only a, only b or neither \
         converged; McNemar's exact test on success; Wilcoxon's signed-rank test on the settle \
         time a − b where both converged (its median difference, s), and over all trials, a \
         trial that did not settle counting as later than any that did (no survivorship \
         bias); Holm's adjustment over the point's pairs.{}</p>",
        if tested {
            String::new()
        } else {
            format!(
                " With {n} trial{} there are too few for a test (at least {}).",
                if n == 1 { "" } else { "s" },
                MIN_TRIALS
            )
        }
    );
    out.push_str(
        "<table class=\"paired\">\n<tr><th>a</th><th>b</th><th>both</th><th>only a</th>\
         <th>only b</th><th>neither</th><th>McNemar p</th><th>Holm</th>\
         <th>median a − b, s</th><th>Wilcoxon p</th><th>Holm</th>\
         <th>Wilcoxon p, all trials</th><th>Holm</th></tr>\n",
    );
    for (i, pair) in point.paired.iter().enumerate() {
        let row = paired_row(&format!("/points/{p}/paired/{i}"), pair, tested);
        let _ = writeln!(out, "{row}");
    }
    out.push_str("</table>\n");
}

/// One pair's row, its numbers at `base`.
fn paired_row(base: &str, pair: &Paired, tested: bool) -> String {
    let at = |k: &str| format!("{base}/{k}");
    let counts = format!(
        "{}{}{}{}",
        td(&at("both"), pair.both),
        td(&at("only_a"), pair.only_a),
        td(&at("only_b"), pair.only_b),
        td(&at("neither"), pair.neither)
    );
    let tests = if pair.identical {
        "<td colspan=\"7\">identical on every trial: no test</td>".to_string()
    } else if !tested {
        "<td colspan=\"7\" class=\"muted\">too few trials for a test</td>".to_string()
    } else {
        format!(
            "{}{}{}{}{}{}{}",
            td(&at("mcnemar_p"), pair.mcnemar_p),
            td(&at("mcnemar_p_holm"), pair.mcnemar_p_holm),
            td(&at("median_diff_settle_s"), pair.median_diff_settle_s),
            td(&at("wilcoxon_p"), pair.wilcoxon_p),
            td(&at("wilcoxon_p_holm"), pair.wilcoxon_p_holm),
            td(&at("wilcoxon_all_p"), pair.wilcoxon_all_p),
            td(&at("wilcoxon_all_p_holm"), pair.wilcoxon_all_p_holm)
        )
    };
    let sign = if pair.identical { " ≡" } else { "" };
    format!(
        "<tr><td><b>{}</b>{sign}</td><td><b>{}</b></td>{counts}{tests}</tr>",
        escape(pair.a.name()),
        escape(pair.b.name())
    )
}

/// A Saltelli design's outputs: the key in the summary, the words on the page, the field.
type SobolOutput = (&'static str, &'static str, fn(&Outputs) -> &Output);

const SOBOL_OUTPUTS: [SobolOutput; 2] = [
    ("success", "success", |o| &o.success),
    ("settle_time_s", "settle time", |o| &o.settle_time_s),
];

/// A Saltelli design's Sobol' indices at point `p`: per output a table of every input's
/// first-order and total index per controller (each with its 95 % bootstrap interval), then
/// the inputs that drive each pair's difference most.
fn sobol(out: &mut String, s: &Summary, point: &PointSummary, p: usize, controllers: &[Law]) {
    let (Some(design), Some(indices)) = (&s.sobol, &point.sobol) else {
        return;
    };
    let base = format!("/points/{p}/sobol");
    let _ = writeln!(
        out,
        "<h3>Which input matters: Sobol' indices</h3>\n<p>A Saltelli design of {} base samples \
         ({} runs per point, {} inputs); the usual statistics above are of its A runs. First \
         order S: the share of the output's variance an input explains alone; total T: with \
         all its interactions (T − S is what it does only together with others). {} bootstrap \
         resamples give each 95 % interval. The settle time counts a trial that did not settle \
         as the horizon.</p>",
        design.base_samples,
        design.runs_per_point,
        design.inputs.len(),
        design.resamples,
    );
    for output in SOBOL_OUTPUTS {
        sobol_table(out, design, indices, &base, output, controllers);
    }
    sobol_differences(out, indices, &base);
}

/// The indices of one output: the laws for which they are undefined named, the others a pair
/// of columns each.
fn sobol_table(
    out: &mut String,
    design: &SobolDesign,
    indices: &PointSobol,
    base: &str,
    (key, words, pick): SobolOutput,
    controllers: &[Law],
) {
    let mut head = String::from("<tr><th>input</th>");
    let mut undefined = Vec::new();
    let mut shown = Vec::new();
    for c in controllers {
        let Some(output) = indices.controllers.get(c).map(pick) else {
            continue;
        };
        let name = escape(c.name());
        match output.undefined {
            Some(why) => undefined.push(format!("{name} ({})", escape(&json_name(&why)))),
            None => {
                let _ = write!(head, "<th>{name} S</th><th>{name} T</th>");
                let at = format!("{base}/controllers/{}/{key}", segment(c.name()));
                shown.push((at, output));
            }
        }
    }
    let _ = write!(out, "<p>Sobol' indices of {words}.");
    if !undefined.is_empty() {
        let _ = write!(
            out,
            " Undefined for {} (A and B runs all alike: nothing to apportion).",
            undefined.join(", ")
        );
    }
    out.push_str("</p>\n");
    if shown.is_empty() {
        return;
    }
    let _ = writeln!(out, "<table>\n{head}</tr>");
    sobol_rows(out, design, &shown);
}

/// A row per input of the design with each shown output's (at its pointer) first-order and
/// total index, then a row of the base samples they rest on.
fn sobol_rows(out: &mut String, design: &SobolDesign, shown: &[(String, &Output)]) {
    for (i, input) in design.inputs.iter().enumerate() {
        let _ = write!(
            out,
            "<tr><td>{} <code>{}</code></td>",
            escape(&input.label),
            escape(&input.name)
        );
        for (at, output) in shown {
            let e = format!("{at}/indices/{i}");
            let index = output.indices.get(i).map(|e| &e.index);
            let _ = write!(
                out,
                "<td>{}</td><td>{}</td>",
                with_interval(&e, "first", index.map(|x| (x.first, x.first_ci95))),
                with_interval(&e, "total", index.map(|x| (x.total, x.total_ci95)))
            );
        }
        out.push_str("</tr>\n");
    }
    out.push_str("<tr><td>base samples whose runs differ (what the indices rest on)</td>");
    for (at, output) in shown {
        let _ = write!(
            out,
            "<td colspan=\"2\">{}</td>",
            span(&format!("{at}/varied"), output.varied)
        );
    }
    out.push_str("</tr>\n</table>\n");
}

/// An index (`which`: `first` or `total`, of the entry at `at`) and its 95 % interval.
fn with_interval(at: &str, which: &str, index: Option<(f64, [f64; 2])>) -> String {
    format!(
        "{} [{}, {}]",
        span(&format!("{at}/{which}"), index.map(|i| i.0)),
        span(&format!("{at}/{which}_ci95/0"), index.map(|i| i.1[0])),
        span(&format!("{at}/{which}_ci95/1"), index.map(|i| i.1[1]))
    )
}

/// The difference of two laws: the inputs with the largest total index of it.
fn sobol_differences(out: &mut String, indices: &PointSobol, base: &str) {
    let mut rows = String::new();
    for (k, pair) in indices.differences.iter().enumerate() {
        let name = format!("{} − {}", escape(pair.a.name()), escape(pair.b.name()));
        for (key, words, pick) in SOBOL_OUTPUTS {
            let output = pick(&pair.outputs);
            if let Some(why) = output.undefined {
                let _ = writeln!(
                    rows,
                    "<tr><td>{name}</td><td>{words}</td><td class=\"muted\">undefined ({})</td></tr>",
                    escape(&json_name(&why))
                );
                continue;
            }
            // The summary writes no `indices` then: no row.
            if output.indices.is_empty() {
                continue;
            }
            let at = format!("{base}/differences/{k}/{key}");
            let _ = writeln!(
                rows,
                "<tr><td>{name}</td><td>{words}</td><td>{}</td></tr>",
                largest_totals(&at, &output.indices)
            );
        }
    }
    if !rows.is_empty() {
        let _ = write!(
            out,
            "<p>What drives the gap between two laws: the Sobol' indices of the difference of \
             their outcomes on the same runs (the three largest total indices).</p>\n<table>\n\
             <tr><th>pair</th><th>output</th><th>inputs</th></tr>\n{rows}</table>\n"
        );
    }
}

/// The three inputs with the largest total index among `indices` (at `at`), each with its
/// interval.
fn largest_totals(at: &str, indices: &[Entry]) -> String {
    let total = |i: usize| finite(indices[i].index.total).unwrap_or(f64::NEG_INFINITY);
    let mut order: Vec<usize> = (0..indices.len()).collect();
    order.sort_by(|a, b| total(*b).total_cmp(&total(*a)));
    order
        .iter()
        .take(3)
        .map(|&i| {
            let e = &indices[i];
            format!(
                "{}: T {}",
                escape(&e.input),
                with_interval(
                    &format!("{at}/indices/{i}"),
                    "total",
                    Some((e.index.total, e.index.total_ci95))
                )
            )
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// The sensitivity of success (the multivariable logistic regression, `success_sensitivity`):
/// per controller the keys with the smallest p, their odds ratio per standard deviation and its
/// interval. It leads the sensitivity section: it sees the failures, which ρ with the final
/// error of the trials that did not fail cannot.
fn success_sensitivity(out: &mut String, point: &PointSummary, p: usize, controllers: &[Law]) {
    let Some(ss) = &point.success_sensitivity else {
        return;
    };
    let base = format!("/points/{p}/success_sensitivity");
    let rows: String = controllers
        .iter()
        .filter_map(|c| {
            let law = format!("{base}/laws/{}", segment(c.name()));
            ss.laws.get(c).map(|m| odds_rows(&law, *c, m, &ss.keys))
        })
        .collect();
    if rows.is_empty() {
        return;
    }
    let left_out = if ss.left_out.is_empty() {
        String::new()
    } else {
        let names: Vec<String> = ss
            .left_out
            .iter()
            .map(|k| escape(&crate::keys::column_label(k)))
            .collect();
        format!(
            " Left out (not defined in every trial, or constant): {}.",
            names.join(", ")
        )
    };
    let _ = write!(
        out,
        "<p>Sensitivity of success: a logistic regression of success on every drawn key at \
         once, each standardised (an error by its magnitude); the odds of success multiply by \
         the ratio per standard deviation of the key, the others held fixed (Wald 95 % \
         interval; the {SHOWN} smallest p per controller; p is not adjusted for the number \
         of keys, so among a dozen one p near 0.05 is expected by chance).{left_out}</p>\n<table>\n\
         <tr><th>controller</th><th>key</th><th>odds ratio per sd</th><th>95 % interval</th>\
         <th>p</th></tr>\n{rows}</table>\n"
    );
}

/// Law `c`'s rows of the regression of success (at `law`): its [`SHOWN`] keys with the
/// smallest p, or why there is no fit.
fn odds_rows(law: &str, c: Law, m: &SuccessModel, keys: &[Standardised]) -> String {
    let ratios = &m.odds_ratios;
    if ratios.is_empty() {
        return format!(
            "<tr><td>{}</td><td class=\"muted\" colspan=\"4\">{}</td></tr>\n",
            escape(c.name()),
            escape(undefined_words(m.undefined))
        );
    }
    let p = |i: usize| finite(ratios[i].p).unwrap_or(1.0);
    let mut order: Vec<usize> = (0..ratios.len()).collect();
    order.sort_by(|a, b| p(*a).total_cmp(&p(*b)));
    let mut rows = String::new();
    for i in order.into_iter().take(SHOWN) {
        let at = format!("{law}/odds_ratios/{i}");
        let r = &ratios[i];
        let (key, label) = keys
            .get(i)
            .map_or(("", ""), |k| (k.key.as_str(), k.label.as_str()));
        let _ = writeln!(
            rows,
            "<tr><td>{}</td><td>{} <code>{}</code></td>{}<td>[{}, {}]</td>{}</tr>",
            escape(c.name()),
            escape(label),
            escape(key),
            td(&format!("{at}/ratio"), r.ratio),
            span(&format!("{at}/ci95/0"), r.ci95[0]),
            span(&format!("{at}/ci95/1"), r.ci95[1]),
            td(&format!("{at}/p"), r.p),
        );
    }
    rows
}

/// The drawn parameters whose Spearman correlation with the final error is largest, per
/// controller.
fn sensitivity(out: &mut String, point: &PointSummary, p: usize, controllers: &[Law]) {
    let mut rows = String::new();
    for c in controllers {
        let Some(params) = point.sensitivity.get(c) else {
            continue;
        };
        let base = format!("/points/{p}/sensitivity/{}", segment(c.name()));
        let mut ranked: Vec<(&String, f64)> = params
            .iter()
            .filter_map(|(k, v)| v.final_error_px.and_then(finite).map(|r| (k, r)))
            .collect();
        ranked.sort_by(|x, y| y.1.abs().total_cmp(&x.1.abs()).then(x.0.cmp(y.0)));
        for (k, _) in ranked.into_iter().take(SHOWN) {
            let at = format!("{base}/{}", segment(k));
            let rho = &params[k];
            let _ = writeln!(
                rows,
                "<tr><td>{}</td><td>{} <code>{}</code></td>{}{}</tr>",
                escape(c.name()),
                escape(&crate::keys::column_label(k)),
                escape(k),
                td(&format!("{at}/final_error_px"), rho.final_error_px),
                td(&format!("{at}/settle_time_s"), rho.settle_time_s),
            );
        }
    }
    if !rows.is_empty() {
        let _ = write!(
            out,
            "<p>Spearman correlation of each drawn parameter with the final error (trials that \
             did not fail) and the settle time (converged trials; the {SHOWN} strongest per \
             controller).</p>\n<table>\n\
             <tr><th>controller</th><th>parameter</th><th>ρ final error</th><th>ρ settle time</th></tr>\n{rows}</table>\n"
        );
    }
}

/// The verdict of every point, first on the page: the one-line ranking and a table of the
/// groups (summaries written before the verdict have none, and show none).
fn verdicts(out: &mut String, s: &Summary) {
    if s.points.iter().all(|p| p.verdict.is_none()) {
        return;
    }
    let _ = writeln!(
        out,
        "<h2>Verdict</h2>\n<p>Per point, the laws by success rate, best first: <code>≡</code> \
         identical on every trial, <code>≈</code> not separated by the paired test (McNemar, \
         Holm-adjusted over the point's pairs, p ≥ {}), <code>&gt;</code> separated. A law's \
         group is that of the law leading it, tested against it; the difference is its success \
         rate minus that law's, on the same trials, with Tango's score interval for paired \
         proportions. Within a group, laws tied on success are then separated into tiers \
         (group.tier) by their settle times over every trial (an unsettled trial later than any \
         settled one) and, where those do not separate them, by their final errors over the \
         trials both finish: paired Wilcoxon tests, Holm-adjusted over the point's pairs.</p>",
        ALPHA
    );
    for (p, point) in s.points.iter().enumerate() {
        let Some(v) = &point.verdict else {
            continue;
        };
        let _ = writeln!(
            out,
            "<p class=\"verdict\"><b>Point {p}{}</b>: {}</p>",
            sweep_spans(point, p).map_or(String::new(), |t| format!(" ({t})")),
            escape(&v.statement)
        );
        out.push_str(
            "<table>\n<tr><th>group</th><th>controller</th><th>success rate</th>\
             <th>95 % interval</th><th>against</th><th>difference</th>\
             <th>95 % interval (Tango)</th><th>Holm-adjusted McNemar p</th>\
             <th>then separated by</th><th>Holm-adjusted Wilcoxon p</th></tr>\n",
        );
        for i in 0..v.ranking.len() {
            let _ = writeln!(out, "{}", ranked_row(point, p, &v.ranking, i));
        }
        out.push_str("</table>\n");
    }
}

/// `[rare]` at point `p`: each law's failure probability with its interval, on a log axis and
/// in a table, its design point, and the inputs that separate two laws' failures.
fn rare(out: &mut String, point: &PointSummary, p: usize) {
    let Some(r) = &point.rare else {
        return;
    };
    let _ = writeln!(
        out,
        "<h3>Rare failures</h3>\n<p>Each law's failure probability by {} (docs/rare.md), with its \
         coefficient of variation and log-normal 95 % interval; the design point is the most \
         probable failure found, as the trial's drawn values.</p>",
        if r.method == "importance" {
            "importance sampling"
        } else {
            "subset simulation"
        }
    );
    out.push_str(&rare_axis(r));
    out.push_str(
        "<table>\n<tr><th>controller</th><th>p</th><th>95 % interval</th><th>CoV</th>\
         <th>trials</th><th>runs</th><th>design point</th></tr>\n",
    );
    for (law, e) in &r.controllers {
        let base = format!("/points/{p}/rare/controllers/{}", law.name());
        let ci = e.ci95.map_or_else(
            || dash("span"),
            |_| {
                format!(
                    "[{}, {}]",
                    span(&format!("{base}/ci95/0"), e.ci95.map(|c| c[0])),
                    span(&format!("{base}/ci95/1"), e.ci95.map(|c| c[1]))
                )
            },
        );
        let design: Vec<String> = (e.design_point.iter().enumerate())
            .filter(|(_, v)| !v.name.starts_with("task."))
            .map(|(i, v)| {
                let at = format!("{base}/design_point/{i}/value");
                format!("{} = {}", escape(&v.label), span(&at, v.value))
            })
            .collect();
        let bound = if e.reached { "" } else { " (upper bound)" };
        let _ = writeln!(
            out,
            "<tr><td>{law}</td><td>{}{bound}</td><td>{ci}</td>{}{}{}<td>{}</td></tr>",
            span(&format!("{base}/p"), e.p),
            td(&format!("{base}/cov"), e.cov),
            td(&format!("{base}/trials"), e.trials),
            td(&format!("{base}/runs"), e.runs),
            design.join("; ")
        );
    }
    out.push_str("</table>\n");
    for (i, s) in r.separating.iter().enumerate() {
        let inputs: Vec<String> = (s.inputs.iter().enumerate())
            .map(|(j, x)| {
                let at = format!("/points/{p}/rare/separating/{i}/inputs/{j}/difference_sd");
                format!("{} ({} sd)", escape(&x.label), span(&at, x.difference_sd))
            })
            .collect();
        let _ = writeln!(
            out,
            "<p>The failures of <b>{}</b> and <b>{}</b> differ in {}: the mean among {}'s \
             failures minus the mean among {}'s, in prior standard deviations.</p>",
            s.a,
            s.b,
            inputs.join(", "),
            s.a,
            s.b
        );
    }
}

/// Each law's p̂ (a dot) and interval (a line) on a log axis of whole decades.
fn rare_axis(r: &crate::schema::summary::rare::PointRare) -> String {
    let values: Vec<f64> = (r.controllers.values())
        .flat_map(|e| [Some(e.p), e.ci95.map(|c| c[0]), e.ci95.map(|c| c[1])])
        .flatten()
        .filter(|v| *v > 0.0 && v.is_finite())
        .collect();
    let (Some(lo), Some(hi)) = (
        values.iter().copied().reduce(f64::min),
        values.iter().copied().reduce(f64::max),
    ) else {
        return String::new();
    };
    let (d0, d1) = (
        lo.log10().floor(),
        hi.log10().ceil().max(lo.log10().floor() + 1.0),
    );
    let (left, width, row) = (140.0, 420.0, 22.0);
    let x = |v: f64| left + width * (v.log10() - d0) / (d1 - d0);
    let height = row * (r.controllers.len() as f64 + 1.5);
    let mut svg = format!(
        "<svg width=\"{}\" height=\"{height}\" role=\"img\" aria-label=\"failure probability per law, log axis\">\n",
        left + width + 30.0
    );
    for d in (d0 as i32)..=(d1 as i32) {
        let xd = x(10f64.powi(d));
        let _ = writeln!(
            svg,
            "<line x1=\"{xd}\" x2=\"{xd}\" y1=\"0\" y2=\"{}\" stroke=\"#ccc\"/>\
             <text x=\"{xd}\" y=\"{}\" font-size=\"11\" text-anchor=\"middle\">1e{d}</text>",
            height - row,
            height - 6.0
        );
    }
    for (i, (law, e)) in r.controllers.iter().enumerate() {
        let y = row * (i as f64 + 0.7);
        let _ = writeln!(
            svg,
            "<text x=\"{}\" y=\"{}\" font-size=\"12\" text-anchor=\"end\">{}</text>",
            left - 8.0,
            y + 4.0,
            escape(law.name())
        );
        if let Some([a, b]) = e.ci95 {
            let _ = writeln!(
                svg,
                "<line x1=\"{}\" x2=\"{}\" y1=\"{y}\" y2=\"{y}\" stroke=\"#336\" stroke-width=\"2\"/>",
                x(a),
                x(b)
            );
        }
        if e.p > 0.0 {
            let _ = writeln!(
                svg,
                "<circle cx=\"{}\" cy=\"{y}\" r=\"4\" fill=\"#336\"/>",
                x(e.p)
            );
        }
    }
    svg.push_str("</svg>\n");
    svg
}

/// `[campaign] tune_gain`: each law's success and median settle time over the gain grid, its
/// best gain, and the verdicts at the best gains beside those at the common gain.
fn tune_gain(out: &mut String, s: &Summary) {
    let Some(t) = &s.tune_gain else {
        return;
    };
    let _ = writeln!(
        out,
        "<h2>Each law at its best gain</h2>\n<p>Each law over {} gains from {} to {} /s \
         (log-spaced) on the same trials at every gain, on the tuning seed {}: success rate, \
         then median settle time over every trial (s). The best gain has the highest success, \
         then the shortest settle time; the campaign at the best gains is the report \
         <a href=\"{dir}/index.html\">{dir}/</a>.</p>",
        t.points,
        t.range[0],
        t.range[1],
        t.seed,
        dir = escape(&t.at_best_gain.report)
    );
    let Some(first) = t.controllers.values().next() else {
        return;
    };
    out.push_str("<table>\n<tr><th>controller</th><th>best gain</th>");
    for (i, g) in first.grid.iter().enumerate() {
        let gain = span(
            &format!(
                "/tune_gain/controllers/{}/grid/{i}/gain",
                t.controllers.keys().next().map_or("", |l| l.name())
            ),
            g.gain,
        );
        let _ = write!(out, "<th>λ = {gain}</th>");
    }
    out.push_str("</tr>\n");
    for (law, c) in &t.controllers {
        let base = format!("/tune_gain/controllers/{}", law.name());
        let _ = write!(
            out,
            "<tr><td>{law}</td>{}",
            td(&format!("{base}/best_gain"), c.best_gain)
        );
        for (i, g) in c.grid.iter().enumerate() {
            let at = format!("{base}/grid/{i}");
            let _ = write!(
                out,
                "<td>{} · {}</td>",
                span(&format!("{at}/success"), g.success),
                span(&format!("{at}/settle_p50_s"), g.settle_p50_s)
            );
        }
        out.push_str("</tr>\n");
    }
    out.push_str("</table>\n");
    for (p, (best, common)) in t
        .at_best_gain
        .points
        .iter()
        .zip(&t.at_common_gain.points)
        .enumerate()
    {
        let _ = writeln!(
            out,
            "<p><b>Point {p}</b> at the best gains: {}<br>at the common gain: {}</p>",
            escape(&best.verdict),
            escape(&common.verdict)
        );
    }
}

/// The row of the `i`th law of point `p`'s ranking: its success rate, the law it is tested
/// against, the difference and the p.
fn ranked_row(point: &PointSummary, p: usize, ranking: &[Ranked], i: usize) -> String {
    let r = &ranking[i];
    let law = r.law.name();
    let base = format!("/points/{p}/controllers/{}", segment(law));
    let at = format!("/points/{p}/verdict/ranking/{i}");
    // Summaries written before `against` existed: the leader, or the group above's.
    let before = if r.leader != r.law {
        Some(r.leader)
    } else {
        i.checked_sub(1).map(|j| ranking[j].leader)
    };
    let against = r
        .against
        .or(before)
        .map_or("–".into(), |l| escape(l.name()));
    let tie = match r.separated_by {
        Some(by @ (Separation::SettleTime | Separation::FinalError)) => format!(
            "<td>{}</td>{}",
            json_name(&by).replace('_', " "),
            td(&format!("{at}/tie_p_holm"), r.tie_p_holm)
        ),
        _ => "<td>–</td><td>–</td>".to_string(),
    };
    let p_cell = if r.identical_to_leader {
        "<td>identical</td>".to_string()
    } else if r.p_holm.and_then(finite).is_some() {
        td(&format!("{at}/p_holm"), r.p_holm)
    } else {
        "<td>–</td>".to_string()
    };
    let gap = match r.difference_ci95 {
        Some(ci) => format!(
            "{}<td>[{}, {}]</td>",
            td(&format!("{at}/difference"), r.difference),
            span(&format!("{at}/difference_ci95/0"), ci[0]),
            span(&format!("{at}/difference_ci95/1"), ci[1]),
        ),
        None => "<td>–</td><td>–</td>".to_string(),
    };
    let cs = point.controllers.get(&r.law);
    format!(
        "<tr><td>{}.{}</td><td>{}</td>{}<td>[{}, {}]</td><td>{against}</td>{gap}{p_cell}{tie}</tr>",
        r.group,
        r.tier,
        escape(law),
        td(&format!("{base}/success_rate"), cs.map(|c| c.success_rate)),
        span(
            &format!("{base}/success_ci95/0"),
            cs.map(|c| c.success_ci95[0])
        ),
        span(
            &format!("{base}/success_ci95/1"),
            cs.map(|c| c.success_ci95[1])
        ),
    )
}

/// The words for why a margin (or a regression) is undefined.
fn undefined_words(why: Option<Undefined>) -> &'static str {
    why.map_or("–", Undefined::describe)
}

/// One law's margin (at `base`): the margin and its bound with the link that gave them, or why
/// there is none.
fn margin_cell(base: &str, m: Option<&Margin>) -> String {
    match m.filter(|m| m.margin.and_then(finite).is_some()) {
        Some(m) => format!(
            "<td>{} (bound {}) <span class=\"muted\">{}</span></td>",
            span(&format!("{base}/margin"), m.margin),
            span(&format!("{base}/bound"), m.bound),
            escape(m.better.map_or("", Link::name))
        ),
        None => format!(
            "<td class=\"muted\">{}</td>",
            escape(undefined_words(m.and_then(|m| m.undefined)))
        ),
    }
}

/// The fit of `m` by `link`.
fn link_fit(m: &Margin, link: Link) -> Option<&LinkFit> {
    match link {
        Link::Logit => m.logit.as_ref(),
        Link::Probit => m.probit.as_ref(),
    }
}

/// The sentence that says what a margin is, under the campaign's settings.
fn margin_explanation(s: &Summary) -> String {
    let settings = s.margins.as_ref().map(|m| m.settings);
    let level = settings.and_then(|st| finite(st.level)).unwrap_or(0.95);
    let confidence = settings
        .and_then(|st| finite(st.confidence))
        .unwrap_or(0.95);
    let log = settings.is_some_and(|st| st.scale == Scale::Log);
    format!(
        "<p>Robustness margins: the value of a key at which the fitted success rate crosses \
         {} (an error: the largest tolerable; a resource: the smallest sufficient), from a \
         binomial GLM of success on the key's {} (logit and probit; the one with the smaller \
         deviance shown), with Fieller's one-sided {} % bound on the conservative side.</p>",
        level,
        if log {
            "logarithm"
        } else {
            "value (an error's magnitude)"
        },
        100.0 * confidence
    )
}

/// The margins of the swept keys, pooled over the sweep's points (cluster-robust by trial).
fn swept_margins(out: &mut String, s: &Summary, controllers: &[Law]) {
    let Some(keys) = s.margins.as_ref().map(|m| &m.swept) else {
        return;
    };
    if keys.is_empty() {
        return;
    }
    out.push_str("<h2>Robustness margins</h2>\n");
    out.push_str(&margin_explanation(s));
    out.push_str(
        "<p>Swept keys: one group per sweep point, pooled over every other draw; the \
         covariance is cluster-robust by trial (each trial has the same draws at every point); \
         goodness of fit is the grouped deviance over the points.</p>\n",
    );
    for (k, key) in keys.iter().enumerate() {
        let _ = writeln!(
            out,
            "<p><b>{}</b> <code>{}</code></p>\n<table>\n<tr><th>controller</th>\
             <th>margin (bound)</th><th>grouped deviance p</th><th>successes</th></tr>",
            escape(&key.label),
            escape(&key.key)
        );
        for c in controllers {
            let Some(m) = key.laws.get(c) else {
                continue;
            };
            let base = format!("/margins/swept/{k}/laws/{}", segment(c.name()));
            let _ = writeln!(out, "{}", swept_margin_row(&base, *c, m));
        }
        out.push_str("</table>\n");
    }
}

/// Law `c`'s row of a swept key's margins (at `base`): the margin, the better link's goodness
/// of fit and the successes.
fn swept_margin_row(base: &str, c: Law, m: &Margin) -> String {
    let gof = match m.better {
        Some(link) => td(
            &format!("{base}/{}/goodness_of_fit/p", link.name()),
            link_fit(m, link)
                .and_then(|f| f.goodness_of_fit.as_ref())
                .map(|g| g.p),
        ),
        None => "<td class=\"muted\">–</td>".to_string(),
    };
    format!(
        "<tr><td>{}</td>{}{gof}<td>{} / {}</td></tr>",
        escape(c.name()),
        margin_cell(base, Some(m)),
        span(&format!("{base}/successes"), m.successes),
        span(&format!("{base}/n"), m.n),
    )
}

/// The margins of the drawn keys at point `p`: a row per key that some law could be fitted
/// on, the others named in one line.
fn point_margins(out: &mut String, point: &PointSummary, p: usize, controllers: &[Law]) {
    let mut rows = String::new();
    let mut unfitted = Vec::new();
    for (k, key) in point.margins.iter().enumerate() {
        if !key.laws.values().any(|m| m.logit.is_some()) {
            unfitted.push(escape(&key.label));
            continue;
        }
        let cells: String = controllers
            .iter()
            .map(|c| {
                let base = format!("/points/{p}/margins/{k}/laws/{}", segment(c.name()));
                margin_cell(&base, key.laws.get(c))
            })
            .collect();
        let _ = writeln!(
            rows,
            "<tr><td>{} <code>{}</code></td>{cells}</tr>",
            escape(&key.label),
            escape(&key.key)
        );
    }
    if rows.is_empty() && unfitted.is_empty() {
        return;
    }
    let _ = writeln!(
        out,
        "<p>Margins on the drawn keys at this point (one observation per trial, model \
         covariance, Hosmer–Lemeshow goodness of fit in <code>summary.json</code>).</p>"
    );
    if !rows.is_empty() {
        let header: String = controllers
            .iter()
            .map(|c| format!("<th>{}</th>", escape(c.name())))
            .collect();
        let _ = writeln!(
            out,
            "<table>\n<tr><th>key</th>{header}</tr>\n{rows}</table>"
        );
    }
    if !unfitted.is_empty() {
        let _ = writeln!(
            out,
            "<p class=\"muted\">Not fitted for any law (every trial succeeded, none did, or \
             the key separates successes from failures): {}.</p>",
            unfitted.join(", ")
        );
    }
}

/// What each law of the campaign is (what `-printed` means).
fn legend(out: &mut String, controllers: &[Law]) {
    out.push_str("<p>The laws:</p>\n<ul class=\"laws\">\n");
    for c in controllers {
        let _ = writeln!(
            out,
            "<li><b>{}</b>: {}</li>",
            escape(c.name()),
            escape(c.description())
        );
    }
    out.push_str("</ul>\n");
}

/// Point `p`'s section: its table, paired comparisons, margins, indices, sensitivities and
/// plots. `explained` says whether what a margin is has been said yet.
fn point_section(
    out: &mut String,
    s: &Summary,
    (p, point): (usize, &PointSummary),
    plots: &[Plot],
    explained: &mut bool,
) {
    let _ = writeln!(
        out,
        "<h2>Point {p}{}</h2>",
        sweep_spans(point, p).map_or(String::new(), |t| format!(": {t}"))
    );
    point_table(out, point, p, &s.controllers);
    paired(out, s, point, p);
    // Without swept margins, what a margin is is said before the first drawn ones.
    let no_swept = s.margins.as_ref().is_some_and(|m| m.swept.is_empty());
    if !point.margins.is_empty() && !*explained && no_swept {
        out.push_str(&margin_explanation(s));
        *explained = true;
    }
    point_margins(out, point, p, &s.controllers);
    sobol(out, s, point, p, &s.controllers);
    rare(out, point, p);
    success_sensitivity(out, point, p, &s.controllers);
    sensitivity(out, point, p, &s.controllers);
    let here: Vec<&Plot> = plots.iter().filter(|pl| pl.point == Some(p)).collect();
    figures(out, &here);
}

/// The whole page, from the summary `s` and the rest of `data`.
pub fn page(s: &Summary, data: &ReportData, plots: &[Plot]) -> String {
    let name = escape(&s.name);
    let mut out = String::new();
    let _ = write!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>laservs: {name}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n<h1>laservs report: {name}</h1>\n",
    );
    conditions(&mut out, s);
    verdicts(&mut out, s);
    tune_gain(&mut out, s);
    legend(&mut out, &s.controllers);
    identity(&mut out, s, data.recordings.len());
    let _ = writeln!(
        out,
        "<p>Success is convergence: the image error in camera 0 stays below the tolerance until \
         the end. Intervals are Wilson 95 % intervals; quantiles are over converged trials. \
         Files: <a href=\"summary.json\">summary.json</a>, <a href=\"{table}\">{table}</a>, \
         <a href=\"trajectories.mcap\">trajectories.mcap</a>.</p>",
        table = escape(&data.table)
    );
    swept_margins(&mut out, s, &s.controllers);
    let sweep_plots: Vec<&Plot> = plots.iter().filter(|p| p.point.is_none()).collect();
    if !sweep_plots.is_empty() {
        out.push_str("<h2>Across the sweep</h2>\n");
        figures(&mut out, &sweep_plots);
    }
    let mut explained = false;
    for point in s.points.iter().enumerate() {
        point_section(&mut out, s, point, plots, &mut explained);
    }
    out.push_str("</body>\n</html>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiny_p_values_are_shown_as_below_the_floor() {
        assert_eq!(
            number("/a/mcnemar_p", 3e-12, "td"),
            "<td data-path=\"/a/mcnemar_p\" data-value=\"3e-12\">&lt; 1e-10</td>"
        );
        assert_eq!(
            number("/a/wilcoxon_p_holm", 0.02, "td"),
            "<td data-path=\"/a/wilcoxon_p_holm\" data-value=\"0.02\">0.02000</td>"
        );
        // An odds ratio's or a goodness of fit's `p`, underflowed to 0.
        assert_eq!(
            number("/a/p", 0.0, "td"),
            "<td data-path=\"/a/p\" data-value=\"0.0\">&lt; 1e-10</td>"
        );
        // Not a p-value: shown as it is.
        assert_eq!(
            number("/a/n", 3e-12, "td"),
            "<td data-path=\"/a/n\" data-value=\"3e-12\">3.000e-12</td>"
        );
    }

    #[test]
    fn numbers_are_written_as_summary_json_writes_them() {
        // An integer field without a decimal point, a float in serde_json's shortest form
        // (also when it is a whole number), a non-finite float (`null` in the file) a dash.
        assert_eq!(
            span("/a/n", 30u64),
            "<span data-path=\"/a/n\" data-value=\"30\">30</span>"
        );
        assert_eq!(
            span("/a/x", 30.0),
            "<span data-path=\"/a/x\" data-value=\"30.0\">30.00</span>"
        );
        assert_eq!(
            span("/a/x", 1e21),
            format!(
                "<span data-path=\"/a/x\" data-value=\"{}\">1.000e21</span>",
                serde_json::to_string(&1e21).unwrap()
            )
        );
        assert_eq!(
            span("/a/x", f64::INFINITY),
            "<span class=\"muted\">–</span>"
        );
        assert_eq!(td("/a/x", None::<f64>), "<td class=\"muted\">–</td>");
    }

    #[test]
    fn four_significant_digits() {
        assert_eq!(significant(0.009536728), "0.009537");
        assert_eq!(significant(10.01124), "10.01");
        assert_eq!(significant(1234.5), "1234");
        assert_eq!(significant(123456.0), "1.235e5");
        assert_eq!(significant(1.6e-13), "1.600e-13");
        assert_eq!(significant(-0.5), "-0.5000");
        assert_eq!(significant(0.0), "0");
    }

    #[test]
    fn inline_svgs_lose_their_namespace_urls() {
        let svg = "<?xml version=\"1.0\"?>\n<svg width=\"2\" xmlns=\"http://www.w3.org/2000/svg\"><rect/></svg>";
        assert_eq!(inline_svg(svg), "<svg width=\"2\"><rect/></svg>");
    }
}
