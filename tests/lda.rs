//! LDA against scikit-learn (tests/golden/gen_lda.py: the pooled Ledoit–Wolf or fixed
//! shrinkage covariance, and held-out posteriors), and on real UCI data: an accuracy floor,
//! the model file round trip, and corrupt LDA fields refused by name.

use crate::common;

use myograsp::config::Config;
use myograsp::model::classifier::BackEnd;
use myograsp::model::{ClassifierKind, Model};
use myograsp::train::lda::fit_lda;
use myograsp::train::{train, TrainOptions};
use ndarray::Array2;
use serde_json::Value;

fn matrix(v: &Value) -> Array2<f64> {
    let rows: Vec<Vec<f64>> = v.as_array().unwrap().iter().map(common::floats).collect();
    let (n, d) = (rows.len(), rows[0].len());
    Array2::from_shape_vec((n, d), rows.concat()).unwrap()
}

#[test]
fn lda_matches_scikit_learn() {
    let golden: Value = serde_json::from_str(include_str!("golden/lda.json")).unwrap();
    for (i, case) in golden["cases"].as_array().unwrap().iter().enumerate() {
        let x = matrix(&case["x"]);
        let y: Vec<usize> = case["y"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap() as usize)
            .collect();
        let classes = case["classes"].as_u64().unwrap() as usize;
        let shrinkage = case["shrinkage"].as_f64();
        let model = fit_lda(x.view(), &y, classes, shrinkage).unwrap();
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-3);
        let want_cov = matrix(&case["covariance"]);
        for (a, b) in model.covariance.iter().zip(want_cov.iter()) {
            assert!(rel(*a, *b) < 1e-9, "case {i}: covariance {a} vs {b}");
        }
        let want_means = matrix(&case["means"]);
        for (a, b) in model.means.iter().zip(want_means.iter()) {
            assert!(rel(*a, *b) < 1e-12, "case {i}: mean {a} vs {b}");
        }
        for (a, b) in model.priors.iter().zip(common::floats(&case["priors"])) {
            assert!((a - b).abs() < 1e-15, "case {i}: prior {a} vs {b}");
        }
        let mut lda = model.compile().unwrap();
        let test = matrix(&case["test"]);
        let proba = matrix(&case["proba"]);
        let predict = case["predict"].as_array().unwrap();
        for (r, row) in test.rows().into_iter().enumerate() {
            let class = lda.predict(row.as_slice().unwrap());
            assert_eq!(
                class as u64,
                predict[r].as_u64().unwrap(),
                "case {i} row {r}"
            );
            for (p, q) in lda.posteriors().iter().zip(proba.row(r)) {
                assert!((p - q).abs() < 1e-9, "case {i} row {r}: {p} vs {q}");
            }
        }
    }
}

#[test]
fn lda_on_a_uci_subject_meets_its_floor_and_round_trips() {
    let Some(data) = common::uci_subject("female_1") else {
        return;
    };
    let mut cfg = Config::default();
    cfg.classifier.kind = ClassifierKind::Lda;
    cfg.grid.eval_folds = 10;
    let model = train(&data, &cfg, &TrainOptions::default()).unwrap();
    let r = model.report.as_ref().unwrap();
    let acc = r.cv.metrics.accuracy_window;
    eprintln!(
        "female_1 LDA (paper features): 10-fold grouped CV {:.1} %",
        100.0 * acc
    );
    assert!(acc >= LDA_FLOOR, "{acc}");
    assert!(r.grid.is_none() && r.support_vectors == 0);
    assert!(model.training_windows.is_none(), "an LDA keeps no windows");
    let BackEnd::Lda(lda) = &model.classifier.back else {
        panic!("an LDA was asked for")
    };
    assert!(lda.shrinkage.iter().all(|s| (0.0..=1.0).contains(s)));

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("lda.json");
    model.save(&path).unwrap();
    let loaded = Model::load(&path).unwrap();
    assert_eq!(loaded, model);
    let text = std::fs::read_to_string(&path).unwrap();
    let v: Value = serde_json::from_str(&text).unwrap();

    // Corrupt fields are refused by name.
    let mut bad = v.clone();
    bad["classifier"]["lda"]["covariance"][0] = Value::from(-1.0);
    let e = Model::from_json(&bad.to_string(), &path)
        .unwrap_err()
        .to_string();
    assert!(e.contains("LDA") && e.contains("lda.json"), "{e}");
    let mut neither = v.clone();
    neither["classifier"].as_object_mut().unwrap().remove("lda");
    let e = Model::from_json(&neither.to_string(), &path)
        .unwrap_err()
        .to_string();
    assert!(e.contains("neither `svm` nor `lda`"), "{e}");
    let mut mismatch = v;
    mismatch["classifier_settings"]["kind"] = Value::from("svm");
    let e = Model::from_json(&mismatch.to_string(), &path)
        .unwrap_err()
        .to_string();
    assert!(e.contains("settings say svm"), "{e}");
}

/// female_1's 10-fold grouped CV with LDA on the paper's features: 56.2 % measured
/// 2026-12-22 (the SVM with the default search: 59.7 %), less a margin.
const LDA_FLOOR: f64 = 0.53;

/// LibEMG's groups through the same path, with an LDA: female_1's 10-fold grouped CV
/// (measured 2026-12-22: LS4 76.7 %, LS9 80.0 %, TDPSD 77.6 %; the floors leave 3 points).
#[test]
fn lda_trains_on_libemg_feature_groups() {
    let Some(data) = common::uci_subject("female_1") else {
        return;
    };
    for (group, floor) in [("LS4", 0.737), ("LS9", 0.77), ("TDPSD", 0.746)] {
        let mut cfg = Config::default();
        cfg.classifier.kind = ClassifierKind::Lda;
        cfg.features.set = myograsp::features::FeatureSet::Libemg;
        cfg.features.group = Some(group.into());
        cfg.model.reduction = myograsp::model::pca::ReductionKind::None;
        cfg.grid.eval_folds = 10;
        let model = train(&data, &cfg, &TrainOptions::default()).unwrap();
        let acc = model.report.as_ref().unwrap().cv.metrics.accuracy_window;
        eprintln!(
            "female_1 LDA, LibEMG {group}: 10-fold grouped CV {:.1} %",
            100.0 * acc
        );
        assert!(acc >= floor, "{group}: {acc}");
        assert!(matches!(model.classifier.back, BackEnd::Lda(_)));
    }
}
