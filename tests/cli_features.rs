//! `myograsp features` end to end, as a user runs it.

use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_myograsp");

#[test]
fn features_of_one_uci_subject() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("f1.csv");
    let st = Command::new(BIN)
        .args([
            "features",
            "--data",
            "../shared/datasets/uci-semg-db1/female_1.mat",
            "--fs",
            "500",
            "--out",
        ])
        .arg(&out)
        .status()
        .unwrap();
    assert!(st.success());
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        &header[..5],
        &[
            "subject",
            "trial",
            "label",
            "start_sample",
            "sym4.ch1.energy"
        ]
    );
    assert_eq!(header.len(), 4 + 70);
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 180 * 24);
    assert!(rows[0].starts_with("female_1,0,"));
    let second: Vec<&str> = rows[1].split(',').collect();
    assert_eq!(second[3], "125");
}

#[test]
fn csv_recording_with_hudgins_features() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("s1.csv");
    let mut text = String::from("# fs_hz: 1000\n# subject: s1\ntrial,label,emg_a,emg_b,emg_c\n");
    for i in 0..1000 {
        let label = if i < 500 { "open" } else { "fist" };
        let v = (i as f64 * 0.37).sin();
        text.push_str(&format!("0,{label},{v},{},{}\n", -v, v * 0.5 + 0.1));
    }
    std::fs::write(&rec, text).unwrap();
    let cfg = dir.path().join("cfg.toml");
    std::fs::write(
        &cfg,
        "[features]\nset = \"hudgins\"\n[signal]\nwindow_ms = 200\nincrement_ms = 100\n",
    )
    .unwrap();
    let out = dir.path().join("f.csv");
    let st = Command::new(BIN)
        .args(["features", "--data"])
        .arg(&rec)
        .arg("--config")
        .arg(&cfg)
        .arg("--out")
        .arg(&out)
        .status()
        .unwrap();
    assert!(st.success());
    let text = std::fs::read_to_string(&out).unwrap();
    let header = text.lines().next().unwrap();
    assert!(
        header.ends_with("hudgins.ch3.ssc,hudgins.ch3.wl"),
        "{header}"
    );
    // 500 samples per trial, 200-sample windows every 100: starts 0, 100, 200, 300 → 4 each.
    assert_eq!(text.lines().count(), 1 + 8);
}

#[test]
fn bad_input_exits_nonzero_with_the_file_named() {
    let out = Command::new(BIN)
        .args([
            "features",
            "--data",
            "/nonexistent.mat",
            "--out",
            "/tmp/never.csv",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("error: /nonexistent.mat"), "{err}");
}
