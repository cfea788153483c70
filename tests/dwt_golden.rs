//! The DWT against PyWavelets: `pywt.wavedec(x, w, mode='symmetric', level=L)` for every
//! supported wavelet, levels 1–4, lengths 50–300 (fixtures by tests/golden/gen_dwt.py).

use myograsp::wavelet::{DwtPlan, Wavelet};
use serde_json::Value;

#[test]
fn wavedec_matches_pywavelets_for_every_wavelet_and_level() {
    let text = std::fs::read_to_string("tests/golden/dwt.json").expect("fixture present");
    let doc: Value = serde_json::from_str(&text).expect("fixture is JSON");
    let signals = doc["signals"].as_object().expect("signals");
    let cases = doc["cases"].as_array().expect("cases");
    let mut seen_wavelets = std::collections::BTreeSet::new();
    let mut worst = 0.0f64;
    for case in cases {
        let name = case["wavelet"].as_str().unwrap();
        let level = case["level"].as_u64().unwrap() as usize;
        let n = case["n"].as_u64().unwrap() as usize;
        let x: Vec<f64> = signals[&n.to_string()]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let mut plan = DwtPlan::new(n, Wavelet::by_name(name).unwrap(), level).unwrap();
        plan.decompose(&x).unwrap();
        let got = plan.coeffs();
        let want = case["coeffs"].as_array().unwrap();
        assert_eq!(
            got.len(),
            want.len(),
            "{name} level {level} n {n}: band count"
        );
        for (band, (g, w)) in got.iter().zip(want).enumerate() {
            let w: Vec<f64> = w
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            assert_eq!(
                g.len(),
                w.len(),
                "{name} level {level} n {n} band {band}: length"
            );
            let scale = w.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for (i, (a, b)) in g.iter().zip(&w).enumerate() {
                // 1e-9 relative, with an absolute floor far below it for coefficients near 0.
                let err = (a - b).abs() / b.abs().max(1e-6 * scale);
                worst = worst.max(err);
                assert!(
                    err <= 1e-9,
                    "{name} level {level} n {n} band {band} [{i}]: {a} vs {b}"
                );
            }
        }
        // The approximation-only path must give the same last-level approximation.
        let a = plan.approximation(&x).unwrap().to_vec();
        assert_eq!(a.as_slice(), plan.coeffs()[0]);
        seen_wavelets.insert(name.to_string());
    }
    assert_eq!(
        seen_wavelets.len(),
        Wavelet::supported().len(),
        "every wavelet covered"
    );
    eprintln!("{} cases, worst relative error {worst:.2e}", cases.len());
}
