//! Calibrated confidence against independent references (`tests/golden/gen_probability.py`):
//! Platt sigmoids against scikit-learn's `_sigmoid_calibration`, pairwise coupling against a
//! direct solve of Wu, Lin & Weng's method-2 system.

use crate::common;
use common::floats;
use myograsp::model::probability::{Coupling, PairSigmoids};
use myograsp::train::fit::fit_sigmoid;

fn golden() -> serde_json::Value {
    serde_json::from_str(include_str!("golden/probability.json")).unwrap()
}

#[test]
fn platt_sigmoids_match_scikit_learn() {
    for (i, s) in golden()["sigmoids"].as_array().unwrap().iter().enumerate() {
        let dec = floats(&s["dec"]);
        let pos: Vec<bool> = s["pos"]
            .as_array()
            .unwrap()
            .iter()
            .map(|b| b.as_bool().unwrap())
            .collect();
        let (a, b) = fit_sigmoid(&dec, &pos);
        let (ga, gb) = (s["a"].as_f64().unwrap(), s["b"].as_f64().unwrap());
        // Two optimisers of one smooth convex objective: equal to their tolerances.
        assert!(
            (a - ga).abs() < 1e-4 * (1.0 + ga.abs()) && (b - gb).abs() < 1e-4 * (1.0 + gb.abs()),
            "set {i}: ({a}, {b}) vs scikit-learn ({ga}, {gb})"
        );
    }
}

#[test]
fn coupling_matches_the_direct_solution() {
    for c in golden()["couplings"].as_array().unwrap() {
        let k = c["k"].as_u64().unwrap() as usize;
        let pairs: Vec<(usize, usize)> = c["pairs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| {
                (
                    p[0].as_u64().unwrap() as usize,
                    p[1].as_u64().unwrap() as usize,
                )
            })
            .collect();
        // A = −1, B = 0 makes each pair's probability 1 / (1 + exp(−f)): f = logit(r).
        let s = PairSigmoids {
            a: vec![-1.0; pairs.len()],
            b: vec![0.0; pairs.len()],
        };
        let dec: Vec<f64> = floats(&c["r"])
            .iter()
            .map(|r| (r / (1.0 - r)).ln())
            .collect();
        let want = floats(&c["p"]);
        let mut coupling = Coupling::new(k);
        let got = coupling.couple(&s, &pairs, &dec);
        for (g, w) in got.iter().zip(&want) {
            // libsvm stops its iteration at 0.005 / k.
            assert!((g - w).abs() < 2e-3, "k = {k}: {got:?} vs {want:?}");
        }
        assert!((got.iter().sum::<f64>() - 1.0).abs() < 1e-9);
    }
}
