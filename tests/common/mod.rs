//! Helpers shared by the integration tests.
#![allow(dead_code)]

pub mod harness;

use laservs::internal::campaign;
use laservs::internal::config::{Backend, LoadedConfig};
use laservs::internal::model::Law;
use laservs::internal::resolve::Calibration;
use laservs::internal::scenario::Scenario;

/// `configs/rotation_sweep.toml` (five sweep points, four laws, every error class) made small
/// for the shard, resume and Slurm tests: row groups of 8 trials (so that a run has many parts
/// and shard boundaries cut groups), the first 10 trials recorded (so that recorded trials
/// cross shard boundaries), 300 steps.
#[allow(dead_code)]
pub fn small_rotation_sweep() -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/rotation_sweep.toml");
    std::fs::read_to_string(path)
        .unwrap()
        .replacen(
            "trials = 500",
            "trials = 500\nrecord = 10\nrow_group_trials = 8",
            1,
        )
        .replacen("steps = 1000", "steps = 300", 1)
}

/// [`small_rotation_sweep`] written to `dir/rotation_sweep.toml`, for the binary.
#[allow(dead_code)]
pub fn small_rotation_sweep_file(dir: &std::path::Path) -> std::path::PathBuf {
    let file = dir.join("rotation_sweep.toml");
    std::fs::write(&file, small_rotation_sweep()).unwrap();
    file
}

/// The rows of a CSV table, each a map from column name to cell.
pub fn csv_rows(path: &std::path::Path) -> Vec<std::collections::HashMap<String, String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    r.records()
        .map(|rec| {
            header
                .iter()
                .cloned()
                .zip(rec.unwrap().iter().map(String::from))
                .collect()
        })
        .collect()
}

/// The stdout of a command that must have succeeded; its stderr otherwise.
pub fn stdout_of_success(out: &std::process::Output) -> String {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout.clone()).unwrap()
}

/// (law, e_0, e(0.1 s), e(1 s), straightness, t90).
pub type Reference = (Law, f64, f64, f64, f64, f64);

/// (law, e_0, e(0.1 s), e(1 s), straightness, t90) of the reference rig (`configs/paper.toml`),
/// as the reference model gives them (docs/model.md, "Reference numbers"; an implementation
/// independent of this one computed them).
pub const REFERENCE_TABLE: [Reference; 7] = [
    (Law::Standard, 221.089, 80.8897, 9.537e-3, 0.0, 0.230),
    (Law::Alternate, 221.089, 80.8897, 9.537e-3, 0.0, 0.230),
    (Law::Epipolar, 221.089, 82.5707, 1.177e-2, 0.2122, 0.234),
    (
        Law::EpipolarPrinted,
        221.089,
        133.6603,
        2.294,
        6.9677,
        0.491,
    ),
    (Law::Trifocal, 221.089, 86.8088, 1.069e-2, 0.8009, 0.240),
    (Law::StandardDesired, 221.089, 92.6351, 1.205e-2, 0.0, 0.250),
    (Law::StandardMean, 221.089, 86.0920, 1.061e-2, 0.0, 0.239),
];

/// configs/paper.toml with every law of the registry as its controllers.
pub fn paper_with_every_law() -> String {
    with_controllers(&paper_source(), &Law::ALL)
}

/// `source` with `laws` as its controllers.
pub fn with_controllers(source: &str, laws: &[Law]) -> String {
    let line = source
        .lines()
        .find(|l| l.starts_with("controllers = "))
        .expect("the config lists its controllers");
    let names: Vec<String> = laws.iter().map(|l| format!("\"{l}\"")).collect();
    source.replacen(line, &format!("controllers = [{}]", names.join(", ")), 1)
}

/// A config built on configs/paper.toml (`source`) with its start and target drawn on 8°
/// cones instead.
pub fn paper_on_cones(source: &str) -> String {
    let out = source
        .replacen("start = [-0.12, 0.10, 1.0]\n", "", 1)
        .replacen("target = [0.10, -0.08, 1.0]\n", "", 1)
        .replacen(
            "[sensor]",
            "[scenario]\nstart_cone_deg = 8\ntarget_cone_deg = 8\n\n[sensor]",
            1,
        );
    assert!(out.contains("start_cone_deg") && !out.contains("start = "));
    out
}

/// Runs `laservs ARGS` in `dir` and returns its standard output; a failure panics with its
/// standard error.
pub fn laservs_in(dir: &std::path::Path, args: &[&str]) -> String {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_laservs"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    stdout_of_success(&out)
}

/// `config` (written to `dir/NAME.toml`) run on the CPU at `trials` into `dir/NAME`, and its
/// table exported as `dir/NAME.csv`: that file's path.
pub fn cpu_rows_csv(
    dir: &std::path::Path,
    name: &str,
    config: &str,
    trials: u32,
) -> std::path::PathBuf {
    let toml = format!("{name}.toml");
    std::fs::write(dir.join(&toml), config).unwrap();
    let trials = trials.to_string();
    laservs_in(
        dir,
        &[
            "run",
            &toml,
            "--quiet",
            "--backend",
            "cpu",
            "--trials",
            &trials,
            "--out",
            name,
        ],
    );
    let csv = format!("{name}.csv");
    laservs_in(dir, &["export", name, "--csv", "--out", &csv]);
    dir.join(csv)
}

/// The `summary.json` at `path` as JSON, without its `run` key (the machine's, not the
/// config's).
pub fn summary_without_run(path: &std::path::Path) -> serde_json::Value {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    v.as_object_mut().unwrap().shift_remove("run");
    v
}

