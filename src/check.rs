//! `laservs check`: the same trials on both backends, compared trial by trial.
//!
//! Bounds: outcome (converged / failure reason) agrees for >= 99.9 % of
//! (trial, law) pairs; the final error agrees within 1e-3 px + 1e-3 relative for >= 99.9 % of
//! the pairs both backends converged; the settle time within one step for >= 99 %; the tail rate
//! (`tail_rate_per_s`) within 1e-2 /s + 1e-2 relative for >= 99 % of the pairs both backends ran
//! to the horizon unconverged (issue "statistics a reviewer asks for"); with the stereo
//! correction, the count of uncorrected (degenerate) steps equal for >= 99.9 % of the pairs
//! that correct (the corrected pair itself agrees within f32 rounding, about 1e-4 px on the
//! paper rig: tests/stereo.rs; through it, the final-error bound above holds); with incoherent
//! targets, their three metrics within the final error's bound (the along part within
//! [`ALONG_ABS_PX`]) for >= 99.9 % of the pairs that have them.

use crate::campaign::plan::Plan;
use crate::campaign::run::Preparer;
use crate::config::LoadedConfig;
use crate::cpu::metrics::Metrics;
use crate::engine::Engine;
use crate::model::Law;
use rayon::prelude::*;
use std::fmt::Write;

pub const OUTCOME_BOUND: f64 = 0.999;
pub const FINAL_ERROR_BOUND: f64 = 0.999;
pub const SETTLE_BOUND: f64 = 0.99;
pub const FINAL_ERROR_ABS_PX: f64 = 1e-3;
pub const FINAL_ERROR_REL: f64 = 1e-3;
pub const TAIL_RATE_BOUND: f64 = 0.99;
pub const TAIL_RATE_ABS: f64 = 1e-2;
pub const TAIL_RATE_REL: f64 = 1e-2;
pub const STEREO_BOUND: f64 = 0.999;
/// `final_error_along_px` is sqrt(e² − across²): where the error is nearly all across, the f32
/// rounding of e and of across (from different formulas) reaches it as the square root of their
/// difference (measured up to 1.6e-3 px on the incoherent-target campaigns, against 1e-3 px +
/// 1e-3 relative for the others; this allows for larger errors). Across and the fixed-point
/// error keep the final error's bound.
pub const ALONG_ABS_PX: f64 = 2e-2;

/// One (trial, law) whose outcome differs between the backends.
#[derive(Clone, Debug)]
pub struct Disagreement {
    pub point: usize,
    pub trial: u32,
    pub law: Law,
    pub cpu: Metrics,
    pub gpu: Metrics,
}

impl Disagreement {
    /// The threshold behind a split that is not about the tolerance.
    pub fn threshold(&self) -> &'static str {
        use crate::model::Failure;
        let either = |f: Failure| self.cpu.failure == f || self.gpu.failure == f;
        if either(Failure::MissedSurface) {
            "a ray grazing the surface (tangency)"
        } else if either(Failure::LeftFov) {
            "the spot at the image border"
        } else if either(Failure::MirrorLimit) {
            "the beam at the edge of the mirror range"
        } else if either(Failure::UndistortFailed) {
            "a measurement at the believed distortion's fold"
        } else {
            "another failure threshold"
        }
    }

    /// How close the trial was to the threshold that split the backends: for converged versus
    /// not converged, the distance of the final error from the tolerance, relative to it.
    pub fn margin(&self, tolerance_px: f64) -> Option<f64> {
        let e = [self.cpu.final_error_px?, self.gpu.final_error_px?];
        Some(
            e.iter()
                .map(|e| (e - tolerance_px).abs())
                .fold(f64::INFINITY, f64::min)
                / tolerance_px,
        )
    }
}

