//! The live stream driving a hand over a serial link, and the link's faults. Two
//! pseudo-terminal pairs joined by a relay thread stand for the cable: `myograsp hand`
//! serves one end, `myograsp stream --hand serial:` drives the other. The relay logs what
//! crosses it and can cut the cable; a fake hand on a single pty answers garbage or nothing.
//!
//! - every grasp change reaches the hand and is acknowledged, in order;
//! - the link vanishing mid-stream: the hand reports the loss and goes to its safe state,
//!   the stream stops with a clear message and a non-zero exit, and every decision before
//!   the failed command is in the decisions file, in order;
//! - a hand that answers garbage or nothing: the command is retried, then the stream gives
//!   up with the reason, after telling the hand to stop every finger;
//! - an amplifier (emulated on a third pty) unplugged, stalled, or the stream stopped by
//!   SIGINT/SIGTERM: the hand's last command is its safe state, soon after, and the
//!   decisions file and summary hold every decision.

use crate::common;

use std::io::{Read, Write};
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use myograsp::stream::frame::encode;
use serialport::{SerialPort, TTYPort};

const BIN: &str = env!("CARGO_BIN_EXE_myograsp");

/// A pty pair: the master end for this test (not inherited by children) and the slave's path.
fn pty() -> (TTYPort, String) {
    let (mut master, slave) = TTYPort::pair().expect("pty pair");
    let name = slave.name().expect("slave name");
    drop(slave);
    // SAFETY: fcntl on a descriptor this test owns; no memory is passed.
    let ok = unsafe { libc::fcntl(master.as_raw_fd(), libc::F_SETFD, libc::FD_CLOEXEC) };
    assert_eq!(ok, 0);
    master.set_timeout(Duration::from_millis(5)).unwrap();
    (master, name)
}

/// A model and a simulated session (CSV) to stream.
fn model_and_session(dir: &Path) -> (PathBuf, PathBuf) {
    let model_path = common::quick_model(dir);
    let session = dir.join("session.csv");
    let st = Command::new(BIN)
        .args(["simulate-emg", "--trials", "3", "--seed", "9", "--out"])
        .stderr(Stdio::null())
        .arg(&session)
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(st.success());
    (model_path, session)
}

