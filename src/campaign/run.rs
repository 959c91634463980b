//! Running a campaign: each sweep point's trials prepared from the config and the seed, block
//! by block on every core, every controller run on each on the campaign's engine, and the
//! blocks streamed to the table's sink on a thread of its own.

use super::plan::Plan;
use crate::config::{ConfigError, LoadedConfig, TaskKind};
use crate::cpu::metrics::Metrics;
use crate::cpu::rng::NoiseKey;
use crate::engine::{Blocks, Engine, Prepared};
use crate::gpu::runner::{Needs, Records};
use crate::resolve::{Calibration, Resolver};
use crate::sampler::{DrawPlan, Drawn, Mix, Sampler};
use crate::scenario::Scenario;
use crate::table::{Block, DrawColumn, DrawValues, NO_NAME, Schema, Sink, Want};
use rayon::prelude::*;
use std::ops::Range;

/// The names under which a trial's draws are recorded, in column order: the surface kind when
/// it is a choice, every key given as a distribution or swept (per camera for the camera
/// perturbations), and the components of beams drawn on cones.
pub fn draw_columns(cfg: &LoadedConfig) -> Vec<DrawColumn> {
    DrawPlan::new(cfg).columns().to_vec()
}

/// The table's columns for this campaign.
pub fn schema(cfg: &LoadedConfig, plan: &Plan) -> Schema {
    Schema {
        draws: draw_columns(cfg),
        controllers: plan.controllers.clone(),
        tracking: cfg.config.task.kind == TaskKind::Tracking,
        stereo: cfg.config.sensor.stereo_correction == crate::config::StereoCorrection::Optimal,
        incoherent: cfg.config.task.target_noise_px.is_some(),
    }
}

/// Trials of one block are prepared in chunks of this many, one chunk per task on the
/// thread pool: enough to make a task's overhead negligible, few enough to balance cores.
pub const CHUNK: u32 = 256;

/// A campaign's trials, ready to be prepared: the config's checks made once (the resolver),
/// and each sweep point's draws (streams, columns, overrides) worked out once.
pub struct Preparer<'a> {
    plan: &'a Plan,
    resolver: Resolver<'a>,
    points: Vec<DrawPlan>,
}

impl<'a> Preparer<'a> {
    pub fn new(cfg: &'a LoadedConfig, plan: &'a Plan) -> Result<Self, ConfigError> {
        let mut base = DrawPlan::new(cfg);
        if let Some(d) = &plan.design {
            base.assign_inputs(&d.map);
        }
        Ok(Preparer {
            plan,
            resolver: Resolver::new(cfg, Calibration::Perturbed)?,
            points: plan.points.iter().map(|p| base.at(p)).collect(),
        })
    }

    /// Where trial `trial`'s draws come from.
    fn mix(&self, trial: u32) -> Mix {
        match &self.plan.design {
            Some(d) => d.mix(self.plan.seed, trial),
            None => Mix::single(NoiseKey {
                seed: self.plan.seed,
                trial,
            }),
        }
    }

    /// Trial `trial` of point `p`, its draws written to `row` (one cell per draw column, all
    /// empty on entry).
    pub fn trial(
        &self,
        p: usize,
        trial: u32,
        row: &mut [Option<Drawn>],
    ) -> Result<Scenario, ConfigError> {
        let mix = self.mix(trial);
        self.resolver
            .trial(&mut Sampler::mixed(trial, mix, &self.points[p], row))
            .map_err(|mut e| {
                if self.plan.points.len() > 1 {
                    e.message = format!("{} (sweep point {p})", e.message);
                }
                e
            })
    }

    /// The calibration by procedure of trial `trial` of point `p` (whose scenario is `sc`)
    /// again, with every pose recorded; `None` unless `method = "estimate"`. The draws are the
    /// trial's own, so the outcome is the one its laws believe.
    pub fn calibration(
        &self,
        p: usize,
        trial: u32,
        sc: &Scenario,
    ) -> Result<Option<(crate::calibration::Outcome, crate::calibration::Record)>, ConfigError>
    {
        if !self.resolver.estimates() {
            return Ok(None);
        }
        let mix = self.mix(trial);
        let mut row = self.points[p].row();
        let mut sampler = Sampler::mixed(trial, mix, &self.points[p], &mut row);
        let tangent = sc
            .target_tangent_plane()
            .expect("a prepared trial's target hits the surface");
        let mut record = crate::calibration::Record::default();
        let outcome = self
            .resolver
            .calibrate(sc, &tangent, &mut sampler, &mut record)?;
        Ok(Some((outcome, record)))
    }

