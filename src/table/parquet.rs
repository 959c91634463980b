//! `trials.parquet`: the table as typed columns, zstd-compressed.
//!
//! - `point`, `trial`: unsigned 32-bit integers; `controller`, `failure` and name draws:
//!   dictionary-encoded strings; `converged`: boolean; draws and metrics: nullable doubles
//!   (null where a trial did not draw the key or a metric does not apply).
//! - Rows in (point, trial, controller) order. A row group holds [`ROW_GROUP_TRIALS`] trials of
//!   one point (fewer at a point's end), whatever the device batch, thread count or block size,
//!   so the file's bytes depend only on the config and seed.
//! - The file's key-value metadata: `laservs.identity` (version, config hash, seed, trials,
//!   points), `laservs.schema` (draw columns, controllers, task), `laservs.columns` (name, unit
//!   and meaning of every column), `laservs.conditions` (what the campaign tested, as
//!   `summary.json`'s `conditions`) and `laservs.row_groups` (point, first trial and trials of
//!   each row group), all JSON.

use super::{
    Block, DrawKind, DrawValues, Grid, Identity, NO_NAME, Schema, Sink, Source, Want,
    column_meanings,
};
use crate::model::{Failure, Metric};
use anyhow::{Context, anyhow};
use bytes::Bytes;
use parquet::basic::{Compression, Encoding, LogicalType, Repetition, Type as Physical, ZstdLevel};
use parquet::column::reader::get_typed_column_reader;
use parquet::data_type::{BoolType, ByteArray, ByteArrayType, DoubleType, Int32Type};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::{EnabledStatistics, WriterProperties, WriterVersion};
use parquet::file::reader::{FileReader, RowGroupReader};
use parquet::file::serialized_reader::SerializedFileReader;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::{ColumnPath, Type};
use std::fs::File;
use std::io::Write;
use std::path::Path;
use std::sync::Arc;

/// Trials per row group (times the controllers in rows).
pub const ROW_GROUP_TRIALS: usize = 1 << 16;

const IDENTITY: &str = "laservs.identity";
const CONDITIONS: &str = "laservs.conditions";
const SCHEMA: &str = "laservs.schema";
const COLUMNS: &str = "laservs.columns";
const ROW_GROUPS: &str = "laservs.row_groups";

fn parquet_schema(schema: &Schema) -> anyhow::Result<Type> {
    let string = |name: &str, repetition| {
        Type::primitive_type_builder(name, Physical::BYTE_ARRAY)
            .with_repetition(repetition)
            .with_logical_type(Some(LogicalType::String))
            .build()
    };
    let u32_column = |name: &str| {
        Type::primitive_type_builder(name, Physical::INT32)
            .with_repetition(Repetition::REQUIRED)
            .with_logical_type(Some(LogicalType::integer(32, false)))
            .build()
    };
    let double = |name: &str| {
        Type::primitive_type_builder(name, Physical::DOUBLE)
            .with_repetition(Repetition::OPTIONAL)
            .build()
    };
    let mut fields = vec![
        u32_column("point")?,
        u32_column("trial")?,
        string("controller", Repetition::REQUIRED)?,
    ];
    for d in &schema.draws {
        fields.push(match d.kind {
            DrawKind::Number | DrawKind::Output => double(&d.name)?,
            DrawKind::Name => string(&d.name, Repetition::OPTIONAL)?,
        });
    }
    fields.push(
        Type::primitive_type_builder("converged", Physical::BOOLEAN)
            .with_repetition(Repetition::REQUIRED)
            .build()?,
    );
    fields.push(string("failure", Repetition::REQUIRED)?);
    for m in schema.metrics() {
        fields.push(double(m.name())?);
    }
    Ok(Type::group_type_builder("trials")
        .with_fields(fields.into_iter().map(Arc::new).collect())
        .build()?)
}

/// Whether a metric takes few distinct values (multiples of `dt`), so a dictionary pays.
fn discrete(m: Metric) -> bool {
    matches!(m, Metric::SettleTimeS | Metric::T90S | Metric::Rate)
}

