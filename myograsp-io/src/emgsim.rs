//! A seeded surface-EMG simulator: Gaussian noise band-limited to the sEMG band (a one-pole
//! high-pass at 20 Hz and a two-pole low-pass whose corner depends on the grasp), amplitude-
//! modulated by class-specific muscle activation with onset and release ramps, per-subject
//! channel gains, trial-to-trial variation, sensor noise, a DC offset, and a calibration
//! (MVC) segment. Deterministic for a given seed.

use std::path::PathBuf;

use ndarray::Array2;

use crate::error::{Error, Result};
use crate::io::{Dataset, Trial};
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
        Self::with_band(fs, 20.0, 150.0)
    }

    /// A shaper with a high-pass corner `lo` and a low-pass corner `hi` (Hz).
    pub fn with_band(fs: f64, lo: f64, hi: f64) -> Self {
        let dt = 1.0 / fs;
        let rc_hp = 1.0 / (2.0 * std::f64::consts::PI * lo);
        let rc_lp = 1.0 / (2.0 * std::f64::consts::PI * hi);
        EmgNoise {
            a_hp: rc_hp / (rc_hp + dt),
            a_lp: dt / (rc_lp + dt),
            hp_prev_in: 0.0,
            hp_prev_out: 0.0,
            lp1: 0.0,
            lp2: 0.0,
        }
    }

    /// A shaper for the band `lo`–`hi` Hz, settled on 2 000 samples of `rng`'s noise, and the
    /// factor that makes its output unit-RMS (measured on the last 1 500 of them).
    pub fn settled(fs: f64, lo: f64, hi: f64, rng: &mut Rng) -> (Self, f64) {
        let mut shaper = Self::with_band(fs, lo, hi);
        let mut acc = 0.0;
        for i in 0..2000 {
            let v = shaper.step(rng.normal());
            if i >= 500 {
                acc += v * v;
            }
        }
        (shaper, 1.0 / (acc / 1500.0).sqrt())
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
    let (mut shapers, gain): (Vec<EmgNoise>, Vec<f64>) = (0..ch)
        .map(|_| EmgNoise::settled(fs, 20.0, 150.0, &mut rng))
        .unzip();
    let mut out = Array2::zeros((n, ch));
    for i in 0..n {
        for c in 0..ch {
            out[[i, c]] =
                dc + activation[c] * gain[c] * shapers[c].step(rng.normal()) + noise * rng.normal();
        }
    }
    out
}

/// One simulated grasp: activation per channel (fraction of MVC) and the low-pass corner of
/// its spectrum (faster motor units → a higher corner).
#[derive(Clone, Debug)]
pub struct GraspPattern {
    /// Class label written to the recording (UCI DB1's names by default).
    pub label: &'static str,
    /// Activation of channels 1 and 2; further channels are derived from the seed.
    pub activation: [f64; 2],
    /// Low-pass corner of the signal band, Hz.
    pub corner_hz: f64,
}

/// The six default patterns, named like UCI DB1's classes so the same label mapping applies.
pub const PATTERNS: [GraspPattern; 6] = [
    GraspPattern {
        label: "cyl",
        activation: [0.85, 0.30],
        corner_hz: 120.0,
    },
    GraspPattern {
        label: "tip",
        activation: [0.25, 0.70],
        corner_hz: 150.0,
    },
    GraspPattern {
        label: "hook",
        activation: [0.55, 0.95],
        corner_hz: 80.0,
    },
    GraspPattern {
        label: "palm",
        activation: [0.30, 0.20],
        corner_hz: 100.0,
    },
    GraspPattern {
        label: "spher",
        activation: [0.95, 0.75],
        corner_hz: 170.0,
    },
    GraspPattern {
        label: "lat",
        activation: [0.55, 0.45],
        corner_hz: 60.0,
    },
];

