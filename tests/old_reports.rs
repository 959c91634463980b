//! Reports written by earlier versions still load into the typed summary: the committed
//! reports round-trip field for field, and the summaries of laservs 0.1.0 (`tests/golden/`,
//! written before a dozen fields existed) load with those fields at their defaults.

use laservs::Summary;
use serde_json::Value;
use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn committed_reports_round_trip_through_the_typed_summary() {
    for dir in ["reports/paper", "reports/rotation_sweep"] {
        let dir = root().join(dir);
        let summary = laservs::read_summary(&dir).unwrap();
        let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
        let file: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(
            serde_json::to_value(&summary).unwrap(),
            file,
            "{}: the typed summary drops or changes a field",
            dir.display()
        );
    }
}

#[test]
fn summaries_of_laservs_0_1_load() {
    for name in ["paper", "robustness", "rotation_sweep", "tracking"] {
        let path = root().join("tests/golden").join(name).join("summary.json");
        let mut v: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        // The goldens were stored without `run` (the machine's timings).
        v["run"] = serde_json::json!({"elapsed_s": 1.0, "threads": 2});
        assert!(
            v["points"][0].get("verdict").is_none(),
            "{name}: not an old summary"
        );
        let s: Summary =
            serde_json::from_value(v).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(s.points[0].verdict.is_none());
        assert_eq!(s.run.stages, Default::default());
    }
}

/// The check above is not vacuous: a summary missing a field that was always there fails.
#[test]
fn a_summary_missing_a_required_field_is_refused() {
    let dir = root().join("reports/paper");
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let mut v: Value = serde_json::from_str(&text).unwrap();
    v.as_object_mut().unwrap().remove("controllers");
    assert!(serde_json::from_value::<Summary>(v).is_err());
}
