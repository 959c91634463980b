//! `laservs._native`: the library's interface for the Python package (`laservs/__init__.py`
//! wraps it with the typed, documented API). Every function takes plain values and returns
//! JSON text or a path, so that the Python side owns the types the user sees.

use laservs::internal::config::Unreadable;
use laservs::{Backend, ConfigError, InFile, Interrupted, LoadedConfig, Overrides, Phase, Watch};
use pyo3::exceptions::{
    PyFileNotFoundError, PyKeyboardInterrupt, PyOSError, PyRuntimeError, PyValueError,
};
use pyo3::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc;
use std::time::Duration;

/// How often a running campaign lets Python see Ctrl-C and draw its progress.
const POLL: Duration = Duration::from_millis(100);

/// A config as the Python side passes it: a file, or TOML text (a dict arrives as TOML text
/// made by [`toml_of_json`]) whose calibration files are read relative to `dir`.
struct Source {
    path: Option<PathBuf>,
    text: Option<String>,
    dir: PathBuf,
}

impl Source {
    fn new(path: Option<String>, text: Option<String>, dir: String) -> Source {
        Source {
            path: path.map(PathBuf::from),
            text,
            dir: PathBuf::from(dir),
        }
    }

    /// The path config errors name: the file, or none for text.
    fn path(&self) -> &Path {
        self.path.as_deref().unwrap_or(Path::new(""))
    }

    /// The config with `edits` (`KEY=VALUE`, as `--set` takes them) made.
    fn load(&self, edits: &[String]) -> anyhow::Result<LoadedConfig> {
        let edits: Vec<laservs::internal::config::edit::Edit> = edits
            .iter()
            .map(|e| laservs::internal::config::edit::Edit::Set(e.clone()))
            .collect();
        match (&self.path, &self.text) {
            (Some(path), _) => LoadedConfig::read_with(path, &edits),
            (None, Some(text)) => {
                let mut cfg = LoadedConfig::with_edits_in(text, &edits, &self.dir)
                    .map_err(|e| e.in_file(Path::new("")))?;
                cfg.inline = true;
                Ok(cfg)
            }
            (None, None) => Err(anyhow::anyhow!("no config given")),
        }
    }
}

/// The Python exception for `e`: `laservs.ConfigError` (with key, line and file) for a config
/// error, `FileNotFoundError` or `OSError` for a file that cannot be read, `RuntimeError`
/// otherwise.
fn to_py(py: Python<'_>, e: anyhow::Error) -> PyErr {
    let message = format!("{e:#}");
    let located = e.chain().find_map(|c| c.downcast_ref::<InFile>()).cloned();
    let bare = e
        .chain()
        .find_map(|c| c.downcast_ref::<ConfigError>())
        .cloned();
    let config_error = located
        .map(|l| (l.error, l.file))
        .or(bare.map(|b| (b, None)));
    if let Some((error, file)) = config_error {
        return config_error_of(py, &message, &error, file.as_deref()).unwrap_or_else(|err| err);
    }
    if let Some(u) = e.chain().find_map(|c| c.downcast_ref::<Unreadable>()) {
        return match u.error.kind() {
            std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(message),
            _ => PyOSError::new_err(message),
        };
    }
    if e.chain()
        .any(|c| c.downcast_ref::<std::io::Error>().is_some())
    {
        return PyOSError::new_err(message);
    }
    PyRuntimeError::new_err(message)
}

/// `laservs.ConfigError(message, key, line, file)`, the class the package defines.
fn config_error_of(
    py: Python<'_>,
    message: &str,
    error: &ConfigError,
    file: Option<&Path>,
) -> PyResult<PyErr> {
    let class = py.import("laservs")?.getattr("ConfigError")?;
    let key = (!error.key.is_empty()).then_some(error.key.as_str());
    let file = file.map(|f| f.display().to_string());
    let value = class.call1((message, key, error.line, file, error.message.as_str()))?;
    Ok(PyErr::from_value(value))
}

