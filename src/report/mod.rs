//! Reports people look at, built from the files a campaign writes: `trajectories.mcap`
//! (Foxglove), `plots/*.svg` and a self-contained `index.html`. `laservs report DIR` and the end
//! of `laservs run` call the same [`build`].

pub mod data;
pub mod html;
pub mod plots;
pub mod recording;
pub mod step;

use crate::output::write_atomic;
use anyhow::{Context, anyhow};
use data::{ReportData, SettleTimes};
use serde_json::Value;
use std::path::{Path, PathBuf};

pub const SUMMARY: &str = "summary.json";
pub const TRIALS: &str = "trials.csv";
pub const PAGE: &str = "index.html";
pub const PLOTS: &str = "plots";

/// What [`build`] wrote.
#[derive(Clone, Debug)]
pub struct Built {
    pub page: PathBuf,
    pub plots: Vec<PathBuf>,
    pub recordings: usize,
}

/// The settle times of `trials.csv`, per point and controller (in the summary's order).
pub fn read_settle(path: &Path, summary: &Value) -> anyhow::Result<Vec<Vec<SettleTimes>>> {
    let controllers: Vec<&str> = summary["controllers"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(Value::as_str)
        .collect();
    let points = summary["points"].as_array().map_or(0, Vec::len);
    let mut settle = vec![vec![SettleTimes::default(); controllers.len()]; points];
    let mut reader =
        csv::Reader::from_path(path).with_context(|| format!("cannot read {}", path.display()))?;
    let headers = reader.headers()?.clone();
    let column = |name: &str| {
        headers
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| anyhow!("{}: no `{name}` column", path.display()))
    };
    let (point, controller, converged, time) = (
        column("point")?,
        column("controller")?,
        column("converged")?,
        column("settle_time_s")?,
    );
    for (line, row) in reader.records().enumerate() {
        let row = row?;
        let at = || format!("{}: row {}", path.display(), line + 2);
        let p: usize = row[point].parse().with_context(at)?;
        let c = controllers
            .iter()
            .position(|c| *c == &row[controller])
            .ok_or_else(|| {
                anyhow!(
                    "{}: controller `{}` is not in the summary",
                    at(),
                    &row[controller]
                )
            })?;
        let cell = settle
            .get_mut(p)
            .ok_or_else(|| anyhow!("{}: point {p} is not in the summary", at()))?
            .get_mut(c)
            .expect("c indexes controllers");
        cell.trials += 1;
        if &row[converged] == "true" {
            cell.times.push(row[time].parse().with_context(at)?);
        }
    }
    // A truncated or foreign trials.csv would draw plots that contradict the summary.
    for (p, cells) in settle.iter().enumerate() {
        for (cell, name) in cells.iter().zip(&controllers) {
            let n = summary["points"][p]["controllers"][name]["n"].as_u64();
            if n != Some(cell.trials) {
                return Err(anyhow!(
                    "{} has {} trials of {name} at point {p}, summary.json {}",
                    path.display(),
                    cell.trials,
                    n.map_or("none".to_string(), |n| n.to_string())
                ));
            }
        }
    }
    Ok(settle)
}

/// Reads what a report is drawn from out of a campaign's directory; the summary is given
/// (`run` has it in memory; `report` reads it).
pub fn load(dir: &Path, summary: &Value) -> anyhow::Result<ReportData> {
    let settle = read_settle(&dir.join(TRIALS), summary)?;
    let mcap = dir.join(recording::FILE);
    let recorded = recording::read(&mcap).map_err(anyhow::Error::msg)?;
    let sizes = recorded
        .identity
        .get("image_sizes")
        .ok_or_else(|| anyhow!("{}: no image_sizes in its metadata", mcap.display()))?;
    let image_sizes: Vec<[f64; 2]> =
        serde_json::from_str(sizes).with_context(|| format!("{}: image_sizes", mcap.display()))?;
    Ok(ReportData {
        summary: summary.clone(),
        recordings: recorded.recordings,
        settle,
        image_sizes,
    })
}

/// Writes `plots/` (replacing the directory, so no plot of an earlier run survives) and then
/// `index.html`.
pub fn build(dir: &Path, summary: &Value) -> anyhow::Result<Built> {
    let data = load(dir, summary)?;
    let plots = plots::render(&data).map_err(anyhow::Error::msg)?;
    let final_dir = dir.join(PLOTS);
    let tmp_dir = crate::output::temp_path(&final_dir, "tmp")?;
    let old_dir = crate::output::temp_path(&final_dir, "old")?;
    let written = (|| -> std::io::Result<Vec<PathBuf>> {
        std::fs::create_dir_all(&tmp_dir)?;
        for plot in &plots {
            std::fs::write(tmp_dir.join(&plot.file), &plot.svg)?;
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
    let page = dir.join(PAGE);
    write_atomic(&page, html::page(&data, &plots).as_bytes())
        .with_context(|| format!("cannot write {}", page.display()))?;
    Ok(Built {
        page,
        plots: plot_paths,
        recordings: data.recordings.len(),
    })
}

/// `laservs report DIR`: the plots and the page rebuilt from the files of a finished campaign.
pub fn rebuild(dir: &Path) -> anyhow::Result<Built> {
    let path = dir.join(SUMMARY);
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "cannot read {} (a campaign writes it last, when it has finished)",
            path.display()
        )
    })?;
    let summary: Value =
        serde_json::from_str(&text).with_context(|| format!("{} is not JSON", path.display()))?;
    build(dir, &summary)
}
