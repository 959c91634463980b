//! Which trials a campaign records, and recording them: after the trials have run, the first
//! `campaign.record` trials of each point and each controller's worst trial there are run
//! again with a recorder, on the campaign's engine, and streamed into `trajectories.mcap`.

use super::plan::Plan;
use super::run::Preparer;
use crate::config::LoadedConfig;
use crate::cpu::trial::StepRecord;
use crate::engine::Engine;
use crate::model::{Failure, Law};
use crate::report::data::{Recording, topic};
use crate::report::recording::McapWriter;
use crate::report::step::StepMessage;
use crate::scenario::Scenario;
use crate::schema::summary::RecordedTrial;
use rayon::prelude::*;

/// A trial to record, with its controller.
#[derive(Clone, Debug, PartialEq)]
pub struct Selected {
    pub point: usize,
    pub trial: u32,
    pub law: Law,
    /// `first`, `worst` or both.
    pub reasons: Vec<&'static str>,
}

/// Recorded trials run together; bounds the trajectories held in memory.
const BATCH: usize = 64;

/// The index of the worst trial in `failures` and `final_error_px`: any failure is worse than
/// any convergence, a failure with no final error (it stopped early) the worst of all, then the
/// largest final error; the earliest trial on ties.
pub fn worst_trial(failures: &[Failure], final_error_px: &[f64]) -> Option<usize> {
    let mut worst = Worst::default();
    worst.push_all(0, failures, final_error_px);
    worst.trial()
}

/// [`worst_trial`] of trials taken a block at a time, in trial order.
#[derive(Clone, Copy, Debug, Default)]
pub struct Worst {
    worst: Option<(usize, (bool, f64))>,
}

impl Worst {
    /// Takes trials `first..` with their `failures` and `final_error_px`.
    pub fn push_all(&mut self, first: usize, failures: &[Failure], final_error_px: &[f64]) {
        for (i, (f, e)) in failures.iter().zip(final_error_px).enumerate() {
            let badness = (
                *f != Failure::None,
                if e.is_nan() { f64::INFINITY } else { *e },
            );
            match self.worst {
                Some((_, w)) if badness.partial_cmp(&w) != Some(std::cmp::Ordering::Greater) => {}
                _ => self.worst = Some((first + i, badness)),
            }
        }
    }

    /// The worst trial so far.
    pub fn trial(&self) -> Option<usize> {
        self.worst.map(|(i, _)| i)
    }
}

/// The `recorded` entry of `summary.json`.
pub fn recorded(selected: &[Selected]) -> Vec<RecordedTrial> {
    selected
        .iter()
        .map(|s| RecordedTrial {
            point: s.point,
            trial: s.trial,
            controller: s.law,
            reasons: s.reasons.iter().map(|r| r.to_string()).collect(),
            topic: topic(s.point, s.trial, s.law.name()),
        })
        .collect()
}

/// A recorded trajectory as the MCAP stores it.
pub fn recording(
    s: &Selected,
    trajectory: &[StepRecord],
    n_cams: usize,
    failure: Failure,
) -> Recording {
    Recording {
        point: s.point,
        trial: s.trial,
        controller: s.law.name().to_string(),
        reasons: s.reasons.iter().map(|r| r.to_string()).collect(),
        steps: StepMessage::of_trial(trajectory, n_cams, failure),
    }
}

/// Re-runs every selected trial on `engine` with a recorder and writes it to `writer`, in
/// order. The engine is the campaign's, so a recording repeats its row of `trials.csv`.
pub fn record(
    cfg: &LoadedConfig,
    plan: &Plan,
    engine: &Engine,
    selected: &[Selected],
    writer: &mut McapWriter,
) -> anyhow::Result<()> {
    let preparer = Preparer::new(cfg, plan).map_err(|e| anyhow::anyhow!("{e}"))?;
    for batch in selected.chunks(BATCH) {
        let scenarios: Vec<Scenario> = batch
            .par_iter()
            .map(|s| {
                preparer
                    .scenario(s.point, s.trial)
                    .map_err(|e| anyhow::anyhow!("{e}"))
            })
            .collect::<anyhow::Result<_>>()?;
        let mut recorded = vec![None; batch.len()];
        // One engine call per law: a GPU dispatch runs the same laws on all its trials.
        for law in &plan.controllers {
            let (which, of_law): (Vec<usize>, Vec<Scenario>) = batch
                .iter()
                .zip(&scenarios)
                .enumerate()
                .filter(|(_, (s, _))| s.law == *law)
                .map(|(i, (_, sc))| (i, sc.clone()))
                .unzip();
            if of_law.is_empty() {
                continue;
            }
            let runs = engine.record(&of_law, *law)?;
            for (i, run) in which.into_iter().zip(runs) {
                recorded[i] = Some(run);
            }
        }
        for ((s, sc), run) in batch.iter().zip(&scenarios).zip(recorded) {
            let (metrics, trajectory) = run.expect("every selected law is a controller");
            let r = recording(s, &trajectory, sc.cameras.len(), metrics.failure);
            writer.write(&r)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_worst_trial_fails_first_then_has_the_largest_error() {
        let ok = Failure::None;
        let nc = Failure::NotConverged;
        let fov = Failure::LeftFov;
        assert_eq!(worst_trial(&[ok, ok, ok], &[0.1, 0.3, 0.2]), Some(1));
        assert_eq!(worst_trial(&[ok, nc, ok], &[0.9, 0.3, 0.2]), Some(1));
        assert_eq!(worst_trial(&[nc, fov, nc], &[5.0, f64::NAN, 9.0]), Some(1));
        // Ties go to the earliest trial.
        assert_eq!(worst_trial(&[ok, ok, ok], &[0.3, 0.3, 0.1]), Some(0));
        assert_eq!(worst_trial(&[fov, fov], &[f64::NAN, f64::NAN]), Some(0));
        assert_eq!(worst_trial(&[], &[]), None);
    }
}
