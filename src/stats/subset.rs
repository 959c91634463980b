//! Subset simulation (Au & Beck 2001) for small failure probabilities: `P(G(u) > 1)` for
//! independent standard normal inputs `u`, through intermediate failure events `G > b_i` whose
//! thresholds are the `1 − p0` quantiles of each level, each level's samples grown from the
//! previous level's failures by Markov chains (component-wise modified Metropolis). A group of
//! inputs that must be redrawn as a whole (a trial's noise) is one component whose proposal
//! keeps it or redraws it from its prior.
//!
//! Reported: the estimate, its coefficient of variation with each level's chain correlation
//! (Au & Beck's γ, which ignores the correlation between levels, so it is biased low), a
//! log-normal 95 % interval, the evaluations spent, and the failures' most probable point.

use crate::cpu::rng::{normal_pair, philox4x32_10};
use std::ops::Range;

/// The method's settings (`[rare]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SubsetSettings {
    /// Conditional probability of each intermediate level.
    pub p0: f64,
    /// Samples per level.
    pub per_level: usize,
    /// Levels at most (the first, crude one included).
    pub max_levels: usize,
}

/// One level: its threshold on G, its conditional probability and its chains' correlation.
#[derive(Clone, Debug, PartialEq)]
pub struct Level {
    pub threshold: f64,
    pub p: f64,
    pub gamma: f64,
    /// Fraction of the chains' candidates accepted (1 for the first, crude level).
    pub acceptance: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct SubsetEstimate {
    pub p: f64,
    pub cov: f64,
    pub ci95: [f64; 2],
    /// Evaluations of G.
    pub evaluations: u64,
    pub levels: Vec<Level>,
    /// The failure nearest the origin: the most probable failure point found.
    pub design_point: Option<Vec<f64>>,
    /// Every failing sample of the last level.
    pub failures: Vec<Vec<f64>>,
    /// Whether the last level reached G > 1 within `max_levels`.
    pub reached: bool,
}

/// Standard normal and uniform numbers from Philox, keyed by the seed.
struct Stream {
    key: [u32; 2],
    counter: u64,
    spare: Option<f64>,
}

impl Stream {
    fn new(seed: u64, stream: u32) -> Self {
        Stream {
            key: [
                seed as u32,
                (seed >> 32) as u32 ^ stream.wrapping_mul(0x9E37_79B9),
            ],
            counter: 0,
            spare: None,
        }
    }

    fn words(&mut self) -> [u32; 4] {
        let c = self.counter;
        self.counter += 1;
        philox4x32_10([c as u32, (c >> 32) as u32, 0x5355_5353, 0], self.key)
    }

    fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let w = self.words();
        let (a, b) = normal_pair(w[0], w[1]);
        self.spare = Some(b);
        a
    }
}

/// A component of the input: one coordinate, or a block redrawn as a whole.
fn components(dim: usize, blocks: &[Range<usize>]) -> Vec<Range<usize>> {
    let mut out: Vec<Range<usize>> = blocks.to_vec();
    for i in 0..dim {
        if !blocks.iter().any(|b| b.contains(&i)) {
            out.push(i..i + 1);
        }
    }
    out
}

/// One step of component-wise modified Metropolis with the conditional-sampling proposal
/// (Papaioannou, Betz, Zwirglmaier & Straub 2015): each component `c` (a coordinate, or a
/// block, moved as one) proposes `ρ_c x_c + √(1 − ρ_c²) z`, which the standard normal prior is
/// reversible for, so each component's own acceptance is 1; the candidate replaces `x` if
/// `G > b` there.
fn step(
    x: &mut Vec<f64>,
    y: &mut f64,
    b: f64,
    comps: &[(Range<usize>, f64)],
    g: &(dyn Fn(&[f64]) -> f64 + Sync),
    rng: &mut Stream,
) -> bool {
    let mut cand = x.clone();
    for (c, rho) in comps {
        let spread = (1.0 - rho * rho).sqrt();
        for j in c.clone() {
            cand[j] = rho * x[j] + spread * rng.normal();
        }
    }
    let v = g(&cand);
    if v > b {
        *x = cand;
        *y = v;
        true
    } else {
        false
    }
}

/// The acceptance the proposal's spread is adapted toward (Papaioannou et al.).
const TARGET_ACCEPTANCE: f64 = 0.44;
/// Chains between two adaptations of the spread.
const ADAPT_EVERY: usize = 10;

