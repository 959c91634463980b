//! The plots of a synthetic campaign, through [`render`]. `synthetic` and `parse` also serve
//! the tests of the submodules.

use super::{Plot, render};
use crate::report::data::{Recording, ReportData, SettleTimes};
use crate::report::step::{CameraStep, Pixel, StepMessage, Xyz};
use serde_json::{Value, json};

const CONTROLLERS: [&str; 2] = ["standard", "trifocal"];
const SIZES: [[f64; 2]; 2] = [[640.0, 480.0], [800.0, 600.0]];
const A: [f64; 2] = [0.0, 1.0];
const B: [f64; 3] = [0.1, 0.5, 2.0];

fn px(p: Option<(f64, f64)>) -> Option<Pixel> {
    p.map(|(u, v)| Pixel { u, v })
}

/// 40 steps from `start` towards `target` in each camera; `tweak` edits each step.
fn recording(
    point: usize,
    trial: u32,
    controller: &str,
    reasons: &[&str],
    start: [(f64, f64); 2],
    tweak: impl Fn(&mut StepMessage),
) -> Recording {
    let target = [(320.0, 240.0), (400.0, 300.0)];
    let steps = (0..40u32)
        .map(|k| {
            let t = f64::from(k) * 0.02;
            let f = 1.0 - (-6.0 * t).exp();
            let at = |c: usize| {
                let (s, g) = (start[c], target[c]);
                // A curved path: the paper's laws do not all move in a straight line.
                let bow = 30.0 * f * (1.0 - f);
                (s.0 + (g.0 - s.0) * f + bow, s.1 + (g.1 - s.1) * f - bow)
            };
            let mut s = StepMessage {
                k,
                t,
                error_px: 200.0 * (-6.0 * t).exp(),
                error_mm: 0.0,
                cameras: (0..2)
                    .map(|c| CameraStep {
                        truth: px(Some(at(c))),
                        measured: px(Some(at(c))),
                        target: px(Some(target[c])),
                    })
                    .collect(),
                z: Xyz {
                    x: 0.0,
                    y: 0.0,
                    z: 1.0,
                },
                omega: None,
                state: "running".into(),
            };
            tweak(&mut s);
            s
        })
        .collect();
    Recording {
        point,
        trial,
        controller: controller.into(),
        reasons: reasons.iter().map(|r| r.to_string()).collect(),
        steps,
    }
}

/// Two controllers, a 2 x 3 sweep over `perturb.a` and `noise px`, recordings at points 0
/// and 4: paths broken where the spot is unseen or not finite, errors at and below zero.
pub(super) fn synthetic() -> ReportData {
    let mut points = Vec::new();
    let mut settle = Vec::new();
    for (i, a) in A.iter().enumerate() {
        for (j, b) in B.iter().enumerate() {
            let p = 3 * i + j;
            let mut cs = serde_json::Map::new();
            let mut row = Vec::new();
            for (c, name) in CONTROLLERS.iter().enumerate() {
                let n = 20 + p as u64;
                let converged = n - (2 * p + 5 * c) as u64;
                cs.insert(
                    name.to_string(),
                    json!({"n": n, "converged": converged,
                           "success_rate": converged as f64 / n as f64}),
                );
                let times: Vec<f64> = (0..converged)
                    .map(|k| 0.2 + 0.013 * k as f64 + 0.1 * c as f64)
                    .collect();
                row.push(SettleTimes::of(&times, n));
            }
            points.push(json!({"sweep": {"perturb.a": a, "noise px": b}, "controllers": cs}));
            settle.push(row);
        }
    }
    let mut recordings = Vec::new();
    for point in [0, 4] {
        for name in CONTROLLERS {
            let start = [(100.0, 80.0), (700.0, 90.0)];
            recordings.push(recording(point, 0, name, &["first"], start, |s| {
                if s.k == 10 {
                    s.cameras[0].truth = None;
                    s.error_px = f64::NAN;
                }
                if s.k == 20 {
                    s.cameras[1].truth = px(Some((f64::NAN, 3.0)));
                }
            }));
            recordings.push(recording(
                point,
                1,
                name,
                &["first"],
                [(500.0, 400.0), (50.0, 500.0)],
                |s| {
                    if s.k == 39 {
                        s.error_px = 0.0;
                    }
                },
            ));
            recordings.push(recording(
                point,
                9,
                name,
                &["worst"],
                [(20.0, 460.0), (780.0, 580.0)],
                |s| {
                    if s.k == 38 {
                        s.error_px = -1.0;
                    }
                },
            ));
        }
    }
    ReportData {
        summary: json!({"controllers": CONTROLLERS, "points": points}),
        recordings,
        settle,
        image_sizes: SIZES.to_vec(),
        tolerance_px: vec![Some(0.5); 6],
        table: "trials.parquet".into(),
    }
}

pub(super) struct Parsed {
    pub(super) meta: Value,
    polylines: usize,
    pub(super) texts: Vec<String>,
}

