//! With exact calibration and no noise, the four correct laws converge from random admissible
//! start/target pairs, at about the rate λ, on the reference plane and on a sphere.

mod common;

use laservs::internal::cpu::rng::{NoiseKey, Stream, draw, uniform_open};
use laservs::internal::cpu::target::TargetPath;
use laservs::internal::cpu::trial::run_trial;
use laservs::internal::model::Law;
use laservs::internal::scenario::Scenario;
use nalgebra::Vector3;

const LAWS: [Law; 4] = [Law::Standard, Law::Alternate, Law::Epipolar, Law::Trifocal];

/// Uniform on the spherical cap of half-angle `cone_deg` around z, from two random words.
fn cap_direction(w0: u32, w1: u32, cone_deg: f64) -> Vector3<f64> {
    let cos_max = cone_deg.to_radians().cos();
    let cos_t = 1.0 - uniform_open(w0) * (1.0 - cos_max);
    let sin_t = (1.0 - cos_t * cos_t).sqrt();
    let phi = std::f64::consts::TAU * uniform_open(w1);
    Vector3::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t)
}

/// `n` admissible (start, target) scenarios derived from `base`.
fn random_pairs(base: &Scenario, n: usize) -> Vec<Scenario> {
    let mut out = Vec::new();
    let mut i = 0;
    while out.len() < n {
        assert!(i < 100 * n as u32, "the cap admits almost nothing");
        let w = draw(
            NoiseKey {
                seed: 2024,
                trial: i,
            },
            Stream::PixelNoise,
            0,
        );
        i += 1;
        let (start, target) = (
            cap_direction(w[0], w[1], 10.0),
            cap_direction(w[2], w[3], 10.0),
        );
        if base.admissible_spot(&start, 0.0).is_err() || base.admissible_spot(&target, 0.0).is_err()
        {
            continue;
        }
        let mut sc = base.clone();
        sc.start = start;
        sc.target = TargetPath::Fixed { beam: target };
        sc.estimate.plane = sc.target_tangent_plane().unwrap();
        out.push(sc);
    }
    out
}

/// Every law converges on every pair; returns the (min, max) rate over all of them.
fn check(base: &Scenario, label: &str) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for (i, sc) in random_pairs(base, 200).iter().enumerate() {
        for law in LAWS {
            let m = run_trial(sc, law, &mut ());
            assert!(m.converged, "{label}, pair {i}, {law}: {:?}", m.failure);
            let rate = m.rate.unwrap();
            lo = lo.min(rate);
            hi = hi.max(rate);
        }
    }
    (lo, hi)
}

#[test]
fn converge_on_the_reference_plane_at_rate_lambda() {
    let base = common::scenario(&common::paper_source());
    let (lo, hi) = check(&base, "plane");
    eprintln!("plane rates {lo}..{hi}");
    assert!(lo >= 10.0 * 0.94 && hi <= 10.0 * 1.06, "rates {lo}..{hi}");
}

#[test]
fn converge_on_a_sphere_at_about_rate_lambda() {
    let source = common::paper_with(&[(
        "kind = \"plane\"\nnormal = [-0.29552020666133955, 0.0, 0.955336489125606]\ndistance = 28.66009467376818",
        "kind = \"sphere\"\ncenter = [0.0, 0.0, 45.0]\nradius = 16.0",
    )]);
    let base = common::scenario(&source);
    let (lo, hi) = check(&base, "sphere");
    eprintln!("sphere rates {lo}..{hi}");
    assert!(lo >= 10.0 * 0.8 && hi <= 10.0 * 1.2, "rates {lo}..{hi}");
}
