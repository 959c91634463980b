//! The progress bars of a run's trials and of its statistics.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, AtomicU8, AtomicU64, Ordering};

/// A bar of `total` steps on stderr drawn with `template`, hidden with `quiet` or when stderr
/// is not a terminal.
fn bar(total: u64, quiet: bool, template: &str) -> indicatif::ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(total);
    bar.set_style(
        indicatif::ProgressStyle::with_template(template).expect("the template is valid"),
    );
    bar
}

/// A bar of `total` trials.
pub fn progress_bar(total: u64, quiet: bool) -> indicatif::ProgressBar {
    bar(
        total,
        quiet,
        "{bar:40} {pos}/{len} trials  {elapsed} (eta {eta})",
    )
}

/// A bar of the statistics' `total` stages (per point: the metrics, each draw column, the
/// regression of success); the message names the stage.
pub fn stage_bar(total: u64, quiet: bool) -> indicatif::ProgressBar {
    bar(
        total,
        quiet,
        "{bar:40} {pos}/{len} statistics stages  {elapsed}  {msg}",
    )
}

/// A run's progress as a front end other than the terminal reads it (the Python package), and
/// the way such a front end stops a run: [`Watch::stop`] ends the run after the block of trials
/// in flight, leaving its directory as a killed run leaves it, for `--resume`.
#[derive(Debug, Default)]
pub struct Watch {
    done: AtomicU64,
    total: AtomicU64,
    phase: AtomicU8,
    stop: AtomicBool,
}

/// What a run is doing, for [`Watch::phase`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Checking the config and the first trials.
    Preparing,
    /// Running trials: [`Watch::trials`] counts them.
    Trials,
    /// Computing the statistics, the page and the recordings.
    Statistics,
}

impl Watch {
    /// The trials run so far of those this run is to run (a resumed run's: those left).
    pub fn trials(&self) -> (u64, u64) {
        (
            self.done.load(Ordering::Relaxed),
            self.total.load(Ordering::Relaxed),
        )
    }

    /// What the run is doing now.
    pub fn phase(&self) -> Phase {
        match self.phase.load(Ordering::Relaxed) {
            0 => Phase::Preparing,
            1 => Phase::Trials,
            _ => Phase::Statistics,
        }
    }

    /// Asks the run to stop after the block of trials in flight.
    pub fn stop(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }

    /// Whether [`Watch::stop`] was called.
    pub fn stopped(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    pub(super) fn begin_trials(&self, total: u64) {
        self.total.store(total, Ordering::Relaxed);
        self.done.store(0, Ordering::Relaxed);
        self.phase.store(1, Ordering::Relaxed);
    }

    pub(super) fn advance(&self, n: u64) {
        self.done.fetch_add(n, Ordering::Relaxed);
    }

    pub(super) fn begin_statistics(&self) {
        self.phase.store(2, Ordering::Relaxed);
    }
}

/// The error of a run stopped through [`Watch::stop`]: its directory holds the trials run so
/// far, and a run with `resume` goes on from them.
#[derive(Debug)]
pub struct Interrupted {
    pub dir: std::path::PathBuf,
}

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "interrupted: {} holds the trials run so far; run again with resume to go on",
            self.dir.display()
        )
    }
}

impl std::error::Error for Interrupted {}

/// Fails with [`Interrupted`] where `watch` was stopped.
pub(super) fn check_stop(watch: Option<&Watch>, dir: &std::path::Path) -> anyhow::Result<()> {
    match watch {
        Some(w) if w.stopped() => Err(Interrupted {
            dir: dir.to_path_buf(),
        }
        .into()),
        _ => Ok(()),
    }
}
