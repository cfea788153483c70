//! EDF+ and BDF+ recordings: values against pyedflib's reading of the same files, trials
//! from annotations, the CLI reading them, and malformed files refused with their place
//! (fixtures by tests/fixtures/gen_edf.py).

use crate::common;
use common::{floats, io_config};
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

/// The files tests/fixtures/gen_edf_labs.py writes as other software does, and what pyedflib
/// (or, for EDF+D, EDFlib's formula) reads from them.
fn labs(name: &str) -> (std::path::PathBuf, Value) {
    let text = std::fs::read_to_string("tests/fixtures/edf/labs/expected.json").unwrap();
    let doc: Value = serde_json::from_str(&text).unwrap();
    (
        Path::new("tests/fixtures/edf/labs").join(name),
        doc[name].clone(),
    )
}

/// A dataset's samples per channel, trials back to back.
fn channel(d: &Dataset, c: usize) -> Vec<f64> {
    d.trials
        .iter()
        .flat_map(|t| t.samples.column(c).to_vec())
        .collect()
}

fn same(got: &[f64], want: &[f64], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}");
    for (g, w) in got.iter().zip(want) {
        assert!(
            (g - w).abs() <= 1e-9 * w.abs().max(1.0),
            "{what}: {g} vs {w}"
        );
    }
}

fn spans(d: &Dataset) -> Vec<(String, usize)> {
    d.trials
        .iter()
        .map(|t| (t.label.clone(), t.samples.nrows()))
        .collect()
}

#[test]
fn a_marker_at_the_end_of_the_recording_is_read_as_a_marker() {
    let (p, want) = labs("end_marker.edf");
    let d = Dataset::load(&p, None).unwrap();
    assert_eq!(d.channel_labels, ["EMG1", "EMG2"]);
    assert_eq!(d.channel_units, ["uV", "uV"]);
    // REC START lasts to `power`; REC STOP at 6 s of 6 s spans nothing and is no class.
    let s: Vec<(String, usize)> = spans(&d);
    let want_spans = [("REC START", 500), ("power", 750), ("pinch", 750)];
    assert_eq!(s, want_spans.map(|(l, n)| (l.to_string(), n)));
    assert_eq!(d.classes, ["REC START", "power", "pinch"]);
    // The first 20 samples (REC START's trial) match pyedflib.
    same(&channel(&d, 1)[..20], &floats(&want["first"][1]), "EMG2");
}

#[test]
fn a_file_whose_annotations_span_nothing_is_an_unlabelled_recording() {
    // Its one annotation, `REC STOP`, is at the very end (2 s of 2 s).
    let (p, want) = labs("stop_only.edf");
    let d = Dataset::load(&p, None).unwrap();
    assert_eq!(spans(&d), [(String::new(), 1000)]);
    let v = channel(&d, 0);
    same(&v[..20], &floats(&want["first"][0]), "first");
    same(&v[v.len() - 20..], &floats(&want["last"][0]), "last");
}

#[test]
fn a_biosemi_bdf_gives_trials_from_its_status_codes_and_values_as_pyedflib() {
    let (p, want) = labs("biosemi.bdf");
    let plain = Dataset::load(&p, None).unwrap();
    // The Status channel is events, never a channel.
    assert_eq!(plain.channels, 2);
    assert_eq!(plain.channel_labels, ["EXG1", "EXG2"]);
    // Held codes 1, 2, 1 (the system-status bits 16 and 20 masked off).
    assert_eq!(
        spans(&plain),
        [("1".to_string(), 750), ("2".into(), 750), ("1".into(), 750)]
    );
    let io = io_config("[io]\nclass_names = { 1 = \"power\", 2 = \"pinch\" }");
    let d = Dataset::load_all(std::slice::from_ref(&p), None, &io).unwrap();
    assert_eq!(d.classes, ["power", "pinch"]);
    assert_eq!(
        d.trials.iter().map(|t| t.trial).collect::<Vec<_>>(),
        [0, 0, 1]
    );
    // Code 1's first trial starts at 1 s (sample 500): pyedflib's last 20 samples are the
    // end of the file, outside every trial, so compare the whole-file reading instead.
    let io_all = io_config("[io]\ntrigger_mask = 0");
    let whole = Dataset::load_all(&[p], None, &io_all).unwrap();
    assert_eq!(
        spans(&whole),
        [(String::new(), 4000)],
        "mask 0: no codes, unlabelled"
    );
    for c in 0..2 {
        let v = channel(&whole, c);
        same(&v[..20], &floats(&want["first"][c]), "first");
        same(&v[v.len() - 20..], &floats(&want["last"][c]), "last");
    }
}

