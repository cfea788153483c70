//! The SVG figures as a reader meets them: `sim --plot` names its axes, numbers its ticks and
//! names the fingers, the set point and the contacts; `myograsp plot` draws a recording with
//! its labels and a stream's decisions, and refuses a broken decisions file by line.

use std::path::Path;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_myograsp");

/// The texts of an SVG's `<text>` elements (plotters writes each on its own line).
fn texts(svg: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut lines = svg.lines();
    while let Some(l) = lines.next() {
        if l.starts_with("<text") {
            if let Some(t) = lines.next() {
                out.push(t.trim().to_string());
            }
        }
    }
    out
}

fn run(args: &[&str]) -> std::process::Output {
    let o = Command::new(BIN).args(args).output().unwrap();
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

#[test]
fn a_grasp_plot_has_numbered_ticks_and_names_fingers_set_point_and_contacts() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("power.svg");
    run(&["sim", "--grasp", "power", "--plot", p.to_str().unwrap()]);
    let svg = std::fs::read_to_string(&p).unwrap();
    let t = texts(&svg);
    for want in [
        "time (ms)",
        "joint angle (°)",
        "fingertip force (N)",
        "thumb",
        "set point 3.0 N",
        "contact",
        "MCP (joint 1)",
        "PIP (joint 2)",
        "DIP (joint 3)",
        "100",
        "500",
        "2.5",
    ] {
        assert!(t.iter().any(|x| x == want), "no `{want}` in {t:?}");
    }
    // The four long fingers follow the same curves in a power grasp: named together, once.
    assert!(
        t.iter().any(|x| x == "index = middle = ring = little"),
        "{t:?}"
    );
    // One contact mark per drawn finger group.
    assert_eq!(
        svg.matches("<circle").count(),
        2 + 1,
        "two marks and the legend's"
    );

    let p = dir.path().join("precision.svg");
    run(&["sim", "--grasp", "precision", "--plot", p.to_str().unwrap()]);
    let t = texts(&std::fs::read_to_string(&p).unwrap());
    assert!(
        t.iter().any(|x| x == "index") && t.iter().any(|x| x == "thumb"),
        "{t:?}"
    );
    assert!(
        t.iter()
            .any(|x| x.contains("not moving (not drawn): middle, ring, little")),
        "{t:?}"
    );
}

#[test]
fn a_recording_plot_shows_labels_and_decisions_and_refuses_broken_decisions() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    run(&[
        "simulate-emg",
        "--out",
        &d("rec.csv"),
        "--trials",
        "4",
        "--rest-s",
        "1",
    ]);
    let cfg = dir.path().join("c.toml");
    std::fs::write(
        &cfg,
        "[grid]\npreset = \"custom\"\nlog2_c = [3.0]\nlog2_gamma = [-5.0]\nfolds = 2\neval_folds = 2\n",
    )
    .unwrap();
    run(&[
        "train",
        "--data",
        &d("rec.csv"),
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        &d("m.json"),
    ]);
    run(&[
        "stream",
        "--model",
        &d("m.json"),
        "--input",
        &d("rec.csv"),
        "--speed",
        "max",
        "--decisions",
        &d("d.jsonl"),
    ]);
    let n = std::fs::read_to_string(d("d.jsonl"))
        .unwrap()
        .lines()
        .count();
    run(&[
        "plot",
        "--data",
        &d("rec.csv"),
        "--decisions",
        &d("d.jsonl"),
        "--out",
        &d("rec.svg"),
    ]);
    let svg = std::fs::read_to_string(d("rec.svg")).unwrap();
    let t = texts(&svg);
    for want in [
        "true label",
        "decided",
        "time (s)",
        "ch1",
        "ch2",
        "rest",
        "invalid / rejected",
    ] {
        assert!(t.iter().any(|x| x == want), "no `{want}` in {t:?}");
    }
    assert!(
        t.iter()
            .any(|x| x.ends_with(&format!(" · {n} decisions from d.jsonl"))),
        "{t:?}"
    );
    // Every class in the legend.
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d("m.json")).unwrap()).unwrap();
    for c in m["classes"].as_array().unwrap() {
        assert!(
            t.iter().any(|x| x == c.as_str().unwrap()),
            "no class {c} in {t:?}"
        );
    }
    // A time range: only part of the recording.
    run(&[
        "plot",
        "--data",
        &d("rec.csv"),
        "--start-s",
        "2",
        "--seconds",
        "3",
        "--out",
        &d("part.svg"),
    ]);
    let t = texts(&std::fs::read_to_string(d("part.svg")).unwrap());
    assert!(t.iter().any(|x| x.contains("2.0–5.0 s of")), "{t:?}");

    // Broken decision files: named with the line.
    let text = std::fs::read_to_string(d("d.jsonl")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    for (name, body, want) in [
        (
            "junk.jsonl",
            format!("{}\n{{not json\n", lines[0]),
            "line 2",
        ),
        (
            "order.jsonl",
            format!("{}\n{}\n", lines[1], lines[0]),
            "out of order",
        ),
        (
            "field.jsonl",
            "{\"class\":\"a\"}\n".to_string(),
            "window_end_sample",
        ),
        // Decisions of another recording: past its last sample, or of classes it lacks.
        (
            "longer.jsonl",
            "{\"window_end_sample\":99999999,\"class\":\"rest\"}\n".to_string(),
            "come from another recording",
        ),
        (
            "classes.jsonl",
            "{\"window_end_sample\":200,\"class\":\"flexion\"}\n".to_string(),
            "no decided class (flexion) is among the recording's classes",
        ),
    ] {
        let p = dir.path().join(name);
        std::fs::write(&p, body).unwrap();
        let o = Command::new(BIN)
            .args(["plot", "--data", &d("rec.csv"), "--decisions"])
            .arg(&p)
            .args(["--out", &d("x.svg")])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{name}: {err}");
        assert!(err.contains(want) && err.contains(name), "{name}: {err}");
    }
    assert!(!Path::new(&d("x.svg")).exists());
}