    /// Trial `trial` of point `p`, without its draws.
    pub fn scenario(&self, p: usize, trial: u32) -> Result<Scenario, ConfigError> {
        self.trial(p, trial, &mut self.points[p].row())
    }

    /// Trial `trial` of point `p` and its draws by name, in column order.
    pub fn named_trial(
        &self,
        p: usize,
        trial: u32,
    ) -> Result<(Scenario, Vec<(String, Drawn)>), ConfigError> {
        let draws = &self.points[p];
        let mut row = draws.row();
        let sc = self.trial(p, trial, &mut row)?;
        Ok((sc, draws.named(&row)))
    }

    /// Trials `range` of point `p` prepared in parallel: their scenarios, and a block holding
    /// their draws (its outcomes still empty). An inadmissible draw is an error naming the
    /// key and the trial (and the point, where there are several).
    pub fn block(
        &self,
        schema: &Schema,
        p: usize,
        range: Range<u32>,
    ) -> Result<(Prepared, Block), ConfigError> {
        let (scenarios, block) =
            self.in_chunks(schema, p, range, std::iter::repeat(()), |r, ()| {
                let mut scenarios = Vec::with_capacity(r.len());
                let block = self.chunk(schema, p, r, |_, sc| scenarios.push(sc))?;
                Ok((scenarios, block))
            })?;
        Ok((Prepared::new(scenarios), block))
    }

    /// [`Preparer::block`] for the GPU: each trial packed into its record in `into` as soon
    /// as it is prepared, so that no scenario is kept (a scenario is twice a record's size);
    /// and what the trials need of the program.
    pub fn packed_block(
        &self,
        schema: &Schema,
        p: usize,
        range: Range<u32>,
        into: Records,
    ) -> Result<(Needs, Block), ConfigError> {
        let pieces = into.chunks(CHUNK as usize);
        let (needs, block) = self.in_chunks(schema, p, range, pieces, |r, mut records| {
            let mut needs = Needs::default();
            let block = self.chunk(schema, p, r, |j, sc| {
                needs = needs.union(records.pack(j, &sc));
            })?;
            Ok((needs, block))
        })?;
        Ok((
            needs.into_iter().fold(Needs::default(), Needs::union),
            block,
        ))
    }

    /// `work` on each chunk of `range` (with the chunk's item of `inputs`), in parallel: what
    /// each gave, in order, and the chunks' draws joined into one block.
    fn in_chunks<I: Send, T: Send>(
        &self,
        schema: &Schema,
        p: usize,
        range: Range<u32>,
        inputs: impl IntoIterator<Item = I>,
        work: impl Fn(Range<u32>, I) -> Result<(T, Block), ConfigError> + Sync,
    ) -> Result<(Vec<T>, Block), ConfigError> {
        let parts = chunks(range.clone())
            .into_iter()
            .zip(inputs)
            .collect::<Vec<_>>()
            .into_par_iter()
            .map(|(r, input)| work(r, input))
            .collect::<Result<Vec<_>, ConfigError>>()?;
        let mut out = Vec::with_capacity(parts.len());
        let mut block = schema.block(p as u32, range.start, range.len());
        for (t, part) in parts {
            out.push(t);
            block.append(part);
        }
        Ok((out, block))
    }

