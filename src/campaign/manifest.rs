//! A shard directory's manifest, written last: a shard without it is not complete.

use super::files::MANIFEST;
use super::identity::Campaign;
use super::plan::Shard;
use anyhow::Context;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What a shard is and holds; every field but its own (index, range, rows, checksum) must
/// agree across the shards of one campaign.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    #[serde(flatten)]
    pub campaign: Campaign,
    /// The config's text, so that `merge` needs nothing but the shard directories.
    pub config: String,
    /// The file the config was read from (its stem names the campaign when `campaign.name` is
    /// absent).
    pub config_file: String,
    pub shard: Shard,
    /// This shard's trials at every point: `first..end`.
    pub first: u32,
    pub end: u32,
    /// Rows of its table: trials × points × controllers.
    pub rows: u64,
    /// SHA-256 of the table file, hex.
    pub table_sha256: String,
    /// `[rare]`: the estimates of this shard's (point, law) pairs.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rare: Vec<super::rare::Entry>,
}

/// The manifest of the shard in `dir`.
pub fn manifest(dir: &Path) -> anyhow::Result<Manifest> {
    let path = dir.join(MANIFEST);
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "{}: no {MANIFEST}: not a shard directory, or its shard did not finish",
            dir.display()
        )
    })?;
    let m: Manifest = serde_json::from_str(&text)
        .with_context(|| format!("{} is not a shard manifest", path.display()))?;
    // As `--shard I/N` parses it: an edited manifest must not divide by zero later on.
    let (index, count) = (m.shard.index, m.shard.count);
    anyhow::ensure!(
        count >= 1 && index < count,
        "{}: shard {index}/{count} is not a shard (0 <= I < N)",
        path.display()
    );
    Ok(m)
}
