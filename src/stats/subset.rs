//! Subset simulation (Au & Beck 2001) for small failure probabilities: `P(G(u) > 1)` for
//! independent standard normal inputs `u`, through intermediate failure events `G > b_i` whose
//! thresholds are the `1 − p0` quantiles of each level, each level's samples grown from the
//! previous level's failures by Markov chains (component-wise modified Metropolis with the
//! conditional-sampling proposal of Papaioannou et al. 2015), run in lockstep so that each
//! step of every chain is one batch of evaluations. A group of inputs that must be redrawn as
//! a whole (a trial's noise) is one component whose proposal keeps it or redraws it from its
//! prior.
//!
//! Reported: the estimate; its coefficient of variation, the larger of Au & Beck's (each
//! level's chain correlation γ, blind to the correlation between levels, so biased low) and
//! the lineage estimate (each first-level sample's descendants' influence on ln p̂, which
//! carries that correlation); a log-normal 95 % interval; the evaluations per level; the
//! failures' most probable point.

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

/// The input space: `dim` independent standard normals, of which the blocks `redrawn` are
/// labels of something drawn as a whole (a trial's per-step noise): a proposal keeps such a
/// block or redraws it from its prior, never moves it a little, and the design point ignores it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Space {
    pub dim: usize,
    pub redrawn: Vec<Range<usize>>,
}

impl Space {
    /// The squared distance of `x` from the origin over the inputs that are not labels.
    pub fn norm2(&self, x: &[f64]) -> f64 {
        (0..self.dim)
            .filter(|j| !self.redrawn.iter().any(|b| b.contains(j)))
            .map(|j| x[j] * x[j])
            .sum()
    }

    /// The point of `points` nearest the origin ([`Space::norm2`]): the most probable of them.
    pub fn nearest<'p>(&self, points: impl IntoIterator<Item = &'p Vec<f64>>) -> Option<Vec<f64>> {
        points
            .into_iter()
            .min_by(|a, b| self.norm2(a).total_cmp(&self.norm2(b)))
            .cloned()
    }
}

/// One level: its threshold on G, its conditional probability and its chains' correlation.
#[derive(Clone, Debug, PartialEq)]
pub struct Level {
    pub threshold: f64,
    pub p: f64,
    pub gamma: f64,
    /// Fraction of the chains' candidates accepted (1 for the first, crude level).
    pub acceptance: f64,
    /// Evaluations of G that made this level's samples.
    pub evaluations: u64,
}

/// An estimate of a failure probability, by subset simulation or importance sampling.
#[derive(Clone, Debug, PartialEq)]
pub struct FailureEstimate {
    pub p: f64,
    pub cov: f64,
    pub ci95: [f64; 2],
    /// Evaluations of G.
    pub evaluations: u64,
    pub levels: Vec<Level>,
    /// The failure nearest the origin: the most probable failure point found.
    pub design_point: Option<Vec<f64>>,
    /// Every failing sample of the last level (importance sampling: of the final sample).
    pub failures: Vec<Vec<f64>>,
    /// Each failure's weight (1 for subset simulation, whose failures are draws of the
    /// failure's conditional distribution).
    pub weights: Vec<f64>,
    /// Importance sampling: the failures' effective sample size (Σw)²/Σw², and the proposal's
    /// mean.
    pub ess: Option<f64>,
    pub shift: Option<Vec<f64>>,
    /// Whether the last level reached G > 1 within `max_levels`; if not, `p` is the last
    /// intermediate level's probability P(G > its threshold), an upper bound.
    pub reached: bool,
}

/// Why an estimate could not be made.
#[derive(Debug, PartialEq)]
pub enum SubsetError<E> {
    /// The performance function failed.
    Evaluate(E),
    /// Draws from the prior kept landing outside the admissible set (G is NaN there).
    Inadmissible { rounds: u32 },
}

/// Standard normal numbers from Philox, keyed by the seed.
pub struct Stream {
    key: [u32; 2],
    counter: u64,
    spare: Option<f64>,
}