    /// Trials `range` of point `p`, one after the other, each handed to `keep` with its
    /// index in the range; their draws in a block.
    fn chunk(
        &self,
        schema: &Schema,
        p: usize,
        range: Range<u32>,
        mut keep: impl FnMut(usize, Scenario),
    ) -> Result<Block, ConfigError> {
        // Only the draws: the outcomes are filled in once the block has run.
        let draws = Want {
            draws: (0..schema.draws.len()).collect(),
            ..Want::default()
        };
        let mut block = Block::empty(schema, p as u32, range.start, range.len(), &draws);
        let mut row = self.points[p].row();
        for (j, trial) in range.enumerate() {
            row.fill(None);
            keep(j, self.trial(p, trial, &mut row)?);
            for (column, cell) in block.draws.iter_mut().zip(&row) {
                match (column, cell) {
                    (DrawValues::Number(col), Some(Drawn::Number(x))) => col.push(*x),
                    (DrawValues::Number(col), _) => col.push(f64::NAN),
                    (DrawValues::Name { codes, names }, Some(Drawn::Name(n))) => {
                        codes.push(DrawValues::code(names, n))
                    }
                    (DrawValues::Name { codes, .. }, _) => codes.push(NO_NAME),
                }
            }
            block.len += 1;
        }
        Ok(block)
    }
}

/// `range` in chunks of [`CHUNK`] trials, one task each.
fn chunks(range: Range<u32>) -> Vec<Range<u32>> {
    range
        .clone()
        .step_by(CHUNK as usize)
        .map(|s| s..(s + CHUNK).min(range.end))
        .collect()
}

/// Trial `trial` of sweep point `p`: its scenario (as the controllers see it) and draws. For
/// one trial (`replay`); a campaign makes one [`Preparer`] for all of them.
pub fn prepare_trial(
    cfg: &LoadedConfig,
    plan: &Plan,
    p: usize,
    trial: u32,
) -> Result<(Scenario, Vec<(String, Drawn)>), ConfigError> {
    Preparer::new(cfg, plan)?.named_trial(p, trial)
}

/// Fills the outcomes of `block` from its trials' metrics (trial-major, law-minor).
pub fn fill_outcomes(schema: &Schema, block: &mut Block, metrics: &[Metrics]) {
    let nc = schema.controllers.len();
    let columns = schema.metrics();
    for (r, m) in metrics.iter().enumerate() {
        let o = &mut block.outcomes[r % nc];
        o.converged.push(m.converged);
        o.failure.push(m.failure);
        for (k, metric) in columns.iter().enumerate() {
            o.metrics[k].push(m.get(*metric).unwrap_or(f64::NAN));
        }
    }
}

/// Runs the campaign's trials on `engine` into `sink`, from trial `from.1` of point `from.0`
/// on (the start of its trial range, or where a resumed run stopped), calling `progress` with
/// the number of trials done.
pub fn run_points(
    preparer: &Preparer,
    engine: &Engine,
    schema: &Schema,
    from: (usize, u32),
    sink: &mut dyn FnMut(Block) -> anyhow::Result<()>,
    progress: &(dyn Fn(u64) + Sync),
) -> anyhow::Result<()> {
    let plan = preparer.plan;
    let laws = &plan.controllers;
    let block = engine.block_size(laws.len());
    let trials = plan.trial_range();
    for p in from.0..plan.points.len() {
        // The engine counts from 0; a shard's trials, or a resumed run's, start further on.
        let start = if p == from.0 { from.1 } else { trials.start };
        let blocks = PointBlocks {
            preparer,
            schema,
            p,
            start,
        };
        engine.run_stream(
            trials.end - start,
            laws,
            block,
            &blocks,
            |range, mut b, metrics| {
                let range = blocks.shifted(range);
                fill_outcomes(schema, &mut b, &metrics);
                progress(range.len() as u64);
                sink(b)
            },
        )?;
    }
    Ok(())
}

/// The blocks of one sweep point, from trial `start` on (the engine counts from 0).
struct PointBlocks<'a> {
    preparer: &'a Preparer<'a>,
    schema: &'a Schema,
    p: usize,
    start: u32,
}

impl PointBlocks<'_> {
    fn shifted(&self, range: Range<u32>) -> Range<u32> {
        range.start + self.start..range.end + self.start
    }
}

impl Blocks for PointBlocks<'_> {
    type Kept = Block;
    type Error = anyhow::Error;

    fn scenarios(&self, range: Range<u32>) -> anyhow::Result<(Prepared, Block)> {
        Ok(self
            .preparer
            .block(self.schema, self.p, self.shifted(range))?)
    }

    fn packed(&self, range: Range<u32>, into: Records) -> anyhow::Result<(Needs, Block)> {
        Ok(self
            .preparer
            .packed_block(self.schema, self.p, self.shifted(range), into)?)
    }
}

