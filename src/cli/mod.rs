//! The subcommands. Each parses its arguments here and calls library code; nothing else
//! lives in `main`.

/// `println!` for the terminal summaries that cannot panic: with stdout closed
/// (`myograsp train … | head -1`) the rest of the summary is dropped, and the command still
/// writes every file it was asked for and exits as it would have.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

/// `print!` as [`outln!`] prints lines.
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout(), $($arg)*);
    }};
}

mod adapt;
mod args;
mod bench;
mod choices;
mod demo;
mod eval;
mod export;
mod features;
mod figures;
mod hand;
mod plot;
mod record;
mod record_screen;
mod sim;
mod simulate;
mod stream;
mod train;

use clap::{Parser, Subcommand};

use crate::error::{Error, Result};

/// Forearm EMG → grasp decisions → a prosthetic hand.
#[derive(Debug, Parser)]
#[command(name = "myograsp", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Compute the feature table of recordings: one CSV row per window.
    Features(features::FeaturesArgs),
    /// List the feature sets and the registry's features (LibEMG's names, EEG band power).
    FeatureList(features::FeatureListArgs),
    /// Train a grasp classifier: grid search, grouped cross-validation, model file.
    Train(train::TrainArgs),
    /// Evaluate a saved model on recordings (calibration, adaptation, LibEMG metrics).
    Eval(eval::EvalArgs),
    /// Refit a wearer's model on the first labelled repetitions of a new session.
    Adapt(adapt::AdaptArgs),
    /// Draw a recording's channels, true labels and a stream's decisions (SVG).
    Plot(plot::PlotArgs),
    /// Record a guided calibration session (cues, countdown, repetitions) to a CSV.
    Record(record::RecordArgs),
    /// Classify a recorded or live stream window by window and drive the hand.
    Stream(stream::StreamArgs),
    /// Write seeded simulated sEMG recordings in the CSV format.
    SimulateEmg(simulate::SimulateArgs),
    /// Per-stage decision latency and replay throughput on this machine.
    Bench(bench::BenchArgs),
    /// The whole chain on generated data: simulate, train, stream to the hand, report.
    Demo(demo::DemoArgs),
    /// Write one subject's decoder for a controller running myograsp-core (JSON).
    ExportDecoder(export::ExportArgs),
    /// Run one grasp on the simulated hand and measure how it forms.
    Sim(sim::SimArgs),
    /// Serve a simulated hand on a serial port (the hand protocol).
    Hand(hand::HandArgs),
}

/// Runs a parsed command line. A setting that a library error names in domain terms is
/// named as its flag (`subject` → `--subject`).
pub fn run(cli: Cli) -> Result<()> {
    run_command(cli).map_err(with_flags)
}

/// The flag that sets what a library error calls `field`.
fn flag_of(field: &str) -> Option<&'static str> {
    Some(match field {
        "subject" => "--subject",
        "calibration" => "--calibration",
        "adaptation" => "--adapt",
        "object" => "--object",
        "input" => "--input",
        "decisions" => "--decisions",
        "hand" => "--hand",
        _ => return None,
    })
}

fn with_flags(e: Error) -> Error {
    match e {
        Error::Config { field, message } => Error::Config {
            field: flag_of(&field).map_or(field, str::to_string),
            message,
        },
        other => other,
    }
}

fn run_command(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Features(a) => features::run(a),
        Command::FeatureList(a) => features::list(a),
        Command::Train(a) => train::run(a),
        Command::Eval(a) => eval::run(a),
        Command::Adapt(a) => adapt::run(a),
        Command::Plot(a) => plot::run(a),
        Command::Record(a) => record::run(a),
        Command::Stream(a) => stream::run(a),
        Command::SimulateEmg(a) => simulate::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Demo(a) => demo::run(a),
        Command::ExportDecoder(a) => export::run(a),
        Command::Sim(a) => sim::run(a),
        Command::Hand(a) => hand::run(a),
    }
}
