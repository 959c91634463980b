//! The figures' one font and their print sizes, and the PDF form of a figure.
//!
//! Text is laid out (titles wrapped, legends spaced) with the metrics of DejaVu Sans, shipped in
//! `assets/fonts/` and compiled in; the SVG names it first (`font-family="DejaVu Sans,
//! sans-serif"`) and the PDF embeds it, so the PDF shows exactly the laid-out text and an SVG
//! viewer shows it wherever DejaVu Sans is installed (elsewhere a sans-serif of similar width).

use super::error::PlotError;
use plotters::style::FontStyle;
use std::sync::{Arc, Once, OnceLock};

/// The shipped font's family name.
pub(super) const FAMILY: &str = "DejaVu Sans";
/// The font every text of a figure is drawn with, as the SVG's `font-family` names it.
pub(super) const FONT: &str = "DejaVu Sans, sans-serif";
static TTF: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// The column width a figure is sized for: 3.5 in, in points.
pub const COLUMN_PT: f64 = 252.0;
/// Every single-chart figure's width in SVG pixels (`viewBox` units); figures with several
/// panels stack them, so every figure has this width.
pub const WIDTH: u32 = 480;
/// Text sizes as the SVG's `font-size` (pixels of a [`WIDTH`]-wide figure): tick labels at
/// 16 px print at 8.4 pt, every other text at 18 px at 9.45 pt, once the figure is scaled to
/// [`COLUMN_PT`] (the print floors are 8 and 9 pt).
pub const TICK_PX: f64 = 16.0;
pub const TEXT_PX: f64 = 18.0;

/// plotters' size of a font whose SVG `font-size` is `px` (its SVG backend writes the size
/// divided by 1.24).
pub(super) fn size(px: f64) -> f64 {
    px * 1.24
}

/// Makes the shipped font the one plotters measures [`FONT`] with. Idempotent.
pub(super) fn register() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is compiled in and parsed by a test: it cannot be invalid at run time.
        if plotters::style::register_font(FONT, FontStyle::Normal, TTF).is_err() {
            panic!("assets/fonts/DejaVuSans.ttf is not a font");
        }
    });
}

/// A font database holding the shipped font only, also as the generic `sans-serif`: a PDF
/// never depends on the fonts of the machine that wrote it.
fn fonts() -> Arc<usvg::fontdb::Database> {
    static DB: OnceLock<Arc<usvg::fontdb::Database>> = OnceLock::new();
    DB.get_or_init(|| {
        let mut db = usvg::fontdb::Database::new();
        db.load_font_data(TTF.to_vec());
        db.set_sans_serif_family(FAMILY);
        Arc::new(db)
    })
    .clone()
}

/// The PDF of an SVG figure: vector, one page of the figure's size (1 px = 1 pt), text as text
/// in the embedded (subset) shipped font.
pub fn pdf(svg: &str) -> Result<Vec<u8>, PlotError> {
    let options = usvg::Options {
        font_family: FAMILY.to_string(),
        fontdb: fonts(),
        ..usvg::Options::default()
    };
    let tree = usvg::Tree::from_str(svg, &options).map_err(|e| PlotError::Svg(e.to_string()))?;
    svg2pdf::to_pdf(
        &tree,
        svg2pdf::ConversionOptions::default(),
        svg2pdf::PageOptions::default(),
    )
    .map(canonical)
    .map_err(|e| PlotError::Pdf(e.to_string()))
}

/// `pdf` with the entries of each resource dictionary sorted. svg2pdf writes them in hash
/// order, which changes from run to run, one `/name N 0 R` line each: sorting a run of such
/// lines permutes lines of the dictionary, so every byte offset (and the cross-reference table
/// that lists them) stays valid, and the same figure always gives the same bytes. Stream data
/// (between `stream` and `endstream`) is copied as it is.
fn canonical(pdf: Vec<u8>) -> Vec<u8> {
    const START: &[u8] = b">>\nstream\n";
    const END: &[u8] = b"\nendstream\n";
    let find = |from: usize, what: &[u8]| {
        pdf[from..]
            .windows(what.len())
            .position(|w| w == what)
            .map(|i| from + i)
    };
    let mut out = Vec::with_capacity(pdf.len());
    let mut at = 0;
    while at < pdf.len() {
        let (text_end, stream_end) = match find(at, START) {
            Some(s) => {
                let body = s + START.len();
                let end = find(body, END).map_or(pdf.len(), |e| e + END.len());
                (body, end)
            }
            None => (pdf.len(), pdf.len()),
        };
        sort_reference_runs(&pdf[at..text_end], &mut out);
        out.extend_from_slice(&pdf[text_end..stream_end]);
        at = stream_end;
    }
    out
}

/// Appends `text` to `out` with every run of consecutive `  /name N 0 R` lines sorted.
fn sort_reference_runs(text: &[u8], out: &mut Vec<u8>) {
    let is_reference = |line: &[u8]| {
        let s = String::from_utf8_lossy(line);
        let t = s.trim_start();
        t.len() < s.len() && t.starts_with('/') && t.ends_with(" 0 R") && t.split(' ').count() == 4
    };
    let mut run: Vec<&[u8]> = Vec::new();
    let flush = |run: &mut Vec<&[u8]>, out: &mut Vec<u8>| {
        run.sort_unstable();
        for line in run.drain(..) {
            out.extend_from_slice(line);
        }
    };
    // Lines with their `\n`, so that the last (unterminated) piece is kept as it is.
    for line in text.split_inclusive(|b| *b == b'\n') {
        if line.ends_with(b"\n") && is_reference(&line[..line.len() - 1]) {
            run.push(line);
        } else {
            flush(&mut run, out);
            out.extend_from_slice(line);
        }
    }
    flush(&mut run, out);
}

#[cfg(test)]
mod tests {
    use super::*;
    use sha2::{Digest, Sha256};

    #[test]
    fn the_shipped_font_is_the_recorded_one() {
        let hash: String = Sha256::digest(TTF)
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        let source = include_str!("../../../assets/fonts/SOURCE");
        assert!(
            source.contains(&hash),
            "assets/fonts/SOURCE does not record DejaVuSans.ttf's SHA-256 {hash}"
        );
        assert!(ab_glyph_parses(TTF));
    }

    fn ab_glyph_parses(bytes: &'static [u8]) -> bool {
        plotters::style::register_font("test-font", FontStyle::Normal, bytes).is_ok()
    }

    #[test]
    fn resource_entries_are_sorted_in_place() {
        let pdf = b"1 0 obj\n<<\n  /XObject <<\n    /xo2 9 0 R\n    /xo10 8 0 R\n  >>\n>>\nstream\n    /b 1 0 R\n    /a 2 0 R\n\nendstream\nx".to_vec();
        let sorted = canonical(pdf.clone());
        assert_eq!(sorted.len(), pdf.len());
        let text = String::from_utf8(sorted).unwrap();
        assert!(text.contains("    /xo10 8 0 R\n    /xo2 9 0 R\n"), "{text}");
        // Stream data is left alone.
        assert!(text.contains("    /b 1 0 R\n    /a 2 0 R\n"), "{text}");
    }

    #[test]
    fn print_sizes_meet_the_floors() {
        let pt = |px: f64| px * COLUMN_PT / f64::from(WIDTH);
        assert!(pt(TICK_PX) >= 8.0 && pt(TEXT_PX) >= 9.0);
        // plotters writes size / 1.24: the SVG gets the pixel size back.
        assert!((size(TICK_PX) / 1.24 - TICK_PX).abs() < 1e-9);
    }
}
