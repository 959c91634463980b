//! Names shared by every backend: the control laws and the failure reasons, with the integer
//! codes the WGSL side uses for them.

use serde::{Deserialize, Serialize};
use std::fmt;

/// The control laws of docs/model.md, "The control laws".
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[repr(u32)]
pub enum Law {
    Standard = 0,
    Alternate = 1,
    Epipolar = 2,
    EpipolarPrinted = 3,
    Trifocal = 4,
    TrifocalPrinted = 5,
    StandardDesired = 6,
    StandardMean = 7,
}

impl Law {
    /// Every law of the registry, in code order.
    pub const ALL: [Law; 8] = [
        Law::Standard,
        Law::Alternate,
        Law::Epipolar,
        Law::EpipolarPrinted,
        Law::Trifocal,
        Law::TrifocalPrinted,
        Law::StandardDesired,
        Law::StandardMean,
    ];

    /// The paper's six: its four laws and two as-printed controls (the claims catalogue, the
    /// reference table of `configs/paper.toml` and the plots that expect them).
    pub const PAPER: [Law; 6] = {
        // The first six of the registry.
        let mut out = [Law::Standard; 6];
        let mut i = 0;
        while i < out.len() {
            out[i] = Law::ALL[i];
            i += 1;
        }
        out
    };

    pub fn name(self) -> &'static str {
        match self {
            Law::Standard => "standard",
            Law::Alternate => "alternate",
            Law::Epipolar => "epipolar",
            Law::EpipolarPrinted => "epipolar-printed",
            Law::Trifocal => "trifocal",
            Law::TrifocalPrinted => "trifocal-printed",
            Law::StandardDesired => "standard-desired",
            Law::StandardMean => "standard-mean",
        }
    }

    /// What the law is, in a sentence, for the page's legend.
    pub fn description(self) -> &'static str {
        match self {
            Law::Standard => {
                "the interaction matrix of the spot's image, inverted; needs the plane's normal and distance"
            }
            Law::Alternate => {
                "the same law without the inversion (the paper's Fig. 3 “better solution”); identical to standard under every estimate"
            }
            Law::Epipolar => {
                "the laser-to-camera epipolar geometry, no 3-D scene estimate (with the paper's units corrected)"
            }
            Law::EpipolarPrinted => {
                "epipolar as printed in the paper (pixels where normalised coordinates belong): a negative control"
            }
            Law::Trifocal => {
                "both cameras and the laser, weak calibration (F only), no encoder reading (with the sign of (37) corrected)"
            }
            Law::TrifocalPrinted => {
                "trifocal with the sign of (37) as printed: positive feedback, a negative control that must fail"
            }
            Law::StandardDesired => {
                "the standard law with the interaction matrix at the target (ViSP's DESIRED), not the paper's"
            }
            Law::StandardMean => {
                "the standard law with the mean of the interaction matrices at the measurement and the target (ViSP's MEAN), not the paper's"
            }
        }
    }

    /// How many cameras the law reads (camera 0, or cameras 0 and 1).
    pub fn cameras_used(self) -> usize {
        match self {
            Law::Trifocal | Law::TrifocalPrinted => 2,
            _ => 1,
        }
    }

    /// A negative control: a law as the paper prints it, which the model says does not
    /// converge on the paper rig (docs/model.md, "The control laws").
    pub fn is_negative_control(self) -> bool {
        matches!(self, Law::EpipolarPrinted | Law::TrifocalPrinted)
    }

    /// Whether the law's equations read the believed plane (n̂, δ̂): what the conformance
    /// suite holds its measured `reads` row to.
    pub fn reads_plane(self) -> bool {
        !self.uses_epipolar_geometry()
    }

    /// Whether the law's equations read the encoder ẑ.
    pub fn reads_encoder(self) -> bool {
        self.cameras_used() == 1
    }

    /// Whether the law needs a non-degenerate laser-to-camera epipolar geometry (`C != 0`).
    pub fn uses_epipolar_geometry(self) -> bool {
        !matches!(
            self,
            Law::Standard | Law::Alternate | Law::StandardDesired | Law::StandardMean
        )
    }
}

