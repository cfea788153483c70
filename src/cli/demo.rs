//! `myograsp demo`: the main job on data the program generates itself.

use clap::Args;
use ndarray::Array2;

use crate::error::Result;
use crate::features::{FeatureConfig, A3_FEATURES};
use crate::signal::Calibration;

/// Arguments of `myograsp demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Seed of the generated signal.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// Runs `myograsp demo`: one 250 ms, 2-channel window of simulated sEMG at 500 Hz,
/// conditioned and turned into the paper's 5 × 14 feature matrix.
pub fn run(a: DemoArgs) -> Result<()> {
    let fs = 500.0;
    let raw = crate::emgsim::burst(fs, 125, &[0.6, 0.25], 0.01, 0.14, a.seed);
    let cal = Calibration {
        offset: vec![0.14, 0.14],
        mvc: vec![1.0, 1.0],
    };
    let mut window = cal.buffer(125);
    cal.condition(raw.view(), window.view_mut())?;
    let cfg = FeatureConfig::default();
    let mut ex = cfg.build(125, 2)?;
    let mut out = vec![0.0; ex.len()];
    ex.extract(window.view(), &mut out)?;
    let m = Array2::from_shape_vec((cfg.wavelets.len(), 14), out)
        .map_err(|e| crate::Error::data("demo", e.to_string()))?;
    println!(
        "5 × 14 feature matrix of a simulated 250 ms window (2 channels, 500 Hz, seed {}):",
        a.seed
    );
    print!("{:>8}", "");
    for ch in 1..=2 {
        for f in A3_FEATURES {
            print!("{:>11}", format!("ch{ch}.{f}"));
        }
    }
    println!();
    for (w, row) in cfg.wavelets.iter().zip(m.rows()) {
        print!("{w:>8}");
        for v in row {
            print!("{v:>11.4}");
        }
        println!();
    }
    Ok(())
}
