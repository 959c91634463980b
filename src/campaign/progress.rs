//! The progress bars of a run's trials and of its statistics.

use std::io::IsTerminal;

/// A bar of `total` trials on stderr, hidden with `quiet` or when stderr is not a terminal.
pub fn progress_bar(total: u64, quiet: bool) -> indicatif::ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(total);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} trials  {elapsed} (eta {eta})",
        )
        .expect("the template is valid"),
    );
    bar
}

/// A bar of the statistics' `total` stages (per point: the metrics, each draw column, the
/// regression of success), hidden as [`progress_bar`] is; the message names the stage.
pub fn stage_bar(total: u64, quiet: bool) -> indicatif::ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(total);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} statistics stages  {elapsed}  {msg}",
        )
        .expect("the template is valid"),
    );
    bar
}
