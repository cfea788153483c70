//! `myograsp features`: the feature table of a recording or directory, as CSV.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;

use crate::error::{Error, Result};
use crate::features::FeatureTable;

/// Arguments of `myograsp features`.
#[derive(Debug, Args)]
pub struct FeaturesArgs {
    /// Recordings and configuration.
    #[command(flatten)]
    pub input: super::args::DataArgs,
    /// Where to write the CSV (`-` for standard output).
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `myograsp features`.
pub fn run(a: FeaturesArgs) -> Result<()> {
    let t0 = Instant::now();
    if a.out.as_os_str() != "-" {
        super::args::refuse_overwrite(&a.input.inputs(), &[("--out", &a.out)])?;
    }
    let cfg = a.input.config()?;
    let mut data = a.input.load(&cfg)?;
    crate::signal::filter::apply(&mut data, &cfg.signal.filters())?;
    let table = FeatureTable::compute(&data, &cfg.signal, &cfg.features)?;
    if a.out.as_os_str() == "-" {
        table
            .write_csv(&data, std::io::stdout().lock())
            .map_err(|e| Error::io("<stdout>", e))?;
    } else {
        let f = std::fs::File::create(&a.out).map_err(|e| Error::io(&a.out, e))?;
        table
            .write_csv(&data, f)
            .map_err(|e| Error::io(&a.out, e))?;
    }
    eprintln!(
        "{} windows × {} features from {} trials of {} subject(s) in {:.2} s",
        table.windows.len(),
        table.names.len(),
        data.trials.len(),
        data.subjects().len(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Arguments of `myograsp feature-list`.
#[derive(Debug, Args)]
pub struct FeatureListArgs {}

/// Runs `myograsp feature-list`: every named set and every registry feature with the
/// parameters it reads.
pub fn list(_a: FeatureListArgs) -> Result<()> {
    use crate::features::registry::{named_sets, parameters, EEG_FEATURES, LIBEMG_FEATURES};
    outln!("Named sets ([features] lines; docs/features.md):");
    for s in named_sets() {
        outln!(
            "  {:<10} {:<34} {}",
            s.name,
            s.selects.replace('\n', "; "),
            s.features.join(", ")
        );
    }
    outln!("\nRegistry features (set = \"libemg\" or \"eeg\", names = [...]); parameters in [features.libemg]:");
    for f in LIBEMG_FEATURES.iter().chain(EEG_FEATURES.iter()) {
        let p: Vec<&str> = parameters(f)
            .iter()
            .map(|k| {
                if *k == "fs" {
                    "rate: the recording's"
                } else {
                    k
                }
            })
            .collect();
        outln!("{}", format!("  {f:<10} {}", p.join(", ")).trim_end());
    }
    Ok(())
}
