//! EDF+ and BDF+ recordings: values against pyedflib's reading of the same files, trials
//! from annotations, the CLI reading them, and malformed files refused with their place
//! (fixtures by tests/fixtures/gen_edf.py).

use crate::common;
use common::floats;
use std::path::Path;
use std::process::Command;

use myograsp::io::Dataset;
use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_myograsp");

fn expected() -> Value {
    let text = std::fs::read_to_string("tests/fixtures/edf/expected.json").unwrap();
    serde_json::from_str(&text).unwrap()
}

#[test]
fn edf_and_bdf_values_and_trials_match_pyedflib() {
    let doc = expected();
    for kind in ["edf", "bdf"] {
        let want = &doc[kind];
        let path = format!("tests/fixtures/edf/session.{kind}");
        let d = Dataset::load(Path::new(&path), None).unwrap();
        assert_eq!(d.fs, want["fs"].as_f64().unwrap(), "{kind}");
        assert_eq!(d.channels, 2);
        assert_eq!(d.classes, ["cyl", "tip"]);
        // Annotations: cyl 1 s + 2 s, tip 4 s + 2 s, then markers cyl at 7 s (to 9.5 s) and
        // tip at 9.5 s (to the end, 12 s).
        let spans: Vec<(&str, usize, usize)> = d
            .trials
            .iter()
            .map(|t| (t.label.as_str(), t.trial, t.samples.nrows()))
            .collect();
        assert_eq!(
            spans,
            [
                ("cyl", 0, 1000),
                ("tip", 0, 1000),
                ("cyl", 1, 1250),
                ("tip", 1, 1250)
            ],
            "{kind}"
        );
        assert!(d.trials.iter().all(|t| t.subject == "session"));
        // pyedflib's values at samples 4000..4010 (8 s): inside the cyl marker trial, which
        // starts at 7 s (sample 3500), so its rows 500..510.
        let first = &d.trials[2];
        for c in 0..2 {
            let got: Vec<f64> = first
                .samples
                .column(c)
                .iter()
                .skip(500)
                .take(10)
                .copied()
                .collect();
            let w = floats(&want["at_4000"][c]);
            for (g, w) in got.iter().zip(&w) {
                assert!(
                    (g - w).abs() <= 1e-12 * w.abs().max(1.0),
                    "{kind} ch{c}: {g} vs {w}"
                );
            }
        }
        let anns: Vec<String> = want["annotations"]
            .as_array()
            .unwrap()
            .iter()
            .map(|a| a[2].as_str().unwrap().to_string())
            .collect();
        assert_eq!(anns, ["cyl", "tip", "cyl", "tip"]);
    }
}

#[test]
fn the_cli_extracts_features_from_an_edf_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("f.csv");
    let o = Command::new(BIN)
        .args([
            "features",
            "--data",
            "tests/fixtures/edf/session.edf",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).unwrap();
    // 250 ms windows: 1000-sample trials give 8, 1250-sample ones 10.
    assert_eq!(text.lines().count() - 1, 8 + 8 + 10 + 10);
}

#[test]
fn malformed_edf_files_are_refused_with_their_place() {
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read("tests/fixtures/edf/session.edf").unwrap();
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("empty", Vec::new()),
        ("header only half", good[..128].to_vec()),
        ("cut in a record", good[..good.len() - 700].to_vec()),
        (
            "garbage",
            (0..4000u32).map(|i| (i * 131 % 251) as u8).collect(),
        ),
        ("bad signal count", {
            let mut b = good.clone();
            b[252..256].copy_from_slice(b"9999");
            b
        }),
        ("bad record duration", {
            let mut b = good.clone();
            b[244..252].copy_from_slice(b"0       ");
            b
        }),
        ("annotation bytes trashed", {
            let mut b = good.clone();
            let n = b.len();
            for x in &mut b[n - 100..] {
                *x = 0xC3;
            }
            b
        }),
    ];
    for (name, bytes) in cases {
        let p = dir.path().join("bad.edf");
        std::fs::write(&p, &bytes).unwrap();
        match Dataset::load(&p, None) {
            Ok(d) => panic!("{name}: read {} trials", d.trials.len()),
            Err(e) => {
                let msg = e.to_string();
                assert!(msg.contains("bad.edf"), "{name}: {msg}");
            }
        }
    }
    // The same through the CLI: exit code 1 and a message, no panic.
    let p = dir.path().join("cut.edf");
    std::fs::write(&p, &good[..good.len() - 700]).unwrap();
    let o = Command::new(BIN)
        .args(["features", "--data"])
        .arg(&p)
        .args(["--out", "-"])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}
