//! The progress bars of a run's trials and of its statistics.

use std::io::IsTerminal;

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
