//! The trial table, the source of truth of a campaign: one row per (point, trial, controller),
//! in that order, with the trial's draws under their config keys, then its outcome and metrics.
//!
//! Rows travel as columnar [`Block`]s (a range of trials of one point, every controller). A
//! [`Sink`] writes them in a format ([`parquet`] by default, [`csv`] for today's text); a
//! [`Source`] reads a point's columns back for the statistics, the plots and `export`. The
//! columns are defined once, by [`Schema`], from [`Metric`] and the config's draw columns.

pub mod csv;
pub mod parquet;
pub mod spill;

mod a_runs;

pub use crate::config::settings::Format;
use crate::model::{Failure, Law, Metric};
pub use crate::schema::columns::{DrawColumn, DrawKind};
pub use a_runs::ARuns;
use anyhow::Context;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The table of a campaign directory: `trials.parquet` if it is there (a `trials.csv` beside it
/// is then an export of it), else `trials.csv`.
pub fn find(dir: &Path) -> anyhow::Result<(Format, PathBuf)> {
    Format::ALL
        .into_iter()
        .map(|f| (f, dir.join(f.file())))
        .find(|(_, path)| path.is_file())
        .ok_or_else(|| {
            anyhow::anyhow!(
                "{}: no trials.parquet or trials.csv (a campaign writes its table first)",
                dir.display()
            )
        })
}

/// Opens the table of `dir` for reading.
pub fn open(dir: &Path) -> anyhow::Result<Box<dyn Source>> {
    let (format, path) = find(dir)?;
    Ok(match format {
        Format::Parquet => Box::new(parquet::ParquetSource::open(&path)?),
        Format::Csv => Box::new(csv::CsvSource::open(&path)?),
    })
}

/// The columns of a campaign's table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Schema {
    pub draws: Vec<DrawColumn>,
    pub controllers: Vec<Law>,
    pub tracking: bool,
    /// `sensor.stereo_correction = "optimal"`. Absent when false, so that the metadata of a
    /// table without the correction is what it was before the key existed.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub stereo: bool,
    /// `task.target_noise_px` is given (incoherent targets); absent when false, as `stereo`.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub incoherent: bool,
}

/// The leading columns, before the draws.
pub const KEY_COLUMNS: [&str; 3] = ["point", "trial", "controller"];
/// The outcome columns, between the draws and the metrics.
pub const OUTCOME_COLUMNS: [&str; 2] = ["converged", "failure"];

impl Schema {
    /// The metric columns, in order.
    pub fn metrics(&self) -> Vec<Metric> {
        Metric::of_task(self.tracking, self.stereo, self.incoherent).collect()
    }

    /// Every column name, in order.
    pub fn header(&self) -> Vec<String> {
        KEY_COLUMNS
            .iter()
            .map(|s| s.to_string())
            .chain(self.draws.iter().map(|d| d.name.clone()))
            .chain(OUTCOME_COLUMNS.iter().map(|s| s.to_string()))
            .chain(self.metrics().iter().map(|m| m.name().to_string()))
            .collect()
    }

    pub fn draw_index(&self, name: &str) -> Option<usize> {
        self.draws.iter().position(|d| d.name == name)
    }

    pub fn controller_index(&self, name: &str) -> Option<usize> {
        self.controllers.iter().position(|l| l.name() == name)
    }

    /// An empty block for trials `first..first + len` of `point`, with every column requested.
    pub fn block(&self, point: u32, first: u32, len: usize) -> Block {
        Block::empty(self, point, first, len, &Want::all(self))
    }
}

/// The values of one draw column for the trials of a block.
#[derive(Clone, Debug, PartialEq)]
pub enum DrawValues {
    /// `NaN` where the trial did not draw the key (a drawn value is never NaN).
    Number(Vec<f64>),
    /// Codes into `names`; [`NO_NAME`] where the trial did not draw the key.
    Name { codes: Vec<u32>, names: Vec<String> },
}

pub const NO_NAME: u32 = u32::MAX;

