//! The table's sink in the plan's format, and the identity it stores in the table's metadata.

use super::hash::campaign_config_hash;
use super::plan::Plan;
use crate::config::LoadedConfig;
use crate::table::{self, Format, Identity, Schema};
use std::io::BufWriter;

/// The table's identity, as stored in its metadata.
pub fn identity_of(cfg: &LoadedConfig, plan: &Plan) -> Identity {
    Identity {
        version: env!("CARGO_PKG_VERSION").into(),
        config_hash: campaign_config_hash(cfg),
        seed: plan.seed,
        trials: plan.trials,
        points: plan.points.len() as u32,
        conditions: super::conditions::conditions(&cfg.config),
    }
}

/// A sink of `format` writing to `file`.
pub fn sink(
    plan: &Plan,
    file: std::fs::File,
    schema: &Schema,
    identity: &Identity,
) -> anyhow::Result<Box<dyn table::Sink>> {
    Ok(match plan.table {
        Format::Parquet => Box::new(table::parquet::ParquetSink::with_row_groups(
            file,
            schema,
            identity,
            plan.row_group_trials,
        )?),
        Format::Csv => Box::new(SyncedCsv(table::csv::CsvSink::new(
            BufWriter::with_capacity(1 << 20, file),
            schema,
        )?)),
    })
}

/// The CSV sink, synced to disk when finished.
struct SyncedCsv(table::csv::CsvSink<BufWriter<std::fs::File>>);

impl table::Sink for SyncedCsv {
    fn write(&mut self, block: &table::Block) -> anyhow::Result<()> {
        self.0.write(block)
    }

    fn finish(self: Box<Self>) -> anyhow::Result<()> {
        let file = self
            .0
            .into_inner()
            .into_inner()
            .map_err(|e| e.into_error())?;
        file.sync_all()?;
        Ok(())
    }
}
