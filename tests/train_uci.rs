//! Training on the real UCI DB1 data: an accuracy floor against the independent
//! scikit-learn reference (tests/golden/reference_pipeline.py), reproducibility, and the
//! SMO solver against linfa-svm on one class pair.

use crate::common;

use std::path::Path;

use linfa::prelude::*;
use linfa_svm::Svm;
use myograsp::config::Config;
use myograsp::io::Dataset;
use myograsp::model::preprocess::Preprocessor;
use myograsp::model::svm::FitParams;
use myograsp::train::fit::fit_svm;
use myograsp::train::Prepared;
use myograsp::train::{train, GridConfig, GridPreset, TrainOptions};
use ndarray::Array1;
use serde_json::Value;

const DATA: &str = "../shared/datasets/uci-semg-db1";

fn reference(subject: &str) -> (f64, f64) {
    let text = std::fs::read_to_string("tests/golden/reference_cv.json").unwrap();
    let v: Value = serde_json::from_str(&text).unwrap();
    let s = &v["subjects"][subject];
    (
        s["accuracy_window"].as_f64().unwrap(),
        s["accuracy_trial_vote"].as_f64().unwrap(),
    )
}

fn single_point(log2_c: f64, log2_gamma: f64) -> Config {
    Config {
        grid: GridConfig {
            eval_folds: 10,
            ..GridConfig::point(log2_c, log2_gamma, 5)
        },
        ..Config::default()
    }
}

#[test]
fn female_1_meets_the_reference_floor_and_is_reproducible() {
    let Some(data) = common::uci_subject("female_1") else {
        return;
    };
    let cfg = single_point(3.0, -5.0); // the reference's C = 8, γ = 2^-5
    let model = train(&data, &cfg, &TrainOptions::default()).unwrap();
    let r = model.report.as_ref().unwrap();
    let (ref_window, ref_trial) = reference("female_1");
    let (window, trial) = (
        r.cv.metrics.accuracy_window,
        r.cv.metrics.accuracy_trial_vote,
    );
    eprintln!(
        "female_1: window {window:.4} (ref {ref_window:.4}), trial {trial:.4} (ref {ref_trial:.4})"
    );
    assert!(
        window >= ref_window - 0.03,
        "window accuracy {window} below reference {ref_window} − 3 points"
    );
    assert!(
        trial >= ref_trial - 0.03,
        "trial accuracy {trial} below reference {ref_trial} − 3 points"
    );
    assert_eq!(r.cv.folds, 10);
    assert_eq!(r.windows, 4320);
    assert_eq!(r.cv.metrics.confusion.iter().flatten().sum::<usize>(), 4320);

    // Same seed, same numbers; the saved file loads back to the same model.
    let again = train(&data, &cfg, &TrainOptions::default()).unwrap();
    let r2 = again.report.as_ref().unwrap();
    assert_eq!(r.cv.metrics, r2.cv.metrics);
    assert_eq!(model.classifier, again.classifier);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.json");
    model.save(&path).unwrap();
    let loaded = myograsp::model::Model::load(&path).unwrap();
    assert_eq!(loaded.classifier, model.classifier);
    let preds = loaded
        .classifier
        .compile()
        .predict_rows(Prepared::new(&data, &cfg).unwrap().table.values.view());
    let train_acc = preds
        .iter()
        .zip(Prepared::new(&data, &cfg).unwrap().y)
        .filter(|(p, y)| **p == *y)
        .count() as f64
        / preds.len() as f64;
    assert!(
        train_acc > window,
        "training accuracy {train_acc} should exceed CV accuracy {window}"
    );

    // The fast path (f32 support vectors, SIMD kernel row) decides every window as the
    // direct f64 formula does. A flip is only excusable at a vanishing margin.
    let prepared = Prepared::new(&data, &cfg).unwrap();
    let clf = &loaded.classifier;
    let mut reduced = vec![0.0; clf.preprocess.output_len()];
    let model_svm = clf.svm().unwrap();
    let mut svm = model_svm.compile();
    let (mut flips, mut smallest_margin, mut worst) = (0, f64::INFINITY, 0.0f64);
    for (row, &fast) in prepared.table.values.rows().into_iter().zip(&preds) {
        let mut x = row.to_vec();
        clf.preprocess.apply(&mut x, &mut reduced);
        let d = model_svm.decision_values(&reduced);
        svm.predict(&reduced);
        for (f, e) in svm.decisions().iter().zip(&d) {
            worst = worst.max((f - e).abs());
        }
        let margin = d.iter().fold(f64::INFINITY, |m, v| m.min(v.abs()));
        smallest_margin = smallest_margin.min(margin);
        if model_svm.vote(&d) != fast {
            assert!(
                margin < 1e-6,
                "fast path flipped a window with margin {margin}"
            );
            flips += 1;
        }
    }
    eprintln!(
        "fast vs direct: {flips} flips in 4320 windows, smallest margin {smallest_margin:e}, \
         largest decision-value difference {worst:e}"
    );
    // The f32 vectors and exp move a decision value by up to 2.4e-5 here (2.0e-5 of it from
    // the f32 vectors): a fortieth of the solver's own tolerance (eps = 1e-3), so a model
    // trained again could differ by more. A real defect in the fast path moves them by far
    // more than 1e-4.
    assert!(
        worst < 1e-4,
        "fast decision values differ by up to {worst:e}"
    );
    assert!(
        flips <= 1,
        "{flips} windows decided differently by the fast path"
    );
}

