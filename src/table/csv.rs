//! `trials.csv`: the table as text, one row per line, a header first. A number is written in
//! Rust's shortest round-trip form (so reading it back gives the same `f64`), an absent value
//! as an empty cell, `converged` as `true`/`false`.

use super::{Block, DrawKind, DrawValues, NO_NAME, Outcomes, Schema, Sink, Source, Want};
use crate::model::{Failure, Law};
use anyhow::{Context, anyhow};
use std::io::Write;
use std::path::Path;

pub struct CsvSink<W: Write + Send> {
    out: W,
    schema: Schema,
    /// One row's text, reused.
    line: Vec<u8>,
    /// The draw cells of one trial, reused: they repeat on every controller's row.
    draws: Vec<u8>,
}

impl<W: Write + Send> CsvSink<W> {
    pub fn new(mut out: W, schema: &Schema) -> anyhow::Result<Self> {
        let mut line = Vec::new();
        for (i, name) in schema.header().iter().enumerate() {
            if i > 0 {
                line.push(b',');
            }
            quoted(&mut line, name);
        }
        line.push(b'\n');
        out.write_all(&line)?;
        Ok(Self {
            out,
            schema: schema.clone(),
            line: Vec::with_capacity(512),
            draws: Vec::with_capacity(256),
        })
    }

    pub fn into_inner(self) -> W {
        self.out
    }
}

/// A cell as the `csv` crate writes it: quoted only when it holds a comma, a quote or a line
/// break (none of laservs' names or numbers do, but a config key could in principle).
fn quoted(line: &mut Vec<u8>, s: &str) {
    if s.bytes().any(|b| matches!(b, b',' | b'"' | b'\n' | b'\r')) {
        line.push(b'"');
        line.extend(s.replace('"', "\"\"").bytes());
        line.push(b'"');
    } else {
        line.extend(s.bytes());
    }
}

fn number(line: &mut Vec<u8>, v: f64) {
    if !v.is_nan() {
        // `{v}` is Rust's shortest representation that parses back to the same f64.
        let _ = write!(line, "{v}");
    }
}

impl<W: Write + Send> Sink for CsvSink<W> {
    fn write(&mut self, block: &Block) -> anyhow::Result<()> {
        let metrics = self.schema.metrics().len();
        for i in 0..block.len {
            self.draws.clear();
            for d in &block.draws {
                self.draws.push(b',');
                match d {
                    DrawValues::Number(v) => number(&mut self.draws, v[i]),
                    DrawValues::Name { .. } => {
                        if let Some(name) = d.name(i) {
                            quoted(&mut self.draws, name);
                        }
                    }
                }
            }
            let trial = block.first as usize + i;
            for (law, o) in self.schema.controllers.iter().zip(&block.outcomes) {
                self.line.clear();
                let _ = write!(self.line, "{},{trial},{}", block.point, law.name());
                self.line.extend_from_slice(&self.draws);
                let _ = write!(self.line, ",{},{}", o.converged[i], o.failure[i].name());
                for m in &o.metrics[..metrics] {
                    self.line.push(b',');
                    number(&mut self.line, m[i]);
                }
                self.line.push(b'\n');
                self.out.write_all(&self.line)?;
            }
        }
        Ok(())
    }

    fn finish(mut self: Box<Self>) -> anyhow::Result<()> {
        self.out.flush()?;
        Ok(())
    }
}

/// A CSV table read back. The text is parsed once, on open, into one block per point: the CSV
/// table is the compatibility format, and unlike Parquet it is held whole in memory.
pub struct CsvSource {
    schema: Schema,
    points: Vec<Block>,
}

