//! Statistics for the Monte Carlo campaign report: confidence intervals for success rates,
//! quantile summaries, paired tests between laws, and rank correlation.
//!
//! Everything is plain `f64` code with the special functions written out here, so that the
//! report does not pull in a statistics crate for a handful of formulas. Every function is a
//! pure function of its arguments.
//!
//! One file per topic: `intervals` (Wilson), `quantiles` (quantiles and [`Summary`]), `paired`
//! (McNemar, Wilcoxon), `ranks` (average ranks, Spearman), `subset` (subset simulation of
//! small failure probabilities) and `special` (erfc, Φ, ln Γ and the pieces of Loader's
//! binomial probabilities). Everything public is re-exported here, so
//! callers write `crate::stats::wilson_interval` whichever file it lives in.

mod glm;
mod importance;
mod intervals;
mod logistic;
mod paired;
mod quantiles;
mod ranks;
mod shift;
mod sobol;
mod special;
mod subset;
mod tango;

pub use glm::{
    Crossing, Fit, GoodnessOfFit, Group, Grouped, Link, Mat2, Observations, ScanError, Shape, Side,
    Undefined, band, crossing, fit, fit_observations,
};
pub use importance::importance_sampling;
pub use intervals::{Z95, wilson_interval};
pub use logistic::{LogisticFit, Rows, logistic, logistic_rows};
pub use paired::{
    Ties, WilcoxonResult, holm, holm_defined, mcnemar_exact, wilcoxon_of, wilcoxon_signed_rank,
};
pub use quantiles::{Summary, quantile_sorted, summarize, summarize_sorted};
pub use ranks::{average_ranks, spearman, spearman_of_sums};
pub use shift::hodges_lehmann;
pub use sobol::{SobolIndex, SobolUndefined, sobol_indices, sobol_point_estimates};
pub use special::{chi2_sf, erfc, gamma_q, ln_gamma, normal_cdf, normal_pdf, normal_quantile};
pub use subset::{
    FailureEstimate, Level, REDRAW, Space, Stream as NormalStream, SubsetError, SubsetSettings,
    lognormal_interval, subset_simulation,
};
pub use tango::{tango_interval, tango_z};

/// Comparisons shared by the unit tests of every file.
#[cfg(test)]
mod test_util {
    /// A linear limit state in `dim` standard normals at reliability index β, as a performance
    /// value: `G = (Σ u / √dim) / β`, above 1 with probability Φ(−β).
    pub(super) fn linear(dim: usize, beta: f64) -> impl Fn(&[f64]) -> f64 + Sync {
        let a = 1.0 / (dim as f64).sqrt();
        move |u: &[f64]| u.iter().sum::<f64>() * a / beta
    }

    pub(super) fn assert_close(actual: f64, expected: f64, tol: f64) {
        assert!(
            (actual - expected).abs() <= tol,
            "{actual:e} differs from {expected:e} by more than {tol:e}"
        );
    }

    pub(super) fn assert_rel(actual: f64, expected: f64, rel: f64) {
        assert!(
            ((actual - expected) / expected).abs() <= rel,
            "{actual:e} differs from {expected:e} by more than {rel:e} relative"
        );
    }
}
