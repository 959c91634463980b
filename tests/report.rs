//! Reports: `trajectories.mcap` round-trips through our reader and an independent one (the
//! Python `mcap` package with `jsonschema`), the page shows the summary's numbers and reaches
//! for nothing outside itself, and `laservs report` rebuilds the same plots and page from the
//! files alone.

mod common;

use laservs::internal::report::foxglove;

use laservs::internal::campaign::{self, replay};
use laservs::internal::model::Law;
use laservs::internal::report::{self, recording, step};
use serde_json::Value;
use std::collections::BTreeSet;
use std::path::Path;

/// Two controllers, a two-point sweep, noise and perturbations: some trials fail, so the
/// worst trials differ from the first ones.
fn campaign_source() -> String {
    let mut s = common::paper_with(&[
        (
            "controllers = [\"standard\", \"alternate\", \"epipolar\", \"epipolar-printed\", \"trifocal\", \"trifocal-printed\"]",
            "controllers = [\"standard\", \"trifocal\"]",
        ),
        ("steps = 1000", "steps = 400"),
        ("start = [-0.12, 0.10, 1.0]\n", ""),
        ("target = [0.10, -0.08, 1.0]\n", ""),
        ("pixel_noise_px = 0.0", "pixel_noise_px = 0.3"),
    ]);
    s.push_str(
        "\n[scenario]\nstart_cone_deg = 8\ntarget_cone_deg = 8\n\n\
         [campaign]\nname = \"r\"\nseed = 5\ntrials = 30\nrecord = 2\n\n\
         [perturb]\ncamera_rotation_deg = { uniform = [0.0, 40.0] }\n\n\
         [[sweep]]\nkey = \"sim.gain\"\nvalues = [5.0, 10.0]\n",
    );
    s
}

fn run(source: &str, dir: &Path) -> campaign::Report {
    common::run_campaign(source, "r.toml", dir)
}

fn law(name: &str) -> Law {
    *Law::ALL.iter().find(|l| l.name() == name).unwrap()
}