impl Stream {
    pub fn new(seed: u64, stream: u32) -> Self {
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

    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let w = self.words();
        let (a, b) = normal_pair(w[0], w[1]);
        self.spare = Some(b);
        a
    }

    /// A uniform number in (0, 1).
    fn uniform(&mut self) -> f64 {
        crate::cpu::rng::uniform_open(self.words()[0])
    }

    /// A point of `dim` standard normals.
    pub fn point(&mut self, dim: usize) -> Vec<f64> {
        (0..dim).map(|_| self.normal()).collect()
    }
}

/// How a component of the input moves in a chain.
#[derive(Clone, Debug, PartialEq)]
enum Move {
    /// Conditional sampling: `ρ x + √(1 − ρ²) ξ`, ρ set from the level's spread.
    Continuous(f64),
    /// Kept, or redrawn from the prior with probability [`REDRAW`].
    Redrawn,
}

/// The probability that a proposal redraws a redrawn block.
pub const REDRAW: f64 = 0.5;

/// The candidate of one chain step: every component moved by its proposal.
fn propose(x: &[f64], comps: &[(Range<usize>, Move)], rng: &mut Stream) -> Vec<f64> {
    let mut cand = x.to_vec();
    for (c, m) in comps {
        match m {
            Move::Continuous(rho) => {
                let spread = (1.0 - rho * rho).sqrt();
                for j in c.clone() {
                    cand[j] = rho * x[j] + spread * rng.normal();
                }
            }
            Move::Redrawn => {
                if rng.uniform() < REDRAW {
                    for j in c.clone() {
                        cand[j] = rng.normal();
                    }
                }
            }
        }
    }
    cand
}

/// The acceptance rate the spread of the proposals is adapted toward (Papaioannou et al. 2015).
const TARGET_ACCEPTANCE: f64 = 0.44;

/// Each continuous input's proposal correlation ρ = √(1 − σ²), σ = min(1, λ × the input's
/// standard deviation over the seeds).
fn correlations(space: &Space, seeds: &[&Vec<f64>], lambda: f64) -> Vec<(Range<usize>, Move)> {
    let n = seeds.len().max(2) as f64;
    (0..space.dim)
        .filter_map(|j| {
            if let Some(b) = space.redrawn.iter().find(|b| b.start == j) {
                return Some((b.clone(), Move::Redrawn));
            }
            if space.redrawn.iter().any(|b| b.contains(&j)) {
                return None;
            }
            let mean = seeds.iter().map(|x| x[j]).sum::<f64>() / n;
            let var = seeds.iter().map(|x| (x[j] - mean).powi(2)).sum::<f64>() / (n - 1.0);
            let sigma = (lambda * var.sqrt()).min(1.0);
            Some((j..j + 1, Move::Continuous((1.0 - sigma * sigma).sqrt())))
        })
        .collect()
}

/// A level's region: `G ≥ b` for an intermediate level (so that ties at the threshold, which a
/// performance value with atoms has, count on the side of the seeds they are), `G > 1` for the
/// failures.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Region {
    AtLeast(f64),
    Fails,
}

impl Region {
    fn contains(self, y: f64) -> bool {
        match self {
            Region::AtLeast(b) => y >= b,
            Region::Fails => y > 1.0,
        }
    }

    fn threshold(self) -> f64 {
        match self {
            Region::AtLeast(b) => b,
            Region::Fails => 1.0,
        }
    }
}

