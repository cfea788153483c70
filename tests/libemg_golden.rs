//! The feature registry against LibEMG itself (fixtures by tests/golden/gen_libemg.py: LibEMG
//! 2.0.3's `FeatureExtractor` on conditioned UCI DB1 and myo-armband windows, with default and
//! changed parameters, and on edge windows: a constant, silence with spikes, coarse steps
//! with ties and zeros, at 1000 Hz and 77 samples) and EEG band power against
//! `scipy.signal.periodogram`. Counts must be
//! equal; continuous values within 1e-9 relative (of at least 1e-3: conditioned values are
//! of order 0.01 to 1, and a difference that is 0 here may be 1e-17 there); where LibEMG gives NaN or ±inf, myograsp
//! gives 0 (as LibEMG's `fix_feature_errors=True`).

use myograsp::features::registry::{LibemgParams, RegistryFeatures, LIBEMG_FEATURES};
use serde_json::Value;

const COUNTS: [&str; 4] = ["ZC", "SSC", "WAMP", "MDF"];

fn doc() -> Value {
    let text = std::fs::read_to_string("tests/golden/libemg.json").expect("fixture present");
    serde_json::from_str(&text).expect("fixture is JSON")
}

fn windows(case: &Value) -> Vec<Vec<f64>> {
    case["windows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| {
            w.as_array()
                .unwrap()
                .iter()
                .flat_map(|ch| ch.as_array().unwrap().iter().map(|v| v.as_f64().unwrap()))
                .collect()
        })
        .collect()
}

fn shape(case: &Value) -> (usize, usize) {
    let w = &case["windows"][0];
    (w.as_array().unwrap().len(), w[0].as_array().unwrap().len())
}

fn params(case: &Value) -> LibemgParams {
    let mut p: LibemgParams = serde_json::from_value(case["params"].clone()).unwrap();
    // JSON integers for the float thresholds come back as whole numbers either way.
    p.WAMP_threshold = case["params"]["WAMP_threshold"]
        .as_f64()
        .unwrap_or(p.WAMP_threshold);
    p
}

#[test]
fn every_libemg_feature_matches_libemg_on_real_windows() {
    let doc = doc();
    let mut worst: Vec<(f64, String)> = Vec::new();
    let mut compared = 0usize;
    let mut exact = 0usize;
    for case in doc["cases"].as_array().unwrap() {
        let name = case["name"].as_str().unwrap();
        let fs = case["fs"].as_f64().unwrap();
        let (channels, n) = shape(case);
        let names: Vec<String> = LIBEMG_FEATURES.iter().map(|s| s.to_string()).collect();
        let mut ex =
            RegistryFeatures::new("libemg", &names, &params(case), fs, n, channels).unwrap();
        let mut out = vec![0.0; ex.len()];
        for (wi, w) in windows(case).iter().enumerate() {
            ex.extract_rows(w, &mut out);
            let mut at = 0usize;
            for f in LIBEMG_FEATURES {
                let want = case["features"][f][wi].as_array().unwrap();
                for (i, v) in want.iter().enumerate() {
                    let got = out[at + i];
                    let place = format!("{name} window {wi} {f}[{i}]");
                    let mut within = |want: f64, tol: f64| {
                        // Relative, with a floor for values that are rounding residue
                        // around 0 (a slope of two equal halves: 1e-17 against 0).
                        let err = (got - want).abs() / want.abs().max(1e-3);
                        assert!(err <= tol, "{place}: {got} vs LibEMG {want} ({err:e})");
                        exact += usize::from(got == want);
                        worst.push((err, place.clone()));
                    };
                    // The edge windows' constants and silences leave values made of
                    // rounding residue in LibEMG's DWT (a constant's WENT: 1.2e-9).
                    let tol = if name == "edge" { 1e-8 } else { 1e-9 };
                    match v.as_f64() {
                        // LibEMG's WENT is NaN where a band holds an exact zero (0 · ln 0):
                        // myograsp takes 0 · ln 0 = 0, checked against that entropy.
                        None if f == "WENT" => {
                            let c = i % channels;
                            let band = i / channels;
                            let defined = case["checks"]["WENT_defined"][wi][band * channels + c]
                                .as_f64()
                                .unwrap_or(0.0);
                            within(defined, tol);
                        }
                        None => assert_eq!(got, 0.0, "{place}: LibEMG undefined, want 0"),
                        // A flat spectrum puts the half-power point on a bin edge, where
                        // rounding decides: one bin either way.
                        Some(v)
                            if f == "MDF"
                                && case["checks"]["MDF_tie"][wi][i].as_bool() == Some(true) =>
                        {
                            let bin = fs / (n.next_power_of_two() as f64);
                            assert!((got - v).abs() <= bin, "{place}: {got} vs LibEMG {v}");
                        }
                        Some(v) if COUNTS.contains(&f) => assert_eq!(got, v, "{place}"),
                        // Both at the 1e-10 floor of LibEMG's wavelet logarithms: no energy
                        // on either side, only rounding residue (a constant window's DWT).
                        Some(v) if v < -20.0 && got < -20.0 && f.starts_with('W') => {}
                        Some(v) => within(v, tol),
                    }
                    compared += 1;
                }
                at += want.len();
            }
            assert_eq!(at, ex.len(), "{name}: widths agree with LibEMG's");
        }
    }
    worst.sort_by(|a, b| b.0.total_cmp(&a.0));
    eprintln!(
        "{compared} values compared, {exact} of the continuous ones equal to the bit; worst {:?}; \
         worst on the real windows {:?}",
        &worst[..3.min(worst.len())],
        worst.iter().find(|(_, p)| !p.starts_with("edge"))
    );
    assert!(compared > 5000, "{compared}");
}