/// Streams blocks to `sink` on a thread of its own: `send` hands it a block (waiting while two
/// are queued), `finish` waits for it and returns the sink's result; `abandon` waits for it
/// without finishing the sink, for a run that stopped part way.
pub struct Writer {
    tx: Option<std::sync::mpsc::SyncSender<Block>>,
    handle: Option<std::thread::JoinHandle<anyhow::Result<()>>>,
    /// Cleared by `abandon`: the sink is then dropped, not finished.
    complete: std::sync::Arc<std::sync::atomic::AtomicBool>,
}

impl Writer {
    pub fn spawn(mut sink: Box<dyn Sink>) -> Writer {
        let (tx, rx) = std::sync::mpsc::sync_channel::<Block>(2);
        let complete = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(true));
        let finishes = complete.clone();
        let handle = std::thread::spawn(move || -> anyhow::Result<()> {
            for block in rx {
                sink.write(&block)?;
            }
            // A stopped run's last rows may be part of a row group: finishing would write
            // them as if the group were whole (a resume reruns them instead).
            if finishes.load(std::sync::atomic::Ordering::SeqCst) {
                sink.finish()
            } else {
                Ok(())
            }
        });
        Writer {
            tx: Some(tx),
            handle: Some(handle),
            complete,
        }
    }

    /// Waits for the blocks sent so far to be written, and leaves the sink unfinished.
    pub fn abandon(mut self) -> anyhow::Result<()> {
        self.complete
            .store(false, std::sync::atomic::Ordering::SeqCst);
        self.join()
    }

    pub fn send(&mut self, block: Block) -> anyhow::Result<()> {
        let sent = self.tx.as_ref().map(|tx| tx.send(block));
        match sent {
            Some(Ok(())) => Ok(()),
            // The writer stopped: its error says why.
            _ => Err(self
                .join()
                .err()
                .unwrap_or_else(|| anyhow::anyhow!("the table writer stopped"))),
        }
    }

    fn join(&mut self) -> anyhow::Result<()> {
        self.tx = None;
        match self.handle.take() {
            Some(h) => h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)),
            None => Err(anyhow::anyhow!("the table writer stopped")),
        }
    }

    pub fn finish(mut self) -> anyhow::Result<()> {
        self.join()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::campaign::plan::Overrides;
    use crate::config::TEST_RIG;
    use crate::gpu::layout::Trial;
    use bytemuck::Zeroable;

    /// Packing each trial as it is prepared gives the records, needs and draws that preparing
    /// the scenarios and packing them gives, over uneven chunks of a range that does not start
    /// at 0.
    #[test]
    fn packed_blocks_equal_packed_scenarios() {
        let source = format!(
            "{TEST_RIG}[sensor]\npixel_noise_px = 0.5\n[perturb]\ncamera_rotation_deg = {{ uniform = [0.5, 1.5] }}\n"
        );
        let cfg = LoadedConfig::parse(&source).unwrap();
        let over = Overrides {
            trials: Some(700),
            ..Default::default()
        };
        let (plan, schema) =
            crate::campaign::prepare(&cfg, std::path::Path::new("t.toml"), &over).unwrap();
        let preparer = Preparer::new(&cfg, &plan).unwrap();
        // 600 trials: chunks of 256, 256 and 88.
        let range = 3..603;
        let (scenarios, block) = preparer.block(&schema, 0, range.clone()).unwrap();
        let expected = scenarios.pack();
        assert_ne!(
            expected[0], expected[1],
            "the trials differ, so order counts"
        );
        let mut records = vec![Trial::zeroed(); range.len()];
        let (needs, packed) = preparer
            .packed_block(&schema, 0, range.clone(), Records::of_mut(&mut records))
            .unwrap();
        assert!(records == expected, "records packed as prepared differ");
        assert_eq!(needs, Needs::of(&expected));
        assert_ne!(needs, Needs::default(), "pixel noise is needed");
        assert_eq!(packed, block);
        let mut again = vec![Trial::zeroed(); range.len()];
        assert_eq!(scenarios.pack_into(Records::of_mut(&mut again)), needs);
        assert!(
            again == expected,
            "records packed from the scenarios differ"
        );
    }
}