impl DrawValues {
    pub fn len(&self) -> usize {
        match self {
            DrawValues::Number(v) => v.len(),
            DrawValues::Name { codes, .. } => codes.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The values as numbers: `NaN` where absent or a name.
    pub fn numbers(&self) -> Vec<f64> {
        match self {
            DrawValues::Number(v) => v.clone(),
            DrawValues::Name { codes, .. } => vec![f64::NAN; codes.len()],
        }
    }

    /// The name of trial `i`, for name columns.
    pub fn name(&self, i: usize) -> Option<&str> {
        match self {
            DrawValues::Number(_) => None,
            DrawValues::Name { codes, names } => names.get(codes[i] as usize).map(String::as_str),
        }
    }

    /// Code of `name`, added to the dictionary if new.
    pub fn code(names: &mut Vec<String>, name: &str) -> u32 {
        match names.iter().position(|n| n == name) {
            Some(i) => i as u32,
            None => {
                names.push(name.to_string());
                (names.len() - 1) as u32
            }
        }
    }
}

/// One controller's outcomes for the trials of a block.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Outcomes {
    pub converged: Vec<bool>,
    pub failure: Vec<Failure>,
    /// Per metric of the schema (in [`Schema::metrics`] order; empty when not requested), per
    /// trial; `NaN` where the metric does not apply.
    pub metrics: Vec<Vec<f64>>,
}

impl Outcomes {
    pub fn metric(&self, schema: &Schema, m: Metric) -> &[f64] {
        let i = schema
            .metrics()
            .iter()
            .position(|x| *x == m)
            .expect("a metric of the schema");
        &self.metrics[i]
    }
}

/// Rows of trials `first..first + len` of one point, for every controller, column by column.
#[derive(Clone, Debug, PartialEq)]
pub struct Block {
    pub point: u32,
    pub first: u32,
    pub len: usize,
    /// Per draw column of the schema (empty when not requested).
    pub draws: Vec<DrawValues>,
    /// Per controller of the schema.
    pub outcomes: Vec<Outcomes>,
}

impl Block {
    pub fn empty(schema: &Schema, point: u32, first: u32, len: usize, want: &Want) -> Block {
        let draws = schema
            .draws
            .iter()
            .enumerate()
            .map(|(i, d)| {
                let n = if want.draws.contains(&i) { len } else { 0 };
                match d.kind {
                    DrawKind::Number | DrawKind::Output => {
                        DrawValues::Number(Vec::with_capacity(n))
                    }
                    DrawKind::Name => DrawValues::Name {
                        codes: Vec::with_capacity(n),
                        names: Vec::new(),
                    },
                }
            })
            .collect();
        let metrics = schema.metrics();
        let outcomes = schema
            .controllers
            .iter()
            .map(|_| Outcomes {
                converged: Vec::with_capacity(if want.outcomes { len } else { 0 }),
                failure: Vec::with_capacity(if want.outcomes { len } else { 0 }),
                metrics: metrics
                    .iter()
                    .map(|m| Vec::with_capacity(if want.metrics.contains(m) { len } else { 0 }))
                    .collect(),
            })
            .collect();
        Block {
            point,
            first,
            len: 0,
            draws,
            outcomes,
        }
    }

    /// Appends `other` (the next trials of the same point, the same columns).
    pub fn append(&mut self, other: Block) {
        debug_assert_eq!(self.point, other.point);
        debug_assert_eq!(self.first as usize + self.len, other.first as usize);
        self.len += other.len;
        for (a, b) in self.draws.iter_mut().zip(other.draws) {
            match (a, b) {
                (DrawValues::Number(a), DrawValues::Number(b)) => a.extend(b),
                (
                    DrawValues::Name { codes, names },
                    DrawValues::Name {
                        codes: c2,
                        names: n2,
                    },
                ) => {
                    let map: Vec<u32> = n2.iter().map(|n| DrawValues::code(names, n)).collect();
                    codes.extend(c2.into_iter().map(|c| {
                        if c == NO_NAME {
                            NO_NAME
                        } else {
                            map[c as usize]
                        }
                    }));
                }
                _ => unreachable!("blocks of one schema"),
            }
        }
        for (a, b) in self.outcomes.iter_mut().zip(other.outcomes) {
            a.converged.extend(b.converged);
            a.failure.extend(b.failure);
            for (x, y) in a.metrics.iter_mut().zip(b.metrics) {
                x.extend(y);
            }
        }
    }