fn properties(
    schema: &Schema,
    identity: &Identity,
    kv: Vec<KeyValue>,
) -> anyhow::Result<WriterProperties> {
    let col = |name: &str| ColumnPath::new(vec![name.to_string()]);
    let mut p = WriterProperties::builder()
        .set_writer_version(WriterVersion::PARQUET_1_0)
        .set_compression(Compression::ZSTD(ZstdLevel::try_new(3)?))
        // A row group is written in one go; no row count splits it.
        .set_max_row_group_row_count(None)
        .set_max_row_group_bytes(None)
        .set_key_value_metadata(Some(kv))
        .set_statistics_enabled(EnabledStatistics::Chunk)
        .set_created_by(format!("laservs {}", identity.version))
        .set_dictionary_enabled(false)
        .set_column_dictionary_enabled(col("point"), true)
        .set_column_dictionary_enabled(col("controller"), true)
        .set_column_dictionary_enabled(col("failure"), true)
        .set_column_encoding(col("trial"), Encoding::DELTA_BINARY_PACKED);
    for d in &schema.draws {
        p = match d.kind {
            DrawKind::Name => p.set_column_dictionary_enabled(col(&d.name), true),
            // Byte-stream split puts the exponent bytes of neighbouring values side by side,
            // which zstd compresses; repeats (every controller's row) compress either way.
            DrawKind::Number | DrawKind::Output => {
                p.set_column_encoding(col(&d.name), Encoding::BYTE_STREAM_SPLIT)
            }
        };
    }
    for m in schema.metrics() {
        p = if discrete(m) {
            p.set_column_dictionary_enabled(col(m.name()), true)
        } else {
            p.set_column_encoding(col(m.name()), Encoding::BYTE_STREAM_SPLIT)
        };
    }
    Ok(p.build())
}

pub struct ParquetSink {
    writer: SerializedFileWriter<File>,
    schema: Schema,
    /// Rows waiting for their row group to fill.
    grid: Grid,
    row_groups: Vec<[u32; 3]>,
}

impl ParquetSink {
    pub fn create(file: File, schema: &Schema, identity: &Identity) -> anyhow::Result<Self> {
        Self::with_row_groups(file, schema, identity, ROW_GROUP_TRIALS)
    }

    /// A sink with `group_trials` trials per row group (tests use small groups).
    pub fn with_row_groups(
        file: File,
        schema: &Schema,
        identity: &Identity,
        group_trials: usize,
    ) -> anyhow::Result<Self> {
        assert!(group_trials > 0, "a row group holds at least one trial");
        let kv = vec![
            KeyValue::new(IDENTITY.into(), serde_json::to_string(identity)?),
            KeyValue::new(SCHEMA.into(), serde_json::to_string(schema)?),
            KeyValue::new(
                COLUMNS.into(),
                serde_json::to_string(&column_meanings(schema))?,
            ),
            KeyValue::new(
                CONDITIONS.into(),
                serde_json::to_string(&identity.conditions)?,
            ),
        ];
        let props = properties(schema, identity, kv)?;
        let writer =
            SerializedFileWriter::new(file, Arc::new(parquet_schema(schema)?), Arc::new(props))?;
        Ok(Self {
            writer,
            schema: schema.clone(),
            grid: Grid::new(group_trials),
            row_groups: Vec::new(),
        })
    }

