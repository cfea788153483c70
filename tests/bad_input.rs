//! Every reader turns bad input into an error that names the file (and the place), never a
//! panic.

use std::path::{Path, PathBuf};

use myograsp::config::Config;
use myograsp::io::mat::{write_mat, MatArray};
use myograsp::io::Dataset;

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

fn err_of(path: &Path) -> String {
    match Dataset::load(path, None) {
        Ok(_) => panic!("{} loaded but should not", path.display()),
        Err(e) => e.to_string(),
    }
}

fn uci(arrays: &[(&str, usize, usize, f64)]) -> Vec<u8> {
    let arrays: Vec<MatArray> = arrays
        .iter()
        .map(|&(name, r, c, v)| MatArray {
            name: name.into(),
            dims: vec![r, c],
            data: (0..r * c).map(|i| v + (i % 7) as f64 * 0.01).collect(),
        })
        .collect();
    write_mat(&arrays)
}

#[test]
fn missing_file() {
    let err = err_of(Path::new("/nonexistent/female_9.mat"));
    assert!(err.contains("female_9.mat"), "{err}");
}

#[test]
fn unknown_layout_and_empty_directory() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "notes.txt", b"hello");
    assert!(err_of(&p).contains("unknown recording layout"));
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let err = err_of(&empty);
    assert!(
        err.contains("empty") && err.contains("no .mat, .csv, .edf or .bdf"),
        "{err}"
    );
    let p = write(dir.path(), "other.mat", &uci(&[("emg", 3, 10, 0.0)]));
    let err = err_of(&p);
    assert!(err.contains("other.mat") && err.contains("_ch<k>"), "{err}");
}

#[test]
fn truncated_and_corrupt_mat() {
    let dir = tempfile::tempdir().unwrap();
    let good = uci(&[("cyl_ch1", 3, 200, 0.1), ("cyl_ch2", 3, 200, 0.2)]);
    let p = write(dir.path(), "cut.mat", &good[..good.len() - 100]);
    let err = err_of(&p);
    assert!(
        err.contains("cut.mat") && err.contains("truncated"),
        "{err}"
    );
    let p = write(dir.path(), "tiny.mat", &good[..50]);
    assert!(err_of(&p).contains("tiny.mat"));
    let mut bad = good.clone();
    bad[126] = b'X';
    let p = write(dir.path(), "junk.mat", &bad);
    assert!(err_of(&p).contains("junk.mat: byte 126"));
}

#[test]
fn mat_shapes_channels_and_nan() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(
        dir.path(),
        "ragged.mat",
        &uci(&[("cyl_ch1", 3, 200, 0.1), ("cyl_ch2", 3, 199, 0.2)]),
    );
    let err = err_of(&p);
    assert!(
        err.contains("ragged.mat") && err.contains("cyl_ch2"),
        "{err}"
    );
    let p = write(
        dir.path(),
        "chans.mat",
        &uci(&[
            ("cyl_ch1", 3, 200, 0.1),
            ("cyl_ch2", 3, 200, 0.2),
            ("tip_ch1", 3, 200, 0.1),
        ]),
    );
    let err = err_of(&p);
    assert!(err.contains("chans.mat") && err.contains("tip"), "{err}");
    let mut arrays = vec![MatArray {
        name: "cyl_ch1".into(),
        dims: vec![2, 5],
        data: vec![0.0; 10],
    }];
    arrays[0].data[7] = f64::NAN; // column-major: row 1, sample 3
    let p = write(dir.path(), "nan.mat", &write_mat(&arrays));
    let err = err_of(&p);
    assert!(
        err.contains("nan.mat") && err.contains("trial row 1, sample 3") && err.contains("NaN"),
        "{err}"
    );
}

#[test]
fn mat_files_with_different_channel_counts() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "a.mat",
        &uci(&[("cyl_ch1", 2, 200, 0.1), ("cyl_ch2", 2, 200, 0.1)]),
    );
    write(dir.path(), "b.mat", &uci(&[("cyl_ch1", 2, 200, 0.1)]));
    let err = err_of(dir.path());
    assert!(err.contains("b.mat") && err.contains("1 channels"), "{err}");
}

