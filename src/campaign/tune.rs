//! `[campaign] tune_gain`: each law over a log-spaced gain grid, on common random numbers (the
//! same trials at every gain) and on a seed of the tuning's own, so that the gain chosen is
//! not fitted to the trials it is then judged on; each law's best gain; and the campaign
//! again at those gains on the campaign's seed, as a report of its own (`tuned/`), beside the
//! campaign at the common gain.

use super::plan::Plan;
use super::run::Preparer;
use crate::config::LoadedConfig;
use crate::config::settings::TuneGain as TuneConfig;
use crate::engine::Engine;
use crate::model::Law;
use crate::scenario::GainSchedule;
use crate::schema::summary::tune::{AtGain, AtGains, AtGainsPoint, GridPoint, TunedLaw};
use crate::schema::summary::{PointSummary, Summary};
use indexmap::IndexMap;
use rayon::prelude::*;

/// The directory of the campaign at the best gains, inside the report's.
pub const TUNED_DIR: &str = "tuned";

/// What the tuning's seed is mixed with: the grid runs on `seed ^ TUNING_SEED_MIX`.
pub const TUNING_SEED_MIX: u64 = 0x7475_6e65_5f67_6169;

/// Trials prepared at once.
const BLOCK: u32 = 2048;

/// The seed the grid runs on.
pub fn tuning_seed(seed: u64) -> u64 {
    seed ^ TUNING_SEED_MIX
}

/// The grid: `points` gains from `range[0]` to `range[1]`, equally spaced in log λ.
pub fn grid(t: &TuneConfig) -> Vec<f64> {
    let [lo, hi] = t.range;
    let n = t.points.max(2);
    (0..n)
        .map(|i| match i {
            0 => lo,
            i if i == n - 1 => hi,
            i => lo * (hi / lo).powf(f64::from(i) / f64::from(n - 1)),
        })
        .collect()
}

/// Successes and settle times (∞ where a trial did not converge) per law and gain.
struct Tally {
    success: Vec<Vec<u64>>,
    settle: Vec<Vec<Vec<f64>>>,
}

/// Each law over the grid, on the tuning seed, every sweep point's trials pooled.
pub fn measure(
    cfg: &LoadedConfig,
    plan: &Plan,
    engine: &Engine,
    t: &TuneConfig,
) -> anyhow::Result<(u64, IndexMap<Law, TunedLaw>)> {
    let gains = grid(t);
    let laws = &plan.controllers;
    let mut tuning = plan.clone();
    tuning.seed = tuning_seed(plan.seed);
    let preparer = Preparer::new(cfg, &tuning).map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut tally = Tally {
        success: vec![vec![0; gains.len()]; laws.len()],
        settle: vec![vec![Vec::new(); gains.len()]; laws.len()],
    };
    for p in 0..plan.points.len() {
        for first in (0..plan.trials).step_by(BLOCK as usize) {
            let last = first.saturating_add(BLOCK).min(plan.trials);
            let scenarios = (first..last)
                .into_par_iter()
                .map(|trial| preparer.scenario(p, trial))
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            for (g, &gain) in gains.iter().enumerate() {
                let at: Vec<_> = (scenarios.iter())
                    .map(|sc| {
                        let mut sc = sc.clone();
                        sc.sim.gains = [GainSchedule::constant(gain); Law::ALL.len()];
                        sc
                    })
                    .collect();
                for trial in engine.run(&at, laws)? {
                    for (l, m) in trial.iter().enumerate() {
                        tally.success[l][g] += u64::from(m.converged);
                        let settle = m.settle_time_s.filter(|_| m.converged);
                        tally.settle[l][g].push(settle.unwrap_or(f64::INFINITY));
                    }
                }
            }
        }
    }
    let n = u64::from(plan.trials) * plan.points.len() as u64;
    let out = laws
        .iter()
        .enumerate()
        .map(|(l, &law)| {
            (
                law,
                tuned(&gains, &tally.success[l], &mut tally.settle[l], n),
            )
        })
        .collect();
    Ok((tuning.seed, out))
}

/// One law's grid and its best gain.
fn tuned(gains: &[f64], success: &[u64], settle: &mut [Vec<f64>], n: u64) -> TunedLaw {
    let grid: Vec<GridPoint> = (gains.iter().zip(success).zip(settle.iter_mut()))
        .map(|((&gain, &s), times)| GridPoint {
            gain,
            success: s as f64 / n.max(1) as f64,
            settle_p50_s: median(times),
        })
        .collect();
    let best = grid
        .iter()
        .min_by(|a, b| {
            let later = |p: &GridPoint| p.settle_p50_s.unwrap_or(f64::INFINITY);
            (b.success.total_cmp(&a.success))
                .then(later(a).total_cmp(&later(b)))
                .then(a.gain.total_cmp(&b.gain))
        })
        .map_or(f64::NAN, |p| p.gain);
    TunedLaw {
        best_gain: best,
        grid,
    }
}

