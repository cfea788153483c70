//! OpenBCI boards end to end, on an emulated board (`scripts/cyton_emulator.py` on a pty):
//! - `record --input cyton:` keeps every sample of ten minutes at 250 Hz, at the gain it set,
//!   to the count the board sent; Cyton + Daisy keeps the channels chosen;
//! - BrainFlow's own Cyton driver, reading the same byte stream, gets the same samples to
//!   1e-6 µV (8 and 16 channels; where BrainFlow is installed);
//! - a board unplugged mid-stream puts the hand in its safe state, with every decision
//!   written;
//! - BrainFlow's synthetic board through `scripts/brainflow_bridge.py` into `stream --input -`
//!   is decided window by window.
//!
//! Every test needs `python3` (the emulator is standard library only); BrainFlow's need
//! `pip install brainflow`. Missing either, a test says so and skips, except under CI=true,
//! where a missing python3 fails, and BrainFlow must be present unless
//! `MYOGRASP_SKIP_BRAINFLOW` says why not (`.ci/run` sets it when pip cannot install it).

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use myograsp::stream::cyton::uv_per_count;

use crate::common;

const BIN: &str = env!("CARGO_BIN_EXE_myograsp");
const EMULATOR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/cyton_emulator.py");
const BRIDGE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/brainflow_bridge.py");
const BRAINFLOW_READER: &str =
    concat!(env!("CARGO_MANIFEST_DIR"), "/tests/brainflow/read_cyton.py");
/// A real recording: 8 channels of a Myo armband (int16 units; 10 µV each here).
const RECORDING: &str = "../shared/datasets/myo-armband/Male2/training0.csv";

fn python_has(module: &str) -> bool {
    Command::new("python3")
        .args(["-c", &format!("import {module}")])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

fn python() -> bool {
    common::present(
        python_has("pty"),
        "python3",
        "the OpenBCI board emulator",
        "install python3",
    )
}

fn brainflow() -> bool {
    if !python() {
        return false;
    }
    if python_has("brainflow") {
        return true;
    }
    if let Ok(why) = std::env::var("MYOGRASP_SKIP_BRAINFLOW") {
        eprintln!("skipped: BrainFlow is not installed ({why})");
        return false;
    }
    common::present(
        false,
        "BrainFlow",
        "the BrainFlow check",
        "pip install brainflow",
    )
}

/// The emulated board: started, its device ready at `link`.
struct Board {
    child: Child,
    link: PathBuf,
}

impl Board {
    fn start(dir: &Path, name: &str, args: &[&str]) -> Board {
        let link = dir.join(name);
        let mut child = Command::new("python3")
            .arg(EMULATOR)
            .arg("--link")
            .arg(&link)
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("python3 runs the emulator");
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        assert!(line.starts_with("ready"), "emulator: {line}");
        Board { child, link }
    }

    /// A board playing [`RECORDING`] (10 µV per unit) that writes the counts it sends to
    /// `dump`; `more` are further emulator options.
    fn playing(dir: &Path, name: &str, dump: &Path, more: &[&str]) -> Board {
        let dump = dump.to_str().unwrap();
        let mut args = vec![
            "--recording",
            RECORDING,
            "--uv-per-unit",
            "10",
            "--dump",
            dump,
        ];
        args.extend_from_slice(more);
        Board::start(dir, name, &args)
    }

    fn port(&self) -> String {
        self.link.display().to_string()
    }

    /// Waits for the emulator to end its sessions (a `s` after `b`, or unplugging).
    fn finish(mut self) {
        let deadline = Instant::now() + Duration::from_secs(30);
        while Instant::now() < deadline {
            if self.child.try_wait().unwrap().is_some() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        panic!("the emulator did not end: the host never sent `s`");
    }
}

impl Drop for Board {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The rows of a CSV file past its `#` lines (and its header row, when it has one), each
/// without its first `skip_columns` columns.
fn read_rows(path: &Path, header: bool, skip_columns: usize) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.is_empty())
        .skip(usize::from(header))
        .map(|l| {
            l.split(',')
                .skip(skip_columns)
                .map(|v| v.parse::<f64>().unwrap())
                .collect()
        })
        .collect()
}

fn protocol(
    dir: &Path,
    fs: f64,
    channels: usize,
    seconds_each: f64,
    repetitions: usize,
) -> PathBuf {
    let p = dir.join("protocol.toml");
    std::fs::write(
        &p,
        format!(
            "fs_hz = {fs}\nchannels = {channels}\nrepetitions = {repetitions}\ncontraction_s = {seconds_each}\nrest_s = {seconds_each}\ncountdown_s = 0\n\n[[cues]]\nlabel = \"fist\"\nprompt = \"make a fist\"\n"
        ),
    )
    .unwrap();
    p
}

/// `myograsp record --input <input>` with `protocol`; the recorded channel values, and
/// stderr.
fn record(dir: &Path, input: &str, protocol: &Path) -> (Vec<Vec<f64>>, String) {
    let out = dir.join("session.csv");
    let o = Command::new(BIN)
        .args(["record", "--start-now", "--input", input, "--protocol"])
        .arg(protocol)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "record: {err}");
    // trial, label, then the channels.
    (read_rows(&out, true, 2), err)
}