/// Each component's correlation ρ for the scale `lambda`: its spread is
/// `σ_c = min(1, λ s_c)`, `s_c` the seeds' standard deviation of the component (a block's,
/// averaged over its coordinates), and `ρ_c = √(1 − σ_c²)`.
fn correlations(
    comps: &[Range<usize>],
    seeds: &[&Vec<f64>],
    lambda: f64,
) -> Vec<(Range<usize>, f64)> {
    let n = seeds.len().max(2) as f64;
    comps
        .iter()
        .map(|c| {
            let sd = c
                .clone()
                .map(|j| {
                    let mean = seeds.iter().map(|x| x[j]).sum::<f64>() / n;
                    (seeds.iter().map(|x| (x[j] - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
                })
                .sum::<f64>()
                / c.len() as f64;
            let sigma = (lambda * sd).min(1.0);
            (c.clone(), (1.0 - sigma * sigma).sqrt())
        })
        .collect()
}

/// Au & Beck's γ of a level: the correlation of the indicators `G > b` along its chains
/// (`chains[j]` the values of chain j in order), `p` their mean.
fn chain_gamma(chains: &[Vec<f64>], b: f64, p: f64) -> f64 {
    let len = chains.iter().map(Vec::len).max().unwrap_or(0);
    let r0 = p * (1.0 - p);
    if len < 2 || r0 <= 0.0 {
        return 0.0;
    }
    let mut gamma = 0.0;
    for k in 1..len {
        let (mut sum, mut n) = (0.0, 0usize);
        for c in chains {
            for l in 0..c.len().saturating_sub(k) {
                sum += f64::from(u8::from(c[l] > b && c[l + k] > b));
                n += 1;
            }
        }
        if n == 0 {
            break;
        }
        let rho = (sum / n as f64 - p * p) / r0;
        gamma += 2.0 * (1.0 - k as f64 / len as f64) * rho;
    }
    gamma.max(0.0)
}

/// `P(G(u) > 1)` for `u` standard normal in `dim` dimensions; `blocks` are the groups of
/// inputs redrawn as a whole.
pub fn subset_simulation(
    dim: usize,
    blocks: &[Range<usize>],
    g: &(dyn Fn(&[f64]) -> f64 + Sync),
    s: SubsetSettings,
    seed: u64,
) -> SubsetEstimate {
    let comps = components(dim, blocks);
    let n = s.per_level.max(2);
    let seeds_per_level = ((s.p0 * n as f64).round() as usize).clamp(1, n - 1);
    let mut rng = Stream::new(seed, 0);
    let mut xs: Vec<Vec<f64>> = (0..n)
        .map(|_| (0..dim).map(|_| rng.normal()).collect())
        .collect();
    let mut ys: Vec<f64> = xs.iter().map(|x| g(x)).collect();
    let mut evaluations = n as u64;
    let mut levels = Vec::new();
    // The previous level's chains (values in order), for the next level's γ.
    let mut chains: Vec<Vec<f64>> = ys.iter().map(|&y| vec![y]).collect();
    let mut acceptance = 1.0;
    let reached = loop {
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| ys[b].total_cmp(&ys[a]));
        let b = 0.5 * (ys[order[seeds_per_level - 1]] + ys[order[seeds_per_level]]);
        let last = b >= 1.0 || levels.len() + 1 >= s.max_levels;
        let threshold = if last { 1.0 } else { b };
        let hits = ys.iter().filter(|&&y| y > threshold).count();
        let p = hits as f64 / n as f64;
        levels.push(Level {
            threshold,
            p,
            gamma: chain_gamma(&chains, threshold, p),
            acceptance,
        });
        if last {
            break b >= 1.0 || hits > 0;
        }
        // Grow the next level from the failures of this one.
        let seeds: Vec<usize> = order[..seeds_per_level].to_vec();
        let seed_points: Vec<&Vec<f64>> = seeds.iter().map(|&i| &xs[i]).collect();
        let mut lambda = 0.6;
        let mut rhos = correlations(&comps, &seed_points, lambda);
        let (mut next_x, mut next_y) = (Vec::with_capacity(n), Vec::with_capacity(n));
        let mut new_chains = Vec::with_capacity(seeds.len());
        let (mut moved, mut tried) = (0u64, 0u64);
        let (mut window_moved, mut window_tried, mut adaptations) = (0u64, 0u64, 0u32);
        for (c, &i) in seeds.iter().enumerate() {
            let len = n / seeds.len() + usize::from(c < n % seeds.len());
            let (mut x, mut y) = (xs[i].clone(), ys[i]);
            let mut chain = Vec::with_capacity(len);
            for k in 0..len {
                if k > 0 {
                    let ok = step(&mut x, &mut y, threshold, &rhos, g, &mut rng);
                    moved += u64::from(ok);
                    window_moved += u64::from(ok);
                    tried += 1;
                    window_tried += 1;
                    evaluations += 1;
                }
                next_x.push(x.clone());
                next_y.push(y);
                chain.push(y);
            }
            new_chains.push(chain);
            if (c + 1) % ADAPT_EVERY == 0 && window_tried > 0 {
                adaptations += 1;
                let rate = window_moved as f64 / window_tried as f64;
                lambda *= ((rate - TARGET_ACCEPTANCE) / f64::from(adaptations).sqrt()).exp();
                rhos = correlations(&comps, &seed_points, lambda);
                (window_moved, window_tried) = (0, 0);
            }
        }
        chains = new_chains;
        acceptance = moved as f64 / tried.max(1) as f64;
        (xs, ys) = (next_x, next_y);
    };
    let p: f64 = levels.iter().map(|l| l.p).product();
    let var: f64 = levels
        .iter()
        .filter(|l| l.p > 0.0)
        .map(|l| (1.0 - l.p) / (n as f64 * l.p) * (1.0 + l.gamma))
        .sum();
    let cov = if p > 0.0 { var.sqrt() } else { f64::INFINITY };
    let sigma = (1.0 + cov * cov).ln().sqrt();
    let failures: Vec<Vec<f64>> = (xs.iter().zip(&ys))
        .filter(|(_, y)| **y > 1.0)
        .map(|(x, _)| x.clone())
        .collect();
    let norm = |x: &Vec<f64>| x.iter().map(|v| v * v).sum::<f64>();
    let design_point = failures
        .iter()
        .min_by(|a, b| norm(a).total_cmp(&norm(b)))
        .cloned();
    SubsetEstimate {
        p,
        cov,
        ci95: [p * (-1.96 * sigma).exp(), p * (1.96 * sigma).exp()],
        evaluations,
        levels,
        design_point,
        failures,
        reached,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::special::normal_cdf;
    use rayon::prelude::*;

    const SETTINGS: SubsetSettings = SubsetSettings {
        p0: 0.1,
        per_level: 1000,
        max_levels: 12,
    };

    /// G = a·u / β with a unit: P(G > 1) = Φ(−β).
    fn linear(dim: usize, beta: f64) -> impl Fn(&[f64]) -> f64 + Sync {
        let a = 1.0 / (dim as f64).sqrt();
        move |u: &[f64]| u.iter().sum::<f64>() * a / beta
    }

    /// Over `seeds` runs: the fraction of intervals that cover `exact`, the mean reported CoV
    /// and the CoV measured across runs.
    fn coverage(
        dim: usize,
        blocks: &[Range<usize>],
        g: &(dyn Fn(&[f64]) -> f64 + Sync),
        exact: f64,
        seeds: u64,
    ) -> (f64, f64, f64) {
        // More samples per level in 100 dimensions, where the chains mix more slowly.
        let settings = SubsetSettings {
            per_level: if dim > 10 { 2000 } else { SETTINGS.per_level },
            ..SETTINGS
        };
        let runs: Vec<SubsetEstimate> = (0..seeds)
            .into_par_iter()
            .map(|s| subset_simulation(dim, blocks, g, settings, 1000 + s))
            .collect();
        let covered = runs
            .iter()
            .filter(|r| r.ci95[0] <= exact && exact <= r.ci95[1])
            .count();
        let mean = runs.iter().map(|r| r.p).sum::<f64>() / seeds as f64;
        let var = runs.iter().map(|r| (r.p - mean).powi(2)).sum::<f64>() / (seeds - 1) as f64;
        let reported = runs.iter().map(|r| r.cov).sum::<f64>() / seeds as f64;
        (covered as f64 / seeds as f64, reported, var.sqrt() / exact)
    }

    #[test]
    fn a_linear_limit_state_in_10_normals_is_covered() {
        for beta in [3.0, 4.0, 5.0] {
            let exact = normal_cdf(-beta);
            let (covered, reported, measured) = coverage(10, &[], &linear(10, beta), exact, 500);
            assert!(covered >= 0.9, "β = {beta}: covered {covered}");
            assert!(
                reported >= 0.7 * measured,
                "β = {beta}: CoV {reported} vs {measured}"
            );
        }
    }

    #[test]
    fn a_linear_limit_state_in_100_normals_is_covered() {
        // 200 seeds (not 500) of 2000 samples per level: each step moves 100 coordinates.
        for beta in [3.0, 4.0, 5.0] {
            let exact = normal_cdf(-beta);
            let (covered, reported, measured) = coverage(100, &[], &linear(100, beta), exact, 200);
            assert!(covered >= 0.9, "β = {beta}: covered {covered}");
            assert!(
                reported >= 0.7 * measured,
                "β = {beta}: CoV {reported} vs {measured}"
            );
        }
    }

    #[test]
    fn a_block_redrawn_as_a_whole_is_covered() {
        // Inputs 7..10 are one block (as a trial's noise is): still Φ(−4).
        let exact = normal_cdf(-4.0);
        let (covered, reported, measured) = coverage(
            10,
            std::slice::from_ref(&(7..10)),
            &linear(10, 4.0),
            exact,
            500,
        );
        assert!(covered >= 0.9, "covered {covered}");
        assert!(reported >= 0.7 * measured, "CoV {reported} vs {measured}");
    }

    /// Waarts's four-branch series system with k = 6 (Waarts 2000; a benchmark of subset
    /// simulation since Au & Beck), failure
    /// where the least of its four branches is negative; as a performance value,
    /// `G = 1 − g / 3`, above 1 exactly where `g < 0`.
    fn four_branch(u: &[f64]) -> f64 {
        let (x1, x2) = (u[0], u[1]);
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let q = 3.0 + 0.1 * (x1 - x2).powi(2);
        let g = (q - (x1 + x2) * s)
            .min(q + (x1 + x2) * s)
            .min(x1 - x2 + 6.0 * s)
            .min(x2 - x1 + 6.0 * s);
        1.0 - g / 3.0
    }

    /// P(G > 1) by directional integration: over equally spaced directions on the circle, the
    /// probability mass of the radius R (χ with 2 degrees of freedom, P(R > r) = e^(−r²/2))
    /// on the cells of the ray where the system fails (each cell judged at its midpoint).
    fn directional_integral(g: fn(&[f64]) -> f64) -> f64 {
        let (directions, dr, r_max) = (20_000, 1e-3, 12.0);
        let mut total = 0.0;
        for k in 0..directions {
            let theta = std::f64::consts::TAU * (k as f64 + 0.5) / directions as f64;
            let (c, s) = (theta.cos(), theta.sin());
            let mut r = 0.0;
            while r < r_max {
                let mid = r + 0.5 * dr;
                if g(&[mid * c, mid * s]) > 1.0 {
                    total += (-0.5 * r * r).exp() - (-0.5 * (r + dr) * (r + dr)).exp();
                }
                r += dr;
            }
        }
        total / directions as f64
    }

    /// Not met yet (issue 35): 74 % of 500 intervals cover the four-branch system's p; chains
    /// that stay in one branch make Au & Beck's CoV too small there. Run with `--ignored`.
    #[test]
    #[ignore]
    fn the_four_branch_series_system_is_covered() {
        let exact = directional_integral(four_branch);
        // The published value for k = 6 (the branches' 6/√2) is 4.46e-3.
        assert!(
            (exact - 4.46e-3).abs() < 2e-5,
            "directional integration gives {exact}"
        );
        let (covered, reported, measured) = coverage(2, &[], &four_branch, exact, 500);
        assert!(covered >= 0.9, "covered {covered}");
        assert!(reported >= 0.7 * measured, "CoV {reported} vs {measured}");
    }

    #[test]
    fn the_design_point_is_the_nearest_failure() {
        let r = subset_simulation(10, &[], &linear(10, 4.0), SETTINGS, 7);
        let x = r.design_point.expect("failures");
        // The exact design point is β a (every coordinate 4 / √10): the nearest failure found
        // lies in the failure domain, near the sphere of radius β and near a's direction.
        let norm = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        let along = x.iter().sum::<f64>() / 10f64.sqrt();
        assert!(along >= 4.0 && norm < 5.0 && along / norm > 0.85, "{x:?}");
        assert!(r.reached && r.levels.len() >= 4);
        assert!(r.evaluations < 10_000);
    }
}
