//! The table's columns that several layers name: the drawn keys' columns and the
//! calibration's diagnostics, defined once.

use crate::cpu::rig::MAX_CAMERAS;
use serde::{Deserialize, Serialize};

/// What a draw column holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DrawKind {
    /// A number (f64); absent where the trial did not draw the key.
    Number,
    /// A name, e.g. `surface.kind` when it is a choice.
    Name,
    /// A number computed while the trial was prepared, not drawn: the calibration's
    /// diagnostics (`calibration.residual_px[i]`, ...). Stored like a number; an output, so
    /// never an input of margins, sensitivities or Sobol' indices.
    Output,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DrawColumn {
    pub name: String,
    pub kind: DrawKind,
}

/// A diagnostic column of the table: `calibration.<name>` (per camera: `…[i]`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DiagnosticColumn {
    pub name: &'static str,
    pub unit: &'static str,
    pub per_camera: bool,
    pub meaning: &'static str,
}

/// The calibration's diagnostics, defined once: the table's columns, their metadata, the
/// summary's quantiles and docs/outputs.md's list derive from it.
pub const DIAGNOSTICS: [DiagnosticColumn; 4] = [
    DiagnosticColumn {
        name: "poses_used",
        unit: "",
        per_camera: false,
        meaning: "calibration poses seen by every camera of the rig (the 8-point algorithm's input)",
    },
    DiagnosticColumn {
        name: "residual_px",
        unit: "px",
        per_camera: true,
        meaning: "RMS distance of camera i's detected calibration spots from their epipolar lines F̂ᵀ x̃",
    },
    DiagnosticColumn {
        name: "f_error_deg",
        unit: "deg",
        per_camera: true,
        meaning: "angle between camera i's estimated and true F in normalised image coordinates (F̂K and E = FK as unit 9-vectors, sign aligned)",
    },
    DiagnosticColumn {
        name: "inv_condition",
        unit: "",
        per_camera: true,
        meaning: "σ8/σ1 of camera i's normalised 8-point design matrix (near 0: F is ill-determined)",
    },
];

/// The diagnostic columns of a rig of `cameras`, in table order: the pose count, then each
/// camera's residual, F error and inverse condition number.
pub fn diagnostic_columns(cameras: usize) -> Vec<String> {
    let mut names = vec![format!("calibration.{}", DIAGNOSTICS[0].name)];
    for i in 0..cameras {
        for d in &DIAGNOSTICS[1..] {
            names.push(format!("calibration.{}[{i}]", d.name));
        }
    }
    names
}

/// The diagnostic a table column holds, if it is one.
pub fn diagnostic(column: &str) -> Option<&'static DiagnosticColumn> {
    let rest = column.strip_prefix("calibration.")?;
    let (base, camera) = match rest.strip_suffix(']').and_then(|r| r.split_once('[')) {
        Some((base, i)) => (
            base,
            Some(i.parse::<usize>().ok().filter(|i| *i < MAX_CAMERAS)?),
        ),
        None => (rest, None),
    };
    DIAGNOSTICS
        .iter()
        .find(|d| d.name == base && d.per_camera == camera.is_some())
}
