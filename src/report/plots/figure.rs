//! A rendered figure, and the limits every figure is drawn within.

use super::error::PlotError;

/// One rendered plot.
#[derive(Clone, Debug, PartialEq)]
pub struct Plot {
    /// File name, e.g. `p0_error_vs_time.svg`.
    pub file: String,
    pub title: String,
    /// The sweep point it shows; `None` for plots over the whole sweep.
    pub point: Option<usize>,
    /// The SVG document, metadata included.
    pub svg: String,
}

impl Plot {
    /// The PDF's file name: `file` with `.pdf` for `.svg`.
    pub fn pdf_file(&self) -> String {
        let stem = self.file.strip_suffix(".svg").unwrap_or(&self.file);
        format!("{stem}.pdf")
    }

    /// The figure as PDF (see [`super::font::pdf`]).
    pub fn pdf(&self) -> Result<Vec<u8>, PlotError> {
        super::font::pdf(&self.svg).map_err(|e| PlotError::Figure {
            file: self.file.clone(),
            error: Box::new(e),
        })
    }
}

/// Most trials drawn in one image-path panel; more would hide each other.
pub const MAX_PATHS: usize = 12;
/// Most vertices of one settle-time CDF line, whatever the number of trials.
pub const CDF_MAX_POINTS: usize = 2 * crate::report::data::CDF_STEPS + 2;
/// The lowest error drawn on the log axis of the error plots: below it (zero included) errors are
/// drawn at a floor a decade below the smallest positive error, but never lower than this.
pub const ERROR_FLOOR_PX: f64 = 1e-6;
