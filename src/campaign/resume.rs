//! Resuming a killed run. A run writes its table as part files, one per row group of the final
//! table (the grid of `campaign.row_group_trials`, per point), into `DIR/progress/`, and after
//! each part appends a line with the part's checksum to `progress/parts.log`. When every part
//! is written, the table is assembled from the parts (their encoded row groups copied as they
//! are, so the bytes are those an uninterrupted run writes), its checksum logged, and the parts
//! removed; `progress/` goes when the report is complete.
//!
//! `run --resume` reads `progress/`: it refuses a directory that holds another campaign, or a
//! part whose checksum is not the one logged, before it changes anything; otherwise it goes on
//! from the first part not logged (or, with the table assembled, from the report's stages).
//!
//! Why a log and not a manifest rewritten after each part: a campaign of 36 points × 10^7 trials
//! has thousands of parts, and rewriting the whole list after each is quadratic. Appending one
//! line, synced, is as safe: a line is only appended after its part file is synced and renamed
//! into place, and a torn last line (a kill mid-append) is ignored, so that part is written
//! again.

use super::hash::sha256_of;
use super::identity::Campaign;
use super::plan::{Overrides, Plan, Shard};
use crate::config::LoadedConfig;
use crate::engine::Engine;
use crate::output::{at_path, temp_path};
use crate::table::parquet::{ParquetSink, ParquetSource};
use crate::table::{self, Block, Format, Grid, Identity, Schema, Sink};
use anyhow::{Context, anyhow, bail};
use serde::{Deserialize, Serialize};
use std::fs::File;
use std::io::Write;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// The directory of a run in progress, inside its report directory.
pub const PROGRESS: &str = "progress";
/// What the run is (written once, before any part).
const CAMPAIGN: &str = "campaign.json";
/// One line per part written, then one for the assembled table.
const LOG: &str = "parts.log";

/// `progress/campaign.json`: the campaign and the shard the parts belong to.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Progress {
    #[serde(flatten)]
    pub campaign: Campaign,
    pub shard: Option<Shard>,
    /// Parts in all: row groups of the final table.
    pub parts: usize,
}

/// A line of `progress/parts.log`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Entry {
    /// A part file, in place and synced: trials `first..first + len` of `point`.
    Part {
        point: u32,
        first: u32,
        len: u32,
        sha256: String,
    },
    /// The table, assembled from every part and renamed into place.
    Table { file: String, sha256: String },
}

/// Where a run stands, from its `progress/` (checked against its checksums).
#[derive(Debug, Default)]
pub struct State {
    /// Parts complete, in order.
    pub parts: usize,
    /// The assembled table is in place.
    pub table: bool,
    /// The log's text when it was read (to see that nothing wrote it since).
    log: String,
}

/// The run's parts, in order: (point, trials) for each row group of the final table.
pub fn cells(plan: &Plan) -> Vec<(u32, Range<u32>)> {
    (0..plan.points.len() as u32)
        .flat_map(|p| {
            table::grid_cells(plan.trial_range(), plan.row_group_trials)
                .into_iter()
                .map(move |r| (p, r))
        })
        .collect()
}

fn part_name(point: u32, first: u32) -> String {
    format!("p{point:06}-t{first:010}.parquet")
}

/// A run's progress directory.
pub fn progress_dir(dir: &Path) -> PathBuf {
    dir.join(PROGRESS)
}

