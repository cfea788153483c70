//! The confusion matrix: rows the true class, columns the decided one, each cell its count
//! and row percentage, shaded by that share; the title gives the window accuracy.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{draw_error, save};
use crate::error::Result;

/// Draws `confusion` (rows = true class) over `classes` to `path`; `context` (who, which
/// data, cross-validation or evaluation, which adaptation) is the line under the title.
pub fn confusion_svg(
    path: &Path,
    classes: &[String],
    confusion: &[Vec<usize>],
    context: &str,
) -> Result<()> {
    let n = classes.len().max(1);
    let cell = 70i32;
    let (left, top) = (150i32, 124i32);
    let size = (
        (left + cell * n as i32 + 30).max(8 * context.chars().count() as i32 + 20) as u32,
        (top + cell * n as i32 + 40) as u32,
    );
    let total: usize = confusion.iter().flatten().sum();
    let right: usize = (0..n.min(confusion.len()))
        .map(|i| confusion[i].get(i).copied().unwrap_or(0))
        .sum();
    let mut svg = String::new();
    {
        let err = draw_error(path);
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(&err)?;
        let centre = Pos::new(HPos::Center, VPos::Center);
        let title = ("sans-serif", 17).into_font().color(&BLACK);
        root.draw(&Text::new(
            format!(
                "Confusion matrix: {:.1} % of {total} windows right",
                100.0 * right as f64 / total.max(1) as f64
            ),
            (10, 12),
            title,
        ))
        .map_err(&err)?;
        let small = ("sans-serif", 12).into_font().color(&RGBColor(90, 90, 90));
        root.draw(&Text::new(
            context.to_string(),
            (10, 36),
            ("sans-serif", 13).into_font().color(&BLACK),
        ))
        .map_err(&err)?;
        root.draw(&Text::new(
            "rows: true class · columns: decided class · each cell: windows and % of its row",
            (10, 56),
            small.clone(),
        ))
        .map_err(&err)?;
        root.draw(&Text::new(
            "decided →",
            (left + cell * n as i32 / 2, top - 40),
            small.clone().pos(centre),
        ))
        .map_err(&err)?;
        root.draw(&Text::new(
            "true ↓",
            (left - 10, top - 10),
            small.pos(Pos::new(HPos::Right, VPos::Center)),
        ))
        .map_err(&err)?;
        let label = ("sans-serif", 13).into_font().color(&BLACK);
        for (i, row) in confusion.iter().enumerate().take(n) {
            let row_total = row.iter().sum::<usize>().max(1);
            for (j, &v) in row.iter().enumerate().take(n) {
                let share = v as f64 / row_total as f64;
                let shade = (255.0 * (1.0 - share)) as u8;
                let (x, y) = (left + cell * j as i32, top + cell * i as i32);
                root.draw(&Rectangle::new(
                    [(x, y), (x + cell, y + cell)],
                    RGBColor(shade, shade, 255).filled(),
                ))
                .map_err(&err)?;
                root.draw(&Rectangle::new(
                    [(x, y), (x + cell, y + cell)],
                    RGBColor(150, 150, 150),
                ))
                .map_err(&err)?;
                let ink = if share > 0.5 { WHITE } else { BLACK };
                root.draw(&Text::new(
                    format!("{v}"),
                    (x + cell / 2, y + cell / 2 - 8),
                    ("sans-serif", 14).into_font().color(&ink).pos(centre),
                ))
                .map_err(&err)?;
                root.draw(&Text::new(
                    format!("{:.0} %", 100.0 * share),
                    (x + cell / 2, y + cell / 2 + 10),
                    ("sans-serif", 11).into_font().color(&ink).pos(centre),
                ))
                .map_err(&err)?;
            }
            root.draw(&Text::new(
                classes.get(i).cloned().unwrap_or_default(),
                (left - 8, top + cell * i as i32 + cell / 2),
                label.clone().pos(Pos::new(HPos::Right, VPos::Center)),
            ))
            .map_err(&err)?;
        }
        for (j, c) in classes.iter().enumerate() {
            root.draw(&Text::new(
                c.clone(),
                (left + cell * j as i32 + cell / 2, top - 14),
                label.clone().pos(centre),
            ))
            .map_err(&err)?;
        }
        root.present().map_err(&err)?;
    }
    save(path, &svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn class_names_cannot_break_the_svg_and_cells_show_count_and_share() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.svg");
        let classes = vec!["<script>".to_string(), "a&b \"q\"".to_string()];
        confusion_svg(
            &p,
            &classes,
            &[vec![3, 1], vec![0, 4]],
            "subject s · data.csv",
        )
        .unwrap();
        let svg = std::fs::read_to_string(&p).unwrap();
        assert!(!svg.contains("<script>") && svg.contains("&lt;script&gt;"));
        assert!(svg.contains("a&amp;b"));
        assert!(svg.contains("87.5 % of 8 windows right"), "{svg}");
        let texts: Vec<&str> = svg.lines().map(str::trim).collect();
        assert!(texts.contains(&"75 %") && texts.contains(&"100 %") && texts.contains(&"3"));
    }
}