#[derive(Clone, Debug, Default)]
pub struct Comparison {
    pub pairs: u64,
    pub outcome_agree: u64,
    pub both_converged: u64,
    pub final_agree: u64,
    pub settle_agree: u64,
    pub straightness_agree: u64,
    pub straightness_total: u64,
    pub max_final_diff_px: f64,
    pub max_straightness_diff_px: f64,
    /// Pairs with a tail rate on both backends, and those that agree within the bound.
    pub tail_total: u64,
    pub tail_agree: u64,
    pub max_tail_diff: f64,
    /// Pairs that correct their measured pairs on both backends, and those whose counts of
    /// uncorrected steps are equal.
    pub stereo_total: u64,
    pub stereo_agree: u64,
    /// Pairs with the metrics of incoherent targets on both backends, those whose three agree
    /// within the final error's bound, and the largest difference.
    pub incoherent_total: u64,
    pub incoherent_agree: u64,
    pub max_incoherent_diff_px: f64,
    pub disagreements: Vec<Disagreement>,
}

fn ratio(a: u64, b: u64) -> f64 {
    if b == 0 { 1.0 } else { a as f64 / b as f64 }
}

impl Comparison {
    /// Adds one (trial, law) pair; `dt` is the trial's step.
    pub fn add(&mut self, point: usize, trial: u32, law: Law, cpu: Metrics, gpu: Metrics, dt: f64) {
        self.pairs += 1;
        if cpu.failure == gpu.failure {
            self.outcome_agree += 1;
        } else {
            self.disagreements.push(Disagreement {
                point,
                trial,
                law,
                cpu,
                gpu,
            });
        }
        if let (Some(a), Some(b)) = (cpu.straightness_px, gpu.straightness_px) {
            self.straightness_total += 1;
            self.max_straightness_diff_px = self.max_straightness_diff_px.max((a - b).abs());
            if (a - b).abs() <= FINAL_ERROR_ABS_PX + FINAL_ERROR_REL * a.abs() {
                self.straightness_agree += 1;
            }
        }
        if let (Some(a), Some(b)) = (cpu.tail_rate_per_s, gpu.tail_rate_per_s) {
            self.tail_total += 1;
            self.max_tail_diff = self.max_tail_diff.max((a - b).abs());
            if (a - b).abs() <= TAIL_RATE_ABS + TAIL_RATE_REL * a.abs() {
                self.tail_agree += 1;
            }
        }
        let incoherent = [
            (
                cpu.final_error_across_px,
                gpu.final_error_across_px,
                FINAL_ERROR_ABS_PX,
            ),
            (
                cpu.final_error_along_px,
                gpu.final_error_along_px,
                ALONG_ABS_PX,
            ),
            (
                cpu.fixed_point_error_px,
                gpu.fixed_point_error_px,
                FINAL_ERROR_ABS_PX,
            ),
        ];
        if incoherent[0].0.is_some() && incoherent[0].1.is_some() {
            self.incoherent_total += 1;
            let mut agree = true;
            for (a, b, abs) in incoherent {
                match (a, b) {
                    (Some(a), Some(b)) => {
                        let d = (a - b).abs();
                        self.max_incoherent_diff_px = self.max_incoherent_diff_px.max(d);
                        agree &= d <= abs + FINAL_ERROR_REL * a.abs();
                    }
                    (None, None) => {}
                    _ => agree = false,
                }
            }
            if agree {
                self.incoherent_agree += 1;
            }
        }
        if let (Some(a), Some(b)) = (cpu.stereo_degenerate_steps, gpu.stereo_degenerate_steps) {
            self.stereo_total += 1;
            if a == b {
                self.stereo_agree += 1;
            }
        }
        if cpu.converged && gpu.converged {
            self.both_converged += 1;
            let (a, b) = (
                cpu.final_error_px.unwrap_or(f64::NAN),
                gpu.final_error_px.unwrap_or(f64::NAN),
            );
            let diff = (a - b).abs();
            self.max_final_diff_px = self.max_final_diff_px.max(diff);
            if diff <= FINAL_ERROR_ABS_PX + FINAL_ERROR_REL * a.abs() {
                self.final_agree += 1;
            }
            let (sa, sb) = (
                cpu.settle_time_s.unwrap_or(f64::NAN),
                gpu.settle_time_s.unwrap_or(f64::NAN),
            );
            if (sa - sb).abs() <= dt * (1.0 + 1e-9) {
                self.settle_agree += 1;
            }
        }
    }

