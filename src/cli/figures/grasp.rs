//! One grasp on the simulated hand (`myograsp sim --plot`): joint angles of each gripping
//! finger (colour per finger, line style per joint) above fingertip forces with each finger's
//! contact and the force set point.

use std::path::Path;

use plotters::prelude::*;

use super::{draw_error, save};
use crate::control::Finger;
use crate::error::Result;
use crate::hand::grasp_report::GraspReport;
use crate::hand::system::TraceRow;

/// At most this many points per curve (the trace has one row per control tick).
const MAX_POINTS: usize = 800;

/// The finger's name in the legend.
fn name(f: Finger) -> &'static str {
    match f {
        Finger::Little => "little",
        Finger::Ring => "ring",
        Finger::Middle => "middle",
        Finger::Index => "index",
        Finger::Thumb => "thumb",
    }
}

const JOINTS: [&str; 3] = ["MCP", "PIP", "DIP"];

/// One colour per finger, far apart in hue.
fn colour(f: Finger) -> RGBColor {
    match f {
        Finger::Thumb => RGBColor(215, 48, 39),
        Finger::Index => RGBColor(49, 104, 178),
        Finger::Middle => RGBColor(26, 152, 80),
        Finger::Ring => RGBColor(152, 78, 163),
        Finger::Little => RGBColor(230, 130, 0),
    }
}

/// Fingers whose joints and forces follow the same curves (within 0.5° and 0.05 N, less than
/// a line's width) are drawn once, named together: otherwise the later would hide the earlier.
fn groups(trace: &[TraceRow], fingers: &[Finger]) -> Vec<Vec<Finger>> {
    let same = |a: Finger, b: Finger| {
        trace.iter().all(|r| {
            (0..3).all(|j| {
                (r.joints[a.index()][j] - r.joints[b.index()][j])
                    .abs()
                    .to_degrees()
                    < 0.5
            }) && (r.force[a.index()] - r.force[b.index()]).abs() < 0.05
        })
    };
    let mut out: Vec<Vec<Finger>> = Vec::new();
    for &f in fingers {
        match out.iter_mut().find(|g| same(g[0], f)) {
            Some(g) => g.push(f),
            None => out.push(vec![f]),
        }
    }
    out
}

fn group_name(g: &[Finger]) -> String {
    g.iter().map(|&f| name(f)).collect::<Vec<_>>().join(" = ")
}

type Panel<'a> = ChartContext<
    'a,
    SVGBackend<'a>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;
type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;
type DrawError<'a> = plotters::drawing::DrawingAreaErrorKind<std::io::Error>;

/// One panel against time in ms, 0 to `y_top`, with numbered ticks and a light grid.
fn panel<'a>(
    area: &Area<'a>,
    t_end: f64,
    y_top: f64,
    y_desc: &str,
    err: &impl Fn(DrawError<'a>) -> crate::error::Error,
) -> Result<Panel<'a>> {
    let mut chart = ChartBuilder::on(area)
        .margin(10)
        .margin_right(30)
        .x_label_area_size(35)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..t_end, 0.0..y_top)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("time (ms)")
        .y_desc(y_desc)
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| super::tick_label(*v, super::nice_step(y_top, 10)))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err)?;
    Ok(chart)
}

/// The panel's legend, lower right.
fn legend<'a>(
    chart: &mut Panel<'a>,
    err: &impl Fn(DrawError<'a>) -> crate::error::Error,
) -> Result<()> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(160, 160, 160))
        .draw()
        .map_err(err)
}

