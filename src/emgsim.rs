//! A seeded surface-EMG generator: Gaussian noise band-limited to roughly 20–150 Hz
//! (a cascade of one-pole high- and low-pass sections), scaled by a muscle activation.

use ndarray::Array2;

use crate::rng::Rng;

/// Band-limits white noise into an sEMG-like signal, sample by sample.
#[derive(Clone, Debug)]
pub struct EmgNoise {
    a_hp: f64,
    a_lp: f64,
    hp_prev_in: f64,
    hp_prev_out: f64,
    lp1: f64,
    lp2: f64,
}

impl EmgNoise {
    /// A shaper for sampling rate `fs` (Hz) with the pass band 20–150 Hz.
    pub fn new(fs: f64) -> Self {
        let dt = 1.0 / fs;
        let rc_hp = 1.0 / (2.0 * std::f64::consts::PI * 20.0);
        let rc_lp = 1.0 / (2.0 * std::f64::consts::PI * 150.0);
        EmgNoise {
            a_hp: rc_hp / (rc_hp + dt),
            a_lp: dt / (rc_lp + dt),
            hp_prev_in: 0.0,
            hp_prev_out: 0.0,
            lp1: 0.0,
            lp2: 0.0,
        }
    }

    /// Next band-limited sample from white-noise input `w`.
    pub fn step(&mut self, w: f64) -> f64 {
        let hp = self.a_hp * (self.hp_prev_out + w - self.hp_prev_in);
        self.hp_prev_in = w;
        self.hp_prev_out = hp;
        self.lp1 += self.a_lp * (hp - self.lp1);
        self.lp2 += self.a_lp * (self.lp1 - self.lp2);
        self.lp2
    }
}

/// `n` samples × `activation.len()` channels of sEMG at `fs` Hz; channel c has RMS close to
/// `activation[c]` (plus `noise` RMS of white sensor noise) and a DC offset of `dc`.
pub fn burst(fs: f64, n: usize, activation: &[f64], noise: f64, dc: f64, seed: u64) -> Array2<f64> {
    let mut rng = Rng::new(seed);
    let ch = activation.len();
    let mut shapers: Vec<EmgNoise> = (0..ch).map(|_| EmgNoise::new(fs)).collect();
    // Warm the filters up, then measure their gain so `activation` is the RMS.
    let mut gain = vec![0.0; ch];
    for (s, g) in shapers.iter_mut().zip(gain.iter_mut()) {
        let mut acc = 0.0;
        for i in 0..4000 {
            let v = s.step(rng.normal());
            if i >= 1000 {
                acc += v * v;
            }
        }
        *g = 1.0 / (acc / 3000.0).sqrt();
    }
    let mut out = Array2::zeros((n, ch));
    for i in 0..n {
        for c in 0..ch {
            out[[i, c]] =
                dc + activation[c] * gain[c] * shapers[c].step(rng.normal()) + noise * rng.normal();
        }
    }
    out
}