fn stream(model: &Path, session: &Path, port: &str, dir: &Path) -> Child {
    Command::new(BIN)
        .args(["stream", "--model"])
        .arg(model)
        .arg("--input")
        .arg(session)
        .args(["--speed", "max", "--hand", &format!("serial:{port}")])
        .arg("--decisions")
        .arg(dir.join("d.jsonl"))
        .arg("--summary")
        .arg(dir.join("s.json"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn hand(port: &str) -> Child {
    Command::new(BIN)
        .args(["hand", "--port", port])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn wait(child: Child, limit: Duration) -> Output {
    let deadline = Instant::now() + limit;
    let mut child = child;
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > deadline {
            child.kill().unwrap();
            panic!("a child ran longer than {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// What crossed the relay: bytes to the hand, bytes to the host, and when the last
/// `>>HCOF` (the safe state) reached the hand.
#[derive(Default, Clone)]
struct Crossed {
    to_hand: String,
    to_host: String,
    stop_at: Option<Instant>,
}

type Log = Arc<Mutex<Crossed>>;

/// Copies bytes both ways between two masters until `cut` (or until `cut_after` commands
/// have reached the hand), then drops both ends: the cable is pulled.
fn relay(
    mut host: TTYPort,
    mut hand: TTYPort,
    cut_after: Option<usize>,
) -> (Arc<AtomicBool>, Log, std::thread::JoinHandle<()>) {
    let cut = Arc::new(AtomicBool::new(false));
    let log: Log = Arc::default();
    let (c, l) = (cut.clone(), log.clone());
    let t = std::thread::spawn(move || {
        let mut buf = [0u8; 256];
        while !c.load(Ordering::SeqCst) {
            if let Ok(n) = host.read(&mut buf) {
                if n > 0 {
                    let _ = hand.write_all(&buf[..n]);
                    let mut g = l.lock().unwrap();
                    g.to_hand.push_str(&String::from_utf8_lossy(&buf[..n]));
                    if g.to_hand.ends_with(">>HCOF\n") {
                        g.stop_at = Some(Instant::now());
                    }
                    if cut_after.is_some_and(|k| g.to_hand.matches(">>HG").count() >= k) {
                        // Pulled right after this command reached the hand: its answer
                        // never gets back.
                        c.store(true, Ordering::SeqCst);
                        break;
                    }
                }
            }
            if let Ok(n) = hand.read(&mut buf) {
                if n > 0 {
                    let _ = host.write_all(&buf[..n]);
                    l.lock()
                        .unwrap()
                        .to_host
                        .push_str(&String::from_utf8_lossy(&buf[..n]));
                }
            }
        }
    });
    (cut, log, t)
}

fn decision_seqs(path: &Path) -> Vec<(u64, String)> {
    std::fs::read_to_string(path)
        .unwrap_or_default()
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            (
                v["seq"].as_u64().unwrap(),
                v["grasp"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

/// The grasp commands a decision sequence implies: one per change.
fn changes(decisions: &[(u64, String)]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for (_, g) in decisions {
        if out.last() != Some(g) {
            out.push(g.clone());
        }
    }
    out
}

#[test]
fn every_grasp_change_reaches_the_hand_in_order() {
    let dir = tempfile::tempdir().unwrap();
    let (model, session) = model_and_session(dir.path());
    let (host_m, host_port) = pty();
    let (hand_m, hand_port) = pty();
    let (cut, log, relay_t) = relay(host_m, hand_m, None);
    let hand_c = hand(&hand_port);
    std::thread::sleep(Duration::from_millis(300));
    let out = wait(
        stream(&model, &session, &host_port, dir.path()),
        Duration::from_secs(60),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The safe state is the stream's last command; the stream waits only briefly for its
    // answer, so on a loaded machine the answer may cross after the stream has exited.
    let deadline = Instant::now() + Duration::from_secs(5);
    while !log.lock().unwrap().to_host.contains("<<OK >>HCOF") && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(10));
    }
    cut.store(true, Ordering::SeqCst);
    relay_t.join().unwrap();
    // Pulling the cable afterwards: the hand reports it and stops non-zero.
    let h = wait(hand_c, Duration::from_secs(10));
    let herr = String::from_utf8_lossy(&h.stderr);
    assert!(!h.status.success() && herr.contains("link lost"), "{herr}");

    let decisions = decision_seqs(&dir.path().join("d.jsonl"));
    assert!(decisions.len() > 50);
    assert!(decisions.iter().enumerate().all(|(i, d)| d.0 == i as u64));
    let expected: Vec<String> = changes(&decisions)
        .iter()
        .map(|g| format!(">>HG{g}Z"))
        .collect();
    assert!(expected.len() >= 6, "{expected:?}");
    let Crossed {
        to_hand, to_host, ..
    } = log.lock().unwrap().clone();
    // A command whose answer is late (a loaded machine) is sent again, and both tries are
    // answered: a retry repeats the line it follows. Changes never repeat, so folding
    // repeats leaves exactly the commands and acknowledgements the changes imply; the
    // stream's end puts the hand in its safe state last.
    let mut sent: Vec<&str> = to_hand.lines().collect();
    sent.dedup();
    let mut expected_sent = expected.clone();
    expected_sent.push(">>HCOF".into());
    assert_eq!(sent, expected_sent);
    let mut acks: Vec<String> = to_host.lines().map(|l| l.trim_end().to_string()).collect();
    acks.dedup();
    let want: Vec<String> = expected_sent.iter().map(|c| format!("<<OK {c}")).collect();
    assert_eq!(acks, want);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("s.json")).unwrap()).unwrap();
    assert_eq!(
        s["hand"]["commands"].as_u64().unwrap(),
        expected.len() as u64
    );
}

#[test]
fn the_link_vanishing_mid_stream_stops_both_ends_safely_with_the_decisions_written() {
    let dir = tempfile::tempdir().unwrap();
    let (model, session) = model_and_session(dir.path());
    let (host_m, host_port) = pty();
    let (hand_m, hand_port) = pty();
    let (_cut, log, relay_t) = relay(host_m, hand_m, Some(4));
    let hand_c = hand(&hand_port);
    std::thread::sleep(Duration::from_millis(300));
    let out = wait(
        stream(&model, &session, &host_port, dir.path()),
        Duration::from_secs(60),
    );
    relay_t.join().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("hand link") && (err.contains("link lost") || err.contains("no answer")),
        "{err}"
    );
    let h = wait(hand_c, Duration::from_secs(10));
    let herr = String::from_utf8_lossy(&h.stderr);
    assert!(
        !h.status.success() && herr.contains("link lost") && herr.contains("safe state"),
        "{herr}"
    );
    // Every decision up to the one whose command failed is written, in order, and the
    // commands they imply are the ones that crossed before the cut (the fourth went out
    // and got no answer).
    let decisions = decision_seqs(&dir.path().join("d.jsonl"));
    assert!(decisions.iter().enumerate().all(|(i, d)| d.0 == i as u64));
    let c = changes(&decisions);
    assert_eq!(c.len(), 3, "{c:?}");
    // The summary of what the stream did before the link failed is written all the same.
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("s.json")).expect("--summary written"),
    )
    .unwrap();
    assert_eq!(
        summary["decisions"].as_u64().unwrap(),
        decisions.len() as u64
    );
    let sent = log.lock().unwrap().to_hand.clone();
    assert!(
        sent.starts_with(&format!(
            ">>HG{}Z\n>>HG{}Z\n>>HG{}Z\n>>HG",
            c[0], c[1], c[2]
        )),
        "{sent}"
    );
}

#[test]
fn a_hand_answering_garbage_or_nothing_is_retried_then_told_to_stop() {
    for garbage in [true, false] {
        let dir = tempfile::tempdir().unwrap();
        let (model, session) = model_and_session(dir.path());
        let (mut fake, port) = pty();
        let heard = Arc::new(Mutex::new(String::new()));
        let done = Arc::new(AtomicBool::new(false));
        let (h, d) = (heard.clone(), done.clone());
        let t = std::thread::spawn(move || {
            let mut buf = [0u8; 256];
            while !d.load(Ordering::SeqCst) {
                if let Ok(n) = fake.read(&mut buf) {
                    if n > 0 {
                        h.lock()
                            .unwrap()
                            .push_str(&String::from_utf8_lossy(&buf[..n]));
                        if garbage {
                            let _ = fake.write_all(b"<<XX \x01\x02 garbage\r\n");
                        }
                    }
                }
            }
        });
        let t0 = Instant::now();
        let out = wait(
            stream(&model, &session, &port, dir.path()),
            Duration::from_secs(60),
        );
        let took = t0.elapsed();
        // The stop is the stream's last write: give the reader (on a loaded machine) up
        // to 2 s to see it.
        let deadline = Instant::now() + Duration::from_secs(2);
        while !heard.lock().unwrap().contains(">>HCOF") && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(10));
        }
        std::thread::sleep(Duration::from_millis(50));
        done.store(true, Ordering::SeqCst);
        t.join().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(
            err.contains("no answer to `>>HG") && err.contains("after 3 tries of 200 ms"),
            "{err}"
        );
        let heard = heard.lock().unwrap().clone();
        let lines: Vec<&str> = heard.lines().collect();
        assert_eq!(lines.len(), 4, "{heard:?}");
        assert!(lines[..3]
            .iter()
            .all(|l| *l == lines[0] && l.starts_with(">>HG")));
        assert_eq!(lines[3], ">>HCOF", "the hand is told to stop every finger");
        assert!(took >= Duration::from_millis(600), "{took:?}");
        // The first decision's command failed: nothing was delivered, nothing is claimed.
        assert!(decision_seqs(&dir.path().join("d.jsonl")).is_empty());
    }
}

#[test]
fn a_slow_hand_holds_the_stream_back_and_nothing_is_lost() {
    let dir = tempfile::tempdir().unwrap();
    let (model, session) = model_and_session(dir.path());
    let (mut fake, port) = pty();
    let done = Arc::new(AtomicBool::new(false));
    let heard = Arc::new(Mutex::new(Vec::<String>::new()));
    let (d, h) = (done.clone(), heard.clone());
    // Answers every command correctly, 40 ms late (a hand busy with something else).
    let t = std::thread::spawn(move || {
        let mut buf = [0u8; 256];
        let mut pending = Vec::new();
        while !d.load(Ordering::SeqCst) {
            if let Ok(n) = fake.read(&mut buf) {
                pending.extend_from_slice(&buf[..n]);
            }
            while let Some(i) = pending.iter().position(|&b| b == b'\n') {
                let line: Vec<u8> = pending.drain(..=i).collect();
                let cmd = String::from_utf8_lossy(&line).trim_end().to_string();
                std::thread::sleep(Duration::from_millis(40));
                let _ = fake.write_all(format!("<<OK {cmd}\r\n").as_bytes());
                h.lock().unwrap().push(cmd);
            }
        }
    });
    let out = wait(
        stream(&model, &session, &port, dir.path()),
        Duration::from_secs(120),
    );
    // The safe state is the stream's last write: give the fake hand (on a loaded machine)
    // time to read it.
    let deadline = Instant::now() + Duration::from_secs(5);
    while !heard.lock().unwrap().iter().any(|c| c == ">>HCOF") && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(10));
    }
    done.store(true, Ordering::SeqCst);
    t.join().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let decisions = decision_seqs(&dir.path().join("d.jsonl"));
    assert!(decisions.iter().enumerate().all(|(i, d)| d.0 == i as u64));
    let windows = 18 * (2 * 500 / 125); // 18 trials of 2 s, 250 ms windows every 250 ms
    assert_eq!(decisions.len(), windows);
    let mut expected: Vec<String> = changes(&decisions)
        .iter()
        .map(|g| format!(">>HG{g}Z"))
        .collect();
    expected.push(">>HCOF".into());
    assert_eq!(
        *heard.lock().unwrap(),
        expected,
        "every change, then the safe state"
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("s.json")).unwrap()).unwrap();
    assert_eq!(s["decisions"].as_u64(), Some(windows as u64));
}

