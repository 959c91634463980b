//! The library's interface for front ends other than the command line (the Python package):
//! a run stopped through its `Watch` ends with `Interrupted` and resumes to the report an
//! uninterrupted run writes; config errors reach the caller typed, with their key, line and
//! file; a config given as text is marked inline in the summary.

mod common;

use laservs::{Backend, InFile, Interrupted, LoadedConfig, Overrides, Phase, Watch};
use std::path::Path;
use std::sync::Arc;

fn overrides(out: &Path, watch: Option<Arc<Watch>>, resume: bool) -> Overrides {
    Overrides {
        out: Some(out.to_path_buf()),
        trials: Some(60),
        backend: Some(Backend::Cpu),
        resume,
        watch,
        ..Overrides::default()
    }
}

/// A run whose watch is stopped before it starts: it runs one block, then stops. Its error
/// and its watch.
fn stopped_at_first_block(
    cfg: &LoadedConfig,
    path: &Path,
    over: impl Fn(Option<Arc<Watch>>) -> Overrides,
) -> (anyhow::Error, Arc<Watch>) {
    let watch = Arc::new(Watch::default());
    watch.stop();
    let e = laservs::run(cfg, path, &over(Some(watch.clone())), true)
        .err()
        .expect("stopped");
    (e, watch)
}

#[test]
fn a_stopped_run_is_interrupted_and_resumes_to_the_uninterrupted_report() {
    let root = tempfile::tempdir().unwrap();
    let path = common::small_rotation_sweep_file(root.path());
    let cfg = LoadedConfig::read(&path).unwrap();
    let whole = root.path().join("whole");
    laservs::run(&cfg, &path, &overrides(&whole, None, false), true).unwrap();

    let stopped = root.path().join("stopped");
    let (e, watch) = stopped_at_first_block(&cfg, &path, |w| overrides(&stopped, w, false));
    let interrupted = e.downcast_ref::<Interrupted>().expect("Interrupted");
    assert_eq!(interrupted.dir, stopped);
    let (done, total) = watch.trials();
    assert!(done > 0 && done < total, "{done} of {total}");
    assert_eq!(watch.phase(), Phase::Trials);
    assert!(!stopped.join("summary.json").exists());

    let again = Arc::new(Watch::default());
    laservs::run(
        &cfg,
        &path,
        &overrides(&stopped, Some(again.clone()), true),
        true,
    )
    .unwrap();
    assert_eq!(again.phase(), Phase::Statistics);
    let (done, total) = again.trials();
    assert_eq!(done, total, "the resumed run counts the trials left");
    assert_eq!(
        std::fs::read(whole.join("trials.parquet")).unwrap(),
        std::fs::read(stopped.join("trials.parquet")).unwrap()
    );
    assert_eq!(
        common::summary_without_run(&whole.join("summary.json")),
        common::summary_without_run(&stopped.join("summary.json"))
    );
}

#[test]
fn a_config_error_reaches_the_caller_typed_with_key_line_and_file() {
    let root = tempfile::tempdir().unwrap();
    let path = common::small_rotation_sweep_file(root.path());
    let edits = [laservs::internal::config::edit::Edit::Set(
        "sim.gain=-1".into(),
    )];
    let cfg = LoadedConfig::read_with(&path, &edits).unwrap();
    let out = root.path().join("out");
    let e = laservs::run(&cfg, &path, &overrides(&out, None, false), true)
        .err()
        .expect("refused");
    let located = e.downcast_ref::<InFile>().expect("InFile");
    assert_eq!(located.error.key, "sim.gain");
    assert_eq!(located.file.as_deref(), Some(path.as_path()));
    let line = located.error.line.expect("a line");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(
        text.lines()
            .nth(line - 1)
            .unwrap()
            .trim_start()
            .starts_with("gain"),
        "line {line}"
    );
    assert_eq!(
        e.to_string(),
        format!("{}: {}", path.display(), located.error)
    );
    // Refused before any work: nothing written.
    assert!(!out.exists());
}

#[test]
fn a_config_given_as_text_is_marked_inline_and_runs_the_same_rows() {
    let root = tempfile::tempdir().unwrap();
    let path = common::small_rotation_sweep_file(root.path());
    let from_file = LoadedConfig::read(&path).unwrap();
    let mut inline = LoadedConfig::parse_in(&from_file.given, root.path()).unwrap();
    inline.inline = true;
    let (a, b) = (root.path().join("a"), root.path().join("b"));
    laservs::run(&from_file, &path, &overrides(&a, None, false), true).unwrap();
    laservs::run(&inline, Path::new(""), &overrides(&b, None, false), true).unwrap();
    let (sa, sb) = (
        laservs::read_summary(&a).unwrap(),
        laservs::read_summary(&b).unwrap(),
    );
    assert!(!sa.config_inline && sb.config_inline);
    assert_eq!(sa.points, sb.points);
    let text = std::fs::read_to_string(b.join("summary.json")).unwrap();
    assert!(text.contains("\"config_inline\": true"));
    assert!(
        !std::fs::read_to_string(a.join("summary.json"))
            .unwrap()
            .contains("config_inline")
    );
}

#[test]
fn a_run_stopped_inside_a_row_group_resumes_to_the_same_table() {
    // Row groups of 65 536 trials, blocks of 4 096 on the CPU: the stop leaves the point's
    // first group part way, which must not be written as a part.
    let root = tempfile::tempdir().unwrap();
    let path = root.path().join("c.toml");
    let text = common::small_rotation_sweep()
        .replace("row_group_trials = 8", "")
        .replace("steps = 300", "steps = 60")
        .replace("values = [0, 10, 20, 40, 60]", "values = [0, 20]");
    std::fs::write(&path, text).unwrap();
    let cfg = LoadedConfig::read(&path).unwrap();
    let sized = |out: &Path, watch, resume| Overrides {
        trials: Some(5000),
        ..overrides(out, watch, resume)
    };
    let whole = root.path().join("whole");
    laservs::run(&cfg, &path, &sized(&whole, None, false), true).unwrap();
    let stopped = root.path().join("stopped");
    let (e, watch) = stopped_at_first_block(&cfg, &path, |w| sized(&stopped, w, false));
    assert!(e.downcast_ref::<Interrupted>().is_some(), "{e:#}");
    assert_eq!(watch.trials().0, 4096);
    laservs::run(&cfg, &path, &sized(&stopped, None, true), true).unwrap();
    assert_eq!(
        std::fs::read(whole.join("trials.parquet")).unwrap(),
        std::fs::read(stopped.join("trials.parquet")).unwrap()
    );
}