/// Reads and checks `dir`'s progress: `None` when there is none. An error (another campaign, a
/// part missing or changed, a log out of order) changes nothing.
pub fn load(dir: &Path, expected: &Progress, plan: &Plan) -> anyhow::Result<Option<State>> {
    let progress = progress_dir(dir);
    let campaign_path = progress.join(CAMPAIGN);
    let text = match std::fs::read_to_string(&campaign_path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(at_path("read", &campaign_path, e).into()),
    };
    let found: Progress = serde_json::from_str(&text)
        .with_context(|| format!("{} is not a laservs progress file", campaign_path.display()))?;
    let mut differ = expected.campaign.differences(&found.campaign);
    if found.shard != expected.shard {
        differ.push("shard");
    }
    if !differ.is_empty() {
        bail!(
            "{} holds another campaign's run (its {} differ): nothing was changed; run without --resume to start it over, or choose another --out",
            dir.display(),
            differ.join(", ")
        );
    }
    let log_path = progress.join(LOG);
    let log = match std::fs::read_to_string(&log_path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
        Err(e) => return Err(at_path("read", &log_path, e).into()),
    };
    let expected_cells = cells(plan);
    let mut state = State::default();
    // The parts' files and checksums, checked once the whole log is read (an assembled table
    // replaces them).
    let mut parts: Vec<(PathBuf, String)> = Vec::new();
    let lines: Vec<&str> = log.split_inclusive('\n').collect();
    for (i, line) in lines.iter().enumerate() {
        let last = i + 1 == lines.len();
        let entry = match serde_json::from_str::<Entry>(line.trim_end()) {
            Ok(e) if line.ends_with('\n') => e,
            // A kill while the last line was appended: that part is written again.
            _ if last => break,
            Ok(_) => unreachable!("only the last piece lacks a newline"),
            Err(e) => bail!("{}, line {}: {e}", log_path.display(), i + 1),
        };
        let bad = |why: String| anyhow!("{}, line {}: {why}", log_path.display(), i + 1);
        match entry {
            Entry::Part {
                point,
                first,
                len,
                sha256,
            } => {
                let (p, r) = expected_cells
                    .get(parts.len())
                    .ok_or_else(|| bad("more parts than the run has".into()))?;
                if state.table || (point, first, first + len) != (*p, r.start, r.end) {
                    return Err(bad(format!(
                        "part at point {point}, trials {first}..{} where point {p}, trials {r:?} belongs",
                        first + len
                    )));
                }
                parts.push((progress.join(part_name(point, first)), sha256));
            }
            Entry::Table { file, sha256 } => {
                if parts.len() != expected_cells.len() || file != plan.table.file() {
                    return Err(bad(format!("the table {file} before its parts")));
                }
                let path = dir.join(&file);
                if sha256_of(&path)? != sha256 {
                    bail!(
                        "{}: its checksum is not the one {} records: nothing was changed; run without --resume to start over",
                        path.display(),
                        log_path.display()
                    );
                }
                state.table = true;
            }
        }
    }
    state.parts = parts.len();
    if !state.table {
        // Every logged part is in place, as it was written.
        for (path, sha256) in &parts {
            if sha256_of(path).ok().as_deref() != Some(sha256) {
                bail!(
                    "{}: missing, or its checksum is not the one {} records: nothing was changed; run without --resume to start over",
                    path.display(),
                    log_path.display()
                );
            }
        }
    }
    state.log = log;
    Ok(Some(state))
}

/// How many of its parts the run in `dir` has written, and of how many (`None` when `dir`
/// holds no run in progress); read without checking checksums, for `status`.
pub fn parts_done(dir: &Path) -> Option<(usize, usize)> {
    let p = progress_dir(dir);
    let progress: Progress =
        serde_json::from_str(&std::fs::read_to_string(p.join(CAMPAIGN)).ok()?).ok()?;
    let log = std::fs::read_to_string(p.join(LOG)).unwrap_or_default();
    let parts = log
        .split_inclusive('\n')
        .filter(|l| {
            l.ends_with('\n')
                && matches!(serde_json::from_str(l.trim_end()), Ok(Entry::Part { .. }))
        })
        .count();
    Some((parts, progress.parts))
}

/// Whether `dir`'s log is still the one `state` was read from (no other run wrote it since).
pub fn unchanged(dir: &Path, state: &State) -> bool {
    std::fs::read_to_string(progress_dir(dir).join(LOG)).unwrap_or_default() == state.log
}

