//! `index.html`: one self-contained page (no network: the SVGs are inline) with the campaign's
//! identity, the per-point tables of `summary.json`, the paired comparisons in words, and the
//! plots. Every number taken from the summary carries its JSON pointer in `data-path`, so a
//! test can check the page shows what the summary says.

use super::data::ReportData;
use super::plots::Plot;
use serde_json::Value;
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

/// Whether the summary's value at `path` is a p-value (`mcnemar_p`, `wilcoxon_p_holm`, a
/// goodness of fit's or an odds ratio's `p`, ...).
fn is_p_value(path: &str) -> bool {
    let last = path.rsplit('/').next().unwrap_or("");
    last == "p" || last.ends_with("_p") || last.ends_with("_p_holm") || last == "p_holm"
}

/// A number of the summary at `path` in a `tag` element, or a dash where it is absent.
fn number(summary: &Value, path: &str, tag: &str) -> String {
    match summary.pointer(path) {
        Some(Value::Number(n)) => {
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
        _ => format!("<{tag} class=\"muted\">–</{tag}>"),
    }
}

fn td(summary: &Value, path: &str) -> String {
    number(summary, path, "td")
}

fn span(summary: &Value, path: &str) -> String {
    number(summary, path, "span")
}

/// "key{separator}value, ..." over the keys of the object at `pointer`, each value a span of
/// its own pointer; `None` when there is no such object or it is empty.
fn keyed_spans(summary: &Value, pointer: &str, separator: &str) -> Option<String> {
    let list = summary
        .pointer(pointer)?
        .as_object()?
        .keys()
        .map(|k| {
            let value = span(summary, &format!("{pointer}/{}", segment(k)));
            format!("{}{separator}{value}", escape(k))
        })
        .collect::<Vec<_>>()
        .join(", ");
    (!list.is_empty()).then_some(list)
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

fn identity(out: &mut String, s: &Value, recordings: usize) {
    let text = |v: &Value| v.as_str().map_or_else(|| v.to_string(), str::to_string);
    let adapter = match &s["adapter"] {
        Value::Null => "none (CPU reference)".to_string(),
        a => {
            // A software renderer (lavapipe's llvmpipe) runs the same WGSL on the CPU, so its
            // results stand for a hardware GPU's; the reader should not think otherwise.
            let software = if a["device_type"].as_str() == Some("Cpu") {
                "; a software renderer on the CPU: the WGSL program a hardware GPU runs, in f32, results equal up to rounding; only the speed differs"
            } else {
                ""
            };
            format!(
                "{} ({}, {}{software})",
                text(&a["name"]),
                text(&a["backend"]),
                text(&a["driver"])
            )
        }
    };
    let rows = [
        ("campaign", escape(&text(&s["name"]))),
        (
            "config SHA-256",
            format!("<code>{}</code>", escape(&text(&s["config_hash"]))),
        ),
        ("seed", span(s, "/seed")),
        (
            "trials per controller and point",
            match s.get("until") {
                Some(u) => format!(
                    "{} (adaptive: {} rounds of {}, {}; the widest Wilson half-width {} for {} at point {}; intervals after a data-dependent stop are approximate)",
                    span(s, "/trials"),
                    span(s, "/until/rounds"),
                    span(s, "/until/rule/block"),
                    if u["reason"] == "target_met" {
                        format!(
                            "stopped when every half-width was at most {}",
                            span(s, "/until/rule/success_ci_halfwidth")
                        )
                    } else {
                        format!(
                            "stopped at max_trials = {}, the target {} not met",
                            span(s, "/until/rule/max_trials"),
                            span(s, "/until/rule/success_ci_halfwidth")
                        )
                    },
                    span(s, "/until/widest/halfwidth"),
                    escape(&text(&u["widest"]["controller"])),
                    span(s, "/until/widest/point"),
                ),
                None => span(s, "/trials"),
            },
        ),
        (
            "sweep points",
            s["points"].as_array().map_or(0, Vec::len).to_string(),
        ),
        ("laservs version", escape(&text(&s["version"]))),
        ("backend", escape(&text(&s["backend"]))),
        ("adapter", escape(&adapter)),
        ("run time, s", span(s, "/run/elapsed_s")),
        (
            "recorded trials",
            format!(
                "{recordings} in <code>trajectories.mcap</code> (open it in Foxglove), recorded on the {} backend",
                escape(&text(&s["trajectory_backend"]))
            ),
        ),
    ];
    out.push_str("<table>\n");
    for (k, v) in rows {
        let _ = writeln!(out, "<tr><th>{k}</th><td>{v}</td></tr>");
    }
    out.push_str("</table>\n");
}

fn point_table(out: &mut String, s: &Value, p: usize, controllers: &[String]) {
    out.push_str(
        "<table>\n<tr><th>controller</th><th>trials</th><th>converged</th><th>success rate</th>\
         <th>95 % interval</th><th>settle p50, s, all trials</th><th>settle p90, s, all trials</th>\
         <th>settle p50, s, converged only</th><th>settle p90, s, converged only</th>\
         <th>final error p50, px</th><th>final error p99, px</th><th>failures</th></tr>\n",
    );
    for c in controllers {
        let base = format!("/points/{p}/controllers/{}", segment(c));
        let metric = |m: &str, q: &str| td(s, &format!("{base}/metrics/{m}/{q}"));
        // Over every trial, a trial that did not settle counting as later than the horizon.
        let all = |q: &str| {
            let at = format!("{base}/settle_all_trials/{q}");
            match s.pointer(&format!("{at}/beyond_horizon")) {
                Some(Value::Bool(true)) => "<td>&gt; horizon</td>".to_string(),
                Some(_) => td(s, &format!("{at}/value")),
                None => "<td>–</td>".to_string(),
            }
        };
        let mut failures =
            keyed_spans(s, &format!("{base}/failures"), " ").unwrap_or_else(|| "–".into());
        let split = |k: &str| s.pointer(&format!("{base}/not_converged_split/{k}"));
        if let (Some(slow), Some(stalled)) = (split("slow"), split("stalled"))
            && slow.as_u64().unwrap_or(0) + stalled.as_u64().unwrap_or(0) > 0
        {
            let _ = write!(failures, " (slow {slow}, stalled {stalled})");
        }
        let _ = writeln!(
            out,
            "<tr><td>{}</td>{}{}{}<td>[{}, {}]</td>{}{}{}{}{}{}<td>{failures}</td></tr>",
            escape(c),
            td(s, &format!("{base}/n")),
            td(s, &format!("{base}/converged")),
            td(s, &format!("{base}/success_rate")),
            span(s, &format!("{base}/success_ci95/0")),
            span(s, &format!("{base}/success_ci95/1")),
            all("p50"),
            all("p90"),
            metric("settle_time_s", "p50"),
            metric("settle_time_s", "p90"),
            metric("final_error_px", "p50"),
            metric("final_error_px", "p99"),
        );
    }
    out.push_str("</table>\n");
    let _ = writeln!(
        out,
        "<p>A <code>not_converged</code> trial is <em>slow</em> when its error still decays and, \
         at its tail rate (<code>tail_rate_per_s</code>, over the last 20 % of the steps), would \
         reach the tolerance within {} horizons; otherwise <em>stalled</em>. A longer horizon \
         rescues the slow ones only.</p>",
        crate::schema::summary::SLOW_WITHIN_HORIZONS
    );
}

/// The paired comparisons of a point as one table: for each pair, the trials both, only a,
/// only b and neither converged, McNemar's p on success and Wilcoxon's on the settle times
/// where both converged, each with its Holm adjustment. Identical pairs are said so instead of
/// tested, and below [`MIN_TRIALS`](crate::schema::summary::verdict::MIN_TRIALS) trials no test is
/// shown (the counts still are).
fn paired(out: &mut String, s: &Value, p: usize) {
    let Some(pairs) = s
        .pointer(&format!("/points/{p}/paired"))
        .and_then(Value::as_array)
    else {
        return;
    };
    if pairs.is_empty() {
        return;
    }
    let n = s["trials"].as_u64().unwrap_or(0);
    let tested = n >= crate::schema::summary::verdict::MIN_TRIALS;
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
                crate::schema::summary::verdict::MIN_TRIALS
            )
        }
    );
    out.push_str(
        "<table class=\"paired\">\n<tr><th>a</th><th>b</th><th>both</th><th>only a</th>\
         <th>only b</th><th>neither</th><th>McNemar p</th><th>Holm</th>\
         <th>median a − b, s</th><th>Wilcoxon p</th><th>Holm</th>\
         <th>Wilcoxon p, all trials</th><th>Holm</th></tr>\n",
    );
    for (i, pair) in pairs.iter().enumerate() {
        let base = format!("/points/{p}/paired/{i}");
        let name = |k: &str| escape(pair[k].as_str().unwrap_or("?"));
        let cell = |k: &str| td(s, &format!("{base}/{k}"));
        let counts = format!(
            "{}{}{}{}",
            cell("both"),
            cell("only_a"),
            cell("only_b"),
            cell("neither")
        );
        let tests = if pair["identical"] == Value::Bool(true) {
            "<td colspan=\"7\">identical on every trial: no test</td>".to_string()
        } else if !tested {
            "<td colspan=\"7\" class=\"muted\">too few trials for a test</td>".to_string()
        } else {
            format!(
                "{}{}{}{}{}{}{}",
                cell("mcnemar_p"),
                cell("mcnemar_p_holm"),
                cell("median_diff_settle_s"),
                cell("wilcoxon_p"),
                cell("wilcoxon_p_holm"),
                cell("wilcoxon_all_p"),
                cell("wilcoxon_all_p_holm")
            )
        };
        let sign = if pair["identical"] == Value::Bool(true) {
            " ≡"
        } else {
            ""
        };
        let _ = writeln!(
            out,
            "<tr><td><b>{}</b>{sign}</td><td><b>{}</b></td>{counts}{tests}</tr>",
            name("a"),
            name("b")
        );
    }
    out.push_str("</table>\n");
}

