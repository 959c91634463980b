//! Shards and their merge: N shards of a campaign merged give the unsharded run's report: the
//! same table bytes, the same summary (but `run`), the same recordings. A merge refuses shards
//! that are not one whole campaign, naming what is wrong.

mod common;

use laservs::internal::campaign::plan::{Overrides, Shard};
use laservs::internal::campaign::{self, shard};
use laservs::internal::config::{Backend, LoadedConfig};
use laservs::internal::report::recording;
use std::path::{Path, PathBuf};

/// The campaign of [`common::small_rotation_sweep`], and the config file it stands for.
fn config() -> (LoadedConfig, PathBuf) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/rotation_sweep.toml");
    (common::load(&common::small_rotation_sweep()), path)
}

fn overrides(out: &Path, backend: Backend, shard: Option<Shard>) -> Overrides {
    Overrides {
        out: Some(out.to_path_buf()),
        trials: Some(60),
        backend: Some(backend),
        shard,
        ..Overrides::default()
    }
}

/// Runs the shards `0..count` of the campaign into `root/s<i>`.
fn shards(root: &Path, backend: Backend, count: u32) -> Vec<PathBuf> {
    let (cfg, path) = config();
    (0..count)
        .map(|index| {
            let dir = root.join(format!("s{index}"));
            let over = overrides(&dir, backend, Some(Shard { index, count }));
            shard::run(&cfg, &path, &over, true).unwrap();
            dir
        })
        .collect()
}

/// The merge of `count` shards equals the unsharded run.
fn merge_equals_the_run(backend: Backend, counts: &[u32]) {
    let root = tempfile::tempdir().unwrap();
    let whole = root.path().join("whole");
    let (cfg, path) = config();
    campaign::run(&cfg, &path, &overrides(&whole, backend, None), true).unwrap();
    let recorded = recording::read(&whole.join(recording::FILE))
        .unwrap()
        .recordings;
    assert!(
        recorded
            .iter()
            .any(|r| r.reasons.contains(&"first".to_string()))
    );
    for &count in counts {
        let dirs = shards(&root.path().join(format!("n{count}")), backend, count);
        // In any order.
        let mut given = dirs.clone();
        given.reverse();
        let merged = root.path().join(format!("merged{count}"));
        shard::merge(&merged, &given, false).unwrap();
        assert!(
            std::fs::read(merged.join("trials.parquet")).unwrap()
                == std::fs::read(whole.join("trials.parquet")).unwrap(),
            "{count} shards: the merged table differs"
        );
        assert_eq!(
            common::summary_without_run(&merged.join("summary.json")),
            common::summary_without_run(&whole.join("summary.json")),
            "{count} shards"
        );
        let copied = recording::read(&merged.join(recording::FILE)).unwrap();
        assert_eq!(
            copied.recordings, recorded,
            "{count} shards: the recordings differ"
        );
        assert!(merged.join("index.html").is_file());
    }
}

#[test]
fn merged_shards_equal_the_unsharded_run_on_the_cpu() {
    merge_equals_the_run(Backend::Cpu, &[1, 3, 7]);
}

/// A copy of shard directory `from` as `to`.
fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
}

fn merge_error(out: &Path, dirs: &[PathBuf]) -> String {
    let e = shard::merge(out, dirs, false)
        .err()
        .expect("the merge was refused");
    assert!(
        !out.join("summary.json").exists(),
        "a refused merge wrote a report"
    );
    format!("{e:#}")
}

#[test]
fn a_merge_refuses_shards_that_are_not_one_whole_campaign() {
    let root = tempfile::tempdir().unwrap();
    let dirs = shards(root.path(), Backend::Cpu, 3);
    let out = root.path().join("merged");
    // A shard missing, or given twice.
    let e = merge_error(&out, &[dirs[0].clone(), dirs[2].clone()]);
    assert!(e.contains("missing shard 1"), "{e}");
    let e = merge_error(
        &out,
        &[
            dirs[0].clone(),
            dirs[1].clone(),
            dirs[1].clone(),
            dirs[2].clone(),
        ],
    );
    assert!(e.contains("shard 1 given more than once"), "{e}");
    // A shard whose table was edited after it ran.
    let edited = root.path().join("edited");
    copy_dir(&dirs[1], &edited);
    let table = edited.join("trials.parquet");
    let mut bytes = std::fs::read(&table).unwrap();
    let k = bytes.len() / 2;
    bytes[k] ^= 1;
    std::fs::write(&table, bytes).unwrap();
    let e = merge_error(&out, &[dirs[0].clone(), edited, dirs[2].clone()]);
    assert!(e.contains("checksum"), "{e}");
    // A shard of another seed.
    let (cfg, path) = config();
    let other = root.path().join("other");
    let over = Overrides {
        seed: Some(99),
        ..overrides(&other, Backend::Cpu, Some(Shard { index: 1, count: 3 }))
    };
    shard::run(&cfg, &path, &over, true).unwrap();
    let e = merge_error(&out, &[dirs[0].clone(), other, dirs[2].clone()]);
    assert!(
        e.contains("seed") && e.contains("command-line overrides"),
        "{e}"
    );
    // A shard that did not finish (no manifest).
    let unfinished = root.path().join("unfinished");
    copy_dir(&dirs[1], &unfinished);
    std::fs::remove_file(unfinished.join(shard::MANIFEST)).unwrap();
    let e = merge_error(&out, &[dirs[0].clone(), unfinished, dirs[2].clone()]);
    assert!(e.contains("no shard.json"), "{e}");
    // A shard's table is not a campaign's: its statistics are refused.
    let e = campaign::summarize_table(
        &dirs[1],
        &{
            let (cfg, path) = config();
            campaign::prepare(&cfg, &path, &overrides(&dirs[1], Backend::Cpu, None))
                .unwrap()
                .0
        },
        laservs::internal::campaign::summary::Precision::F64,
    )
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("a shard's table"), "{e}");
    // A manifest edited to an impossible shard is refused, not divided by.
    let impossible = root.path().join("impossible");
    copy_dir(&dirs[1], &impossible);
    let manifest = impossible.join(shard::MANIFEST);
    let text = std::fs::read_to_string(&manifest).unwrap();
    std::fs::write(&manifest, text.replacen("\"count\": 3", "\"count\": 0", 1)).unwrap();
    let e = merge_error(&out, &[dirs[0].clone(), impossible, dirs[2].clone()]);
    assert!(e.contains("is not a shard"), "{e}");
    // The report cannot go into a shard's own directory, whose recordings it copies.
    let e = shard::merge(&dirs[0], &dirs, false)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("is one of the shard directories"), "{e}");
    assert!(dirs[0].join(recording::FILE).is_file());
    // And the shards as they are merge.
    shard::merge(&out, &dirs, false).unwrap();
}

#[test]
fn the_shard_flag_says_what_it_takes() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_laservs"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["run", "configs/check.toml", "--shard", "3/3"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--shard") && err.contains("0 <= I < N"),
        "{err}"
    );
}