/// Au & Beck's γ of one level from its chains' values of G: the correlation of the indicator
/// of the region along the chains, summed over the lags with the weights 2 (1 − k / length).
fn chain_gamma(chains: &[Vec<f64>], b: Region, p: f64) -> f64 {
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
                sum += f64::from(u8::from(b.contains(c[l]) && b.contains(c[l + k])));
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

/// Draws from the prior until every sample is admissible (G not NaN).
const MAX_REDRAW_ROUNDS: u32 = 1000;

fn first_level<E>(
    space: &Space,
    n: usize,
    g: &mut impl FnMut(&[Vec<f64>]) -> Result<Vec<f64>, E>,
    rng: &mut Stream,
) -> Result<(Samples, u64), SubsetError<E>> {
    let mut xs: Vec<Vec<f64>> = (0..n).map(|_| rng.point(space.dim)).collect();
    let mut ys = g(&xs).map_err(SubsetError::Evaluate)?;
    let mut evaluations = n as u64;
    for round in 0.. {
        let bad: Vec<usize> = (0..n).filter(|&i| ys[i].is_nan()).collect();
        if bad.is_empty() {
            break;
        }
        if round >= MAX_REDRAW_ROUNDS {
            return Err(SubsetError::Inadmissible { rounds: round });
        }
        let fresh: Vec<Vec<f64>> = bad.iter().map(|_| rng.point(space.dim)).collect();
        let y = g(&fresh).map_err(SubsetError::Evaluate)?;
        evaluations += bad.len() as u64;
        for ((i, x), y) in bad.into_iter().zip(fresh).zip(y) {
            (xs[i], ys[i]) = (x, y);
        }
    }
    let roots = (0..n as u32).collect();
    Ok((Samples { xs, ys, roots }, evaluations))
}

/// One conditional level: `seeds` (indices of the previous level's samples above `b`) grow
/// into `n` samples by chains that step in lockstep, each round one batch of candidates, with
/// the proposals' scale `lambda`, which is then adapted toward [`TARGET_ACCEPTANCE`] for the
/// next level. Returns the samples, their values and roots (the first level's sample each
/// descends from), the chains' values, the acceptance and the evaluations.
fn conditional_level<E>(
    space: &Space,
    level: &Samples,
    seeds: &[usize],
    b: Region,
    g: &mut impl FnMut(&[Vec<f64>]) -> Result<Vec<f64>, E>,
    rng: &mut Stream,
    lambda: &mut f64,
) -> Result<Next, SubsetError<E>> {
    let (n, m) = (level.xs.len(), seeds.len());
    let lengths: Vec<usize> = (0..m).map(|c| n / m + usize::from(c < n % m)).collect();
    let seed_points: Vec<&Vec<f64>> = seeds.iter().map(|&i| &level.xs[i]).collect();
    let mut state: Vec<(Vec<f64>, f64)> = seeds
        .iter()
        .map(|&i| (level.xs[i].clone(), level.ys[i]))
        .collect();
    let mut chains: Vec<Vec<(Vec<f64>, f64)>> = state.iter().map(|s| vec![s.clone()]).collect();
    let (mut moved, mut tried) = (0u64, 0u64);
    let comps = correlations(space, &seed_points, *lambda);
    for k in 1..lengths[0] {
        let active: Vec<usize> = (0..m).filter(|&c| k < lengths[c]).collect();
        let cands: Vec<Vec<f64>> = active
            .iter()
            .map(|&c| propose(&state[c].0, &comps, rng))
            .collect();
        let values = g(&cands).map_err(SubsetError::Evaluate)?;
        for ((&c, x), y) in active.iter().zip(cands).zip(values) {
            if b.contains(y) {
                state[c] = (x, y);
                moved += 1;
            }
            chains[c].push(state[c].clone());
        }
        tried += active.len() as u64;
    }
    let values: Vec<Vec<f64>> = chains
        .iter()
        .map(|c| c.iter().map(|s| s.1).collect())
        .collect();
    let roots = (seeds.iter().zip(&chains))
        .flat_map(|(&i, c)| std::iter::repeat_n(level.roots[i], c.len()))
        .collect();
    let (xs, ys): (Vec<Vec<f64>>, Vec<f64>) = chains.into_iter().flatten().unzip();
    let acceptance = moved as f64 / tried.max(1) as f64;
    *lambda *= (acceptance - TARGET_ACCEPTANCE).exp();
    Ok(Next {
        level: Samples { xs, ys, roots },
        chains: values,
        acceptance,
        evaluations: tried,
    })
}

/// A conditional level's samples, its chains' values of G, acceptance and evaluations.
struct Next {
    level: Samples,
    chains: Vec<Vec<f64>>,
    acceptance: f64,
    evaluations: u64,
}

/// One level's samples, their values of G and their roots.
struct Samples {
    xs: Vec<Vec<f64>>,
    ys: Vec<f64>,
    roots: Vec<u32>,
}

/// Adds one level's terms to each root's influence on ln p̂: (c(r) − p n(r)) / (N p), with
/// n(r) the level's samples descending from root r and c(r) those above the threshold.
fn add_influence(influence: &mut [f64], level: &Samples, region: Region, p: f64) {
    if p <= 0.0 {
        return;
    }
    let n = level.ys.len() as f64;
    for (&r, &y) in level.roots.iter().zip(&level.ys) {
        influence[r as usize] += (f64::from(u8::from(region.contains(y))) - p) / (n * p);
    }
}

/// `P(G(u) > 1)` for `space`'s standard normal inputs, `g` evaluating a batch of points
/// (NaN: a point outside the admissible set, redrawn in the first level and rejected in the
/// chains). The same `seed` and `g` give the same estimate.
pub fn subset_simulation<E>(
    space: &Space,
    mut g: impl FnMut(&[Vec<f64>]) -> Result<Vec<f64>, E>,
    s: SubsetSettings,
    seed: u64,
) -> Result<FailureEstimate, SubsetError<E>> {
    let n = s.per_level.max(2);
    let seeds_per_level = ((s.p0 * n as f64).round() as usize).clamp(1, n - 1);
    let mut rng = Stream::new(seed, 0);
    let (mut level, first) = first_level(space, n, &mut g, &mut rng)?;
    let mut levels = Vec::new();
    let mut chains: Vec<Vec<f64>> = level.ys.iter().map(|&y| vec![y]).collect();
    let (mut acceptance, mut spent, mut lambda) = (1.0, first, 0.6);
    let mut influence = vec![0.0; n];
    let reached = loop {
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| level.ys[b].total_cmp(&level.ys[a]));
        // The level's threshold: its p0 N-th largest value.
        let b = level.ys[order[seeds_per_level - 1]];
        let last = b >= 1.0 || levels.len() + 1 >= s.max_levels;
        let region = if last {
            Region::Fails
        } else {
            Region::AtLeast(b)
        };
        let hits = level.ys.iter().filter(|&&y| region.contains(y)).count();
        let p = hits as f64 / n as f64;
        add_influence(&mut influence, &level, region, p);
        levels.push(Level {
            threshold: region.threshold(),
            p,
            gamma: chain_gamma(&chains, region, p),
            acceptance,
            evaluations: spent,
        });
        if last {
            break b > 1.0 || hits > 0;
        }
        // Every sample in the region seeds a chain (more than p0 N where values tie).
        let seeds = &order[..hits];
        let next = conditional_level(space, &level, seeds, region, &mut g, &mut rng, &mut lambda)?;
        (level, chains) = (next.level, next.chains);
        (acceptance, spent) = (next.acceptance, next.evaluations);
    };
    let lineage = influence.iter().map(|f| f * f).sum::<f64>();
    Ok(estimate(space, levels, n, level, lineage, reached))
}

