//! Shared by the feature benchmarks: the windows they time.

use std::path::Path;

use myograsp::io::Dataset;
use myograsp::signal::Calibration;
use ndarray::Array2;

/// UCI DB1 female_1 with its calibration for 125-sample windows, when ../shared is present.
fn female_1() -> Option<(Dataset, Calibration)> {
    let path = Path::new("../shared/datasets/uci-semg-db1/female_1.mat");
    let data = Dataset::load(path, Some(500.0)).ok()?;
    let trials: Vec<_> = data.trials.iter().collect();
    let cal = myograsp::signal::calibration_from_trials(&trials, 125).expect("calibration");
    Some((data, cal))
}

/// The calibration of the simulator's bursts (its DC offset, unit MVC).
fn simulated_calibration() -> Calibration {
    Calibration {
        offset: vec![0.14; 2],
        mvc: vec![1.0; 2],
    }
}

/// A raw 125-sample, 2-channel window (250 ms at 500 Hz) with its subject's calibration: UCI
/// DB1 female_1's first trial at sample 1000 when ../shared is present, the simulator
/// otherwise; and which it is.
pub fn window() -> (Array2<f64>, Calibration, &'static str) {
    if let Some((data, cal)) = female_1() {
        let w = data.trials[0]
            .samples
            .slice(ndarray::s![1000..1125, ..])
            .to_owned();
        return (w, cal, "uci female_1");
    }
    let w = myograsp::emgsim::burst(500.0, 125, &[0.6, 0.25], 0.01, 0.14, 1);
    (w, simulated_calibration(), "simulated")
}

/// `k` different raw 125-sample, 2-channel windows with their subject's calibration: UCI DB1
/// female_1's trials cut into consecutive windows when ../shared is present, seeded simulator
/// bursts otherwise; and which it is. For features whose time depends on the data (a branch
/// the CPU learns on one repeated window but not on a stream).
#[allow(dead_code)] // the registry benchmark's; `features` shares this module
pub fn windows(k: usize) -> (Vec<Array2<f64>>, Calibration, &'static str) {
    if let Some((data, cal)) = female_1() {
        let w: Vec<_> = data
            .trials
            .iter()
            .flat_map(|t| {
                (0..t.samples.nrows() / 125).map(move |i| {
                    t.samples
                        .slice(ndarray::s![i * 125..(i + 1) * 125, ..])
                        .to_owned()
                })
            })
            .take(k)
            .collect();
        return (w, cal, "uci female_1");
    }
    let w = (0..k as u64)
        .map(|seed| myograsp::emgsim::burst(500.0, 125, &[0.6, 0.25], 0.01, 0.14, seed + 1))
        .collect();
    (w, simulated_calibration(), "simulated")
}
