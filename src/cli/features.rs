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
    pub input: super::DataArgs,
    /// Where to write the CSV (`-` for standard output).
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `myograsp features`.
pub fn run(a: FeaturesArgs) -> Result<()> {
    let t0 = Instant::now();
    if a.out.as_os_str() != "-" {
        super::refuse_overwrite(&a.input.inputs(), &[("--out", &a.out)])?;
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