fn backend_of(name: &str) -> PyResult<Backend> {
    match name {
        "auto" => Ok(Backend::Auto),
        "cpu" => Ok(Backend::Cpu),
        "gpu" => Ok(Backend::Gpu),
        other => Err(PyValueError::new_err(format!(
            "backend `{other}`: one of auto, cpu, gpu"
        ))),
    }
}

/// TOML text of a config given as JSON (the Python side's `json.dumps` of a dict).
#[pyfunction]
fn toml_of_json(json: &str) -> PyResult<String> {
    let value: serde_json::Value = serde_json::from_str(json)
        .map_err(|e| PyValueError::new_err(format!("the config dict: {e}")))?;
    toml::to_string(&value).map_err(|e| PyValueError::new_err(format!("the config dict: {e}")))
}

/// What `laservs.run` passes besides the config.
#[derive(FromPyObject)]
#[pyo3(from_item_all)]
struct RunOptions {
    trials: Option<u32>,
    seed: Option<u64>,
    out: Option<String>,
    backend: Option<String>,
    resume: bool,
    force: bool,
}

/// Runs the campaign on a thread of its own while this one, holding the GIL only between
/// waits, calls `progress(phase, done, total)` and watches for Ctrl-C: a KeyboardInterrupt
/// stops the campaign after the block in flight and is raised once its thread has ended,
/// the directory left resumable. Returns the report's directory.
#[pyfunction]
#[pyo3(signature = (path, text, dir, edits, options, progress=None))]
fn run(
    py: Python<'_>,
    path: Option<String>,
    text: Option<String>,
    dir: String,
    edits: Vec<String>,
    options: RunOptions,
    progress: Option<Py<PyAny>>,
) -> PyResult<String> {
    let source = Source::new(path, text, dir);
    let cfg = source.load(&edits).map_err(|e| to_py(py, e))?;
    let watch = Arc::new(Watch::default());
    let over = Overrides {
        out: options.out.map(PathBuf::from),
        trials: options.trials,
        seed: options.seed,
        backend: options.backend.as_deref().map(backend_of).transpose()?,
        resume: options.resume,
        force: options.force,
        watch: Some(watch.clone()),
        ..Overrides::default()
    };
    let config_path = source.path().to_path_buf();
    let (tx, rx) = mpsc::channel();
    let worker = std::thread::spawn(move || {
        let done = laservs::run(&cfg, &config_path, &over, true).map(|r| r.plan.out_dir);
        let _ = tx.send(done);
    });
    let result = wait(py, rx, worker, &watch, &progress)?;
    report(py, &progress, &watch)?;
    match result {
        Ok(dir) => Ok(dir.display().to_string()),
        Err(e) => Err(to_py(py, e)),
    }
}