    fn flush_group(&mut self, b: &Block) -> anyhow::Result<()> {
        if b.len == 0 {
            return Ok(());
        }
        let nc = self.schema.controllers.len();
        let rows = b.len * nc;
        let mut rg = self.writer.next_row_group()?;
        let mut column = |f: &mut dyn FnMut(
            &mut parquet::file::writer::SerializedColumnWriter<'_>,
        ) -> parquet::errors::Result<()>|
         -> anyhow::Result<()> {
            let mut c = rg
                .next_column()?
                .ok_or_else(|| anyhow!("more columns than the schema"))?;
            f(&mut c)?;
            c.close()?;
            Ok(())
        };
        column(&mut |c| {
            c.typed::<Int32Type>()
                .write_batch(&vec![b.point as i32; rows], None, None)
                .map(drop)
        })?;
        let trials: Vec<i32> = (0..b.len)
            .flat_map(|i| std::iter::repeat_n((b.first as usize + i) as i32, nc))
            .collect();
        column(&mut |c| {
            c.typed::<Int32Type>()
                .write_batch(&trials, None, None)
                .map(drop)
        })?;
        drop(trials);
        let names: Vec<ByteArray> = self
            .schema
            .controllers
            .iter()
            .map(|l| ByteArray::from(Bytes::from_static(l.name().as_bytes())))
            .collect();
        let controllers: Vec<ByteArray> = (0..rows).map(|r| names[r % nc].clone()).collect();
        column(&mut |c| {
            c.typed::<ByteArrayType>()
                .write_batch(&controllers, None, None)
                .map(drop)
        })?;
        drop(controllers);
        for d in &b.draws {
            match d {
                DrawValues::Number(v) => {
                    let defs: Vec<i16> = v
                        .iter()
                        .flat_map(|x| std::iter::repeat_n(i16::from(!x.is_nan()), nc))
                        .collect();
                    let values: Vec<f64> = v
                        .iter()
                        .filter(|x| !x.is_nan())
                        .flat_map(|x| std::iter::repeat_n(*x, nc))
                        .collect();
                    column(&mut |c| {
                        c.typed::<DoubleType>()
                            .write_batch(&values, Some(&defs), None)
                            .map(drop)
                    })?;
                }
                DrawValues::Name { codes, names } => {
                    let defs: Vec<i16> = codes
                        .iter()
                        .flat_map(|x| std::iter::repeat_n(i16::from(*x != NO_NAME), nc))
                        .collect();
                    let dict: Vec<ByteArray> =
                        names.iter().map(|n| ByteArray::from(n.as_str())).collect();
                    let values: Vec<ByteArray> = codes
                        .iter()
                        .filter(|x| **x != NO_NAME)
                        .flat_map(|x| std::iter::repeat_n(dict[*x as usize].clone(), nc))
                        .collect();
                    column(&mut |c| {
                        c.typed::<ByteArrayType>()
                            .write_batch(&values, Some(&defs), None)
                            .map(drop)
                    })?;
                }
            }
        }
        let interleave = |f: &dyn Fn(&super::Outcomes, usize) -> bool| -> Vec<bool> {
            (0..rows).map(|r| f(&b.outcomes[r % nc], r / nc)).collect()
        };
        let converged = interleave(&|o, i| o.converged[i]);
        column(&mut |c| {
            c.typed::<BoolType>()
                .write_batch(&converged, None, None)
                .map(drop)
        })?;
        drop(converged);
        let failure_names: Vec<ByteArray> = Failure::ALL
            .iter()
            .map(|f| ByteArray::from(Bytes::from_static(f.name().as_bytes())))
            .collect();
        let failures: Vec<ByteArray> = (0..rows)
            .map(|r| failure_names[b.outcomes[r % nc].failure[r / nc] as usize].clone())
            .collect();
        column(&mut |c| {
            c.typed::<ByteArrayType>()
                .write_batch(&failures, None, None)
                .map(drop)
        })?;
        drop(failures);
        for k in 0..self.schema.metrics().len() {
            let value = |r: usize| b.outcomes[r % nc].metrics[k][r / nc];
            let defs: Vec<i16> = (0..rows).map(|r| i16::from(!value(r).is_nan())).collect();
            let values: Vec<f64> = (0..rows).map(value).filter(|x| !x.is_nan()).collect();
            column(&mut |c| {
                c.typed::<DoubleType>()
                    .write_batch(&values, Some(&defs), None)
                    .map(drop)
            })?;
        }
        rg.close()?;
        self.row_groups.push([b.point, b.first, b.len as u32]);
        Ok(())
    }
}

impl Sink for ParquetSink {
    fn write(&mut self, block: &Block) -> anyhow::Result<()> {
        let trials = self.grid.trials();
        let mut grid = std::mem::replace(&mut self.grid, Grid::new(trials));
        let schema = self.schema.clone();
        let written = grid.push(&schema, block, &mut |g| self.flush_group(&g));
        self.grid = grid;
        written
    }

