//! Property tests of the numerical core, on random signals:
//! - one DWT level equals a direct convolution of the symmetrically extended signal,
//!   downsampled (PyWavelets' definition, written out independently here);
//! - the three-level DWT reconstructs its input (synthesis filters from the analysis pair
//!   by the quadrature-mirror relations, checked for all five wavelets, bior4.4 included);
//! - the paper's features behave as their definitions say: under a sign flip the sum
//!   negates and everything else stays; under scaling by 2^k the counts stay, the sum, MAV
//!   and RMS scale by 2^k and the energy and variance by 4^k (powers of two, so exactly).

use crate::common;

use myograsp::features::{FeatureConfig, FeatureExtractor};
use myograsp::wavelet::{DwtPlan, Wavelet};
use ndarray::Array2;
use proptest::prelude::*;

const WAVELETS: [&str; 5] = ["sym4", "coif2", "db4", "bior4.4", "haar"];

/// numpy.pad(x, p, mode='symmetric').
fn pad_symmetric(x: &[f64], p: usize) -> Vec<f64> {
    let n = x.len() as isize;
    (-(p as isize)..n + p as isize)
        .map(|i| {
            let mut j = i;
            loop {
                if j < 0 {
                    j = -j - 1;
                } else if j >= n {
                    j = 2 * n - j - 1;
                } else {
                    break x[j as usize];
                }
            }
        })
        .collect()
}

fn convolve(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

/// One analysis step by definition: convolve the extended signal, keep every other sample.
fn analysis(x: &[f64], filt: &[f64], n_out: usize) -> Vec<f64> {
    let f = filt.len();
    let c = convolve(&pad_symmetric(x, f - 1), filt);
    (0..n_out).map(|k| c[f + 2 * k]).collect()
}

/// One synthesis step: upsample, convolve with the synthesis filters, drop the F − 2
/// leading samples.
fn synthesis(a: &[f64], d: &[f64], w: &Wavelet, n: usize) -> Vec<f64> {
    let (lo, hi) = (w.dec_lo(), w.dec_hi());
    let f = lo.len();
    let sign = |k: usize| if k.is_multiple_of(2) { 1.0 } else { -1.0 };
    let rec_lo: Vec<f64> = (0..f).map(|k| -sign(k) * hi[k]).collect();
    let rec_hi: Vec<f64> = (0..f).map(|k| sign(k) * lo[k]).collect();
    let up = |c: &[f64]| {
        let mut u = vec![0.0; 2 * c.len()];
        for (k, v) in c.iter().enumerate() {
            u[2 * k] = *v;
        }
        u
    };
    let ya = convolve(&up(a), &rec_lo);
    let yd = convolve(&up(d), &rec_hi);
    (0..n).map(|i| ya[i + f - 2] + yd[i + f - 2]).collect()
}

fn signal(len: std::ops::Range<usize>) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(-1.0f64..1.0, len)
}

proptest! {
    #![proptest_config(common::proptest_config("tests/properties.proptest-regressions", 64))]

    #[test]
    fn one_dwt_level_is_a_direct_convolution(x in signal(24..300), w in 0usize..5) {
        let wav = Wavelet::by_name(WAVELETS[w]).unwrap();
        let mut plan = DwtPlan::new(x.len(), wav, 1).unwrap();
        plan.decompose(&x).unwrap();
        let n_out = plan.approx_len();
        let a = analysis(&x, wav.dec_lo(), n_out);
        let d = analysis(&x, wav.dec_hi(), n_out);
        for k in 0..n_out {
            prop_assert!((plan.approx()[k] - a[k]).abs() < 1e-12, "{} approx[{k}]", WAVELETS[w]);
            prop_assert!((plan.detail(1).unwrap()[k] - d[k]).abs() < 1e-12, "{} detail[{k}]", WAVELETS[w]);
        }
    }

    #[test]
    fn three_dwt_levels_reconstruct_the_signal(x in signal(64..300), w in 0usize..5) {
        let wav = Wavelet::by_name(WAVELETS[w]).unwrap();
        let mut plan = DwtPlan::new(x.len(), wav, 3).unwrap();
        plan.decompose(&x).unwrap();
        // Lengths of the input of each level: n, then each level's approximation.
        let mut lens = vec![x.len()];
        for l in 1..3 {
            lens.push(plan.detail(l).unwrap().len());
        }
        let mut a = plan.approx().to_vec();
        for level in (1..=3).rev() {
            a = synthesis(&a, plan.detail(level).unwrap(), &wav, lens[level - 1]);
        }
        for (i, (r, o)) in a.iter().zip(&x).enumerate() {
            prop_assert!((r - o).abs() < 1e-9, "{}: sample {i}: {r} vs {o}", WAVELETS[w]);
        }
    }

    #[test]
    fn paper_features_follow_sign_flips_and_scaling(
        x in prop::collection::vec(-1.0f64..1.0, 250),
        k in -6i32..6,
    ) {
        let mut ex = FeatureConfig::default().build(500.0, 125, 2).unwrap();
        let names = ex.names();
        let feats = |ex: &mut Box<dyn FeatureExtractor>, v: &[f64]| {
            let w = Array2::from_shape_vec((2, 125), v.to_vec()).unwrap();
            let mut out = vec![0.0; ex.len()];
            ex.extract(w.view(), &mut out).unwrap();
            out
        };
        let base = feats(&mut ex, &x);
        let neg: Vec<f64> = x.iter().map(|v| -v).collect();
        let c = 2f64.powi(k);
        let scaled: Vec<f64> = x.iter().map(|v| c * v).collect();
        let (fneg, fsc) = (feats(&mut ex, &neg), feats(&mut ex, &scaled));
        for (i, name) in names.iter().enumerate() {
            let kind = name.rsplit('.').next().unwrap();
            let (flip, scale) = match kind {
                "sum" => (-1.0, c),
                "mav" | "rms" => (1.0, c),
                "energy" | "var" => (1.0, c * c),
                "zc" | "tp" => (1.0, 1.0),
                other => panic!("feature {other} has no stated invariance"),
            };
            prop_assert_eq!(fneg[i], flip * base[i], "{} under a sign flip", name);
            prop_assert_eq!(fsc[i], scale * base[i], "{} scaled by 2^{}", name, k);
        }
    }
}
