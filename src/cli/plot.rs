//! Small hand-written SVG figures.

use std::fmt::Write;
use std::path::Path;

use crate::error::{Error, Result};

/// Draws a confusion matrix (rows = true class), cells shaded by row share.
pub fn confusion_svg(path: &Path, classes: &[String], confusion: &[Vec<usize>]) -> Result<()> {
    let n = classes.len();
    let cell = 56.0;
    let (left, top) = (90.0, 60.0);
    let size = (left + cell * n as f64 + 20.0, top + cell * n as f64 + 50.0);
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{}" height="{}" font-family="sans-serif" font-size="12">"#,
        size.0, size.1
    );
    let _ = write!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = write!(
        s,
        r#"<text x="{}" y="20" font-size="14">Confusion matrix (rows: true class, columns: predicted)</text>"#,
        10
    );
    for (i, row) in confusion.iter().enumerate() {
        let total: usize = row.iter().sum::<usize>().max(1);
        for (j, &v) in row.iter().enumerate() {
            let share = v as f64 / total as f64;
            let shade = (255.0 * (1.0 - share)) as u8;
            let (x, y) = (left + cell * j as f64, top + cell * i as f64);
            let _ = write!(
                s,
                r#"<rect x="{x}" y="{y}" width="{cell}" height="{cell}" fill="rgb({shade},{shade},255)" stroke="gray"/>"#
            );
            let colour = if share > 0.5 { "white" } else { "black" };
            let _ = write!(
                s,
                r#"<text x="{}" y="{}" text-anchor="middle" fill="{colour}">{v}</text>"#,
                x + cell / 2.0,
                y + cell / 2.0 + 4.0
            );
        }
        let _ = write!(
            s,
            r#"<text x="{}" y="{}" text-anchor="end">{}</text>"#,
            left - 8.0,
            top + cell * i as f64 + cell / 2.0 + 4.0,
            classes[i]
        );
    }
    for (j, c) in classes.iter().enumerate() {
        let _ = write!(
            s,
            r#"<text x="{}" y="{}" text-anchor="middle">{c}</text>"#,
            left + cell * j as f64 + cell / 2.0,
            top - 8.0
        );
    }
    s.push_str("</svg>\n");
    std::fs::write(path, s).map_err(|e| Error::io(path, e))
}