    fn finish(self: Box<Self>) -> anyhow::Result<()> {
        self.close()?.sync_all()?;
        Ok(())
    }
}

impl ParquetSink {
    /// Writes the rows pending and the footer, and gives the file back flushed but not synced
    /// ([`Sink::finish`] syncs it).
    pub fn close(mut self) -> anyhow::Result<File> {
        if let Some(p) = self.grid.take() {
            self.flush_group(&p)?;
        }
        let groups = serde_json::to_string(&self.row_groups)?;
        self.writer
            .append_key_value_metadata(KeyValue::new(ROW_GROUPS.into(), groups));
        let mut file = self.writer.into_inner()?;
        file.flush()?;
        Ok(file)
    }

    /// Trials per row group.
    pub fn group_trials(&self) -> usize {
        self.grid.trials()
    }

    /// Copies row group `g` of `source` into this table as it is, its encoded bytes unchanged
    /// (the rows a sink would have encoded to these bytes): for `merge`, whose shards' groups
    /// lie on the same grid. Rows pending are flushed first, as a group of their own.
    pub fn copy_group(&mut self, source: &ParquetSource, g: usize) -> anyhow::Result<()> {
        anyhow::ensure!(
            source.schema == self.schema,
            "a row group of another campaign's table"
        );
        if let Some(p) = self.grid.take() {
            self.flush_group(&p)?;
        }
        let meta = &source.page_index;
        let rg = meta.row_group(g);
        let index = meta.page_index_for_row_group(g);
        let mut out = self.writer.next_row_group()?;
        for (c, column) in rg.columns().iter().enumerate() {
            let close = parquet::column::writer::ColumnCloseResult {
                bytes_written: column.compressed_size() as u64,
                rows_written: rg.num_rows() as u64,
                metadata: column.clone(),
                bloom_filter: None,
                column_index: index.column_index(c).cloned(),
                offset_index: index.offset_index(c).cloned(),
            };
            out.append_column(&source.file, close)?;
        }
        out.close()?;
        self.row_groups.push(source.row_groups[g]);
        Ok(())
    }
}

/// A Parquet table read back: each request reads only the columns it names, row group by row
/// group, so memory is bounded by one point's requested columns.
pub struct ParquetSource {
    reader: SerializedFileReader<File>,
    /// The file again, and its metadata with the page index, for copying row groups as they
    /// are ([`ParquetSink::copy_group`]).
    file: File,
    page_index: parquet::file::metadata::ParquetMetaData,
    schema: Schema,
    pub identity: Identity,
    /// (point, first trial, trials) of each row group.
    pub row_groups: Vec<[u32; 3]>,
    /// Row groups whose key columns (trial, controller) were checked: once is enough.
    checked: Vec<bool>,
}

impl ParquetSource {
    pub fn open(path: &Path) -> anyhow::Result<Self> {
        let file = File::open(path).with_context(|| format!("cannot read {}", path.display()))?;
        let reader = SerializedFileReader::new(file)
            .with_context(|| format!("{} is not a Parquet file", path.display()))?;
        let kv = reader
            .metadata()
            .file_metadata()
            .key_value_metadata()
            .cloned()
            .unwrap_or_default();
        let get = |key: &str| -> anyhow::Result<&str> {
            kv.iter()
                .find(|k| k.key == key)
                .and_then(|k| k.value.as_deref())
                .ok_or_else(|| {
                    anyhow!(
                        "{}: no `{key}` metadata (not a complete laservs table)",
                        path.display()
                    )
                })
        };
        let at = || path.display().to_string();
        let schema: Schema = serde_json::from_str(get(SCHEMA)?).with_context(at)?;
        let identity: Identity = serde_json::from_str(get(IDENTITY)?).with_context(at)?;
        let row_groups: Vec<[u32; 3]> = serde_json::from_str(get(ROW_GROUPS)?).with_context(at)?;
        if row_groups.len() != reader.num_row_groups() {
            return Err(anyhow!(
                "{}: {} row groups, its metadata lists {}",
                path.display(),
                reader.num_row_groups(),
                row_groups.len()
            ));
        }
        let expected = parquet_schema(&schema)?;
        if reader.metadata().file_metadata().schema() != &expected {
            return Err(anyhow!(
                "{}: its columns are not those its laservs.schema describes",
                path.display()
            ));
        }
        let checked = vec![false; row_groups.len()];
        let file = File::open(path).with_context(|| format!("cannot read {}", path.display()))?;
        // Every detail of the metadata, the page encoding statistics in full (not the default
        // mask): a copied row group must be described as its encoder described it.
        let options = parquet::file::metadata::ParquetMetaDataOptions::new()
            .with_encoding_stats_as_mask(false);
        let page_index = parquet::file::metadata::ParquetMetaDataReader::new()
            .with_metadata_options(Some(options))
            .with_page_index_policy(parquet::file::metadata::PageIndexPolicy::Optional)
            .parse_and_finish(&file)
            .with_context(|| format!("{} is not a Parquet file", path.display()))?;
        Ok(Self {
            reader,
            file,
            page_index,
            schema,
            identity,
            row_groups,
            checked,
        })
    }