/// The product of the levels' probabilities, its CoV, the log-normal interval and the
/// failures of the last level. The CoV is the larger of Au & Beck's (each level's chain
/// correlation γ, no correlation between levels) and the lineage estimate (`lineage`, the
/// variance of ln p̂ from each first-level sample's descendants, which carries the levels'
/// correlation; Lee & Whiteley 2018 for sequential Monte Carlo).
fn estimate(
    space: &Space,
    levels: Vec<Level>,
    n: usize,
    last: Samples,
    lineage: f64,
    reached: bool,
) -> FailureEstimate {
    // Not reached: the last intermediate level's probability, an upper bound.
    let counted = if reached {
        levels.len()
    } else {
        levels.len() - 1
    };
    let p: f64 = levels[..counted].iter().map(|l| l.p).product();
    let var: f64 = levels[..counted]
        .iter()
        .filter(|l| l.p > 0.0)
        .map(|l| (1.0 - l.p) / (n as f64 * l.p) * (1.0 + l.gamma))
        .sum();
    let cov = if p > 0.0 {
        var.sqrt().max(lineage.exp_m1().sqrt())
    } else {
        f64::INFINITY
    };
    let failures: Vec<Vec<f64>> = (last.xs.into_iter().zip(last.ys))
        .filter(|(_, y)| *y > 1.0)
        .map(|(x, _)| x)
        .collect();
    let design_point = space.nearest(&failures);
    FailureEstimate {
        p,
        cov,
        ci95: lognormal_interval(p, cov),
        evaluations: levels.iter().map(|l| l.evaluations).sum(),
        levels,
        design_point,
        weights: vec![1.0; failures.len()],
        failures,
        ess: None,
        shift: None,
        reached,
    }
}

