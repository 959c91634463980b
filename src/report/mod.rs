//! Reports people look at, built from the files a campaign writes: `trajectories.mcap`
//! (Foxglove), `plots/*.svg` and a self-contained `index.html`. `laservs report DIR` and the end
//! of `laservs run` call the same [`build`].

pub mod data;
pub mod foxglove;
pub mod html;
pub mod plots;
pub mod recording;
pub mod step;

use crate::model::Metric;
use crate::output::write_atomic;
use crate::schema::summary::Summary;
use crate::table::Want;
use crate::table::spill::SpillSorter;
use anyhow::{Context, anyhow};
use data::{ReportData, SettleTimes};
use std::path::{Path, PathBuf};

pub const SUMMARY: &str = "summary.json";
pub const PAGE: &str = "index.html";
pub const PLOTS: &str = "plots";

/// What [`build`] wrote.
#[derive(Clone, Debug)]
pub struct Built {
    pub page: PathBuf,
    /// The SVG figures, in `plots::render`'s order.
    pub plots: Vec<PathBuf>,
    /// The same figures as PDF, in the same order.
    pub pdfs: Vec<PathBuf>,
    pub recordings: usize,
}

/// The settle times of the trial table in `dir`, per point and controller (in the summary's
/// order), sorted in `memory_mb` (the campaign's `analysis.memory_mb`). A table that
/// contradicts the summary (other controllers, points or trial counts) is an error: it would
/// draw plots that contradict the page.
pub fn read_settle(
    dir: &Path,
    summary: &Summary,
    memory_mb: f64,
) -> anyhow::Result<Vec<Vec<SettleTimes>>> {
    let (_, path) = crate::table::find(dir)?;
    let mut table = crate::table::open(dir)?;
    // A Saltelli design's statistics (and so its plots) are of its A runs.
    let mut a_runs;
    let source: &mut dyn crate::table::Source = match &summary.sobol {
        Some(d) => {
            a_runs = crate::table::ARuns {
                inner: &mut *table,
                step: d.step(),
            };
            &mut a_runs
        }
        None => &mut *table,
    };
    let schema = source.schema().clone();
    if schema.controllers != summary.controllers {
        return Err(anyhow!(
            "{} has controllers {:?}, summary.json {:?}",
            path.display(),
            schema
                .controllers
                .iter()
                .map(|l| l.name())
                .collect::<Vec<_>>(),
            summary
                .controllers
                .iter()
                .map(|l| l.name())
                .collect::<Vec<_>>()
        ));
    }
    if source.points() as usize != summary.points.len() {
        return Err(anyhow!(
            "{} has {} points, summary.json {}",
            path.display(),
            source.points(),
            summary.points.len()
        ));
    }
    let mut settle = Vec::new();
    for (p, point) in summary.points.iter().enumerate() {
        let cells = point_settle(source, &schema, p as u32, dir, memory_mb)?;
        for (law, cell) in summary.controllers.iter().zip(&cells) {
            let n = point.controllers.get(law).map(|c| c.n);
            if n != Some(cell.trials) {
                return Err(anyhow!(
                    "{} has {} trials of {law} at point {p}, summary.json {}",
                    path.display(),
                    cell.trials,
                    n.map_or("none".to_string(), |n| n.to_string())
                ));
            }
        }
        settle.push(cells);
    }
    Ok(settle)
}

/// Each controller's settle times at point `p`, read block by block and sorted in `memory_mb`
/// (beyond it they spill to the report's temporaries) for the order statistics the CDF steps
/// at.
fn point_settle(
    source: &mut dyn crate::table::Source,
    schema: &crate::table::Schema,
    p: u32,
    dir: &Path,
    memory_mb: f64,
) -> anyhow::Result<Vec<SettleTimes>> {
    let laws = schema.controllers.len();
    let budget = crate::table::spill::Spill::new(dir, memory_mb).bytes / laws.max(1);
    let mut sorters: Vec<SpillSorter> = (0..laws).map(|_| SpillSorter::new(dir, budget)).collect();
    let mut counts = vec![(0u64, 0u64); laws];
    let want = Want {
        outcomes: true,
        metrics: vec![Metric::SettleTimeS],
        ..Default::default()
    };
    source.for_each_block(p, &want, &mut |block| {
        for ((o, sorter), (trials, converged)) in block
            .outcomes
            .iter()
            .zip(sorters.iter_mut())
            .zip(counts.iter_mut())
        {
            *trials += block.len as u64;
            for (ok, t) in o
                .converged
                .iter()
                .zip(o.metric(schema, Metric::SettleTimeS))
            {
                if *ok {
                    *converged += 1;
                    if t.is_finite() {
                        sorter.push(*t)?;
                    }
                }
            }
        }
        Ok(())
    })?;
    sorters
        .into_iter()
        .zip(counts)
        .map(|(sorter, (trials, converged))| {
            let settled = sorter.len();
            let mut wanted = SettleTimes::positions(settled).peekable();
            let mut steps = Vec::new();
            let (mut stream, mut k) = (sorter.sorted()?, 0u64);
            while let Some(v) = stream.next_value()? {
                k += 1;
                while wanted.next_if_eq(&k).is_some() {
                    steps.push(v);
                }
            }
            Ok(SettleTimes {
                trials,
                converged,
                settled,
                steps,
            })
        })
        .collect()
}

