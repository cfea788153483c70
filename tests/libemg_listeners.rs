//! LibEMG's listeners receive myograsp's decisions: `--decisions libemg+udp:` and
//! `libemg+tcp:` (predictions and probabilities forms) beside the JSONL record, parsed as
//! LibEMG's `ClassifierController` parses them (libemg 2.0.3, `environments/controllers.py`):
//! the prediction is `float(message.split(' ')[0])`; the probabilities are the first
//! `num_classes` space-separated fields, the timestamp the last one. Every decision arrives,
//! in order, and says what the JSONL record says.

use std::io::{BufRead, BufReader};
use std::net::{TcpStream, UdpSocket};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use crate::common;

const BIN: &str = env!("CARGO_BIN_EXE_myograsp");

/// LibEMG's prediction: the first space-separated field, as a float.
fn prediction(message: &str) -> f64 {
    message.split(' ').next().unwrap().trim().parse().unwrap()
}

/// LibEMG's probabilities and timestamp.
fn probabilities(message: &str, classes: usize) -> (Vec<f64>, f64) {
    let fields: Vec<&str> = message.trim_end().split(' ').collect();
    let p = fields[..classes]
        .iter()
        .map(|f| f.parse().unwrap())
        .collect();
    (p, fields.last().unwrap().parse().unwrap())
}

/// The JSONL records, and the class index LibEMG should get for each (−1 when nothing was
/// decided; a `rest` class when the model has one).
fn expected(dir: &Path, classes: &[String]) -> (Vec<serde_json::Value>, Vec<f64>) {
    let text = std::fs::read_to_string(dir.join("d.jsonl")).unwrap();
    let records: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let index = |name: &str| {
        classes
            .iter()
            .position(|c| c == name)
            .map_or(-1.0, |i| i as f64)
    };
    let want = records
        .iter()
        .map(|r| match r["smoothing"].as_str().unwrap() {
            "class" => index(r["class"].as_str().unwrap()),
            "rest" => index("rest"),
            _ => -1.0,
        })
        .collect();
    (records, want)
}

fn classes(model: &Path) -> Vec<String> {
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(model).unwrap()).unwrap();
    m["classes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap().to_string())
        .collect()
}

/// Rejections too: decisions below this confidence are sent as −1.
fn config(dir: &Path) -> std::path::PathBuf {
    let p = dir.join("stream.toml");
    std::fs::write(&p, "[stream]\nreject_below = 0.6\n").unwrap();
    p
}

#[test]
fn a_libemg_tcp_listener_gets_every_decision_in_order() {
    let dir = tempfile::tempdir().unwrap();
    let model = common::quick_model(dir.path());
    let names = classes(&model);
    let rec = dir.path().join("rec.csv");
    let o = Command::new(BIN)
        .args(["simulate-emg", "--trials", "4", "--out"])
        .arg(&rec)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for form in ["", ",probabilities"] {
        let mut child = Command::new(BIN)
            .args(["stream", "--model"])
            .arg(&model)
            .arg("--input")
            .arg(&rec)
            .args(["--speed", "max", "--config"])
            .arg(config(dir.path()))
            .arg("--decisions")
            .arg(dir.path().join("d.jsonl"))
            .args(["--decisions", &format!("libemg+tcp:127.0.0.1:0{form}")])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // The stream says where it listens, and waits for its listener before it starts.
        let mut err = BufReader::new(child.stderr.take().unwrap());
        let mut line = String::new();
        let addr = loop {
            line.clear();
            assert!(
                err.read_line(&mut line).unwrap() > 0,
                "no listening address"
            );
            if let Some(rest) = line.split("connect to ").nth(1) {
                break rest.trim().trim_end_matches('…').to_string();
            }
        };
        let conn = TcpStream::connect(&addr).unwrap();
        conn.set_read_timeout(Some(Duration::from_secs(60)))
            .unwrap();
        let messages: Vec<String> = BufReader::new(conn).lines().map(|l| l.unwrap()).collect();
        let status = child.wait().unwrap();
        let mut rest = String::new();
        std::io::Read::read_to_string(&mut err, &mut rest).unwrap();
        assert!(status.success(), "{rest}");
        let (records, want) = expected(dir.path(), &names);
        assert!(records.len() > 100, "{} decisions", records.len());
        assert_eq!(messages.len(), records.len(), "every decision{form}");
        assert!(want.contains(&-1.0), "some decisions rejected: {want:?}");
        if form.is_empty() {
            let got: Vec<f64> = messages.iter().map(|m| prediction(m)).collect();
            assert_eq!(got, want, "the class indices, in order");
        } else {
            for (m, r) in messages.iter().zip(&records) {
                let (p, t) = probabilities(m, names.len());
                assert!(t > 1.7e9, "a timestamp: {m}");
                if let Some(class) = r["class"].as_str().filter(|c| !c.is_empty()) {
                    let i = names.iter().position(|c| c == class).unwrap();
                    let conf = r["confidence"].as_f64().unwrap();
                    assert!((p[i] - conf).abs() <= 0.005 + 1e-9, "{m} vs {r}");
                    let sum: f64 = p.iter().sum();
                    assert!((sum - 1.0).abs() <= 0.005 * names.len() as f64, "{m}");
                }
            }
        }
    }
}