#[test]
fn a_small_grid_picks_its_best_point() {
    if !common::real_data(DATA) {
        return;
    }
    let data = Dataset::load(Path::new(DATA), None)
        .unwrap()
        .subject("male_2")
        .unwrap();
    let mut cfg = Config::default();
    cfg.grid.preset = GridPreset::Custom;
    cfg.grid.log2_c = vec![-3.0, 3.0];
    cfg.grid.log2_gamma = vec![-5.0, 3.0];
    cfg.grid.eval_folds = 5;
    let model = train(&data, &cfg, &TrainOptions::default()).unwrap();
    let g = model.report.as_ref().unwrap().grid.as_ref().unwrap();
    assert_eq!(g.points, 4);
    let top = g.table.iter().map(|p| p.cv_accuracy).fold(0.0, f64::max);
    assert_eq!(g.best.cv_accuracy, top);
    // γ = 2^3 on z-scored PCA features makes every window its own kernel bump: near chance.
    let wide = g
        .table
        .iter()
        .find(|p| p.log2_gamma == 3.0 && p.log2_c == 3.0)
        .unwrap();
    assert!(wide.cv_accuracy < 0.35, "{}", wide.cv_accuracy);
    assert_eq!((g.best.log2_c, g.best.log2_gamma), (3.0, -5.0));
}

#[test]
fn smo_agrees_with_linfa_svm_on_one_class_pair() {
    if !common::real_data(DATA) {
        return;
    }
    let data = Dataset::load(Path::new(DATA), None)
        .unwrap()
        .subject("female_3")
        .unwrap();
    let cfg = Config::default();
    let prep = Prepared::new(&data, &cfg).unwrap();
    // Classes 0 and 1 only.
    let rows: Vec<usize> = (0..prep.y.len()).filter(|&w| prep.y[w] < 2).collect();
    let x = prep.table.values.select(ndarray::Axis(0), &rows);
    let y: Vec<usize> = rows.iter().map(|&w| prep.y[w]).collect();
    let pre = Preprocessor::fit(x.view(), prep.matrix_rows, &cfg.model).unwrap();
    let z = pre.transform(x.view());
    let (c, gamma) = (8.0, 2f64.powi(-5));
    let ours = fit_svm(
        z.view(),
        &y,
        2,
        FitParams {
            c,
            gamma,
            eps: 1e-3,
        },
    )
    .unwrap();
    let targets = Array1::from_iter(y.iter().map(|&c| c == 0));
    let ds = linfa::Dataset::new(z.clone(), targets);
    let theirs = Svm::<f64, bool>::params()
        .pos_neg_weights(c, c)
        .gaussian_kernel(1.0 / gamma)
        .eps(1e-3)
        .fit(&ds)
        .unwrap();
    let m = &ours.machines[0];
    let kernel = |a: &[f64], b: &[f64]| (-gamma * myograsp::model::svm::sq_dist(a, b)).exp();
    let mut agree = 0;
    let mut worst: f64 = 0.0;
    for row in z.rows() {
        let xr = row.to_slice().unwrap();
        let d_ours: f64 =
            m.sv.iter()
                .zip(&m.coef)
                .map(|(&s, &cf)| {
                    cf * kernel(
                        xr,
                        &ours.support_vectors[s as usize * ours.dim..(s as usize + 1) * ours.dim],
                    )
                })
                .sum::<f64>()
                - m.rho;
        let d_theirs = theirs.weighted_sum(&row) - theirs.rho;
        worst = worst.max((d_ours - d_theirs).abs());
        if (d_ours > 0.0) == (d_theirs > 0.0) {
            agree += 1;
        }
    }
    let share = agree as f64 / z.nrows() as f64;
    eprintln!("sign agreement {share:.4}, worst |Δ decision| {worst:.3e}");
    assert!(share >= 0.995, "decisions agree on only {share}");
    assert!(worst < 0.05, "decision values differ by up to {worst}");
}
