//! Why a figure could not be drawn.

/// Why a figure could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// plotters' own error, as text: its type is generic over the drawing backend.
    #[error("drawing a plot: {0}")]
    Drawing(String),
    /// The data contradict each other (a recording at a point the summary lacks, ...).
    #[error("{0}")]
    Data(String),
    /// The SVG could not be read back for its PDF.
    #[error("reading a plot: {0}")]
    Svg(String),
    /// The PDF could not be written.
    #[error("writing a plot's PDF: {0}")]
    Pdf(String),
    /// One figure's error, with the figure's file name.
    #[error("{file}: {error}")]
    Figure { file: String, error: Box<PlotError> },
}

/// A message about data that contradict each other.
impl From<String> for PlotError {
    fn from(message: String) -> PlotError {
        PlotError::Data(message)
    }
}

impl From<&str> for PlotError {
    fn from(message: &str) -> PlotError {
        PlotError::Data(message.to_string())
    }
}