pub(super) fn parse(plot: &Plot) -> Parsed {
    let doc = roxmltree::Document::parse(&plot.svg)
        .unwrap_or_else(|e| panic!("{}: not XML: {e}", plot.file));
    let root = doc.root_element();
    let meta = root.first_element_child().expect("a child");
    assert_eq!(meta.tag_name().name(), "metadata", "{}", plot.file);
    assert_eq!(meta.attribute("id"), Some("laservs-plot"));
    let meta: Value = serde_json::from_str(meta.text().expect("JSON")).expect("valid JSON");
    let named = |n: &'static str| root.descendants().filter(move |e| e.has_tag_name(n));
    Parsed {
        meta,
        polylines: named("polyline").count(),
        texts: named("text")
            .filter_map(|t| t.text())
            .map(|t| t.trim().to_string())
            .collect(),
    }
}

fn range(v: &Value) -> [f64; 2] {
    [v[0].as_f64().expect("lo"), v[1].as_f64().expect("hi")]
}

/// Asserts that `r` holds every finite value of `values`; returns how many it checked.
fn holds(r: &Value, values: impl IntoIterator<Item = f64>, what: &str) -> usize {
    let [lo, hi] = range(r);
    assert!(lo < hi, "{what}: empty range [{lo}, {hi}]");
    let mut n = 0;
    for v in values.into_iter().filter(|v| v.is_finite()) {
        assert!(lo <= v && v <= hi, "{what}: {v} outside [{lo}, {hi}]");
        n += 1;
    }
    n
}

#[test]
fn renders_the_expected_files_in_order() {
    let plots = render(&synthetic()).unwrap();
    let mut expected = Vec::new();
    for p in [0, 4] {
        for c in CONTROLLERS {
            expected.push(format!("p{p}_image_paths_{c}.svg"));
        }
    }
    expected.extend([0, 4].map(|p| format!("p{p}_error_vs_time.svg")));
    expected.extend((0..6).map(|p| format!("p{p}_settle_cdf.svg")));
    expected.extend([
        "success_vs_perturb_a.svg".into(),
        "success_vs_noise_px.svg".into(),
    ]);
    expected.extend(CONTROLLERS.map(|c| format!("success_heatmap_{c}.svg")));
    let files: Vec<&str> = plots.iter().map(|p| p.file.as_str()).collect();
    assert_eq!(files, expected);
    for plot in &plots {
        let per_point = !plot.file.starts_with("success_");
        assert_eq!(plot.point.is_some(), per_point, "{}", plot.file);
    }
}

#[test]
fn every_svg_is_well_formed_labelled_and_counts_its_polylines() {
    let data = synthetic();
    for plot in render(&data).unwrap() {
        let parsed = parse(&plot);
        let panels = parsed.meta["panels"].as_array().expect("panels");
        let counted: u64 = panels
            .iter()
            .map(|p| {
                let pieces: u64 = p["series"]
                    .as_array()
                    .expect("series")
                    .iter()
                    .map(|s| s["pieces"].as_u64().expect("pieces"))
                    .sum();
                pieces + p["guides"].as_u64().expect("guides")
            })
            .sum();
        assert_eq!(parsed.polylines as u64, counted, "{}", plot.file);
        assert_eq!(
            plot.svg.matches("http").count(),
            1,
            "{}: only xmlns",
            plot.file
        );
        // The title, wrapped: its lines are the first texts.
        let lines = (1..=parsed.texts.len()).find(|&n| parsed.texts[..n].join(" ") == plot.title);
        assert!(lines.is_some(), "{}: title", plot.file);
        assert_prints(&plot);
        let label = |l: &str| parsed.texts.iter().any(|t| t == l);
        let (x, y) = match parsed.meta["kind"].as_str().expect("kind") {
            "image_paths" => ("u (px)", "v (px)"),
            "error_vs_time" => ("t (s)", "error px (log)"),
            "settle_cdf" => ("t (s)", "fraction of trials settled"),
            "success_vs_key" => ("", "success rate"),
            "success_heatmap" => ("perturb.a", "noise px"),
            k => panic!("unknown kind {k}"),
        };
        assert!(x.is_empty() || label(x), "{}: x label", plot.file);
        assert!(label(y), "{}: y label", plot.file);
        let legend: &[&str] = match parsed.meta["kind"].as_str() {
            Some("image_paths") => &["first trials", "worst trial", "start", "target"],
            Some("error_vs_time" | "settle_cdf" | "success_vs_key") => &CONTROLLERS,
            _ => &[],
        };
        for l in legend {
            assert!(label(l), "{}: legend entry {l}", plot.file);
        }
    }
}