    /// Row group `g`'s `want`ed columns.
    pub fn read_group(&mut self, g: usize, want: &Want) -> anyhow::Result<Block> {
        let [point, first, len] = self.row_groups[g];
        let len = len as usize;
        let nc = self.schema.controllers.len();
        let rows = len * nc;
        let rg = self.reader.get_row_group(g)?;
        if rg.metadata().num_rows() as usize != rows {
            return Err(anyhow!(
                "row group {g}: {} rows, {rows} expected",
                rg.metadata().num_rows()
            ));
        }
        let mut block = Block::empty(&self.schema, point, first, len, want);
        block.len = len;
        // Rows of one trial are its controllers in order: check the key columns once.
        if !self.checked[g] {
            let trials = read_i32(&*rg, 1, rows)?;
            let controllers = read_bytes(&*rg, 2, rows)?;
            for r in 0..rows {
                let (t, c) = (r / nc, r % nc);
                let law = self.schema.controllers[c].name();
                if trials[r] as usize != first as usize + t
                    || controllers[r].as_ref().map(|b| b.data()) != Some(law.as_bytes())
                {
                    return Err(anyhow!(
                        "row group {g}, row {r}: trial {} of {:?} where trial {} of {law} belongs",
                        trials[r],
                        controllers[r]
                            .as_ref()
                            .map(|b| String::from_utf8_lossy(b.data())),
                        first as usize + t,
                    ));
                }
            }
            self.checked[g] = true;
        }
        let n_draws = self.schema.draws.len();
        for &i in &want.draws {
            let column = 3 + i;
            match &mut block.draws[i] {
                DrawValues::Number(v) => {
                    let all = read_doubles(&*rg, column, rows)?;
                    v.extend(all.iter().step_by(nc));
                }
                DrawValues::Name { codes, names } => {
                    let all = read_strings(&*rg, column, rows)?;
                    codes.extend(all.iter().step_by(nc).map(|s| match s {
                        Some(s) => DrawValues::code(names, s),
                        None => NO_NAME,
                    }));
                }
            }
        }
        let base = 3 + n_draws;
        if want.outcomes {
            let converged = read_bools(&*rg, base, rows)?;
            let failures = read_bytes(&*rg, base + 1, rows)?;
            for r in 0..rows {
                let o = &mut block.outcomes[r % nc];
                o.converged.push(converged[r]);
                let name = failures[r].as_ref().map_or(&[][..], |b| b.data());
                let f = Failure::ALL
                    .into_iter()
                    .find(|f| f.name().as_bytes() == name)
                    .ok_or_else(|| {
                        anyhow!(
                            "row group {g}, row {r}: failure `{}`",
                            String::from_utf8_lossy(name)
                        )
                    })?;
                o.failure.push(f);
            }
        }
        for (k, m) in self.schema.metrics().into_iter().enumerate() {
            if !want.metrics.contains(&m) {
                continue;
            }
            let all = read_doubles(&*rg, base + 2 + k, rows)?;
            for (r, v) in all.into_iter().enumerate() {
                block.outcomes[r % nc].metrics[k].push(v);
            }
        }
        Ok(block)
    }
}

