//! `laservs claims` (issue 17): small runs on both backends keep the verdicts that hold at any
//! size, with the key numbers of docs/model.md's reference table; a shader variant in which the
//! encoder reaches the trifocal law is caught; the committed `reports/claims/` says what is
//! written here by hand, and docs/claims.md's findings are its table.

mod common;

use common::harness;
use laservs::internal::claims::criterion::{Criterion, Outcome, Statistic, Verdict};
use laservs::internal::claims::run::{self, ClaimResult, ClaimsReport, Options};
use laservs::internal::config::Backend;
use laservs::internal::engine::Engine;
use laservs::internal::model::Law;
use std::path::Path;

fn small(backend: Backend, trials: u32) -> (tempfile::TempDir, ClaimsReport) {
    let dir = tempfile::tempdir().unwrap();
    let report = run::run(&Options {
        out: dir.path().join("claims"),
        trials: Some(trials),
        backend,
        quiet: true,
    })
    .unwrap_or_else(|e| panic!("{e:#}"));
    (dir, report)
}

fn claim(r: &ClaimsReport, id: u32) -> &ClaimResult {
    r.claims.iter().find(|c| c.id == id).unwrap()
}

/// The value of the nominal bound test of `law` on `statistic`.
fn nominal(r: &ClaimsReport, id: u32, law: Law, statistic: Statistic) -> f64 {
    claim(r, id)
        .tests
        .iter()
        .find(|t| {
            matches!(&t.criterion, Criterion::Bound { law: l, statistic: s, .. } if *l == law && *s == statistic)
        })
        .and_then(|t| t.measured.value)
        .unwrap_or_else(|| panic!("claim {id} has no {statistic:?} of {law}"))
}

/// The changed trials of the identity test of `law` under `key` in claim `id`.
fn changed(r: &ClaimsReport, id: u32, law: Law, key: &str) -> u64 {
    claim(r, id)
        .tests
        .iter()
        .find(|t| {
            matches!(&t.criterion, Criterion::Identical { law: l, to, .. }
                if *l == law && to.iter().any(|(k, v)| k == key && *v != 0.0))
        })
        .and_then(|t| t.measured.changed)
        .unwrap_or_else(|| panic!("claim {id} has no identity test of {law} under {key}"))
}

/// What holds at any size on either backend: the identity tests (bitwise on the CPU, 1e-9
/// relative on the GPU), the nominal run against docs/model.md's reference numbers, and the
/// pending claim.
fn deterministic_verdicts(r: &ClaimsReport, trials: u64, bow_tolerance: f64) {
    // Claim 1: the corrected laws decay at about λ = 10/s (the reference t90 of 0.230 s is
    // ln 10 / 0.230 = 10.0/s), epipolar-printed at about half (t90 0.491 s: 4.69/s), and
    // trifocal-printed grows.
    for law in [Law::Standard, Law::Alternate, Law::Epipolar, Law::Trifocal] {
        let rate = nominal(r, 1, law, Statistic::DecayRatePerS);
        assert!((rate - 10.0).abs() < 0.3, "{law}: {rate}");
        assert!(nominal(r, 1, law, Statistic::DecayR2) > 0.999, "{law}");
    }
    let printed = nominal(r, 1, Law::EpipolarPrinted, Statistic::DecayRatePerS);
    assert!((4.3..4.8).contains(&printed), "{printed}");
    assert!(nominal(r, 1, Law::TrifocalPrinted, Statistic::DecayRatePerS) < 0.0);
    assert_eq!(claim(r, 1).verdict, Verdict::Mixed);

    // Claims 2, 3, 5: the table of tests/claims_reads.rs, through the campaigns' rows.
    for law in [Law::Epipolar, Law::Trifocal] {
        assert_eq!(changed(r, 2, law, "perturb.normal_deg"), 0, "{law}");
        assert_eq!(changed(r, 2, law, "perturb.distance_scale"), 0, "{law}");
    }
    assert_eq!(claim(r, 2).verdict, Verdict::Supported);
    // The arithmetic, counted in the program: fewer operations with more geometry.
    let ratios: Vec<f64> = claim(r, 2)
        .tests
        .iter()
        .filter(|t| t.backend.as_deref() == Some("program"))
        .map(|t| t.measured.value.unwrap())
        .collect();
    assert_eq!(ratios.len(), 2);
    assert!(ratios.iter().all(|&x| x > 0.2 && x < 1.0), "{ratios:?}");
    assert_eq!(changed(r, 3, Law::Epipolar, "perturb.normal_deg"), 0);
    assert!(changed(r, 3, Law::Standard, "perturb.normal_deg") > 0);
    // Encoder noise enters every step of a law that reads it: every trial changes.
    assert_eq!(changed(r, 5, Law::Trifocal, "sensor.encoder_noise_rad"), 0);
    assert_eq!(
        changed(r, 5, Law::Standard, "sensor.encoder_noise_rad"),
        trials
    );
    assert_eq!(
        changed(r, 5, Law::Epipolar, "sensor.encoder_noise_rad"),
        trials
    );
    assert_eq!(claim(r, 5).verdict, Verdict::Supported);

    // Claim 9: docs/model.md's straightness column (0.0000, 0.2122, 0.8009 px).
    let bow = |law| nominal(r, 9, law, Statistic::StraightnessPx { camera: 0 });
    assert!(bow(Law::Alternate) < bow_tolerance);
    assert!((bow(Law::Epipolar) - 0.2122).abs() < bow_tolerance);
    assert!((bow(Law::Trifocal) - 0.8009).abs() < bow_tolerance);
    assert!(nominal(r, 9, Law::Trifocal, Statistic::StraightnessPx { camera: 1 }) > 0.05);
    assert_eq!(claim(r, 9).verdict, Verdict::Mixed);

    // Claim 10: standard and alternate are one law; the paired test says so.
    let alt = claim(r, 10)
        .tests
        .iter()
        .find(|t| matches!(t.criterion, Criterion::Paired { .. }))
        .unwrap();
    assert_eq!(alt.measured.identical, Some(true));
    assert_eq!(alt.measured.value, Some(0.0));
    assert_eq!(alt.outcome, Outcome::Inconclusive);
    assert_eq!(claim(r, 10).verdict, Verdict::NotSupported);

    // Claim 7 is decided (no longer pending) now that the correction exists.
    assert!(
        claim(r, 7)
            .tests
            .iter()
            .all(|t| t.outcome != Outcome::Pending)
    );
}