impl fmt::Display for Law {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Why a trial ended (docs/model.md, "Metrics"). `None` and `NotConverged` let it run to the end.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[repr(u32)]
pub enum Failure {
    None = 0,
    NotConverged = 1,
    Diverged = 2,
    LeftFov = 3,
    MissedSurface = 4,
    MirrorLimit = 5,
    Singular = 6,
    NonFinite = 7,
    CalibrationFailed = 8,
    UndistortFailed = 9,
}

impl Failure {
    pub const ALL: [Failure; 10] = [
        Failure::None,
        Failure::NotConverged,
        Failure::Diverged,
        Failure::LeftFov,
        Failure::MissedSurface,
        Failure::MirrorLimit,
        Failure::Singular,
        Failure::NonFinite,
        Failure::CalibrationFailed,
        Failure::UndistortFailed,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Failure::None => "none",
            Failure::NotConverged => "not_converged",
            Failure::Diverged => "diverged",
            Failure::LeftFov => "left_fov",
            Failure::MissedSurface => "missed_surface",
            Failure::MirrorLimit => "mirror_limit",
            Failure::Singular => "singular",
            Failure::NonFinite => "non_finite",
            Failure::CalibrationFailed => "calibration_failed",
            Failure::UndistortFailed => "undistort_failed",
        }
    }

    /// Failures that stop the trial early (everything but `none` and `not_converged`).
    pub fn ends_trial(self) -> bool {
        !matches!(self, Failure::None | Failure::NotConverged)
    }
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Defines the per-trial metrics once: the [`Metric`] enum (column name, unit, WGSL code) and
/// the [`Metrics`] record with one `Option<f64>` field per metric. The table, the summary, the
/// GPU result layout and the WGSL constants (`METRIC_*`, checked by the shared-constants test)
/// all derive from this one list.
macro_rules! metrics {
    ($( $variant:ident = $code:literal, $field:ident, $unit:literal, $tracking:literal, $stereo:literal, $incoherent:literal, $rare:literal, $meaning:literal; )*) => {
        /// A per-trial metric (docs/model.md, "Metrics"); its code indexes `TrialResult::metrics`.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
        #[serde(rename_all = "snake_case")]
        #[repr(u32)]
        pub enum Metric {
            $( #[doc = $meaning] $variant = $code, )*
        }

        impl Metric {
            pub const ALL: [Metric; [$($code),*].len()] = [$(Metric::$variant),*];

            /// The column name in the table and the key in `summary.json`.
            pub fn name(self) -> &'static str {
                match self { $(Metric::$variant => stringify!($field),)* }
            }

            pub fn unit(self) -> &'static str {
                match self { $(Metric::$variant => $unit,)* }
            }

            /// What it measures, in words (the table's metadata and docs/outputs.md say the same).
            pub fn meaning(self) -> &'static str {
                match self { $(Metric::$variant => $meaning,)* }
            }

            /// Defined for tracking tasks only (and then a column of the table).
            pub fn tracking_only(self) -> bool {
                match self { $(Metric::$variant => $tracking,)* }
            }

            /// Defined with `sensor.stereo_correction = "optimal"` only (and then a column).
            pub fn stereo_only(self) -> bool {
                match self { $(Metric::$variant => $stereo,)* }
            }

            /// Defined with `task.target_noise_px` only (incoherent targets; then a column).
            pub fn incoherent_only(self) -> bool {
                match self { $(Metric::$variant => $incoherent,)* }
            }

            /// Computed for rare-event estimation only (`[rare]`), never a column of the table.
            pub fn rare_only(self) -> bool {
                match self { $(Metric::$variant => $rare,)* }
            }
        }

        /// The outcome of one trial, in camera 0: `None` where a metric does not apply.
        #[derive(Clone, Copy, Debug, PartialEq, Serialize)]
        pub struct Metrics {
            pub converged: bool,
            pub failure: Failure,
            $( #[doc = $meaning] pub $field: Option<f64>, )*
        }

        impl Metrics {
            pub fn get(&self, m: Metric) -> Option<f64> {
                match m { $(Metric::$variant => self.$field,)* }
            }

            /// A trial with `failure` and no metric (each then set with [`Metrics::set`]).
            pub fn empty(converged: bool, failure: Failure) -> Metrics {
                Metrics { converged, failure, $($field: None,)* }
            }

