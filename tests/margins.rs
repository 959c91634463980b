//! Robustness margins, the regression of success and the paired differences against
//! independent implementations: statsmodels refits every margin and regression of real
//! campaigns from their tables, scipy recomputes every Tango interval
//! (`tests/margins_statsmodels.py`), and statsmodels fits synthetic data with a known curve
//! and clustered trials as laservs does; a changed value of each kind is caught.
//! Bad `[analysis]` values are rejected naming the key.

mod common;

use laservs::internal::campaign::{self, plan::Overrides};
use laservs::internal::config::Backend;
use laservs::internal::stats::{self, Grouped, Link};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

const MODULES: &str = "statsmodels, pyarrow, scipy";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn checker(mode: &str, arg: &Path) -> std::process::Output {
    std::process::Command::new(common::python_with(MODULES))
        .arg(root().join("tests/margins_statsmodels.py"))
        .arg(mode)
        .arg(arg)
        .output()
        .unwrap()
}

fn run_source(source: &str, trials: u32, out: &Path) -> campaign::Report {
    let over = Overrides {
        out: Some(out.to_path_buf()),
        trials: Some(trials),
        backend: Some(Backend::Cpu),
        ..Default::default()
    };
    let cfg = laservs::internal::config::LoadedConfig::parse(source).unwrap();
    campaign::run(&cfg, Path::new("t.toml"), &over, true).unwrap()
}

/// The rotation sweep, and the same with the margins on ln x at the 90 % level (0° left out);
/// `robustness.toml`, whose drawn rotation error has a long tail.
fn campaigns() -> Vec<(&'static str, String, u32)> {
    let sweep = std::fs::read_to_string(root().join("configs/rotation_sweep.toml")).unwrap();
    let log = format!("{sweep}\n[analysis]\nmargin_scale = \"log\"\nmargin_level = 0.9\n");
    let robustness = std::fs::read_to_string(root().join("configs/robustness.toml")).unwrap();
    vec![
        ("rotation sweep", sweep, 300),
        ("rotation sweep, ln x", log, 200),
        ("robustness", robustness, 2000),
    ]
}

/// Every margin of three campaigns refitted by statsmodels from the table: coefficients,
/// covariance (cluster-robust by trial for the swept key) and deviance to 1e-6, the crossing,
/// Fieller's bound, the goodness of fit and every "undefined" reason.
fn statsmodels_refits_every_margin_from_the_table() {
    for (name, source, trials) in campaigns() {
        let dir = tempfile::tempdir().unwrap();
        let report = run_source(&source, trials, dir.path());
        let margins = report.summary.margins.as_ref().expect("margins");
        // The comparison must meet real fits, with margins and bounds, not only undefined ones.
        let swept_fits = margins
            .swept
            .iter()
            .flat_map(|k| k.laws.values())
            .filter(|m| m.bound.is_some())
            .count();
        let drawn_fits = report
            .summary
            .points
            .iter()
            .flat_map(|p| &p.margins)
            .flat_map(|k| k.laws.values())
            .filter(|m| m.logit.is_some())
            .count();
        if name.starts_with("rotation") {
            assert!(
                swept_fits >= 2,
                "{name}: {swept_fits} swept margins with a bound"
            );
        }
        assert!(drawn_fits >= 10, "{name}: {drawn_fits} drawn fits");
        // And the regression of success on every key must have been fitted somewhere.
        let regressions = report
            .summary
            .points
            .iter()
            .filter_map(|p| p.success_sensitivity.as_ref())
            .flat_map(|s| s.laws.values())
            .filter(|m| m.undefined.is_none())
            .count();
        assert!(regressions >= 1, "{name}: no fitted regression of success");
        let out = checker("campaign", dir.path());
        let seen: Value = serde_json::from_str(&common::stdout_of_success(&out)).unwrap();
        assert!(seen["checked"].as_u64().unwrap() >= 20, "{name}: {seen}");
    }
}

