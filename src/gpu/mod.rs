//! The WGSL backend: the closed loop of `cpu::trial` in `shaders/`, one invocation per trial.

pub mod device;
pub mod error;
pub mod layout;
pub mod runner;
pub mod shader;

pub use error::GpuError;
