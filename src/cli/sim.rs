//! `myograsp sim`: one grasp on the simulated hand, measured (JSON) and plotted (SVG).

use std::path::PathBuf;

use clap::Args;

use crate::error::{Error, Result};
use crate::hand::grasp_report::run_grasp;
use crate::hand::system::HandSetup;

/// Arguments of `myograsp sim`.
#[derive(Debug, Args)]
pub struct SimArgs {
    /// Grasp from the library (power, precision, hook, pinch, palm-up, oblique, …).
    #[arg(long)]
    pub grasp: String,
    /// Finger controller: `pid` (force loop) or `fuzzy` (position, tactile stops).
    #[arg(long, value_enum, default_value = "pid")]
    pub controller: super::choices::ControllerArg,
    /// Object: `standard` (the grasp's own), `none`, or `<radius mm>,<stiffness N/m>`.
    #[arg(long, default_value = "standard")]
    pub object: String,
    /// Load at every fingertip, grams (0–400).
    #[arg(long, default_value_t = 0.0)]
    pub load_g: f64,
    /// Simulated time, ms.
    #[arg(long, default_value_t = 600.0)]
    pub ms: f64,
    /// A grasp library other than the built-in one.
    #[arg(long)]
    pub grasps: Option<PathBuf>,
    /// Write the measurements here (JSON).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Plot joint angles and fingertip forces against time (SVG).
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// Runs `myograsp sim`.
pub fn run(a: SimArgs) -> Result<()> {
    let mut setup = HandSetup::from_options(a.controller.into(), &a.object, a.grasps.as_deref())?;
    if !(0.0..=1000.0).contains(&a.load_g) {
        return Err(Error::config(
            "--load-g",
            format!("{} g: expected 0–1000", a.load_g),
        ));
    }
    if !(a.ms > 0.0 && a.ms <= 60_000.0) {
        return Err(Error::config(
            "--ms",
            format!("{}: expected 0–60000 ms", a.ms),
        ));
    }
    setup.load_kg = a.load_g / 1000.0;
    let (report, trace) = run_grasp(&setup, &a.grasp, a.ms / 1000.0)?;
    let ms = |v: Option<f64>| v.map_or("—".to_string(), |x| format!("{x:.0} ms"));
    outln!(
        "grasp {} ({:?} controller, load {} g, {} ms simulated)",
        report.grasp,
        report.controller,
        report.load_g,
        report.duration_ms
    );
    let fuzzy = report.controller == crate::control::ControlMode::Fuzzy;
    use crate::hand::grasp_report::Outcome;
    let outcome = match report.outcome {
        Outcome::Held => "held: every gripping finger presses on the object at the end".to_string(),
        Outcome::Dropped => "DROPPED: the fingers touched the object, but at the end none presses on it (every final force under the contact threshold)".to_string(),
        Outcome::Slipping => "SLIPPING: some gripping fingers no longer press on the object at the end".to_string(),
        Outcome::NoContact => "no contact: no gripping finger reached the object".to_string(),
        Outcome::NoObject => "no object (--object none): the fingers closed on air".to_string(),
    };
    outln!("  object: {outcome}");
    let held = report.outcome == Outcome::Held;
    if fuzzy {
        // A position controller with tactile stops: it regulates no force, so "formed" is
        // the hand coming to rest, and the force figures are what contact left.
        if held {
            outln!(
                "  formed (every used finger stopped, at contact or its set point): {}",
                ms(report.still_ms)
            );
        } else {
            outln!(
                "  not formed (object {}); the hand stopped moving at {}",
                report.outcome,
                ms(report.still_ms)
            );
        }
        for (id, c) in &report.contact_ms {
            outln!(
                "  finger {id}: contact {}, final force {:.2} N (not regulated)",
                ms(*c),
                report.force_n[id]
            );
        }
        outln!(
            "  max force {:.2} N (limit {:.1} N); joint ratios on the approach {:.0} % from θ1/θ2 = 0.5, θ2/θ3 = 1.5 (each joint runs to its own set point; the PID controller's reference follows the ratios); unused fingers ≤ {:.1}°",
            report.max_force_n,
            report.limit_n,
            100.0 * report.constraint_error,
            report.unused_max_deg
        );
    } else {
        outln!("  formed: {}", ms(report.formed_ms));
        for (id, c) in &report.contact_ms {
            outln!(
                "  finger {id}: contact {}, settled {} after contact, final force {:.2} N",
                ms(*c),
                ms(report.settle_ms.get(id).copied().flatten()),
                report.force_n[id]
            );
        }
        outln!(
            "  max force {:.2} N (limit {:.1} N); steady-state error {:.3} N; constraint error {:.2} %; unused fingers ≤ {:.1}°",
            report.max_force_n,
            report.limit_n,
            report.steady_state_error_n,
            100.0 * report.constraint_error,
            report.unused_max_deg
        );
    }
    if let Some(p) = &a.json {
        let text = serde_json::to_string_pretty(&report)
            .map_err(|e| Error::source(format!("writing {}", p.display()), e))?;
        std::fs::write(p, text).map_err(|e| Error::io(p, e))?;
    }
    if let Some(p) = &a.plot {
        super::figures::grasp::grasp_svg(p, &trace, &report)?;
    }
    Ok(())
}
