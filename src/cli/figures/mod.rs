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

/// Writes a drawn SVG document. The backend escapes markup in text (`<`, `&`, quotes), but
/// a label or class name may also hold characters XML 1.0 forbids (control characters):
/// each becomes U+FFFD, so the file stays a document every viewer reads.
pub fn save(path: &Path, svg: &str) -> Result<()> {
    std::fs::write(path, xml_text(svg).as_bytes()).map_err(|e| Error::io(path, e))
}

/// `text` with every character XML 1.0 forbids replaced by U+FFFD.
pub fn xml_text(text: &str) -> std::borrow::Cow<'_, str> {
    let forbidden = |c: char| {
        (c.is_control() && !matches!(c, '\t' | '\n' | '\r')) || matches!(c, '\u{FFFE}' | '\u{FFFF}')
    };
    if !text.chars().any(forbidden) {
        return std::borrow::Cow::Borrowed(text);
    }
    std::borrow::Cow::Owned(
        text.chars()
            .map(|c| if forbidden(c) { '\u{FFFD}' } else { c })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    #[test]
    fn control_characters_do_not_reach_the_document() {
        assert_eq!(super::xml_text("a\u{1}b\tc\u{7f}"), "a\u{FFFD}b\tc\u{FFFD}");
        assert!(matches!(
            super::xml_text("plain <text/>"),
            std::borrow::Cow::Borrowed(_)
        ));
    }
}