/// How the emulated amplifier's session ends.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Ending {
    /// The cable is pulled: the amplifier's end of the port closes.
    Unplug,
    /// The amplifier stops sending and the port stays open.
    Stall,
    /// The amplifier keeps sending; the stream is sent SIGINT or SIGTERM.
    Signal(i32),
}

/// An amplifier on a pty: 2-channel frames of a simulated session at 500 Hz, 10 ms at a
/// time, for `seconds` (or until `until` is raised for [`Ending::Signal`]). Returns when
/// its last frame was written; it closes the port at once for [`Ending::Unplug`], and keeps
/// it open until `until` otherwise.
fn amplifier(
    mut master: TTYPort,
    seconds: f64,
    ending: Ending,
    until: Arc<AtomicBool>,
) -> std::thread::JoinHandle<Instant> {
    let rows = common::simulated_rows(2);
    std::thread::spawn(move || {
        let start = Instant::now();
        let mut i = 0usize;
        let mut bytes = Vec::new();
        let mut last = start;
        loop {
            let due = (start.elapsed().as_secs_f64() * 500.0) as usize;
            let enough = match ending {
                Ending::Signal(_) => until.load(Ordering::SeqCst),
                _ => i as f64 >= seconds * 500.0,
            };
            if enough {
                break;
            }
            bytes.clear();
            while i < due {
                encode(i as u16, &rows[i % rows.len()], &mut bytes);
                i += 1;
            }
            let _ = master.write_all(&bytes);
            last = Instant::now();
            std::thread::sleep(Duration::from_millis(10));
        }
        if ending != Ending::Unplug {
            while !until.load(Ordering::SeqCst) {
                std::thread::sleep(Duration::from_millis(10));
            }
        }
        drop(master);
        last
    })
}

