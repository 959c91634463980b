//! A point's verdict: the laws ranked by success rate and grouped where the paired test does
//! not separate them, each gap with Tango's interval, in one line (`standard ≡ alternate
//! (99.7 %) > epipolar (99.1 %; -0.6 pp [-1.1, -0.2]) > ...`).
//!
//! The rule, stated so a reader can check it by hand: walk the laws from the highest success
//! rate down (config order among equal rates). A law joins the group of the law that leads the
//! current group when the two are identical on every trial, or when their McNemar test,
//! Holm-adjusted over the point's pairs, gives p ≥ [`ALPHA`]; otherwise it leads a new group.
//! With fewer than [`MIN_TRIALS`] trials no test is made: only identical laws are joined.

use crate::model::Law;
pub use crate::schema::summary::verdict::{ALPHA, MIN_TRIALS, Ranked, Verdict};
use crate::schema::summary::{ControllerSummary, Paired};
use indexmap::IndexMap;

fn pair(paired: &[Paired], a: Law, b: Law) -> Option<&Paired> {
    paired
        .iter()
        .find(|p| (p.a == a && p.b == b) || (p.a == b && p.b == a))
}

/// The verdict of a point with these controllers and pairs.
pub fn verdict(controllers: &IndexMap<Law, ControllerSummary>, paired: &[Paired]) -> Verdict {
    let mut order: Vec<(Law, f64)> = controllers
        .iter()
        .map(|(l, c)| (*l, c.success_rate))
        .collect();
    // A stable sort: config order among equal rates.
    order.sort_by(|x, y| y.1.total_cmp(&x.1));
    let tested = controllers.values().all(|c| c.n >= MIN_TRIALS);
    let mut ranking: Vec<Ranked> = Vec::new();
    let mut group = 0;
    let mut leader: Option<Law> = None;
    for (law, rate) in order {
        let against = leader.and_then(|l| pair(paired, law, l));
        let identical = against.is_some_and(|p| p.identical);
        let joins = identical || (tested && against.is_some_and(|p| p.mcnemar_p_holm >= ALPHA));
        if !joins {
            group += 1;
        }
        let lead = if joins {
            leader.expect("a group to join")
        } else {
            law
        };
        ranking.push(Ranked {
            law,
            success_rate: rate,
            group,
            leader: lead,
            identical_to_leader: identical,
            p_holm: against.filter(|_| tested).map(|p| p.mcnemar_p_holm),
            // The pair stores a − b: from this law's side it is negated if it is b.
            difference: against.map(|p| {
                if p.a == law {
                    p.difference
                } else {
                    0.0 - p.difference
                }
            }),
            difference_ci95: against.and_then(|p| {
                p.difference_ci95
                    .map(|[lo, hi]| if p.a == law { [lo, hi] } else { [-hi, -lo] })
            }),
        });
        leader = Some(lead);
    }
    let statement = statement(&ranking, tested, controllers);
    Verdict {
        ranking,
        statement,
        tested,
    }
}

/// A difference of rates in percentage points, one decimal, with its sign.
fn points(d: f64) -> String {
    let v = (1000.0 * d).round() / 10.0;
    // −0.0 reads as 0.0.
    format!("{:+.1}", v + 0.0)
}

