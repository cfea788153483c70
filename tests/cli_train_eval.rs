//! `myograsp train` and `myograsp eval` end to end on a small generated recording, and the
//! errors a user meets with the wrong model or data.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_myograsp");

/// Two classes that differ in which channel is active; 8 trials each of 1 s at 500 Hz.
fn recording(dir: &Path, name: &str, channels: usize) -> PathBuf {
    let mut text = format!(
        "# fs_hz: 500\n# subject: s1\ntrial,label,{}\n",
        (1..=channels)
            .map(|c| format!("ch{c}"))
            .collect::<Vec<_>>()
            .join(",")
    );
    for trial in 0..8 {
        for (k, label) in ["flex", "ext"].iter().enumerate() {
            let mut act = vec![0.05; channels];
            act[k % channels] = 0.8;
            let seed = (trial * 2 + k) as u64;
            let x = myograsp::emgsim::burst(500.0, 500, &act, 0.01, 0.1, seed);
            for row in x.rows() {
                let vals: Vec<String> = row.iter().map(|v| format!("{v:.6}")).collect();
                text.push_str(&format!("{trial},{label},{}\n", vals.join(",")));
            }
        }
    }
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn run(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

fn os<S: AsRef<std::ffi::OsStr> + ?Sized>(s: &S) -> &std::ffi::OsStr {
    s.as_ref()
}

#[test]
fn train_then_eval_and_bad_models() {
    let dir = tempfile::tempdir().unwrap();
    let data = recording(dir.path(), "s1.csv", 2);
    let cfg = dir.path().join("cfg.toml");
    std::fs::write(
        &cfg,
        "[grid]\npreset = \"custom\"\nlog2_c = [0.0, 3.0]\nlog2_gamma = [-5.0, -3.0]\nfolds = 4\neval_folds = 4\n",
    )
    .unwrap();
    let model = dir.path().join("m.json");
    let report = dir.path().join("r.json");
    let svg = dir.path().join("c.svg");
    let out = run(&[
        os("train"),
        os("--data"),
        os(&data),
        os("--config"),
        os(&cfg),
        os("--out"),
        os(&model),
        os("--report"),
        os(&report),
        os("--plot"),
        os(&svg),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(r["classes"], serde_json::json!(["flex", "ext"]));
    for key in ["c", "gamma", "cv_accuracy"] {
        assert!(r["grid"]["best"][key].is_number(), "grid.best.{key}");
    }
    assert_eq!(r["grid"]["points"], 4);
    assert!(r["grid"]["seconds"].is_number());
    assert_eq!(r["cv"]["folds"], 4);
    assert!(
        r["cv"]["accuracy_window"].as_f64().unwrap() > 0.9,
        "{}",
        r["cv"]
    );
    assert!(r["cv"]["accuracy_trial_vote"].is_number());
    assert_eq!(r["cv"]["confusion"].as_array().unwrap().len(), 2);
    assert_eq!(r["cv"]["recall"].as_array().unwrap().len(), 2);
    assert_eq!(r["windows"], 16 * 4);
    let svg = std::fs::read_to_string(&svg).unwrap();
    assert!(
        svg.contains("% of") && svg.contains("windows right"),
        "{svg}"
    );

    // eval on the same recording: the model was trained on it, so it should be near perfect.
    let ev = dir.path().join("e.json");
    let preds = dir.path().join("p.csv");
    let out = run(&[
        os("eval"),
        os("--model"),
        os(&model),
        os("--data"),
        os(&data),
        os("--report"),
        os(&ev),
        os("--predictions"),
        os(&preds),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let e: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&ev).unwrap()).unwrap();
    assert!(e["accuracy_window"].as_f64().unwrap() > 0.95);
    assert_eq!(e["calibration"]["s1"], "model");
    assert_eq!(
        std::fs::read_to_string(&preds).unwrap().lines().count(),
        1 + 64
    );

    // Wrong channel count.
    let eight = recording(dir.path(), "s8.csv", 8);
    let out = run(&[
        os("eval"),
        os("--model"),
        os(&model),
        os("--data"),
        os(&eight),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("8 channels") && err.contains("for 2"), "{err}");

    // Truncated model file.
    let text = std::fs::read_to_string(&model).unwrap();
    let cut = dir.path().join("cut.json");
    std::fs::write(&cut, &text[..text.len() / 2]).unwrap();
    let out = run(&[os("eval"), os("--model"), os(&cut), os("--data"), os(&data)]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("cut.json") && err.contains("truncated"),
        "{err}"
    );

    // Unknown version.
    let v99 = dir.path().join("v99.json");
    let current = format!("\"version\":{}", myograsp::model::MODEL_VERSION);
    assert!(text.contains(&current));
    std::fs::write(&v99, text.replacen(&current, "\"version\":99", 1)).unwrap();
    let out = run(&[os("eval"), os("--model"), os(&v99), os("--data"), os(&data)]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("v99.json") && err.contains("unknown model version"),
        "{err}"
    );

    // A shape that does not fit: drop one scaler value.
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["classifier"]["preprocess"]["scaler"]["mean"]
        .as_array_mut()
        .unwrap()
        .pop();
    let bad = dir.path().join("shape.json");
    std::fs::write(&bad, v.to_string()).unwrap();
    let out = run(&[os("eval"), os("--model"), os(&bad), os("--data"), os(&data)]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("shape.json") && err.contains("scaler"),
        "{err}"
    );

    // Not a model at all.
    let out = run(&[
        os("eval"),
        os("--model"),
        os(&data),
        os("--data"),
        os(&data),
    ]);
    assert_eq!(out.status.code(), Some(1));
}

#[test]
fn outputs_in_a_missing_directory_are_refused_before_training() {
    let dir = tempfile::tempdir().unwrap();
    let data = recording(dir.path(), "s1.csv", 2);
    let missing = dir.path().join("no/such/dir/m.json");
    let out = run(&[
        os("train"),
        os("--data"),
        os(&data),
        os("--out"),
        os(&missing),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--out") && err.contains("does not exist"),
        "{err}"
    );
    // The check before the search says so; a failed save after it would name the OS error.
    assert!(!err.contains("No such file"), "{err}");
}

#[test]
fn a_closed_stdout_loses_the_summary_not_the_files() {
    // `myograsp train … | head -1`: the reader is gone before the summary is printed.
    let dir = tempfile::tempdir().unwrap();
    let data = recording(dir.path(), "s1.csv", 2);
    let cfg = dir.path().join("cfg.toml");
    std::fs::write(
        &cfg,
        "[grid]\npreset = \"custom\"\nlog2_c = [3.0]\nlog2_gamma = [-3.0]\nfolds = 4\neval_folds = 4\n",
    )
    .unwrap();
    let (model, report) = (dir.path().join("m.json"), dir.path().join("r.json"));
    let mut child = Command::new(BIN)
        .arg("train")
        .arg("--data")
        .arg(&data)
        .arg("--config")
        .arg(&cfg)
        .arg("--out")
        .arg(&model)
        .arg("--report")
        .arg(&report)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(model.exists() && report.exists());
}