            pub fn set(&mut self, m: Metric, v: Option<f64>) {
                match m { $(Metric::$variant => self.$field = v,)* }
            }
        }
    };
}

metrics! {
    SettleTimeS = 0, settle_time_s, "s", false, false, false, false,
        "time of the first step from which the image error stays within tolerance (converged trials only)";
    FinalErrorPx = 1, final_error_px, "px", false, false, false, false,
        "image error in camera 0 at the last step";
    FinalErrorMm = 2, final_error_mm, "mm", false, false, false, false,
        "distance of the spot from its target on the surface at the last step";
    StraightnessPx = 3, straightness_px, "px", false, false, false, false,
        "largest distance of the image path from the straight segment start-target (regulation)";
    T90S = 4, t90_s, "s", false, false, false, false,
        "first time the image error is at most 10 % of the initial error";
    Rate = 5, rate, "1/s", false, false, false, false,
        "ln 10 / t90_s, the equivalent exponential rate (ideal: about the gain)";
    TrackingRmsPx = 6, tracking_rms_px, "px", true, false, false, false,
        "tracking only: RMS image error from the first settle on";
    TrackingMaxPx = 7, tracking_max_px, "px", true, false, false, false,
        "tracking only: largest image error from the first settle on";
    TailRatePerS = 8, tail_rate_per_s, "1/s", false, false, false, false,
        "-d ln e/dt, least squares over the steps k >= 0.8 N; trials that reach the horizon unconverged only";
    StereoDegenerateSteps = 9, stereo_degenerate_steps, "steps", false, true, false, false,
        "stereo correction only: steps whose measured pair was left uncorrected, a spot at its image's epipole (laws that use both cameras)";
    FinalErrorAcrossPx = 10, final_error_across_px, "px", false, false, true, false,
        "incoherent targets only: distance of camera 0's given target from the final beam's epipolar line in camera 0, at the last step";
    FinalErrorAlongPx = 11, final_error_along_px, "px", false, false, true, false,
        "incoherent targets only: the rest of final_error_px, along that line (final_error_px² = across² + along²)";
    FixedPointErrorPx = 12, fixed_point_error_px, "px", false, false, true, false,
        "incoherent targets only: distance in camera 0 of the final spot from the image of the trifocal law's fixed point (regulation, two cameras)";
    Performance = 13, performance, "1", false, false, false, true,
        "rare-event estimation only: the performance value, the largest margin over the failure modes, above 1 exactly when the trial fails (docs/model.md, \"Performance value\")";
}

impl Metric {
    /// docs/outputs.md's table of the table's metric columns (a test holds the page to it).
    pub fn markdown_table() -> String {
        let mut out = String::from("| column | unit | meaning |\n|---|---|---|\n");
        for m in Metric::ALL.into_iter().filter(|m| !m.rare_only()) {
            out += &format!("| `{}` | {} | {} |\n", m.name(), m.unit(), m.meaning());
        }
        out
    }

    /// The metrics of a campaign, in column order: tracking metrics only for tracking tasks,
    /// the stereo correction's only with it, incoherent targets' only with them.
    pub fn of_task(tracking: bool, stereo: bool, incoherent: bool) -> impl Iterator<Item = Metric> {
        Metric::ALL.into_iter().filter(move |m| {
            (tracking || !m.tracking_only())
                && (stereo || !m.stereo_only())
                && (incoherent || !m.incoherent_only())
                && !m.rare_only()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_through_serde() {
        for law in Law::ALL {
            let json = serde_json::to_string(&law).unwrap();
            assert_eq!(json, format!("\"{}\"", law.name()));
            assert_eq!(serde_json::from_str::<Law>(&json).unwrap(), law);
        }
        for f in Failure::ALL {
            assert_eq!(
                serde_json::to_string(&f).unwrap(),
                format!("\"{}\"", f.name())
            );
        }
    }

    #[test]
    fn codes_are_dense() {
        for (i, law) in Law::ALL.iter().enumerate() {
            assert_eq!(*law as usize, i);
        }
        for (i, f) in Failure::ALL.iter().enumerate() {
            assert_eq!(*f as usize, i);
        }
        for (i, m) in Metric::ALL.iter().enumerate() {
            assert_eq!(*m as usize, i);
        }
    }
}
