//! Faults in the stream's input and stages, each a test of a guarantee:
//! - a burst of NaN samples and a clipped burst on a live input: exactly the windows that
//!   hold them are rejected (flagged `non-finite` / `clipped`), the stream goes on and ends
//!   normally, and no decision is lost or reordered;
//! - a recording cut mid-line: the stream stops with the place named and a non-zero exit,
//!   and every decision before the cut is written, in order;
//! - a stage that panics: the pipeline shuts down, the error names the stage, the exit is
//!   non-zero, the decisions before it are written, and the hand is told to stop.

use crate::common;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use myograsp::emgsim::{simulate, SimConfig};

const BIN: &str = env!("CARGO_BIN_EXE_myograsp");
const LEN: u64 = 125; // 250 ms at 500 Hz

fn model(dir: &Path) -> PathBuf {
    common::quick_model(dir)
}

/// A simulated session in the CSV format: metadata and header lines, then one line per
/// sample (`trial,label,ch1,ch2`).
fn session() -> (Vec<String>, Vec<String>) {
    let data = simulate(&SimConfig {
        trials_per_class: 2,
        session_seed: 77,
        ..Default::default()
    })
    .unwrap();
    let names: Vec<String> = (1..=data.channels).map(|c| format!("ch{c}")).collect();
    let mut bytes = Vec::new();
    myograsp::io::csv_recording::write_recording(
        &mut bytes,
        data.fs,
        "sim01",
        &names,
        &data.trials,
    )
    .unwrap();
    let text = String::from_utf8(bytes).unwrap();
    let lines: Vec<String> = text.lines().map(String::from).collect();
    let first = lines
        .iter()
        .position(|l| l.starts_with(|c: char| c.is_ascii_digit() || c == '-'))
        .unwrap();
    (lines[..first].to_vec(), lines[first..].to_vec())
}

fn stream_stdin(model: &Path, dir: &Path, input: &str, env: &[(&str, &str)], hand: &str) -> Output {
    let mut c = Command::new(BIN);
    c.args(["stream", "--model"])
        .arg(model)
        .args(["--input", "-", "--hand", hand, "--decisions"])
        .arg(dir.join("d.jsonl"))
        .arg("--summary")
        .arg(dir.join("s.json"))
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    for (k, v) in env {
        c.env(k, v);
    }
    let mut child = c.spawn().unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let text = input.to_string();
    let w = std::thread::spawn(move || {
        let _ = stdin.write_all(text.as_bytes());
    });
    let out = child.wait_with_output().unwrap();
    w.join().unwrap();
    out
}

fn decisions(dir: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("d.jsonl"))
        .unwrap_or_default()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn assert_in_order(d: &[serde_json::Value]) {
    for (i, v) in d.iter().enumerate() {
        assert_eq!(
            v["seq"].as_u64(),
            Some(i as u64),
            "decision {i} out of order"
        );
    }
}

#[test]
fn nan_and_clipped_bursts_reject_exactly_their_windows_and_the_stream_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let m = model(dir.path());
    let (head, mut rows) = session();
    let nan = 2_000..2_010usize; // 20 ms of NaN on channel 1
    let clip = 6_000..6_012usize; // 24 ms stuck at full scale on channel 2
    for i in nan.clone() {
        let f: Vec<&str> = rows[i].split(',').collect();
        rows[i] = format!("{},{},nan,{}", f[0], f[1], f[3]);
    }
    for i in clip.clone() {
        let f: Vec<&str> = rows[i].split(',').collect();
        rows[i] = format!("{},{},{},9.5", f[0], f[1], f[2]);
    }
    let input = [head, rows.clone()].concat().join("\n") + "\n";
    let out = stream_stdin(&m, dir.path(), &input, &[], "none");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let d = decisions(dir.path());
    assert_in_order(&d);
    assert!(
        d.len() as u64 >= rows.len() as u64 / LEN - 12,
        "{} decisions",
        d.len()
    );
    let covers = |v: &serde_json::Value, r: &std::ops::Range<usize>| {
        let end = v["window_end_sample"].as_u64().unwrap();
        let start = end + 1 - LEN;
        start < r.end as u64 && end >= r.start as u64
    };
    let mut flagged = 0;
    for v in &d {
        let flaw = v.get("flaw").and_then(|f| f.as_str());
        let want = if covers(v, &nan) {
            Some("non-finite")
        } else if covers(v, &clip) {
            Some("clipped")
        } else {
            None
        };
        assert_eq!(flaw, want, "window ending at {}", v["window_end_sample"]);
        if want.is_some() {
            assert_eq!(v["smoothing"], "invalid");
            flagged += 1;
        }
    }
    assert!(flagged >= 2, "the bursts fell in no window");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("s.json")).unwrap()).unwrap();
    assert_eq!(s["invalid_windows"].as_u64(), Some(flagged));
}

#[test]
fn a_recording_cut_mid_line_stops_with_the_place_named_and_the_decisions_so_far() {
    let dir = tempfile::tempdir().unwrap();
    let m = model(dir.path());
    let (head, rows) = session();
    let cut_at = rows.len() * 3 / 5;
    let mut input = [head.clone(), rows[..cut_at].to_vec()].concat().join("\n") + "\n";
    input.push_str(&rows[cut_at][..4]); // half a line, no line end
    let out = stream_stdin(&m, dir.path(), &input, &[], "none");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    let line = head.len() + cut_at + 1;
    assert!(
        err.contains("<stdin>") && err.contains(&format!("line {line}")),
        "{err}"
    );
    let d = decisions(dir.path());
    assert_in_order(&d);
    // Every window that ended before the cut was decided and written.
    let complete = (cut_at as u64 / LEN).saturating_sub(12);
    assert!(
        d.len() as u64 >= complete,
        "{} decisions, at least {complete} expected",
        d.len()
    );
    assert!(d
        .iter()
        .all(|v| v["window_end_sample"].as_u64().unwrap() < cut_at as u64));
}

#[test]
fn a_stage_that_panics_shuts_the_pipeline_down_and_stops_the_hand() {
    let dir = tempfile::tempdir().unwrap();
    let m = model(dir.path());
    let (head, rows) = session();
    let input = [head, rows].concat().join("\n") + "\n";
    let log = dir.path().join("hand.log");
    let hand = format!("file:{}", log.display());
    let out = stream_stdin(
        &m,
        dir.path(),
        &input,
        &[("MYOGRASP_INJECT_PANIC", "features:40")],
        &hand,
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("features") && err.contains("panicked"),
        "{err}"
    );
    let d = decisions(dir.path());
    assert_in_order(&d);
    assert_eq!(d.len(), 40, "the decisions before the fault are written");
    let cmds = std::fs::read_to_string(&log).unwrap();
    let lines: Vec<&str> = cmds.lines().collect();
    assert_eq!(lines.len(), 41, "40 decisions, then the stop");
    assert_eq!(lines[40], ">>HCOF");
}
