//! laservs: how robust is each laser-steering visual servo law when calibration is wrong,
//! sensors are noisy and the tissue is not a plane?
//!
//! A campaign runs many closed-loop trials per law and sweep point, each with its own
//! calibration errors, noise, surface, start and target, and summarises them with statistics
//! (`docs/model.md` is the model, `ARCHITECTURE.md` the map of the code). From Rust, run a
//! campaign and read its summary:
//!
//! ```
//! use laservs::{Backend, LoadedConfig, Overrides};
//! use std::path::Path;
//!
//! # fn main() -> anyhow::Result<()> {
//! let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/robustness.toml");
//! let config = LoadedConfig::read(&path)?;
//! let out = tempfile::tempdir()?;
//! let overrides = Overrides {
//!     trials: Some(5),
//!     backend: Some(Backend::Cpu),
//!     out: Some(out.path().to_path_buf()),
//!     ..Default::default()
//! };
//! let report = laservs::run(&config, &path, &overrides, true)?;
//! for (law, c) in &report.summary.points[0].controllers {
//!     println!("{law}: {} of {} trials converged", c.converged, c.n);
//! }
//! // The same summary, read back from the report directory.
//! assert_eq!(laservs::read_summary(out.path())?.points, report.summary.points);
//! # Ok(())
//! # }
//! ```
//!
//! The items at the crate root are the library's interface. `internal` holds everything
//! else, for the command-line program, the tests and the benchmarks: it is not a stable API.

#![warn(missing_docs)]
// `!(x > 0.0)` is used on purpose throughout: unlike `x <= 0.0` it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

/// The modules of the crate, in the layers of `ARCHITECTURE.md`. Not a stable API.
#[doc(hidden)]
#[path = "."]
pub mod internal {
    pub mod calibration;
    pub mod campaign;
    pub mod check;
    pub mod claims;
    pub mod compare;
    pub mod config;
    pub mod cpu;
    pub mod engine;
    pub mod gpu;
    pub mod keys;
    pub mod model;
    pub mod output;
    pub mod param;
    pub mod perturb;
    pub mod report;
    pub mod resolve;
    pub mod sampler;
    pub mod scenario;
    pub mod schema;
    pub mod simulate;
    pub mod slurm;
    pub mod stats;
    pub mod table;
}

pub(crate) use internal::{
    calibration, campaign, config, cpu, engine, gpu, keys, model, output, param, perturb, report,
    resolve, sampler, scenario, schema, simulate, stats, table,
};

pub use campaign::plan::Overrides;
pub use campaign::progress::{Interrupted, Phase, Watch};
pub use campaign::{Report, run};
pub use config::{Backend, ConfigError, InFile, LoadedConfig};
pub use keys::{Key, KeyInfo};
pub use model::{Failure, Law, Metric};
pub use report::read_summary;
pub use schema::summary::{ControllerSummary, Paired, PointSummary, Summary};
