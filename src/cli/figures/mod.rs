//! The SVG figures of the CLI, drawn with `plotters` (SVG backend, no fonts needed): the
//! confusion matrix (`train`/`eval --plot`), one grasp on the simulated hand (`sim --plot`)
//! and a recording with its labels and decisions (`myograsp plot`). Text from recordings and
//! configuration files (class and grasp names) is escaped by the backend.

pub mod confusion;
pub mod grasp;
pub mod recording;

use std::path::Path;

use plotters::style::RGBColor;

use crate::error::{Error, Result};

/// Colours for classes and fingers (ColorBrewer Dark2, then Set1), distinguishable in print.
pub const PALETTE: [RGBColor; 12] = [
    RGBColor(27, 158, 119),
    RGBColor(217, 95, 2),
    RGBColor(117, 112, 179),
    RGBColor(231, 41, 138),
    RGBColor(102, 166, 30),
    RGBColor(230, 171, 2),
    RGBColor(166, 118, 29),
    RGBColor(228, 26, 28),
    RGBColor(55, 126, 184),
    RGBColor(77, 175, 74),
    RGBColor(152, 78, 163),
    RGBColor(255, 127, 0),
];

/// The `k`-th palette colour (wrapping).
pub fn colour(k: usize) -> RGBColor {
    PALETTE[k % PALETTE.len()]
}

/// A drawing error, naming the figure's file.
pub fn draw_error<E: std::error::Error + Send + Sync + 'static>(
    path: &Path,
) -> impl Fn(E) -> Error + '_ {
    move |e| Error::source(format!("drawing {}", path.display()), e)
}

/// Writes a drawn SVG document.
pub fn save(path: &Path, svg: &str) -> Result<()> {
    std::fs::write(path, svg).map_err(|e| Error::io(path, e))
}