#[test]
fn ranges_hold_every_plotted_input_value() {
    let data = synthetic();
    let recs = |p: usize, c: Option<&'static str>| {
        data.recordings
            .iter()
            .filter(move |r| r.point == p && c.is_none_or(|c| r.controller == c))
    };
    let mut checked = 0;
    for plot in render(&data).unwrap() {
        let meta = parse(&plot).meta;
        let panels = meta["panels"].as_array().unwrap();
        let f = &plot.file;
        match meta["kind"].as_str().unwrap() {
            "image_paths" => {
                let p = plot.point.unwrap();
                let c = CONTROLLERS
                    .iter()
                    .find(|c| f.ends_with(&format!("_{c}.svg")))
                    .unwrap();
                let cams = if *c == "trifocal" { 2 } else { 1 };
                assert_eq!(panels.len(), cams, "{f}");
                for (cam, panel) in panels.iter().enumerate() {
                    assert_eq!(panel["y_down"], true);
                    let pixels: Vec<Pixel> = recs(p, Some(c))
                        .flat_map(|r| &r.steps)
                        .flat_map(|s| [s.cameras[cam].truth, s.cameras[cam].target])
                        .flatten()
                        .collect();
                    let [w, h] = SIZES[cam];
                    checked += holds(
                        &panel["x_range"],
                        pixels.iter().map(|p| p.u).chain([0.0, w]),
                        f,
                    );
                    checked += holds(
                        &panel["y_range"],
                        pixels.iter().map(|p| p.v).chain([0.0, h]),
                        f,
                    );
                    assert_eq!(
                        panel["series"].as_array().unwrap().len(),
                        recs(p, Some(c)).count()
                    );
                }
            }
            "error_vs_time" => {
                let p = plot.point.unwrap();
                let [panel] = panels.as_slice() else {
                    panic!("{f}: one panel")
                };
                assert_eq!(panel["log_y"], true, "{f}");
                let steps = || recs(p, None).flat_map(|r| &r.steps);
                checked += holds(&panel["x_range"], steps().map(|s| s.t), f);
                let positive = || steps().map(|s| s.error_px).filter(|e| *e > 0.0);
                checked += holds(&panel["y_range"], positive(), f);
                // Errors at or below zero are drawn a decade below the smallest positive one.
                assert!(steps().any(|s| s.error_px <= 0.0));
                let smallest = positive().fold(f64::INFINITY, f64::min);
                let [lo, _] = range(&panel["y_range"]);
                assert!(0.0 < lo && lo <= smallest / 10.0, "{f}: {lo}");
                // A path per law's worst trial and first few, and a median per law with two
                // first trials or more.
                let drawn = recs(p, None)
                    .filter(|r| {
                        r.is_worst()
                            || data
                                .recordings
                                .iter()
                                .filter(|o| o.point == p && o.controller == r.controller)
                                .filter(|o| o.reasons.iter().any(|x| x == "first"))
                                .take(super::trajectories::SAMPLE_PATHS)
                                .any(|o| o.trial == r.trial)
                    })
                    .count();
                let medians = CONTROLLERS
                    .iter()
                    .filter(|c| {
                        recs(p, Some(c))
                            .filter(|r| r.reasons.iter().any(|x| x == "first"))
                            .count()
                            >= 2
                    })
                    .count();
                assert_eq!(
                    panel["series"].as_array().unwrap().len(),
                    drawn + medians,
                    "{f}"
                );
                assert_eq!(panel["guides"], 1, "{f}: the tolerance line");
            }
            "settle_cdf" => {
                let p = plot.point.unwrap();
                let [panel] = panels.as_slice() else {
                    panic!("{f}: one panel")
                };
                let times = data.settle[p].iter().flat_map(|s| s.steps.iter().copied());
                checked += holds(&panel["x_range"], times.chain([0.0]), f);
                let rates = data.points()[p]["controllers"]
                    .as_object()
                    .unwrap()
                    .values()
                    .map(|c| c["success_rate"].as_f64().unwrap());
                checked += holds(&panel["y_range"], rates.chain([0.0]), f);
                assert_eq!(panel["series"].as_array().unwrap().len(), CONTROLLERS.len());
            }
            "success_vs_key" => {
                let [panel] = panels.as_slice() else {
                    panic!("{f}: one panel")
                };
                let key = if f.contains("perturb") {
                    "perturb.a"
                } else {
                    "noise px"
                };
                let values = data
                    .points()
                    .iter()
                    .map(|p| p["sweep"][key].as_f64().unwrap());
                checked += holds(&panel["x_range"], values, f);
                checked += holds(&panel["y_range"], [0.0, 1.0], f);
                let guides = panel["guides"].as_u64().unwrap() as usize;
                let n_values = if key == "perturb.a" { A.len() } else { B.len() };
                assert_eq!(
                    guides,
                    CONTROLLERS.len() * n_values,
                    "{f}: one bar per point"
                );
                // A shaded Wilson band per law (no two laws are identical here).
                assert_eq!(
                    plot.svg.matches("<polygon").count(),
                    CONTROLLERS.len(),
                    "{f}: one band per law"
                );
            }
            "success_heatmap" => {
                let [panel] = panels.as_slice() else {
                    panic!("{f}: one panel")
                };
                // The axes count cells: every index of the grid, each ± 0.5.
                let ends = |n: usize| [-0.5, n as f64 - 0.5];
                checked += holds(&panel["x_range"], ends(A.len()), f);
                checked += holds(&panel["y_range"], ends(B.len()), f);
                let cells = panel["cells"].as_array().unwrap();
                assert_eq!(cells.len(), A.len() * B.len());
                for c in cells {
                    let (i, j) = (c["i"].as_u64().unwrap(), c["j"].as_u64().unwrap());
                    assert_eq!(c["x"], A[i as usize]);
                    assert_eq!(c["y"], B[j as usize]);
                }
            }
            k => panic!("unknown kind {k}"),
        }
    }
    assert!(checked > 1000, "only {checked} values checked");
}