/// The negative test of the comparison: one covariance entry of one margin changed by 1e-5
/// relative, one margin said to be undefined for the wrong reason, one coefficient of the
/// regression of success moved by 1e-4 standard errors, and one limit of a paired difference's
/// Tango interval moved by 1e-6, are each caught.
fn the_statsmodels_check_catches_a_changed_margin() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = std::fs::read_to_string(root().join("configs/rotation_sweep.toml")).unwrap();
    run_source(&sweep, 300, dir.path());
    let path = dir.path().join("summary.json");
    let original: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let fitted = |s: &Value| -> String {
        s["margins"]["swept"][0]["laws"]
            .as_object()
            .unwrap()
            .iter()
            .find(|(_, m)| !m["logit"].is_null())
            .map(|(law, _)| law.clone())
            .expect("a fitted swept margin")
    };
    let law = fitted(&original);
    let edits: [(&str, Edit); 2] = [
        (
            "covariance[0][1]",
            Box::new(|m: &mut Value| {
                let c = &mut m["logit"]["covariance"][0][1];
                *c = json!(c.as_f64().unwrap() * (1.0 + 1e-5));
            }),
        ),
        (
            "undefined",
            Box::new(|m: &mut Value| {
                let u = &mut m["logit"]["undefined"];
                *u = if u.is_null() {
                    json!("slope_undetermined")
                } else {
                    Value::Null
                };
            }),
        ),
    ];
    for (what, edit) in edits {
        let mut s = original.clone();
        edit(&mut s["margins"]["swept"][0]["laws"][&law]);
        check_caught(dir.path(), &s, what, &law);
    }
    // A coefficient of the regression of success moved by 1e-4 of its standard error.
    let (p, law) = original["points"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
        .find_map(|(p, point)| {
            let laws = point["success_sensitivity"]["laws"].as_object()?;
            laws.iter()
                .find(|(_, m)| m["undefined"].is_null())
                .map(|(law, _)| (p, law.clone()))
        })
        .expect("a fitted regression of success");
    let mut s = original.clone();
    let m = &mut s["points"][p]["success_sensitivity"]["laws"][&law];
    let se = m["covariance"][1][1].as_f64().unwrap().sqrt();
    let b = &mut m["coefficients"][1];
    *b = json!(b.as_f64().unwrap() + 1e-4 * se);
    check_caught(dir.path(), &s, "coefficient 1", &law);
    // A Tango interval's lower limit moved by 1e-6.
    let mut s = original.clone();
    let pair = &mut s["points"][0]["paired"][0];
    let a = pair["a"].as_str().unwrap().to_string();
    let lo = &mut pair["difference_ci95"][0];
    *lo = json!(lo.as_f64().unwrap() + 1e-6);
    check_caught(dir.path(), &s, "Tango interval", &a);
}

/// The checker, run on `summary` written into `dir`, fails and names `what` and `law`.
fn check_caught(dir: &Path, summary: &Value, what: &str, law: &str) {
    {
        let s = summary;
        let path = dir.join("summary.json");
        std::fs::write(&path, serde_json::to_string(s).unwrap()).unwrap();
        let out = checker("campaign", dir);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{what} not caught");
        assert!(err.contains(what) && err.contains(law), "{what}: {err}");
    }
}

/// An edit of one law's margin in the summary.
type Edit = Box<dyn Fn(&mut Value)>;

/// A small generator for the synthetic data (SplitMix64).
struct Rng(u64);

impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// Synthetic data from known curves, fitted by laservs and by statsmodels: a sweep of 6 values
/// × 400 trials whose outcomes share a per-trial random effect (so the cluster-robust
/// covariance differs from the model one), and 3000 trials of a continuous predictor.
fn synthetic_fits_agree_with_statsmodels() {
    let mut rng = Rng(11);
    let mut entries = Vec::new();
    let xs = [0.0, 5.0, 10.0, 20.0, 30.0, 40.0];
    for link in Link::ALL {
        let beta = [3.0, -0.1];
        let n = 400;
        let effect: Vec<f64> = (0..n).map(|_| 1.5 * rng.normal()).collect();
        let y: Vec<Vec<bool>> = xs
            .iter()
            .map(|x| {
                effect
                    .iter()
                    .map(|u| rng.uniform() < link.mean(beta[0] + beta[1] * x + u))
                    .collect()
            })
            .collect();
        let data = Grouped {
            x: xs.to_vec(),
            m: vec![n as f64; xs.len()],
            k: y.iter()
                .map(|o| o.iter().filter(|s| **s).count() as f64)
                .collect(),
        };
        let joint: Vec<Vec<f64>> = y
            .iter()
            .map(|a| {
                y.iter()
                    .map(|b| a.iter().zip(b).filter(|(p, q)| **p && **q).count() as f64)
                    .collect()
            })
            .collect();
        let fit = stats::fit(link, &data).expect("converges");
        let robust = fit.cluster_covariance(&data, &joint, n as f64);
        // The shared effect makes the robust variance of the intercept differ from the model
        // one.
        assert!(
            (robust[0][0] / fit.covariance[0][0] - 1.0).abs() > 0.1,
            "{link:?}: {robust:?} vs {:?}",
            fit.covariance
        );
        let rows: Vec<(f64, f64, usize)> = xs
            .iter()
            .enumerate()
            .flat_map(|(j, x)| {
                let y = &y;
                (0..n).map(move |i| (*x, f64::from(u8::from(y[j][i])), i))
            })
            .collect();
        entries.push(json!({
            "name": format!("clustered sweep, {}", link.name()),
            "link": link.name(),
            "x": rows.iter().map(|r| r.0).collect::<Vec<_>>(),
            "y": rows.iter().map(|r| r.1).collect::<Vec<_>>(),
            "groups": rows.iter().map(|r| r.2).collect::<Vec<_>>(),
            "coefficients": fit.beta,
            "covariance": robust,
            "deviance": fit.deviance,
        }));
        let x: Vec<f64> = (0..3000).map(|_| 40.0 * rng.uniform()).collect();
        let s: Vec<bool> = x
            .iter()
            .map(|x| rng.uniform() < link.mean(beta[0] + beta[1] * x))
            .collect();
        let data = Grouped::of_trials(&x, &s);
        let fit = stats::fit(link, &data).expect("converges");
        entries.push(json!({
            "name": format!("continuous predictor, {}", link.name()),
            "link": link.name(),
            "x": x,
            "y": s.iter().map(|v| f64::from(u8::from(*v))).collect::<Vec<_>>(),
            "groups": Value::Null,
            "coefficients": fit.beta,
            "covariance": fit.covariance,
            "deviance": fit.deviance,
        }));
    }
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("fits.json");
    std::fs::write(&file, serde_json::to_string(&entries).unwrap()).unwrap();
    let out = checker("fits", &file);
    let seen: Value = serde_json::from_str(&common::stdout_of_success(&out)).unwrap();
    assert_eq!(seen["checked"], 4);
}

