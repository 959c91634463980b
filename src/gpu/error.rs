//! What can go wrong on the WGSL backend, one variant per kind of failure.
//!
//! Each message names the device (its [`describe`](super::device::describe) text) and, where
//! wgpu said why, wgpu's words. Where a message quotes an underlying error, the error is a
//! field of its variant and not a `#[source]`: it is already in the message, and a report that
//! walks the chain (anyhow's `{:#}`, which `main` prints) would repeat it.

use super::layout::MAX_LAWS;
use crate::model::Law;
use std::fmt;

/// An error of the WGSL backend: finding and opening a device, compiling the program, running
/// it and reading its results back.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// A GPU was required and the compiled backends found no adapter.
    #[error(
        "no GPU adapter found (backends {backends:?}); for a software Vulkan driver install \
         mesa-vulkan-drivers (lavapipe), or check the GPU driver and VK_ICD_FILENAMES"
    )]
    NoAdapter { backends: wgpu::Backends },
    /// Adapters exist but none could open a device: each one's failure, in the order tried.
    #[error("no adapter could open a device:{}", Listed(failures))]
    NoDevice { failures: Vec<OpenError> },
    /// The WGSL program does not compile on the device.
    #[error(transparent)]
    Program(#[from] ProgramError),
    /// What the device reported of its own accord since the last check: validation errors, out
    /// of memory, a lost device.
    #[error("wgpu on {device}: {}", Joined(reports))]
    Reported {
        device: String,
        reports: Vec<Report>,
    },
    /// Waiting for the device's work failed.
    #[error("waiting for {device}: {cause}")]
    Wait {
        device: String,
        cause: wgpu::PollError,
    },
    /// A buffer's mapping never resolved, though the device finished its work.
    #[error("the {what} was never mapped")]
    NeverMapped { what: &'static str },
    /// Mapping a buffer (`what`, e.g. "results buffer") for the host failed.
    #[error("mapping the {what}: {cause}")]
    Map {
        what: &'static str,
        cause: wgpu::BufferAsyncError,
    },
    /// A mapped buffer's range could not be viewed: `access` is "reading" or "writing".
    #[error("{access} the {what}: {cause}")]
    View {
        access: &'static str,
        what: &'static str,
        cause: wgpu::MapRangeError,
    },
    /// More trials than a run counts (a u32).
    #[error("{trials} trials: at most u32::MAX per run")]
    TooManyTrials { trials: usize },
    /// A batch size outside what the device takes with this many laws.
    #[error("batch of {batch} trials: this device takes 1 to {capacity} with {laws} laws")]
    BatchSize {
        batch: u32,
        capacity: u32,
        laws: u32,
    },
    /// A dispatch of no law, or of more than the program has result slots for.
    #[error("{laws} laws: a dispatch runs 1 to {}", MAX_LAWS)]
    LawCount { laws: usize },
    /// A law listed twice in one dispatch.
    #[error("`{law}` is listed twice: a dispatch runs each law once")]
    LawTwice { law: Law },
    /// One trial's step records (`steps` per law: its steps and its start) do not fit the
    /// largest buffer the device allows.
    #[error(
        "a trial of {steps} steps with {laws} laws needs {bytes} bytes of records, more than \
         {device} can hold in one buffer"
    )]
    RecordsTooLarge {
        steps: u32,
        laws: u32,
        bytes: u64,
        device: String,
    },
}

/// The WGSL program could not be compiled. Cloned: a runner keeps the failure of its general
/// variant's compilation and returns it to every run.
#[derive(Clone, Debug, thiserror::Error)]
pub enum ProgramError {
    /// The device rejected the program (WGSL, entry point or pipeline): wgpu's message.
    #[error("the WGSL program is rejected by {device}: {message}")]
    Rejected { device: String, message: String },
    /// The thread compiling the general variant panicked.
    #[error("the compilation of the WGSL program panicked")]
    Panicked,
}

/// One adapter that could not open a device: its description and wgpu's error.
#[derive(Debug, thiserror::Error)]
#[error("{device}: {cause}")]
pub struct OpenError {
    pub device: String,
    pub cause: wgpu::RequestDeviceError,
}

/// One error the device reported outside any error scope (wgpu's message), or its loss.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Report {
    OutOfMemory,
    Validation(String),
    Internal(String),
    Lost {
        reason: wgpu::DeviceLostReason,
        message: String,
    },
}

impl From<wgpu::Error> for Report {
    fn from(e: wgpu::Error) -> Self {
        match e {
            wgpu::Error::OutOfMemory { .. } => Report::OutOfMemory,
            wgpu::Error::Validation { description, .. } => Report::Validation(description),
            wgpu::Error::Internal { description, .. } => Report::Internal(description),
        }
    }
}

impl fmt::Display for Report {
    /// wgpu's own text for its errors.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Report::OutOfMemory => f.write_str("Out of Memory"),
            Report::Validation(m) | Report::Internal(m) => f.write_str(m),
            Report::Lost { reason, message } => write!(f, "device lost ({reason:?}): {message}"),
        }
    }
}

/// Each failure on a line of its own, indented.
struct Listed<'a>(&'a [OpenError]);

impl fmt::Display for Listed<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.iter().try_for_each(|e| write!(f, "\n  {e}"))
    }
}

/// The reports separated by "; ".
struct Joined<'a>(&'a [Report]);

impl fmt::Display for Joined<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, r) in self.0.iter().enumerate() {
            if i > 0 {
                f.write_str("; ")?;
            }
            write!(f, "{r}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The texts that users, scripts and tests read.
    #[test]
    fn messages_are_the_documented_texts() {
        let e = GpuError::Reported {
            device: "card".into(),
            reports: vec![
                Report::Validation("bad".into()),
                Report::OutOfMemory,
                Report::Lost {
                    reason: wgpu::DeviceLostReason::Unknown,
                    message: "gone".into(),
                },
            ],
        };
        assert_eq!(
            e.to_string(),
            "wgpu on card: bad; Out of Memory; device lost (Unknown): gone"
        );
        let e = GpuError::NoDevice { failures: vec![] };
        assert_eq!(e.to_string(), "no adapter could open a device:");
        let e = GpuError::from(ProgramError::Rejected {
            device: "card".into(),
            message: "no".into(),
        });
        assert_eq!(e.to_string(), "the WGSL program is rejected by card: no");
        assert_eq!(
            GpuError::TooManyTrials { trials: 7 }.to_string(),
            "7 trials: at most u32::MAX per run"
        );
        assert_eq!(
            GpuError::LawCount { laws: 0 }.to_string(),
            format!("0 laws: a dispatch runs 1 to {MAX_LAWS}")
        );
        assert_eq!(
            GpuError::LawTwice { law: Law::Standard }.to_string(),
            format!(
                "`{}` is listed twice: a dispatch runs each law once",
                Law::Standard
            )
        );
    }
}