#[test]
fn a_path_leaving_the_image_widens_its_panel() {
    let mut data = synthetic();
    // Camera 0 is 640 x 480: this path starts left of and below the image.
    data.recordings = vec![recording(
        2,
        3,
        "standard",
        &["worst"],
        [(-150.0, 900.0), (0.0, 0.0)],
        |_| {},
    )];
    let plot = render(&data).unwrap().remove(0);
    assert_eq!(plot.file, "p2_image_paths_standard.svg");
    let meta = parse(&plot).meta;
    let panel = &meta["panels"][0];
    let [x0, x1] = range(&panel["x_range"]);
    let [y0, y1] = range(&panel["y_range"]);
    assert!(x0 < -150.0 && x1 >= 640.0, "x range [{x0}, {x1}]");
    assert!(y0 <= 0.0 && y1 > 900.0, "y range [{y0}, {y1}]");
    // ...and an image that holds every path is drawn exactly at its bounds.
    let plot = render(&synthetic()).unwrap().remove(0);
    let panel = &parse(&plot).meta["panels"][0];
    assert_eq!(range(&panel["x_range"]), [0.0, 640.0]);
    assert_eq!(range(&panel["y_range"]), [0.0, 480.0]);
}

#[test]
fn broken_paths_and_errors_count_their_pieces() {
    let plots = render(&synthetic()).unwrap();
    let meta = |file: &str| parse(plots.iter().find(|p| p.file == file).unwrap()).meta;
    let series = |m: &Value, panel: usize, s: usize| m["panels"][panel]["series"][s].clone();
    // Trial 0 loses camera 0 at step 10 and has a NaN pixel in camera 1 at step 20.
    let m = meta("p0_image_paths_trifocal.svg");
    assert_eq!(series(&m, 0, 0)["pieces"], 2);
    assert_eq!(series(&m, 0, 0)["points"], 39);
    assert_eq!(series(&m, 1, 0)["pieces"], 2);
    assert_eq!(series(&m, 0, 1)["pieces"], 1);
    assert_eq!(m["panels"][0]["guides"], 3);
    // The worst trial is drawn last, on top.
    assert_eq!(series(&m, 0, 2)["name"], "trial 9 (worst)");
    // Its NaN error at step 10 breaks trial 0's error curve; zero and -1 stay, on the floor.
    let m = meta("p0_error_vs_time.svg");
    assert_eq!(series(&m, 0, 0)["pieces"], 2);
    assert_eq!(series(&m, 0, 1)["points"], 40);
    assert_eq!(series(&m, 0, 2)["points"], 40);
}

#[test]
fn output_is_deterministic() {
    assert_eq!(render(&synthetic()).unwrap(), render(&synthetic()).unwrap());
}

#[test]
fn inconsistent_input_is_an_error() {
    let mut data = synthetic();
    data.summary["points"][2]["controllers"]["standard"]["converged"] = json!(1000);
    assert!(
        render(&data)
            .unwrap_err()
            .to_string()
            .contains("converged 1000 times in 22 trials")
    );

    let mut data = synthetic();
    data.recordings[0].controller = "nonesuch".into();
    assert!(render(&data).unwrap_err().to_string().contains("nonesuch"));

    let mut data = synthetic();
    data.settle[3][1].converged += 40;
    assert!(
        render(&data)
            .unwrap_err()
            .to_string()
            .contains("settle times for")
    );

    let mut data = synthetic();
    data.image_sizes.pop();
    assert!(
        render(&data)
            .unwrap_err()
            .to_string()
            .contains("trifocal reads 2 cameras")
    );
}

#[test]
fn linear_ticks_have_no_needless_decimals() {
    use super::canvas::plain_tick;
    assert_eq!(plain_tick(&0.0), "0");
    assert_eq!(plain_tick(&50.0), "50");
    assert_eq!(plain_tick(&0.25), "0.25");
    assert_eq!(plain_tick(&(0.1 + 0.2)), "0.3");
    assert_eq!(plain_tick(&-1e-9), "0");
    assert_eq!(plain_tick(&-2.5), "-2.5");
}