/// The lower median, `None` where it is a trial that did not converge.
fn median(times: &mut [f64]) -> Option<f64> {
    if times.is_empty() {
        return None;
    }
    times.sort_by(f64::total_cmp);
    Some(times[(times.len() - 1) / 2]).filter(|t| t.is_finite())
}

/// The grid as text: each law's best gain and its success rate there and at the common gain
/// (point 0), then each point's verdict at the best gains.
pub fn table(t: &crate::schema::summary::tune::TuneGain) -> String {
    let rows: Vec<Vec<String>> = (t.controllers.iter())
        .map(|(law, c)| {
            let success = |a: &AtGains| {
                (a.points.first())
                    .and_then(|p| p.controllers.get(law))
                    .map_or("-".into(), |g| format!("{:.4}", g.success))
            };
            let top = c.grid.iter().find(|g| g.gain == c.best_gain);
            vec![
                law.name().to_string(),
                format!("{:.4}", c.best_gain),
                top.map_or("-".into(), |g| format!("{:.4}", g.success)),
                success(&t.at_best_gain),
                success(&t.at_common_gain),
            ]
        })
        .collect();
    let header = [
        "controller",
        "best_gain",
        "grid_success",
        "success_at_best",
        "success_at_common",
    ];
    let mut out = format!(
        "tune_gain: {} gains from {} to {} /s on the tuning seed {} (grid), then the campaign at the best gains ({}/)\n",
        t.points, t.range[0], t.range[1], t.seed, t.at_best_gain.report
    );
    out.push_str(&crate::output::text_table(&header, &rows));
    for (p, b) in t.at_best_gain.points.iter().enumerate() {
        out.push_str(&format!("\npoint {p} at the best gains: {}", b.verdict));
    }
    out
}

/// `cfg`'s source with each law's best gain as its own (`[sim.gains]`) and no tuning.
pub fn at_best_gains(cfg: &LoadedConfig, best: &IndexMap<Law, TunedLaw>) -> anyhow::Result<String> {
    let mut doc: toml_edit::DocumentMut =
        (cfg.source.parse()).map_err(|e| anyhow::anyhow!("the config at the best gains: {e}"))?;
    if let Some(c) = doc.get_mut("campaign").and_then(|c| c.as_table_like_mut()) {
        c.remove("tune_gain");
    }
    let sim = doc
        .entry("sim")
        .or_insert_with(toml_edit::table)
        .as_table_like_mut()
        .ok_or_else(|| anyhow::anyhow!("the config's `sim` is not a table"))?;
    let gains = sim
        .entry("gains")
        .or_insert_with(toml_edit::table)
        .as_table_like_mut()
        .ok_or_else(|| anyhow::anyhow!("the config's `sim.gains` is not a table"))?;
    for (law, t) in best {
        gains.insert(law.name(), toml_edit::value(t.best_gain));
    }
    Ok(doc.to_string())
}

/// Per point, the verdict and each law's success (with its gain where one is known).
pub fn at_gains(report: &str, summary: &Summary, gains: impl Fn(Law) -> Option<f64>) -> AtGains {
    let point = |p: &PointSummary| AtGainsPoint {
        verdict: p
            .verdict
            .as_ref()
            .map_or(String::new(), |v| v.statement.clone()),
        controllers: (p.controllers.iter())
            .map(|(&law, c)| {
                let at = AtGain {
                    gain: gains(law),
                    success: c.success_rate,
                };
                (law, at)
            })
            .collect(),
    };
    AtGains {
        report: report.into(),
        points: summary.points.iter().map(point).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_is_log_spaced_with_its_ends_exact() {
        let g = grid(&TuneConfig {
            range: [2.0, 40.0],
            points: 12,
        });
        assert_eq!((g.len(), g[0], g[11]), (12, 2.0, 40.0));
        // Equal ratios: (40/2)^(1/11) between neighbours.
        let r = 20f64.powf(1.0 / 11.0);
        assert!(
            g.windows(2).all(|w| (w[1] / w[0] - r).abs() < 1e-12),
            "{g:?}"
        );
    }

    #[test]
    fn the_best_gain_succeeds_most_then_settles_first() {
        let gains = [2.0, 5.0, 10.0];
        let mut settle = vec![
            vec![0.5, 0.6, f64::INFINITY],
            vec![0.3, 0.3, 0.4],
            vec![0.2, 0.2, 0.2],
        ];
        let t = tuned(&gains, &[2, 3, 3], &mut settle, 3);
        assert_eq!(t.best_gain, 10.0);
        assert_eq!(t.grid[0].settle_p50_s, Some(0.6));
        assert_eq!(t.grid[1].success, 1.0);
        let mut never = [f64::INFINITY; 3];
        assert_eq!(median(&mut never), None);
    }
}