/// Reads what a report is drawn from out of a campaign's directory, in `memory_mb`; the
/// summary is given (`run` has it in memory; `report` reads it).
pub fn load(dir: &Path, summary: &Summary, memory_mb: f64) -> anyhow::Result<ReportData> {
    let settle = read_settle(dir, summary, memory_mb)?;
    let mcap = dir.join(recording::FILE);
    let recorded = recording::read(&mcap).map_err(anyhow::Error::msg)?;
    let sizes = recorded
        .identity
        .get("image_sizes")
        .ok_or_else(|| anyhow!("{}: no image_sizes in its metadata", mcap.display()))?;
    let image_sizes: Vec<[f64; 2]> =
        serde_json::from_str(sizes).with_context(|| format!("{}: image_sizes", mcap.display()))?;
    let tolerance_px: Vec<Option<f64>> = match recorded.identity.get("tolerance_px") {
        Some(t) => {
            serde_json::from_str(t).with_context(|| format!("{}: tolerance_px", mcap.display()))?
        }
        None => Vec::new(),
    };
    let table = crate::table::find(dir)?.0;
    Ok(ReportData {
        tolerance_px,
        summary: summary.to_json(),
        recordings: recorded.recordings,
        settle,
        image_sizes,
        table: table.file().to_string(),
    })
}

/// Writes `plots/` (replacing the directory, so no plot of an earlier run survives) and then
/// `index.html`, reading the table in `memory_mb`.
pub fn build(dir: &Path, summary: &Summary, memory_mb: f64) -> anyhow::Result<Built> {
    let data = load(dir, summary, memory_mb)?;
    let plots = plots::render(&data).map_err(anyhow::Error::msg)?;
    // Each figure also as PDF, converted in parallel.
    let pdfs: Vec<Vec<u8>> = {
        use rayon::prelude::*;
        plots
            .par_iter()
            .map(plots::Plot::pdf)
            .collect::<Result<_, _>>()
            .map_err(anyhow::Error::msg)?
    };
    let final_dir = dir.join(PLOTS);
    let tmp_dir = crate::output::temp_path(&final_dir, "tmp")?;
    let old_dir = crate::output::temp_path(&final_dir, "old")?;
    let written = (|| -> std::io::Result<Vec<PathBuf>> {
        std::fs::create_dir_all(&tmp_dir)?;
        for (plot, pdf) in plots.iter().zip(&pdfs) {
            std::fs::write(tmp_dir.join(&plot.file), &plot.svg)?;
            std::fs::write(tmp_dir.join(plot.pdf_file()), pdf)?;
        }
        if final_dir.exists() {
            std::fs::rename(&final_dir, &old_dir)?;
        }
        std::fs::rename(&tmp_dir, &final_dir)?;
        let _ = std::fs::remove_dir_all(&old_dir);
        Ok(plots.iter().map(|p| final_dir.join(&p.file)).collect())
    })();
    let plot_paths = match written {
        Ok(p) => p,
        Err(e) => {
            let _ = std::fs::remove_dir_all(&tmp_dir);
            return Err(anyhow!("cannot write {}: {e}", final_dir.display()));
        }
    };
    let trials: Vec<(String, usize)> = data
        .recordings
        .iter()
        .map(|r| (r.topic(), r.steps.first().map_or(0, |s| s.cameras.len())))
        .collect();
    let layout = serde_json::to_string_pretty(&foxglove::layout(&trials))?;
    write_atomic(&dir.join(foxglove::LAYOUT_FILE), layout.as_bytes())?;
    let page = dir.join(PAGE);
    write_atomic(&page, html::page(summary, &data, &plots).as_bytes())?;
    Ok(Built {
        page,
        pdfs: plots.iter().map(|p| final_dir.join(p.pdf_file())).collect(),
        plots: plot_paths,
        recordings: data.recordings.len(),
    })
}

/// `laservs report DIR`: the plots and the page rebuilt from the files of a finished campaign,
/// in the memory of its config as run (`analysis.memory_mb`; the default where the report has
/// no readable `config.toml`).
pub fn rebuild(dir: &Path) -> anyhow::Result<Built> {
    let summary = read_summary(dir)?;
    let memory_mb = crate::config::LoadedConfig::read(&dir.join("config.toml"))
        .map_or(crate::config::settings::DEFAULT_MEMORY_MB, |c| {
            c.config.analysis.memory_mb
        });
    build(dir, &summary, memory_mb)
}

/// The `summary.json` of the report directory `dir`, typed (summaries written by earlier
/// versions read too: fields added since default).
pub fn read_summary(dir: &Path) -> anyhow::Result<Summary> {
    let path = dir.join(SUMMARY);
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "cannot read {} (a campaign writes it last, when it has finished)",
            path.display()
        )
    })?;
    serde_json::from_str(&text)
        .with_context(|| format!("{} is not a laservs summary", path.display()))
}
