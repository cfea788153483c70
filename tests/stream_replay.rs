//! The live pipeline against batch evaluation, and its sources.

use crate::common;

use std::collections::HashMap;
use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};

use myograsp::config::Config;
use myograsp::io::Dataset;
use myograsp::train::{train, GridConfig, TrainOptions};

const BIN: &str = env!("CARGO_BIN_EXE_myograsp");
const FEMALE_2: &str = "../shared/datasets/uci-semg-db1/female_2.mat";

fn quick_model(dir: &Path, data: &Dataset) -> std::path::PathBuf {
    model_with(dir, data, Config::default())
}

fn model_with(dir: &Path, data: &Dataset, cfg: Config) -> std::path::PathBuf {
    let cfg = Config {
        grid: GridConfig::point(3.0, -5.0, 2),
        ..cfg
    };
    let model = train(data, &cfg, &TrainOptions::default()).unwrap();
    let p = dir.join("m.json");
    model.save(&p).unwrap();
    p
}

/// An LDA on log-MAV, without reduction.
fn log_mav_lda() -> Config {
    let mut lda = Config::default();
    lda.features.set = myograsp::features::FeatureSet::LogMav;
    lda.model.reduction = myograsp::model::pca::ReductionKind::None;
    lda.classifier.kind = myograsp::model::ClassifierKind::Lda;
    lda
}

/// (label, trial, start sample) → (class, confidence to 6 decimals).
type Windows = HashMap<(String, usize, usize), (String, String)>;

/// Replays FEMALE_2 through `stream` and checks every decision against `eval`'s prediction
/// of the same window (class and confidence), both adapting by `adapt`; returns eval's
/// predictions.
fn replay_equals_eval(cfg: Config, adapt: &str) -> Windows {
    let dir = tempfile::tempdir().unwrap();
    let data = Dataset::load(Path::new(FEMALE_2), None).unwrap();
    let model = model_with(dir.path(), &data, cfg);
    stream_equals_eval(dir.path(), (&model, adapt), (&model, adapt))
}

/// `eval`'s prediction of every window of FEMALE_2 by `model` adapting by `adapt`.
fn eval_predictions(dir: &Path, model: &Path, adapt: &str) -> Windows {
    let preds = dir.join("p.csv");
    let st = Command::new(BIN)
        .args(["eval", "--model"])
        .arg(model)
        .args(["--data", FEMALE_2, "--adapt", adapt, "--predictions"])
        .arg(&preds)
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(st.success());
    let mut batch = Windows::new();
    for line in std::fs::read_to_string(&preds).unwrap().lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        batch.insert(
            (
                f[2].to_string(),
                f[1].parse::<usize>().unwrap(),
                f[3].parse::<usize>().unwrap(),
            ),
            (f[4].to_string(), f[5].to_string()),
        );
    }
    assert_eq!(batch.len(), 4320);
    batch
}

/// Replays FEMALE_2 through `stream` with `streamed` (model, adaptation) and checks every
/// decision against `eval`'s prediction of the same window with `evaluated`; returns
/// eval's predictions.
fn stream_equals_eval(dir: &Path, evaluated: (&Path, &str), streamed: (&Path, &str)) -> Windows {
    let batch = eval_predictions(dir, evaluated.0, evaluated.1);
    let (model, adapt) = streamed;
    let decisions = dir.join("d.jsonl");
    let summary = dir.join("s.json");
    let hand = dir.join("hand.log");
    let st = Command::new(BIN)
        .args(["stream", "--model"])
        .arg(model)
        .args(["--input", FEMALE_2, "--adapt", adapt, "--speed", "max"])
        .arg("--decisions")
        .arg(&decisions)
        .arg("--summary")
        .arg(&summary)
        .arg("--hand")
        .arg(format!("file:{}", hand.display()))
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(st.success());
    let mut n = 0;
    for (i, line) in std::fs::read_to_string(&decisions)
        .unwrap()
        .lines()
        .enumerate()
    {
        let d: serde_json::Value = serde_json::from_str(line).unwrap();
        assert_eq!(d["seq"], i, "decisions in order, none missing");
        let key = (
            d["label"].as_str().unwrap().to_string(),
            d["trial"].as_u64().unwrap() as usize,
            d["start_sample"].as_u64().unwrap() as usize,
        );
        let (class, confidence) = &batch[&key];
        assert_eq!(d["class"].as_str().unwrap(), class, "window {key:?}");
        assert_eq!(
            &format!("{:.6}", d["confidence"].as_f64().unwrap()),
            confidence,
            "window {key:?}"
        );
        assert_eq!(
            d["window_end_sample"].as_u64().unwrap() as usize,
            i / 24 * 3000 + key.2 + 124
        );
        n += 1;
    }
    assert_eq!(n, 4320);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(s["decisions"], 4320);
    for k in ["p50", "p99", "max"] {
        assert!(s["latency_us"][k].as_f64().unwrap() > 0.0);
    }
    assert_eq!(s["over_budget"], 0);
    assert!(s["realtime_factor"].as_f64().unwrap() > 1.0);
    let commands = std::fs::read_to_string(&hand).unwrap();
    let commands: Vec<&str> = commands.lines().collect();
    assert_eq!(
        commands.len(),
        4321,
        "a command per decision, then the safe state"
    );
    assert_eq!(commands[4320], ">>HCOF");
    batch
}