/// A stream from an emulated amplifier to `myograsp hand`, ended by `ending`. The hand must
/// get its safe state last, within the source timeout (300 ms) and a margin of the end, and
/// the decisions file and summary must hold every decision.
fn live_session_ends_safely(ending: Ending) {
    const TIMEOUT_MS: u64 = 300;
    let dir = tempfile::tempdir().unwrap();
    let model = common::quick_model(dir.path());
    let cfg = dir.path().join("stream.toml");
    std::fs::write(
        &cfg,
        format!("[stream]\nsource_timeout_ms = {TIMEOUT_MS}\n"),
    )
    .unwrap();
    let (amp_m, amp_port) = pty();
    let (host_m, host_port) = pty();
    let (hand_m, hand_port) = pty();
    let (cut, log, relay_t) = relay(host_m, hand_m, None);
    let hand_c = hand(&hand_port);
    std::thread::sleep(Duration::from_millis(300));
    let child = Command::new(BIN)
        .args(["stream", "--model"])
        .arg(&model)
        .args(["--input", &format!("serial:{amp_port}")])
        .args(["--hand", &format!("serial:{host_port}")])
        .arg("--decisions")
        .arg(dir.path().join("d.jsonl"))
        .arg("--summary")
        .arg(dir.path().join("s.json"))
        .arg("--config")
        .arg(&cfg)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let until = Arc::new(AtomicBool::new(false));
    let amp = amplifier(amp_m, 3.0, ending, until.clone());
    let signalled = if let Ending::Signal(sig) = ending {
        std::thread::sleep(Duration::from_millis(2500));
        // SAFETY: kill(2) on the child's pid, which has not been waited for yet.
        assert_eq!(unsafe { libc::kill(child.id() as i32, sig) }, 0);
        Some(Instant::now())
    } else {
        None
    };
    let out = wait(child, Duration::from_secs(30));
    until.store(true, Ordering::SeqCst);
    let last_frame = amp.join().unwrap();
    // The safe state is the stream's last write: let the relay (on a loaded machine) see it.
    let deadline = Instant::now() + Duration::from_secs(5);
    while log.lock().unwrap().stop_at.is_none() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(50));
    cut.store(true, Ordering::SeqCst);
    relay_t.join().unwrap();
    let _ = wait(hand_c, Duration::from_secs(10));

    let err = String::from_utf8_lossy(&out.stderr);
    let (code, why) = match ending {
        Ending::Unplug => (1, "link lost"),
        Ending::Stall => (1, "source stalled"),
        Ending::Signal(libc::SIGINT) => (130, "stopped by SIGINT"),
        Ending::Signal(_) => (143, "stopped by SIGTERM"),
    };
    assert_eq!(out.status.code(), Some(code), "{ending:?}: {err}");
    assert!(err.contains(why), "{ending:?}: {err}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("s.json")).unwrap()).unwrap();
    assert!(s["ended"].as_str().unwrap().contains(why), "{s}");
    assert_eq!(s["safe_state"], ">>HCOF", "{s}");
    let decisions = decision_seqs(&dir.path().join("d.jsonl"));
    assert!(
        decisions.len() >= 8,
        "{ending:?}: {} decisions",
        decisions.len()
    );
    assert_eq!(s["decisions"].as_u64(), Some(decisions.len() as u64));
    assert!(decisions.iter().enumerate().all(|(i, d)| d.0 == i as u64));

    let crossed = log.lock().unwrap().clone();
    let sent: Vec<&str> = crossed.to_hand.lines().collect();
    assert!(
        sent.iter().any(|l| l.starts_with(">>HG")),
        "the hand was driven: {sent:?}"
    );
    assert_eq!(sent.last(), Some(&">>HCOF"), "safe state last: {sent:?}");
    let stop_at = crossed.stop_at.expect("the safe state reached the hand");
    let from = signalled.unwrap_or(last_frame);
    let after = stop_at.saturating_duration_since(from);
    eprintln!("{ending:?}: safe state reached the hand {after:?} after the end");
    // Functional bounds, not a timing claim (docs/reliability.md gives measured figures):
    // a stall is not called before its timeout, and nothing waits for anything else.
    if ending == Ending::Stall {
        assert!(after >= Duration::from_millis(TIMEOUT_MS), "{after:?}");
    }
    assert!(
        after <= Duration::from_millis(TIMEOUT_MS + 2000),
        "{ending:?}: {after:?}"
    );
}

#[test]
fn an_amplifier_unplugged_mid_session_leaves_the_hand_in_its_safe_state() {
    live_session_ends_safely(Ending::Unplug);
}

#[test]
fn a_stalled_amplifier_is_noticed_within_the_source_timeout() {
    live_session_ends_safely(Ending::Stall);
}

#[test]
fn sigint_and_sigterm_end_the_session_with_every_decision_and_the_safe_state() {
    live_session_ends_safely(Ending::Signal(libc::SIGINT));
    live_session_ends_safely(Ending::Signal(libc::SIGTERM));
}