#[test]
fn libemg_udp_listeners_get_both_forms_in_real_time() {
    let dir = tempfile::tempdir().unwrap();
    let model = common::quick_model(dir.path());
    let names = classes(&model);
    let rec = dir.path().join("rec.csv");
    // 6 classes × 1 trial × 1 s: six seconds in real time.
    let o = Command::new(BIN)
        .args(["simulate-emg", "--trials", "1", "--trial-s", "1.0", "--out"])
        .arg(&rec)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let listen = || {
        let s = UdpSocket::bind("127.0.0.1:0").unwrap();
        s.set_read_timeout(Some(Duration::from_millis(1500)))
            .unwrap();
        s
    };
    let (pred, prob) = (listen(), listen());
    let (pa, qa) = (pred.local_addr().unwrap(), prob.local_addr().unwrap());
    let collect = |s: UdpSocket| {
        std::thread::spawn(move || {
            let mut got = Vec::new();
            let mut buf = [0u8; 1024];
            while let Ok(n) = s.recv(&mut buf) {
                got.push(String::from_utf8(buf[..n].to_vec()).unwrap());
            }
            got
        })
    };
    let (pt, qt) = (collect(pred), collect(prob));
    let o = Command::new(BIN)
        .args(["stream", "--model"])
        .arg(&model)
        .arg("--input")
        .arg(&rec)
        .arg("--config")
        .arg(config(dir.path()))
        .arg("--decisions")
        .arg(dir.path().join("d.jsonl"))
        .args(["--decisions", &format!("libemg+udp:{pa}")])
        .args(["--decisions", &format!("libemg+udp:{qa},probabilities")])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        out.contains("LibEMG class indices (the model's order): 0 "),
        "the class order is printed: {out}"
    );
    let (preds, probs) = (pt.join().unwrap(), qt.join().unwrap());
    let (records, want) = expected(dir.path(), &names);
    assert!(records.len() > 20, "{} decisions", records.len());
    let got: Vec<f64> = preds.iter().map(|m| prediction(m)).collect();
    assert_eq!(got, want, "one datagram per decision, in order");
    assert!(
        preds.iter().all(|m| m.ends_with('\n')),
        "LibEMG's predictions end a line"
    );
    assert_eq!(probs.len(), records.len());
    for m in &probs {
        let (p, _) = probabilities(m, names.len());
        assert_eq!(p.len(), names.len());
        assert!(
            !m.ends_with('\n'),
            "LibEMG's UDP probabilities have no newline: {m:?}"
        );
    }
}
