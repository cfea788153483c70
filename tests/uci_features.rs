//! The feature table of the real UCI sEMG DB1 recordings against an independent
//! NumPy/PyWavelets computation (tests/golden/uci_features.py, every 97th window).

use crate::common;

use std::collections::HashMap;
use std::path::Path;

use myograsp::config::Config;
use myograsp::features::FeatureTable;
use myograsp::io::Dataset;

const DATA: &str = "../shared/datasets/uci-semg-db1";

#[test]
fn uci_feature_table_matches_the_python_reference() {
    if !common::real_data(DATA) {
        return;
    }
    let cfg = Config::default();
    let data = Dataset::load(Path::new(DATA), None).expect("UCI DB1 under ../shared/datasets");
    assert_eq!(data.trials.len(), 900);
    assert_eq!(data.channels, 2);
    let table = FeatureTable::compute(&data, &cfg.signal, &cfg.features).unwrap();
    assert_eq!(table.windows.len(), 21_600);
    assert_eq!(table.values.ncols(), 70);

    let mut index = HashMap::new();
    for (row, w) in table.windows.iter().enumerate() {
        let t = &data.trials[w.trial_index];
        index.insert(
            format!("{},{},{},{}", t.subject, t.trial, t.label, w.start),
            row,
        );
    }
    let mut rd = csv::Reader::from_path("tests/golden/uci_features_sample.csv").unwrap();
    let header: Vec<String> = rd.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(&header[4..], table.names.as_slice());
    let mut checked = 0;
    for rec in rd.records() {
        let rec = rec.unwrap();
        let key = format!("{},{},{},{}", &rec[0], &rec[1], &rec[2], &rec[3]);
        let row = *index
            .get(&key)
            .unwrap_or_else(|| panic!("window {key} missing"));
        for (j, name) in table.names.iter().enumerate() {
            let want: f64 = rec[4 + j].parse().unwrap();
            let got = table.values[[row, j]];
            if name.ends_with(".zc") || name.ends_with(".tp") {
                assert_eq!(got, want, "{key} {name}");
            } else {
                let err = (got - want).abs() / want.abs().max(1e-9);
                assert!(err <= 1e-6, "{key} {name}: {got} vs {want}");
            }
        }
        checked += 1;
    }
    assert!(checked >= 200, "only {checked} reference rows");
}
