//! Shards and their merge: `run --shard I/N` runs trials `[⌊I·T/N⌋, ⌊(I+1)·T/N⌋)` of every
//! sweep point into a directory of its own (the table of its rows, the recordings of its
//! candidate trials, and a manifest written last), and `merge` joins N shards into the report
//! the unsharded run writes: the table in trial order (the same bytes: row groups depend only on
//! the trial index), `summary.json` from the same code, the plots, the page, and the recordings,
//! copied from the shards (a merge runs no trial, so it needs no GPU).
//!
//! Exactness rests on three facts: a trial's draws depend only on (seed, trial), never on which
//! process prepared it; the merged table holds the same rows in the same order; and each shard
//! records the trials the merged report can select, its part of the first `campaign.record`
//! and its own worst trial per point and controller (the worst overall is the worst of the
//! shard that holds it, with the same tie rule: the earliest trial).

use super::files::remove_earlier_report;
use super::hash::{campaign_config_hash, sha256_of};
pub use super::identity::{Campaign, ShardOverrides};
pub use super::manifest::{Manifest, manifest};
use super::plan::{Overrides, Plan};
use super::record::{Selected, worst_trial};
use super::sink::{identity_of, sink};
use super::table_run::{prepare, run_table};
use super::write::{RanOn, Report, Timing, camera_infos, table_done, write_report};
use crate::config::LoadedConfig;
use crate::model::Metric;
use crate::report::recording::{self, McapWriter};
use crate::table::{self, Format, Want};
use anyhow::{anyhow, bail};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

// A shard directory's manifest, named with the report's other files (whose removal needs it).
pub use super::files::MANIFEST;

/// What `run --shard` wrote.
pub struct ShardReport {
    pub dir: PathBuf,
    pub manifest: Manifest,
    pub recorded: usize,
}

/// The trials of its rows that a shard records: those among the campaign's first `record`,
/// and its worst per point and controller (with the reasons the unsharded run would give them
/// if they were selected there).
fn candidates(dir: &Path, plan: &Plan) -> anyhow::Result<Vec<Selected>> {
    let mut source = table::open(dir)?;
    let schema = source.schema().clone();
    let mut out = Vec::new();
    for p in 0..plan.points.len() {
        let block = source.read(
            p as u32,
            &Want {
                outcomes: true,
                metrics: vec![Metric::FinalErrorPx],
                ..Want::default()
            },
        )?;
        let mut chosen: BTreeMap<(u32, usize), Vec<&'static str>> = BTreeMap::new();
        for (c, o) in block.outcomes.iter().enumerate() {
            let end = block.first + block.len as u32;
            for trial in block.first..plan.record.min(end) {
                chosen.entry((trial, c)).or_default().push("first");
            }
            if let Some(w) = worst_trial(&o.failure, o.metric(&schema, Metric::FinalErrorPx)) {
                chosen
                    .entry((block.first + w as u32, c))
                    .or_default()
                    .push("worst");
            }
        }
        out.extend(chosen.into_iter().map(|((trial, c), reasons)| Selected {
            point: p,
            trial,
            law: schema.controllers[c],
            reasons,
        }));
    }
    Ok(out)
}

