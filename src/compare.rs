//! `laservs compare DIR_A DIR_B`: two reports of the same trials under different conditions
//! (the same seed and trial count, so that common random numbers pair them trial by trial),
//! compared law by law: the paired change in success from A to B (McNemar's exact test, Tango's
//! interval), and in settle time and final error over the trials both converged (Wilcoxon's
//! signed-rank test, the Hodges–Lehmann shift); every p-value Holm-adjusted within its test
//! over the laws and points.

use crate::model::{Law, Metric};
use crate::report::read_summary;
use crate::schema::summary::Summary;
use crate::stats::{Z95, hodges_lehmann, holm, holm_defined, mcnemar_exact, wilcoxon_signed_rank};
use crate::table::{Block, Want};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The comparison, as `--json` writes it.
#[derive(Clone, Debug, Serialize)]
pub struct Comparison {
    pub a: PathBuf,
    pub b: PathBuf,
    pub seed: u64,
    pub trials: u32,
    pub points: Vec<PointChange>,
}

/// One sweep point's changes, one per law the two reports share.
#[derive(Clone, Debug, Serialize)]
pub struct PointChange {
    pub point: u32,
    pub laws: Vec<LawChange>,
}

/// A law's change from A to B on the same trials.
#[derive(Clone, Debug, Serialize)]
pub struct LawChange {
    pub law: Law,
    pub n: u64,
    /// Trials converged in both, in A only, in B only, in neither.
    pub both: u64,
    pub only_a: u64,
    pub only_b: u64,
    pub neither: u64,
    /// Success rate of B minus that of A, and Tango's 95 % score interval of it.
    pub success_change: f64,
    pub success_change_ci95: Option<[f64; 2]>,
    pub mcnemar_p: f64,
    pub mcnemar_p_holm: f64,
    pub settle_time_s: MetricChange,
    pub final_error_px: MetricChange,
}

/// The paired change B − A of a metric over the trials both converged.
#[derive(Clone, Debug, Default, Serialize)]
pub struct MetricChange {
    pub n: u64,
    /// The Hodges–Lehmann estimate of the shift B − A.
    pub shift: Option<f64>,
    pub wilcoxon_p: Option<f64>,
    pub wilcoxon_p_holm: Option<f64>,
}

/// Why two reports cannot be paired trial by trial, if they cannot.
fn unpaired(a: &Summary, b: &Summary) -> Option<String> {
    let differ = |what: &str, x: String, y: String| {
        Some(format!(
            "the reports' {what} differ ({x} and {y}): their trials are not the same trials, so they cannot be paired; run both with the same seed and trials"
        ))
    };
    if a.seed != b.seed {
        return differ("seeds", a.seed.to_string(), b.seed.to_string());
    }
    if a.trials != b.trials {
        return differ("trial counts", a.trials.to_string(), b.trials.to_string());
    }
    if a.points.len() != b.points.len() {
        return differ(
            "sweep point counts",
            a.points.len().to_string(),
            b.points.len().to_string(),
        );
    }
    if a.sobol.is_some() || b.sobol.is_some() {
        return Some(
            "a Saltelli design's runs are not independent trials: compare fixed campaigns".into(),
        );
    }
    None
}

/// The laws of both reports, in A's order.
fn shared_laws(a: &Summary, b: &Summary) -> Vec<Law> {
    a.controllers
        .iter()
        .copied()
        .filter(|l| b.controllers.contains(l))
        .collect()
}

/// Per law of `laws`, its outcomes and its two metrics in `block`.
fn columns(block: &Block, schema: &crate::table::Schema, laws: &[Law]) -> Vec<Columns> {
    laws.iter()
        .map(|law| {
            let c = schema
                .controllers
                .iter()
                .position(|l| l == law)
                .expect("a law of the summary is in its table");
            let o = &block.outcomes[c];
            let metric = |m: Metric| {
                if schema.metrics().contains(&m) {
                    o.metric(schema, m).to_vec()
                } else {
                    vec![f64::NAN; block.len]
                }
            };
            Columns {
                converged: o.converged.clone(),
                settle: metric(Metric::SettleTimeS),
                final_error: metric(Metric::FinalErrorPx),
            }
        })
        .collect()
}

struct Columns {
    converged: Vec<bool>,
    settle: Vec<f64>,
    final_error: Vec<f64>,
}

/// The change of one metric from `a` to `b` over the trials both converged.
fn metric_change(a: &Columns, b: &Columns, pick: fn(&Columns) -> &[f64]) -> MetricChange {
    let diffs: Vec<f64> = (0..a.converged.len())
        .filter(|&t| a.converged[t] && b.converged[t])
        .map(|t| pick(b)[t] - pick(a)[t])
        .filter(|d| d.is_finite())
        .collect();
    MetricChange {
        n: diffs.len() as u64,
        shift: hodges_lehmann(&diffs),
        wilcoxon_p: wilcoxon_signed_rank(&diffs).map(|w| w.p),
        wilcoxon_p_holm: None,
    }
}