    pub fn outcome_rate(&self) -> f64 {
        ratio(self.outcome_agree, self.pairs)
    }
    pub fn final_rate(&self) -> f64 {
        ratio(self.final_agree, self.both_converged)
    }
    pub fn settle_rate(&self) -> f64 {
        ratio(self.settle_agree, self.both_converged)
    }

    pub fn tail_rate(&self) -> f64 {
        ratio(self.tail_agree, self.tail_total)
    }

    pub fn stereo_rate(&self) -> f64 {
        ratio(self.stereo_agree, self.stereo_total)
    }

    pub fn incoherent_rate(&self) -> f64 {
        ratio(self.incoherent_agree, self.incoherent_total)
    }

    pub fn passes(&self) -> bool {
        self.pairs > 0
            && self.outcome_rate() >= OUTCOME_BOUND
            && self.final_rate() >= FINAL_ERROR_BOUND
            && self.settle_rate() >= SETTLE_BOUND
            && self.tail_rate() >= TAIL_RATE_BOUND
            && self.stereo_rate() >= STEREO_BOUND
            && self.incoherent_rate() >= FINAL_ERROR_BOUND
    }

    pub fn report(&self, tolerance_px: f64) -> String {
        let mut s = String::new();
        let line = |s: &mut String, name: &str, a: u64, b: u64, bound: f64, note: String| {
            let r = ratio(a, b);
            let verdict = if r >= bound { "ok" } else { "BELOW BOUND" };
            let _ = writeln!(
                s,
                "{name:<34} {a}/{b} = {:.5} (bound {bound}) {verdict}{note}",
                r
            );
        };
        line(
            &mut s,
            "outcome agrees",
            self.outcome_agree,
            self.pairs,
            OUTCOME_BOUND,
            String::new(),
        );
        line(
            &mut s,
            "final error within 1e-3 px + 1e-3",
            self.final_agree,
            self.both_converged,
            FINAL_ERROR_BOUND,
            format!(" (largest difference {:.3e} px)", self.max_final_diff_px),
        );
        line(
            &mut s,
            "settle time within one step",
            self.settle_agree,
            self.both_converged,
            SETTLE_BOUND,
            String::new(),
        );
        line(
            &mut s,
            "tail rate within 1e-2 /s + 1e-2",
            self.tail_agree,
            self.tail_total,
            TAIL_RATE_BOUND,
            format!(" (largest difference {:.3e} /s)", self.max_tail_diff),
        );
        if self.incoherent_total > 0 {
            line(
                &mut s,
                "incoherent-target metrics agree",
                self.incoherent_agree,
                self.incoherent_total,
                FINAL_ERROR_BOUND,
                format!(
                    " (largest difference {:.3e} px)",
                    self.max_incoherent_diff_px
                ),
            );
        }
        if self.stereo_total > 0 {
            line(
                &mut s,
                "uncorrected stereo steps equal",
                self.stereo_agree,
                self.stereo_total,
                STEREO_BOUND,
                String::new(),
            );
        }
        let _ = writeln!(
            s,
            "{:<34} {}/{} (no bound; largest difference {:.3e} px)",
            "straightness within 1e-3 px + 1e-3",
            self.straightness_agree,
            self.straightness_total,
            self.max_straightness_diff_px
        );
        for d in self.disagreements.iter().take(20) {
            let margin = d
                .margin(tolerance_px)
                .map_or(format!("at {}", d.threshold()), |m| {
                    format!("final error within {:.2} % of the tolerance", 100.0 * m)
                });
            let _ = writeln!(
                s,
                "  point {} trial {} {}: cpu {}, gpu {}: {margin}",
                d.point,
                d.trial,
                d.law,
                outcome(&d.cpu),
                outcome(&d.gpu),
            );
        }
        if self.disagreements.len() > 20 {
            let _ = writeln!(s, "  ... and {} more", self.disagreements.len() - 20);
        }
        let _ = writeln!(
            s,
            "{}",
            if self.passes() {
                "check passed"
            } else {
                "check FAILED"
            }
        );
        s
    }
}