/// The band by hand: errors 1, 2 and 4 px at a step give the type-7 quantiles 1.1, 2 and 3.8;
/// once the third trial has stopped on a failure it counts as infinite (1, 2, ∞): the median
/// stays 2 and the 95 % quantile is infinite. Worst trials are not in it.
#[test]
fn the_error_band_keeps_stopped_trials_in_its_denominator() {
    use super::trajectories::band;
    let path = [(1.0, 1.0), (2.0, 2.0)];
    let with = |t: u32, e: f64, stop: Option<usize>| {
        let mut r = recording(0, t, "standard", &["first"], path, move |s| s.error_px = e);
        if let Some(n) = stop {
            r.steps.truncate(n);
            r.steps.last_mut().unwrap().state = "diverged".into();
        }
        r
    };
    let (a, b, c) = (
        with(0, 1.0, None),
        with(1, 2.0, None),
        with(2, 4.0, Some(10)),
    );
    let got = band(&[&a, &b, &c]).unwrap();
    assert_eq!(got.trials, 3);
    assert_eq!(got.rows.len(), 40);
    let close = |x: f64, y: f64| (x - y).abs() < 1e-12;
    let [t, lo, mid, hi] = got.rows[5];
    assert!(close(t, 0.1) && close(lo, 1.1) && close(mid, 2.0) && close(hi, 3.8));
    let [_, lo, mid, hi] = got.rows[20];
    assert!(close(lo, 1.1) && close(mid, 2.0) && hi == f64::INFINITY);
    assert!(band(&[&a]).is_none(), "one trial makes no band");
}

/// The error plot of a point draws a band per law with two first trials (a `<polygon>`), a
/// cross where a failure stopped a trial, and the tolerance line (a guide).
#[test]
fn the_error_plot_draws_bands_crosses_and_the_tolerance() {
    let data = synthetic();
    let plot = render(&data)
        .unwrap()
        .into_iter()
        .find(|p| p.file == "p0_error_vs_time.svg")
        .unwrap();
    let parsed = parse(&plot);
    let recs: Vec<_> = data.recordings.iter().filter(|r| r.point == 0).collect();
    let laws_with_bands = CONTROLLERS
        .iter()
        .filter(|c| {
            recs.iter()
                .filter(|r| &r.controller == *c && r.reasons.iter().any(|x| x == "first"))
                .count()
                >= 2
        })
        .count();
    assert!(laws_with_bands > 0);
    assert_eq!(plot.svg.matches("<polygon").count(), laws_with_bands);
    assert!(parsed.texts.iter().any(|t| t == "tolerance 0.5 px"));
    assert!(plot.title.contains("median and 5-95 %"), "{}", plot.title);
}

/// Image panels show the image at its true proportions: the plotting area's aspect in pixels
/// is the data's (within rounding to a pixel), for 640 x 480 and for a widened panel alike.
#[test]
fn image_panels_keep_the_image_aspect() {
    let data = synthetic();
    let mut checked = 0;
    for plot in render(&data).unwrap() {
        let meta = parse(&plot).meta;
        if meta["kind"] != "image_paths" {
            continue;
        }
        for panel in meta["panels"].as_array().unwrap() {
            let [x0, x1] = range(&panel["x_range"]);
            let [y0, y1] = range(&panel["y_range"]);
            let px = &panel["plot_px"];
            let (w, h) = (px[0].as_f64().unwrap(), px[1].as_f64().unwrap());
            let (data_aspect, drawn) = ((x1 - x0) / (y1 - y0), w / h);
            assert!(
                (drawn / data_aspect - 1.0).abs() < 2.0 / h.min(w),
                "{}: drawn {drawn:.4} for data {data_aspect:.4}",
                plot.file
            );
            checked += 1;
        }
        // The image's border is drawn (a rectangle besides the frame).
        assert!(plot.svg.matches("<rect").count() >= 2 * meta["panels"].as_array().unwrap().len());
    }
    assert!(checked >= 4, "{checked}");
}

/// Every law's line carries its own marker (lines read in greyscale too), and laws identical on
/// every trial are drawn once, under one name: `a ≡ b`.
#[test]
fn laws_have_markers_and_identical_ones_are_drawn_once() {
    let mut data = synthetic();
    let distinct = |data: &ReportData, kind: &str| {
        for plot in render(data).unwrap() {
            let meta = parse(&plot).meta;
            if meta["kind"] != kind {
                continue;
            }
            let series = meta["panels"][0]["series"].as_array().unwrap().clone();
            let markers: std::collections::BTreeSet<&str> = series
                .iter()
                .map(|s| s["marker"].as_str().expect("a marker"))
                .collect();
            assert_eq!(markers.len(), series.len(), "{}", plot.file);
            return series;
        }
        panic!("no {kind} plot");
    };
    for kind in ["settle_cdf", "success_vs_key"] {
        assert_eq!(distinct(&data, kind).len(), CONTROLLERS.len(), "{kind}");
    }
    // The first two laws identical at every point.
    let (a, b) = (CONTROLLERS[0], CONTROLLERS[1]);
    for point in data.summary["points"].as_array_mut().unwrap() {
        point["paired"] = json!([{"a": a, "b": b, "identical": true}]);
    }
    for kind in ["settle_cdf", "success_vs_key"] {
        let series = distinct(&data, kind);
        assert_eq!(series.len(), CONTROLLERS.len() - 1, "{kind}");
        assert_eq!(series[0]["name"], format!("{a} ≡ {b}"), "{kind}");
    }
    // The error plots draw the later law's paths with the earlier one's, under one entry.
    for plot in render(&data).unwrap() {
        let parsed = parse(&plot);
        if parsed.meta["kind"] != "error_vs_time" {
            continue;
        }
        let names: Vec<&str> = parsed.meta["panels"][0]["series"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["name"].as_str().unwrap())
            .collect();
        assert!(
            !names.iter().any(|n| n.starts_with(b)),
            "{}: {names:?}",
            plot.file
        );
        assert!(
            parsed.texts.contains(&format!("{a} ≡ {b}")),
            "{}",
            plot.file
        );
        assert!(
            !parsed.texts.iter().any(|t| t.starts_with(b)),
            "{}",
            plot.file
        );
    }
}