#[test]
fn csv_errors_name_file_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let cases: &[(&str, &str, &str)] = &[
        ("empty.csv", "", "empty recording"),
        ("nofs.csv", "label,ch1\ncyl,0.1\n", "fs_hz"),
        ("badfs.csv", "# fs_hz: fast\nlabel,ch1\n", "line 1"),
        (
            "ragged.csv",
            "# fs_hz: 500\nlabel,ch1,ch2\ncyl,0.1,0.2\ncyl,0.1\n",
            "line 4",
        ),
        (
            "nan.csv",
            "# fs_hz: 500\nlabel,ch1,ch2\ncyl,0.1,NaN\n",
            "line 3, column 3 (`ch2`)",
        ),
        (
            "inf.csv",
            "# fs_hz: 500\nlabel,ch1\ncyl,inf\n",
            "line 3, column 2",
        ),
        (
            "text.csv",
            "# fs_hz: 500\nlabel,ch1\ncyl,abc\n",
            "`abc` is not a number",
        ),
        (
            "nochan.csv",
            "# fs_hz: 500\nlabel,trial\n",
            "no channel columns",
        ),
        ("dup.csv", "# fs_hz: 500\nch1,ch1\n", "appears twice"),
        ("nodata.csv", "# fs_hz: 500\nlabel,ch1\n", "no samples"),
        (
            "trial.csv",
            "# fs_hz: 500\ntrial,label,ch1\nx,cyl,0.1\n",
            "not a trial number",
        ),
        (
            "split.csv",
            "# fs_hz: 500\ntrial,label,ch1\n0,cyl,0.1\n1,cyl,0.1\n0,cyl,0.1\n",
            "continues after",
        ),
    ];
    for (name, text, want) in cases {
        let p = write(dir.path(), name, text.as_bytes());
        let err = err_of(&p);
        assert!(err.contains(name), "{name}: {err}");
        assert!(err.contains(want), "{name}: `{err}` lacks `{want}`");
    }
    // A stated rate that disagrees with --fs.
    let p = write(dir.path(), "rate.csv", b"# fs_hz: 1000\nch1\n0.1\n");
    let err = Dataset::load(&p, Some(500.0)).unwrap_err().to_string();
    assert!(err.contains("rate.csv") && err.contains("1000"), "{err}");
}

#[test]
fn csv_and_mat_channel_counts_must_agree_in_a_directory() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "a.csv",
        b"# fs_hz: 500\nlabel,ch1,ch2\ncyl,0.1,0.2\n",
    );
    write(dir.path(), "b.csv", b"# fs_hz: 500\nlabel,ch1\ncyl,0.1\n");
    let err = err_of(dir.path());
    assert!(err.contains("b.csv"), "{err}");
}

#[test]
fn config_errors_name_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    // Out of range: refused at load, naming the file, the line and the field.
    let p = write(dir.path(), "cfg.toml", b"[signal]\nwindow_ms = -5\n");
    let err = Config::load(&p).unwrap_err().to_string();
    assert!(
        err.contains("cfg.toml: line 2") && err.contains("signal.window_ms"),
        "{err}"
    );
    let p = write(dir.path(), "typo.toml", b"[signal]\nwindow = 5\n");
    let err = Config::load(&p).unwrap_err().to_string();
    assert!(err.contains("typo.toml: line 2"), "{err}");
}

#[test]
fn a_uci_channel_numbered_zero_is_refused_not_dropped() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(
        dir.path(),
        "zero.mat",
        &uci(&[
            ("cyl_ch0", 2, 200, 0.1),
            ("cyl_ch1", 2, 200, 0.1),
            ("cyl_ch2", 2, 200, 0.1),
        ]),
    );
    let err = err_of(&p);
    assert!(
        err.contains("zero.mat") && err.contains("`cyl_ch0`") && err.contains("numbered from 1"),
        "{err}"
    );
}