#[test]
fn edf_plus_d_reads_as_continuous_when_contiguous_and_splits_at_gaps() {
    // Records at 0, 1, 2, 3 s (contiguous) and at 0, 1, 2, 6, 7 s (a 3 s gap): power at
    // 1.2 s for 0.5 s; pinch a marker at 0.1 s into the last record, to the end.
    for name in ["contiguous_d.edf", "gapped_d.edf"] {
        let (p, want) = labs(name);
        let d = Dataset::load(&p, None).unwrap();
        assert_eq!(
            spans(&d),
            [("power".to_string(), 250), ("pinch".into(), 450)],
            "{name}"
        );
        // The pinch trial ends the file: its last samples are EDFlib's values.
        let pinch = d.trials[1].samples.column(0).to_vec();
        same(&pinch[pinch.len() - 20..], &floats(&want["last"][0]), name);
    }
    // Unlabelled, the gapped file is two segments (3 and 2 s), the contiguous one a single one.
    let dir = tempfile::tempdir().unwrap();
    let (g, _) = labs("gapped_d.edf");
    let mut bytes = std::fs::read(&g).unwrap();
    // Blank every annotation text after the time-keeping TALs (`+0\x14\x14\0` …).
    let header = 256 * 3;
    let record = 500 * 2 + 30 * 2;
    for r in 0..5 {
        let at = header + r * record + 1000;
        let tal_end = bytes[at..at + 60].iter().position(|&b| b == 0).unwrap() + 1;
        bytes[at + tal_end..at + 60].fill(0);
    }
    let unlabelled = dir.path().join("gapped.edf");
    std::fs::write(&unlabelled, &bytes).unwrap();
    let d = Dataset::load(&unlabelled, None).unwrap();
    assert_eq!(spans(&d), [(String::new(), 1500), (String::new(), 1000)]);
}

#[test]
fn channel_selection_rescues_mixed_rate_and_flat_channel_files() {
    for name in ["mixed_rate.edf", "flat_ecg.edf"] {
        let (p, want) = labs(name);
        let e = Dataset::load(&p, None).unwrap_err().to_string();
        assert!(e.contains("[io] channels"), "{name}: {e}");
        let chosen = if name == "mixed_rate.edf" {
            "[io]\nchannels = [\"EMG1\", 2]"
        } else {
            "[io]\nchannels = [1]"
        };
        let d = Dataset::load_all(&[p], None, &io_config(chosen)).unwrap();
        let labels: Vec<String> = serde_json::from_value(want["labels"].clone()).unwrap();
        assert_eq!(d.channel_labels, labels, "{name}");
        assert_eq!(d.classes, ["power", "pinch"], "{name}");
        assert_eq!(
            spans(&d),
            [("power".to_string(), 500), ("pinch".into(), 500)]
        );
    }
}

#[test]
fn a_plain_edf_is_an_unlabelled_recording_and_an_annotations_only_file_is_refused() {
    let (p, want) = labs("plain.edf");
    let d = Dataset::load(&p, None).unwrap();
    assert_eq!(spans(&d), [(String::new(), 2000)]);
    for c in 0..2 {
        let v = channel(&d, c);
        same(&v[..20], &floats(&want["first"][c]), "first");
        same(&v[v.len() - 20..], &floats(&want["last"][c]), "last");
    }
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("plain.svg");
    let plot = Command::new(BIN)
        .args(["plot", "--data"])
        .arg(&p)
        .arg("--out")
        .arg(&svg)
        .output()
        .unwrap();
    assert!(
        plot.status.success(),
        "{}",
        String::from_utf8_lossy(&plot.stderr)
    );
    let train = Command::new(BIN)
        .args(["train", "--data"])
        .arg(&p)
        .arg("--out")
        .arg(dir.path().join("m.json"))
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&train.stderr);
    assert_eq!(train.status.code(), Some(1), "{e}");
    assert!(e.contains("unlabelled") && e.contains("annotations"), "{e}");
    let (only, _) = labs("annotations_only.edf");
    let o = Command::new(BIN)
        .args(["features", "--data"])
        .arg(&only)
        .args(["--out", "-"])
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("no signals besides annotations"), "{e}");
}

#[test]
fn damaged_lab_files_give_errors_not_panics() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("damaged.bdf");
    for name in [
        "biosemi.bdf",
        "gapped_d.edf",
        "end_marker.edf",
        "mixed_rate.edf",
    ] {
        let (src, _) = labs(name);
        let good = std::fs::read(src).unwrap();
        let p = p.with_extension(if name.ends_with("bdf") { "bdf" } else { "edf" });
        // Every byte position a step apart, overwritten with bytes that break fields and
        // TALs; and cuts at many lengths. Each read returns, Ok or Err.
        for (k, at) in (0..good.len()).step_by(37).enumerate() {
            let mut b = good.clone();
            b[at] = [0x00, 0x14, 0x15, b'-', b'9', 0xFF, b'+'][k % 7];
            std::fs::write(&p, &b).unwrap();
            let _ = Dataset::load(&p, None);
        }
        for cut in (0..good.len()).step_by(97) {
            std::fs::write(&p, &good[..cut]).unwrap();
            assert!(Dataset::load(&p, None).is_err(), "{name} cut at {cut} read");
        }
    }
}
