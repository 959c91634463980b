//! A test harness whose skips show in the plain summary: libtest has no run-time skip (a
//! printed "SKIPPED" scrolls by as `ok`), so the files whose tests need a GPU adapter or the
//! Python readers run under `libtest-mimic` (`harness = false`), and a test whose need is
//! missing is reported `ignored`, counted in the `test result:` line, with the reason printed
//! once. Under `CI=true` a missing need is a failure, never a skip.

use libtest_mimic::{Arguments, Failed, Trial};
use std::process::ExitCode;

thread_local! {
    /// The last panic on this thread, as the default hook would have printed it.
    static PANIC: std::cell::RefCell<Option<String>> = const { std::cell::RefCell::new(None) };
}

/// What a test needs that a machine may lack; `Err(reason)` when it is missing.
pub type Need = Result<(), String>;

/// A test: its name, its body, and the need that decides whether it runs.
pub struct Test {
    name: &'static str,
    body: fn(),
    need: Need,
}

pub fn test(name: &'static str, body: fn()) -> Test {
    Test {
        name,
        body,
        need: Ok(()),
    }
}

impl Test {
    /// Runs only where `need` is met; else it is reported `ignored`.
    pub fn needs(mut self, need: &Need) -> Test {
        if self.need.is_ok() {
            self.need = need.clone();
        }
        self
    }
}

/// The list of tests `name, ...` (functions of the file), with no need yet.
#[macro_export]
macro_rules! tests {
    ($($name:ident),* $(,)?) => {
        vec![$($crate::common::harness::test(stringify!($name), $name)),*]
    };
}

/// A need that is missing: under `CI=true` that is a failure of the harness itself.
pub fn missing(what: &str, why: impl std::fmt::Display) -> Need {
    let reason = format!("{what}: {why}");
    assert!(
        std::env::var("CI").as_deref() != Ok("true"),
        "CI=true, and {reason}; .ci/run must install it"
    );
    Err(reason)
}

/// First thing in a harness's `main`, before any thread: points `XDG_RUNTIME_DIR` at a private
/// directory when it is unset, as the binary does, so that lavapipe's complaint about it does
/// not fill the test output.
pub fn prepare() {
    // SAFETY: called first in `main`, before the harness starts any thread.
    unsafe { laservs::internal::gpu::device::private_runtime_dir() };
}

/// Runs `tests` as libtest would, with the command line's filters and flags.
pub fn run(tests: Vec<Test>) -> ExitCode {
    let args = Arguments::from_args();
    // libtest-mimic does not capture output: a panic's message (with its place) is kept for the
    // test's failure report instead of printed, so that a test that expects a panic
    // (`catch_unwind`) is quiet, as under libtest.
    std::panic::set_hook(Box::new(|info| {
        PANIC.with(|last| *last.borrow_mut() = Some(info.to_string()));
    }));
    let mut reasons: Vec<&str> = Vec::new();
    let trials = tests
        .iter()
        .map(|t| {
            if let Err(r) = &t.need
                && !reasons.contains(&r.as_str())
            {
                reasons.push(r);
            }
            let body = t.body;
            Trial::test(t.name, move || {
                std::panic::catch_unwind(body).map_err(|p| {
                    let message =
                        PANIC
                            .with(|last| last.borrow_mut().take())
                            .unwrap_or_else(|| {
                                p.downcast_ref::<String>()
                                    .cloned()
                                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                                    .unwrap_or_else(|| "panicked".into())
                            });
                    Failed::from(message)
                })
            })
            .with_ignored_flag(t.need.is_err())
        })
        .collect();
    for r in &reasons {
        eprintln!("SKIPPED (reported as ignored below): {r}");
    }
    libtest_mimic::run(&args, trials).exit_code()
}