/// The text of campaign `c`'s config in the repository, which its hash must be the hash of (a
/// committed report was run from the configs as they are).
fn config_in_repository(c: &run::CampaignRun) -> String {
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(&c.config)).unwrap();
    assert_eq!(
        c.config_hash,
        laservs::internal::campaign::config_hash(&text),
        "{}: the config changed since the run",
        c.name
    );
    text
}

fn small_cpu_run_keeps_the_deterministic_verdicts() {
    let (dir, r) = small(Backend::Cpu, 40);
    deterministic_verdicts(&r, 40, 1e-3);
    // Every test was decided on the CPU; the campaigns' hashes are those of the configs in
    // the repository, and the configs written beside the report are them.
    for c in &r.claims {
        for t in &c.tests {
            if t.outcome != Outcome::Pending {
                let expected = match &t.criterion {
                    Criterion::Bound { campaign, .. } if campaign == "program" => "program",
                    _ => "cpu",
                };
                assert_eq!(t.backend.as_deref(), Some(expected), "{}", t.says);
            }
        }
    }
    let out = dir.path().join("claims");
    for c in &r.campaigns {
        let text = config_in_repository(c);
        let copy =
            std::fs::read_to_string(out.join("configs").join(format!("{}.toml", c.name))).unwrap();
        assert_eq!(copy, text);
        if let Some(page) = &c.report {
            assert!(out.join(page).exists(), "{page}");
        }
    }
    // claims.json reads back as what was returned, and the page shows every verdict.
    assert_eq!(
        run::read(&out.join(run::FILE)).unwrap(),
        ClaimsReport { ..r.clone() }
    );
    let page = std::fs::read_to_string(out.join("index.html")).unwrap();
    for c in &r.claims {
        let cell = format!(
            "<td data-verdict=\"{}\"><b>{}</b></td>",
            c.id,
            c.verdict.name()
        );
        assert!(page.contains(&cell), "{cell}");
    }
}

fn small_gpu_run_keeps_the_deterministic_verdicts() {
    let (_dir, r) = small(Backend::Gpu, 30);
    assert_eq!(r.backend, "gpu");
    // f32 paths: the bows agree with the reference to 2e-3 px.
    deterministic_verdicts(&r, 30, 2e-3);
}

