//! The serial EMG source over a real pseudo-terminal pair: frames written by the test into
//! the master end are read by `myograsp stream --input serial:<slave>`; a cut frame and a
//! bad checksum are counted and reported, the two samples they cost are bridged, and the
//! stream carries on.

use std::io::Write;
use std::process::{Command, Stdio};
use std::time::Duration;

use myograsp::stream::frame::encode;

use crate::common;

const BIN: &str = env!("CARGO_BIN_EXE_myograsp");

#[test]
fn frames_over_a_pty_with_a_cut_frame_and_a_bad_checksum() {
    let dir = tempfile::tempdir().unwrap();
    let rows = common::simulated_rows(3);
    // 1000 good frames (8 windows), a cut frame, a corrupted one, then 500 more good ones.
    let mut bytes = Vec::new();
    for i in 0..1000u16 {
        encode(i, &rows[i as usize], &mut bytes);
    }
    let mut cut = Vec::new();
    encode(1000, &[0.1, 0.2], &mut cut);
    bytes.extend_from_slice(&cut[..6]);
    let mut bad = Vec::new();
    encode(1001, &[0.1, 0.2], &mut bad);
    let last = bad.len() - 1;
    bad[last] ^= 0x55;
    bytes.extend_from_slice(&bad);
    for i in 0..500u16 {
        encode(1002 + i, &rows[i as usize], &mut bytes);
    }
    let (code, err, s) = stream_bytes(dir.path(), &bytes);
    let f = &s["source"]["frames"];
    assert_eq!(f["frames"], 1500, "{s}");
    assert!(f["bad_checksum"].as_u64().unwrap() >= 1, "{f}");
    let q = &s["source"]["sequence"];
    assert_eq!(
        q["bridged"], 2,
        "frames 1000 and 1001 lost and bridged: {q}"
    );
    assert_eq!(q["lost"], 0, "{q}");
    // The two lost samples are interpolated, so the stream runs on in one segment:
    // 1 502 samples → 12 windows; the ninth holds samples 1000-1001 and is flagged.
    assert_eq!(s["decisions"], 12, "{s}");
    assert_eq!(s["bridged_windows"], 1, "{s}");
    // An amplifier has no end of its own: the port closing is a lost link.
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("link lost"), "{err}");
}

/// Streams `bytes` into `myograsp stream --input serial:` on a pty (model `m.json` in
/// `dir`); returns the exit code, stderr and the summary (if written).
fn stream_bytes(dir: &std::path::Path, bytes: &[u8]) -> (Option<i32>, String, serde_json::Value) {
    let model = common::quick_model(dir);
    // A long source timeout: the link is pulled after a pause, and that, not a stall, must
    // end the stream.
    let cfg = dir.join("stream.toml");
    std::fs::write(&cfg, "[stream]\nsource_timeout_ms = 30000\n").unwrap();
    let (mut master, slave_name) = common::pty_pair();
    let summary = dir.join("s.json");
    let mut child = Command::new(BIN)
        .args(["stream", "--model"])
        .arg(&model)
        .arg("--input")
        .arg(format!("serial:{slave_name}"))
        .arg("--config")
        .arg(&cfg)
        .arg("--summary")
        .arg(&summary)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    for chunk in bytes.chunks(1000) {
        if master.write_all(chunk).is_err() {
            break; // the stream refused the device and hung up
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let _ = master.flush();
    // Once everything is read (a loaded machine included), the cable is pulled.
    std::thread::sleep(Duration::from_millis(1500));
    drop(master);
    let deadline = std::time::Instant::now() + Duration::from_secs(20);
    while child.try_wait().unwrap().is_none() {
        assert!(
            std::time::Instant::now() < deadline,
            "the stream did not end"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    let s = std::fs::read_to_string(&summary)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(serde_json::Value::Null);
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        s,
    )
}

#[test]
fn one_percent_frame_loss_costs_about_one_percent_of_the_decisions() {
    let dir = tempfile::tempdir().unwrap();
    // 20 000 frames (160 windows), one in 97 with a corrupt checksum.
    let rows = common::simulated_rows(2);
    let mut bytes = Vec::new();
    let mut corrupted = 0;
    for i in 0..20_000usize {
        let mut frame = Vec::new();
        encode(i as u16, &rows[i % rows.len()], &mut frame);
        if i % 97 == 50 {
            let last = frame.len() - 1;
            frame[last] ^= 0x5A;
            corrupted += 1;
        }
        bytes.extend_from_slice(&frame);
    }
    let (code, err, s) = stream_bytes(dir.path(), &bytes);
    assert_eq!(code, Some(1), "the port closing is a lost link: {err}");
    assert!(err.contains("link lost"), "{err}");
    let windows = 20_000 / 125;
    let decided = s["decisions"].as_u64().unwrap() - s["invalid_windows"].as_u64().unwrap();
    assert!(
        decided as f64 >= 0.95 * windows as f64,
        "{decided} of {windows} windows decided: {s}"
    );
    eprintln!("1 % frame loss: {decided} of {windows} windows decided");
    assert_eq!(s["source"]["sequence"]["bridged"], corrupted, "{s}");
    assert_eq!(s["source"]["sequence"]["lost"], 0, "{s}");
}

#[test]
fn frames_of_another_channel_count_stop_the_stream_naming_both() {
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = Vec::new();
    for i in 0..2000u16 {
        encode(i, &[1.0, 2.0, 3.0], &mut bytes);
    }
    let (code, err, s) = stream_bytes(dir.path(), &bytes);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("frames of 3 channels") && err.contains("2 are expected"),
        "{err}"
    );
    assert_eq!(s["safe_state"], serde_json::Value::Null, "no hand: {s}");
    assert!(
        s["ended"].as_str().unwrap_or("").starts_with("failed"),
        "{s}"
    );
}