/// `[analysis]` values outside their domain are refused before any work, naming the key.
fn bad_analysis_values_are_refused() {
    for (line, key) in [
        ("margin_level = 1.0", "analysis.margin_level"),
        ("margin_level = 0", "analysis.margin_level"),
        ("margin_confidence = 0.4", "analysis.margin_confidence"),
        ("memory_mb = 0", "analysis.memory_mb"),
        ("memory_mb = -5.0", "analysis.memory_mb"),
    ] {
        let source = format!("{}\n[analysis]\n{line}\n", common::small_rotation_sweep());
        let cfg = laservs::internal::config::LoadedConfig::parse(&source).unwrap();
        let err = campaign::plan::plan(&cfg, Path::new("t.toml"), &Overrides::default())
            .err()
            .unwrap_or_else(|| panic!("{line} accepted"))
            .to_string();
        assert!(err.contains(key) && err.contains("line "), "{line}: {err}");
    }
    let source = format!(
        "{}\n[analysis]\nmargin_scale = \"cubic\"\n",
        common::small_rotation_sweep()
    );
    let Err(err) = laservs::internal::config::LoadedConfig::parse(&source) else {
        panic!("an unknown scale was accepted");
    };
    let err = err.to_string();
    assert!(
        err.contains("margin_scale") || err.contains("cubic"),
        "{err}"
    );
}

/// `analysis.drawn_fits = false` skips the per-point fits on the drawn keys and keeps the swept
/// keys' margins.
fn drawn_fits_can_be_turned_off() {
    let sweep = std::fs::read_to_string(root().join("configs/rotation_sweep.toml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let off = format!("{sweep}\n[analysis]\ndrawn_fits = false\n");
    let report = run_source(&off, 20, dir.path());
    assert!(report.summary.points.iter().all(|p| p.margins.is_empty()));
    assert!(
        report
            .summary
            .points
            .iter()
            .all(|p| p.success_sensitivity.is_none())
    );
    assert_eq!(report.summary.margins.as_ref().unwrap().swept.len(), 1);
    let on = run_source(&sweep, 20, tempfile::tempdir().unwrap().path());
    assert!(on.summary.points.iter().all(|p| !p.margins.is_empty()));
}

fn main() -> std::process::ExitCode {
    common::harness::prepare();
    let python = common::python_need(MODULES);
    let mut tests: Vec<_> = crate::tests![
        statsmodels_refits_every_margin_from_the_table,
        the_statsmodels_check_catches_a_changed_margin,
        synthetic_fits_agree_with_statsmodels,
    ]
    .into_iter()
    .map(|t| t.needs(&python))
    .collect();
    tests.extend(crate::tests![
        bad_analysis_values_are_refused,
        drawn_fits_can_be_turned_off
    ]);
    common::harness::run(tests)
}