/// The shipped program with the trifocal law's rate scaled by the encoder's reading: a law
/// that reads the encoder. Test-only; nothing in the production path knows of it.
fn encoder_reaching_trifocal(backend: Backend) -> Result<Engine, laservs::internal::gpu::GpuError> {
    assert_eq!(backend, Backend::Gpu);
    let gpu = laservs::internal::gpu::device::select(laservs::internal::gpu::device::Choice::Gpu)?
        .expect("a required GPU is an adapter or an error");
    let shipped = laservs::internal::gpu::shader::source(
        laservs::internal::gpu::shader::Integers::of(&gpu.device),
    );
    let call = "return trifocal(cam0.f, cam1.f, m0, m1, pd0, pd1, false);";
    assert_eq!(shipped.matches(call).count(), 1, "the trifocal case moved");
    let variant = shipped.replace(
        call,
        "var r = trifocal(cam0.f, cam1.f, m0, m1, pd0, pd1, false); r.omega = r.omega * (1.0 + z_hat.x); return r;",
    );
    Ok(Engine::Gpu(Box::new(
        laservs::internal::gpu::runner::Runner::new(gpu, &variant)?,
    )))
}

fn a_trifocal_law_that_reads_the_encoder_is_caught() {
    let dir = tempfile::tempdir().unwrap();
    let r = run::run_on(
        &Options {
            out: dir.path().join("claims"),
            trials: Some(20),
            backend: Backend::Gpu,
            quiet: true,
        },
        &encoder_reaching_trifocal,
    )
    .unwrap_or_else(|e| panic!("{e:#}"));
    assert!(changed(&r, 5, Law::Trifocal, "sensor.encoder_noise_rad") > 0);
    assert_eq!(claim(&r, 5).verdict, Verdict::Mixed);
    // The plane is still not read: the variant changes only what the encoder reaches.
    assert_eq!(changed(&r, 2, Law::Trifocal, "perturb.normal_deg"), 0);
}

/// The verdicts of the committed full run, written here by hand from reading it once; a
/// regenerated report that changes one fails here until the change is understood.
const EXPECTED: [(u32, Verdict); 12] = [
    (1, Verdict::Mixed),
    (2, Verdict::Supported),
    (3, Verdict::Mixed),
    (4, Verdict::Supported),
    (5, Verdict::Supported),
    (6, Verdict::NotSupported),
    (7, Verdict::Supported),
    (8, Verdict::NotSupported),
    (9, Verdict::Mixed),
    (10, Verdict::NotSupported),
    (11, Verdict::Supported),
    (12, Verdict::Supported),
];

fn committed() -> ClaimsReport {
    run::read(&Path::new(env!("CARGO_MANIFEST_DIR")).join("reports/claims/claims.json")).unwrap()
}

fn the_committed_claims_report_says_what_was_written_by_hand() {
    let r = committed();
    assert_eq!(r.backend, "cpu");
    assert_eq!(
        r.trials_override, None,
        "the committed report is the full run"
    );
    let verdicts: Vec<(u32, Verdict)> = r.claims.iter().map(|c| (c.id, c.verdict)).collect();
    assert_eq!(verdicts, EXPECTED);
    deterministic_verdicts(&r, 100, 1e-3);
    // It was run from the configs in the repository.
    for c in &r.campaigns {
        config_in_repository(c);
    }
    // The catalogue has not changed since: the same tests, in the same words.
    let now: Vec<Vec<String>> = laservs::internal::claims::catalogue::claims()
        .into_iter()
        .map(|c| c.tests.into_iter().map(|t| t.says).collect())
        .collect();
    let then: Vec<Vec<String>> = r
        .claims
        .iter()
        .map(|c| c.tests.iter().map(|t| t.says.clone()).collect())
        .collect();
    assert_eq!(
        now, then,
        "the claims changed since the committed run: run `laservs claims`"
    );
}

fn the_claims_page_findings_are_the_committed_claims_table() {
    let page =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/claims.md"))
            .unwrap();
    let table = run::markdown(&committed());
    assert!(
        page.contains(&table),
        "docs/claims.md lacks the table of reports/claims/claims.json:\n{table}"
    );
}

fn main() -> std::process::ExitCode {
    harness::prepare();
    let gpu = common::gpu_need();
    let mut tests = tests![
        small_cpu_run_keeps_the_deterministic_verdicts,
        the_committed_claims_report_says_what_was_written_by_hand,
        the_claims_page_findings_are_the_committed_claims_table,
    ];
    tests.extend(
        tests![
            small_gpu_run_keeps_the_deterministic_verdicts,
            a_trifocal_law_that_reads_the_encoder_is_caught,
        ]
        .into_iter()
        .map(|t| t.needs(&gpu)),
    );
    harness::run(tests)
}
