//! Where the per-trial settings that the statistics need (the step, the horizon, the
//! tolerance) come from at each point: fixed, swept, or each trial's own draw.

use crate::config::LoadedConfig;
use crate::keys::{Key, SweepKey};
use crate::table::{Block, Schema, Source, Want};

/// One point of the sweep grid: the value of each swept key.
pub type Point = Vec<(SweepKey, f64)>;

/// Where a per-trial setting that the statistics need comes from at one point: one value for
/// every trial (fixed or swept), or the trial's own draw, in the table's column of that name.
#[derive(Clone, Debug, PartialEq)]
pub enum Setting {
    Fixed(f64),
    Drawn(String),
}

/// What the split of `not_converged` into slow and stalled needs at a point: the tolerance and
/// the horizon `steps · dt`.
#[derive(Clone, Debug, PartialEq)]
pub struct Horizon {
    pub dt: Setting,
    pub steps: Setting,
    pub tolerance_px: Setting,
}

impl Horizon {
    pub(super) fn at(cfg: &LoadedConfig, point: &Point) -> Horizon {
        let sim = &cfg.config.sim;
        let setting = |key: Key, fixed: Option<f64>| {
            let name = key.name();
            match point.iter().find(|(k, _)| *k == SweepKey::whole(key)) {
                Some((_, v)) => Setting::Fixed(*v),
                None => fixed.map_or_else(|| Setting::Drawn(name.to_string()), Setting::Fixed),
            }
        };
        let fixed = |p: &crate::param::Param| match p {
            crate::param::Param::Fixed(v) => Some(*v),
            _ => None,
        };
        Horizon {
            dt: setting(Key::SimDt, fixed(&sim.dt)),
            steps: setting(
                Key::SimSteps,
                match sim.steps {
                    crate::param::IntParam::Fixed(n) => Some(f64::from(n)),
                    _ => None,
                },
            ),
            tolerance_px: setting(Key::SimTolerancePx, fixed(&sim.tolerance_px)),
        }
    }
}

/// Draw column `i` of point `p`, as numbers (`NaN` where absent or a name).
pub(super) fn draw_column(source: &mut dyn Source, p: u32, i: usize) -> anyhow::Result<Vec<f64>> {
    let block = source.read(
        p,
        &Want {
            draws: vec![i],
            ..Default::default()
        },
    )?;
    Ok(block.draws[i].numbers())
}

/// The tolerance and horizon of each trial of a point, from the plan's [`Horizon`]: drawn
/// settings are read from their columns.
pub(crate) struct TrialHorizons {
    dt: Vec<f64>,
    steps: Vec<f64>,
    tolerance_px: Vec<f64>,
}

impl TrialHorizons {
    pub(crate) fn read(
        source: &mut dyn Source,
        p: u32,
        h: &Horizon,
    ) -> anyhow::Result<TrialHorizons> {
        let schema = source.schema().clone();
        let mut column = |s: &Setting| -> anyhow::Result<Vec<f64>> {
            match s {
                Setting::Fixed(v) => Ok(vec![*v]),
                Setting::Drawn(name) => {
                    let i = schema
                        .draw_index(name)
                        .ok_or_else(|| anyhow::anyhow!("the table has no column `{name}`"))?;
                    draw_column(source, p, i)
                }
            }
        };
        Ok(TrialHorizons {
            dt: column(&h.dt)?,
            steps: column(&h.steps)?,
            tolerance_px: column(&h.tolerance_px)?,
        })
    }

    /// The same for the trials of `block` (which holds the drawn columns, as a run's blocks do;
    /// a drawn setting whose column it lacks is `NaN`).
    pub(crate) fn of_block(schema: &Schema, block: &Block, h: &Horizon) -> Self {
        let column = |s: &Setting| match s {
            Setting::Fixed(v) => vec![*v],
            Setting::Drawn(name) => schema
                .draw_index(name)
                .map_or_else(|| vec![f64::NAN; block.len], |i| block.draws[i].numbers()),
        };
        TrialHorizons {
            dt: column(&h.dt),
            steps: column(&h.steps),
            tolerance_px: column(&h.tolerance_px),
        }
    }

    /// Trial `i`'s (tolerance, horizon in s): a fixed setting is one value for all.
    pub(crate) fn of(&self, i: usize) -> (f64, f64) {
        let at = |v: &[f64]| if v.len() == 1 { v[0] } else { v[i] };
        (at(&self.tolerance_px), at(&self.steps) * at(&self.dt))
    }
}
