//! `myograsp features` end to end, as a user runs it.

use crate::common;

use std::ffi::OsStr;
use std::path::Path;
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_myograsp");

/// `myograsp features --data <data> --config <cfg> --out <out>`, its output captured.
fn run_features(data: impl AsRef<OsStr>, cfg: &Path, out: impl AsRef<OsStr>) -> Output {
    Command::new(BIN)
        .args(["features", "--data"])
        .arg(data)
        .arg("--config")
        .arg(cfg)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

#[test]
fn features_of_one_uci_subject() {
    if !common::real_data("../shared/datasets/uci-semg-db1/female_1.mat") {
        return;
    }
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
    let st = run_features(&rec, &cfg, &out).status;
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

#[test]
fn libemg_features_by_name_and_group_from_the_configuration() {
    if !common::real_data("../shared/datasets/uci-semg-db1/female_1.mat") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("c.toml");
    std::fs::write(
        &cfg,
        "[features]\nset = \"libemg\"\nnames = [\"MAV\", \"WAMP\", \"M0\", \"AR\", \"DFTR\", \"mnf\"]\n[features.libemg]\nWAMP_threshold = 0.01\nAR_order = 3\n",
    )
    .unwrap();
    let out = dir.path().join("f.csv");
    let uci = "../shared/datasets/uci-semg-db1/female_1.mat";
    let o = run_features(uci, &cfg, &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let features: Vec<&str> = header
        .iter()
        .copied()
        .filter(|h| h.starts_with("libemg."))
        .collect();
    assert_eq!(
        features,
        [
            "libemg.ch1.MAV",
            "libemg.ch2.MAV",
            "libemg.ch1.WAMP",
            "libemg.ch2.WAMP",
            "libemg.ch1.M0",
            "libemg.ch2.M0",
            "libemg.ch1.AR1",
            "libemg.ch1.AR2",
            "libemg.ch1.AR3",
            "libemg.ch2.AR1",
            "libemg.ch2.AR2",
            "libemg.ch2.AR3",
            // DFTR at 500 Hz: three bins below Nyquist, bin-major as LibEMG lays them out.
            "libemg.ch1.DFTR1",
            "libemg.ch2.DFTR1",
            "libemg.ch1.DFTR2",
            "libemg.ch2.DFTR2",
            "libemg.ch1.DFTR3",
            "libemg.ch2.DFTR3",
            "libemg.ch1.MNF",
            "libemg.ch2.MNF",
        ]
    );
    assert_eq!(text.lines().count() - 1, 4320);
    // A group, and the errors a user meets.
    for (body, want) in [
        ("[features]\nset = \"libemg\"\ngroup = \"TDPSD\"\n", None),
        (
            "[features]\nset = \"libemg\"\ngroup = \"NOPE\"\n",
            Some("not a group"),
        ),
        (
            "[features]\nset = \"libemg\"\nnames = [\"MAV\", \"XYZ\"]\n",
            Some("`XYZ` is not a LibEMG feature"),
        ),
        ("[features]\nset = \"libemg\"\n", Some("needs `names")),
        (
            "[features]\nset = \"libemg\"\nnames = [\"MDF\"]\n[features.libemg]\nMDF_fs = 1000\n",
            Some("MDF_fs"),
        ),
    ] {
        std::fs::write(&cfg, body).unwrap();
        let o = run_features(uci, &cfg, "-");
        let err = String::from_utf8_lossy(&o.stderr);
        match want {
            None => {
                assert!(o.status.success(), "{err}");
                let head = String::from_utf8_lossy(&o.stdout)
                    .lines()
                    .next()
                    .unwrap()
                    .to_string();
                assert!(
                    head.contains("libemg.ch2.WLF") && head.contains("libemg.ch1.M0"),
                    "{head}"
                );
            }
            Some(w) => assert!(!o.status.success() && err.contains(w), "{body}: {err}"),
        }
    }
}

#[test]
fn the_feature_list_names_every_set_and_parameter() {
    let o = Command::new(BIN).arg("feature-list").output().unwrap();
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    for want in [
        "TDPSD      set = \"libemg\"; group = \"TDPSD\"    M0, M2, M4, SPARSI, IRF, WLF",
        "paper      set = \"paper\"",
        "  WAMP       WAMP_threshold",
        "  MDF        rate: the recording's",
        "  RGAMMA     rate: the recording's",
    ] {
        assert!(text.contains(want), "no `{want}` in\n{text}");
    }
    assert_eq!(
        text.lines().filter(|l| l.starts_with("  ")).count(),
        14 + 60
    );
}
