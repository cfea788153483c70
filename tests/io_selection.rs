//! `[io] channels` and `[io] class_names` on the formats other than EDF (whose selection is
//! tested in tests/edf.rs): a CSV recording and a continuous MAT file.

use std::path::PathBuf;

use myograsp::io::Dataset;

use crate::common::io_config as io;

#[test]
fn csv_channels_are_chosen_by_name_or_index_and_numbered_classes_named() {
    let dir = tempfile::tempdir().unwrap();
    let p: PathBuf = dir.path().join("r.csv");
    let mut text = String::from("# fs_hz: 100\nlabel,EMG1,stim,EMG2\n");
    for i in 0..40 {
        let label = if i < 20 { 1 } else { 2 };
        text.push_str(&format!("{label},{}.5,9,{}\n", i, -i));
    }
    std::fs::write(&p, text).unwrap();
    let d = Dataset::load_all(
        std::slice::from_ref(&p),
        None,
        &io("[io]\nchannels = [\"EMG2\", 1]\nclass_names = { 1 = \"rest\", 2 = \"power\" }"),
    )
    .unwrap();
    assert_eq!(d.channels, 2);
    assert_eq!(d.channel_labels, ["EMG2", "EMG1"]);
    assert_eq!(d.trials[0].samples.row(3).to_vec(), [-3.0, 3.5]);
    assert_eq!(d.classes, ["rest", "power"]);
    assert_eq!(d.trials[1].label, "power");
    let e = Dataset::load_all(
        std::slice::from_ref(&p),
        None,
        &io("[io]\nchannels = [\"EMG3\"]"),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("r.csv") && e.contains("`EMG3`") && e.contains("`stim`"),
        "{e}"
    );
    let e = Dataset::load_all(std::slice::from_ref(&p), None, &io("[io]\nchannels = [4]"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("channel 4") && e.contains("has 3"), "{e}");
}

#[test]
fn continuous_mat_channels_are_chosen_by_index_and_the_rest_label_follows_its_name() {
    use myograsp::io::mat::{write_mat, MatArray};
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("u.mat");
    let n = 600;
    let emg = MatArray {
        name: "emg".into(),
        dims: vec![n, 3],
        data: (0..3 * n).map(|i| (i % 97) as f64).collect(),
    };
    let relabel = MatArray {
        name: "relabel".into(),
        dims: vec![n, 1],
        data: (0..n).map(|i| if i < 300 { 1.0 } else { 2.0 }).collect(),
    };
    std::fs::write(&p, write_mat(&[emg, relabel])).unwrap();
    let d = Dataset::load_all(
        std::slice::from_ref(&p),
        Some(100.0),
        &io("[io]\nchannels = [3, 1]\nclass_names = { 1 = \"rest\", 2 = \"power\" }"),
    )
    .unwrap();
    assert_eq!(d.channel_labels, ["ch3", "ch1"]);
    assert_eq!(d.classes, ["rest", "power"]);
    // UniBo's rest is class 1: under its name.
    assert_eq!(d.rest_label.as_deref(), Some("rest"));
}
