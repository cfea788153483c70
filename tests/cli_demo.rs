//! The README's first command: `myograsp demo` runs the whole chain on generated data.

use std::process::Command;

#[test]
fn demo_runs_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_myograsp"))
        .args(["demo", "--dir"])
        .arg(dir.path())
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("360 decisions"), "{text}");
    let acc: f64 = text
        .split("window accuracy against the recording's labels: ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|v| v.parse().ok())
        .expect("accuracy line");
    assert!(
        acc >= 60.0,
        "streamed accuracy {acc} % on the unseen simulated session"
    );
    let log = std::fs::read_to_string(dir.path().join("hand_commands.log")).unwrap();
    let lines: Vec<&str> = log.lines().collect();
    assert_eq!(
        lines.len(),
        361,
        "one command per decision, then the safe state"
    );
    assert!(lines.contains(&">>HGrestZ"), "rest segments open the hand");
    assert!(lines[..360].iter().all(|l| l.starts_with(">>HG")));
    assert_eq!(lines[360], ">>HCOF", "the stream's end stops every finger");
    assert_eq!(
        std::fs::read_to_string(dir.path().join("decisions.jsonl"))
            .unwrap()
            .lines()
            .count(),
        360
    );

    // The demo's session, with its rest segments, evaluates with the demo's model: rest
    // windows are not scored (the model has no rest class), and eval says so.
    let out = Command::new(env!("CARGO_BIN_EXE_myograsp"))
        .arg("eval")
        .arg("--model")
        .arg(dir.path().join("model.json"))
        .arg("--data")
        .arg(dir.path().join("session.csv"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        text.contains("120 windows of rest segments are not scored")
            && text.contains("240 windows scored"),
        "{text}"
    );
}