/// Each feature planned alone computes only the shared work it asks for (the benchmark times
/// features that way): its values must be those of the plan with every feature, to the bit,
/// so a feature that reads shared work only another feature asks for shows here.
#[test]
fn every_feature_alone_gives_the_values_of_the_full_plan() {
    let doc = doc();
    let names: Vec<String> = LIBEMG_FEATURES.iter().map(|s| s.to_string()).collect();
    let mut checked = 0usize;
    for case in doc["cases"].as_array().unwrap() {
        let name = case["name"].as_str().unwrap();
        let fs = case["fs"].as_f64().unwrap();
        let (channels, n) = shape(case);
        let p = params(case);
        let mut all = RegistryFeatures::new("libemg", &names, &p, fs, n, channels).unwrap();
        let mut full = vec![0.0; all.len()];
        let mut alone: Vec<(RegistryFeatures, Vec<f64>)> = names
            .iter()
            .map(|f| {
                let ex =
                    RegistryFeatures::new("libemg", std::slice::from_ref(f), &p, fs, n, channels)
                        .unwrap();
                let out = vec![0.0; ex.len()];
                (ex, out)
            })
            .collect();
        for (wi, w) in windows(case).iter().enumerate() {
            all.extract_rows(w, &mut full);
            let mut at = 0usize;
            for (f, (ex, out)) in names.iter().zip(alone.iter_mut()) {
                ex.extract_rows(w, out);
                for (i, (got, want)) in out.iter().zip(&full[at..]).enumerate() {
                    assert_eq!(
                        got.to_bits(),
                        want.to_bits(),
                        "{name} window {wi}: {f}[{i}] alone {got}, with every feature {want}"
                    );
                    checked += 1;
                }
                at += out.len();
            }
            assert_eq!(
                at,
                full.len(),
                "{name}: the widths alone add up to the full plan's"
            );
        }
    }
    assert!(checked > 5000, "{checked}");
}

#[test]
fn eeg_band_power_matches_scipy_periodogram() {
    let doc = doc();
    let eeg = &doc["eeg"];
    let fs = eeg["fs"].as_f64().unwrap();
    let (channels, n) = shape(eeg);
    let names: Vec<String> = myograsp::features::registry::EEG_FEATURES
        .iter()
        .map(|s| s.to_string())
        .collect();
    let mut ex =
        RegistryFeatures::new("eeg", &names, &LibemgParams::default(), fs, n, channels).unwrap();
    let mut out = vec![0.0; ex.len()];
    for (wi, w) in windows(eeg).iter().enumerate() {
        ex.extract_rows(w, &mut out);
        for c in 0..channels {
            for b in 0..5 {
                for (kind, off) in [("absolute", 0), ("relative", 5)] {
                    let want = eeg[kind][wi][c][b].as_f64().unwrap();
                    // Per-channel layout: feature (band) major, channel minor.
                    let got = out[(off + b) * channels + c];
                    let err = (got - want).abs() / want.abs().max(1e-300);
                    assert!(
                        err <= 1e-9,
                        "window {wi} ch{c} band {b} {kind}: {got} vs {want}"
                    );
                }
            }
        }
        // The alpha rhythm (10 Hz, amplitude 2) dominates channel 1.
        assert!(out[2 * channels] > out[channels] && out[7 * channels] > 0.5);
    }
}