fn assert_same(what: &str, got: &[Vec<f64>], want: &[Vec<f64>]) {
    assert_eq!(got.len(), want.len(), "{what}: samples");
    let mut worst = 0.0f64;
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert_eq!(g.len(), w.len(), "{what}: channels of sample {i}");
        for (c, (a, b)) in g.iter().zip(w).enumerate() {
            let d = (a - b).abs();
            assert!(d <= 1e-6, "{what}: sample {i} channel {} {a} vs {b}", c + 1);
            worst = worst.max(d);
        }
    }
    eprintln!(
        "{what}: {} samples, largest difference {worst:e} µV",
        got.len()
    );
}

/// The counts the emulator sent, scaled at `gain`, of the channels `keep` (0-based).
fn dumped(path: &Path, gain: u8, keep: &[usize]) -> Vec<Vec<f64>> {
    read_rows(path, false, 0)
        .into_iter()
        .map(|r| keep.iter().map(|&c| r[c] * uv_per_count(gain)).collect())
        .collect()
}

#[test]
fn ten_minutes_from_a_cyton_are_recorded_to_the_count_at_the_gain_set() {
    if !python() || !common::real_data(RECORDING) {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (dump, log) = (dir.path().join("dump.csv"), dir.path().join("log.txt"));
    // 10 repetitions of 30 s rest + 30 s hold: 600 s, 150 000 samples at 250 Hz.
    let proto = protocol(dir.path(), 250.0, 8, 30.0, 10);
    let board = Board::playing(
        dir.path(),
        "cyton",
        &dump,
        &["--log", log.to_str().unwrap()],
    );
    let (rows, err) = record(
        dir.path(),
        &format!("cyton:{},gain=4", board.port()),
        &proto,
    );
    board.finish();
    assert!(err.contains("no samples lost"), "{err}");
    assert_eq!(rows.len(), 150_000, "every sample of ten minutes");
    let sent = dumped(&dump, 4, &(0..8).collect::<Vec<_>>());
    assert!(sent.len() >= rows.len());
    assert_same("cyton gain 4", &rows, &sent[..rows.len()]);
    let commands = std::fs::read_to_string(&log).unwrap();
    let commands: Vec<&str> = commands.lines().collect();
    assert_eq!(&commands[..4], ["s", "v", "c", "d"], "{commands:?}");
    assert!(
        commands.contains(&"x1020100X") && commands.contains(&"x8020100X"),
        "gain 4 set on every channel: {commands:?}"
    );
    assert_eq!(commands.last(), Some(&"s"), "the host stops the board");
}

#[test]
fn a_daisy_session_keeps_the_channels_chosen() {
    if !python() || !common::real_data(RECORDING) {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let dump = dir.path().join("dump.csv");
    let proto = protocol(dir.path(), 125.0, 4, 4.0, 1);
    let board = Board::playing(dir.path(), "daisy", &dump, &["--daisy"]);
    let (rows, err) = record(
        dir.path(),
        &format!("cyton-daisy:{},gain=8,channels=1+8-9+16", board.port()),
        &proto,
    );
    board.finish();
    assert!(err.contains("no samples lost"), "{err}");
    assert_eq!(rows.len(), 1000);
    let sent = dumped(&dump, 8, &[0, 7, 8, 15]);
    assert_same("cyton-daisy gain 8", &rows, &sent[..rows.len()]);
}

/// BrainFlow and `myograsp record` each read the same emulated byte stream.
fn brainflow_agrees(daisy: bool, gain: u8) {
    if !brainflow() || !common::real_data(RECORDING) {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (fs, channels, samples) = if daisy {
        (125.0, 16, 1000)
    } else {
        (250.0, 8, 2000)
    };
    let mut args = vec!["--recording", RECORDING, "--uv-per-unit", "10"];
    if daisy {
        args.push("--daisy");
    }
    let n = samples.to_string();
    let gain_s = gain.to_string();
    let board = Board::start(dir.path(), "bf", &args);
    let bf_out = dir.path().join("brainflow.csv");
    let mut bf = Command::new("python3");
    bf.arg(BRAINFLOW_READER)
        .args(["--port", &board.port(), "--gain", &gain_s, "--samples", &n])
        .arg("--out")
        .arg(&bf_out);
    if daisy {
        bf.arg("--daisy");
    }
    let o = bf.output().unwrap();
    assert!(
        o.status.success(),
        "BrainFlow: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    board.finish();
    let theirs = read_rows(&bf_out, false, 0);

    let board = Board::start(dir.path(), "ours", &args);
    let proto = protocol(dir.path(), fs, channels, samples as f64 / fs / 2.0, 1);
    let scheme = if daisy { "cyton-daisy" } else { "cyton" };
    let (ours, _) = record(
        dir.path(),
        &format!("{scheme}:{},gain={gain}", board.port()),
        &proto,
    );
    board.finish();
    assert_same(
        &format!("{scheme} gain {gain}: myograsp vs BrainFlow"),
        &ours,
        &theirs,
    );
}

#[test]
fn brainflow_reads_the_same_samples_from_the_same_cyton_bytes() {
    brainflow_agrees(false, 6);
}

#[test]
fn brainflow_reads_the_same_samples_from_the_same_daisy_bytes() {
    brainflow_agrees(true, 24);
}

/// A 2-channel model at 250 Hz (simulated sEMG), saved in `dir`; its window length and
/// increment.
fn model_250(dir: &Path) -> (PathBuf, usize, usize) {
    let sim = myograsp::emgsim::SimConfig {
        fs: 250.0,
        channels: 2,
        ..Default::default()
    };
    let (path, w) = common::quick_model_of(dir, "m250.json", sim);
    (path, w.len, w.inc)
}

fn windows(samples: u64, len: usize, inc: usize) -> u64 {
    let (len, inc) = (len as u64, inc as u64);
    if samples < len {
        0
    } else {
        (samples - len) / inc + 1
    }
}

#[test]
fn a_cyton_unplugged_mid_stream_leaves_the_hand_in_its_safe_state() {
    if !python() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (model, len, inc) = model_250(dir.path());
    // 4 s of synthetic sEMG in real time, then the board is unplugged.
    let board = Board::start(
        dir.path(),
        "unplug",
        &["--samples", "1000", "--realtime", "--after", "unplug"],
    );
    let hand = dir.path().join("hand.txt");
    let o = Command::new(BIN)
        .args(["stream", "--model"])
        .arg(&model)
        .args(["--input", &format!("cyton:{},channels=1-2", board.port())])
        .arg("--hand")
        .arg(format!("file:{}", hand.display()))
        .arg("--decisions")
        .arg(dir.path().join("d.jsonl"))
        .arg("--summary")
        .arg(dir.path().join("s.json"))
        .output()
        .unwrap();
    board.finish();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("link lost"), "{err}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("s.json")).unwrap()).unwrap();
    assert!(s["ended"].as_str().unwrap().contains("link lost"), "{s}");
    assert_eq!(s["source"]["samples"], 1000, "{s}");
    assert_eq!(s["source"]["packets"]["packets"], 1000, "{s}");
    assert_eq!(
        s["decisions"].as_u64(),
        Some(windows(1000, len, inc)),
        "{s}"
    );
    let written = std::fs::read_to_string(dir.path().join("d.jsonl")).unwrap();
    assert_eq!(written.lines().count() as u64, windows(1000, len, inc));
    let commands = std::fs::read_to_string(&hand).unwrap();
    let safe = s["safe_state"].as_str().expect("a safe state was sent");
    assert_eq!(
        commands.lines().last(),
        Some(safe),
        "safe state last: {commands}"
    );
}

#[test]
fn brainflows_synthetic_board_through_the_bridge_is_decided_window_by_window() {
    if !brainflow() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (model, len, inc) = model_250(dir.path());
    let mut bridge = Command::new("python3")
        .arg(BRIDGE)
        .args([
            "--board",
            "synthetic",
            "--channels",
            "1-2",
            "--seconds",
            "5",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let summary = dir.path().join("s.json");
    let o = Command::new(BIN)
        .args(["stream", "--model"])
        .arg(&model)
        .args(["--input", "-", "--decisions"])
        .arg(dir.path().join("d.jsonl"))
        .arg("--summary")
        .arg(&summary)
        .stdin(bridge.stdout.take().unwrap())
        .output()
        .unwrap();
    let b = bridge.wait_with_output().unwrap();
    let berr = String::from_utf8_lossy(&b.stderr);
    assert!(b.status.success(), "bridge: {berr}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "stream: {err}");
    let sent: u64 = berr
        .split_whitespace()
        .nth(1)
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("bridge's count: {berr}"));
    // 5 s at 250 Hz, give or take the board's start.
    assert!((1000..=1400).contains(&sent), "{berr}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(s["source"]["samples"].as_u64(), Some(sent), "{s}");
    assert_eq!(
        s["decisions"].as_u64(),
        Some(windows(sent, len, inc)),
        "{s}"
    );
    assert_eq!(s["invalid_windows"], 0, "{s}");
    let written = std::fs::read_to_string(dir.path().join("d.jsonl")).unwrap();
    assert_eq!(written.lines().count() as u64, windows(sent, len, inc));
    // Decided as the samples came: the stream's wall time is the bridge's 5 s, not a
    // backlog drained at the end.
    let wall = s["wall_seconds"].as_f64().unwrap();
    assert!(wall < 8.0, "{wall} s for 5 s of signal");
}

#[test]
fn a_missing_board_is_named_with_what_it_said() {
    let dir = tempfile::tempdir().unwrap();
    let (model, _, _) = model_250(dir.path());
    // A pty that answers nothing: no Cyton behind it.
    let (_master, port) = common::pty_pair();
    let o = Command::new(BIN)
        .args(["stream", "--model"])
        .arg(&model)
        .args(["--input", &format!("cyton:{port},channels=1-2")])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains(&port) && err.contains("soft reset `v`"),
        "{err}"
    );
    // And a rate the board does not have is refused before anything is opened.
    let o = Command::new(BIN)
        .args(["stream", "--model"])
        .arg(&model)
        .args(["--input", "cyton-daisy:/dev/null,channels=1-2"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("125 Hz") && err.contains("cyton:"), "{err}");
}
