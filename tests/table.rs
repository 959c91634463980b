//! The trial table's two sinks checked against each other by independent readers, and the
//! table's properties: bytes independent of block size, row groups of a fixed size, errors on
//! a table that is not whole.

mod common;

use laservs::internal::campaign::{self, plan::Overrides};
use laservs::internal::config::Backend;
use laservs::internal::table::{self, Format, Sink, Source, Want};
use serde_json::Value;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run(config: &str, trials: u32, table: Format, out: &Path) -> campaign::Report {
    let path = root().join(config);
    let cfg = laservs::internal::config::LoadedConfig::read(&path).unwrap();
    let over = Overrides {
        out: Some(out.to_path_buf()),
        trials: Some(trials),
        backend: Some(Backend::Cpu),
        table: Some(table),
        ..Default::default()
    };
    campaign::run(&cfg, &path, &over, true).unwrap()
}

/// pyarrow reads trials.parquet and finds every column and value of the trials.csv that the
/// CSV sink wrote for the same campaign (a name draw, nullable metrics, tracking columns).
fn pyarrow_reads_the_parquet_table_as_the_csv_sink_wrote_it() {
    let python = common::python_with("pyarrow");
    for (config, trials) in [
        ("configs/robustness.toml", 200),
        ("tests/golden/tracking/config.toml", 60),
        ("configs/rotation_sweep.toml", 20),
    ] {
        let parquet = tempfile::tempdir().unwrap();
        let csv = tempfile::tempdir().unwrap();
        run(config, trials, Format::Parquet, parquet.path());
        run(config, trials, Format::Csv, csv.path());
        let out = std::process::Command::new(&python)
            .arg(root().join("tests/read_parquet.py"))
            .arg(parquet.path().join("trials.parquet"))
            .arg(csv.path().join("trials.csv"))
            .output()
            .unwrap();
        let seen: Value = serde_json::from_str(&common::stdout_of_success(&out)).unwrap();
        assert_eq!(seen["types"]["controller"], "string", "{config}: {seen}");
        assert_eq!(
            seen["types"]["final_error_px"], "double",
            "{config}: {seen}"
        );
        assert_eq!(seen["compression"], "ZSTD", "{config}: {seen}");
    }
}

/// The negative test of the comparison above: a CSV with one value changed in its last digit
/// is caught by the reader.
fn the_parquet_reader_check_catches_a_changed_value() {
    let python = common::python_with("pyarrow");
    let parquet = tempfile::tempdir().unwrap();
    let csv = tempfile::tempdir().unwrap();
    run(
        "configs/robustness.toml",
        20,
        Format::Parquet,
        parquet.path(),
    );
    run("configs/robustness.toml", 20, Format::Csv, csv.path());
    let text = std::fs::read_to_string(csv.path().join("trials.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    let col = header.iter().position(|h| *h == "final_error_px").unwrap();
    let mut cells: Vec<String> = lines[5].split(',').map(str::to_string).collect();
    let v: f64 = cells[col].parse().unwrap();
    cells[col] = format!("{}", f64::from_bits(v.to_bits() + 1));
    lines[5] = cells.join(",");
    std::fs::write(csv.path().join("trials.csv"), lines.join("\n") + "\n").unwrap();
    let out = std::process::Command::new(&python)
        .arg(root().join("tests/read_parquet.py"))
        .arg(parquet.path().join("trials.parquet"))
        .arg(csv.path().join("trials.csv"))
        .output()
        .unwrap();
    assert!(!out.status.success(), "a value one ulp off went unnoticed");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("row 4, column final_error_px"), "{err}");
}

/// The Parquet file's bytes depend only on the config and seed: blocks of any size give the
/// same file, because row groups are cut at multiples of ROW_GROUP_TRIALS whatever the blocks.
fn parquet_bytes_do_not_depend_on_the_block_size() {
    let dir = tempfile::tempdir().unwrap();
    run("configs/robustness.toml", 50, Format::Parquet, dir.path());
    let mut source = table::open(dir.path()).unwrap();
    let schema = source.schema().clone();
    let whole = source.read(0, &Want::all(&schema)).unwrap();
    let identity = laservs::internal::table::Identity {
        version: "test".into(),
        config_hash: "h".into(),
        seed: 1,
        trials: whole.len as u32,
        points: 1,
        conditions: Vec::new(),
    };
    let write = |sizes: &[usize]| -> Vec<u8> {
        let path = dir.path().join("t.parquet");
        let file = std::fs::File::create(&path).unwrap();
        let mut sink: Box<dyn Sink> = Box::new(
            laservs::internal::table::parquet::ParquetSink::with_row_groups(
                file, &schema, &identity, 8,
            )
            .unwrap(),
        );
        let mut at = 0;
        let mut k = 0;
        while at < whole.len {
            let n = sizes[k % sizes.len()].min(whole.len - at);
            sink.write(&whole.slice(at, at + n)).unwrap();
            at += n;
            k += 1;
        }
        sink.finish().unwrap();
        std::fs::read(&path).unwrap()
    };
    let one = write(&[whole.len]);
    assert!(write(&[1]) == one, "blocks of one trial");
    assert!(write(&[7, 3, 17]) == one, "blocks of 7, 3 and 17 trials");
    // ⌈50 / 8⌉ row groups, read back as the same rows.
    std::fs::write(dir.path().join("trials.parquet"), &one).unwrap();
    let mut again =
        laservs::internal::table::parquet::ParquetSource::open(&dir.path().join("trials.parquet"))
            .unwrap();
    let meta = parquet_row_groups(&dir.path().join("trials.parquet"));
    assert_eq!(meta, 7);
    let back = again.read(0, &Want::all(&schema)).unwrap();
    assert_eq!(csv_text(&schema, &back), csv_text(&schema, &whole));
}

/// A block as the CSV sink writes it (NaN cells compare equal as empty text).
fn csv_text(
    schema: &laservs::internal::table::Schema,
    block: &laservs::internal::table::Block,
) -> String {
    let mut sink = laservs::internal::table::csv::CsvSink::new(Vec::new(), schema).unwrap();
    sink.write(block).unwrap();
    String::from_utf8(sink.into_inner()).unwrap()
}

fn parquet_row_groups(path: &Path) -> usize {
    use parquet::file::reader::FileReader;
    parquet::file::serialized_reader::SerializedFileReader::new(std::fs::File::open(path).unwrap())
        .unwrap()
        .num_row_groups()
}

fn main() -> std::process::ExitCode {
    common::harness::prepare();
    let mut tests = Vec::new();
    let python = common::python_need("pyarrow");
    tests.extend(
        crate::tests![
            pyarrow_reads_the_parquet_table_as_the_csv_sink_wrote_it,
            the_parquet_reader_check_catches_a_changed_value,
        ]
        .into_iter()
        .map(|t| t.needs(&python)),
    );
    tests.extend(crate::tests![parquet_bytes_do_not_depend_on_the_block_size,]);
    common::harness::run(tests)
}