/// A Saltelli design's Sobol' indices at point `p`: per output a table of every input's
/// first-order and total index per controller (each with its 95 % bootstrap interval), then
/// the inputs that drive each pair's difference most.
fn sobol(out: &mut String, s: &Value, p: usize, controllers: &[String]) {
    let Some(inputs) = s["sobol"]["inputs"].as_array() else {
        return;
    };
    let base = format!("/points/{p}/sobol");
    if s.pointer(&base).is_none() {
        return;
    }
    let design = &s["sobol"];
    let _ = writeln!(
        out,
        "<h3>Which input matters: Sobol' indices</h3>\n<p>A Saltelli design of {} base samples \
         ({} runs per point, {} inputs); the usual statistics above are of its A runs. First \
         order S: the share of the output's variance an input explains alone; total T: with \
         all its interactions (T − S is what it does only together with others). {} bootstrap \
         resamples give each 95 % interval. The settle time counts a trial that did not settle \
         as the horizon.</p>",
        design["base_samples"],
        design["runs_per_point"],
        inputs.len(),
        design["resamples"],
    );
    let cell = |at: &str, which: &str| {
        format!(
            "{} [{}, {}]",
            span(s, &format!("{at}/{which}")),
            span(s, &format!("{at}/{which}_ci95/0")),
            span(s, &format!("{at}/{which}_ci95/1"))
        )
    };
    for (output, words) in [("success", "success"), ("settle_time_s", "settle time")] {
        let mut head = String::from("<tr><th>input</th>");
        let mut undefined = Vec::new();
        let mut shown = Vec::new();
        for c in controllers {
            let at = format!("{base}/controllers/{}/{output}", segment(c));
            match s
                .pointer(&format!("{at}/undefined"))
                .and_then(Value::as_str)
            {
                Some(why) => undefined.push(format!("{} ({})", escape(c), escape(why))),
                None if s.pointer(&at).is_some() => {
                    let _ = write!(head, "<th>{} S</th><th>{} T</th>", escape(c), escape(c));
                    shown.push(at);
                }
                None => {}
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
            continue;
        }
        let _ = writeln!(out, "<table>\n{head}</tr>");
        for (i, input) in inputs.iter().enumerate() {
            let _ = write!(
                out,
                "<tr><td>{} <code>{}</code></td>",
                escape(input["label"].as_str().unwrap_or("")),
                escape(input["name"].as_str().unwrap_or(""))
            );
            for at in &shown {
                let e = format!("{at}/indices/{i}");
                let _ = write!(
                    out,
                    "<td>{}</td><td>{}</td>",
                    cell(&e, "first"),
                    cell(&e, "total")
                );
            }
            out.push_str("</tr>\n");
        }
        out.push_str("<tr><td>base samples whose runs differ (what the indices rest on)</td>");
        for at in &shown {
            let _ = write!(
                out,
                "<td colspan=\"2\">{}</td>",
                span(s, &format!("{at}/varied"))
            );
        }
        out.push_str("</tr>\n</table>\n");
    }
    // The difference of two laws: the inputs with the largest total index of it.
    let Some(pairs) = s
        .pointer(&format!("{base}/differences"))
        .and_then(Value::as_array)
    else {
        return;
    };
    let mut rows = String::new();
    for (k, pair) in pairs.iter().enumerate() {
        for (output, words) in [("success", "success"), ("settle_time_s", "settle time")] {
            let at = format!("{base}/differences/{k}/{output}");
            let name = format!(
                "{} − {}",
                escape(pair["a"].as_str().unwrap_or("")),
                escape(pair["b"].as_str().unwrap_or(""))
            );
            if let Some(why) = pair[output]["undefined"].as_str() {
                let _ = writeln!(
                    rows,
                    "<tr><td>{name}</td><td>{words}</td><td class=\"muted\">undefined ({})</td></tr>",
                    escape(why)
                );
                continue;
            }
            let Some(indices) = pair[output]["indices"].as_array() else {
                continue;
            };
            let mut order: Vec<usize> = (0..indices.len()).collect();
            let total = |i: usize| indices[i]["total"].as_f64().unwrap_or(f64::NEG_INFINITY);
            order.sort_by(|a, b| total(*b).total_cmp(&total(*a)));
            let top: Vec<String> = order
                .iter()
                .take(3)
                .map(|&i| {
                    format!(
                        "{}: T {}",
                        escape(indices[i]["input"].as_str().unwrap_or("")),
                        cell(&format!("{at}/indices/{i}"), "total")
                    )
                })
                .collect();
            let _ = writeln!(
                rows,
                "<tr><td>{name}</td><td>{words}</td><td>{}</td></tr>",
                top.join("; ")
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

/// The sensitivity of success (the multivariable logistic regression, `success_sensitivity`):
/// per controller the keys with the smallest p, their odds ratio per standard deviation and its
/// interval. It leads the sensitivity section: it sees the failures, which ρ with the final
/// error of the trials that did not fail cannot.
fn success_sensitivity(out: &mut String, s: &Value, p: usize, controllers: &[String]) {
    const SHOWN: usize = 5;
    let base = format!("/points/{p}/success_sensitivity");
    let Some(ss) = s.pointer(&base) else {
        return;
    };
    let labels: Vec<(String, String)> = ss["keys"]
        .as_array()
        .map(|keys| {
            keys.iter()
                .map(|k| {
                    (
                        k["key"].as_str().unwrap_or("").to_string(),
                        k["label"].as_str().unwrap_or("").to_string(),
                    )
                })
                .collect()
        })
        .unwrap_or_default();
    let mut rows = String::new();
    for c in controllers {
        let law = format!("{base}/laws/{}", segment(c));
        let Some(m) = s.pointer(&law) else {
            continue;
        };
        let Some(ratios) = m["odds_ratios"].as_array().filter(|r| !r.is_empty()) else {
            let _ = writeln!(
                rows,
                "<tr><td>{}</td><td class=\"muted\" colspan=\"4\">{}</td></tr>",
                escape(c),
                escape(&undefined_words(&m["undefined"]))
            );
            continue;
        };
        let mut order: Vec<usize> = (0..ratios.len()).collect();
        order.sort_by(|a, b| {
            let p = |i: usize| ratios[i]["p"].as_f64().unwrap_or(1.0);
            p(*a).total_cmp(&p(*b))
        });
        for i in order.into_iter().take(SHOWN) {
            let at = format!("{law}/odds_ratios/{i}");
            let (key, label) = labels.get(i).cloned().unwrap_or_default();
            let _ = writeln!(
                rows,
                "<tr><td>{}</td><td>{} <code>{}</code></td>{}<td>[{}, {}]</td>{}</tr>",
                escape(c),
                escape(&label),
                escape(&key),
                td(s, &format!("{at}/ratio")),
                span(s, &format!("{at}/ci95/0")),
                span(s, &format!("{at}/ci95/1")),
                td(s, &format!("{at}/p")),
            );
        }
    }
    if rows.is_empty() {
        return;
    }
    let left_out = ss["left_out"]
        .as_array()
        .filter(|l| !l.is_empty())
        .map(|l| {
            let names: Vec<String> = l
                .iter()
                .filter_map(Value::as_str)
                .map(|k| escape(&crate::keys::column_label(k)))
                .collect();
            format!(
                " Left out (not defined in every trial, or constant): {}.",
                names.join(", ")
            )
        })
        .unwrap_or_default();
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

/// The drawn parameters whose Spearman correlation with the final error is largest, per
/// controller.
fn sensitivity(out: &mut String, s: &Value, p: usize, controllers: &[String]) {
    const SHOWN: usize = 5;
    let mut rows = String::new();
    for c in controllers {
        let base = format!("/points/{p}/sensitivity/{}", segment(c));
        let Some(params) = s.pointer(&base).and_then(Value::as_object) else {
            continue;
        };
        let mut ranked: Vec<(&String, f64)> = params
            .iter()
            .filter_map(|(k, v)| v["final_error_px"].as_f64().map(|r| (k, r)))
            .collect();
        ranked.sort_by(|x, y| y.1.abs().total_cmp(&x.1.abs()).then(x.0.cmp(y.0)));
        for (k, _) in ranked.into_iter().take(SHOWN) {
            let at = format!("{base}/{}", segment(k));
            let _ = writeln!(
                rows,
                "<tr><td>{}</td><td>{} <code>{}</code></td>{}{}</tr>",
                escape(c),
                escape(&crate::keys::column_label(k)),
                escape(k),
                td(s, &format!("{at}/final_error_px")),
                td(s, &format!("{at}/settle_time_s")),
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
fn verdicts(out: &mut String, s: &Value) {
    let Some(points) = s["points"].as_array() else {
        return;
    };
    if points.iter().all(|p| p["verdict"].is_null()) {
        return;
    }
    let _ = writeln!(
        out,
        "<h2>Verdict</h2>\n<p>Per point, the laws by success rate, best first: <code>≡</code> \
         identical on every trial, <code>≈</code> not separated by the paired test (McNemar, \
         Holm-adjusted over the point's pairs, p ≥ {}), <code>&gt;</code> separated. A law's \
         group is that of the law leading it, tested against it; the difference is its success \
         rate minus that law's, on the same trials, with Tango's score interval for paired \
         proportions.</p>",
        crate::schema::summary::verdict::ALPHA
    );
    for (p, point) in points.iter().enumerate() {
        let v = &point["verdict"];
        let Some(ranking) = v["ranking"].as_array() else {
            continue;
        };
        let sweep = keyed_spans(s, &format!("/points/{p}/sweep"), " = ");
        let _ = writeln!(
            out,
            "<p class=\"verdict\"><b>Point {p}{}</b>: {}</p>",
            sweep.map_or(String::new(), |t| format!(" ({t})")),
            escape(v["statement"].as_str().unwrap_or(""))
        );
        out.push_str(
            "<table>\n<tr><th>group</th><th>controller</th><th>success rate</th>\
             <th>95 % interval</th><th>against</th><th>difference</th>\
             <th>95 % interval (Tango)</th><th>Holm-adjusted McNemar p</th></tr>\n",
        );
        for (i, r) in ranking.iter().enumerate() {
            let law = r["law"].as_str().unwrap_or("?");
            let base = format!("/points/{p}/controllers/{}", segment(law));
            let leader = r["leader"].as_str().unwrap_or("?");
            let against = if leader != law {
                escape(leader)
            } else if i > 0 {
                escape(ranking[i - 1]["leader"].as_str().unwrap_or("?"))
            } else {
                "–".into()
            };
            let p_cell = if r["identical_to_leader"] == Value::Bool(true) {
                "<td>identical</td>".to_string()
            } else if r["p_holm"].is_number() {
                td(s, &format!("/points/{p}/verdict/ranking/{i}/p_holm"))
            } else {
                "<td>–</td>".to_string()
            };
            let at = format!("/points/{p}/verdict/ranking/{i}");
            let gap = if r["difference_ci95"].is_array() {
                format!(
                    "{}<td>[{}, {}]</td>",
                    td(s, &format!("{at}/difference")),
                    span(s, &format!("{at}/difference_ci95/0")),
                    span(s, &format!("{at}/difference_ci95/1")),
                )
            } else {
                "<td>–</td><td>–</td>".to_string()
            };
            let _ = writeln!(
                out,
                "<tr><td>{}</td><td>{}</td>{}<td>[{}, {}]</td><td>{against}</td>{gap}{p_cell}</tr>",
                r["group"],
                escape(law),
                td(s, &format!("{base}/success_rate")),
                span(s, &format!("{base}/success_ci95/0")),
                span(s, &format!("{base}/success_ci95/1")),
            );
        }
        out.push_str("</table>\n");
    }
}

/// The words for a margin's `undefined` reason in the summary.
fn undefined_words(v: &Value) -> String {
    serde_json::from_value::<crate::stats::Undefined>(v.clone())
        .map_or_else(|_| "–".to_string(), |u| u.describe().to_string())
}

/// One law's margin: the margin and its bound with the link that gave them, or why there is
/// none.
fn margin_cell(s: &Value, base: &str) -> String {
    let m = s.pointer(base).unwrap_or(&Value::Null);
    if m["margin"].is_number() {
        format!(
            "<td>{} (bound {}) <span class=\"muted\">{}</span></td>",
            span(s, &format!("{base}/margin")),
            span(s, &format!("{base}/bound")),
            escape(m["better"].as_str().unwrap_or(""))
        )
    } else {
        format!(
            "<td class=\"muted\">{}</td>",
            escape(&undefined_words(&m["undefined"]))
        )
    }
}

/// The sentence that says what a margin is, under the campaign's settings.
fn margin_explanation(s: &Value) -> String {
    let settings = &s["margins"]["settings"];
    let level = settings["level"].as_f64().unwrap_or(0.95);
    let confidence = settings["confidence"].as_f64().unwrap_or(0.95);
    let log = settings["scale"].as_str() == Some("log");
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
fn swept_margins(out: &mut String, s: &Value, controllers: &[String]) {
    let Some(keys) = s.pointer("/margins/swept").and_then(Value::as_array) else {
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
            escape(key["label"].as_str().unwrap_or("")),
            escape(key["key"].as_str().unwrap_or(""))
        );
        for c in controllers {
            let base = format!("/margins/swept/{k}/laws/{}", segment(c));
            let Some(m) = s.pointer(&base) else {
                continue;
            };
            let gof = m["better"]
                .as_str()
                .map(|link| td(s, &format!("{base}/{link}/goodness_of_fit/p")))
                .unwrap_or_else(|| "<td class=\"muted\">–</td>".into());
            let _ = writeln!(
                out,
                "<tr><td>{}</td>{}{gof}<td>{} / {}</td></tr>",
                escape(c),
                margin_cell(s, &base),
                span(s, &format!("{base}/successes")),
                span(s, &format!("{base}/n")),
            );
        }
        out.push_str("</table>\n");
    }
}

/// The margins of the drawn keys at point `p`: a row per key that some law could be fitted
/// on, the others named in one line.
fn point_margins(out: &mut String, s: &Value, p: usize, controllers: &[String]) {
    let Some(keys) = s
        .pointer(&format!("/points/{p}/margins"))
        .and_then(Value::as_array)
    else {
        return;
    };
    let mut rows = String::new();
    let mut unfitted = Vec::new();
    for (k, key) in keys.iter().enumerate() {
        let label = key["label"].as_str().unwrap_or("");
        let fitted = key["laws"]
            .as_object()
            .is_some_and(|laws| laws.values().any(|m| !m["logit"].is_null()));
        if !fitted {
            unfitted.push(escape(label));
            continue;
        }
        let cells: String = controllers
            .iter()
            .map(|c| margin_cell(s, &format!("/points/{p}/margins/{k}/laws/{}", segment(c))))
            .collect();
        let _ = writeln!(
            rows,
            "<tr><td>{} <code>{}</code></td>{cells}</tr>",
            escape(label),
            escape(key["key"].as_str().unwrap_or(""))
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
            .map(|c| format!("<th>{}</th>", escape(c)))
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
fn legend(out: &mut String, controllers: &[String]) {
    out.push_str("<p>The laws:</p>\n<ul class=\"laws\">\n");
    for c in controllers {
        let law: Option<crate::model::Law> = serde_json::from_value(Value::String(c.clone())).ok();
        let _ = writeln!(
            out,
            "<li><b>{}</b>: {}</li>",
            escape(c),
            escape(law.map_or("", |l| l.description()))
        );
    }
    out.push_str("</ul>\n");
}

/// The whole page.
pub fn page(data: &ReportData, plots: &[Plot]) -> String {
    let s = &data.summary;
    let controllers = data.controllers();
    let name = s["name"].as_str().unwrap_or("campaign");
    let mut out = String::new();
    let _ = write!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>laservs: {}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n<h1>laservs report: {}</h1>\n",
        escape(name),
        escape(name)
    );
    verdicts(&mut out, s);
    legend(&mut out, &controllers);
    identity(&mut out, s, data.recordings.len());
    let _ = writeln!(
        out,
        "<p>Success is convergence: the image error in camera 0 stays below the tolerance until \
         the end. Intervals are Wilson 95 % intervals; quantiles are over converged trials. \
         Files: <a href=\"summary.json\">summary.json</a>, <a href=\"{table}\">{table}</a>, \
         <a href=\"trajectories.mcap\">trajectories.mcap</a>.</p>",
        table = escape(&data.table)
    );
    swept_margins(&mut out, s, &controllers);
    let sweep_plots: Vec<&Plot> = plots.iter().filter(|p| p.point.is_none()).collect();
    if !sweep_plots.is_empty() {
        out.push_str("<h2>Across the sweep</h2>\n");
        figures(&mut out, &sweep_plots);
    }
    let mut explained = false;
    for p in 0..data.points().len() {
        let sweep = keyed_spans(s, &format!("/points/{p}/sweep"), " = ");
        let _ = writeln!(
            out,
            "<h2>Point {p}{}</h2>",
            sweep.map_or(String::new(), |t| format!(": {t}"))
        );
        point_table(&mut out, s, p, &controllers);
        paired(&mut out, s, p);
        // Without swept margins, what a margin is is said before the first drawn ones.
        let has_drawn = s["points"][p]["margins"]
            .as_array()
            .is_some_and(|m| !m.is_empty());
        if has_drawn && !explained && s["margins"]["swept"].as_array().is_some_and(Vec::is_empty) {
            out.push_str(&margin_explanation(s));
            explained = true;
        }
        point_margins(&mut out, s, p, &controllers);
        sobol(&mut out, s, p, &controllers);
        success_sensitivity(&mut out, s, p, &controllers);
        sensitivity(&mut out, s, p, &controllers);
        let here: Vec<&Plot> = plots.iter().filter(|pl| pl.point == Some(p)).collect();
        figures(&mut out, &here);
    }
    out.push_str("</body>\n</html>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiny_p_values_are_shown_as_below_the_floor() {
        let summary = serde_json::json!({"a": {"mcnemar_p": 3e-12, "wilcoxon_p_holm": 0.02, "n": 3e-12, "p": 0.0}});
        assert_eq!(
            number(&summary, "/a/mcnemar_p", "td"),
            "<td data-path=\"/a/mcnemar_p\" data-value=\"3e-12\">&lt; 1e-10</td>"
        );
        assert_eq!(
            number(&summary, "/a/wilcoxon_p_holm", "td"),
            "<td data-path=\"/a/wilcoxon_p_holm\" data-value=\"0.02\">0.02000</td>"
        );
        // An odds ratio's or a goodness of fit's `p`, underflowed to 0.
        assert_eq!(
            number(&summary, "/a/p", "td"),
            "<td data-path=\"/a/p\" data-value=\"0.0\">&lt; 1e-10</td>"
        );
        // Not a p-value: shown as it is.
        assert_eq!(
            number(&summary, "/a/n", "td"),
            "<td data-path=\"/a/n\" data-value=\"3e-12\">3.000e-12</td>"
        );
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