impl CsvSource {
    pub fn open(path: &Path) -> anyhow::Result<Self> {
        let mut reader = ::csv::Reader::from_path(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let header: Vec<String> = reader.headers()?.iter().map(str::to_string).collect();
        let mut schema = schema_of_header(&header).with_context(|| path.display().to_string())?;
        schema.controllers = controllers_of(path)?;
        let metrics = schema.metrics();
        let n_draws = schema.draws.len();
        let n_laws = schema.controllers.len();
        let mut points: Vec<Block> = Vec::new();
        let mut record = ::csv::StringRecord::new();
        let mut row = 0usize;
        while reader.read_record(&mut record)? {
            row += 1;
            let at = || format!("{}: row {}", path.display(), row + 1);
            if record.len() != header.len() {
                return Err(anyhow!(
                    "{}: {} cells, {} expected",
                    at(),
                    record.len(),
                    header.len()
                ));
            }
            let point: u32 = record[0].parse().with_context(at)?;
            let trial: u32 = record[1].parse().with_context(at)?;
            let c = (row - 1) % n_laws;
            if record[2] != *schema.controllers[c].name() {
                return Err(anyhow!(
                    "{}: controller `{}` where `{}` belongs (rows go point, trial, controller)",
                    at(),
                    &record[2],
                    schema.controllers[c].name()
                ));
            }
            if c == 0 {
                let continues = points
                    .last()
                    .is_some_and(|b| b.point == point && b.first + b.len as u32 == trial);
                if !continues {
                    // A point may start past trial 0 (a shard's table); then its trials follow
                    // one another.
                    if point as usize != points.len() {
                        return Err(anyhow!(
                            "{}: point {point} trial {trial} out of order (rows go point, trial, controller)",
                            at()
                        ));
                    }
                    points.push(schema.block(point, trial, 0));
                }
                let b = points.last_mut().expect("pushed");
                b.len += 1;
                for (d, cell) in b.draws.iter_mut().zip(record.iter().skip(3).take(n_draws)) {
                    match d {
                        DrawValues::Number(v) => v.push(if cell.is_empty() {
                            f64::NAN
                        } else {
                            cell.parse().with_context(at)?
                        }),
                        DrawValues::Name { codes, names } => codes.push(if cell.is_empty() {
                            NO_NAME
                        } else {
                            DrawValues::code(names, cell)
                        }),
                    }
                }
            } else {
                let b = points.last().expect("a row of controller 0 came first");
                if b.point != point || b.first + b.len as u32 != trial + 1 {
                    return Err(anyhow!(
                        "{}: trial {trial} of point {point} out of order",
                        at()
                    ));
                }
            }
            let b = points.last_mut().expect("pushed");
            let o: &mut Outcomes = &mut b.outcomes[c];
            let base = 3 + n_draws;
            o.converged.push(match &record[base] {
                "true" => true,
                "false" => false,
                other => return Err(anyhow!("{}: converged `{other}`", at())),
            });
            let failure = Failure::ALL
                .into_iter()
                .find(|f| f.name() == &record[base + 1])
                .ok_or_else(|| anyhow!("{}: failure `{}`", at(), &record[base + 1]))?;
            o.failure.push(failure);
            for (k, column) in o.metrics.iter_mut().enumerate().take(metrics.len()) {
                let cell = &record[base + 2 + k];
                column.push(if cell.is_empty() {
                    f64::NAN
                } else {
                    cell.parse().with_context(at)?
                });
            }
        }
        if !row.is_multiple_of(n_laws) {
            return Err(anyhow!(
                "{}: the last trial lacks some controllers' rows",
                path.display()
            ));
        }
        Ok(Self { schema, points })
    }
}

/// The schema of a header: draws between `controller` and `converged`, the metric columns
/// after `failure`. The controllers come from the rows (see [`CsvSource::open`]).
fn schema_of_header(header: &[String]) -> anyhow::Result<Schema> {
    let pos = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| anyhow!("no `{name}` column"))
    };
    if header.len() < 5 || header[..3] != super::KEY_COLUMNS.map(String::from) {
        return Err(anyhow!("not a laservs trial table (header {header:?})"));
    }
    let converged = pos("converged")?;
    let draws = header[3..converged]
        .iter()
        .map(|name| super::DrawColumn {
            name: name.clone(),
            kind: if name == "surface.kind" {
                DrawKind::Name
            } else if crate::schema::columns::diagnostic(name).is_some() {
                DrawKind::Output
            } else {
                DrawKind::Number
            },
        })
        .collect();
    let tracking = header.iter().any(|h| h == "tracking_rms_px");
    let stereo = header.iter().any(|h| h == "stereo_degenerate_steps");
    let incoherent = header.iter().any(|h| h == "fixed_point_error_px");
    Ok(Schema {
        draws,
        controllers: Vec::new(),
        tracking,
        stereo,
        incoherent,
    })
}

/// The controllers of a CSV table: the `controller` cells of its first trial.
fn controllers_of(path: &Path) -> anyhow::Result<Vec<Law>> {
    let mut reader = ::csv::Reader::from_path(path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let mut laws = Vec::new();
    for record in reader.records() {
        let record = record?;
        if &record[0] != "0" || &record[1] != "0" {
            break;
        }
        let law = Law::ALL
            .into_iter()
            .find(|l| l.name() == &record[2])
            .ok_or_else(|| anyhow!("{}: controller `{}`", path.display(), &record[2]))?;
        laws.push(law);
    }
    if laws.is_empty() {
        return Err(anyhow!("{}: no rows", path.display()));
    }
    Ok(laws)
}

impl Source for CsvSource {
    fn schema(&self) -> &Schema {
        &self.schema
    }

    fn points(&self) -> u32 {
        self.points.len() as u32
    }

    fn read(&mut self, point: u32, want: &Want) -> anyhow::Result<Block> {
        let _ = want;
        self.points
            .get(point as usize)
            .cloned()
            .ok_or_else(|| anyhow!("the table has no point {point}"))
    }

    fn for_each_block(
        &mut self,
        point: u32,
        _want: &Want,
        f: &mut dyn FnMut(&Block) -> anyhow::Result<()>,
    ) -> anyhow::Result<()> {
        // The text table is held whole: every column is there.
        let block = self
            .points
            .get(point as usize)
            .ok_or_else(|| anyhow!("the table has no point {point}"))?;
        f(block)
    }
}
