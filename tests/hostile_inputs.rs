//! The hostile inputs of issue 15, each through the `myograsp` binary: a clear error naming
//! the place and exit code 1 (never a panic's 101 or an abort's 134), or a flagged window.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_myograsp");

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

fn refused(out: &Output, wants: &[&str]) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "exit {:?}: {err}", out.status);
    for w in wants {
        assert!(err.contains(w), "`{w}` not in: {err}");
    }
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `myograsp stream --input -` with `text` on its standard input.
fn stream_stdin(model: &Path, text: &str) -> Output {
    use std::io::Write;
    let mut child = Command::new(BIN)
        .args([
            "stream",
            "--model",
            s(model),
            "--input",
            "-",
            "--speed",
            "max",
        ])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The stream may refuse before reading it all: a broken pipe is its answer, not ours.
    let _ = child.stdin.take().unwrap().write_all(text.as_bytes());
    child.wait_with_output().unwrap()
}

fn train(data: &Path, cfg: &Path, out: &Path) -> Output {
    run(&[
        "train",
        "--data",
        s(data),
        "--config",
        s(cfg),
        "--out",
        s(out),
    ])
}

/// A small two-class CSV recording: `prefix`, then `# fs_hz: 500` unless the prefix ends
/// in a header marker `|`, then `header`, then rows (one of them holding `sample`).
fn csv(dir: &Path, name: &str, prefix: &str, header: &str, sample: &str) -> PathBuf {
    let mut text = match prefix.strip_suffix('|') {
        Some(p) => format!("{p}{header}\n"),
        None => format!("{prefix}# fs_hz: 500\n{header}\n"),
    };
    for t in 0..4 {
        for (k, l) in ["a", "b"].iter().enumerate() {
            for i in 0..300 {
                let v = if i == 7 && t == 0 && k == 0 {
                    sample.to_string()
                } else {
                    format!("{}", ((i * (k + 3)) % 17) as f64 / 10.0 - 0.8)
                };
                text.push_str(&format!("{t},{l},{v},{}\n", (i % 5) as f64 / 7.0));
            }
        }
    }
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn a_huge_finite_sample_is_refused_in_files() {
    let dir = tempfile::tempdir().unwrap();
    let p = csv(dir.path(), "big.csv", "", "trial,label,ch1,ch2", "1e308");
    let out = dir.path().join("f.csv");
    refused(
        &run(&["features", "--data", s(&p), "--out", s(&out)]),
        &["big.csv", "line 10", "1e308", "beyond"],
    );
}

#[test]
fn a_bom_or_quoted_header_is_read_as_csv() {
    let dir = tempfile::tempdir().unwrap();
    for (name, prefix, header) in [
        ("bom.csv", "\u{feff}", "trial,label,ch1,ch2"),
        ("quoted.csv", "", "\"trial\",\"label\",ch1,ch2"),
        // The BOM before the header itself, with no metadata line first.
        ("bomheader.csv", "\u{feff}|", "trial,label,ch1,ch2"),
    ] {
        let p = csv(dir.path(), name, prefix, header, "0.1");
        let out = dir.path().join("f.csv");
        let o = run(&["features", "--data", s(&p), "--fs", "500", "--out", s(&out)]);
        assert!(
            o.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let f = std::fs::read_to_string(&out).unwrap();
        let head = f.lines().next().unwrap();
        // Two channels: a trial column read as a channel would make a third.
        assert!(
            head.contains(".ch2.") && !head.contains(".ch3."),
            "{name}: the trial column became a channel: {head}"
        );
    }
    // Duplicate metadata is an error, not "the last wins".
    let p = csv(
        dir.path(),
        "dup.csv",
        "# fs_hz: 1000\n",
        "trial,label,ch1,ch2",
        "0.1",
    );
    refused(
        &run(&[
            "features",
            "--data",
            s(&p),
            "--out",
            s(&dir.path().join("f.csv")),
        ]),
        &["dup.csv", "line 2", "given twice"],
    );
}

#[test]
fn bad_configuration_values_are_refused_at_load() {
    let dir = tempfile::tempdir().unwrap();
    let data = csv(dir.path(), "r.csv", "", "trial,label,ch1,ch2", "0.1");
    for (text, field) in [
        (
            "[stream]\nmajority_vote = 100000000000\n",
            "stream.majority_vote",
        ),
        ("[grid]\neps = 0.0\n", "grid.eps"),
        ("[signal]\nfs_hz = nan\n", "signal.fs_hz"),
        (
            "[hand.labels]\na = \"\\n>>HTa1023,1023,1023Z\\n\"\n",
            "hand.labels",
        ),
    ] {
        let cfg = dir.path().join("c.toml");
        std::fs::write(&cfg, text).unwrap();
        let out = dir.path().join("m.json");
        refused(&train(&data, &cfg, &out), &["c.toml", field]);
    }
}

#[test]
fn absurd_model_values_and_duplicated_machines_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let data = csv(dir.path(), "r.csv", "", "trial,label,ch1,ch2", "0.1");
    let cfg = dir.path().join("c.toml");
    std::fs::write(
        &cfg,
        "[features]\nset = \"hudgins\"\n[model]\nreduction = \"none\"\n[grid]\npreset = \"custom\"\nlog2_c = [1.0]\nlog2_gamma = [-3.0]\nfolds = 2\neval_folds = 2\n",
    )
    .unwrap();
    let model = dir.path().join("m.json");
    let o = train(&data, &cfg, &model);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&model).unwrap();
    let base: serde_json::Value = serde_json::from_str(&text).unwrap();
    type Edit = fn(&mut serde_json::Value);
    let edits: [(&str, Edit, &str); 5] = [
        (
            "mvc",
            |v| v["calibrations"][0]["mvc"][0] = 1e-300.into(),
            "MVC",
        ),
        (
            "gamma",
            |v| v["classifier"]["svm"]["gamma"] = 1e308.into(),
            "gamma",
        ),
        (
            "coef",
            |v| v["classifier"]["svm"]["machines"][0]["coef"][0] = 1e308.into(),
            "outside the box",
        ),
        (
            "sv",
            |v| v["classifier"]["svm"]["support_vectors"][0] = 1e300.into(),
            "support vector",
        ),
        (
            "dup",
            |v| {
                // Three classes would be needed for a missing pair; with two, a second copy
                // of the only machine is one too many.
                let m = v["classifier"]["svm"]["machines"][0].clone();
                v["classifier"]["svm"]["machines"]
                    .as_array_mut()
                    .unwrap()
                    .push(m);
            },
            "machines",
        ),
    ];
    for (name, edit, want) in edits {
        let mut v = base.clone();
        edit(&mut v);
        let p = dir.path().join(format!("{name}.json"));
        std::fs::write(&p, v.to_string()).unwrap();
        refused(
            &run(&["eval", "--model", s(&p), "--data", s(&data)]),
            &[&format!("{name}.json"), want],
        );
    }
    // A stream into a hand refuses a class that no grasp of the library names, before it
    // sends anything.
    let cmds = dir.path().join("cmds.log");
    refused(
        &run(&[
            "stream",
            "--model",
            s(&model),
            "--input",
            s(&data),
            "--speed",
            "max",
            "--hand",
            &format!("file:{}", s(&cmds)),
        ]),
        &["hand.labels", "not a grasp"],
    );
    // Standard input states its rate; a stream at another rate is refused.
    let text = std::fs::read_to_string(&data).unwrap();
    let out = stream_stdin(&model, &text.replacen("fs_hz: 500", "fs_hz: 1000", 1));
    refused(&out, &["<stdin>", "1000 Hz"]);
    // A subject the input names and the model does not hold is refused, as --subject is.
    let out = stream_stdin(
        &model,
        &text.replacen("# fs_hz: 500", "# fs_hz: 500\n# subject: nobody", 1),
    );
    refused(&out, &["`nobody`", "--subject"]);
}

#[test]
fn an_output_that_names_an_input_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let data = csv(dir.path(), "r.csv", "", "trial,label,ch1,ch2", "0.1");
    let same = dir.path().join(".").join("r.csv");
    refused(
        &run(&["features", "--data", s(&data), "--out", s(&same)]),
        &["--out", "inputs"],
    );
    refused(
        &run(&[
            "train",
            "--data",
            s(dir.path()),
            "--out",
            s(&dir.path().join("m.json")),
        ]),
        &["--out", "inside one"],
    );
    // Nothing was overwritten.
    assert!(std::fs::read_to_string(&data)
        .unwrap()
        .starts_with("# fs_hz: 500"));
}

#[test]
fn two_outputs_naming_one_file_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.log");
    let other = dir.path().join(".").join("x.log");
    // Refused before the model is read: nothing is written.
    refused(
        &run(&[
            "stream",
            "--model",
            s(&dir.path().join("m.json")),
            "--input",
            "-",
            "--decisions",
            s(&out),
            "--hand",
            &format!("file:{}", s(&other)),
        ]),
        &["--hand", "also the file of --decisions"],
    );
    assert!(!out.exists());
}
