//! The `laservs` binary. `main` only parses the command line and hands each subcommand's
//! arguments to its own function below, so that a subcommand reads top to bottom in one place
//! and adding one touches the enum, its `Args` struct and one function, not a shared `match`.

use clap::{Parser, Subcommand};
use laservs::internal::campaign::{self, plan::Overrides};
use laservs::internal::config::edit::Edit;
use laservs::internal::config::{Backend, LoadedConfig};
use laservs::internal::engine::Engine;
use laservs::internal::output::write_atomic;
use laservs::internal::simulate;
use laservs::internal::table::Format;
use std::path::{Path, PathBuf};

#[derive(Parser)]
#[command(
    name = "laservs",
    version,
    about = "Robustness of visual servo laws for laser steering"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

// The doc comments on the variants are the subcommands' help; the `Args` structs have plain
// comments so that the help text has one source.
#[derive(Subcommand)]
enum Command {
    /// Run a campaign: every trial of every sweep point for every controller; writes
    /// trials.parquet (or trials.csv), trajectories.mcap, plots/, index.html and summary.json to
    /// runs/<name>/ (or --out) and prints a table per point. A directory holding another
    /// campaign's report is refused unless --force.
    Run(RunArgs),
    /// Rebuild plots/ and index.html of a finished campaign from its summary.json, trial table
    /// and trajectories.mcap, without running any trial.
    Report(ReportArgs),
    /// Write the trial table of a finished campaign as CSV text (the 0.1 layout of `trials.csv`).
    Export(ExportArgs),
    /// Join the shards of a campaign (`run --shard I/N`) into its report: the same table and
    /// summary as the unsharded run; runs no trial.
    Merge(MergeArgs),
    /// Write a Slurm job array that runs the campaign's shards (`run --shard i/N --resume`)
    /// and a merge job after it, to DIR/slurm/; with --submit, submit both.
    Slurm(SlurmArgs),
    /// Say which shards of a campaign written by `slurm` are complete, queued or running,
    /// interrupted or missing, and whether it is merged.
    Status(StatusArgs),
    /// Re-run one trial of a campaign alone and print its draws and metrics.
    Replay(ReplayArgs),
    /// Run the same trials on the CPU reference and the GPU and compare them trial by trial;
    /// exits non-zero when agreement falls below the bounds.
    Check(CheckArgs),
    /// Measure which beliefs each law reads: perturb one at a time (every other belief exact,
    /// no noise) and count the trials whose trajectory changes, bitwise, on the CPU reference.
    Reads(ReadsArgs),
    /// Test the paper's claims: run every campaign they read, decide each claim's tests
    /// (stated in advance) and write DIR/claims.json and DIR/index.html beside the campaigns'
    /// reports.
    Claims(ClaimsArgs),
    /// Print the config as it would run (with --set and --sweep made) and the outcome of every
    /// check made before a trial runs, without running one. The output is itself a config.
    Config(ConfigArgs),
    /// Compare two reports of the same trials (same seed and trial count) under different
    /// conditions, law by law: the paired change in success (McNemar, Tango's interval) and in
    /// settle time and final error (Wilcoxon, Hodges–Lehmann shift), Holm-adjusted.
    Compare(CompareArgs),
    /// List the GPU adapters wgpu can see.
    Devices,
    /// Run the configured scenario once per controller, without perturbation, and print the metrics.
    Simulate(SimulateArgs),
}

/// The command line's edits of a config, for `run` and `config`.
#[derive(clap::Args)]
struct EditArgs {
    /// Set any key of the config, dotted as in docs/guide.md (`camera[1].f` for one of the
    /// [[camera]] tables): VALUE in TOML syntax (a number, "text", [a, list], or an inline table
    /// such as `{ uniform = [0.0, 5.0] }`), a bare word read as a string. Repeatable; made in
    /// order, before any --sweep. The same as editing the file.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Sweep KEY over these values: replaces the config's [[sweep]] on KEY, or adds one.
    /// Repeatable.
    #[arg(long = "sweep", value_name = "KEY=V1,V2,...")]
    sweeps: Vec<String>,
}

impl EditArgs {
    fn edits(self) -> Vec<Edit> {
        let sets = self.sets.into_iter().map(Edit::Set);
        sets.chain(self.sweeps.into_iter().map(Edit::Sweep))
            .collect()
    }
}