/// Starts `dir`'s progress afresh: whatever an earlier run left is removed, and the run's
/// campaign written.
pub fn start(dir: &Path, progress: &Progress) -> anyhow::Result<()> {
    remove(dir)?;
    let p = progress_dir(dir);
    std::fs::create_dir_all(&p).map_err(|e| at_path("create", &p, e))?;
    crate::output::write_atomic(
        &p.join(CAMPAIGN),
        serde_json::to_string_pretty(progress)?.as_bytes(),
    )?;
    Ok(())
}

/// Removes `dir`'s progress (the report is complete, or a run starts over).
pub fn remove(dir: &Path) -> anyhow::Result<()> {
    let p = progress_dir(dir);
    match std::fs::remove_dir_all(&p) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            Err(at_path("remove the stale", &p, e).into())
        }
        _ => Ok(()),
    }
}

/// Removes the temporaries a killed run left in `dir`'s progress.
pub fn remove_temporaries(dir: &Path) -> anyhow::Result<()> {
    let p = progress_dir(dir);
    if p.is_dir() {
        crate::output::remove_temporaries(&p, "--out")?;
    }
    Ok(())
}

/// Appends `entry` to the log, synced.
fn append(dir: &Path, entry: &Entry) -> anyhow::Result<()> {
    let path = progress_dir(dir).join(LOG);
    let mut log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .map_err(|e| at_path("write", &path, e))?;
    let mut line = serde_json::to_string(entry)?;
    line.push('\n');
    log.write_all(line.as_bytes())
        .and_then(|()| log.sync_data())
        .map_err(|e| at_path("write", &path, e))?;
    Ok(())
}

/// The sink of a resumable run: each row group of the final table written as a part file of
/// its own, synced and renamed into place, then logged.
pub struct PartsSink {
    dir: PathBuf,
    schema: Schema,
    identity: Identity,
    grid: Grid,
    /// Parts complete so far (those of earlier runs included).
    parts: usize,
}

impl PartsSink {
    /// A sink for `dir`'s parts after the first `done`.
    pub fn new(dir: &Path, plan: &Plan, schema: &Schema, identity: &Identity, done: usize) -> Self {
        PartsSink {
            dir: dir.to_path_buf(),
            schema: schema.clone(),
            identity: identity.clone(),
            grid: Grid::new(plan.row_group_trials),
            parts: done,
        }
    }

    fn write_part(&mut self, b: Block) -> anyhow::Result<()> {
        let path = progress_dir(&self.dir).join(part_name(b.point, b.first));
        let tmp = temp_path(&path, "tmp")?;
        let written = (|| -> anyhow::Result<()> {
            let file = std::fs::File::create(&tmp).map_err(|e| at_path("write", &path, e))?;
            let mut sink = ParquetSink::with_row_groups(
                file,
                &self.schema,
                &self.identity,
                self.grid.trials(),
            )?;
            sink.write(&b)?;
            Box::new(sink).finish()?;
            std::fs::rename(&tmp, &path)?;
            Ok(())
        })()
        .with_context(|| format!("cannot write {}", path.display()));
        if written.is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
        written?;
        append(
            &self.dir,
            &Entry::Part {
                point: b.point,
                first: b.first,
                len: b.len as u32,
                sha256: sha256_of(&path)?,
            },
        )?;
        self.parts += 1;
        crate::output::fault(&format!("part:{}", self.parts));
        Ok(())
    }
}

impl Sink for PartsSink {
    fn write(&mut self, block: &Block) -> anyhow::Result<()> {
        let trials = self.grid.trials();
        let mut grid = std::mem::replace(&mut self.grid, Grid::new(trials));
        let schema = self.schema.clone();
        let written = grid.push(&schema, block, &mut |g| self.write_part(g));
        self.grid = grid;
        written
    }

    fn finish(mut self: Box<Self>) -> anyhow::Result<()> {
        if let Some(b) = self.grid.take() {
            self.write_part(b)?;
        }
        Ok(())
    }
}