    /// Every `step`-th trial of this block (0, step, 2 step, …) as a block of its own, whose
    /// trial i is this block's trial i · step.
    pub fn every(&self, step: usize) -> Block {
        self.rows(self.first, self.len.div_ceil(step), Rows::Every(step))
    }

    /// Trials `from..to` (indices into this block) as a block of their own.
    pub fn slice(&self, from: usize, to: usize) -> Block {
        self.rows(self.first + from as u32, to - from, Rows::Range(from, to))
    }

    /// The trials `rows` picks, as a block of `len` trials from trial `first`; a column not
    /// requested stays empty.
    fn rows(&self, first: u32, len: usize, rows: Rows) -> Block {
        Block {
            point: self.point,
            first,
            len,
            draws: self
                .draws
                .iter()
                .map(|d| match d {
                    DrawValues::Number(v) => DrawValues::Number(rows.pick(v)),
                    DrawValues::Name { codes, names } => DrawValues::Name {
                        codes: rows.pick(codes),
                        names: names.clone(),
                    },
                })
                .collect(),
            outcomes: self
                .outcomes
                .iter()
                .map(|o| Outcomes {
                    converged: rows.pick(&o.converged),
                    failure: rows.pick(&o.failure),
                    metrics: o.metrics.iter().map(|m| rows.pick(m)).collect(),
                })
                .collect(),
        }
    }
}

/// Which trials of a block [`Block::rows`] keeps.
#[derive(Clone, Copy)]
enum Rows {
    Range(usize, usize),
    Every(usize),
}

impl Rows {
    /// The kept values of a column (an empty column, not requested, stays empty).
    fn pick<T: Copy>(self, v: &[T]) -> Vec<T> {
        if v.is_empty() {
            return Vec::new();
        }
        match self {
            Rows::Range(from, to) => v[from..to].to_vec(),
            Rows::Every(step) => v.iter().step_by(step).copied().collect(),
        }
    }
}

/// The columns a reader is asked for.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Want {
    /// Indices of draw columns.
    pub draws: Vec<usize>,
    /// `converged` and `failure` of every controller.
    pub outcomes: bool,
    /// These metrics of every controller.
    pub metrics: Vec<Metric>,
}

impl Want {
    pub fn all(schema: &Schema) -> Want {
        Want {
            draws: (0..schema.draws.len()).collect(),
            outcomes: true,
            metrics: schema.metrics(),
        }
    }
}

/// Cuts a stream of blocks (in (point, trial) order) into row groups that lie on a grid of
/// `trials` in the trial index and never span points. The groups depend only on the trial
/// index, not on how the stream was cut into blocks: a shard's table (which starts past 0), or
/// a resumed run's, cuts its groups where the whole campaign's table does, so whole groups can
/// be copied from one table into another as they are.
pub struct Grid {
    trials: usize,
    pending: Option<Block>,
}

impl Grid {
    pub fn new(trials: usize) -> Grid {
        assert!(trials > 0, "a row group holds at least one trial");
        Grid {
            trials,
            pending: None,
        }
    }

    /// Trials per group.
    pub fn trials(&self) -> usize {
        self.trials
    }

    /// Takes `block`, calling `flush` with every group it completes.
    pub fn push(
        &mut self,
        schema: &Schema,
        block: &Block,
        flush: &mut dyn FnMut(Block) -> anyhow::Result<()>,
    ) -> anyhow::Result<()> {
        let mut block = block.clone();
        loop {
            let mut pending = match self.pending.take() {
                Some(p) if p.point == block.point => p,
                Some(p) => {
                    flush(p)?;
                    schema.block(block.point, block.first, 0)
                }
                None => schema.block(block.point, block.first, 0),
            };
            let next = pending.first as usize + pending.len;
            let room = self.trials - next % self.trials;
            if block.len < room {
                if pending.len == 0 {
                    pending = block;
                } else {
                    pending.append(block);
                }
                self.pending = Some(pending);
                return Ok(());
            }
            let head = block.slice(0, room);
            let rest = block.slice(room, block.len);
            if pending.len == 0 {
                pending = head;
            } else {
                pending.append(head);
            }
            flush(pending)?;
            if rest.len == 0 {
                return Ok(());
            }
            block = rest;
        }
    }