#[test]
fn replayed_decisions_equal_eval_predictions_window_for_window() {
    if !common::real_data(FEMALE_2) {
        return;
    }
    let raw = replay_equals_eval(Config::default(), "none");
    // With a band-pass and a mains notch: the stream filters each sample as it arrives,
    // eval filtered whole trials; both from zero state at each trial's first sample.
    let mut cfg = Config::default();
    cfg.signal.bandpass_hz = Some([20.0, 200.0]);
    cfg.signal.notch_hz = Some(50.0);
    let filtered = replay_equals_eval(cfg, "none");
    let moved = raw.iter().filter(|(k, v)| filtered[*k] != **v).count();
    assert!(
        moved > 2000,
        "filtering changed only {moved} of 4320 windows' decisions"
    );
    // Unsupervised adaptation learns from every window in order: the stream's segments and
    // eval's trials must see the same windows in the same order for the two to agree.
    let adapted = replay_equals_eval(Config::default(), "unsupervised");
    let moved = raw.iter().filter(|(k, v)| adapted[*k] != **v).count();
    assert!(moved > 0, "adaptation changed no window's confidence");
    // An LDA on log-MAV, whose class means also learn (EM) from every window in order.
    let lda = log_mav_lda();
    let lda_raw = replay_equals_eval(lda.clone(), "none");
    let lda_adapted = replay_equals_eval(lda, "unsupervised");
    let moved = lda_raw
        .iter()
        .filter(|(k, v)| lda_adapted[*k] != **v)
        .count();
    assert!(moved > 0, "LDA adaptation changed no window's confidence");
}

/// `eval --adapt labelled:1+unsupervised` is `myograsp adapt --reps 1` and then `stream
/// --adapt unsupervised`, window for window: an LDA whose refitted class means go on
/// learning (without the feature tracker) over the whole recording.
#[test]
fn a_labelled_refit_then_unsupervised_streams_as_eval_decides_it() {
    if !common::real_data(FEMALE_2) {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let data = Dataset::load(Path::new(FEMALE_2), None).unwrap();
    let model = model_with(dir.path(), &data, log_mav_lda());
    let adapted = dir.path().join("adapted.json");
    let st = Command::new(BIN)
        .args(["adapt", "--model"])
        .arg(&model)
        .args(["--data", FEMALE_2, "--reps", "1", "--out"])
        .arg(&adapted)
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(st.success());
    let load = |p: &Path| myograsp::model::Model::load(p).unwrap();
    assert!(load(&model).tracks_features_when_adapting());
    assert!(
        !load(&adapted).tracks_features_when_adapting(),
        "a refitted LDA learns its means alone"
    );
    let both = stream_equals_eval(
        dir.path(),
        (&model, "labelled:1+unsupervised"),
        (&adapted, "unsupervised"),
    );
    let refit_only = eval_predictions(dir.path(), &model, "labelled:1");
    let moved = both.iter().filter(|(k, v)| refit_only[*k] != **v).count();
    assert!(moved > 0, "adapting after the refit changed no window");
}

#[test]
fn csv_on_stdin_streams_and_a_wrong_subject_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let data = myograsp::emgsim::simulate(&myograsp::emgsim::SimConfig {
        trials_per_class: 4,
        ..Default::default()
    })
    .unwrap();
    let model = quick_model(dir.path(), &data);
    let mut csv = Vec::new();
    myograsp::io::write_recording(
        &mut csv,
        500.0,
        "sim01",
        &["ch1".into(), "ch2".into()],
        &data.trials[..6],
    )
    .unwrap();
    let mut child = Command::new(BIN)
        .args(["stream", "--model"])
        .arg(&model)
        .args(["--input", "-", "--summary"])
        .arg(dir.path().join("s.json"))
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(&csv).unwrap();
    assert!(child.wait().unwrap().success());
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("s.json")).unwrap()).unwrap();
    assert_eq!(s["decisions"], 6 * 8, "6 trials of 2 s → 8 windows each");
    // The summary says whose calibration the live input used and where it came from.
    let cal = s["calibration"].as_str().unwrap();
    assert!(cal.starts_with("sim01: model (`"), "{cal}");

    if !common::real_data(FEMALE_2) {
        return;
    }
    let out = Command::new(BIN)
        .args(["stream", "--model"])
        .arg(&model)
        .args(["--input", FEMALE_2, "--subject", "nobody"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    // The library names the setting; the command line names its flag.
    assert!(
        err.contains("config `--subject`") && err.contains("no calibration for `nobody`"),
        "{err}"
    );
}

/// After an SVM's labelled refit, `unsupervised` adds nothing: the refit fitted the
/// session's features, and tracking them onto its front end's statistics (those of one
/// repetition per class, not of a session) moved unibo-inail's day 1 → 2–8 from 90.0 % to
/// 69.3 %. The run says so.
#[test]
fn a_refitted_svm_decides_unsupervised_as_with_none() {
    if !common::real_data(FEMALE_2) {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let data = Dataset::load(Path::new(FEMALE_2), None).unwrap();
    let model = quick_model(dir.path(), &data);
    let refit = eval_predictions(dir.path(), &model, "labelled:1");
    let then = eval_predictions(dir.path(), &model, "labelled:1+unsupervised");
    assert_eq!(refit, then);
    let out = Command::new(BIN)
        .args(["eval", "--model"])
        .arg(&model)
        .args(["--data", FEMALE_2, "--adapt", "labelled:1+unsupervised"])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.contains("unsupervised: nothing after the labelled refit"),
        "{out}"
    );
}
