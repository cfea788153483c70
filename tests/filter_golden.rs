//! The causal filters of `[signal]` against scipy: `signal.butter(..., output='sos')` and
//! `signal.iirnotch` designs run by `signal.sosfilt` from zero state (fixtures by
//! tests/golden/gen_filters.py), on synthetic signals and on a UCI DB1 trial.

use crate::common;
use common::floats;
use myograsp::io::Dataset;
use myograsp::signal::FilterConfig;
use serde_json::Value;

fn config(case: &Value) -> FilterConfig {
    FilterConfig {
        notch_hz: case["notch_hz"].as_f64(),
        notch_harmonics: case["notch_harmonics"].as_u64().unwrap() as usize,
        notch_q: case["notch_q"].as_f64().unwrap(),
        bandpass_hz: case["bandpass_hz"]
            .as_array()
            .map(|b| [b[0].as_f64().unwrap(), b[1].as_f64().unwrap()]),
        bandpass_order: case["bandpass_order"].as_u64().unwrap() as usize,
    }
}

/// Largest |got − want| over the output's peak magnitude.
fn relative_error(got: &[f64], want: &[f64]) -> f64 {
    assert_eq!(got.len(), want.len());
    let peak = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    got.iter()
        .zip(want)
        .map(|(g, w)| (g - w).abs())
        .fold(0.0f64, f64::max)
        / peak
}

fn doc() -> Value {
    let text = std::fs::read_to_string("tests/golden/filters.json").expect("fixture present");
    serde_json::from_str(&text).expect("fixture is JSON")
}

#[test]
fn the_cascade_matches_scipy_sosfilt_on_every_case() {
    let doc = doc();
    let cases = doc["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 5);
    for case in cases {
        let name = case["name"].as_str().unwrap();
        let fs = case["fs"].as_f64().unwrap();
        let design = config(case).design(fs).unwrap().expect("a filter is set");
        assert_eq!(
            design.sections().len() as u64,
            case["sections"].as_u64().unwrap(),
            "{name}: section count"
        );
        let mut state = design.state(1);
        let got: Vec<f64> = floats(&case["input"])
            .into_iter()
            .map(|x| {
                let mut f = [x];
                state.process(&mut f);
                f[0]
            })
            .collect();
        let err = relative_error(&got, &floats(&case["output"]));
        assert!(err < 1e-12, "{name}: relative error {err:e}");
    }
}

#[test]
fn a_filtered_uci_trial_matches_scipy_and_a_dataset_is_filtered_once() {
    if !common::real_data("../shared/datasets/uci-semg-db1/female_1.mat") {
        return;
    }
    let doc = doc();
    let uci = &doc["uci"];
    let mut data = Dataset::load(
        "../shared/datasets/uci-semg-db1/female_1.mat".as_ref(),
        None,
    )
    .unwrap();
    let raw = data.trials[0].samples.clone();
    let filters = config(uci);
    myograsp::signal::filter::apply(&mut data, &filters).unwrap();
    let t = &data.trials[0];
    assert_eq!((t.label.as_str(), t.trial), ("cyl", 0));
    let got: Vec<f64> = t.samples.column(0).to_vec();
    let err = relative_error(&got, &floats(&uci["output"]));
    assert!(err < 1e-12, "relative error {err:e}");
    assert_ne!(t.samples, raw);
    // A second apply with the same settings changes nothing; other settings are refused.
    let once = t.samples.clone();
    myograsp::signal::filter::apply(&mut data, &filters).unwrap();
    assert_eq!(data.trials[0].samples, once);
    let other = FilterConfig {
        notch_hz: Some(60.0),
        ..filters
    };
    let e = myograsp::signal::filter::apply(&mut data, &other).unwrap_err();
    assert!(e.to_string().contains("already filtered"), "{e}");
}