/// Simulator settings.
#[derive(Clone, Debug)]
pub struct SimConfig {
    /// Sampling rate, Hz.
    pub fs: f64,
    /// Number of channels (≥ 1).
    pub channels: usize,
    /// Trials per grasp.
    pub trials_per_class: usize,
    /// Seconds per trial (activity with ramps; the whole trial carries the label).
    pub trial_s: f64,
    /// Seconds of onset (and release) ramp inside each trial.
    pub ramp_s: f64,
    /// Seconds of rest (relaxed muscle, label `rest`) before every trial; 0 = none.
    pub rest_s: f64,
    /// Seed of the subject: channel gains and per-channel patterns beyond channel 2.
    pub subject_seed: u64,
    /// Seed of this session: noise and trial-to-trial variation.
    pub session_seed: u64,
    /// Subject name written to the recording.
    pub subject: String,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            fs: 500.0,
            channels: 2,
            trials_per_class: 10,
            trial_s: 2.0,
            ramp_s: 0.2,
            rest_s: 0.0,
            subject_seed: 1,
            session_seed: 1,
            subject: "sim01".into(),
        }
    }
}

/// A simulated session: trials of every grasp, interleaved class by class (trial k of every
/// class, then trial k + 1, …), labelled with [`PATTERNS`]' names; with `rest_s > 0` each
/// trial is preceded by a rest segment labelled `rest` (baseline activity only).
pub fn simulate(cfg: &SimConfig) -> Result<Dataset> {
    if cfg.channels == 0
        || cfg.fs.is_nan()
        || cfg.fs <= 0.0
        || cfg.trial_s.is_nan()
        || cfg.trial_s <= 0.0
        || cfg.trials_per_class == 0
    {
        return Err(Error::config(
            "simulate-emg",
            "channels, fs, trial length and trials must be positive",
        ));
    }
    let n = (cfg.trial_s * cfg.fs).round() as usize;
    let ramp = ((cfg.ramp_s * cfg.fs).round() as usize).min(n / 2);
    let mut subj = Rng::new(cfg.subject_seed ^ 0x5eed_5eed);
    let gains: Vec<f64> = (0..cfg.channels)
        .map(|_| 0.6 + 0.8 * subj.uniform())
        .collect();
    let patterns: Vec<Vec<f64>> = PATTERNS
        .iter()
        .map(|p| {
            (0..cfg.channels)
                .map(|c| {
                    if c < 2 {
                        p.activation[c]
                    } else {
                        0.15 + 0.8 * subj.uniform()
                    }
                })
                .collect()
        })
        .collect();
    let mut rng = Rng::new(
        cfg.session_seed
            .wrapping_mul(0x9e37_79b9)
            .wrapping_add(cfg.subject_seed),
    );
    let n_rest = (cfg.rest_s.max(0.0) * cfg.fs).round() as usize;
    let mut trials = Vec::new();
    for k in 0..cfg.trials_per_class {
        for (ci, p) in PATTERNS.iter().enumerate() {
            if n_rest > 0 {
                let mut rest = Array2::zeros((n_rest, cfg.channels));
                for c in 0..cfg.channels {
                    // The same 0.03 baseline activity that active trials ride on.
                    let (mut shaper, norm) = EmgNoise::settled(cfg.fs, 20.0, 150.0, &mut rng);
                    for i in 0..n_rest {
                        rest[[i, c]] =
                            0.1 + 0.03 * norm * shaper.step(rng.normal()) + 0.005 * rng.normal();
                    }
                }
                trials.push(Trial {
                    subject: cfg.subject.clone(),
                    label: "rest".into(),
                    trial: k * PATTERNS.len() + ci,
                    source: PathBuf::from(format!("<simulated {}>", cfg.subject)),
                    samples: rest,
                });
            }
            let mut samples = Array2::zeros((n, cfg.channels));
            let corner = p.corner_hz * (1.0 + 0.05 * rng.normal());
            for c in 0..cfg.channels {
                let level = gains[c] * patterns[ci][c] * (1.0 + 0.08 * rng.normal()).max(0.3);
                let (mut shaper, norm) =
                    EmgNoise::settled(cfg.fs, 20.0, corner.clamp(40.0, 0.45 * cfg.fs), &mut rng);
                let wobble_phase = rng.uniform() * std::f64::consts::TAU;
                for i in 0..n {
                    let env = if i < ramp {
                        i as f64 / ramp as f64
                    } else if i >= n - ramp {
                        (n - i) as f64 / ramp as f64
                    } else {
                        1.0
                    };
                    let t = i as f64 / cfg.fs;
                    let wobble = 1.0 + 0.1 * (std::f64::consts::TAU * 1.3 * t + wobble_phase).sin();
                    let emg = (0.03 + level * env * wobble) * norm * shaper.step(rng.normal());
                    samples[[i, c]] = 0.1 + emg + 0.005 * rng.normal();
                }
            }
            trials.push(Trial {
                subject: cfg.subject.clone(),
                label: p.label.to_string(),
                trial: k,
                source: PathBuf::from(format!("<simulated {}>", cfg.subject)),
                samples,
            });
        }
    }
    let mut classes: Vec<String> = PATTERNS.iter().map(|p| p.label.to_string()).collect();
    if n_rest > 0 {
        classes.push("rest".into());
    }
    Ok(Dataset {
        fs: cfg.fs,
        channels: cfg.channels,
        classes,
        trials,
        rest_label: None,
        filtered: None,
        channel_labels: crate::io::numbered_channels(cfg.channels),
        channel_units: vec![String::new(); cfg.channels],
    })
}

