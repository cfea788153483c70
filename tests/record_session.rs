//! `myograsp record` over a real pseudo-terminal: simulated frames written into the master
//! end are labelled by the cue schedule, written to a CSV without losing a sample, a counter
//! gap is reported and moves the schedule on, and `train` learns from the recording.

use std::io::Write;
use std::process::{Command, Stdio};
use std::time::Duration;

use myograsp::io::Dataset;
use myograsp::stream::frame::encode;

use crate::common;

const BIN: &str = env!("CARGO_BIN_EXE_myograsp");

const PROTOCOL: &str = r#"
fs_hz = 500.0
channels = 2
subject = "w01"
repetitions = 5
contraction_s = 0.5
rest_s = 0.5
countdown_s = 1

[[cues]]
label = "cyl"
prompt = "power grip"

[[cues]]
label = "tip"
prompt = "tip pinch"
"#;

/// The phase length in samples, and the phases in order: (label, trial).
const PHASE: usize = 250;

fn expected_label(position: usize) -> (String, usize) {
    let phase = position / PHASE;
    if phase.is_multiple_of(2) {
        ("rest".into(), phase / 2)
    } else {
        let cue = ["cyl", "tip"][(phase / 2) % 2];
        (cue.into(), phase / 4)
    }
}

#[test]
fn a_guided_session_over_a_pty_is_labelled_by_its_cues_and_trains() {
    let dir = tempfile::tempdir().unwrap();
    let protocol = dir.path().join("cues.toml");
    std::fs::write(&protocol, PROTOCOL).unwrap();
    let out = dir.path().join("session.csv");

    let (mut master, slave_name) = common::pty_pair();
    let mut child = Command::new(BIN)
        .args(["record", "--start-now", "--input"])
        .arg(format!("serial:{slave_name}"))
        .arg("--protocol")
        .arg(&protocol)
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    if let Some(status) = child.try_wait().unwrap() {
        let mut err = String::new();
        std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
        panic!("record exited early ({status}): {err}");
    }

    // The schedule: 5 repetitions × 2 cues × (250 rest + 250 contraction) = 5000 samples.
    // Simulated sEMG per phase: rest is quiet, each grasp its own simulated burst. Frames
    // 2100..2150 are never sent (a 50-frame counter gap inside a rest), and 30 frames follow
    // the end of the schedule.
    let sim = myograsp::emgsim::simulate(&myograsp::emgsim::SimConfig {
        trials_per_class: 5,
        ..Default::default()
    })
    .unwrap();
    let of = |label: &str, k: usize| {
        sim.trials
            .iter()
            .filter(|t| t.label == sim.classes[if label == "cyl" { 0 } else { 1 }])
            .nth(k)
            .unwrap()
    };
    let mut sent: Vec<(usize, [f32; 2])> = Vec::new();
    let mut bytes = Vec::new();
    for pos in 0..5030usize {
        if (2100..2150).contains(&pos) {
            continue;
        }
        let (label, trial) = expected_label(pos.min(4999));
        let within = pos % PHASE;
        let v = if label == "rest" || pos >= 5000 {
            let r = of("cyl", trial % 5).samples.row(within);
            [(r[0] * 0.02) as f32, (r[1] * 0.02) as f32]
        } else {
            let r = of(&label, trial).samples.row(500 + within);
            [r[0] as f32, r[1] as f32]
        };
        encode(pos as u16, &v, &mut bytes);
        sent.push((pos, v));
    }
    for chunk in bytes.chunks(1500) {
        master.write_all(chunk).unwrap();
        std::thread::sleep(Duration::from_millis(2));
    }
    master.flush().unwrap();
    let status = {
        let deadline = std::time::Instant::now() + Duration::from_secs(20);
        loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            assert!(std::time::Instant::now() < deadline, "record did not end");
            std::thread::sleep(Duration::from_millis(20));
        }
    };
    drop(master);
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    assert!(status.success(), "{err}");
    // The cues, in order, with the countdown.
    let cue_lines: Vec<&str> = err.lines().filter(|l| l.contains(">>>")).collect();
    assert_eq!(cue_lines.len(), 10, "{err}");
    assert!(
        cue_lines[0].starts_with("[1/5] >>> POWER GRIP <<<"),
        "{err}"
    );
    assert!(cue_lines[9].starts_with("[5/5] >>> TIP PINCH <<<"), "{err}");
    assert!(err.contains("power grip in 1…"), "{err}");
    assert!(
        err.contains("lost 50 samples in 1 gaps")
            && err.contains("at schedule sample 2100, in phase 9/20 (rest 4)")
            && err.contains("gap: the source lost 50 samples (0.10 s) in phase 9/20 (rest 4)"),
        "{err}"
    );

    // Every sample sent within the schedule is in the file, in order, with the label and
    // trial of the phase the schedule had reached.
    let text = std::fs::read_to_string(&out).unwrap();
    let rows: Vec<&str> = text
        .lines()
        .skip_while(|l| l.starts_with('#'))
        .skip(1)
        .collect();
    let within: Vec<&(usize, [f32; 2])> = sent.iter().filter(|(p, _)| *p < 5000).collect();
    assert_eq!(rows.len(), within.len());
    assert_eq!(rows.len(), 5000 - 50);
    for (row, (pos, v)) in rows.iter().zip(within) {
        let f: Vec<&str> = row.split(',').collect();
        let (label, trial) = expected_label(*pos);
        assert_eq!(
            (f[1], f[0].parse::<usize>().unwrap()),
            (label.as_str(), trial),
            "sample {pos}"
        );
        assert_eq!(
            f[2].parse::<f64>().unwrap(),
            f64::from(v[0]),
            "sample {pos}"
        );
        assert_eq!(
            f[3].parse::<f64>().unwrap(),
            f64::from(v[1]),
            "sample {pos}"
        );
    }

    // `train` reads it: three classes, five trials of each grasp, and a model that tells
    // them apart in cross-validation.
    let d = Dataset::load(&out, None).unwrap();
    assert_eq!(d.classes, ["rest", "cyl", "tip"]);
    assert_eq!(d.trials.iter().filter(|t| t.label == "cyl").count(), 5);
    let cfg = dir.path().join("train.toml");
    std::fs::write(
        &cfg,
        "[grid]\npreset = \"custom\"\nlog2_c = [3.0]\nlog2_gamma = [-5.0]\nfolds = 5\neval_folds = 5\n[features]\nset = \"hudgins\"\n[model]\nreduction = \"none\"\n",
    )
    .unwrap();
    let report = dir.path().join("report.json");
    let o = Command::new(BIN)
        .args(["train", "--data"])
        .arg(&out)
        .arg("--config")
        .arg(&cfg)
        .arg("--out")
        .arg(dir.path().join("m.json"))
        .arg("--report")
        .arg(&report)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let acc = r.pointer("/cv/accuracy_window").and_then(|v| v.as_f64());
    assert!(acc.is_some_and(|a| a > 0.8), "{r}");
}