/// `laservs run CONFIG --shard I/N`: the shard's table, its candidates' recordings, and its
/// manifest, last, in the plan's directory.
pub fn run(
    cfg: &LoadedConfig,
    config_path: &Path,
    over: &Overrides,
    quiet: bool,
) -> anyhow::Result<ShardReport> {
    let shard = over
        .shard
        .ok_or_else(|| anyhow!("shard::run needs --shard"))?;
    let mut ran = run_table(
        cfg,
        config_path,
        over,
        quiet,
        &crate::engine::Engine::select,
    )?;
    if let Some(pending) = ran.pending.take() {
        table_done(pending)?;
    }
    let plan = &ran.plan;
    let dir = &plan.out_dir;
    let selected = candidates(dir, plan)?;
    let mut mcap = McapWriter::create(
        &dir.join(recording::FILE),
        &BTreeMap::new(),
        &camera_infos(cfg),
    )
    .map_err(anyhow::Error::msg)?;
    super::record::record(cfg, plan, &ran.engine, &selected, &mut mcap)?;
    mcap.finish(&[]).map_err(anyhow::Error::msg)?;
    crate::output::fault("recording");
    let pairs = super::rare::pairs(plan, Some(shard));
    let rare = super::rare::estimate(cfg, plan, &ran.engine, &pairs, quiet)?;
    let range = plan.trial_range();
    let manifest = Manifest {
        campaign: Campaign::of(cfg, plan, over, &ran.engine),
        config: cfg.given.clone(),
        config_file: config_path.display().to_string(),
        shard,
        first: range.start,
        end: range.end,
        rows: range.len() as u64 * plan.points.len() as u64 * plan.controllers.len() as u64,
        table_sha256: sha256_of(&ran.table_path)?,
        rare,
    };
    crate::output::write_atomic(
        &dir.join(MANIFEST),
        serde_json::to_string_pretty(&manifest)?.as_bytes(),
    )?;
    super::resume::remove(dir)?;
    Ok(ShardReport {
        dir: dir.clone(),
        manifest,
        recorded: selected.len(),
    })
}

/// The shards of one campaign, in index order, each checked: the same campaign (every manifest
/// field but the shard's own), each index once, none missing, ranges as the index says, and
/// each table as its manifest's checksum.
fn checked(shards: &[PathBuf]) -> anyhow::Result<Vec<(PathBuf, Manifest)>> {
    anyhow::ensure!(
        !shards.is_empty(),
        "merge needs at least one shard directory"
    );
    let mut all: Vec<(PathBuf, Manifest)> = shards
        .iter()
        .map(|d| Ok((d.clone(), manifest(d)?)))
        .collect::<anyhow::Result<_>>()?;
    let (first_dir, first) = all[0].clone();
    for (dir, m) in &all[1..] {
        let mut differ = first.campaign.differences(&m.campaign);
        if m.shard.count != first.shard.count {
            differ.push("shard count");
        }
        if first.config != m.config || first.config_file != m.config_file {
            differ.push("config text or file");
        }
        if !differ.is_empty() {
            bail!(
                "{} and {} are not shards of one campaign: their {} differ",
                first_dir.display(),
                dir.display(),
                differ.join(", ")
            );
        }
    }
    let n = first.shard.count;
    all.sort_by_key(|(_, m)| m.shard.index);
    let mut missing = Vec::new();
    let mut duplicated = Vec::new();
    for i in 0..n {
        match all.iter().filter(|(_, m)| m.shard.index == i).count() {
            0 => missing.push(i.to_string()),
            1 => {}
            _ => duplicated.push(i.to_string()),
        }
    }
    if !missing.is_empty() || !duplicated.is_empty() {
        let mut why = Vec::new();
        if !missing.is_empty() {
            why.push(format!("missing shard {}", missing.join(", ")));
        }
        if !duplicated.is_empty() {
            why.push(format!(
                "shard {} given more than once",
                duplicated.join(", ")
            ));
        }
        bail!("{} of {n} shards: {}", all.len(), why.join("; "));
    }
    for (dir, m) in &all {
        let range = m.shard.range(m.campaign.trials);
        anyhow::ensure!(
            (m.first, m.end) == (range.start, range.end),
            "{}: shard {}/{} holds trials {}..{}, not {range:?}",
            dir.display(),
            m.shard.index,
            n,
            m.first,
            m.end
        );
        let table = dir.join(m.campaign.table.file());
        let sum = sha256_of(&table)?;
        anyhow::ensure!(
            sum == m.table_sha256,
            "{}: its checksum is not the one {MANIFEST} records (the table was changed after the shard ran)",
            table.display()
        );
    }
    Ok(all)
}

