//! A point's verdict: the laws ranked by success rate and grouped where the paired test does
//! not separate them, each gap with Tango's interval; within a group, the laws the settle
//! times and then the final errors separate; in one line (`standard ≡ alternate (100.0 %) >
//! epipolar (100.0 %; settles later, p = 3.1e-11)`).
//!
//! The rule, stated so a reader can check it by hand:
//! 1. Walk the laws from the highest success rate down (config order among equal rates). A
//!    law joins the group of the law that leads the current group when the two are identical
//!    on every trial, or when their McNemar test, Holm-adjusted over the point's pairs, gives
//!    p ≥ [`ALPHA`]; otherwise it leads a new group.
//! 2. Within a group, law x *beats* law y when the paired Wilcoxon test of their settle times
//!    over every trial (Holm-adjusted) gives p < [`ALPHA`] with y later; or, where that test
//!    does not separate them, when the Wilcoxon test of their final errors over the trials both
//!    finish (Holm-adjusted) gives p < [`ALPHA`] with y larger. The group's laws are ordered
//!    by the number they beat minus the number that beat them (step 1's order among equals),
//!    then walked: a law the tier's leader beats leads a new tier.
//!
//! With fewer than [`MIN_TRIALS`] trials no test is made: only identical laws are joined.

use crate::model::Law;
pub use crate::schema::summary::verdict::{ALPHA, MIN_TRIALS, Ranked, Separation, Verdict};
use crate::schema::summary::{ControllerSummary, Paired};
use indexmap::IndexMap;

fn pair(paired: &[Paired], a: Law, b: Law) -> Option<&Paired> {
    paired
        .iter()
        .find(|p| (p.a == a && p.b == b) || (p.a == b && p.b == a))
}

fn identical(paired: &[Paired], a: Law, b: Law) -> bool {
    pair(paired, a, b).is_some_and(|p| p.identical)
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
    let mut ranking = success_groups(&order, paired, tested);
    if tested {
        ranking = split_ties(ranking, paired);
    }
    let statement = statement(&ranking, tested, controllers, paired);
    Verdict {
        ranking,
        statement,
        tested,
    }
}

/// Step 1 of the rule: the laws in `order` grouped by success.
fn success_groups(order: &[(Law, f64)], paired: &[Paired], tested: bool) -> Vec<Ranked> {
    let mut ranking: Vec<Ranked> = Vec::new();
    let mut group = 0;
    let mut leader: Option<Law> = None;
    for &(law, rate) in order {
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
            against: leader,
            tier: 1,
            separated_by: (!joins && leader.is_some()).then_some(Separation::Success),
            tie_p_holm: None,
        });
        leader = Some(lead);
    }
    ranking
}

/// Whether `x` beats `y` on the metrics after success (step 2 of the rule): the test that
/// says so and its Holm-adjusted p.
fn beats(paired: &[Paired], x: Law, y: Law) -> Option<(Separation, f64)> {
    let q = pair(paired, x, y).filter(|q| !q.identical)?;
    let settle = q.wilcoxon_all_p_holm.filter(|p| *p < ALPHA);
    match settle {
        Some(p) => (q.settle_all_later == Some(y)).then_some((Separation::SettleTime, p)),
        None => q
            .wilcoxon_final_error_p_holm
            .filter(|p| *p < ALPHA && q.final_error_larger == Some(y))
            .map(|p| (Separation::FinalError, p)),
    }
}

