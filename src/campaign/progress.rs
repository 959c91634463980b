//! The progress bar of a run's trials.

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