/// `laservs merge OUT SHARD_DIR...`: the report of the whole campaign, in `out`, as `run`
/// writes it. A report of another campaign in `out` is refused unless `force`.
pub fn merge(out: &Path, shards: &[PathBuf], force: bool) -> anyhow::Result<Report> {
    let started = Instant::now();
    let shards = checked(shards)?;
    // Writing the report into a shard's directory would remove the recordings it copies.
    let same = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if let Some((dir, _)) = shards.iter().find(|(dir, _)| same(dir, out)) {
        bail!(
            "merge OUT {} is one of the shard directories; write the report elsewhere",
            dir.display()
        );
    }
    let m = shards[0].1.clone();
    let c = &m.campaign;
    let dir = Path::new(&m.config_file).parent().unwrap_or(Path::new(""));
    let cfg = LoadedConfig::with_edits_in(&m.config, &c.overrides.edits, dir)
        .map_err(|e| anyhow!("{}: the config of the shards: {e}", m.config_file))?;
    anyhow::ensure!(
        campaign_config_hash(&cfg) == c.config_hash,
        "the shards' config does not match its hash"
    );
    crate::output::check_directory(out, "merge OUT")?;
    let over = Overrides {
        out: Some(out.to_path_buf()),
        trials: c.overrides.trials,
        record: c.overrides.record,
        seed: c.overrides.seed,
        backend: c.overrides.backend,
        table: c.overrides.table,
        ..Overrides::default()
    };
    let config_path = Path::new(&m.config_file);
    let (plan, schema) = prepare(&cfg, config_path, &over).map_err(|e| e.in_file(config_path))?;
    anyhow::ensure!(
        plan.trials == c.trials && plan.points.len() as u32 == c.points,
        "the shards' campaign has {} trials x {} points, its config {} x {}",
        c.trials,
        c.points,
        plan.trials,
        plan.points.len()
    );
    if let Some(note) = super::guard::may_write(out, &plan.name, c, plan.until.is_some(), force)? {
        eprintln!(
            "replacing the report of this campaign in {}, now on {note}",
            out.display()
        );
    }
    let _lock = crate::output::lock_directory(out, "merge OUT")?;
    crate::output::remove_temporaries(out, "merge OUT")?;
    remove_earlier_report(out, plan.table)?;
    // The table: every shard's rows, point by point, in trial order, in the row groups of the
    // sink a run uses (they follow the trial index, so the bytes are the unsharded run's).
    let identity = identity_of(&cfg, &plan);
    let table_path = out.join(plan.table.file());
    let tmp = crate::output::temp_path(&table_path, "tmp")?;
    let written = (|| -> anyhow::Result<()> {
        let file = std::fs::File::create(&tmp)
            .map_err(|e| crate::output::at_path("write", &table_path, e))?;
        if plan.table == Format::Parquet {
            merge_parquet(&shards, &plan, &schema, &identity, file, &table_path)?;
        } else {
            merge_streamed(&shards, &plan, &schema, &identity, file, &table_path)?;
        }
        std::fs::rename(&tmp, &table_path)
            .map_err(|e| anyhow!("cannot write {}: {e}", table_path.display()))
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    let trials_s = started.elapsed().as_secs_f64();
    let on = RanOn {
        backend: c.backend.clone(),
        adapter: c.adapter.clone(),
        auto_rule: None,
    };
    let timing = Timing {
        started,
        setup_s: 0.0,
        trials_s,
    };
    let as_run = super::as_run::of_config(&cfg, &c.overrides)?;
    let config = super::write::Config {
        cfg: &cfg,
        as_run: &as_run,
        tune: None,
        rare: shards
            .iter()
            .flat_map(|(_, m)| m.rare.iter().cloned())
            .collect(),
    };
    write_report(
        config,
        &plan,
        &identity,
        on,
        timing,
        (table_path, None),
        |selected, mcap| copy_recordings(&shards, selected, mcap),
    )
}

/// The merged table in any format: every shard's blocks, point by point, decoded here while a
/// writer thread encodes them.
fn merge_streamed(
    shards: &[(PathBuf, Manifest)],
    plan: &Plan,
    schema: &table::Schema,
    identity: &table::Identity,
    file: std::fs::File,
    table_path: &Path,
) -> anyhow::Result<()> {
    let mut writer = super::run::Writer::spawn(sink(plan, file, schema, identity)?);
    let mut sources = shards
        .iter()
        .map(|(dir, _)| table::open(dir))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let read = (|| -> anyhow::Result<()> {
        for p in 0..plan.points.len() as u32 {
            for source in sources.iter_mut() {
                let all = table::Want::all(source.schema());
                source.for_each_block(p, &all, &mut |b| writer.send(b.clone()))?;
            }
        }
        Ok(())
    })();
    let finished = writer
        .finish()
        .map_err(|e| anyhow!("cannot write {}: {e}", table_path.display()));
    read?;
    finished
}

/// The merged Parquet table: each shard's row groups that are whole cells of the grid of
/// `campaign.row_group_trials` (a shard's sink cuts its groups on that grid) are copied as they are,
/// encoded bytes and all; the groups cut by a shard boundary are decoded and encoded again,
/// joined with their neighbour's, as the unsharded run's sink encoded them. So the table is the
/// unsharded one byte for byte, and a merge costs little more than copying the files.
fn merge_parquet(
    shards: &[(PathBuf, Manifest)],
    plan: &Plan,
    schema: &table::Schema,
    identity: &table::Identity,
    file: std::fs::File,
    table_path: &Path,
) -> anyhow::Result<()> {
    use crate::table::Sink;
    use crate::table::parquet::{ParquetSink, ParquetSource};
    let mut sink = ParquetSink::with_row_groups(file, schema, identity, plan.row_group_trials)?;
    let cell = sink.group_trials();
    let mut sources = shards
        .iter()
        .map(|(dir, _)| ParquetSource::open(&dir.join(Format::Parquet.file())))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let all = Want::all(schema);
    for p in 0..plan.points.len() as u32 {
        for source in sources.iter_mut() {
            let groups: Vec<(usize, [u32; 3])> = source
                .row_groups
                .iter()
                .copied()
                .enumerate()
                .filter(|(_, [point, _, _])| *point == p)
                .collect();
            for (g, [_, first, len]) in groups {
                let whole = (first as usize).is_multiple_of(cell)
                    && (len as usize == cell || first + len == plan.trials);
                if whole {
                    sink.copy_group(source, g)?;
                } else {
                    sink.write(&source.read_group(g, &all)?)?;
                }
            }
        }
    }
    Box::new(sink)
        .finish()
        .map_err(|e| anyhow!("cannot write {}: {e}", table_path.display()))
}

/// The selected trials' recordings, copied from the shards that hold them, with the reasons
/// of the merged selection.
fn copy_recordings(
    shards: &[(PathBuf, Manifest)],
    selected: &[Selected],
    mcap: &mut McapWriter,
) -> anyhow::Result<()> {
    let mut by_shard: Vec<Option<BTreeMap<String, crate::report::data::Recording>>> =
        vec![None; shards.len()];
    for s in selected {
        let k = shards
            .iter()
            .position(|(_, m)| (m.first..m.end).contains(&s.trial))
            .ok_or_else(|| anyhow!("no shard holds trial {}", s.trial))?;
        if by_shard[k].is_none() {
            let path = shards[k].0.join(recording::FILE);
            let read = recording::read(&path).map_err(anyhow::Error::msg)?;
            by_shard[k] = Some(
                read.recordings
                    .into_iter()
                    .map(|r| (r.topic(), r))
                    .collect(),
            );
        }
        let topic = crate::report::data::topic(s.point, s.trial, s.law.name());
        let mut rec = by_shard[k]
            .as_ref()
            .and_then(|m| m.get(&topic))
            .cloned()
            .ok_or_else(|| {
                anyhow!(
                    "{}: {topic} was not recorded; the shard's recordings are incomplete",
                    shards[k].0.display()
                )
            })?;
        rec.reasons = s.reasons.iter().map(|r| r.to_string()).collect();
        mcap.write(&rec).map_err(anyhow::Error::msg)?;
    }
    Ok(())
}
