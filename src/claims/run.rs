//! `laservs claims`: runs every campaign the claims read, decides every test, and writes
//! `claims.json` (typed: [`ClaimsReport`]) and `index.html` beside the campaigns' own reports.

use super::catalogue::{self, CAMPAIGNS, Campaign, NOMINAL};
use super::criterion::{self, ALPHA, Criterion, Measured, Outcome, Statistic, Verdict};
use super::evidence;
pub use super::report::{CampaignRun, ClaimResult, ClaimsReport, FILE, TestResult};
use crate::campaign::plan::Overrides;
use crate::config::{Backend, LoadedConfig};
use crate::cpu::trial::StepRecord;
use crate::engine::Engine;
use crate::model::Law;
use crate::output::write_atomic;
use crate::schema::summary::Summary;
use anyhow::{Context, anyhow};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

pub struct Options {
    pub out: PathBuf,
    pub trials: Option<u32>,
    pub backend: Backend,
    pub quiet: bool,
}

/// What a campaign left for the tests to read.
enum Ran {
    Nominal {
        runs: BTreeMap<Law, (Vec<StepRecord>, bool)>,
        tolerance_px: f64,
        backend: String,
    },
    Campaign {
        dir: PathBuf,
        summary: Box<Summary>,
    },
    /// The compiled program: each law function's arithmetic ([`super::operations`]).
    Program {
        counts: std::collections::HashMap<Law, u64>,
    },
}

impl Ran {
    fn backend(&self) -> &str {
        match self {
            Ran::Nominal { backend, .. } => backend,
            Ran::Campaign { summary, .. } => &summary.backend,
            // Counted in the WGSL, which both backends mirror.
            Ran::Program { .. } => "program",
        }
    }
}

fn run_nominal(
    c: &Campaign,
    cfg: &LoadedConfig,
    engine: &Engine,
) -> anyhow::Result<(Ran, CampaignRun)> {
    let started = std::time::Instant::now();
    let (sc, laws) = crate::simulate::prepare(cfg, 0).map_err(|e| anyhow!("{}: {e}", c.path))?;
    let runs = crate::simulate::run(&sc, &laws, engine, true)?;
    let ran = Ran::Nominal {
        runs: runs
            .into_iter()
            .map(|r| (r.law, (r.trajectory, r.metrics.failure.ends_trial())))
            .collect(),
        tolerance_px: sc.sim.tolerance_px,
        backend: engine.name().into(),
    };
    let info = CampaignRun {
        name: c.name.into(),
        config: c.path.into(),
        config_hash: crate::campaign::config_hash(c.source),
        seed: 0,
        trials: 1,
        points: 1,
        backend: engine.name().into(),
        report: None,
        elapsed_s: started.elapsed().as_secs_f64(),
    };
    Ok((ran, info))
}

fn run_campaign(
    c: &Campaign,
    cfg: &LoadedConfig,
    path: &Path,
    opts: &Options,
    engine_for: crate::campaign::EngineFor,
) -> anyhow::Result<(Ran, CampaignRun)> {
    let started = std::time::Instant::now();
    let dir = opts.out.join(c.name);
    let over = Overrides {
        out: Some(dir.clone()),
        trials: opts.trials.or(c.trials),
        record: Some(0),
        backend: Some(opts.backend),
        // `claims` owns its campaigns' directories: a run at another --trials replaces them.
        force: true,
        ..Default::default()
    };
    let report = crate::campaign::run_on(cfg, path, &over, opts.quiet, engine_for)
        .with_context(|| format!("campaign `{}` ({})", c.name, c.path))?;
    let s = report.summary;
    let info = CampaignRun {
        name: c.name.into(),
        config: c.path.into(),
        config_hash: s.config_hash.clone(),
        seed: s.seed,
        trials: s.trials,
        points: s.points.len(),
        backend: s.backend.clone(),
        report: Some(format!("{}/index.html", c.name)),
        elapsed_s: started.elapsed().as_secs_f64(),
    };
    Ok((
        Ran::Campaign {
            dir,
            summary: Box::new(s),
        },
        info,
    ))
}

