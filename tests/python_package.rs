//! The Python package (python/, docs/python.md) as a notebook user meets it: its pytest suite
//! (python/tests: the table's bytes equal to this tree's binary's, `set` equal to editing the
//! file, typed config errors, `load` of the committed report, Ctrl-C and resume, progress)
//! and examples/quickstart.ipynb, run by the Python of `LASERVS_PYTHON` into which `.ci/run`
//! installs the package built from this tree (`pip install ./python`). Without that Python the
//! tests are reported ignored; under CI=true they fail.

mod common;

use std::path::Path;
use std::process::Command;

/// What the suite imports: the package, and the test tools of `.ci/run`.
const MODULES: &str = "laservs, pytest, nbclient, nbformat, ipykernel, matplotlib, pandas, tqdm";

fn pytest(files: &[&str]) {
    let python = common::python_with(MODULES);
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = Command::new(python)
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
        .args(files.iter().map(|f| root.join("python/tests").join(f)))
        .current_dir(root)
        .env("LASERVS_BIN", env!("CARGO_BIN_EXE_laservs"))
        .output()
        .expect("pytest runs");
    assert!(
        out.status.success(),
        "pytest {files:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn the_pytest_suite_passes() {
    pytest(&["test_laservs.py", "test_docs.py"]);
}

fn the_quickstart_notebook_runs() {
    pytest(&["test_notebook.py"]);
}

fn main() -> std::process::ExitCode {
    common::harness::prepare();
    let python = common::python_need(MODULES);
    let tests = crate::tests![the_pytest_suite_passes, the_quickstart_notebook_runs]
        .into_iter()
        .map(|t| t.needs(&python))
        .collect();
    common::harness::run(tests)
}