/// The 95 % interval of a positive estimate `p` with coefficient of variation `cov`, taking
/// ln p̂ as normal with the variance ln(1 + CoV²).
pub fn lognormal_interval(p: f64, cov: f64) -> [f64; 2] {
    let sigma = (1.0 + cov * cov).ln().sqrt();
    [p * (-1.96 * sigma).exp(), p * (1.96 * sigma).exp()]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::special::normal_cdf;
    use crate::stats::test_util::linear;
    use rayon::prelude::*;

    const SETTINGS: SubsetSettings = SubsetSettings {
        p0: 0.1,
        per_level: 1000,
        max_levels: 12,
    };

    /// G = a·u / β with a unit: P(G > 1) = Φ(−β).
    /// Over `seeds` runs: the fraction of intervals that cover `exact`, the mean reported CoV
    /// and the CoV measured across runs.
    /// The estimate for `g` evaluated point by point.
    fn run(
        dim: usize,
        redrawn: &[Range<usize>],
        g: &(dyn Fn(&[f64]) -> f64 + Sync),
        settings: SubsetSettings,
        seed: u64,
    ) -> FailureEstimate {
        let space = Space {
            dim,
            redrawn: redrawn.to_vec(),
        };
        let batch = |xs: &[Vec<f64>]| Ok::<_, ()>(xs.iter().map(|x| g(x)).collect());
        subset_simulation(&space, batch, settings, seed).expect("no error")
    }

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
        let runs: Vec<FailureEstimate> = (0..seeds)
            .into_par_iter()
            .map(|s| run(dim, blocks, g, settings, 1000 + s))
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

    /// At β = 3, 4, 5 in `dim` normals over `seeds` runs: intervals cover Φ(−β) at least 90 %
    /// of the time and the reported CoV is at least 0.7 × the CoV across seeds.
    fn linear_is_covered(dim: usize, seeds: u64) {
        for beta in [3.0, 4.0, 5.0] {
            let exact = normal_cdf(-beta);
            let (covered, reported, measured) =
                coverage(dim, &[], &linear(dim, beta), exact, seeds);
            assert!(covered >= 0.9, "β = {beta}: covered {covered}");
            assert!(
                reported >= 0.7 * measured,
                "β = {beta}: CoV {reported} vs {measured}"
            );
        }
    }

    #[test]
    fn a_linear_limit_state_in_10_normals_is_covered() {
        linear_is_covered(10, 500);
    }

    #[test]
    fn a_linear_limit_state_in_100_normals_is_covered() {
        // 200 seeds (not 500) of 2000 samples per level: each step moves 100 coordinates.
        linear_is_covered(100, 200);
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

    /// Chains that stay in one branch make Au & Beck's CoV too small here (74 % coverage); the
    /// lineage estimate carries that correlation.
    #[test]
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
        let r = run(10, &[], &linear(10, 4.0), SETTINGS, 7);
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