fn measure(
    criterion: &Criterion,
    ran: &Ran,
    all: &BTreeMap<&str, Ran>,
) -> anyhow::Result<Measured> {
    fn arm<'a>(r: &'a Ran, criterion: &Criterion) -> anyhow::Result<evidence::Results<'a>> {
        match r {
            Ran::Campaign { dir, summary } => Ok(evidence::Results { dir, summary }),
            _ => Err(anyhow!("{criterion:?} needs a campaign")),
        }
    }
    match (criterion, ran) {
        (Criterion::Pending { .. }, _) => Ok(Measured::default()),
        (
            Criterion::Bound { law, statistic, .. },
            Ran::Nominal {
                runs, tolerance_px, ..
            },
        ) => {
            let (steps, failed) = runs
                .get(law)
                .ok_or_else(|| anyhow!("the nominal run has no law {law}"))?;
            evidence::nominal(*statistic, steps, *failed, *tolerance_px)
        }
        (Criterion::Bound { at, law, .. }, Ran::Campaign { summary, .. }) => {
            evidence::success_rate(summary, at, *law)
        }
        (
            Criterion::Bound {
                law,
                statistic: Statistic::OperationRatio { than },
                ..
            },
            Ran::Program { counts },
        ) => evidence::operation_ratio(counts, *law, *than),
        (Criterion::Bound { .. }, Ran::Program { .. }) => {
            Err(anyhow!("the program gives operation ratios only"))
        }
        (Criterion::Identical { law, from, to, .. }, _) => {
            let a = arm(ran, criterion)?;
            evidence::identical(a.dir, a.summary, *law, from, to)
        }
        (
            Criterion::Paired {
                against,
                at,
                better,
                worse,
                on,
                ..
            },
            _,
        ) => {
            let other = match against {
                Some(name) => all
                    .get(name.as_str())
                    .ok_or_else(|| anyhow!("campaign `{name}` did not run"))?,
                None => ran,
            };
            evidence::paired(
                arm(ran, criterion)?,
                arm(other, criterion)?,
                at,
                *better,
                *worse,
                *on,
            )
        }
    }
}

/// Decides every claim from the campaigns that ran: measures each test, adjusts every paired
/// test's p by Holm across all claims, then gives outcomes and verdicts.
fn decide(ran: &BTreeMap<&str, Ran>) -> anyhow::Result<Vec<ClaimResult>> {
    let mut claims: Vec<ClaimResult> = Vec::new();
    for claim in catalogue::claims() {
        let mut tests = Vec::new();
        for t in claim.tests {
            let source = catalogue::campaign_of(&t.criterion)
                .map(|name| {
                    ran.get(name)
                        .ok_or_else(|| anyhow!("campaign `{name}` did not run"))
                })
                .transpose()?;
            let measured = match source {
                Some(r) => measure(&t.criterion, r, ran)
                    .with_context(|| format!("claim {}: {}", claim.id, t.says))?,
                None => Measured::default(),
            };
            tests.push(TestResult {
                says: t.says,
                criterion: t.criterion,
                measured,
                outcome: Outcome::Pending,
                backend: source.map(|r| r.backend().to_string()),
            });
        }
        claims.push(ClaimResult {
            id: claim.id,
            title: claim.title.into(),
            quote: claim.quote.into(),
            section: claim.section.into(),
            note: claim.note.into(),
            verdict: Verdict::Pending,
            tests,
        });
    }
    finish(&mut claims);
    Ok(claims)
}

/// Holm across every paired test, then each test's outcome and each claim's verdict.
pub fn finish(claims: &mut [ClaimResult]) {
    let mut paired: Vec<&mut Measured> = claims
        .iter_mut()
        .flat_map(|c| c.tests.iter_mut())
        .filter(|t| matches!(t.criterion, Criterion::Paired { .. }))
        .map(|t| &mut t.measured)
        .collect();
    criterion::adjust(&mut paired);
    for c in claims.iter_mut() {
        for t in &mut c.tests {
            t.outcome = criterion::outcome(&t.criterion, &t.measured);
        }
        let outcomes: Vec<Outcome> = c.tests.iter().map(|t| t.outcome).collect();
        c.verdict = criterion::verdict(&outcomes);
    }
}