/// Draws `trace` of the grasp `report` describes to `path`.
pub fn grasp_svg(path: &Path, trace: &[TraceRow], report: &GraspReport) -> Result<()> {
    let t_end = trace.last().map_or(1.0, |r| r.t * 1000.0).max(1.0);
    let step = (trace.len() / MAX_POINTS).max(1);
    let rows: Vec<&TraceRow> = trace.iter().step_by(step).collect();
    // A finger is drawn when it moved (more than 1°) or touched.
    let moved = |f: Finger| {
        trace.iter().any(|r| {
            r.joints[f.index()]
                .iter()
                .any(|q| q.to_degrees().abs() > 1.0)
                || r.force[f.index()] > 0.0
        })
    };
    let fingers: Vec<Finger> = Finger::ALL
        .into_iter()
        .rev()
        .filter(|&f| moved(f))
        .collect();
    let groups = groups(trace, &fingers);
    let still: Vec<&str> = Finger::ALL
        .into_iter()
        .rev()
        .filter(|&f| !moved(f))
        .map(name)
        .collect();
    let max_deg = trace
        .iter()
        .flat_map(|r| r.joints.iter().flat_map(|j| j[..3].iter()))
        .fold(10.0f64, |m, q| m.max(q.to_degrees()));
    let target = report.target_n.values().cloned().fold(0.0f64, f64::max);
    let max_n = trace
        .iter()
        .flat_map(|r| r.force)
        .fold(target.max(0.5), f64::max);
    let mut svg = String::new();
    {
        let err = draw_error(path);
        let root = SVGBackend::with_string(&mut svg, (900, 760)).into_drawing_area();
        root.fill(&WHITE).map_err(&err)?;
        let (head, body) = root.split_vertically(50);
        head.draw(&Text::new(
            format!(
                "Grasp `{}` on the simulated hand ({} controller, {} g load): {}",
                report.grasp,
                format!("{:?}", report.controller).to_lowercase(),
                report.load_g,
                report.outcome
            ),
            (12, 8),
            ("sans-serif", 18).into_font(),
        ))
        .map_err(&err)?;
        let mut note = if still.is_empty() {
            String::from("every finger moves")
        } else {
            format!("not moving (not drawn): {}", still.join(", "))
        };
        if groups.iter().any(|g| g.len() > 1) {
            note +=
                "; fingers joined by = follow the same curves within 0.5° and 0.05 N (drawn once)";
        }
        head.draw(&Text::new(
            note,
            (12, 30),
            ("sans-serif", 12).into_font().color(&RGBColor(90, 90, 90)),
        ))
        .map_err(&err)?;
        let (upper, lower) = body.split_vertically(355);

        let mut angles = panel(&upper, t_end, max_deg * 1.08, "joint angle (°)", &err)?;
        for g in &groups {
            let f = g[0];
            let c = colour(f);
            let joints = 3.min(f.joints());
            for j in 0..joints {
                let pts: Vec<(f64, f64)> = rows
                    .iter()
                    .map(|r| (r.t * 1000.0, r.joints[f.index()][j].to_degrees()))
                    .collect();
                let style = c.stroke_width(2);
                let anno = match j {
                    0 => angles
                        .draw_series(LineSeries::new(pts, style))
                        .map_err(&err)?,
                    1 => angles
                        .draw_series(DashedLineSeries::new(pts, 8, 4, style))
                        .map_err(&err)?,
                    _ => angles
                        .draw_series(DashedLineSeries::new(pts, 2, 3, style))
                        .map_err(&err)?,
                };
                if j == 0 {
                    anno.label(group_name(g)).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 22, y)], c.stroke_width(3))
                    });
                }
            }
        }
        // The joints' line styles, in black, as legend entries of their own.
        for (j, joint) in JOINTS.iter().enumerate() {
            let none: Vec<(f64, f64)> = Vec::new();
            angles
                .draw_series(LineSeries::new(none, BLACK))
                .map_err(&err)?
                .label(format!("{joint} (joint {})", j + 1))
                .legend(move |(x, y)| {
                    // Five segments (relative to the glyph's origin): one whole line, two
                    // dashes, or five dots; unused ones are empty.
                    let segs: [(i32, i32); 5] = match j {
                        0 => [(0, 22), (0, 0), (0, 0), (0, 0), (0, 0)],
                        1 => [(0, 8), (12, 20), (0, 0), (0, 0), (0, 0)],
                        _ => [(0, 2), (5, 7), (10, 12), (15, 17), (20, 22)],
                    };
                    let seg = |k: usize| {
                        PathElement::new(
                            vec![(segs[k].0, 0), (segs[k].1, 0)],
                            BLACK.stroke_width(2),
                        )
                    };
                    EmptyElement::at((x, y)) + seg(0) + seg(1) + seg(2) + seg(3) + seg(4)
                });
        }
        legend(&mut angles, &err)?;

        let mut forces = panel(&lower, t_end, max_n * 1.15, "fingertip force (N)", &err)?;
        if target > 0.0 {
            forces
                .draw_series(DashedLineSeries::new(
                    vec![(0.0, target), (t_end, target)],
                    10,
                    5,
                    RGBColor(80, 80, 80).stroke_width(1),
                ))
                .map_err(&err)?
                .label(format!("set point {target:.1} N"))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], RGBColor(80, 80, 80)));
        }
        for g in &groups {
            let f = g[0];
            let c = colour(f);
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .map(|r| (r.t * 1000.0, r.force[f.index()]))
                .collect();
            forces
                .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                .map_err(&err)?
                .label(group_name(g))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 22, y)], c.stroke_width(3))
                });
        }
        let contacts: Vec<(f64, f64, RGBColor)> = groups
            .iter()
            .filter_map(|g| {
                let f = g[0];
                let ms = report.contact_ms.get(&f.id()).copied().flatten()?;
                let at = trace.iter().find(|r| r.t * 1000.0 >= ms)?;
                Some((ms, at.force[f.index()], colour(f)))
            })
            .collect();
        if !contacts.is_empty() {
            forces
                .draw_series(
                    contacts
                        .iter()
                        .map(|&(x, y, c)| Circle::new((x, y), 5, c.filled())),
                )
                .map_err(&err)?
                .label("contact")
                .legend(|(x, y)| Circle::new((x + 11, y), 5, BLACK.filled()));
        }
        legend(&mut forces, &err)?;
        root.present().map_err(&err)?;
    }
    save(path, &svg)
}