/// `standard ≡ alternate (99.8 %) ≈ epipolar (99.5 %; -0.3 pp [-0.6, 0.1]) > trifocal
/// (70.0 %; -29.5 pp [-33.1, -25.8])`: `≡` identical, `≈` not separated by the test, `>`
/// separated (`|` between untested groups); after each tested law that is not identical to the
/// one it is compared with, its gap to that law and Tango's interval.
fn statement(
    ranking: &[Ranked],
    tested: bool,
    controllers: &IndexMap<Law, ControllerSummary>,
) -> String {
    let mut out = String::new();
    for (i, r) in ranking.iter().enumerate() {
        if i > 0 {
            let previous = &ranking[i - 1];
            out += if r.group != previous.group {
                // Untested groups are not ordered by a test: only listed by rate.
                if tested { " > " } else { " | " }
            } else if r.identical_to_leader
                && (previous.law == r.leader || previous.identical_to_leader)
            {
                " ≡ "
            } else {
                " ≈ "
            };
        }
        out += r.law.name();
        // Identical laws share one rate, written after the last of them.
        let next_identical = ranking.get(i + 1).is_some_and(|n| {
            n.group == r.group
                && n.identical_to_leader
                && (n.leader == r.law || r.identical_to_leader)
        });
        if !next_identical {
            // A tested law behind the one it is compared with: the gap in percentage points and
            // Tango's interval for it.
            let gap = match (
                tested,
                r.identical_to_leader,
                r.difference,
                r.difference_ci95,
            ) {
                (true, false, Some(d), Some([lo, hi])) if i > 0 => {
                    format!("; {} pp [{}, {}]", points(d), points(lo), points(hi))
                }
                _ => String::new(),
            };
            out += &format!(" ({:.1} %{gap})", 100.0 * r.success_rate);
        }
    }
    if !tested {
        let n = controllers.values().map(|c| c.n).min().unwrap_or(0);
        out += &format!(
            "; {n} trial{}: too few to test (at least {MIN_TRIALS}), so only identical laws are grouped",
            if n == 1 { "" } else { "s" }
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn controller(n: u64, converged: u64) -> ControllerSummary {
        ControllerSummary {
            n,
            converged,
            success_rate: converged as f64 / n as f64,
            success_ci95: [0.0, 1.0],
            failures: IndexMap::new(),
            metrics: IndexMap::new(),
            settle_all_trials: None,
            not_converged_split: None,
        }
    }

    /// The fixtures' success rates.
    fn rate(l: Law) -> f64 {
        match l {
            Law::Trifocal => 0.70,
            Law::Epipolar => 0.94,
            _ => 0.95,
        }
    }

    fn pair_of(a: Law, b: Law, p: f64, identical: bool) -> Paired {
        let d = rate(a) - rate(b);
        Paired {
            a,
            b,
            both: 0,
            only_a: 0,
            only_b: 0,
            neither: 0,
            mcnemar_p: p,
            wilcoxon_p: None,
            median_diff_settle_s: None,
            mcnemar_p_holm: p,
            difference: d,
            difference_ci95: Some([d - 0.005, d + 0.005]),
            wilcoxon_p_holm: None,
            wilcoxon_all_p: None,
            wilcoxon_all_p_holm: None,
            identical,
        }
    }

    #[test]
    fn groups_by_hand() {
        use Law::*;
        // Rates: standard = alternate 0.95, epipolar 0.94, trifocal 0.70. Standard and
        // alternate identical; epipolar not separated from standard (p = 0.3); trifocal
        // separated from standard (p = 1e-6).
        let controllers: IndexMap<Law, ControllerSummary> = [
            (Trifocal, controller(100, 70)),
            (Standard, controller(100, 95)),
            (Alternate, controller(100, 95)),
            (Epipolar, controller(100, 94)),
        ]
        .into_iter()
        .collect();
        let paired = [
            pair_of(Trifocal, Standard, 1e-6, false),
            pair_of(Trifocal, Alternate, 1e-6, false),
            pair_of(Trifocal, Epipolar, 1e-5, false),
            pair_of(Standard, Alternate, 1.0, true),
            pair_of(Standard, Epipolar, 0.3, false),
            pair_of(Alternate, Epipolar, 0.3, false),
        ];
        let v = verdict(&controllers, &paired);
        let groups: Vec<(Law, u32)> = v.ranking.iter().map(|r| (r.law, r.group)).collect();
        assert_eq!(
            groups,
            [(Standard, 1), (Alternate, 1), (Epipolar, 1), (Trifocal, 2)]
        );
        assert_eq!(
            v.statement,
            "standard ≡ alternate (95.0 %) ≈ epipolar (94.0 %; -1.0 pp [-1.5, -0.5]) > trifocal (70.0 %; -25.0 pp [-25.5, -24.5])"
        );
        assert_eq!(v.ranking[3].p_holm, Some(1e-6));
        assert!(v.tested);
        // The gaps, from each law's side: trifocal is `a` of its pair with standard (a − b =
        // 0.70 − 0.95), epipolar is `b` of its pair (0.95 − 0.94 stored), so its gap is negated
        // and the interval flipped; the best law has none.
        let close = |x: Option<f64>, y: f64| assert!((x.unwrap() - y).abs() < 1e-12, "{x:?}");
        assert_eq!(v.ranking[0].difference, None);
        close(v.ranking[3].difference, -0.25);
        close(v.ranking[3].difference_ci95.map(|c| c[0]), -0.255);
        close(v.ranking[2].difference, -0.01);
        close(v.ranking[2].difference_ci95.map(|c| c[0]), -0.015);
        close(v.ranking[2].difference_ci95.map(|c| c[1]), -0.005);
        // Epipolar separated from standard as well: three groups, and trifocal's gap is now to
        // epipolar, the leader of the group above (0.70 − 0.94).
        let mut separated = paired.clone();
        separated[4].mcnemar_p_holm = 0.01;
        let v = verdict(&controllers, &separated);
        assert_eq!(
            v.statement,
            "standard ≡ alternate (95.0 %) > epipolar (94.0 %; -1.0 pp [-1.5, -0.5]) > trifocal (70.0 %; -24.0 pp [-24.5, -23.5])"
        );
    }

    #[test]
    fn too_few_trials_group_only_identical_laws() {
        use Law::*;
        let controllers: IndexMap<Law, ControllerSummary> = [
            (Standard, controller(1, 1)),
            (Alternate, controller(1, 1)),
            (Epipolar, controller(1, 1)),
        ]
        .into_iter()
        .collect();
        let paired = [
            pair_of(Standard, Alternate, 1.0, true),
            pair_of(Standard, Epipolar, 1.0, false),
            pair_of(Alternate, Epipolar, 1.0, false),
        ];
        let v = verdict(&controllers, &paired);
        assert!(!v.tested);
        assert_eq!(
            v.statement,
            "standard ≡ alternate (100.0 %) | epipolar (100.0 %); 1 trial: too few to test (at least 10), so only identical laws are grouped"
        );
    }
}