pub fn paper_source() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/paper.toml")).unwrap()
}

/// The paper config with each `(from, to)` replaced once; panics if `from` is absent, so a test
/// cannot silently run on the unmodified config.
pub fn paper_with(edits: &[(&str, &str)]) -> String {
    let mut s = paper_source();
    for (from, to) in edits {
        assert!(s.contains(from), "`{from}` is not in configs/paper.toml");
        s = s.replacen(from, to, 1);
    }
    s
}

pub fn load(source: &str) -> LoadedConfig {
    LoadedConfig::parse(source).unwrap_or_else(|e| panic!("config does not parse: {e}"))
}

pub fn scenario(source: &str) -> Scenario {
    laservs::internal::resolve::single(&load(source), 0, Calibration::Exact)
        .unwrap_or_else(|e| panic!("config is invalid: {e}"))
}

/// The campaign of `source` (read as if from `config_file`) on the CPU reference, its report
/// written to `dir`.
pub fn run_campaign(source: &str, config_file: &str, dir: &std::path::Path) -> campaign::Report {
    run_campaign_with(
        source,
        config_file,
        dir,
        campaign::plan::Overrides::default(),
    )
}

/// [`run_campaign`] with further command-line overrides (`out` and `backend` are set here).
pub fn run_campaign_with(
    source: &str,
    config_file: &str,
    dir: &std::path::Path,
    over: campaign::plan::Overrides,
) -> campaign::Report {
    let over = campaign::plan::Overrides {
        out: Some(dir.to_path_buf()),
        backend: Some(Backend::Cpu),
        ..over
    };
    campaign::run(
        &load(source),
        std::path::Path::new(config_file),
        &over,
        true,
    )
    .unwrap()
}

/// The Python that `LASERVS_PYTHON` names (else `python3`), if it imports `modules` (e.g.
/// "mcap, jsonschema"); else why not.
fn python_importing(modules: &str) -> Result<String, String> {
    let python = std::env::var("LASERVS_PYTHON").unwrap_or_else(|_| "python3".into());
    let probe = std::process::Command::new(&python)
        .args(["-c", &format!("import {modules}")])
        .output();
    match &probe {
        Ok(o) if o.status.success() => Ok(python),
        Ok(o) => Err(format!(
            "`{python}` cannot import {modules}: {}",
            String::from_utf8_lossy(&o.stderr).trim()
        )),
        Err(e) => Err(format!("`{python}` does not run: {e}")),
    }
}

/// The harness's need of a Python with `modules` (set `LASERVS_PYTHON`; `.ci/run` makes a
/// virtual environment with them).
pub fn python_need(modules: &str) -> harness::Need {
    match python_importing(modules) {
        Ok(_) => Ok(()),
        Err(why) => harness::missing(&format!("the independent reader needs {modules}"), why),
    }
}

/// The Python with `modules`; only tests that [`python_need`] them call it.
pub fn python_with(modules: &str) -> String {
    python_importing(modules).expect("the harness checked the Python readers")
}

/// The harness's need of a GPU (Vulkan) adapter; lavapipe (`mesa-vulkan-drivers`) is one.
pub fn gpu_need() -> harness::Need {
    match laservs::internal::gpu::device::select(laservs::internal::gpu::device::Choice::Auto) {
        Ok(Some(_)) => Ok(()),
        Ok(None) => harness::missing(
            "no GPU/Vulkan adapter",
            "install mesa-vulkan-drivers for lavapipe",
        ),
        Err(e) => harness::missing("adapter selection failed", e),
    }
}

/// A stand-in for the real program, for the runner: the real layout and generator (with
/// `mirror.wgsl`'s sin_cos for the generator's normal_pair), `stages` (more shader files), the
/// override constants as the real program declares them (the stand-in must accept every one
/// the runner passes), `entries` (its `run_trials`), and the real `rng_test` entry.
pub fn stand_in_program(stages: &[&str], entries: &str) -> String {
    let overrides: Vec<&str> = laservs::internal::gpu::shader::FILES
        .iter()
        .flat_map(|(_, text)| text.lines())
        .filter(|line| line.starts_with("override "))
        .collect();
    assert!(overrides.len() >= 8, "{overrides:?}");
    let mut parts = vec![
        include_str!("../../shaders/layout.wgsl"),
        include_str!("../../shaders/rng.wgsl"),
        include_str!("../../shaders/rng_int32.wgsl"),
        include_str!("../../shaders/mirror.wgsl"),
    ];
    parts.extend(stages);
    let overrides = overrides.join("\n");
    parts.extend([overrides.as_str(), entries, rng_test_entry()]);
    parts.join("\n")
}

/// The real program's generator check entry: the end of shaders/trial.wgsl, from the comment
/// that opens `rng_test`.
fn rng_test_entry() -> &'static str {
    const TRIAL: &str = include_str!("../../shaders/trial.wgsl");
    let at = TRIAL
        .find("// Generator check:")
        .expect("shaders/trial.wgsl ends with rng_test");
    &TRIAL[at..]
}

/// Runs `script` (under tests/) with the Python that has `modules`, on `cases` written to a
/// temporary JSON file: the independent peers' calling convention.
pub fn python_on_json(
    modules: &str,
    script: &str,
    cases: &serde_json::Value,
) -> std::process::Output {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cases.json");
    std::fs::write(&path, serde_json::to_vec(cases).unwrap()).unwrap();
    std::process::Command::new(python_with(modules))
        .arg(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("tests")
                .join(script),
        )
        .arg(&path)
        .output()
        .unwrap()
}
