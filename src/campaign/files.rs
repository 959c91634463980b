//! What an earlier run or merge left in a report directory, removed before a new one writes
//! there: its temporaries and the files that would make its report look complete.

use super::resume;
use crate::table::Format;
use std::path::Path;

/// A shard directory's manifest, written last: a shard without it is not complete. Named here,
/// beside the other files of a report directory, for the removal of an earlier report.
pub const MANIFEST: &str = "shard.json";

/// Removes what a killed run left in `dir` (its temporaries and those of its progress) and the
/// earlier report ([`remove_earlier_report`]). `flag` names where `dir` came from.
pub fn remove_leftovers(dir: &Path, flag: &str, table: Format) -> anyhow::Result<()> {
    crate::output::remove_temporaries(dir, flag)?;
    resume::remove_temporaries(dir)?;
    remove_earlier_report(dir, table)?;
    Ok(())
}

/// Removes what an earlier run or merge left in `dir` that would make it look complete: the
/// summary, shard manifest, page, Foxglove layout, recording, config as run, and the table of the other
/// format than `table`
/// (a table of `table`'s format is replaced when the new one is renamed into place).
pub fn remove_earlier_report(dir: &Path, table: Format) -> std::io::Result<()> {
    let files = [
        crate::report::SUMMARY,
        MANIFEST,
        crate::report::PAGE,
        crate::report::foxglove::LAYOUT_FILE,
        crate::report::recording::FILE,
        super::as_run::FILE,
    ];
    let other_tables = Format::ALL
        .into_iter()
        .filter(|f| *f != table)
        .map(Format::file);
    for name in files.into_iter().chain(other_tables) {
        remove_if_present(&dir.join(name))?;
    }
    Ok(())
}

fn remove_if_present(path: &Path) -> std::io::Result<()> {
    match std::fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            Err(crate::output::at_path("remove the stale", path, e))
        }
        _ => Ok(()),
    }
}
