//! Shared by the stream tests: a small model trained on simulated sEMG.

use std::path::{Path, PathBuf};

use myograsp::config::Config;
use myograsp::emgsim::{simulate, SimConfig};
use myograsp::train::{train, GridConfig, TrainOptions};

/// Trains on 3 simulated trials per class at C = 8, γ = 2^−5 (3 folds) and saves the model
/// as `m.json` in `dir`.
pub fn quick_model(dir: &Path) -> PathBuf {
    let data = simulate(&SimConfig {
        trials_per_class: 3,
        ..Default::default()
    })
    .expect("simulated data");
    let cfg = Config {
        grid: GridConfig::point(3.0, -5.0, 3),
        ..Config::default()
    };
    let path = dir.join("m.json");
    train(&data, &cfg, &TrainOptions::default())
        .expect("training on simulated data")
        .save(&path)
        .expect("saving the model");
    path
}