/// Step 2 of the rule: each group's laws ordered and split into tiers by settle time and
/// final error.
fn split_ties(ranking: Vec<Ranked>, paired: &[Paired]) -> Vec<Ranked> {
    let mut out: Vec<Ranked> = Vec::with_capacity(ranking.len());
    let mut rest = ranking.into_iter().peekable();
    while let Some(first) = rest.next() {
        let mut members = vec![first];
        while let Some(r) = rest.next_if(|r| r.group == members[0].group) {
            members.push(r);
        }
        let across = members[0].separated_by;
        let score = |x: Law| -> i64 {
            let wins = members.iter().filter(|y| beats(paired, x, y.law).is_some());
            let losses = members.iter().filter(|y| beats(paired, y.law, x).is_some());
            wins.count() as i64 - losses.count() as i64
        };
        let scores: Vec<i64> = members.iter().map(|r| score(r.law)).collect();
        let mut ordered: Vec<(i64, Ranked)> = scores.into_iter().zip(members).collect();
        ordered.sort_by_key(|(s, _)| std::cmp::Reverse(*s));
        let mut tier = 1;
        let mut tier_leader = ordered[0].1.law;
        for (i, (_, mut r)) in ordered.into_iter().enumerate() {
            r.separated_by = None;
            if i == 0 {
                // What separated the group from the one above stays on its first law.
                r.separated_by = across;
            } else if let Some((by, p)) = beats(paired, tier_leader, r.law) {
                tier += 1;
                tier_leader = r.law;
                r.separated_by = Some(by);
                r.tie_p_holm = Some(p);
            }
            r.tier = tier;
            out.push(r);
        }
    }
    out
}

/// A difference of rates in percentage points, one decimal, with its sign.
fn points(d: f64) -> String {
    let v = (1000.0 * d).round() / 10.0;
    // −0.0 reads as 0.0.
    format!("{:+.1}", v + 0.0)
}

/// The separator written before `r`, the law after `previous`: `>` another group or tier
/// (`|` between untested groups), `≡` identical, `≈` not separated.
fn separator(previous: &Ranked, r: &Ranked, tested: bool, paired: &[Paired]) -> &'static str {
    if r.group != previous.group {
        // Untested groups are not ordered by a test: only listed by rate.
        if tested { " > " } else { " | " }
    } else if r.tier != previous.tier {
        " > "
    } else if identical(paired, previous.law, r.law) {
        " ≡ "
    } else {
        " ≈ "
    }
}

/// What follows a law's rate: its gap in success to the law it is compared with and Tango's
/// interval, and the test that separated it within its group.
fn gaps(r: &Ranked, tested: bool, first: bool) -> String {
    let mut out = match (
        tested,
        r.identical_to_leader,
        r.difference,
        r.difference_ci95,
    ) {
        (true, false, Some(d), Some([lo, hi])) if !first => {
            format!("; {} pp [{}, {}]", points(d), points(lo), points(hi))
        }
        _ => String::new(),
    };
    let p = p_words(r.tie_p_holm.unwrap_or(f64::NAN));
    match r.separated_by {
        Some(Separation::SettleTime) => out += &format!("; settles later, p = {p}"),
        Some(Separation::FinalError) => out += &format!("; larger final error, p = {p}"),
        _ => {}
    }
    out
}

/// A p-value in a sentence: two significant digits from 0.01 (`0.04`), one from 0.001
/// (`0.002`), scientific below (`3.1e-11`).
fn p_words(p: f64) -> String {
    if p >= 0.01 {
        format!("{p:.2}")
    } else if p >= 0.001 {
        format!("{p:.3}")
    } else {
        format!("{p:.1e}")
    }
}

