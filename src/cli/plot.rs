//! Small hand-written SVG figures.

use std::fmt::Write;
use std::path::Path;

use crate::error::{Error, Result};

/// `text` with XML's special characters escaped, for SVG text and attributes (class and
/// grasp names come from recordings and configuration files).
pub fn xml_escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

/// Draws a confusion matrix (rows = true class), cells shaded by row share, each cell
/// showing its count and row percentage, the title the overall window accuracy.
pub fn confusion_svg(path: &Path, classes: &[String], confusion: &[Vec<usize>]) -> Result<()> {
    let n = classes.len();
    let cell = 64.0;
    let (left, top) = (90.0, 60.0);
    let size = (left + cell * n as f64 + 20.0, top + cell * n as f64 + 50.0);
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{}" height="{}" font-family="sans-serif" font-size="12">"#,
        size.0, size.1
    );
    let _ = write!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let total: usize = confusion.iter().flatten().sum();
    let right: usize = (0..n.min(confusion.len()))
        .map(|i| confusion[i].get(i).copied().unwrap_or(0))
        .sum();
    let _ = write!(
        s,
        r#"<text x="{}" y="20" font-size="14">Confusion matrix: {} windows, {:.1} % right (rows: true class, columns: predicted; cells: count and row %)</text>"#,
        10,
        total,
        100.0 * right as f64 / total.max(1) as f64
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
                r#"<text x="{}" y="{}" text-anchor="middle" fill="{colour}">{v}</text><text x="{}" y="{}" text-anchor="middle" fill="{colour}" font-size="10">{:.0} %</text>"#,
                x + cell / 2.0,
                y + cell / 2.0 - 2.0,
                x + cell / 2.0,
                y + cell / 2.0 + 12.0,
                100.0 * share
            );
        }
        let _ = write!(
            s,
            r#"<text x="{}" y="{}" text-anchor="end">{}</text>"#,
            left - 8.0,
            top + cell * i as f64 + cell / 2.0 + 4.0,
            xml_escape(&classes[i])
        );
    }
    for (j, c) in classes.iter().enumerate() {
        let _ = write!(
            s,
            r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
            left + cell * j as f64 + cell / 2.0,
            top - 8.0,
            xml_escape(c)
        );
    }
    s.push_str("</svg>\n");
    std::fs::write(path, s).map_err(|e| Error::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn class_names_cannot_break_the_svg() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.svg");
        let classes = vec!["<script>".to_string(), "a&b \"q\"".to_string()];
        confusion_svg(&p, &classes, &[vec![3, 1], vec![0, 4]]).unwrap();
        let svg = std::fs::read_to_string(&p).unwrap();
        assert!(!svg.contains("<script>") && svg.contains("&lt;script&gt;"));
        assert!(svg.contains("a&amp;b &quot;q&quot;"));
        assert!(svg.contains("8 windows, 87.5 % right"), "{svg}");
        assert!(svg.contains(">75 %<") && svg.contains(">100 %<"));
    }
}