/// A calibration recording: three maximal contractions (activation 1.2 on every channel) of
/// the same subject, labelled `mvc`.
pub fn simulate_mvc(cfg: &SimConfig) -> Result<Dataset> {
    let mut data = simulate(&SimConfig {
        trials_per_class: 1,
        ..cfg.clone()
    })?;
    let mut subj = Rng::new(cfg.subject_seed ^ 0x5eed_5eed);
    let gains: Vec<f64> = (0..cfg.channels)
        .map(|_| 0.6 + 0.8 * subj.uniform())
        .collect();
    let mut rng = Rng::new(cfg.session_seed ^ 0x0c0f_fee0);
    data.trials.truncate(3);
    for (k, t) in data.trials.iter_mut().enumerate() {
        let act: Vec<f64> = gains.iter().map(|g| 1.2 * g).collect();
        t.samples = burst(cfg.fs, t.samples.nrows(), &act, 0.005, 0.1, rng.next_u64());
        t.label = "mvc".into();
        t.trial = k;
    }
    data.classes = vec!["mvc".into()];
    Ok(data)
}

/// The demo's training data: [`SimConfig::default`] with `seed` as the session seed.
pub fn demo_dataset(seed: u64) -> Result<Dataset> {
    simulate(&SimConfig {
        session_seed: seed,
        ..SimConfig::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deterministic_shaped_and_in_band() {
        let cfg = SimConfig {
            trials_per_class: 2,
            ..SimConfig::default()
        };
        let a = simulate(&cfg).unwrap();
        let b = simulate(&cfg).unwrap();
        assert_eq!(a.trials.len(), 12);
        assert_eq!(a.trials[0].samples, b.trials[0].samples);
        assert_eq!(a.trials[0].samples.dim(), (1000, 2));
        let other = simulate(&SimConfig {
            session_seed: 2,
            ..cfg.clone()
        })
        .unwrap();
        assert_ne!(a.trials[0].samples, other.trials[0].samples);
        // Energy mostly 20–150 Hz: compare power in bands with an FFT-free DFT on 1 s.
        let x: Vec<f64> = a.trials[0]
            .samples
            .column(0)
            .iter()
            .skip(250)
            .take(500)
            .map(|v| v - 0.1)
            .collect();
        let band = |lo: f64, hi: f64| -> f64 {
            let mut p = 0.0;
            for k in 1..250 {
                let f = k as f64; // 1 Hz bins for 500 samples at 500 Hz
                if f >= lo && f < hi {
                    let (mut re, mut im) = (0.0, 0.0);
                    for (i, v) in x.iter().enumerate() {
                        let ph = std::f64::consts::TAU * k as f64 * i as f64 / 500.0;
                        re += v * ph.cos();
                        im -= v * ph.sin();
                    }
                    p += re * re + im * im;
                }
            }
            p
        };
        let inside = band(20.0, 150.0);
        let total = band(1.0, 250.0);
        assert!(
            inside / total > 0.6,
            "share in 20–150 Hz: {}",
            inside / total
        );
        let mvc = simulate_mvc(&cfg).unwrap();
        assert_eq!(mvc.classes, vec!["mvc".to_string()]);
    }
}