fn recordings_round_trip_and_equal_the_replayed_trajectories() {
    let dir = tempfile::tempdir().unwrap();
    let source = campaign_source();
    let report = run(&source, dir.path());
    let cfg = common::load(&source);
    let recorded = recording::read(&dir.path().join(recording::FILE)).unwrap();

    // Topics: the first two trials of each point for each controller, plus each controller's
    // worst trial per point, as the summary lists them.
    let summary = report.summary.to_json();
    let listed: Vec<&Value> = summary["recorded"].as_array().unwrap().iter().collect();
    let topics: Vec<String> = recorded.recordings.iter().map(|r| r.topic()).collect();
    let expected: Vec<String> = listed
        .iter()
        .map(|r| r["topic"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(topics, expected);
    for p in 0..2 {
        for c in ["standard", "trifocal"] {
            for t in 0..2 {
                assert!(topics.contains(&format!("/p{p}/trial_{t:06}/{c}")));
            }
            let worst = listed
                .iter()
                .filter(|r| r["point"] == p && r["controller"] == c)
                .filter(|r| r["reasons"].as_array().unwrap().contains(&"worst".into()))
                .count();
            assert_eq!(worst, 1, "point {p}, {c}");
        }
    }
    // Some worst trial is not among the first ones, and some recorded trial failed.
    assert!(recorded.recordings.iter().any(|r| r.trial >= 2));
    assert!(
        recorded
            .recordings
            .iter()
            .any(|r| r.steps.last().unwrap().state != "converged")
    );

    // Values: each recording is its replayed trajectory, step for step, bit for bit.
    for rec in &recorded.recordings {
        let law = law(&rec.controller);
        let r = replay::replay(&cfg, &report.plan, rec.point, rec.trial, law, None).unwrap();
        let steps = r.trajectory.len();
        if r.metrics.failure == laservs::internal::model::Failure::None {
            assert_eq!(steps, 401, "{}: steps + 1 messages", rec.topic());
        }
        let expected = campaign::record::recording(
            &campaign::record::Selected {
                point: rec.point,
                trial: rec.trial,
                law,
                reasons: vec![],
            },
            &r.trajectory,
            2,
            r.metrics.failure,
        );
        assert_eq!(rec.steps.len(), expected.steps.len(), "{}", rec.topic());
        if let Some((a, b)) = rec.steps.iter().zip(&expected.steps).find(|(a, b)| a != b) {
            panic!("{}: step {} differs:\n{a:?}\n{b:?}", rec.topic(), a.k);
        }
        assert_eq!(
            rec.steps.last().unwrap().state,
            step::final_state(r.metrics.failure)
        );
    }

    // Attachments and identity.
    let attachment = |name: &str| {
        recorded
            .attachments
            .iter()
            .find(|(n, _)| n == name)
            .unwrap_or_else(|| panic!("no {name} attachment"))
            .1
            .clone()
    };
    assert_eq!(attachment("config.toml"), source.as_bytes());
    assert_eq!(
        attachment("summary.json"),
        std::fs::read(dir.path().join("summary.json")).unwrap()
    );
    assert_eq!(recorded.identity["seed"], "5");
    assert_eq!(recorded.identity["backend"], "cpu");
    assert_eq!(recorded.identity["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(recorded.identity["image_sizes"], "[[640,480],[640,480]]");
}

/// The schema and encodings as the `mcap` crate reads them off the file, not through our
/// reader.
fn channels_carry_the_json_schema() {
    let dir = tempfile::tempdir().unwrap();
    run(&campaign_source(), dir.path());
    let bytes = std::fs::read(dir.path().join(recording::FILE)).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(summary.schemas.len(), 4);
    let by_name = |name: &str| {
        summary
            .schemas
            .values()
            .find(|s| s.name == name)
            .unwrap_or_else(|| panic!("no schema {name}"))
    };
    let schema = by_name("laservs.Step");
    assert_eq!(schema.encoding, "jsonschema");
    let doc: Value = serde_json::from_slice(&schema.data).unwrap();
    assert_eq!(doc, step::schema());
    // Foxglove's schemas go in byte for byte as vendored.
    for (name, file, _) in foxglove::SCHEMAS {
        let vendored = std::fs::read(
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("schemas/foxglove")
                .join(file),
        )
        .unwrap();
        let s = by_name(name);
        assert_eq!(s.encoding, "jsonschema");
        assert!(
            *s.data == vendored[..],
            "{name} differs from schemas/foxglove/{file}"
        );
    }
    let steps = summary
        .channels
        .values()
        .filter(|c| c.schema.as_ref().unwrap().id == schema.id)
        .count();
    assert!(steps > 0);
    for channel in summary.channels.values() {
        assert_eq!(channel.message_encoding, "json");
        let name = &channel.schema.as_ref().unwrap().name;
        let expected = if name == "laservs.Step" {
            None
        } else {
            let kind = channel.topic.rsplit('/').next().unwrap();
            Some(match kind {
                "calibration" => "foxglove.CameraCalibration",
                "image" => "foxglove.CompressedImage",
                "annotations" | "path" => "foxglove.ImageAnnotations",
                other => panic!("{}: unexpected topic kind {other}", channel.topic),
            })
        };
        if let Some(e) = expected {
            assert_eq!(name, e, "{}", channel.topic);
        }
    }
    // Four topics per camera (two) beside each trial's steps.
    assert_eq!(summary.channels.len(), steps * (1 + 2 * 4));
    let stats = summary.stats.unwrap();
    assert_eq!(stats.attachment_count, 2);
    assert_eq!(stats.metadata_count, 1);
    assert!(
        summary
            .chunk_indexes
            .iter()
            .all(|c| c.compression == "zstd")
    );
}

/// The Python reader: required in CI, a loud skip elsewhere when python3 or its packages are
/// missing.
fn an_independent_reader_validates_every_message() {
    let dir = tempfile::tempdir().unwrap();
    let report = run(&campaign_source(), dir.path());
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/read_mcap.py");
    let python = common::python_with("mcap, jsonschema");
    let out = std::process::Command::new(&python)
        .arg(script)
        .arg(dir.path().join(recording::FILE))
        .output()
        .unwrap();
    let seen: Value = serde_json::from_str(&common::stdout_of_success(&out)).unwrap();
    let ours = recording::read(&dir.path().join(recording::FILE)).unwrap();
    assert_eq!(
        seen["schemas"],
        serde_json::json!([
            "foxglove.CameraCalibration",
            "foxglove.CompressedImage",
            "foxglove.ImageAnnotations",
            "laservs.Step"
        ])
    );
    // A blank PNG per camera of every trial, of its calibrated size.
    assert_eq!(seen["images"], 2 * ours.recordings.len());
    for rec in &ours.recordings {
        for i in 0..2 {
            let count = |t: foxglove::Topic| seen["foxglove"][t.of(&rec.topic(), i)].as_u64();
            assert_eq!(count(foxglove::Topic::Calibration), Some(1));
            assert_eq!(count(foxglove::Topic::Image), Some(1));
            assert_eq!(
                count(foxglove::Topic::Annotations),
                Some(rec.steps.len() as u64)
            );
            let path = count(foxglove::Topic::Path).unwrap();
            assert!(
                path >= 1 && path <= foxglove::PATH_MESSAGES as u64 + 1,
                "{path}"
            );
        }
    }
    // Every topic the shipped layout names is in the recording.
    let layout: Value =
        serde_json::from_slice(&std::fs::read(dir.path().join(foxglove::LAYOUT_FILE)).unwrap())
            .unwrap();
    let topics = foxglove::layout_topics(&layout);
    assert_eq!(topics.len(), 8 + ours.recordings.len(), "{topics:?}");
    for t in &topics {
        assert!(
            seen["messages"].get(t).is_some() || seen["foxglove"].get(t).is_some(),
            "the layout names {t}, which the recording lacks"
        );
    }
    assert_eq!(ours.recordings.len(), report.summary.recorded.len());
    assert_eq!(
        seen["messages"].as_object().unwrap().len(),
        ours.recordings.len()
    );
    for rec in &ours.recordings {
        assert_eq!(
            seen["messages"][rec.topic()],
            rec.steps.len(),
            "{}",
            rec.topic()
        );
        assert_eq!(
            seen["final_state"][rec.topic()],
            rec.steps.last().unwrap().state.as_str()
        );
    }
    assert_eq!(
        seen["attachments"],
        serde_json::json!(["config.toml", "summary.json"])
    );
    assert_eq!(seen["metadata"]["laservs"]["seed"], "5");
}

/// Every `data-path` number of the page equals the summary's value at that pointer to the
/// digits shown.
fn shown_numbers(page: &str, summary: &Value) -> usize {
    let mut checked = 0;
    for piece in page.split("data-path=\"").skip(1) {
        let (path, rest) = piece.split_once('"').unwrap();
        let path = path.replace("&quot;", "\"").replace("&amp;", "&");
        let value = summary
            .pointer(&path)
            .unwrap_or_else(|| panic!("{path} is not in the summary"))
            .as_f64()
            .unwrap();
        // The exact value rides beside the rounded text.
        let exact = rest
            .strip_prefix(" data-value=\"")
            .and_then(|r| r.split('"').next())
            .unwrap_or_else(|| panic!("{path}: no data-value"));
        assert_eq!(
            exact.parse::<f64>().unwrap(),
            value,
            "{path}: data-value {exact}"
        );
        let text = rest.split_once('>').unwrap().1.split('<').next().unwrap();
        // A p-value below 1e-10 is shown as such.
        if let Some(floor) = text.strip_prefix("&lt; ") {
            let floor: f64 = floor.parse().unwrap_or_else(|_| panic!("{path}: `{text}`"));
            assert!(
                path.contains("_p") && value < floor,
                "{path}: `{text}` for {value}"
            );
            checked += 1;
            continue;
        }
        let shown: f64 = text.parse().unwrap_or_else(|_| panic!("{path}: `{text}`"));
        assert!(
            (shown - value).abs() <= 5e-4 * value.abs() + 1e-300,
            "{path}: page shows {text}, summary has {value}"
        );
        checked += 1;
    }
    checked
}

fn the_page_shows_the_summary_and_nothing_external() {
    let dir = tempfile::tempdir().unwrap();
    let report = run(&campaign_source(), dir.path());
    let page = std::fs::read_to_string(&report.report.page).unwrap();
    let lower = page.to_lowercase();
    for external in [
        "http:", "https:", "//", "<script", "<link", "@import", "url(",
    ] {
        // `//` would be a protocol-relative URL; the page has no comments that use it.
        assert!(!lower.contains(external), "the page contains `{external}`");
    }
    // Only relative links to the campaign's own files.
    for piece in page.split("href=\"").skip(1) {
        let target = piece.split('"').next().unwrap();
        assert!(dir.path().join(target).is_file(), "href to {target}");
    }
    assert!(!page.contains(" src="), "the page loads something");

    let s = &report.summary.to_json();
    let checked = shown_numbers(&page, s);
    for p in 0..2 {
        for c in ["standard", "trifocal"] {
            for key in [
                "n",
                "converged",
                "success_rate",
                "success_ci95/0",
                "success_ci95/1",
            ] {
                let path = format!("data-path=\"/points/{p}/controllers/{c}/{key}\"");
                assert!(page.contains(&path), "{path} is not shown");
            }
        }
        assert!(page.contains(&format!("data-path=\"/points/{p}/paired/0/mcnemar_p\"")));
    }
    assert!(checked > 40, "only {checked} numbers shown");
    // The comparisons as a table: the pair's row with its counts and tests.
    let pair = &s["points"][0]["paired"][0];
    assert!(page.contains(&format!(
        "<tr><td><b>standard</b></td><td><b>trifocal</b></td><td data-path=\"/points/0/paired/0/both\" data-value=\"{}\">{}</td><td data-path=\"/points/0/paired/0/only_a\" data-value=\"{}\">{}</td>",
        pair["both"], pair["both"], pair["only_a"], pair["only_a"]
    )));
    assert!(page.contains("data-path=\"/points/0/paired/0/mcnemar_p_holm\""));
    // Every plot is inline.
    for plot in &report.report.plots {
        let file = plot.file_name().unwrap().to_string_lossy();
        assert!(
            page.contains(&format!("<figure id=\"{file}\"><svg")),
            "{file}"
        );
    }
}

/// The comparison catches a page that shows a wrong number.
fn a_wrong_number_on_the_page_is_caught() {
    let summary = serde_json::json!({"points": [{"x": 0.25}]});
    let page = "<td data-path=\"/points/0/x\" data-value=\"0.25\">0.2500</td>";
    assert_eq!(shown_numbers(page, &summary), 1);
    let wrong = "<td data-path=\"/points/0/x\" data-value=\"0.25\">0.2600</td>";
    assert!(std::panic::catch_unwind(|| shown_numbers(wrong, &summary)).is_err());
    let wrong_exact = "<td data-path=\"/points/0/x\" data-value=\"0.2500001\">0.2500</td>";
    assert!(std::panic::catch_unwind(|| shown_numbers(wrong_exact, &summary)).is_err());
}

/// `laservs report DIR` rebuilds the same plots and page from the files, and a directory
/// without a summary is a clear error.
fn report_rebuilds_from_the_files() {
    let dir = tempfile::tempdir().unwrap();
    let report = run(&campaign_source(), dir.path());
    let read_all = |paths: &[std::path::PathBuf]| -> Vec<Vec<u8>> {
        paths.iter().map(|p| std::fs::read(p).unwrap()).collect()
    };
    let plots = read_all(&report.report.plots);
    let pdfs = read_all(&report.report.pdfs);
    let page = std::fs::read(&report.report.page).unwrap();
    std::fs::remove_dir_all(dir.path().join(report::PLOTS)).unwrap();
    std::fs::remove_file(&report.report.page).unwrap();
    std::fs::write(dir.path().join(report::PLOTS), "not a directory").ok();
    std::fs::remove_file(dir.path().join(report::PLOTS)).unwrap();
    let rebuilt = report::rebuild(dir.path()).unwrap();
    assert_eq!(rebuilt.plots, report.report.plots);
    assert!(read_all(&rebuilt.plots) == plots, "the SVGs differ");
    // PDFs included: the conversion is deterministic.
    assert!(read_all(&rebuilt.pdfs) == pdfs, "the PDFs differ");
    assert_eq!(std::fs::read(&rebuilt.page).unwrap(), page);
    // A plot left from elsewhere does not survive a rebuild.
    std::fs::write(dir.path().join(report::PLOTS).join("stale.svg"), "<svg/>").unwrap();
    report::rebuild(dir.path()).unwrap();
    let names: BTreeSet<String> = std::fs::read_dir(dir.path().join(report::PLOTS))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(!names.contains("stale.svg"));

    // A table cut short contradicts the summary: an error, not thinner plots. As CSV (one
    // trial's rows dropped) and as a truncated Parquet file.
    let parquet = std::fs::read(dir.path().join("trials.parquet")).unwrap();
    laservs::internal::table::export_csv(dir.path(), &dir.path().join("trials.csv")).unwrap();
    std::fs::remove_file(dir.path().join("trials.parquet")).unwrap();
    let csv = std::fs::read_to_string(dir.path().join("trials.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    let n = report.summary.controllers.len();
    std::fs::write(
        dir.path().join("trials.csv"),
        lines[..lines.len() - n].join("\n") + "\n",
    )
    .unwrap();
    let err = report::rebuild(dir.path()).unwrap_err().to_string();
    assert!(err.contains("trials.csv has 29 trials"), "{err}");
    std::fs::remove_file(dir.path().join("trials.csv")).unwrap();
    std::fs::write(
        dir.path().join("trials.parquet"),
        &parquet[..parquet.len() / 2],
    )
    .unwrap();
    let err = format!("{:#}", report::rebuild(dir.path()).unwrap_err());
    assert!(err.contains("trials.parquet"), "{err}");

    let empty = tempfile::tempdir().unwrap();
    let err = report::rebuild(empty.path()).unwrap_err().to_string();
    assert!(err.contains("summary.json"), "{err}");
}

/// The `<metadata id="laservs-plot">` JSON of an SVG, after checking that it parses as XML
/// and that its polylines are the series pieces and guides the metadata counts.
fn plot_metadata(svg: &str) -> Value {
    let doc = roxmltree::Document::parse(svg).expect("the SVG parses as XML");
    let meta = doc
        .descendants()
        .find(|n| n.has_tag_name("metadata") && n.attribute("id") == Some("laservs-plot"))
        .expect("plot metadata");
    let meta: Value = serde_json::from_str(meta.text().unwrap()).unwrap();
    let drawn = doc
        .descendants()
        .filter(|n| n.has_tag_name("polyline"))
        .count();
    let counted: u64 = meta["panels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let pieces: u64 = p["series"]
                .as_array()
                .unwrap()
                .iter()
                .map(|s| s["pieces"].as_u64().unwrap())
                .sum();
            pieces + p["guides"].as_u64().unwrap()
        })
        .sum();
    assert_eq!(drawn as u64, counted, "polylines");
    meta
}

fn contains(range: &Value, v: f64) -> bool {
    range[0].as_f64().unwrap() <= v && v <= range[1].as_f64().unwrap()
}

/// The plots of the paper's report: every SVG parses, has the series it should (one path per
/// recorded trial and camera, one error curve per trial, one CDF per controller) and axis
/// ranges that contain the recorded data.
fn the_paper_report_plots_its_data() {
    let dir = tempfile::tempdir().unwrap();
    let report = common::run_campaign(&common::paper_source(), "paper.toml", dir.path());
    let recorded = recording::read(&dir.path().join(recording::FILE)).unwrap();
    assert_eq!(recorded.recordings.len(), 6);
    let svg = |name: &str| std::fs::read_to_string(dir.path().join("plots").join(name)).unwrap();
    let mut files: Vec<String> = report
        .report
        .plots
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    files.sort();
    let mut expected: Vec<String> = Law::PAPER
        .iter()
        .map(|l| format!("p0_image_paths_{}.svg", l.name()))
        .collect();
    expected.extend(["p0_error_vs_time.svg".into(), "p0_settle_cdf.svg".into()]);
    expected.sort();
    assert_eq!(files, expected);

    for rec in &recorded.recordings {
        let law = law(&rec.controller);
        let meta = plot_metadata(&svg(&format!("p0_image_paths_{}.svg", rec.controller)));
        let panels = meta["panels"].as_array().unwrap();
        assert_eq!(panels.len(), law.cameras_used(), "{}", rec.controller);
        for (cam, panel) in panels.iter().enumerate() {
            assert_eq!(panel["series"].as_array().unwrap().len(), 1);
            assert_eq!(panel["series"][0]["points"], rec.steps.len());
            for s in &rec.steps {
                let p = s.cameras[cam].truth.unwrap();
                assert!(contains(&panel["x_range"], p.u) && contains(&panel["y_range"], p.v));
            }
        }
    }

    let meta = plot_metadata(&svg("p0_error_vs_time.svg"));
    let panel = &meta["panels"][0];
    assert_eq!(panel["log_y"], true);
    // One path per law, alternate's drawn once with standard's (identical on the trial).
    let series = panel["series"].as_array().unwrap();
    assert_eq!(series.len(), 5);
    assert!(
        !series
            .iter()
            .any(|s| s["name"].as_str().unwrap().starts_with("alternate"))
    );
    assert!(svg("p0_error_vs_time.svg").contains("\nstandard ≡ alternate\n</text>"));
    for rec in &recorded.recordings {
        for s in &rec.steps {
            assert!(contains(&panel["x_range"], s.t), "t = {}", s.t);
            assert!(
                contains(&panel["y_range"], s.error_px),
                "{}: {}",
                rec.topic(),
                s.error_px
            );
        }
    }

    let meta = plot_metadata(&svg("p0_settle_cdf.svg"));
    let panel = &meta["panels"][0];
    let series = panel["series"].as_array().unwrap();
    // Alternate is identical to standard on every trial: one line for both, named so.
    assert_eq!(series.len(), 5);
    let summary = report.summary.to_json();
    let point = &summary["points"][0]["controllers"];
    let drawn = Law::PAPER.into_iter().filter(|l| *l != Law::Alternate);
    for (s, law) in series.iter().zip(drawn) {
        let name = if law == Law::Standard {
            "standard ≡ alternate".to_string()
        } else {
            law.name().to_string()
        };
        assert_eq!(s["name"], name);
        let rate = point[law.name()]["success_rate"].as_f64().unwrap();
        assert!(contains(&panel["y_range"], 0.0) && contains(&panel["y_range"], rate));
        if let Some(t) = point[law.name()]["metrics"]["settle_time_s"]["max"].as_f64() {
            assert!(contains(&panel["x_range"], t));
        }
    }
}

/// The committed report of `configs/paper.toml` is what the current code writes: the same
/// plots and the same trajectories.
fn the_committed_paper_report_is_current() {
    let committed = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/reports/paper"));
    let dir = tempfile::tempdir().unwrap();
    let report = common::run_campaign(&common::paper_source(), "paper.toml", dir.path());
    let committed_files = std::fs::read_dir(committed.join("plots")).unwrap().count();
    assert_eq!(
        committed_files,
        report.report.plots.len() + report.report.pdfs.len(),
        "reports/paper/plots has other files: rerun `laservs run configs/paper.toml --backend cpu`"
    );
    for plot in report.report.plots.iter().chain(&report.report.pdfs) {
        let name = plot.file_name().unwrap();
        let theirs = std::fs::read(committed.join("plots").join(name))
            .unwrap_or_else(|e| panic!("reports/paper/plots/{}: {e}", name.to_string_lossy()));
        assert!(
            theirs == std::fs::read(plot).unwrap(),
            "{} differs: rerun `laservs run configs/paper.toml --backend cpu`",
            name.to_string_lossy()
        );
    }
    let ours = recording::read(&dir.path().join(recording::FILE)).unwrap();
    let theirs = recording::read(&committed.join(recording::FILE)).unwrap();
    assert_eq!(ours.recordings, theirs.recordings);
    let channels = |path: &Path| {
        let bytes = std::fs::read(path).unwrap();
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let mut topics: Vec<String> = summary.channels.values().map(|c| c.topic.clone()).collect();
        topics.sort();
        topics
    };
    assert_eq!(
        channels(&committed.join(recording::FILE)),
        channels(&dir.path().join(recording::FILE)),
        "the recording's topics differ: rerun `laservs run configs/paper.toml --backend cpu`"
    );
    assert!(
        std::fs::read(committed.join(foxglove::LAYOUT_FILE)).ok()
            == std::fs::read(dir.path().join(foxglove::LAYOUT_FILE)).ok(),
        "foxglove-layout.json differs: rerun `laservs run configs/paper.toml --backend cpu`"
    );
    assert!(
        std::fs::read(committed.join("trials.parquet")).unwrap()
            == std::fs::read(dir.path().join("trials.parquet")).unwrap(),
        "trials.parquet differs: rerun `laservs run configs/paper.toml --backend cpu`"
    );
}

/// The trials and recorded trials of the committed `reports/rotation_sweep/` (`--trials 100
/// --record 5`: five first trials per law make the error plots' bands).
const ROTATION_SWEEP_TRIALS: u32 = 100;
const ROTATION_SWEEP_RECORD: u32 = 5;

/// The committed report of `configs/rotation_sweep.toml --trials 100 --record 5` is what the
/// current code writes: the same plots (SVG and PDF), trial table, layout and summary (but for
/// `run`, its timings). Its recording (30 MB) is left out of the repository.
fn the_committed_rotation_sweep_report_is_current() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let committed = root.join("reports/rotation_sweep");
    let rerun = "rerun `laservs run configs/rotation_sweep.toml --backend cpu --trials 100 --record 5` \
                 and delete reports/rotation_sweep/trajectories.mcap";
    let source = std::fs::read_to_string(root.join("configs/rotation_sweep.toml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let over = campaign::plan::Overrides {
        trials: Some(ROTATION_SWEEP_TRIALS),
        record: Some(ROTATION_SWEEP_RECORD),
        ..Default::default()
    };
    let report =
        common::run_campaign_with(&source, "configs/rotation_sweep.toml", dir.path(), over);
    let names = |d: &Path| -> BTreeSet<String> {
        std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect()
    };
    assert_eq!(
        names(&committed.join("plots")),
        names(&dir.path().join("plots")),
        "{rerun}"
    );
    for file in report.report.plots.iter().chain(&report.report.pdfs) {
        let name = file.file_name().unwrap();
        assert!(
            std::fs::read(committed.join("plots").join(name)).ok()
                == Some(std::fs::read(file).unwrap()),
            "plots/{} differs: {rerun}",
            name.to_string_lossy()
        );
    }
    for name in ["trials.parquet", foxglove::LAYOUT_FILE] {
        assert!(
            std::fs::read(committed.join(name)).ok()
                == Some(std::fs::read(dir.path().join(name)).unwrap()),
            "{name} differs: {rerun}"
        );
    }
    let summary = |d: &Path| {
        let mut v: Value =
            serde_json::from_slice(&std::fs::read(d.join(report::SUMMARY)).unwrap()).unwrap();
        v.as_object_mut().unwrap().remove("run");
        v
    };
    assert!(
        summary(&committed) == summary(dir.path()),
        "summary.json differs: {rerun}"
    );
    assert!(committed.join(report::PAGE).exists());
    assert!(!committed.join(recording::FILE).exists(), "{rerun}");
}

/// An MCAP of one camera's calibration (640 x 480) and image, the image `png`, at `image_ns`.
fn foxglove_mcap(path: &Path, png: &[u8], image_ns: u64) {
    let mut w = mcap::Writer::new(std::io::BufWriter::new(
        std::fs::File::create(path).unwrap(),
    ))
    .unwrap();
    let schema = |w: &mut mcap::Writer<_>, i: usize| {
        let (name, _, text) = foxglove::SCHEMAS[i];
        w.add_schema(name, "jsonschema", text.as_bytes()).unwrap()
    };
    let (cal, img) = (schema(&mut w, 0), schema(&mut w, 1));
    let meta = std::collections::BTreeMap::new();
    let c = w
        .add_channel(cal, "/t/camera_0/calibration", "json", &meta)
        .unwrap();
    let i = w
        .add_channel(img, "/t/camera_0/image", "json", &meta)
        .unwrap();
    let ts = |ns: u64| serde_json::json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000});
    let calibration = serde_json::json!({
        "timestamp": ts(0), "frame_id": "camera_0", "width": 640, "height": 480,
        "distortion_model": "plumb_bob", "D": [0.0, 0.0, 0.0, 0.0, 0.0],
        "K": [800.0, 0.0, 320.0, 0.0, 800.0, 240.0, 0.0, 0.0, 1.0],
        "R": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        "P": [800.0, 0.0, 320.0, 0.0, 0.0, 800.0, 240.0, 0.0, 0.0, 0.0, 1.0, 0.0],
    });
    let image = serde_json::json!({
        "timestamp": ts(0), "frame_id": "camera_0", "format": "png",
        "data": foxglove::base64(png),
    });
    for (channel, payload, time) in [(c, calibration, 0), (i, image, image_ns)] {
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: 0,
            log_time: time,
            publish_time: time,
        };
        w.write_to_known_channel(&header, &serde_json::to_vec(&payload).unwrap())
            .unwrap();
    }
    w.finish().unwrap();
}

/// The reader catches a blank image of the wrong size, a corrupted one and a log time that is
/// not the message's: it is a check that can fail.
fn the_reader_catches_bad_foxglove_messages() {
    let dir = tempfile::tempdir().unwrap();
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/read_mcap.py");
    let python = common::python_with("mcap, jsonschema");
    let read = |png: &[u8], ns: u64| {
        let path = dir.path().join("t.mcap");
        foxglove_mcap(&path, png, ns);
        std::process::Command::new(&python)
            .arg(script)
            .arg(&path)
            .output()
            .unwrap()
    };
    let good = read(&foxglove::blank_png(640, 480), 0);
    assert!(
        good.status.success(),
        "{}",
        String::from_utf8_lossy(&good.stderr)
    );
    let mut corrupt = foxglove::blank_png(640, 480);
    let n = corrupt.len();
    corrupt[n - 20] ^= 1;
    for (png, ns, why) in [
        (foxglove::blank_png(64, 48), 0, "image sizes"),
        (corrupt, 0, "bad CRC"),
        (foxglove::blank_png(640, 480), 5, "log_time 5"),
    ] {
        let out = read(&png, ns);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(why), "{why}: {err}");
    }
}

/// pypdf reads every figure's PDF: one page of the SVG's size, every font embedded and it the
/// shipped DejaVu Sans (subset), every text of the SVG in the PDF's text.
fn every_pdf_embeds_the_font_and_holds_the_svg_text() {
    let dir = tempfile::tempdir().unwrap();
    let report = run(&campaign_source(), dir.path());
    assert_eq!(report.report.pdfs.len(), report.report.plots.len());
    let seen = read_pdfs(&dir.path().join("plots"));
    assert_eq!(seen.as_object().unwrap().len(), report.report.pdfs.len());
    for (file, pdf) in seen.as_object().unwrap() {
        assert_eq!(pdf["size_pt"], pdf["svg_px"], "{file}");
        assert_eq!(pdf["embedded"], true, "{file}");
        let fonts = pdf["fonts"].as_array().unwrap();
        assert_eq!(fonts.len(), 1, "{file}: {fonts:?}");
        // A subset's name is a six-letter tag, `+`, the font's PostScript name.
        let name = fonts[0].as_str().unwrap();
        assert!(
            name.len() == 18 && name.ends_with("+DejaVuSans"),
            "{file}: {name}"
        );
        assert!(pdf["texts"].as_u64().unwrap() >= 5, "{file}");
        assert_eq!(pdf["missing_text"], serde_json::json!([]), "{file}");
    }
}

fn read_pdfs(plots: &Path) -> Value {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/read_pdf.py");
    let out = std::process::Command::new(common::python_with("pypdf"))
        .arg(script)
        .arg(plots)
        .output()
        .unwrap();
    serde_json::from_str(&common::stdout_of_success(&out)).unwrap()
}

/// The PDF reader is a check that can fail: it reports a text of the SVG that the PDF lacks, and
/// a font the PDF does not embed (a hand-written PDF naming Helvetica).
fn the_pdf_reader_catches_missing_text_and_fonts() {
    let dir = tempfile::tempdir().unwrap();
    let svg = |extra: &str| {
        format!(
            "<svg width=\"100\" height=\"50\" viewBox=\"0 0 100 50\" \
             xmlns=\"http://www.w3.org/2000/svg\"><text x=\"5\" y=\"20\" \
             font-family=\"DejaVu Sans, sans-serif\" font-size=\"16\">kept</text>{extra}</svg>"
        )
    };
    let pdf = laservs::internal::report::plots::font::pdf(&svg("")).unwrap();
    std::fs::write(dir.path().join("a.pdf"), &pdf).unwrap();
    let lost = "<text x=\"5\" y=\"40\" font-size=\"16\">lost</text>";
    std::fs::write(dir.path().join("a.svg"), svg(lost)).unwrap();
    // Helvetica, named and not embedded (offsets are rebuilt by the reader).
    let helvetica = "%PDF-1.4\n1 0 obj << /Type /Catalog /Pages 2 0 R >> endobj\n\
        2 0 obj << /Type /Pages /Kids [3 0 R] /Count 1 >> endobj\n\
        3 0 obj << /Type /Page /Parent 2 0 R /MediaBox [0 0 100 50] \
        /Resources << /Font << /F1 4 0 R >> >> /Contents 5 0 R >> endobj\n\
        4 0 obj << /Type /Font /Subtype /Type1 /BaseFont /Helvetica >> endobj\n\
        5 0 obj << /Length 38 >> stream\nBT /F1 16 Tf 5 30 Td (kept) Tj ET\nendstream endobj\n\
        trailer << /Root 1 0 R >>\nstartxref\n0\n%%EOF\n";
    std::fs::write(dir.path().join("b.pdf"), helvetica).unwrap();
    std::fs::write(dir.path().join("b.svg"), svg("")).unwrap();
    let seen = read_pdfs(dir.path());
    assert_eq!(seen["a.pdf"]["missing_text"], serde_json::json!(["lost"]));
    assert_eq!(seen["a.pdf"]["embedded"], true);
    assert_eq!(seen["b.pdf"]["embedded"], false);
    assert_eq!(seen["b.pdf"]["fonts"], serde_json::json!(["/Helvetica"]));
    assert_eq!(seen["b.pdf"]["missing_text"], serde_json::json!([]));
}

fn main() -> std::process::ExitCode {
    common::harness::prepare();
    let mut tests = Vec::new();
    tests.extend(crate::tests![
        recordings_round_trip_and_equal_the_replayed_trajectories,
        channels_carry_the_json_schema,
        the_page_shows_the_summary_and_nothing_external,
        a_wrong_number_on_the_page_is_caught,
        report_rebuilds_from_the_files,
        the_paper_report_plots_its_data,
        the_committed_paper_report_is_current,
        the_committed_rotation_sweep_report_is_current,
    ]);
    let python = common::python_need("mcap, jsonschema");
    tests.extend(
        crate::tests![
            an_independent_reader_validates_every_message,
            the_reader_catches_bad_foxglove_messages,
        ]
        .into_iter()
        .map(|t| t.needs(&python)),
    );
    let pypdf = common::python_need("pypdf");
    tests.extend(
        crate::tests![
            every_pdf_embeds_the_font_and_holds_the_svg_text,
            the_pdf_reader_catches_missing_text_and_fonts,
        ]
        .into_iter()
        .map(|t| t.needs(&pypdf)),
    );
    common::harness::run(tests)
}
