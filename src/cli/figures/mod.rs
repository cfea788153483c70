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

/// Colours for classes (ColorBrewer Dark2, then red and blue of Set1, then cyan, olive and
/// navy in place of Set1's green, purple and orange, which Dark2's resemble).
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
    RGBColor(23, 190, 207),
    RGBColor(188, 189, 34),
    RGBColor(44, 62, 120),
];

/// A colour for each class, fixed by its name, so one class keeps its colour in every
/// figure and file: each name's hashed palette slot, or (for a slot already taken in this
/// figure) the next free one, names taken in [`natural_order`].
pub fn class_colours<'a>(
    names: impl IntoIterator<Item = &'a str>,
) -> std::collections::HashMap<String, RGBColor> {
    let mut sorted: Vec<&str> = names.into_iter().collect();
    sorted.sort_by(|a, b| natural_order(a, b));
    sorted.dedup();
    let mut taken = [false; PALETTE.len()];
    let mut out = std::collections::HashMap::new();
    for name in sorted {
        // FNV-1a: stable across runs, platforms and versions (std's hasher is not).
        let hash = name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
            (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
        });
        let home = (hash % PALETTE.len() as u64) as usize;
        let slot = (0..PALETTE.len())
            .map(|k| (home + k) % PALETTE.len())
            .find(|&k| !taken[k])
            .unwrap_or(home);
        taken[slot] = true;
        out.insert(name.to_string(), PALETTE[slot]);
    }
    out
}

/// Class names in the order a reader expects: numbers numerically (`2` before `10`), then
/// the rest alphabetically.
pub fn natural_order(a: &str, b: &str) -> std::cmp::Ordering {
    match (a.parse::<f64>(), b.parse::<f64>()) {
        (Ok(x), Ok(y)) => x.total_cmp(&y),
        (Ok(_), Err(_)) => std::cmp::Ordering::Less,
        (Err(_), Ok(_)) => std::cmp::Ordering::Greater,
        _ => a.cmp(b),
    }
}

/// A tick value as a person writes it: whole numbers without a decimal point (`20000`,
/// not `20000.0`), others with the digits `step` (the tick spacing) calls for.
pub fn tick_label(v: f64, step: f64) -> String {
    let decimals = if step > 0.0 && step.is_finite() {
        (-step.log10().floor()).clamp(0.0, 6.0) as usize
    } else {
        1
    };
    if (v - v.round()).abs() < 1e-9 * v.abs().max(1.0) && decimals == 0 {
        format!("{:.0}", v.round())
    } else {
        let s = format!("{v:.decimals$}");
        if s.starts_with("-") && s.trim_start_matches(['-', '0', '.']).is_empty() {
            s[1..].to_string()
        } else {
            s
        }
    }
}

/// A round tick spacing (1, 2 or 5 × 10^k) giving about `ticks` ticks over `range`.
pub fn nice_step(range: f64, ticks: usize) -> f64 {
    if !(range > 0.0 && range.is_finite()) {
        return 1.0;
    }
    let raw = range / ticks as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let m = raw / mag;
    mag * if m < 1.5 {
        1.0
    } else if m < 3.5 {
        2.0
    } else if m < 7.5 {
        5.0
    } else {
        10.0
    }
}

/// A file's name without its directories, for titles (the path as given when it has none).
pub fn file_name(p: &Path) -> String {
    p.file_name().map_or_else(
        || p.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

/// The files' names (not their paths), for titles: `female_1.mat, male_1.mat`.
pub fn file_names(paths: &[std::path::PathBuf]) -> String {
    paths
        .iter()
        .map(|p| file_name(p))
        .collect::<Vec<_>>()
        .join(", ")
}

/// `subject s1` or `subjects s1, s2` (at most four named).
pub fn subjects_phrase(subjects: &[String]) -> String {
    match subjects {
        [one] => format!("subject {one}"),
        many if many.len() <= 4 => format!("subjects {}", many.join(", ")),
        many => format!("{} subjects ({}, …)", many.len(), many[..3].join(", ")),
    }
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
    use super::*;

    #[test]
    fn class_colours_follow_the_name_not_the_order_and_ticks_read_as_written() {
        let a = class_colours(["power", "pinch", "rest"]);
        let b = class_colours(["rest", "power", "pinch"]);
        assert_eq!(a, b);
        let names = ["1", "2", "3", "4", "5", "6"];
        let c = class_colours(names);
        let distinct: std::collections::HashSet<_> = c.values().map(|x| (x.0, x.1, x.2)).collect();
        assert_eq!(distinct.len(), 6, "six classes, six colours");
        let mut v = ["10", "2", "rest", "1"];
        v.sort_by(|a, b| natural_order(a, b));
        assert_eq!(v, ["1", "2", "10", "rest"]);
        assert_eq!(tick_label(20000.0, 5000.0), "20000");
        assert_eq!(tick_label(0.5, 0.5), "0.5");
        assert_eq!(tick_label(-0.0, 0.2), "0.0");
        assert_eq!(tick_label(1.25, 0.05), "1.25");
    }

    #[test]
    fn control_characters_do_not_reach_the_document() {
        assert_eq!(super::xml_text("a\u{1}b\tc\u{7f}"), "a\u{FFFD}b\tc\u{FFFD}");
        assert!(matches!(
            super::xml_text("plain <text/>"),
            std::borrow::Cow::Borrowed(_)
        ));
    }
}