    /// The rows still waiting for their group to fill (a point's or a shard's last group).
    pub fn take(&mut self) -> Option<Block> {
        self.pending.take().filter(|b| b.len > 0)
    }
}

/// The groups of `grid_trials` that trials `range` of one point fall into, in order: the
/// cells a table of those trials is cut into.
pub fn grid_cells(range: std::ops::Range<u32>, grid_trials: usize) -> Vec<std::ops::Range<u32>> {
    let mut cells = Vec::new();
    let mut at = range.start;
    while at < range.end {
        let next = ((at as usize / grid_trials + 1) * grid_trials).min(range.end as usize) as u32;
        cells.push(at..next);
        at = next;
    }
    cells
}

/// Where a table is written: whole blocks, in (point, trial) order.
pub trait Sink: Send {
    fn write(&mut self, block: &Block) -> anyhow::Result<()>;
    /// Flushes everything to disk (the caller then renames the file into place).
    fn finish(self: Box<Self>) -> anyhow::Result<()>;
}

/// Identity of a table, stored in its metadata (Parquet) and checked against the summary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Identity {
    pub version: String,
    pub config_hash: String,
    pub seed: u64,
    /// Trials of each point.
    pub trials: u32,
    pub points: u32,
    /// What the campaign tested (`summary.json`'s `conditions`), stored beside the identity
    /// as `laservs.conditions`.
    #[serde(skip)]
    pub conditions: Vec<crate::schema::summary::Condition>,
}

/// A table read back, point by point.
/// `Send`: the statistics read the next column on one core while they work on the last.
pub trait Source: Send {
    fn schema(&self) -> &Schema;
    /// The number of sweep points.
    fn points(&self) -> u32;
    /// The `want`ed columns of every trial of `point`, in trial order.
    fn read(&mut self, point: u32, want: &Want) -> anyhow::Result<Block>;
    /// The point's trials, the `want`ed columns, block by block in trial order: what reads a
    /// point without holding it (`export`, the statistics).
    fn for_each_block(
        &mut self,
        point: u32,
        want: &Want,
        f: &mut dyn FnMut(&Block) -> anyhow::Result<()>,
    ) -> anyhow::Result<()>;
}

/// The schema and column meanings as stored in a table's metadata: name, unit and kind of every
/// column.
pub fn column_meanings(schema: &Schema) -> Vec<serde_json::Value> {
    let mut out = vec![
        serde_json::json!({"name": "point", "meaning": "sweep point index"}),
        serde_json::json!({"name": "trial", "meaning": "trial index within the point"}),
        serde_json::json!({"name": "controller", "meaning": "control law"}),
    ];
    for d in &schema.draws {
        out.push(match crate::schema::columns::diagnostic(&d.name) {
            Some(c) => serde_json::json!({"name": d.name, "unit": c.unit, "meaning": c.meaning}),
            None => serde_json::json!({"name": d.name, "meaning": "value drawn or swept for this trial (config key)"}),
        });
    }
    out.push(
        serde_json::json!({"name": "converged", "meaning": "final image error within tolerance"}),
    );
    out.push(serde_json::json!({"name": "failure", "meaning": "why the trial ended (none when converged)"}));
    for m in schema.metrics() {
        out.push(serde_json::json!({"name": m.name(), "unit": m.unit(), "meaning": m.meaning()}));
    }
    out
}

/// `laservs export DIR --csv`: the table of `dir` written as `trials.csv` text to `out`
/// (through a temporary file and a rename), byte-identical to what `--table csv` writes.
pub fn export_csv(dir: &Path, out: &Path) -> anyhow::Result<()> {
    let mut source = open(dir)?;
    let schema = source.schema().clone();
    let tmp = crate::output::temp_path(out, "tmp")?;
    let result = (|| -> anyhow::Result<()> {
        let file = std::fs::File::create(&tmp)?;
        let mut sink =
            csv::CsvSink::new(std::io::BufWriter::with_capacity(1 << 20, file), &schema)?;
        for p in 0..source.points() {
            source.for_each_block(p, &Want::all(&schema), &mut |b| sink.write(b))?;
        }
        let file = sink.into_inner().into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        std::fs::rename(&tmp, out)?;
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.with_context(|| format!("cannot write {}", out.display()))
}
