//! A recording over time (`myograsp plot`): one panel per channel (a min–max envelope per
//! pixel column, so a long recording keeps its bursts), and beneath them two bands: the true
//! label of each trial and the class each decision chose, in the same colours.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{class_colours, draw_error, natural_order, nice_step, save, tick_label};
use crate::error::Result;
use crate::io::Dataset;

pub use crate::stream::record::Decided;

/// Envelope columns per channel panel.
const COLUMNS: usize = 1400;

/// Most channel panels drawn.
pub const MAX_CHANNELS: usize = 32;

/// Draws `data` (its trials back to back, in dataset order, as a replay streams them) from
/// `start_s` for `seconds`, with `decisions` when given, to `path`.
pub fn recording_svg(
    path: &Path,
    data: &Dataset,
    decisions: Option<&[Decided]>,
    start_s: f64,
    seconds: Option<f64>,
    title: &str,
) -> Result<()> {
    let fs = data.fs;
    let total: usize = data.trials.iter().map(|t| t.samples.nrows()).sum();
    let first = ((start_s * fs) as usize).min(total.saturating_sub(1));
    let last = seconds.map_or(total, |s| (first + (s * fs).ceil() as usize).min(total));
    let span = (last - first).max(1);
    let t0 = first as f64 / fs;
    let t1 = last as f64 / fs;
    // Trial spans on the global sample axis, with their labels.
    let mut spans = Vec::new();
    let mut at = 0usize;
    for t in &data.trials {
        spans.push((at, at + t.samples.nrows(), t.label.as_str()));
        at += t.samples.nrows();
    }
    // Unlabelled trials (an empty label) are grey, like invalid decisions.
    let mut classes: Vec<&str> = data
        .classes
        .iter()
        .map(String::as_str)
        .filter(|c| !c.is_empty())
        .collect();
    for d in decisions.into_iter().flatten() {
        if let Some(c) = &d.class {
            if !classes.contains(&c.as_str()) {
                classes.push(c);
            }
        }
    }
    classes.sort_by(|a, b| natural_order(a, b));
    let colours = class_colours(classes.iter().copied());
    let grey = RGBColor(200, 200, 200);
    let class_colour = |c: &str| colours.get(c).copied().unwrap_or(grey);
    let unlabelled = data.trials.iter().any(|t| t.label.is_empty());
    // At most MAX_CHANNELS panels: a file of thousands of channels draws its first ones and
    // says so, instead of a figure no viewer opens.
    let drawn = data.channels.min(MAX_CHANNELS);
    // A column index of a global sample, so that at most one band rectangle per pixel
    // column is drawn however short the trials or the decisions are.
    let column_of = |g: usize| (g.saturating_sub(first) * COLUMNS) / span;
    // Min and max per column of every channel.
    let per = span.div_ceil(COLUMNS).max(1);
    let mut env: Vec<Vec<(f64, f64, f64)>> = vec![Vec::new(); drawn];
    let mut cols = vec![(f64::INFINITY, f64::NEG_INFINITY); drawn];
    let mut k = 0usize;
    let mut g = 0usize;
    for t in &data.trials {
        for row in t.samples.rows() {
            if g >= first && g < last {
                for (col, &v) in cols.iter_mut().zip(row.iter()) {
                    *col = (col.0.min(v), col.1.max(v));
                }
                k += 1;
                if k == per || g + 1 == last {
                    let x = (g + 1 - k / 2) as f64 / fs;
                    for (c, e) in env.iter_mut().enumerate() {
                        e.push((x, cols[c].0, cols[c].1));
                        cols[c] = (f64::INFINITY, f64::NEG_INFINITY);
                    }
                    k = 0;
                }
            }
            g += 1;
        }
    }
    let x_step = nice_step(t1 - t0, 10);
    let tick = move |v: &f64| tick_label(*v, x_step);
    let panel_h = 150u32;
    // Without decisions the band holds the true labels only.
    let band_h = if decisions.is_some() { 120u32 } else { 75 };
    let legend_h = 30u32;
    let height = 50 + panel_h * drawn as u32 + band_h + legend_h;
    let mut svg = String::new();
    {
        let err = draw_error(path);
        let root = SVGBackend::with_string(&mut svg, (1100, height)).into_drawing_area();
        root.fill(&WHITE).map_err(&err)?;
        let (head, rest) = root.split_vertically(50);
        head.draw(&Text::new(
            title.to_string(),
            (12, 8),
            ("sans-serif", 18).into_font(),
        ))
        .map_err(&err)?;
        head.draw(&Text::new(
            format!(
                "{} at {fs} Hz, {t0:.1}–{t1:.1} s of {:.1} s ({} back to back); each column the min–max of {per} samples",
                if drawn < data.channels {
                    format!("channels 1–{drawn} of {}", data.channels)
                } else {
                    format!("{} channels", data.channels)
                },
                total as f64 / fs,
                match data.trials.len() {
                    1 => "1 trial".to_string(),
                    n => format!("{n} trials"),
                }
            ),
            (12, 30),
            ("sans-serif", 12).into_font().color(&RGBColor(90, 90, 90)),
        ))
        .map_err(&err)?;
        let (panels, rest) = rest.split_vertically(panel_h * drawn as u32);
        let (bands, legend) = rest.split_vertically(band_h);
        for (c, area) in panels
            .split_evenly((drawn.max(1), 1))
            .iter()
            .enumerate()
            .take(drawn)
        {
            let (lo, hi) = env[c]
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &(_, l, h)| {
                    (a.min(l), b.max(h))
                });
            let (lo, hi) = if lo.is_finite() && hi > lo {
                (lo, hi)
            } else {
                (-1.0, 1.0)
            };
            let pad = 0.05 * (hi - lo);
            let mut chart = ChartBuilder::on(area)
                .margin_left(10)
                .margin_right(20)
                .margin_top(6)
                .x_label_area_size(if c + 1 == drawn { 30 } else { 18 })
                .y_label_area_size(70)
                .build_cartesian_2d(t0..t1, (lo - pad)..(hi + pad))
                .map_err(&err)?;
            let y_step = nice_step(hi - lo, 5);
            let name = data
                .channel_labels
                .get(c)
                .cloned()
                .unwrap_or_else(|| format!("ch{}", c + 1));
            let y_desc = match data.channel_units.get(c).map(|u| u.trim()) {
                Some(u) if !u.is_empty() => format!("{name} ({u})"),
                _ => name,
            };
            chart
                .configure_mesh()
                .y_desc(y_desc)
                .y_label_formatter(&|v: &f64| tick_label(*v, y_step))
                .x_desc(if c + 1 == drawn { "time (s)" } else { "" })
                .light_line_style(RGBColor(240, 240, 240))
                .x_label_formatter(&tick)
                .y_labels(5)
                .draw()
                .map_err(&err)?;
            let ink = RGBColor(40, 60, 110);
            // Each column's min–max, stretched to meet the column before so the trace has
            // no breaks (a square wave's edges, a ramp's), with a line through the columns'
            // middles so a flat stretch (where min = max) is drawn too.
            chart
                .draw_series(env[c].iter().enumerate().map(|(k, &(x, l, h))| {
                    let (l, h) = match k.checked_sub(1).map(|j| env[c][j]) {
                        Some((_, pl, ph)) => (l.min(ph), h.max(pl)),
                        None => (l, h),
                    };
                    PathElement::new(vec![(x, l), (x, h)], ink)
                }))
                .map_err(&err)?;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    env[c]
                        .iter()
                        .map(|&(x, l, h)| (x, 0.5 * (l + h)))
                        .collect::<Vec<_>>(),
                    ink,
                )))
                .map_err(&err)?;
        }
        // The bands: y 1..2 the true label, 0..1 the decision (drawn only with decisions).
        let y_lo = if decisions.is_some() { 0.0 } else { 1.0 };
        let mut band = ChartBuilder::on(&bands)
            .margin_left(10)
            .margin_right(20)
            .margin_top(10)
            .x_label_area_size(30)
            .y_label_area_size(70)
            .build_cartesian_2d(t0..t1, y_lo..2.0)
            .map_err(&err)?;
        band.configure_mesh()
            .disable_y_mesh()
            .disable_x_mesh()
            .label_style(("sans-serif", 11))
            .axis_desc_style(("sans-serif", 12))
            .y_labels(5)
            .y_label_formatter(&|v: &f64| {
                if (*v - 1.5).abs() < 0.26 {
                    "true label".into()
                } else if (*v - 0.5).abs() < 0.26 && decisions.is_some() {
                    "decided".into()
                } else {
                    String::new()
                }
            })
            .x_desc("time (s)")
            .x_label_formatter(&tick)
            .draw()
            .map_err(&err)?;
        let clip = |a: usize, b: usize| (a.max(first), b.min(last));
        let mut last_column = None;
        for &(a, b, label) in &spans {
            let (a, b) = clip(a, b);
            if a >= b {
                continue;
            }
            // A span that starts in the pixel column of the one before and ends there too
            // would not be seen: skip it.
            let (ca, cb) = (column_of(a), column_of(b));
            if last_column == Some(ca) && cb == ca {
                continue;
            }
            last_column = Some(cb);
            let (x0, x1) = (a as f64 / fs, b as f64 / fs);
            band.draw_series(std::iter::once(Rectangle::new(
                [(x0, 1.05), (x1, 1.95)],
                class_colour(label).filled(),
            )))
            .map_err(&err)?;
            // Trials back to back: a white line marks where each begins.
            band.draw_series(std::iter::once(PathElement::new(
                vec![(x0, 1.05), (x0, 1.95)],
                WHITE.stroke_width(2),
            )))
            .map_err(&err)?;
            // The label's text where the trial is wide enough to hold it.
            if (x1 - x0) / (t1 - t0) > 0.03 {
                band.draw_series(std::iter::once(Text::new(
                    if label.is_empty() {
                        "unlabelled"
                    } else {
                        label
                    }
                    .to_string(),
                    ((x0 + x1) / 2.0, 1.5),
                    ("sans-serif", 11)
                        .into_font()
                        .color(&WHITE)
                        .pos(Pos::new(HPos::Center, VPos::Center)),
                )))
                .map_err(&err)?;
            }
        }
        if let Some(ds) = decisions {
            // Each decision holds from its window's end to the next decision's.
            let mut last_column = None;
            for (i, d) in ds.iter().enumerate() {
                let a = d.end_sample as usize + 1;
                let b = ds.get(i + 1).map_or(a + 1, |n| n.end_sample as usize + 1);
                let (a, b) = clip(a.saturating_sub(1), b);
                if a >= b {
                    continue;
                }
                let (ca, cb) = (column_of(a), column_of(b));
                if last_column == Some(ca) && cb == ca {
                    continue;
                }
                last_column = Some(cb);
                let fill = match &d.class {
                    Some(c) => class_colour(c).filled(),
                    None => RGBColor(200, 200, 200).filled(),
                };
                band.draw_series(std::iter::once(Rectangle::new(
                    [(a as f64 / fs, 0.05), (b as f64 / fs, 0.95)],
                    fill,
                )))
                .map_err(&err)?;
            }
        }
        // The legend: one swatch per class, and grey for invalid or rejected decisions.
        let mut x = 80i32;
        let font = ("sans-serif", 12).into_font();
        let mut entries: Vec<(String, RGBColor)> = classes
            .iter()
            .map(|c| (c.to_string(), class_colour(c)))
            .collect();
        if decisions.is_some() {
            entries.push(("invalid / rejected".into(), grey));
        } else if unlabelled {
            entries.push(("unlabelled".into(), grey));
        }
        let more = entries.len();
        for (k, (name, c)) in entries.into_iter().enumerate() {
            if x > 1000 {
                legend
                    .draw(&Text::new(
                        format!("… and {} more", more - k),
                        (x, 9),
                        font.clone(),
                    ))
                    .map_err(&err)?;
                break;
            }
            legend
                .draw(&Rectangle::new([(x, 8), (x + 14, 22)], c.filled()))
                .map_err(&err)?;
            legend
                .draw(&Text::new(name.clone(), (x + 18, 9), font.clone()))
                .map_err(&err)?;
            x += 30 + 7 * name.chars().count() as i32;
        }
        root.present().map_err(&err)?;
    }
    save(path, &svg)
}