#[test]
fn error_plots_say_which_trials_they_show() {
    use super::trajectories::which_trials;
    let path = [(1.0, 1.0), (2.0, 2.0)];
    let first = |t| recording(0, t, "standard", &["first"], path, |_| {});
    let worst = recording(0, 7, "epipolar", &["worst"], path, |_| {});
    let (a, b) = (first(0), first(3));
    assert_eq!(
        which_trials(&[&a, &b, &worst]),
        "trials 0-3 and each law's worst"
    );
    assert_eq!(which_trials(&[&a]), "trial 0");
    assert_eq!(which_trials(&[&worst]), "each law's worst trial");
}

/// With a fitted margin on a swept key the report gains `margin_{key}.svg`: one curve for the
/// law fitted (none for a law without a fit), its band as a polygon, the level, the Wilson
/// bars of its pooled rates, and the margin and bound as guides; the curve crosses the level
/// at the margin, by hand: logit 0.8 at x with 3 − 2x = ln 4, x = (3 − ln 4)/2.
#[test]
fn a_fitted_margin_is_drawn_with_its_band_and_guides() {
    let mut data = synthetic();
    let margin = (3.0 - 4f64.ln()) / 2.0;
    let fit = json!({"coefficients": [3.0, -2.0], "covariance": [[0.04, -0.01], [-0.01, 0.02]],
                     "deviance": 10.0, "iterations": 5, "goodness_of_fit": null,
                     "margin": margin, "bound": margin - 0.1, "undefined": null});
    data.summary["margins"] = json!({
        "settings": {"level": 0.8, "confidence": 0.95, "scale": "linear"},
        "bound_method": "fieller",
        "swept": [{
            "key": "perturb.a", "label": "a", "direction": "error", "predictor": "|x|",
            "covariance": "cluster_by_trial", "fit_test": "grouped_deviance",
            "laws": {
                "standard": {"n": 10, "successes": 5, "excluded": 0, "range": [0.0, 1.0],
                             "margin": margin, "bound": margin - 0.1, "undefined": null,
                             "better": "logit", "logit": fit, "probit": null},
                "trifocal": {"n": 10, "successes": 10, "excluded": 0, "range": [0.0, 1.0],
                             "margin": null, "bound": null, "undefined": "all_succeeded",
                             "better": null, "logit": null, "probit": null}
            }
        }]
    });
    let plots = render(&data).unwrap();
    let plot = plots
        .iter()
        .find(|p| p.file == "margin_perturb_a.svg")
        .expect("the margin plot");
    assert!(!plots.iter().any(|p| p.file == "margin_noise_px.svg"));
    let parsed = parse(plot);
    assert_prints(plot);
    assert_eq!(parsed.meta["kind"], "margin_fit");
    let panel = &parsed.meta["panels"][0];
    let series = panel["series"].as_array().unwrap();
    assert_eq!(series.len(), 1, "only the fitted law: {series:?}");
    assert_eq!(series[0]["name"], "standard (logit)");
    // The level, a Wilson bar per value of `a` (2), the margin and its bound.
    assert_eq!(panel["guides"], 1 + A.len() + 2);
    let pieces = series[0]["pieces"].as_u64().unwrap() as usize;
    assert_eq!(parsed.polylines, pieces + 1 + A.len() + 2);
    assert_eq!(plot.svg.matches("<polygon").count(), 1, "one band");
    // The x range holds the margin and its bound.
    let lo = panel["x_range"][0].as_f64().unwrap();
    assert!(lo <= margin - 0.1, "{lo}");
    let link = crate::stats::Link::Logit;
    assert!((link.mean(3.0 - 2.0 * margin) - 0.8).abs() < 1e-12);
}