/// Runs every campaign into `opts.out`, decides the claims, writes `claims.json` and
/// `index.html` (each atomically, `claims.json` last).
pub fn run(opts: &Options) -> anyhow::Result<ClaimsReport> {
    run_on(opts, &Engine::select)
}

/// [`run`] with every campaign on the engine `engine_for` gives ([`crate::campaign::EngineFor`]).
pub fn run_on(
    opts: &Options,
    engine_for: crate::campaign::EngineFor,
) -> anyhow::Result<ClaimsReport> {
    let started = std::time::Instant::now();
    let engine = engine_for(opts.backend)?;
    let configs = opts.out.join("configs");
    std::fs::create_dir_all(&configs)
        .with_context(|| format!("cannot create {}", configs.display()))?;
    let mut ran = BTreeMap::new();
    let mut infos = Vec::new();
    for c in &CAMPAIGNS {
        if !opts.quiet {
            eprintln!("claims: campaign `{}` ({})", c.name, c.path);
        }
        let path = configs.join(format!("{}.toml", c.name));
        write_atomic(&path, c.source.as_bytes())?;
        let cfg = LoadedConfig::parse(c.source).map_err(|e| anyhow!("{}: {e}", c.path))?;
        let (r, info) = if c.name == NOMINAL {
            run_nominal(c, &cfg, &engine)?
        } else {
            run_campaign(c, &cfg, &path, opts, engine_for)?
        };
        ran.insert(c.name, r);
        infos.push(info);
    }
    ran.insert(
        catalogue::PROGRAM,
        Ran::Program {
            counts: super::operations::of_laws(),
        },
    );
    let claims = decide(&ran)?;
    let report = ClaimsReport {
        version: env!("CARGO_PKG_VERSION").into(),
        backend: engine.name().into(),
        adapter: engine.adapter(),
        trials_override: opts.trials,
        alpha: ALPHA,
        elapsed_s: started.elapsed().as_secs_f64(),
        campaigns: infos,
        claims,
    };
    write_atomic(
        &opts.out.join("index.html"),
        super::page::html(&report).as_bytes(),
    )?;
    write_atomic(
        &opts.out.join(FILE),
        serde_json::to_string_pretty(&report)?.as_bytes(),
    )?;
    Ok(report)
}

/// The verdicts as a Markdown table (docs/claims.md's findings are this table, checked by a test).
pub fn markdown(report: &ClaimsReport) -> String {
    let mut out =
        String::from("| claim | verdict | tests held | what decided it |\n|---|---|---|---|\n");
    for c in &report.claims {
        let decided: Vec<&TestResult> = c
            .tests
            .iter()
            .filter(|t| t.outcome != Outcome::Pending)
            .collect();
        let held = decided
            .iter()
            .filter(|t| t.outcome == Outcome::Holds)
            .count();
        let pending = c.tests.len() - decided.len();
        let held = if pending > 0 {
            format!("{held}/{} ({pending} pending)", decided.len())
        } else {
            format!("{held}/{}", decided.len())
        };
        out += &format!(
            "| {}. {} | **{}** | {} | {} |\n",
            c.id,
            c.title,
            c.verdict.name(),
            held,
            decisive(c)
        );
    }
    out
}

/// The first test that did not hold (or, when all held, the first test), in one phrase.
fn decisive(c: &ClaimResult) -> String {
    let t = c
        .tests
        .iter()
        .find(|t| matches!(t.outcome, Outcome::Fails | Outcome::Inconclusive))
        .or_else(|| c.tests.iter().find(|t| t.outcome != Outcome::Pending))
        .or(c.tests.first());
    match t {
        Some(t) => format!("{}: {}", t.says, super::page::numbers(t)),
        None => String::new(),
    }
}

/// Reads a `claims.json`.
pub fn read(path: &Path) -> anyhow::Result<ClaimsReport> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not a claims report", path.display()))
}