/// Joins the parts into the table at `table_path`. A Parquet table comes back written but not
/// yet durable, at a temporary path ([`Pending`]): the statistics read it while
/// [`Pending::complete`] syncs it, renames it into place, logs it and removes the parts. A CSV
/// table is complete on return.
pub fn assemble(
    dir: &Path,
    plan: &Plan,
    schema: &Schema,
    identity: &Identity,
    table_path: &Path,
) -> anyhow::Result<Option<Pending>> {
    let progress = progress_dir(dir);
    let tmp = temp_path(table_path, "tmp")?;
    let parts: Vec<PathBuf> = cells(plan)
        .iter()
        .map(|(p, r)| progress.join(part_name(*p, r.start)))
        .collect();
    let written = (|| -> anyhow::Result<Option<File>> {
        let file = std::fs::File::create(&tmp).map_err(|e| at_path("write", table_path, e))?;
        match plan.table {
            // Each part is one row group of the table: copied, encoded bytes and all.
            Format::Parquet => {
                let mut sink =
                    ParquetSink::with_row_groups(file, schema, identity, plan.row_group_trials)?;
                for part in &parts {
                    sink.copy_group(&ParquetSource::open(part)?, 0)?;
                }
                Ok(Some(sink.close()?))
            }
            Format::Csv => {
                let mut sink = super::sink::sink(plan, file, schema, identity)?;
                for part in &parts {
                    let mut source = ParquetSource::open(part)?;
                    let want = table::Want::all(schema);
                    sink.write(&source.read_group(0, &want)?)?;
                }
                sink.finish()?;
                Ok(None)
            }
        }
    })();
    let place = Placement {
        dir: dir.to_path_buf(),
        format: plan.table,
        tmp,
        table_path: table_path.to_path_buf(),
        parts,
    };
    match written {
        Err(e) => {
            let _ = std::fs::remove_file(&place.tmp);
            Err(anyhow!("cannot write {}: {e:#}", table_path.display()))
        }
        Ok(Some(file)) => Ok(Some(Pending { place, file })),
        Ok(None) => {
            place.finish(None)?;
            Ok(None)
        }
    }
}

/// A table written in full at a temporary path, not yet synced nor in place.
pub struct Pending {
    place: Placement,
    file: File,
}

/// Where an assembled table goes, and what is left behind once it is there.
struct Placement {
    dir: PathBuf,
    format: Format,
    tmp: PathBuf,
    table_path: PathBuf,
    parts: Vec<PathBuf>,
}

impl Placement {
    /// Syncs `file` (where given), renames the table into place, logs it with its checksum
    /// and removes the parts.
    fn finish(self, file: Option<File>) -> anyhow::Result<()> {
        let table_path = &self.table_path;
        let placed = (|| -> std::io::Result<()> {
            if let Some(f) = file {
                f.sync_all()?;
            }
            std::fs::rename(&self.tmp, table_path)
        })();
        if let Err(e) = placed {
            let _ = std::fs::remove_file(&self.tmp);
            return Err(anyhow!("cannot write {}: {e}", table_path.display()));
        }
        append(
            &self.dir,
            &Entry::Table {
                file: self.format.file().into(),
                sha256: sha256_of(table_path)?,
            },
        )?;
        for part in &self.parts {
            std::fs::remove_file(part).map_err(|e| at_path("remove", part, e))?;
        }
        Ok(())
    }
}

impl Pending {
    /// Where the table can be read while it is made durable.
    pub fn path(&self) -> &Path {
        &self.place.tmp
    }

    /// The table synced, in place and logged, its parts removed.
    pub fn complete(self) -> anyhow::Result<()> {
        self.place.finish(Some(self.file))
    }
}

/// The progress a run of `plan` on `engine` writes.
pub fn progress_of(cfg: &LoadedConfig, plan: &Plan, over: &Overrides, engine: &Engine) -> Progress {
    Progress {
        campaign: Campaign::of(cfg, plan, over, engine),
        shard: plan.shard,
        parts: cells(plan).len(),
    }
}
