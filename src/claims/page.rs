//! The claims report's `index.html`: the table of claims and verdicts first, then each claim's
//! quote, tests and numbers, linking the campaign reports they read. Self-contained, like a
//! campaign's page.

use super::criterion::{Criterion, Outcome, PairedOn};
use super::report::{ClaimsReport, TestResult};
use crate::report::html::{STYLE, escape, significant};
use std::fmt::Write;

fn outcome_name(o: Outcome) -> &'static str {
    match o {
        Outcome::Holds => "holds",
        Outcome::Fails => "fails",
        Outcome::Inconclusive => "inconclusive",
        Outcome::Pending => "pending",
    }
}

/// A test's numbers in one phrase: `changed 0/100`, `0.998 [0.994, 0.999]`,
/// `+0.021 [0.010, 0.032], p = 3.1e-5, Holm 2.2e-4`.
pub fn numbers(t: &TestResult) -> String {
    let m = &t.measured;
    let mut parts = Vec::new();
    if let Some(changed) = m.changed {
        parts.push(format!("changed {changed}/{}", m.trials.unwrap_or(0)));
    }
    if let Some(v) = m.value {
        let v = match &t.criterion {
            Criterion::Paired { .. } => {
                format!("{}{}", if v > 0.0 { "+" } else { "" }, significant(v))
            }
            _ if v.is_nan() => "none".into(),
            _ => significant(v),
        };
        match m.ci95 {
            Some([lo, hi]) => parts.push(format!("{v} [{}, {}]", significant(lo), significant(hi))),
            None => parts.push(v),
        }
    }
    if let Some(p) = m.p {
        parts.push(format!("p = {}", significant(p)));
    }
    if let Some(q) = m.p_holm {
        parts.push(format!("Holm {}", significant(q)));
    }
    if m.identical == Some(true) {
        parts.push("identical on every trial".into());
    }
    if let Criterion::Pending { until } = &t.criterion {
        parts.push(format!("until {until}"));
    }
    parts.join(", ")
}

fn criterion_text(c: &Criterion) -> String {
    match c {
        Criterion::Identical { identical, .. } => {
            if *identical {
                "identical (every trial)".into()
            } else {
                "changed (some trial)".into()
            }
        }
        Criterion::Paired { on, .. } => match on {
            PairedOn::Success => "paired: McNemar on success".into(),
            PairedOn::Metric { metric, .. } => format!("paired: Wilcoxon on {}", metric.name()),
        },
        Criterion::Bound {
            statistic,
            side,
            value,
            ..
        } => format!(
            "bound: {} {} {value}",
            statistic.describe(),
            match side {
                super::criterion::Side::Above => ">",
                super::criterion::Side::Below => "<",
            }
        ),
        Criterion::Pending { .. } => "pending".into(),
    }
}

pub fn html(r: &ClaimsReport) -> String {
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>laservs: the paper's claims</title><style>{STYLE}</style></head><body>"
    );
    let _ = write!(
        h,
        "<h1>The paper's claims, tested</h1><p>laservs {} · backend <code>{}</code>{} · run time {:.1} s · paired tests Holm-adjusted across all claims at α = {}. Each campaign's own report is written beside this page by <code>laservs claims</code>.</p>",
        escape(&r.version),
        escape(&r.backend),
        r.adapter
            .as_ref()
            .map(|a| format!(" ({})", escape(&a.name)))
            .unwrap_or_default(),
        r.elapsed_s,
        r.alpha
    );
    h += "<table><tr><th>claim</th><th>section</th><th>verdict</th><th>tests held</th></tr>";
    for c in &r.claims {
        let decided = c.tests.iter().filter(|t| t.outcome != Outcome::Pending);
        let held = decided
            .clone()
            .filter(|t| t.outcome == Outcome::Holds)
            .count();
        let _ = write!(
            h,
            "<tr><td><a href=\"#claim-{id}\">{id}. {}</a></td><td>{}</td><td data-verdict=\"{id}\"><b>{}</b></td><td>{held}/{}</td></tr>",
            escape(&c.title),
            escape(&c.section),
            c.verdict.name(),
            decided.count(),
            id = c.id
        );
    }
    h += "</table>";
    for c in &r.claims {
        let _ = write!(
            h,
            "<h2 id=\"claim-{}\">{}. {} — {}</h2><blockquote>“{}” <span class=\"muted\">({})</span></blockquote><p>{}</p>",
            c.id,
            c.id,
            escape(&c.title),
            c.verdict.name(),
            escape(&c.quote),
            escape(&c.section),
            escape(&c.note)
        );
        h += "<table><tr><th>test</th><th>criterion</th><th>campaign</th><th>numbers</th><th>outcome</th><th>backend</th></tr>";
        for t in &c.tests {
            let link = super::catalogue::campaigns_of(&t.criterion)
                .iter()
                .map(|campaign| {
                    r.campaigns
                        .iter()
                        .find(|x| x.name == *campaign)
                        .and_then(|x| x.report.as_ref())
                        .map(|href| {
                            format!("<a href=\"{}\">{}</a>", escape(href), escape(campaign))
                        })
                        .unwrap_or_else(|| escape(campaign))
                })
                .collect::<Vec<_>>()
                .join(" against ");
            let _ = write!(
                h,
                "<tr><td>{}</td><td>{}</td><td>{link}</td><td>{}</td><td><b>{}</b></td><td>{}</td></tr>",
                escape(&t.says),
                escape(&criterion_text(&t.criterion)),
                escape(&numbers(t)),
                outcome_name(t.outcome),
                escape(t.backend.as_deref().unwrap_or("")),
            );
        }
        h += "</table>";
    }
    h += "<h2>Campaigns</h2><table><tr><th>campaign</th><th>config</th><th>SHA-256</th><th>seed</th><th>trials per point</th><th>points</th><th>backend</th><th>s</th></tr>";
    for x in &r.campaigns {
        let _ = write!(
            h,
            "<tr><td>{}</td><td><a href=\"configs/{}.toml\">{}</a></td><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.1}</td></tr>",
            x.report
                .as_ref()
                .map(|href| format!("<a href=\"{}\">{}</a>", escape(href), escape(&x.name)))
                .unwrap_or_else(|| escape(&x.name)),
            escape(&x.name),
            escape(&x.config),
            &x.config_hash[..12.min(x.config_hash.len())],
            x.seed,
            x.trials,
            x.points,
            escape(&x.backend),
            x.elapsed_s
        );
    }
    h += "</table></body></html>\n";
    h
}