/// A Saltelli design's bars: per law and point one plot, a panel per output, a whisker (guide)
/// per finite interval, every input labelled, the ranges holding every value; an undefined
/// output is a panel that says so and draws nothing.
#[test]
fn sobol_indices_are_drawn_as_bars_with_whiskers() {
    let mut data = synthetic();
    data.summary["sobol"] = json!({
        "base_samples": 10, "runs_per_point": 40, "resamples": 200, "estimators": "",
        "inputs": [{"name": "perturb.a", "label": "error a", "members": ["perturb.a"]},
                   {"name": "noise", "label": "per-step noise", "members": ["noise"]}]
    });
    let index = |first: f64, total: f64, finite: bool| {
        let ci = |v: f64| {
            if finite {
                json!([v - 0.1, v + 0.2])
            } else {
                json!([null, null])
            }
        };
        json!({"first": first, "first_ci95": ci(first), "total": total, "total_ci95": ci(total)})
    };
    let output = json!({"varied": 9, "indices": [index(-0.05, 0.7, true), index(0.2, 1.3, false)]});
    for p in 0..6 {
        data.summary["points"][p]["sobol"] = json!({
            "controllers": {
                "standard": {"success": output, "settle_time_s": {"varied": 0, "undefined": "constant"}},
                "trifocal": {"success": output, "settle_time_s": output}
            },
            "differences": []
        });
    }
    let plots = render(&data).unwrap();
    let bars: Vec<_> = plots
        .iter()
        .filter(|p| p.file.contains("_sobol_"))
        .collect();
    assert_eq!(bars.len(), 6 * CONTROLLERS.len());
    assert_eq!(bars[0].file, "p0_sobol_standard.svg");
    for plot in bars {
        let parsed = parse(plot);
        assert_prints(plot);
        assert_eq!(parsed.meta["kind"], "sobol_bars");
        let panels = parsed.meta["panels"].as_array().unwrap();
        assert_eq!(panels.len(), 2);
        // Two intervals are finite (input a's first and total): two whiskers per defined panel.
        let standard = plot.file.ends_with("standard.svg");
        assert_eq!(panels[0]["guides"], 2);
        assert_eq!(panels[1]["guides"], if standard { 0 } else { 2 });
        assert_eq!(
            parsed.polylines,
            if standard { 2 } else { 4 },
            "{}",
            plot.file
        );
        for l in ["error a", "per-step noise", "first order", "total", "index"] {
            assert!(parsed.texts.iter().any(|t| t == l), "{}: {l}", plot.file);
        }
        assert_eq!(
            parsed
                .texts
                .iter()
                .any(|t| t.contains("undefined (constant)")),
            standard,
            "{}",
            plot.file
        );
        holds(&panels[0]["x_range"], [-0.15, 0.5, 1.3, 0.0, 1.0], "x");
        holds(&panels[0]["y_range"], [0.0, 1.0], "rows");
    }
}

/// The scale of an SVG `transform` list (the square root of its determinant's magnitude):
/// rotations and translations keep sizes, `scale` and `matrix` change them.
fn transform_scale(t: &str) -> f64 {
    let mut scale = 1.0;
    for part in t.split(')').map(str::trim).filter(|p| !p.is_empty()) {
        let (name, args) = part.split_once('(').expect("name(args)");
        let args: Vec<f64> = args
            .split([',', ' '])
            .filter(|a| !a.is_empty())
            .map(|a| a.parse().expect("a number"))
            .collect();
        scale *= match name.trim() {
            "rotate" | "translate" | "skewX" | "skewY" => 1.0,
            "scale" => (args[0] * args.get(1).unwrap_or(&args[0])).abs().sqrt(),
            "matrix" => (args[0] * args[3] - args[1] * args[2]).abs().sqrt(),
            other => panic!("unknown transform {other}"),
        };
    }
    scale
}

/// Every text of `svg` too small once the figure is scaled to a 3.5-inch column: its size in
/// points is `font-size` × the transforms' scale (its own and its ancestors') × column width /
/// the `viewBox` width, at least 8 pt for tick labels (numbers, and right-aligned y-axis
/// names: nothing else is right-aligned) and 9 pt for everything else.
/// Also every figure is [`WIDTH`] wide.
pub(super) fn print_size_problems(svg: &str) -> Vec<String> {
    use super::font::COLUMN_PT;
    let doc = roxmltree::Document::parse(svg).expect("XML");
    let root = doc.root_element();
    let view: Vec<f64> = root
        .attribute("viewBox")
        .expect("a viewBox")
        .split(' ')
        .map(|v| v.parse().unwrap())
        .collect();
    let mut problems = Vec::new();
    if view[2] != f64::from(super::font::WIDTH) {
        problems.push(format!("viewBox width {}", view[2]));
    }
    let pt_per_unit = COLUMN_PT / view[2];
    for t in root.descendants().filter(|e| e.has_tag_name("text")) {
        let text = t.text().unwrap_or("").trim();
        if text.is_empty() {
            continue;
        }
        let size: f64 = t
            .attribute("font-size")
            .expect("every text has a size")
            .parse()
            .unwrap();
        let scale: f64 = t
            .ancestors()
            .filter_map(|a| a.attribute("transform"))
            .map(transform_scale)
            .product();
        let pt = size * scale * pt_per_unit;
        // Tick labels: numbers, and the right-aligned names of a y axis (Sobol' inputs).
        let tick = text.parse::<f64>().is_ok() || t.attribute("text-anchor") == Some("end");
        let floor = if tick { 8.0 } else { 9.0 };
        if pt < floor {
            problems.push(format!("\"{text}\" at {pt:.2} pt < {floor} pt"));
        }
    }
    problems
}

fn assert_prints(plot: &Plot) {
    let problems = print_size_problems(&plot.svg);
    assert!(problems.is_empty(), "{}: {problems:?}", plot.file);
}

