//! The stages around the classifier, and the whole decision in-process:
//! - conditioning + windowing: every 250 ms window of a trial cut, conditioned
//!   ((x − offset)/MVC) and checked for clipping, as the stream's windowing stage does;
//! - decision smoothing: one decision through the majority vote / confidence / rest gate;
//! - end to end: `stream::run` replaying one subject's recording at `--speed max` (hand
//!   link `none`), reported per decision;
//! - grid-search kernel: one (C, γ) point cross-validated over 5 grouped folds (scaler and
//!   PCA fitted per fold, 15 pair SVMs, prediction of the held-out fold).
//!
//! UCI DB1 female_1 when ../shared is present, the simulator otherwise.

use std::hint::black_box;
use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use myograsp::config::Config;
use myograsp::io::Dataset;
use myograsp::model::{HandConfig, Smoother, SmoothingConfig};
use myograsp::stream::{HandTarget, Input, Speed, StreamOptions};
use myograsp::train::folds::Folds;
use myograsp::train::search::{cross_validate, CvProblem};
use myograsp::train::Prepared;
use myograsp::train::{train, GridConfig, TrainOptions};

fn data() -> (Dataset, &'static str, Option<&'static Path>) {
    let path = Path::new("../shared/datasets/uci-semg-db1/female_1.mat");
    if let Ok(d) = Dataset::load(path, Some(500.0)) {
        return (d, "uci female_1", Some(path));
    }
    (
        myograsp::emgsim::demo_dataset(1).expect("simulated data"),
        "simulated",
        None,
    )
}

fn bench(c: &mut Criterion) {
    let (data, source, path) = data();
    let cfg = Config {
        grid: GridConfig::point(3.0, -5.0, 2),
        ..Config::default()
    };
    let windowing = cfg.signal.windowing(data.fs).expect("windowing");
    let trials: Vec<_> = data.trials.iter().collect();
    let cal =
        myograsp::signal::calibration_from_trials(&trials, windowing.len).expect("calibration");
    let trial = &data.trials[0];
    let n_win = windowing.starts(trial.samples.nrows()).count() as u64;
    let mut buf = cal.buffer(windowing.len);
    let run = myograsp::signal::clip_run(data.fs);
    let mut g = c.benchmark_group("pipeline");
    g.throughput(Throughput::Elements(n_win));
    g.bench_function(
        format!("conditioning+windowing per trial ({source}, {n_win} windows)"),
        |b| {
            b.iter(|| {
                let mut clipped = 0;
                for (_, view) in windowing.windows(trial.samples.view()) {
                    cal.condition(view, buf.view_mut()).expect("finite");
                    clipped += usize::from(myograsp::signal::clipped(view, run));
                }
                black_box(clipped)
            })
        },
    );
    g.finish();

    let mut sm = Smoother::new(&SmoothingConfig::default(), 6).expect("smoother");
    let mut k = 0usize;
    c.bench_function("decision smoothing (6 classes, default config)", |b| {
        b.iter(|| {
            k = (k + 1) % 6;
            black_box(sm.push(black_box(k), 0.8, 0.2))
        })
    });

    let model = train(&data, &cfg, &TrainOptions::default()).expect("training");
    let dir = tempfile::tempdir().expect("tempdir");
    let input = match path {
        Some(p) => p.to_path_buf(),
        None => {
            let p = dir.path().join("sim.csv");
            let names: Vec<String> = (1..=data.channels).map(|c| format!("ch{c}")).collect();
            let f = std::fs::File::create(&p).expect("create");
            myograsp::io::csv_recording::write_recording(
                std::io::BufWriter::new(f),
                data.fs,
                "sim01",
                &names,
                &data.trials,
            )
            .expect("write");
            p
        }
    };
    let opts = StreamOptions {
        speed: Speed::Max,
        subject: None,
        calibration: myograsp::model::CalibrationSource::Model,
        adapt: myograsp::model::Adaptation::None,
        smoothing: SmoothingConfig::default(),
        guard: Default::default(),
        stop: None,
        hand: HandConfig::default(),
        grasps: None,
        decisions: Vec::new(),
        status: false,
        panic_features_at: None,
    };
    let windows: u64 = data
        .trials
        .iter()
        .map(|t| windowing.starts(t.samples.nrows()).count() as u64)
        .sum();
    let mut g = c.benchmark_group("end_to_end");
    g.sample_size(10);
    g.throughput(Throughput::Elements(windows));
    g.bench_function(
        format!("stream --speed max, per recording ({source}, {windows} decisions)"),
        |b| {
            b.iter(|| {
                let sink = HandTarget::None.open(0.25, None).expect("sink");
                let s = myograsp::stream::run(&model, &Input::Replay(input.clone()), &opts, sink)
                    .expect("stream");
                black_box(s.decisions)
            })
        },
    );
    g.finish();

    let prep = Prepared::new(&data, &cfg).expect("features");
    let folds = Folds::grouped_stratified(&prep.group, &prep.y, 5, 42).expect("folds");
    let problem = CvProblem {
        x: prep.table.values.view(),
        y: &prep.y,
        classes: data.classes.len(),
        matrix_rows: prep.matrix_rows,
        preprocess: &cfg.model,
    };
    let mut g = c.benchmark_group("grid_search_kernel");
    g.sample_size(10);
    g.bench_function(
        format!(
            "one (C = 8, γ = 2^-5) point × 5 folds ({source}, {} windows)",
            prep.y.len()
        ),
        |b| {
            b.iter(|| {
                let out = cross_validate(
                    &problem,
                    &folds,
                    &[3.0],
                    &[-5.0],
                    1e-3,
                    None,
                    &mut |_, _, _| {},
                )
                .expect("cv");
                black_box(out.points[0].cv_accuracy)
            })
        },
    );
    g.finish();
}

/// PCA's eigen-decomposition (nalgebra's `SymmetricEigen`) of a 42 × 42 and a 70 × 70
/// covariance: the sizes of feature PCA on the 5 × 14 matrix after and before the wavelet
/// reduction (docs/architecture.md quotes these figures).
fn bench_eigen(c: &mut Criterion) {
    let mut rng = myograsp::rng::Rng::new(3);
    for n in [42usize, 70] {
        let x: Vec<Vec<f64>> = (0..500)
            .map(|_| (0..n).map(|_| rng.normal()).collect())
            .collect();
        let cov: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| x.iter().map(|r| r[i] * r[j]).sum::<f64>() / 500.0)
                    .collect()
            })
            .collect();
        c.bench_function(&format!("pca symmetric eigen {n} x {n}"), |b| {
            b.iter(|| {
                std::hint::black_box(myograsp::model::pca::symmetric_eigen(std::hint::black_box(
                    cov.clone(),
                )))
            })
        });
    }
}

criterion_group!(benches, bench, bench_eigen);
criterion_main!(benches);