#[test]
fn a_session_on_stdin_with_an_mvc_block_writes_both_files_and_they_train() {
    let dir = tempfile::tempdir().unwrap();
    let protocol = dir.path().join("cues.toml");
    std::fs::write(
        &protocol,
        format!("{PROTOCOL}\n[mvc]\nrepetitions = 1\ncontraction_s = 1.0\nrest_s = 0.5\n"),
    )
    .unwrap();
    let out = dir.path().join("w01.csv");
    let sim = myograsp::emgsim::simulate(&myograsp::emgsim::SimConfig {
        trials_per_class: 5,
        ..Default::default()
    })
    .unwrap();
    // 750 MVC-block samples, then the 5000-sample session; the source ends exactly there.
    let mut csv = String::from("# myograsp recording v1\n# fs_hz: 500\nch1,ch2\n");
    for i in 0..5750usize {
        let r = sim.trials[i / 1000].samples.row(i % 1000);
        csv += &format!("{},{}\n", r[0], r[1]);
    }
    let mut child = Command::new(BIN)
        .args(["record", "--start-now", "--input", "-", "--protocol"])
        .arg(&protocol)
        .arg("--out")
        .arg(&out)
        .stdin(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(csv.as_bytes())
        .unwrap();
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("[MVC 1/1] >>> MAXIMAL CONTRACTION <<<"),
        "{err}"
    );
    let mvc = dir.path().join("w01_mvc.csv");
    let m = Dataset::load(&mvc, None).unwrap();
    assert_eq!(m.classes, ["rest", "mvc"]);
    assert_eq!(
        m.trials.iter().map(|t| t.samples.nrows()).sum::<usize>(),
        750
    );
    let d = Dataset::load(&out, None).unwrap();
    assert_eq!(
        d.trials.iter().map(|t| t.samples.nrows()).sum::<usize>(),
        5000
    );
    assert!(d.trials.iter().all(|t| t.subject == "w01"));
    // The MVC file calibrates training through `[signal] mvc_recording`.
    let cfg = dir.path().join("train.toml");
    std::fs::write(
        &cfg,
        format!(
            "[signal]\nmvc_recording = {:?}\n[grid]\npreset = \"custom\"\nlog2_c = [3.0]\nlog2_gamma = [-5.0]\nfolds = 5\neval_folds = 5\n",
            mvc.display().to_string()
        ),
    )
    .unwrap();
    let o = Command::new(BIN)
        .args(["train", "--data"])
        .arg(&out)
        .arg("--config")
        .arg(&cfg)
        .arg("--out")
        .arg(dir.path().join("m.json"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let model: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("m.json")).unwrap()).unwrap();
    // Equal to the calibration computed from the two recordings directly.
    let want = Dataset::load(&mvc, None).unwrap();
    let session: Vec<_> = d.trials.iter().collect();
    let mvc_trials: Vec<_> = want.trials.iter().collect();
    let cal = myograsp::signal::calibration_with_mvc_recording(&session, &mvc_trials, 125).unwrap();
    let stored: Vec<f64> = model["calibrations"][0]["mvc"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(stored, cal.mvc);
    // A session stopped short is kept and said to be short.
    let mut child = Command::new(BIN)
        .args(["record", "--start-now", "--input", "-", "--protocol"])
        .arg(&protocol)
        .arg("--out")
        .arg(dir.path().join("short.csv"))
        .stdin(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let short: String = csv
        .lines()
        .take(3 + 1500)
        .map(|l| format!("{l}\n"))
        .collect();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(short.as_bytes())
        .unwrap();
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("5 of 22 phases finished"), "{err}");
    // The finished phases are kept under the partial name; no file of the final name
    // claims a finished session.
    assert!(!dir.path().join("short.csv").exists());
    let kept = Dataset::load(&dir.path().join("short.partial.csv"), None).unwrap();
    assert_eq!(
        kept.trials.iter().map(|t| t.samples.nrows()).sum::<usize>(),
        750
    );
}

/// Runs `record` on a pty fed `bytes`, with `protocol`; returns its exit code, stderr and
/// how long it ran after the bytes were written.
fn record_frames(
    protocol: &str,
    bytes: &[u8],
    dir: &std::path::Path,
) -> (Option<i32>, String, Duration) {
    let cues = dir.join("cues.toml");
    std::fs::write(&cues, protocol).unwrap();
    let (mut master, slave_name) = common::pty_pair();
    let mut child = Command::new(BIN)
        .args(["record", "--start-now", "--input"])
        .arg(format!("serial:{slave_name}"))
        .arg("--protocol")
        .arg(&cues)
        .arg("--out")
        .arg(dir.join("s.csv"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    for chunk in bytes.chunks(1500) {
        if master.write_all(chunk).is_err() {
            break; // record refused the device and hung up
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let _ = master.flush();
    let written = std::time::Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(
            written.elapsed() < Duration::from_secs(20),
            "record did not end"
        );
        std::thread::sleep(Duration::from_millis(10));
    };
    let took = written.elapsed();
    drop(master);
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    (status.code(), err, took)
}

#[test]
fn repeated_and_swapped_frames_lose_no_sample() {
    let dir = tempfile::tempdir().unwrap();
    // 5 000 frames; every 100th sent twice (a retransmission), frames 3 051 and 3 050
    // swapped.
    let mut order: Vec<usize> = Vec::new();
    for pos in 0..5000usize {
        order.push(pos);
        if pos % 100 == 0 {
            order.push(pos);
        }
    }
    let i = order.iter().position(|&p| p == 3050).unwrap();
    order.swap(i, i + 1);
    let mut bytes = Vec::new();
    for &pos in &order {
        encode(pos as u16, &[pos as f32, -(pos as f32)], &mut bytes);
    }
    let (code, err, _) = record_frames(PROTOCOL, &bytes, dir.path());
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("no samples lost"), "{err}");
    assert!(
        err.contains("50 repeated and 1 late frames dropped"),
        "{err}"
    );
    let d = Dataset::load(&dir.path().join("s.csv"), None).unwrap();
    let rows: Vec<f64> = d
        .trials
        .iter()
        .flat_map(|t| t.samples.column(0).to_vec())
        .collect();
    assert_eq!(rows.len(), 5000, "every scheduled sample written once");
    // The swapped pair: 3 051 came first, so sample 3 050's slot was bridged (the mean of
    // its neighbours, which is its own value here) and the late frame dropped.
    let mut sorted = rows.clone();
    sorted.sort_by(f64::total_cmp);
    assert_eq!(sorted, (0..5000).map(|p| p as f64).collect::<Vec<_>>());
}

#[test]
fn frames_of_another_channel_count_are_refused_within_a_second() {
    let dir = tempfile::tempdir().unwrap();
    let four = PROTOCOL.replace("channels = 2", "channels = 4");
    let mut bytes = Vec::new();
    for pos in 0..500u16 {
        encode(pos, &[1.0, 2.0], &mut bytes);
    }
    let (code, err, took) = record_frames(&four, &bytes, dir.path());
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("frames of 2 channels") && err.contains("4 are expected"),
        "{err}"
    );
    // Not a timing claim (16 frames of 2 ms are enough): it does not wait for more.
    assert!(took < Duration::from_secs(5), "{took:?}");
    assert!(!dir.path().join("s.csv").exists());
}