/// The print-size check can fail: a smaller font, a scaling transform, a wider figure.
#[test]
fn small_text_is_caught() {
    let plots = render(&synthetic()).unwrap();
    let svg = &plots[0].svg;
    assert!(print_size_problems(svg).is_empty());
    let smaller = svg.replacen("font-size=\"16\"", "font-size=\"14\"", 1);
    assert_eq!(print_size_problems(&smaller).len(), 1, "a tick at 7.35 pt");
    let scaled = svg.replacen(
        "<text ",
        "<text transform=\"scale(0.8) rotate(90, 1, 1)\" ",
        1,
    );
    assert_eq!(print_size_problems(&scaled).len(), 1);
    let wider = svg.replacen("viewBox=\"0 0 480 ", "viewBox=\"0 0 960 ", 1);
    assert!(print_size_problems(&wider).len() > 10);
    assert!((transform_scale("matrix(2 0 0 2 5 5)") - 2.0).abs() < 1e-12);
}

/// Every law's line has its law's dash (solid for the first): the `<polyline>`s dashed with a
/// pattern are exactly the pieces of the series given it, and no two laws share one.
#[test]
fn law_lines_are_dashed_by_law() {
    let mut checked = 0;
    for plot in render(&synthetic()).unwrap() {
        let parsed = parse(&plot);
        let doc = roxmltree::Document::parse(&plot.svg).unwrap();
        let mut dashed = std::collections::BTreeMap::<String, u64>::new();
        for p in doc.descendants().filter(|e| e.has_tag_name("polyline")) {
            if let Some(d) = p.attribute("stroke-dasharray") {
                *dashed.entry(d.to_string()).or_default() += 1;
            }
        }
        let mut expected = std::collections::BTreeMap::<String, u64>::new();
        let mut laws = std::collections::BTreeSet::new();
        for s in parsed.meta["panels"][0]["series"].as_array().unwrap() {
            if let Some(d) = s["dash"].as_str() {
                assert!(laws.insert(d.to_string()), "{}: dash {d} twice", plot.file);
                if !d.is_empty() {
                    *expected.entry(d.to_string()).or_default() += s["pieces"].as_u64().unwrap();
                }
            }
        }
        assert_eq!(dashed, expected, "{}", plot.file);
        checked += expected.len();
    }
    assert!(checked >= 3, "{checked}");
}

/// A log axis has a labelled tick at every decade of its range.
#[test]
fn log_axes_label_every_decade() {
    use super::canvas::log_tick;
    let mut data = synthetic();
    // Errors down to 1e-5 px: seven decades.
    for r in &mut data.recordings {
        for (k, s) in r.steps.iter_mut().enumerate() {
            s.error_px = 300.0 * 10f64.powf(-(k as f64) / 5.0);
        }
    }
    let mut checked = 0;
    for plot in render(&data).unwrap() {
        let parsed = parse(&plot);
        let panel = &parsed.meta["panels"][0];
        if panel["log_y"] != true {
            continue;
        }
        let [lo, hi] = range(&panel["y_range"]);
        let decades: Vec<i32> = (lo.log10().ceil() as i32..=hi.log10().floor() as i32).collect();
        assert!(decades.len() >= 7, "{}: {decades:?}", plot.file);
        for d in decades {
            let label = log_tick(&10f64.powi(d));
            assert!(
                parsed.texts.contains(&label),
                "{}: no tick at {label}",
                plot.file
            );
            checked += 1;
        }
    }
    assert!(checked >= 14, "{checked}");
}

/// Lines are drawn with the vertices their picture needs: a straight run of 1000 collinear
/// points is its two ends, a corner is kept, and no kept line strays from a dropped vertex by
/// more than half a pixel.
#[test]
fn drawn_lines_keep_only_the_vertices_they_need() {
    use super::canvas::simplified;
    use plotters::prelude::*;
    let mut svg = String::new();
    let root = SVGBackend::with_string(&mut svg, (400, 300)).into_drawing_area();
    let chart = ChartBuilder::on(&root)
        .build_cartesian_2d(0.0..1.0, 0.0..1.0)
        .unwrap();
    let straight: Vec<(f64, f64)> = (0..1000).map(|i| (i as f64 / 999.0, 0.5)).collect();
    assert_eq!(simplified(&chart, &straight), [(0.0, 0.5), (1.0, 0.5)]);
    let corner: Vec<(f64, f64)> = (0..=100)
        .map(|i| {
            let x = i as f64 / 100.0;
            (x, if x < 0.5 { x } else { 1.0 - x })
        })
        .collect();
    let kept = simplified(&chart, &corner);
    // Its ends and its corner, and at most a vertex or two more where whole pixels round.
    assert!(kept.contains(&(0.5, 0.5)) && kept.len() <= 5, "{kept:?}");
    assert_eq!((kept[0], *kept.last().unwrap()), ((0.0, 0.0), (1.0, 0.0)));
    // A wiggle of a tenth of the height is kept in full.
    let wiggle: Vec<(f64, f64)> = (0..50)
        .map(|i| (i as f64 / 49.0, 0.5 + 0.1 * (i % 2) as f64))
        .collect();
    assert_eq!(simplified(&chart, &wiggle).len(), 50);
}
