//! Predicting one window with a trained model: scaler → PCA → SVM on a feature vector, and
//! the whole chain from a raw window (conditioning + features + classifier). The model is
//! trained here on UCI DB1 female_1 (C = 8, γ = 2^-5) when ../shared is present, else on
//! simulated data.

use std::hint::black_box;
use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use myograsp::config::Config;
use myograsp::io::Dataset;
use myograsp::model::train::Prepared;
use myograsp::model::{train, GridConfig, Predictor, TrainOptions};

fn setup() -> (Dataset, Config, &'static str) {
    let cfg = Config {
        grid: GridConfig::point(3.0, -5.0, 2),
        ..Config::default()
    };
    let path = Path::new("../shared/datasets/uci-semg-db1/female_1.mat");
    if let Ok(d) = Dataset::load(path, Some(500.0)) {
        return (d, cfg, "uci female_1");
    }
    let d = myograsp::emgsim::demo_dataset(1).expect("simulated data");
    (d, cfg, "simulated")
}

fn bench(c: &mut Criterion) {
    let (data, cfg, source) = setup();
    let model = train(&data, &cfg, &TrainOptions::default()).expect("training");
    let prep = Prepared::new(&data, &cfg).expect("features");
    let clf = &model.classifier;
    let sv = clf.svm.support_count();
    let row: Vec<f64> = prep.table.values.row(100).to_vec();
    let mut buf = row.clone();
    let mut reduced = vec![0.0; clf.preprocess.output_len()];
    let mut scratch = clf.svm.scratch();
    c.bench_function(
        &format!(
            "predict scaler+pca+svm ({source}, {sv} SVs, dim {})",
            clf.svm.dim
        ),
        |b| {
            b.iter(|| {
                buf.copy_from_slice(&row);
                black_box(clf.predict_features(black_box(&mut buf), &mut reduced, &mut scratch))
            })
        },
    );
    let cal = model.calibrations[0].calibration.clone();
    let mut predictor =
        Predictor::new(clf, &model.config.features, cal, model.windowing.len).expect("predictor");
    let trial = &data.trials[3];
    let raw = trial
        .samples
        .slice(ndarray::s![250..250 + model.windowing.len, ..]);
    c.bench_function(&format!("predict raw window end to end ({source})"), |b| {
        b.iter(|| black_box(predictor.predict(black_box(raw)).expect("predict")))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
