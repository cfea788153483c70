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
mod sim;
mod simulate;
mod stream;
mod train;

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

use crate::config::Config;
use crate::error::{Error, Result};
use crate::io::Dataset;
use crate::stream::StopFlag;

/// A flag that SIGINT and SIGTERM raise (with their number) instead of killing the process,
/// so a live session ends as if its source had: the hand gets its safe state, every
/// decision and sample so far is written, and the summary says who stopped it.
pub(crate) fn stop_on_signals() -> Result<StopFlag> {
    let flag = StopFlag::new();
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_usize(sig, flag.cell(), sig as usize)
            .map_err(|e| crate::error::Error::source("installing the signal handlers", e))?;
    }
    Ok(flag)
}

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

/// The recordings and configuration a command reads (`--data`, `--fs`, `--config`).
#[derive(Debug, Args)]
pub struct DataArgs {
    /// A .mat file (UCI or continuous NinaPro/UniBo layout), a .csv recording, an EDF+/BDF+
    /// file, or a directory of them; repeat to join several (e.g. the days of one wearer).
    #[arg(long, required = true)]
    pub data: Vec<PathBuf>,
    /// Sampling rate in Hz for files that do not state it (MAT-files; default 500).
    #[arg(long)]
    pub fs: Option<f64>,
    /// TOML configuration (see docs/configuration.md).
    #[arg(long)]
    pub config: Option<PathBuf>,
}

impl DataArgs {
    /// The input files (recordings and configuration), for [`refuse_overwrite`].
    pub fn inputs(&self) -> Vec<&std::path::Path> {
        let mut v: Vec<&std::path::Path> = self.data.iter().map(PathBuf::as_path).collect();
        v.extend(self.config.as_deref());
        v
    }

    /// The configuration (defaults without `--config`).
    pub fn config(&self) -> Result<Config> {
        Config::load_or_default(self.config.as_deref())
    }

    /// The recordings, at `--fs`, else the configuration's rate, else the files' own.
    pub fn load(&self, cfg: &Config) -> Result<Dataset> {
        Dataset::load_all(&self.data, self.fs.or(cfg.signal.fs_hz), &cfg.io)
    }
}

/// Parses `--adapt` (`none`, `unsupervised`, `labelled:<k>`) for clap.
pub fn parse_adaptation(s: &str) -> std::result::Result<crate::model::Adaptation, String> {
    s.parse().map_err(|e: myograsp_core::Error| e.to_string())
}

/// Refuses an output path that names one of the inputs (a recording, model or configuration
/// would be overwritten). Paths are compared as the files they name, so `./a.csv` and
/// `a.csv` are the same.
pub fn refuse_overwrite(
    inputs: &[&std::path::Path],
    outputs: &[(&str, &std::path::Path)],
) -> Result<()> {
    fn resolve(p: &std::path::Path) -> Option<PathBuf> {
        if let Ok(c) = p.canonicalize() {
            return Some(c);
        }
        let parent = match p.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.canonicalize().ok()?,
            _ => std::env::current_dir().ok()?,
        };
        Some(parent.join(p.file_name()?))
    }
    let ins: Vec<PathBuf> = inputs.iter().filter_map(|p| resolve(p)).collect();
    // Two outputs naming one file would interleave (`--decisions X --hand file:X`).
    let outs: Vec<(&str, Option<PathBuf>)> =
        outputs.iter().map(|(f, p)| (*f, resolve(p))).collect();
    for (i, (flag, o)) in outs.iter().enumerate() {
        if let Some((other, _)) = outs[..i].iter().find(|(_, p)| p.is_some() && p == o) {
            return Err(crate::Error::config(
                *flag,
                format!(
                    "{} is also the file of {other}; give each output its own file",
                    outputs[i].1.display()
                ),
            ));
        }
    }
    for (flag, out) in outputs {
        if let Some(o) = resolve(out) {
            // An input directory holds recordings: an output inside it is refused too.
            if ins
                .iter()
                .any(|i| *i == o || (i.is_dir() && o.starts_with(i)))
            {
                return Err(crate::Error::config(
                    *flag,
                    format!(
                        "{} is one of this command's inputs (or inside one); name another file",
                        out.display()
                    ),
                ));
            }
        }
    }
    Ok(())
}