/// A trial's failure and, where it has one, its final error: `not_converged (0.5123 px)`,
/// `left_fov`.
fn outcome(m: &Metrics) -> String {
    match m.final_error_px {
        Some(e) => format!("{} ({e:.4} px)", m.failure),
        None => m.failure.to_string(),
    }
}

/// Trials prepared, run on both backends and compared at a time: bounded memory, and progress.
const CHECK_BLOCK: u32 = 16_384;

/// A finished comparison, with the tolerance its margins refer to.
pub struct BackendComparison {
    pub result: Comparison,
    pub tolerance_px: f64,
}

/// Runs every trial of every point of `plan` on the CPU reference and on `gpu` (with λ scaled by
/// `gain_factor` in the GPU's trials as they are packed: 1 except in the test that proves the
/// comparison can fail; the device program knows nothing of it), block by block, calling
/// `progress` with the number of trials compared.
pub fn compare_backends(
    cfg: &LoadedConfig,
    plan: &Plan,
    gpu: &Engine,
    gain_factor: f64,
    progress: &dyn Fn(u64),
) -> anyhow::Result<BackendComparison> {
    let laws = &plan.controllers;
    let mut result = Comparison::default();
    let mut tolerance_px = f64::NAN;
    let preparer = Preparer::new(cfg, plan)?;
    for p in 0..plan.points.len() {
        for first in (0..plan.trials).step_by(CHECK_BLOCK as usize) {
            let last = first.saturating_add(CHECK_BLOCK).min(plan.trials);
            let scenarios = (first..last)
                .into_par_iter()
                .map(|trial| preparer.scenario(p, trial))
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            let cpu = Engine::Cpu.run(&scenarios, laws)?;
            let scaled: Vec<_> = scenarios
                .iter()
                .map(|sc| {
                    let mut sc = sc.clone();
                    sc.sim.gains = sc.sim.gains.map(|g| g.scaled(gain_factor));
                    sc
                })
                .collect();
            let on_gpu = gpu.run(&scaled, laws)?;
            for (i, sc) in scenarios.iter().enumerate() {
                tolerance_px = sc.sim.tolerance_px;
                for (j, law) in laws.iter().enumerate() {
                    let trial = first + i as u32;
                    result.add(p, trial, *law, cpu[i][j], on_gpu[i][j], sc.sim.dt);
                }
            }
            progress(u64::from(last - first));
        }
    }
    Ok(BackendComparison {
        result,
        tolerance_px,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Failure;

    fn m(failure: Failure, e: f64, settle: f64) -> Metrics {
        let ok = failure == Failure::None;
        Metrics {
            converged: ok,
            failure,
            settle_time_s: ok.then_some(settle),
            final_error_px: Some(e),
            final_error_mm: Some(e / 30.0),
            straightness_px: Some(0.2),
            t90_s: Some(0.2),
            rate: Some(11.0),
            tracking_rms_px: None,
            tracking_max_px: None,
            tail_rate_per_s: (failure == Failure::NotConverged).then_some(-1.0),
            stereo_degenerate_steps: None,
            final_error_across_px: None,
            final_error_along_px: None,
            fixed_point_error_px: None,
            performance: None,
        }
    }

    #[test]
    fn counts_and_bounds() {
        let mut c = Comparison::default();
        for i in 0..1000 {
            c.add(
                0,
                i,
                Law::Epipolar,
                m(Failure::None, 0.01, 0.5),
                m(Failure::None, 0.0102, 0.501),
                0.001,
            );
        }
        assert!(c.passes(), "{}", c.report(0.5));
        // One outcome split in 1000 is at the bound; two are below it.
        c.add(
            0,
            1000,
            Law::Epipolar,
            m(Failure::None, 0.4999, 0.9),
            m(Failure::NotConverged, 0.5001, 0.9),
            0.001,
        );
        assert!(c.passes());
        assert!((c.disagreements[0].margin(0.5).unwrap() - 0.0002).abs() < 1e-9);
        c.add(
            0,
            1001,
            Law::Epipolar,
            m(Failure::None, 0.3, 0.9),
            m(Failure::LeftFov, 0.3, 0.9),
            0.001,
        );
        assert!(!c.passes());
        assert!(c.report(0.5).contains("check FAILED"));
    }

    /// Tail rates 1.5 % apart fail their bound though every outcome agrees; 0.5 % apart pass.
    #[test]
    fn tail_rates_have_their_own_bound() {
        let tail = |r: f64| {
            let mut x = m(Failure::NotConverged, 0.7, 0.0);
            x.tail_rate_per_s = Some(r);
            x
        };
        let mut close = Comparison::default();
        let mut apart = Comparison::default();
        for i in 0..100 {
            close.add(0, i, Law::Standard, tail(4.0), tail(4.02), 0.001);
            apart.add(0, i, Law::Standard, tail(4.0), tail(4.06), 0.001);
        }
        assert!(close.passes(), "{}", close.report(0.5));
        assert_eq!((apart.tail_total, apart.tail_agree), (100, 0));
        assert!(!apart.passes());
    }

    #[test]
    fn final_error_and_settle_tolerances() {
        let mut c = Comparison::default();
        c.add(
            0,
            0,
            Law::Trifocal,
            m(Failure::None, 0.010, 0.500),
            m(Failure::None, 0.0121, 0.5025),
            0.001,
        );
        assert_eq!((c.final_agree, c.settle_agree), (0, 0));
        c.add(
            0,
            1,
            Law::Trifocal,
            m(Failure::None, 0.010, 0.500),
            m(Failure::None, 0.0109, 0.501),
            0.001,
        );
        assert_eq!((c.final_agree, c.settle_agree), (1, 1));
    }

    /// Each line reports its own quantity, and a failure without a final error shows none.
    #[test]
    fn the_report_says_what_each_line_measures() {
        let mut c = Comparison::default();
        let mut straight = m(Failure::None, 0.01, 0.5);
        straight.straightness_px = Some(0.25);
        c.add(
            0,
            0,
            Law::Epipolar,
            m(Failure::None, 0.01, 0.5),
            straight,
            0.001,
        );
        let mut left = m(Failure::LeftFov, 0.0, 0.0);
        left.final_error_px = None;
        c.add(
            0,
            1,
            Law::Epipolar,
            left,
            m(Failure::NotConverged, 0.51234, 0.0),
            0.001,
        );
        let report = c.report(0.5);
        let line = |start: &str| {
            report
                .lines()
                .find(|l| l.starts_with(start))
                .unwrap_or_else(|| panic!("no `{start}` in\n{report}"))
                .to_string()
        };
        // The final errors of the converged pair are equal; the straightnesses differ by 0.05.
        assert!(
            line("final error").contains("largest difference 0.000e0 px"),
            "{report}"
        );
        assert!(
            line("straightness").contains("largest difference 5.000e-2 px"),
            "{report}"
        );
        assert!(
            report.contains("cpu left_fov, gpu not_converged (0.5123 px)"),
            "{report}"
        );
        assert!(!report.contains("None"), "{report}");
    }
}