/// `standard ≡ alternate (99.8 %) ≈ epipolar (99.5 %; -0.3 pp [-0.6, 0.1]) > trifocal
/// (70.0 %; -29.5 pp [-33.1, -25.8])`: `≡` identical, `≈` not separated by the tests, `>`
/// separated (`|` between untested groups); after each tested law that is not identical to the
/// one it is compared with, its gap to that law and Tango's interval; after a law that settle
/// time or final error put behind its tier's leader, which one did, with the Holm-adjusted p.
fn statement(
    ranking: &[Ranked],
    tested: bool,
    controllers: &IndexMap<Law, ControllerSummary>,
    paired: &[Paired],
) -> String {
    let mut out = String::new();
    for (i, r) in ranking.iter().enumerate() {
        if i > 0 {
            out += separator(&ranking[i - 1], r, tested, paired);
        }
        out += r.law.name();
        // Identical laws share one rate, written after the last of them.
        let next_identical = ranking.get(i + 1).is_some_and(|n| {
            n.group == r.group && n.tier == r.tier && identical(paired, r.law, n.law)
        });
        if !next_identical {
            let gap = gaps(r, tested, i == 0);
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
            settle_all_later: None,
            wilcoxon_final_error_p: None,
            wilcoxon_final_error_p_holm: None,
            median_diff_final_error_px: None,
            final_error_larger: None,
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
    fn laws_tied_on_success_are_split_by_settle_time_then_final_error() {
        use Law::*;
        // All at 100 %: McNemar cannot separate them. Standard ≡ alternate; epipolar settles
        // later than both (Holm p 1e-10 over every trial); trifocal does not differ from
        // standard in settle time (p 0.4) but ends with a larger final error (p 0.002).
        let controllers: IndexMap<Law, ControllerSummary> = [
            (Epipolar, controller(100, 100)),
            (Trifocal, controller(100, 100)),
            (Standard, controller(100, 100)),
            (Alternate, controller(100, 100)),
        ]
        .into_iter()
        .collect();
        let tie = |a: Law, b: Law, identical: bool| {
            let mut q = pair_of(a, b, 1.0, identical);
            (q.difference, q.difference_ci95) = (0.0, Some([-0.01, 0.01]));
            q
        };
        let slower = |mut q: Paired, p: f64, later: Law| {
            q.wilcoxon_all_p_holm = Some(p);
            q.settle_all_later = Some(later);
            q
        };
        let larger = |mut q: Paired, p: f64, larger: Law| {
            q.wilcoxon_final_error_p_holm = Some(p);
            q.final_error_larger = Some(larger);
            q
        };
        let paired = [
            slower(tie(Epipolar, Trifocal, false), 1e-10, Epipolar),
            slower(tie(Epipolar, Standard, false), 1e-10, Epipolar),
            slower(tie(Epipolar, Alternate, false), 1e-10, Epipolar),
            larger(
                slower(tie(Trifocal, Standard, false), 0.4, Trifocal),
                0.002,
                Trifocal,
            ),
            larger(
                slower(tie(Trifocal, Alternate, false), 0.4, Trifocal),
                0.002,
                Trifocal,
            ),
            tie(Standard, Alternate, true),
        ];
        let v = verdict(&controllers, &paired);
        let order: Vec<(Law, u32, u32, Option<Separation>)> = v
            .ranking
            .iter()
            .map(|r| (r.law, r.group, r.tier, r.separated_by))
            .collect();
        assert_eq!(
            order,
            [
                (Standard, 1, 1, None),
                (Alternate, 1, 1, None),
                (Trifocal, 1, 2, Some(Separation::FinalError)),
                (Epipolar, 1, 3, Some(Separation::SettleTime)),
            ]
        );
        assert_eq!(
            v.statement,
            // Gaps in success are to the law step 1 compared each with: epipolar, first in
            // the config among equal rates.
            "standard ≡ alternate (100.0 %; +0.0 pp [-1.0, +1.0]) > trifocal (100.0 %; +0.0 pp [-1.0, +1.0]; larger final error, p = 0.002) > epipolar (100.0 %; settles later, p = 1.0e-10)"
        );
        assert_eq!(v.ranking[3].tie_p_holm, Some(1e-10));
        // A settle-time test above the level separates nothing, and a significant final
        // error does not overrule a settle time that goes the other way.
        let mut unseparated = paired.clone();
        for q in &mut unseparated[..3] {
            q.wilcoxon_all_p_holm = Some(0.2);
        }
        unseparated[3].wilcoxon_all_p_holm = Some(0.01);
        unseparated[3].settle_all_later = Some(Standard);
        unseparated[4] = unseparated[3].clone();
        unseparated[4].b = Alternate;
        unseparated[4].settle_all_later = Some(Alternate);
        let v = verdict(&controllers, &unseparated);
        assert!(v.ranking.iter().all(|r| r.group == 1), "{:?}", v.ranking);
        let tiers: Vec<(Law, u32)> = v.ranking.iter().map(|r| (r.law, r.tier)).collect();
        assert_eq!(
            tiers,
            [(Trifocal, 1), (Epipolar, 1), (Standard, 2), (Alternate, 2)]
        );
        assert_eq!(v.ranking[2].separated_by, Some(Separation::SettleTime));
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
