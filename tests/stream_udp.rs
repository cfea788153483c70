//! `stream --decisions udp:<host>:<port>`: one JSON datagram per decision, in order, to a
//! listener on loopback (LibEMG's tools listen this way).

use crate::common;

use std::net::UdpSocket;
use std::process::Command;
use std::time::Duration;

#[test]
fn every_decision_arrives_as_one_datagram_in_order() {
    let dir = tempfile::tempdir().unwrap();
    let model = common::quick_model(dir.path());
    let session = dir.path().join("session.csv");
    let out = Command::new(env!("CARGO_BIN_EXE_myograsp"))
        .args(["simulate-emg", "--trials", "2", "--seed", "9", "--out"])
        .arg(&session)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let listener = UdpSocket::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    let summary = dir.path().join("s.json");
    // Real-time pace is too slow for a test; `max` with 4 windows in flight still leaves the
    // listener time to read, and loopback keeps datagram order.
    let child = Command::new(env!("CARGO_BIN_EXE_myograsp"))
        .args(["stream", "--speed", "max", "--model"])
        .arg(&model)
        .arg("--input")
        .arg(&session)
        .arg("--decisions")
        .arg(format!("udp:127.0.0.1:{port}"))
        .arg("--summary")
        .arg(&summary)
        .spawn()
        .unwrap();
    let mut seqs = Vec::new();
    let mut buf = [0u8; 4096];
    let mut child = child;
    listener
        .set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let deadline = std::time::Instant::now() + Duration::from_secs(120);
    // Read until the stream has exited and nothing more is queued.
    let status = loop {
        match listener.recv(&mut buf) {
            Ok(n) => {
                let v: serde_json::Value = serde_json::from_slice(&buf[..n]).unwrap();
                assert!(v["grasp"].is_string() && v["confidence"].is_number(), "{v}");
                seqs.push(v["seq"].as_u64().unwrap());
            }
            Err(_) => {
                if let Some(s) = child.try_wait().unwrap() {
                    break s;
                }
                assert!(
                    std::time::Instant::now() < deadline,
                    "the stream did not end"
                );
            }
        }
    };
    assert!(status.success());
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    let decisions = s["decisions"].as_u64().unwrap();
    assert!(decisions > 0);
    assert_eq!(
        seqs,
        (0..decisions).collect::<Vec<_>>(),
        "one datagram per decision, in order"
    );
}

#[test]
fn a_bad_udp_address_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let model = common::quick_model(dir.path());
    let out = Command::new(env!("CARGO_BIN_EXE_myograsp"))
        .args(["stream", "--input", "-", "--model"])
        .arg(&model)
        .args(["--decisions", "udp:no-such-host.invalid:x"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--decisions") && err.contains("udp:"), "{err}");
}
