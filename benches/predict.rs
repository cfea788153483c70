//! Predicting one window with a trained model: scaler → PCA → SVM on a feature vector, an
//! LDA's fit and decision, and the whole chain from a raw window (conditioning + features + classifier). The model is
//! trained here on UCI DB1 female_1 (C = 8, γ = 2^-5) when ../shared is present, else on
//! simulated data. A model of the reference's size is benchmarked once per instruction set
//! the CPU has.

use std::hint::black_box;
use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use myograsp::config::Config;
use myograsp::features::FeatureSet;
use myograsp::io::Dataset;
use myograsp::isa::Isa;
use myograsp::model::pca::ReductionKind;
use myograsp::model::svm::{PairMachine, SvmModel};
use myograsp::model::ClassifierKind;
use myograsp::model::{Adaptation, Decoder};
use myograsp::rng::Rng;
use myograsp::train::lda::fit_lda_classifier;
use myograsp::train::{train, GridConfig, Prepared, TrainOptions};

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
    let svm = clf.svm().expect("the built-in configuration trains an SVM");
    let sv = svm.support_count();
    let row: Vec<f64> = prep.table.values.row(100).to_vec();
    let mut buf = row.clone();
    let mut compiled = clf.compile();
    c.bench_function(
        &format!(
            "predict scaler+pca+svm+confidence ({source}, {sv} SVs, dim {})",
            svm.dim
        ),
        |b| {
            b.iter(|| {
                buf.copy_from_slice(&row);
                black_box(compiled.decide(black_box(&mut buf)))
            })
        },
    );
    // LDA on Hudgins' set (8 values for 2 channels): its fit on the whole table, and one
    // decision's classifier.
    let mut lda_cfg = cfg.clone();
    lda_cfg.features.set = FeatureSet::Hudgins;
    lda_cfg.model.reduction = ReductionKind::None;
    lda_cfg.classifier.kind = ClassifierKind::Lda;
    let lda_prep = Prepared::new(&data, &lda_cfg).expect("features");
    let x = lda_prep.table.values.view();
    let fit = || {
        fit_lda_classifier(x, &lda_prep.y, 1, &lda_cfg.model, data.classes.len(), None)
            .expect("LDA")
    };
    c.bench_function(
        &format!("LDA fit ({source}, {} windows × {})", x.nrows(), x.ncols()),
        |b| b.iter(|| black_box(fit())),
    );
    let mut lda = fit().compile();
    let lda_row: Vec<f64> = x.row(100).to_vec();
    let mut lda_buf = lda_row.clone();
    c.bench_function(
        &format!("predict scaler+LDA+posterior ({source}, dim {})", x.ncols()),
        |b| {
            b.iter(|| {
                lda_buf.copy_from_slice(&lda_row);
                black_box(lda.decide(black_box(&mut lda_buf)))
            })
        },
    );

    let mut decoder = Decoder::plan_default(&model, Adaptation::None).expect("decoder");
    let trial = &data.trials[3];
    let raw = trial
        .samples
        .slice(ndarray::s![250..250 + model.windowing.len, ..]);
    c.bench_function(&format!("predict raw window end to end ({source})"), |b| {
        b.iter(|| {
            black_box(
                decoder
                    .decide_window(&trial.subject, black_box(raw))
                    .expect("decide"),
            )
        })
    });
}

/// A model of the reference's size (about 16 000 support vectors of dimension 42, six
/// classes), built directly rather than trained so the benchmark starts at once: each vector
/// serves each of its class's five machines with probability 0.56 and half the coefficients
/// sit at ±C, as in the 16 233-vector model trained on four UCI DB1 subjects.
fn reference_size_model() -> SvmModel {
    let (classes, dim, per_class, c) = (6, 42, 2_705, 8.0);
    let mut rng = Rng::new(2024);
    let count = classes * per_class;
    let support_vectors = (0..count * dim).map(|_| 1.5 * rng.normal()).collect();
    let class_of = |s: usize| s / per_class;
    let machines = (0..classes)
        .flat_map(|a| (a + 1..classes).map(move |b| (a, b)))
        .map(|(a, b)| {
            let (mut sv, mut coef) = (Vec::new(), Vec::new());
            for s in (0..count).filter(|&s| class_of(s) == a || class_of(s) == b) {
                if rng.uniform() < 0.56 {
                    let sign = if class_of(s) == a { 1.0 } else { -1.0 };
                    let alpha = if rng.uniform() < 0.5 {
                        c
                    } else {
                        c * rng.uniform()
                    };
                    sv.push(s as u32);
                    coef.push(sign * alpha);
                }
            }
            PairMachine {
                pos: a,
                neg: b,
                sv,
                coef,
                rho: rng.normal(),
            }
        })
        .collect();
    SvmModel {
        gamma: 2f64.powi(-5),
        c,
        classes,
        dim,
        support_vectors,
        machines,
    }
}

fn bench_reference_size(c: &mut Criterion) {
    let model = reference_size_model();
    let mut rng = Rng::new(7);
    let inputs: Vec<Vec<f64>> = (0..64)
        .map(|_| (0..model.dim).map(|_| 1.5 * rng.normal()).collect())
        .collect();
    for isa in Isa::available() {
        let mut compiled = model.compile_for(isa);
        let mut next = 0;
        c.bench_function(
            &format!(
                "predict svm, reference size ({} SVs, dim {}), {}",
                model.support_count(),
                model.dim,
                isa.name()
            ),
            |b| {
                b.iter(|| {
                    next = (next + 1) % inputs.len();
                    black_box(compiled.predict(black_box(&inputs[next])))
                })
            },
        );
    }
}

criterion_group!(benches, bench, bench_reference_size);
criterion_main!(benches);
