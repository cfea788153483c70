//! `myograsp simulate-emg`: seeded sEMG recordings in the CSV format.

use std::path::PathBuf;

use clap::Args;

use crate::emgsim::{simulate, simulate_mvc, SimConfig};
use crate::error::{Error, Result};
use crate::io::write_recording;

/// Arguments of `myograsp simulate-emg`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Output CSV recording.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write a calibration (MVC) recording here.
    #[arg(long)]
    pub mvc_out: Option<PathBuf>,
    /// Channels.
    #[arg(long, default_value_t = 2)]
    pub channels: usize,
    /// Trials per grasp.
    #[arg(long, default_value_t = 10)]
    pub trials: usize,
    /// Seconds per trial.
    #[arg(long, default_value_t = 2.0)]
    pub trial_s: f64,
    /// Seconds of rest (label `rest`) before every trial.
    #[arg(long, default_value_t = 0.0)]
    pub rest_s: f64,
    /// Sampling rate, Hz.
    #[arg(long, default_value_t = 500.0)]
    pub fs: f64,
    /// Seed of the session (noise, trial variation).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Seed of the subject (channel gains).
    #[arg(long, default_value_t = 1)]
    pub subject_seed: u64,
    /// Subject name written to the file.
    #[arg(long, default_value = "sim01")]
    pub subject: String,
}

impl SimulateArgs {
    /// The simulator settings these arguments describe.
    pub fn config(&self) -> SimConfig {
        SimConfig {
            fs: self.fs,
            channels: self.channels,
            trials_per_class: self.trials,
            trial_s: self.trial_s,
            rest_s: self.rest_s,
            subject_seed: self.subject_seed,
            session_seed: self.seed,
            subject: self.subject.clone(),
            ..SimConfig::default()
        }
    }
}

/// Writes `data` to `path` in the CSV format.
pub fn write(path: &std::path::Path, data: &crate::io::Dataset, subject: &str) -> Result<()> {
    let names: Vec<String> = (1..=data.channels).map(|c| format!("ch{c}")).collect();
    let f = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
    write_recording(
        std::io::BufWriter::new(f),
        data.fs,
        subject,
        &names,
        &data.trials,
    )
    .map_err(|e| Error::io(path, e))
}

/// Runs `myograsp simulate-emg`.
pub fn run(a: SimulateArgs) -> Result<()> {
    let cfg = a.config();
    let data = simulate(&cfg)?;
    write(&a.out, &data, &cfg.subject)?;
    if let Some(p) = &a.mvc_out {
        write(p, &simulate_mvc(&cfg)?, &cfg.subject)?;
    }
    eprintln!(
        "{} trials of {} grasps, {} channels at {} Hz → {}",
        data.trials.len(),
        data.classes.len(),
        data.channels,
        data.fs,
        a.out.display()
    );
    Ok(())
}