// Arguments of `compare`.
#[derive(clap::Args)]
struct CompareArgs {
    /// The report of the first condition (a directory `run` wrote).
    a: PathBuf,
    /// The report of the second condition; changes are B − A.
    b: PathBuf,
    /// Also write the comparison as JSON to this file.
    #[arg(long)]
    json: Option<PathBuf>,
}

// Arguments of `config`.
#[derive(clap::Args)]
struct ConfigArgs {
    /// The config (TOML).
    config: PathBuf,
    #[command(flatten)]
    edits: EditArgs,
    /// Overrides campaign.trials.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    trials: Option<u32>,
    /// Overrides campaign.seed.
    #[arg(long)]
    seed: Option<u64>,
}

// Arguments of `reads`.
#[derive(clap::Args)]
struct ReadsArgs {
    /// The config (TOML) of the rig; give it start and target cones so that trials differ.
    config: PathBuf,
    /// Trials per law and probe (seeds 0 … N − 1).
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u32).range(1..))]
    trials: u32,
}

// Arguments of `claims`.
#[derive(clap::Args)]
struct ClaimsArgs {
    /// Trials per point of every campaign (default: each campaign's own).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    trials: Option<u32>,
    /// Output directory.
    #[arg(long, default_value = "reports/claims")]
    out: PathBuf,
    #[arg(long, value_enum, default_value_t = BackendArg::Auto)]
    backend: BackendArg,
    /// No progress bars.
    #[arg(long)]
    quiet: bool,
}

// Arguments of `run`.
#[derive(clap::Args)]
struct RunArgs {
    /// The config (TOML) of the campaign or scenario, e.g. configs/robustness.toml.
    config: PathBuf,
    #[command(flatten)]
    edits: EditArgs,
    /// Output directory (default: runs/<campaign.name> under the working directory, never the
    /// repository's committed reports/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the report of another campaign (other config, seed or trials) that the output
    /// directory holds; without it, such a run is refused and nothing is changed. The same
    /// campaign is always rerun in place.
    #[arg(long, conflicts_with = "resume")]
    force: bool,
    /// Trials per controller and sweep point (overrides campaign.trials; at least 1).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    trials: Option<u32>,
    /// The first N trials of each point recorded for every controller, besides each one's
    /// worst (overrides campaign.record).
    #[arg(long, value_name = "N")]
    record: Option<u32>,
    /// Overrides campaign.seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Overrides campaign.backend.
    #[arg(long, value_enum)]
    backend: Option<BackendArg>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// The trial table's format (overrides campaign.table; default parquet).
    #[arg(long, value_enum)]
    table: Option<Format>,
    /// Run shard I of N (0 <= I < N): trials [I*T/N, (I+1)*T/N) of every point, T =
    /// campaign.trials; `merge` joins the N shard directories into the campaign's report.
    #[arg(long, value_name = "I/N")]
    shard: Option<campaign::plan::Shard>,
    /// Continue the run that the output directory holds (killed, or cancelled) from its last
    /// complete part; refused when the directory holds another campaign. Without a run to
    /// continue, the run starts afresh.
    #[arg(long)]
    resume: bool,
}

// Arguments of `slurm`.
#[derive(clap::Args)]
struct SlurmArgs {
    /// The config (TOML) of the campaign, e.g. configs/robustness.toml.
    config: PathBuf,
    /// Passed to every shard, as `run` takes them.
    #[command(flatten)]
    edits: EditArgs,
    /// Shards, one array task each (at most the cluster's MaxArraySize).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    shards: u32,
    /// The campaign's directory: DIR/slurm/ (scripts, logs, jobs.json), DIR/shards/<i>/,
    /// and the merged report in DIR.
    #[arg(long)]
    out: PathBuf,
    /// sbatch --partition.
    #[arg(long)]
    partition: Option<String>,
    /// sbatch --time (e.g. 02:00:00).
    #[arg(long)]
    time: Option<String>,
    /// sbatch --gpus-per-task of the array tasks (needs GRES on the cluster).
    #[arg(long)]
    gpus_per_task: Option<u32>,
    /// sbatch --cpus-per-task.
    #[arg(long)]
    cpus_per_task: Option<u32>,
    /// sbatch --account.
    #[arg(long)]
    account: Option<String>,
    /// At most this many array tasks at once (--array=0-(N-1)%K).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    max_running: Option<u32>,
    /// Submit the array and the merge (sbatch), the merge after the array.
    #[arg(long)]
    submit: bool,
    /// Submit again only the shards that are neither complete nor queued, and the merge.
    #[arg(long, conflicts_with = "submit")]
    resubmit: bool,
    /// Trials per controller and sweep point, for every shard (overrides campaign.trials).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    trials: Option<u32>,
    /// Overrides campaign.seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Overrides campaign.backend.
    #[arg(long, value_enum)]
    backend: Option<BackendArg>,
    /// The trial table's format (overrides campaign.table).
    #[arg(long, value_enum)]
    table: Option<Format>,
}

