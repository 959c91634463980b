//! laservs: how robust is each laser-steering visual servo law when calibration is wrong,
//! sensors are noisy and the tissue is not a plane?
//!
//! `cpu` is the f64 reference of `docs/model.md`; `scenario` is a fully specified trial; `config` and
//! `resolve` turn a TOML file into scenarios; `simulate` runs one scenario per law.

// `!(x > 0.0)` is used on purpose throughout: unlike `x <= 0.0` it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod calibration;
pub mod campaign;
pub mod check;
pub mod claims;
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
