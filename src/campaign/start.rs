//! With `--resume`, where a run starts: afresh, after the parts an earlier run wrote, or (its
//! table complete) at the report's stages.

use super::files::MANIFEST;
use super::identity::Campaign;
use super::manifest;
use super::plan::{Plan, Shard};
use super::resume;
use super::summary::Summary;
use std::path::Path;

/// Where a run starts: afresh, after the parts an earlier run wrote, or (its table complete)
/// at the report's stages.
pub(super) enum Start {
    Fresh,
    Parts(resume::State),
    Table(Option<resume::State>),
}

impl Start {
    /// The parts of the table's `cells` that are complete.
    pub(super) fn done(&self, cells: usize) -> usize {
        match self {
            Start::Fresh => 0,
            Start::Parts(s) => s.parts,
            Start::Table(_) => cells,
        }
    }
}

/// With `--resume`, where the run in `dir` stands: its progress, checked, or a complete report
/// of this campaign (its table is reused), or nothing (a fresh start). Another campaign's
/// progress or report is refused. Nothing is changed here.
pub(super) fn resumable(
    dir: &Path,
    expected: &resume::Progress,
    plan: &Plan,
    table_path: &Path,
) -> anyhow::Result<Start> {
    if let Some(state) = resume::load(dir, expected, plan)? {
        return Ok(if state.table {
            Start::Table(Some(state))
        } else {
            Start::Parts(state)
        });
    }
    let c = &expected.campaign;
    if let Some(shard) = plan.shard
        && dir.join(MANIFEST).is_file()
    {
        return shard_table(dir, c, shard, table_path);
    }
    let summary_path = dir.join(crate::report::SUMMARY);
    if plan.shard.is_none() && summary_path.is_file() {
        return report_table(dir, c, &summary_path, table_path);
    }
    Ok(Start::Fresh)
}

/// The refusal of `dir`, which holds another campaign's report: `differ` names what differs.
fn another_campaign(dir: &Path, differ: &[&str]) -> anyhow::Error {
    anyhow::anyhow!(
        "{} holds the report of another campaign (its {} differ): nothing was changed; pass --force (without --resume) to replace it, or choose another --out",
        dir.display(),
        differ.join(", ")
    )
}

/// A complete shard in `dir`: its table is reused if the manifest is of this campaign and
/// shard, and the table the one it records.
fn shard_table(dir: &Path, c: &Campaign, shard: Shard, table_path: &Path) -> anyhow::Result<Start> {
    let m = manifest::manifest(dir)?;
    let mut differ = c.differences(&m.campaign);
    if m.shard != shard {
        differ.push("shard");
    }
    if !differ.is_empty() {
        return Err(another_campaign(dir, &differ));
    }
    anyhow::ensure!(
        super::hash::sha256_of(table_path).ok().as_deref() == Some(&m.table_sha256),
        "{}: missing, or its checksum is not the one {} records: nothing was changed; run without --resume to start over",
        table_path.display(),
        MANIFEST
    );
    Ok(Start::Table(None))
}

/// A complete report in `dir` (its summary at `summary_path`): its table is reused if the
/// summary is of this campaign and the table is there; without the table, a fresh start.
fn report_table(
    dir: &Path,
    c: &Campaign,
    summary_path: &Path,
    table_path: &Path,
) -> anyhow::Result<Start> {
    let text = std::fs::read_to_string(summary_path)
        .map_err(|e| crate::output::at_path("read", summary_path, e))?;
    let s: Summary = serde_json::from_str(&text)
        .map_err(|e| anyhow::anyhow!("{}: {e}", summary_path.display()))?;
    // The summary's campaign; what it does not record (the overrides as given, the table
    // format) is taken as this run's: the resolved trials and seed, and the table file,
    // stand for them.
    let found = Campaign {
        version: s.version,
        config_hash: s.config_hash,
        seed: s.seed,
        overrides: c.overrides.clone(),
        trials: s.trials,
        points: s.points.len() as u32,
        backend: s.backend,
        adapter: s.adapter,
        table: c.table,
    };
    let differ = c.differences(&found);
    if !differ.is_empty() {
        return Err(another_campaign(dir, &differ));
    }
    Ok(if table_path.is_file() {
        Start::Table(None)
    } else {
        Start::Fresh
    })
}