/// A column of `rows` values with its definition levels: absent values become `fill`.
fn read_column<T: parquet::data_type::DataType>(
    rg: &dyn RowGroupReader,
    i: usize,
    rows: usize,
) -> anyhow::Result<Vec<Option<T::T>>> {
    let mut reader = get_typed_column_reader::<T>(rg.get_column_reader(i)?);
    let mut defs: Vec<i16> = Vec::with_capacity(rows);
    let mut values: Vec<T::T> = Vec::with_capacity(rows);
    let optional = rg.metadata().column(i).column_descr().max_def_level() > 0;
    let mut read = 0;
    while read < rows {
        let (records, _, _) = reader.read_records(
            rows - read,
            optional.then_some(&mut defs),
            None,
            &mut values,
        )?;
        if records == 0 {
            break;
        }
        read += records;
    }
    if read != rows {
        return Err(anyhow!("column {i}: {read} rows, {rows} expected"));
    }
    if !optional {
        return Ok(values.into_iter().map(Some).collect());
    }
    let mut values = values.into_iter();
    Ok(defs
        .iter()
        .map(|d| if *d == 1 { values.next() } else { None })
        .collect())
}

fn read_doubles(rg: &dyn RowGroupReader, i: usize, rows: usize) -> anyhow::Result<Vec<f64>> {
    Ok(read_column::<DoubleType>(rg, i, rows)?
        .into_iter()
        .map(|v| v.unwrap_or(f64::NAN))
        .collect())
}

fn read_i32(rg: &dyn RowGroupReader, i: usize, rows: usize) -> anyhow::Result<Vec<i32>> {
    Ok(read_column::<Int32Type>(rg, i, rows)?
        .into_iter()
        .map(|v| v.unwrap_or(-1))
        .collect())
}

fn read_bools(rg: &dyn RowGroupReader, i: usize, rows: usize) -> anyhow::Result<Vec<bool>> {
    Ok(read_column::<BoolType>(rg, i, rows)?
        .into_iter()
        .map(|v| v.unwrap_or(false))
        .collect())
}

fn read_bytes(
    rg: &dyn RowGroupReader,
    i: usize,
    rows: usize,
) -> anyhow::Result<Vec<Option<ByteArray>>> {
    read_column::<ByteArrayType>(rg, i, rows)
}

fn read_strings(
    rg: &dyn RowGroupReader,
    i: usize,
    rows: usize,
) -> anyhow::Result<Vec<Option<String>>> {
    read_column::<ByteArrayType>(rg, i, rows)?
        .into_iter()
        .map(|v| {
            v.map(|b| {
                b.as_utf8()
                    .map(str::to_string)
                    .map_err(|e| anyhow!("column {i}: {e}"))
            })
            .transpose()
        })
        .collect()
}

impl Source for ParquetSource {
    fn schema(&self) -> &Schema {
        &self.schema
    }

    fn points(&self) -> u32 {
        self.identity.points
    }

    fn read(&mut self, point: u32, want: &Want) -> anyhow::Result<Block> {
        // A point's trials follow one another from its first row group's first trial (0, or a
        // shard's first).
        let mut out: Option<Block> = None;
        for g in 0..self.row_groups.len() {
            if self.row_groups[g][0] == point {
                let b = self.read_group(g, want)?;
                match &mut out {
                    None => out = Some(b),
                    Some(o) => {
                        let next = o.first as usize + o.len;
                        if b.first as usize != next {
                            return Err(anyhow!(
                                "point {point}: row group {g} starts at trial {}, {next} expected",
                                b.first
                            ));
                        }
                        o.append(b);
                    }
                }
            }
        }
        Ok(out.unwrap_or_else(|| Block::empty(&self.schema, point, 0, 0, want)))
    }

    fn for_each_block(
        &mut self,
        point: u32,
        want: &Want,
        f: &mut dyn FnMut(&Block) -> anyhow::Result<()>,
    ) -> anyhow::Result<()> {
        for g in 0..self.row_groups.len() {
            if self.row_groups[g][0] == point {
                f(&self.read_group(g, want)?)?;
            }
        }
        Ok(())
    }
}
