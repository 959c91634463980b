//! `laservs config`: the checks a run makes before its first trial, made and said one by one,
//! without running a trial or touching a file.

use super::plan::Overrides;
use super::table_run::prepare;
use crate::config::LoadedConfig;
use std::path::Path;

/// What each check found, in order, and the first error (after which no check is made).
pub struct Checks {
    pub lines: Vec<String>,
    pub error: Option<anyhow::Error>,
}

/// The checks of a run of `cfg` (read from `config_path`) with `over`.
pub fn checks(cfg: &LoadedConfig, config_path: &Path, over: &Overrides) -> Checks {
    let mut lines = vec![format!(
        "config: parsed{}",
        match cfg.edits.len() {
            0 => String::new(),
            n => format!(", with {n} command-line edit(s)"),
        }
    )];
    let error = run_checks(cfg, config_path, over, &mut lines).err();
    if let Some(e) = &error {
        lines.push(format!("FAILED: {e:#}"));
    }
    Checks { lines, error }
}

fn run_checks(
    cfg: &LoadedConfig,
    config_path: &Path,
    over: &Overrides,
    lines: &mut Vec<String>,
) -> anyhow::Result<()> {
    let located = |e: crate::config::ConfigError| e.in_file(config_path);
    let (plan, schema) = prepare(cfg, config_path, over).map_err(located)?;
    lines.push(format!(
        "plan: {} sweep point(s) x {} law(s) x {} trials per point, seed {}, backend {}",
        plan.points.len(),
        plan.controllers.len(),
        plan.trials,
        plan.seed,
        serde_json::to_value(plan.backend)?.as_str().unwrap_or("?"),
    ));
    conditioned(cfg, &plan, lines).map_err(located)?;
    let preparer = super::run::Preparer::new(cfg, &plan).map_err(located)?;
    let n = super::run::CHUNK.min(plan.trials);
    for p in 0..plan.points.len() {
        preparer.block(&schema, p, 0..n).map_err(located)?;
    }
    lines.push(format!(
        "trials: the first {n} of every point prepared: every draw admissible"
    ));
    let dir = &plan.out_dir;
    crate::output::check_directory(dir, "--out")?;
    let summary = dir.join(crate::report::SUMMARY);
    lines.push(if summary.is_file() {
        format!(
            "directory: {} holds a report; a run of another campaign there is refused without --force",
            dir.display()
        )
    } else {
        format!("directory: {} (no report there yet)", dir.display())
    });
    Ok(())
}

/// The pilot of the cones' rejection loops: each cone's acceptance and reach, then the floors.
fn conditioned(
    cfg: &LoadedConfig,
    plan: &super::plan::Plan,
    lines: &mut Vec<String>,
) -> Result<(), crate::config::ConfigError> {
    let pilots = super::conditioned::pilot(cfg, plan)?;
    for (p, point) in pilots.iter().enumerate() {
        for c in point {
            lines.push(format!(
                "conditioned draws: `{}` (point {p}) admits {:.1} % of its draws, reaching {:.1}° of {}° (pilot of {} trials)",
                c.key,
                100.0 * c.acceptance,
                c.pilot_widest_deg,
                c.cone_deg,
                c.pilot_trials
            ));
        }
    }
    super::conditioned::check(cfg, &pilots)
}
