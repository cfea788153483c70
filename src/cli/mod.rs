//! The subcommands. Each parses its arguments here and calls library code; nothing else
//! lives in `main`.

mod bench;
mod demo;
mod eval;
mod features;
mod plot;
mod simulate;
mod stream;
mod train;

use clap::{Parser, Subcommand};

use crate::error::Result;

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
    /// Train a grasp classifier: grid search, grouped cross-validation, model file.
    Train(train::TrainArgs),
    /// Evaluate a saved model on recordings.
    Eval(eval::EvalArgs),
    /// Classify a recorded or live stream window by window and drive the hand.
    Stream(stream::StreamArgs),
    /// Write seeded simulated sEMG recordings in the CSV format.
    SimulateEmg(simulate::SimulateArgs),
    /// Per-stage decision latency and replay throughput on this machine.
    Bench(bench::BenchArgs),
    /// The whole chain on generated data: simulate, train, stream to the hand, report.
    Demo(demo::DemoArgs),
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Features(a) => features::run(a),
        Command::Train(a) => train::run(a),
        Command::Eval(a) => eval::run(a),
        Command::Stream(a) => stream::run(a),
        Command::SimulateEmg(a) => simulate::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Demo(a) => demo::run(a),
    }
}