// Arguments of `status`.
#[derive(clap::Args)]
struct StatusArgs {
    /// The campaign's directory (`slurm --out DIR`).
    dir: PathBuf,
}

// Arguments of `merge`.
#[derive(clap::Args)]
struct MergeArgs {
    /// Where to write the merged report (as `run --out` would).
    out: PathBuf,
    /// The directories the shards of one campaign wrote (`run --shard I/N --out DIR`), in any
    /// order.
    #[arg(required = true)]
    shards: Vec<PathBuf>,
    /// Replace the report of another campaign that OUT holds.
    #[arg(long)]
    force: bool,
}

// Arguments of `export`.
#[derive(clap::Args)]
struct ExportArgs {
    /// The directory of a finished campaign (what `run` wrote, e.g. reports/robustness).
    dir: PathBuf,
    /// Write DIR/trials.csv (or the file given with --out).
    #[arg(long, required = true)]
    csv: bool,
    /// Where to write the CSV (default DIR/trials.csv).
    #[arg(long)]
    out: Option<PathBuf>,
}

// Arguments of `report`.
#[derive(clap::Args)]
struct ReportArgs {
    /// The directory of a finished campaign (what `run` wrote, e.g. reports/robustness).
    dir: PathBuf,
}

// Arguments of `replay`.
#[derive(clap::Args)]
struct ReplayArgs {
    /// The config (TOML) of the campaign or scenario, e.g. configs/robustness.toml, or the
    /// directory of its report (e.g. runs/robustness): its config.toml, the config as run with
    /// the run's overrides, is read.
    config: PathBuf,
    /// The trial's index, from 0 (trial I is the last of `run --trials I+1`).
    #[arg(long)]
    trial: u32,
    /// The controller (law) to run it with, e.g. `epipolar`.
    #[arg(long)]
    controller: String,
    /// Sweep point (default 0).
    #[arg(long, default_value_t = 0)]
    point: usize,
    /// Overrides campaign.seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Overrides campaign.backend (metrics and trajectory come from it).
    #[arg(long, value_enum)]
    backend: Option<BackendArg>,
    /// Write draws, metrics, trajectory and the resolved scenario as JSON to this file.
    #[arg(long)]
    json: Option<PathBuf>,
}

// Arguments of `check`.
#[derive(clap::Args)]
struct CheckArgs {
    /// The config (TOML) of the campaign or scenario, e.g. configs/robustness.toml.
    config: PathBuf,
    /// Trials per sweep point (default: campaign.trials, at most 10000; at least 1).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    trials: Option<u32>,
    /// Overrides campaign.seed.
    #[arg(long)]
    seed: Option<u64>,
}

