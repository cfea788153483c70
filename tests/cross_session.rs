//! Cross-session use on real multi-day recordings (`../shared/datasets`): one wearer of each
//! set, the README's commands, figures asserted against floors a little under what the full
//! protocol measures (docs/cross-session.md).

use crate::common;

use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_myograsp");
const UNIBO: &str = "../shared/datasets/unibo-inail";
const MYO: &str = "../shared/datasets/myo-armband";

fn myograsp(args: &[&str]) -> String {
    let out = Command::new(BIN).args(args).output().unwrap();
    assert!(
        out.status.success(),
        "myograsp {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn report(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn unibo(day: u32) -> String {
    format!("{UNIBO}/user_4_day_{day}_posture_1.mat")
}

/// Trains user 4 on day 1 with the envelope configuration.
fn unibo_model(dir: &Path) -> PathBuf {
    let model = dir.join("u4.json");
    let out = myograsp(&[
        "train",
        "--data",
        &unibo(1),
        "--config",
        "docs/configs/envelope.toml",
        "--out",
        s(&model),
    ]);
    assert!(out.contains("user_4: "), "one subject named as such: {out}");
    model
}

fn eval(model: &Path, data: &str, adapt: &str, out: &Path) -> serde_json::Value {
    let stdout = myograsp(&[
        "eval",
        "--model",
        s(model),
        "--data",
        data,
        "--calibration",
        "model",
        "--adapt",
        adapt,
        "--report",
        s(out),
    ]);
    assert!(
        stdout.contains("calibration of user_4: model") || data.contains("myo"),
        "{stdout}"
    );
    report(out)
}

/// The window accuracy that [`eval`] reports.
fn accuracy(model: &Path, data: &str, adapt: &str, out: &Path) -> f64 {
    eval(model, data, adapt, out)["accuracy_window"]
        .as_f64()
        .unwrap()
}

#[test]
fn unibo_day1_to_day2_with_each_adaptation() {
    if !common::real_data(UNIBO) {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let model = unibo_model(dir.path());
    let r = dir.path().join("r.json");
    // The continuous layout: runs of relabel × gestureCounter are trials, class 1 is rest.
    let none = eval(&model, &unibo(2), "none", &r);
    assert_eq!(none["adaptation"]["kind"], "none");
    assert_eq!(none["adaptation"]["labelled_windows"], 0);
    let acc_none = none["accuracy_window"].as_f64().unwrap();
    assert!(acc_none > 0.70, "none: {acc_none}");
    assert_eq!(
        none["scored_windows"].as_u64().unwrap(),
        none["scores"]["windows"].as_u64().unwrap()
    );
    let aer = none["metrics"]["aer"].as_f64().unwrap();
    assert!(aer > 0.0 && aer < 1.0, "rest class 1 found: AER {aer}");
    assert!(none["metrics"]["ins"].as_f64().unwrap() >= 0.0);
    assert_eq!(none["metrics"]["f1"].as_array().unwrap().len(), 6);
    // Rejecting the least confident 10 % removes a share of the errors.
    let curve = none["rejection_curve"].as_array().unwrap();
    let (e0, e10) = (
        curve[0]["error_accepted"].as_f64().unwrap(),
        curve[2]["error_accepted"].as_f64().unwrap(),
    );
    assert!(e10 < 0.9 * e0, "error {e0} → {e10} at 10 % rejection");

    let unsup = eval(&model, &unibo(2), "unsupervised", &r);
    assert_eq!(unsup["adaptation"]["kind"], "unsupervised");
    assert!(unsup["accuracy_window"].as_f64().unwrap() > 0.65);

    let lab = eval(&model, &unibo(2), "labelled:1", &r);
    assert_eq!(lab["adaptation"]["kind"], "labelled");
    let labelled = lab["adaptation"]["labelled_windows"].as_u64().unwrap();
    assert!(labelled > 50, "one repetition of six classes: {labelled}");
    assert_eq!(
        lab["scored_windows"].as_u64().unwrap() + labelled,
        none["scored_windows"].as_u64().unwrap(),
        "the labelled windows are not scored"
    );
    let acc_lab = lab["accuracy_window"].as_f64().unwrap();
    assert!(
        acc_lab > 0.85 && acc_lab > acc_none + 0.05,
        "labelled:1 {acc_lab}, none {acc_none}"
    );
}

#[test]
fn adapt_writes_a_model_that_eval_and_stream_use() {
    if !common::real_data(UNIBO) {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let model = unibo_model(dir.path());
    let adapted = dir.path().join("u4_day3.json");
    let out = myograsp(&[
        "adapt",
        "--model",
        s(&model),
        "--data",
        &unibo(3),
        "--reps",
        "1",
        "--out",
        s(&adapted),
    ]);
    assert!(out.contains("labelled windows"), "{out}");
    let m = report(&adapted);
    assert_eq!(m["adaptation"]["kind"], "labelled");
    assert!(
        m["classifier"]["probability"]["a"]
            .as_array()
            .unwrap()
            .len()
            == 15
    );
    // The adapted model decides the rest of day 3 far better than the stored one.
    let r = dir.path().join("r.json");
    let before = accuracy(&model, &unibo(3), "none", &r);
    let after = accuracy(&adapted, &unibo(3), "none", &r);
    assert!(after > before + 0.05, "{before} → {after}");
    // It streams, with its confidence in every decision record.
    let decisions = dir.path().join("d.jsonl");
    let out = myograsp(&[
        "stream",
        "--model",
        s(&adapted),
        "--input",
        &unibo(3),
        "--speed",
        "max",
        "--adapt",
        "unsupervised",
        "--decisions",
        s(&decisions),
    ]);
    // The stream names the adaptation it runs, what it does after the refit, and the
    // adaptation the model carries.
    assert!(
        out.contains(
            "adaptation during this run: unsupervised (nothing after the labelled refit: an \
             SVM then decides as with `none`); the model was adapted to"
        ),
        "{out}"
    );
    let text = std::fs::read_to_string(&decisions).unwrap();
    let first: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
    let c = first["confidence"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&c), "{c}");
    // A live stream cannot calibrate on a recording it has not seen whole.
    let err = Command::new(BIN)
        .args([
            "stream",
            "--model",
            s(&adapted),
            "--input",
            "-",
            "--calibration",
            "session",
        ])
        .stdin(std::process::Stdio::null())
        .output()
        .unwrap();
    assert_eq!(err.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&err.stderr).contains("needs a file input"));
}

#[test]
fn two_days_train_one_model_of_one_wearer() {
    if !common::real_data(UNIBO) {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("u4_d12.json");
    myograsp(&[
        "train",
        "--data",
        &unibo(1),
        "--data",
        &unibo(2),
        "--config",
        "docs/configs/envelope.toml",
        "--out",
        s(&model),
    ]);
    let m = report(&model);
    assert_eq!(m["calibrations"].as_array().unwrap().len(), 1);
    assert_eq!(m["report"]["sources"].as_array().unwrap().len(), 2);
    // Evaluating on a training day says the figures are in-sample.
    let out = myograsp(&["eval", "--model", s(&model), "--data", &unibo(2)]);
    assert!(out.contains("in-sample"), "{out}");
}

/// A myo-armband wearer's model from `training0.csv` with `config`, in `dir`.
fn myo_model(dir: &Path, wearer: &str, config: &str) -> PathBuf {
    let model = dir.join("m.json");
    myograsp(&[
        "train",
        "--data",
        &format!("{MYO}/{wearer}/training0.csv"),
        "--config",
        config,
        "--out",
        s(&model),
    ]);
    model
}

#[test]
fn myo_armband_training0_to_test0_labelled() {
    if !common::real_data(MYO) {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let model = myo_model(dir.path(), "Male2", "docs/configs/recommended.toml");
    let r = dir.path().join("r.json");
    let test0 = format!("{MYO}/Male2/Test0.csv");
    let none = accuracy(&model, &test0, "none", &r);
    let lab = accuracy(&model, &test0, "labelled:1", &r);
    assert!(none > 0.9, "none {none}");
    assert!(lab > 0.96, "labelled:1 {lab}");
}

/// docs/configs/armband-lda.toml on the wearer it helps least without adaptation: each
/// level's figure on Test0 (measured 2026-12-22: none 94.3 %, unsupervised 98.9 %,
/// labelled:1 99.5 %, labelled:1+unsupervised 99.8 %) less a margin, the configured
/// adaptation weights in the model, and the whole model file under 16 KB.
#[test]
fn myo_armband_lda_adapts_on_a_hard_wearer() {
    if !common::real_data(MYO) {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let model = myo_model(dir.path(), "Male13", "docs/configs/armband-lda.toml");
    let size = std::fs::metadata(&model).unwrap().len();
    assert!(size < 16_384, "{size} bytes");
    // The configuration's adaptation weights are the model's.
    let m = report(&model);
    let lda = &m["classifier"]["lda"];
    assert_eq!(lda["em_prior_windows"], 20.0, "{lda}");
    assert_eq!(lda["labelled_mean_weight"], 0.6, "{lda}");
    let r = dir.path().join("r.json");
    let test0 = format!("{MYO}/Male13/Test0.csv");
    let acc = |adapt: &str| accuracy(&model, &test0, adapt, &r);
    let (none, unsupervised, labelled) = (acc("none"), acc("unsupervised"), acc("labelled:1"));
    let then = acc("labelled:1+unsupervised");
    eprintln!(
        "Male13 Test0, LDA: none {none}, unsupervised {unsupervised}, labelled:1 {labelled}, \
         labelled:1+unsupervised {then}"
    );
    assert!(none > 0.93, "none {none}");
    assert!(unsupervised > 0.97, "unsupervised {unsupervised}");
    assert!(labelled > 0.98, "labelled:1 {labelled}");
    assert!(then > 0.98, "labelled:1+unsupervised {then}");
}

/// Two training days of user 4, each mapped onto their pooled statistics (`per_session` in
/// docs/configs/envelope-lda.toml), against the same configuration without: day 3 without
/// adaptation, measured 2026-12-22 at 86.3 % against 81.6 % (shrinkage 0.3).
#[test]
fn per_session_mapping_of_two_training_days_helps_a_later_day() {
    if !common::real_data(UNIBO) {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let shipped = std::fs::read_to_string("docs/configs/envelope-lda.toml").unwrap();
    assert!(shipped.contains("per_session = true"), "{shipped}");
    let without = dir.path().join("without.toml");
    std::fs::write(
        &without,
        shipped.replace("per_session = true", "per_session = false"),
    )
    .unwrap();
    let day3 = |config: &str, name: &str| {
        let model = dir.path().join(name);
        myograsp(&[
            "train",
            "--data",
            &unibo(1),
            "--data",
            &unibo(2),
            "--config",
            config,
            "--out",
            s(&model),
        ]);
        let r = dir.path().join("r.json");
        accuracy(&model, &unibo(3), "none", &r)
    };
    let mapped = day3("docs/configs/envelope-lda.toml", "mapped.json");
    let pooled = day3(s(&without), "pooled.json");
    eprintln!("user 4, days 1-2 -> day 3: per session {mapped}, pooled {pooled}");
    assert!(
        mapped > 0.85 && mapped > pooled + 0.04,
        "{mapped} vs {pooled}"
    );
}