/// The campaign's result, waited for with the GIL released, taken between waits of [`POLL`]
/// to draw the progress and look for Ctrl-C. Ctrl-C (or an exception of `progress`) stops the
/// campaign after the block in flight; once its thread has ended, the error is raised: for
/// Ctrl-C, a KeyboardInterrupt that says where the trials run so far are.
fn wait(
    py: Python<'_>,
    rx: mpsc::Receiver<anyhow::Result<PathBuf>>,
    worker: std::thread::JoinHandle<()>,
    watch: &Watch,
    progress: &Option<Py<PyAny>>,
) -> PyResult<anyhow::Result<PathBuf>> {
    // Locked only by this thread: the lock makes the receiver shareable with `detach`.
    let rx = std::sync::Mutex::new(rx);
    let receive = |timeout| rx.lock().expect("one user").recv_timeout(timeout);
    loop {
        match py.detach(|| receive(POLL)) {
            Ok(done) => {
                let _ = py.detach(move || worker.join());
                return Ok(done);
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                return Err(PyRuntimeError::new_err(
                    "the campaign's thread ended without a result",
                ));
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
        }
        let seen = py
            .check_signals()
            .and_then(|()| report(py, progress, watch));
        if let Err(interrupt) = seen {
            watch.stop();
            let _ = py.detach(move || worker.join());
            let ended = receive(Duration::ZERO).ok();
            return Err(stopped(py, interrupt, ended));
        }
    }
}

/// The error of a run stopped by `interrupt` (Ctrl-C, or the progress callback's exception)
/// that `ended` as it did: for Ctrl-C where the run stopped part way, a KeyboardInterrupt
/// that names its directory; `interrupt` itself otherwise.
fn stopped(py: Python<'_>, interrupt: PyErr, ended: Option<anyhow::Result<PathBuf>>) -> PyErr {
    match ended {
        Some(Err(e))
            if interrupt.is_instance_of::<PyKeyboardInterrupt>(py)
                && e.downcast_ref::<Interrupted>().is_some() =>
        {
            PyKeyboardInterrupt::new_err(format!("{e:#}"))
        }
        _ => interrupt,
    }
}

/// Calls `progress(phase, done, total)` with the watch's state.
fn report(py: Python<'_>, progress: &Option<Py<PyAny>>, watch: &Watch) -> PyResult<()> {
    let Some(progress) = progress else {
        return Ok(());
    };
    let phase = match watch.phase() {
        Phase::Preparing => "preparing",
        Phase::Trials => "trials",
        Phase::Statistics => "statistics",
    };
    let (done, total) = watch.trials();
    progress.call1(py, (phase, done, total))?;
    Ok(())
}

/// `summary.json` of the report in `dir`, read through the typed summary (an error names
/// what is wrong with the directory), as JSON text.
#[pyfunction]
fn read_summary(py: Python<'_>, dir: String) -> PyResult<String> {
    let summary = laservs::read_summary(Path::new(&dir)).map_err(|e| to_py(py, e))?;
    serde_json::to_string(&summary).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// `laservs simulate --json`: each law once on the configured scenario, as JSON text.
#[pyfunction]
#[pyo3(signature = (path, text, dir, seed, backend))]
fn simulate(
    py: Python<'_>,
    path: Option<String>,
    text: Option<String>,
    dir: String,
    seed: u64,
    backend: String,
) -> PyResult<String> {
    let source = Source::new(path, text, dir);
    let backend = backend_of(&backend)?;
    let done = py.detach(|| {
        let cfg = source.load(&[])?;
        let sim =
            laservs::internal::simulate::on_backend(&cfg, source.path(), seed, backend, true)?;
        let doc = laservs::internal::simulate::to_json(&sim.runs, sim.cameras, sim.engine.name());
        Ok::<_, anyhow::Error>(doc.to_string())
    });
    done.map_err(|e| to_py(py, e))
}

/// `laservs replay --json`: one trial of the campaign whose config as run `config` is (a
/// report's `config.toml`), as JSON text.
#[pyfunction]
#[pyo3(signature = (config, point, trial, controller, seed=None, backend=None))]
fn replay(
    py: Python<'_>,
    config: String,
    point: usize,
    trial: u32,
    controller: String,
    seed: Option<u64>,
    backend: Option<String>,
) -> PyResult<String> {
    let path = PathBuf::from(config);
    let over = Overrides {
        seed,
        backend: backend.as_deref().map(backend_of).transpose()?,
        ..Overrides::default()
    };
    let done = py.detach(|| {
        let cfg = LoadedConfig::read(&path)?;
        let r = laservs::internal::campaign::replay::replay_named(
            &cfg,
            &path,
            &over,
            (point, trial),
            &controller,
        )?;
        let doc = laservs::internal::campaign::replay::to_json(&r.replay, point, r.law);
        Ok::<_, anyhow::Error>(doc.to_string())
    });
    done.map_err(|e| to_py(py, e))
}

/// The registry of numeric keys, as JSON text (a list of objects).
#[pyfunction]
fn keys() -> PyResult<String> {
    let all: Vec<laservs::KeyInfo> = laservs::Key::ALL.iter().map(|k| k.info()).collect();
    serde_json::to_string(&all).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(toml_of_json, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(read_summary, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(replay, m)?)?;
    m.add_function(wrap_pyfunction!(keys, m)?)?;
    Ok(())
}