fn law_change(law: Law, a: &Columns, b: &Columns) -> LawChange {
    let n = a.converged.len() as u64;
    let count = |x: bool, y: bool| {
        (0..a.converged.len())
            .filter(|&t| a.converged[t] == x && b.converged[t] == y)
            .count() as u64
    };
    let (only_a, only_b) = (count(true, false), count(false, true));
    // Tango's interval is of P(A) − P(B); the change is B − A.
    let ci = crate::stats::tango_interval(only_a, only_b, n, Z95).map(|[lo, hi]| [-hi, -lo]);
    LawChange {
        law,
        n,
        both: count(true, true),
        only_a,
        only_b,
        neither: count(false, false),
        success_change: (only_b as f64 - only_a as f64) / n.max(1) as f64,
        success_change_ci95: ci,
        mcnemar_p: mcnemar_exact(only_a, only_b),
        mcnemar_p_holm: f64::NAN,
        settle_time_s: metric_change(a, b, |c| &c.settle),
        final_error_px: metric_change(a, b, |c| &c.final_error),
    }
}

/// Holm's adjustment over every law and point, one family per test.
fn adjust(points: &mut [PointChange]) {
    let mut all: Vec<&mut LawChange> = points.iter_mut().flat_map(|p| p.laws.iter_mut()).collect();
    let p: Vec<f64> = all.iter().map(|c| c.mcnemar_p).collect();
    for (c, q) in all.iter_mut().zip(holm(&p)) {
        c.mcnemar_p_holm = q;
    }
    for pick in [
        (|c: &mut LawChange| &mut c.settle_time_s) as fn(&mut LawChange) -> &mut MetricChange,
        |c: &mut LawChange| &mut c.final_error_px,
    ] {
        let p: Vec<Option<f64>> = all.iter_mut().map(|c| pick(c).wilcoxon_p).collect();
        for (c, q) in all.iter_mut().zip(holm_defined(&p)) {
            pick(c).wilcoxon_p_holm = q;
        }
    }
}

/// Compares the reports in `a` and `b`.
pub fn compare(a: &Path, b: &Path) -> anyhow::Result<Comparison> {
    let (sa, sb) = (read_summary(a)?, read_summary(b)?);
    if let Some(why) = unpaired(&sa, &sb) {
        anyhow::bail!("{} and {}: {why}", a.display(), b.display());
    }
    let laws = shared_laws(&sa, &sb);
    anyhow::ensure!(
        !laws.is_empty(),
        "{} and {} share no law",
        a.display(),
        b.display()
    );
    let (mut ta, mut tb) = (crate::table::open(a)?, crate::table::open(b)?);
    let (schema_a, schema_b) = (ta.schema().clone(), tb.schema().clone());
    let want = |s: &crate::table::Schema| Want {
        draws: Vec::new(),
        outcomes: true,
        metrics: s.metrics(),
    };
    let mut points = Vec::new();
    for p in 0..sa.points.len() as u32 {
        let (ba, bb) = (ta.read(p, &want(&schema_a))?, tb.read(p, &want(&schema_b))?);
        let (ca, cb) = (
            columns(&ba, &schema_a, &laws),
            columns(&bb, &schema_b, &laws),
        );
        points.push(PointChange {
            point: p,
            laws: laws
                .iter()
                .zip(ca.iter().zip(&cb))
                .map(|(l, (x, y))| law_change(*l, x, y))
                .collect(),
        });
    }
    adjust(&mut points);
    Ok(Comparison {
        a: a.to_path_buf(),
        b: b.to_path_buf(),
        seed: sa.seed,
        trials: sa.trials,
        points,
    })
}

fn number(x: Option<f64>, digits: usize) -> String {
    x.map_or("-".into(), |x| format!("{x:.digits$}"))
}

fn p_value(p: Option<f64>) -> String {
    p.map_or("-".into(), |p| format!("{p:.2e}"))
}

/// The comparison as printed: one table per point.
pub fn text(c: &Comparison) -> String {
    let header = [
        "controller",
        "success A→B",
        "change, 95 % CI",
        "p_holm",
        "settle shift_s",
        "p_holm",
        "final shift_px",
        "p_holm",
    ];
    let mut out = String::new();
    for p in &c.points {
        let rows: Vec<Vec<String>> = p
            .laws
            .iter()
            .map(|l| {
                let ci = l.success_change_ci95.map_or("-".into(), |[lo, hi]| {
                    format!("{:+.4} [{lo:+.4}, {hi:+.4}]", l.success_change)
                });
                vec![
                    l.law.name().to_string(),
                    format!(
                        "{}/{} → {}/{}",
                        l.both + l.only_a,
                        l.n,
                        l.both + l.only_b,
                        l.n
                    ),
                    ci,
                    p_value(Some(l.mcnemar_p_holm)),
                    number(l.settle_time_s.shift, 4),
                    p_value(l.settle_time_s.wilcoxon_p_holm),
                    number(l.final_error_px.shift, 4),
                    p_value(l.final_error_px.wilcoxon_p_holm),
                ]
            })
            .collect();
        out += &format!("point {}\n", p.point);
        out += &crate::output::text_table(&header, &rows);
        out += "\n";
    }
    out
}