// Arguments of `simulate`.
#[derive(clap::Args)]
struct SimulateArgs {
    /// The config (TOML) of the campaign or scenario, e.g. configs/robustness.toml.
    config: PathBuf,
    /// Also write metrics and full trajectories as JSON to this file.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Seed of the sensor noise and of any distributions (trial 0 is drawn).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Where the metrics and trajectories come from.
    #[arg(long, value_enum, default_value = "cpu")]
    backend: BackendArg,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum BackendArg {
    Auto,
    Gpu,
    Cpu,
}

impl From<BackendArg> for Backend {
    fn from(b: BackendArg) -> Self {
        match b {
            BackendArg::Auto => Backend::Auto,
            BackendArg::Gpu => Backend::Gpu,
            BackendArg::Cpu => Backend::Cpu,
        }
    }
}

/// Parses and dispatches; every error, whichever subcommand, is printed the same way here.
fn main() -> std::process::ExitCode {
    // SAFETY: first thing in `main`, before any other thread exists.
    unsafe { laservs::internal::gpu::device::private_runtime_dir() };
    let result = match Cli::parse().command {
        Command::Run(args) => run(args),
        Command::Report(args) => report(args),
        Command::Export(args) => export(args),
        Command::Merge(args) => merge(args),
        Command::Slurm(args) => slurm(args),
        Command::Status(args) => status(args),
        Command::Replay(args) => replay(args),
        Command::Check(args) => check(args),
        Command::Reads(args) => reads(args),
        Command::Claims(args) => claims(args),
        Command::Config(args) => config(args),
        Command::Compare(args) => compare(args),
        Command::Devices => devices(),
        Command::Simulate(args) => simulate(args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn located<T>(
    path: &Path,
    r: Result<T, laservs::internal::config::ConfigError>,
) -> anyhow::Result<T> {
    r.map_err(|e| e.in_file(path))
}

fn write_json(path: &Path, doc: &serde_json::Value) -> anyhow::Result<()> {
    let text = serde_json::to_string_pretty(doc)?;
    write_atomic(path, text.as_bytes()).map_err(|e| anyhow::anyhow!("{e} (--json)"))
}

fn export(args: ExportArgs) -> anyhow::Result<()> {
    debug_assert!(args.csv, "clap requires --csv");
    let out = args
        .out
        .unwrap_or_else(|| args.dir.join(Format::Csv.file()));
    laservs::internal::table::export_csv(&args.dir, &out)?;
    println!("wrote {}", out.display());
    Ok(())
}

fn run(args: RunArgs) -> anyhow::Result<()> {
    let RunArgs {
        config,
        edits,
        out,
        trials,
        record,
        seed,
        threads,
        backend,
        quiet,
        table,
        shard,
        resume,
        force,
    } = args;
    if let Some(n) = threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()?;
    }
    let cfg = LoadedConfig::read_with(&config, &edits.edits())?;
    let over = Overrides {
        out,
        trials,
        record,
        seed,
        backend: backend.map(Backend::from),
        table,
        shard,
        resume,
        force,
        watch: None,
    };
    if over.shard.is_some() {
        let done = campaign::shard::run(&cfg, &config, &over, quiet)?;
        let m = &done.manifest;
        println!(
            "shard {}/{}: trials {}..{} of {} points, {} rows, {} recorded trials; wrote {}",
            m.shard.index,
            m.shard.count,
            m.first,
            m.end,
            m.campaign.points,
            m.rows,
            done.recorded,
            done.dir.display()
        );
        return Ok(());
    }
    let report = campaign::run(&cfg, &config, &over, quiet)?;
    print_report(&report);
    Ok(())
}

/// `laservs config`: the config as run, then every check's outcome as comments, so that the
/// output is a config too.
fn config(args: ConfigArgs) -> anyhow::Result<()> {
    let ConfigArgs {
        config,
        edits,
        trials,
        seed,
    } = args;
    let cfg = LoadedConfig::read_with(&config, &edits.edits())?;
    let over = Overrides {
        trials,
        seed,
        ..Overrides::default()
    };
    let as_run =
        campaign::as_run::of_config(&cfg, &campaign::identity::ShardOverrides::of(&cfg, &over))?;
    print!("{as_run}");
    let checks = campaign::checks(&cfg, &config, &over);
    println!("\n# laservs config: the checks made before any trial");
    for line in &checks.lines {
        println!("# {line}");
    }
    match checks.error {
        None => Ok(()),
        Some(e) => Err(e),
    }
}

fn compare(args: CompareArgs) -> anyhow::Result<()> {
    let c = laservs::internal::compare::compare(&args.a, &args.b)?;
    print!("{}", laservs::internal::compare::text(&c));
    if let Some(path) = args.json {
        write_json(&path, &serde_json::to_value(&c)?)?;
    }
    Ok(())
}

fn merge(args: MergeArgs) -> anyhow::Result<()> {
    let MergeArgs { out, shards, force } = args;
    let report = campaign::shard::merge(&out, &shards, force)?;
    print_report(&report);
    Ok(())
}

/// What `run` and `merge` print: a table per point and the files written.
fn print_report(report: &campaign::Report) {
    eprintln!(
        "{} trials x {} controllers x {} points",
        report.plan.trials,
        report.plan.controllers.len(),
        report.plan.points.len()
    );
    for t in &report.tables {
        println!("{t}");
    }
    if let Some(t) = &report.summary.tune_gain {
        println!("{}", campaign::tune::table(t));
    }
    println!(
        "wrote {}, {} recorded trials in {}, {} plots (SVG and PDF), {} and {}",
        report.table.display(),
        report.report.recordings,
        report
            .plan
            .out_dir
            .join(laservs::internal::report::recording::FILE)
            .display(),
        report.report.plots.len(),
        report.report.page.display(),
        report.summary_json.display()
    );
}

fn slurm(args: SlurmArgs) -> anyhow::Result<()> {
    let SlurmArgs {
        config,
        edits,
        shards,
        out,
        partition,
        time,
        gpus_per_task,
        cpus_per_task,
        account,
        max_running,
        submit,
        resubmit,
        trials,
        seed,
        backend,
        table,
    } = args;
    let opts = laservs::internal::slurm::Options {
        shards,
        out,
        partition,
        time,
        gpus_per_task,
        cpus_per_task,
        account,
        max_running,
        trials,
        seed,
        backend: backend.map(Backend::from),
        table,
        edits: edits.edits(),
    };
    laservs::internal::slurm::write(&config, &opts)?;
    let sdir = laservs::internal::slurm::slurm_dir(&opts.out);
    println!(
        "wrote {} and {}",
        sdir.join("run.sbatch").display(),
        sdir.join("merge.sbatch").display()
    );
    if !(submit || resubmit) {
        println!(
            "submit them with `laservs slurm ... --submit`, or by hand: sbatch {}, then sbatch --dependency=afterok:<its id> {}",
            sdir.join("run.sbatch").display(),
            sdir.join("merge.sbatch").display()
        );
        return Ok(());
    }
    let s = laservs::internal::slurm::submit(&opts, resubmit)?;
    match &s.array {
        Some(a) => println!("submitted shards {} as job array {a}", s.tasks),
        None => println!("no shard to submit"),
    }
    println!("submitted the merge as job {} (after the shards)", s.merge);
    println!(
        "watch them: squeue -j {}; laservs status {}; logs in {}",
        s.array
            .iter()
            .chain([&s.merge])
            .cloned()
            .collect::<Vec<_>>()
            .join(","),
        opts.out.display(),
        sdir.join("logs").display()
    );
    Ok(())
}

fn status(args: StatusArgs) -> anyhow::Result<()> {
    let StatusArgs { dir } = args;
    let st = laservs::internal::slurm::status(&dir)?;
    for (i, s) in st.shards.iter().enumerate() {
        println!("shard {i}: {}", s.describe());
    }
    let complete = st
        .shards
        .iter()
        .filter(|s| **s == laservs::internal::slurm::ShardState::Complete)
        .count();
    println!(
        "{complete} of {} shards complete; merge: {}",
        st.shards.len(),
        st.merge
    );
    if st.shards.iter().any(|s| s.needs_submission()) {
        println!("submit the missing ones with `laservs slurm CONFIG ... --resubmit`");
    }
    Ok(())
}

fn reads(args: ReadsArgs) -> anyhow::Result<()> {
    let cfg = LoadedConfig::read(&args.config)?;
    let r = laservs::internal::claims::reads::measure(
        &cfg,
        &laservs::internal::claims::reads::PROBES,
        args.trials,
    )
    .map_err(anyhow::Error::msg)?;
    print!("{}", r.table());
    Ok(())
}

fn claims(args: ClaimsArgs) -> anyhow::Result<()> {
    use laservs::internal::claims::run;
    let report = run::run(&run::Options {
        out: args.out.clone(),
        trials: args.trials,
        backend: args.backend.into(),
        quiet: args.quiet,
    })?;
    print!("{}", run::markdown(&report));
    println!(
        "wrote {} and {} ({} campaigns on {}, {:.1} s)",
        args.out.join(run::FILE).display(),
        args.out.join("index.html").display(),
        report.campaigns.len(),
        report.backend,
        report.elapsed_s
    );
    Ok(())
}

fn report(args: ReportArgs) -> anyhow::Result<()> {
    let ReportArgs { dir } = args;
    let built = laservs::internal::report::rebuild(&dir)?;
    println!(
        "wrote {} plots (SVG and PDF) in {} and {} from {} recorded trials",
        built.plots.len(),
        dir.join(laservs::internal::report::PLOTS).display(),
        built.page.display(),
        built.recordings
    );
    Ok(())
}

/// `path`, or where `path` is a report's directory, the config as run that it holds.
fn config_of_report(path: PathBuf) -> anyhow::Result<PathBuf> {
    if !path.is_dir() {
        return Ok(path);
    }
    let file = path.join(campaign::as_run::FILE);
    anyhow::ensure!(
        file.is_file(),
        "{} is a directory without {}, the config as run (a report older than that file): give the config file instead",
        path.display(),
        campaign::as_run::FILE
    );
    Ok(file)
}

fn replay(args: ReplayArgs) -> anyhow::Result<()> {
    let ReplayArgs {
        config,
        trial,
        controller,
        point,
        seed,
        backend,
        json,
    } = args;
    let config = config_of_report(config)?;
    let cfg = LoadedConfig::read(&config)?;
    let over = Overrides {
        seed,
        backend: backend.map(Backend::from),
        ..Overrides::default()
    };
    let done = campaign::replay::replay_named(&cfg, &config, &over, (point, trial), &controller)?;
    if let Some(trials) = done.past_end {
        eprintln!(
            "note: trial {trial} is past the campaign's {trials} trials (campaign.trials): it is the last trial that `run --trials {}` would run",
            u64::from(trial) + 1
        );
    }
    eprintln!("backend: {}", done.backend);
    let (r, law) = (&done.replay, done.law);
    match &r.design_run {
        Some(run) => println!("point {point}, trial {trial} ({run}), {law}"),
        None => println!("point {point}, trial {trial}, {law}"),
    }
    for (k, v) in &r.draws {
        println!("  {k} = {v}");
    }
    println!("{}", serde_json::to_string_pretty(&r.metrics)?);
    if let Some(path) = json {
        write_json(&path, &campaign::replay::to_json(r, point, law))?;
    }
    Ok(())
}

fn simulate(args: SimulateArgs) -> anyhow::Result<()> {
    let SimulateArgs {
        config,
        json,
        seed,
        backend,
    } = args;
    let cfg = LoadedConfig::read(&config)?;
    let sim = simulate::on_backend(&cfg, &config, seed, backend.into(), json.is_some())?;
    if !matches!(sim.engine, Engine::Cpu) {
        eprintln!("backend: {}", sim.engine.describe());
    }
    print!("{}", simulate::table(&sim.runs));
    if let Some(path) = json {
        let doc = simulate::to_json(&sim.runs, sim.cameras, sim.engine.name());
        write_json(&path, &doc)?;
    }
    Ok(())
}

fn check(args: CheckArgs) -> anyhow::Result<()> {
    let CheckArgs {
        config,
        trials,
        seed,
    } = args;
    let cfg = LoadedConfig::read(&config)?;
    let over = Overrides {
        seed,
        ..Overrides::default()
    };
    let mut plan = located(&config, campaign::plan::plan(&cfg, &config, &over))?;
    plan.trials = trials.unwrap_or(plan.trials.min(10_000));
    let gpu = Engine::select(Backend::Gpu).map_err(anyhow::Error::msg)?;
    eprintln!("comparing cpu (f64 reference) with {}", gpu.describe());
    let bar = campaign::progress_bar(u64::from(plan.trials) * plan.points.len() as u64, false);
    let comparison =
        laservs::internal::check::compare_backends(&cfg, &plan, &gpu, 1.0, &|n| bar.inc(n))?;
    bar.finish_and_clear();
    let tol = comparison.tolerance_px;
    print!("{}", comparison.result.report(tol));
    if !comparison.result.passes() {
        anyhow::bail!("the backends disagree beyond the bounds");
    }
    Ok(())
}

// `devices` takes no arguments, so it has no `Args` struct.
fn devices() -> anyhow::Result<()> {
    let adapters = laservs::internal::gpu::device::adapters();
    if adapters.is_empty() {
        println!("no adapters (install mesa-vulkan-drivers for a software Vulkan device)");
    }
    for a in &adapters {
        let kind = if laservs::internal::gpu::device::is_hardware(a) {
            "hardware"
        } else {
            "software"
        };
        println!("{kind}: {}", laservs::internal::gpu::device::describe(a));
    }
    Ok(())
}
