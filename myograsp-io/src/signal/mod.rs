//! Conditioning, identical offline and live: per-channel DC offset removal and MVC
//! normalisation (both stateless per sample, with values fixed at calibration), and
//! windowing as views into the recording. See `docs/signal.md`.

use serde::{Deserialize, Serialize};

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::io::{Dataset, Trial};

pub mod filter;

pub use filter::{FilterConfig, FilterDesign, FilterState};

// What a decoder runs per window lives in the core, shared with the firmware.
pub use myograsp_core::signal::{
    clip_run, clipped, sample_in_range, Calibration, Section, Windowing, CLIP_RUN_S,
    MAX_SAMPLE_MAGNITUDE,
};

/// Signal settings (TOML section `[signal]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SignalConfig {
    /// Sampling rate in Hz for recordings that do not state it (MAT-files).
    pub fs_hz: Option<f64>,
    /// Window length in milliseconds.
    pub window_ms: f64,
    /// Window increment in milliseconds.
    pub increment_ms: f64,
    /// Length of the moving-RMS window whose peak is the MVC, in milliseconds.
    pub mvc_window_ms: f64,
    /// A calibration recording of maximal contractions; without one the MVC is derived
    /// from the subject's training trials.
    pub mvc_recording: Option<std::path::PathBuf>,
    /// Subtract each channel's mean (the DC offset of raw sEMG). Off for recordings that
    /// are amplitude envelopes (MyoBock electrodes), whose level is the signal: removing
    /// the mean would fold rest and contraction onto the same |x − mean|. Unset: decided
    /// from the training data ([`resolve_offset`]) and stored with the model.
    pub remove_offset: Option<bool>,
    /// Mains frequency in Hz (50 or 60) to notch out of the raw samples, with its harmonics
    /// (causal, see [`filter`]); unset: no notch.
    pub notch_hz: Option<f64>,
    /// How many multiples of `notch_hz` to notch (1 = the fundamental only); multiples at or
    /// above the Nyquist frequency are left out.
    pub notch_harmonics: usize,
    /// Quality factor of each notch (centre frequency / −3 dB width).
    pub notch_q: f64,
    /// Causal Butterworth band-pass of the raw samples, `[low, high]` in Hz; unset: none.
    #[serde(default, deserialize_with = "exactly_two")]
    pub bandpass_hz: Option<[f64; 2]>,
    /// Order of the band-pass's Butterworth prototype.
    pub bandpass_order: usize,
}

impl Default for SignalConfig {
    fn default() -> Self {
        let f = FilterConfig::default();
        SignalConfig {
            fs_hz: None,
            window_ms: 250.0,
            increment_ms: 250.0,
            mvc_window_ms: 250.0,
            mvc_recording: None,
            remove_offset: None,
            notch_hz: f.notch_hz,
            notch_harmonics: f.notch_harmonics,
            notch_q: f.notch_q,
            bandpass_hz: f.bandpass_hz,
            bandpass_order: f.bandpass_order,
        }
    }
}

impl SignalConfig {
    /// Checks every value's range; errors name the field.
    pub fn check(&self) -> Result<()> {
        use crate::error::check_range as range;
        if let Some(fs) = self.fs_hz {
            range("signal.fs_hz", fs, 1.0, 1e6)?;
        }
        range("signal.window_ms", self.window_ms, 1.0, 60_000.0)?;
        range("signal.increment_ms", self.increment_ms, 1.0, 60_000.0)?;
        range("signal.mvc_window_ms", self.mvc_window_ms, 1.0, 60_000.0)?;
        self.filters().check()
    }

    /// The filter settings.
    pub fn filters(&self) -> FilterConfig {
        FilterConfig {
            notch_hz: self.notch_hz,
            notch_harmonics: self.notch_harmonics,
            notch_q: self.notch_q,
            bandpass_hz: self.bandpass_hz,
            bandpass_order: self.bandpass_order,
        }
    }

    /// The window geometry in samples at `fs` Hz.
    pub fn windowing(&self, fs: f64) -> Result<Windowing> {
        let len = ms_to_samples(self.window_ms, fs, "signal.window_ms")?;
        let inc = ms_to_samples(self.increment_ms, fs, "signal.increment_ms")?;
        Ok(Windowing { len, inc })
    }

    /// The MVC moving-RMS length in samples at `fs` Hz.
    pub fn mvc_window(&self, fs: f64) -> Result<usize> {
        ms_to_samples(self.mvc_window_ms, fs, "signal.mvc_window_ms")
    }
}

fn ms_to_samples(ms: f64, fs: f64, field: &str) -> Result<usize> {
    if !(ms.is_finite() && ms > 0.0) {
        return Err(Error::config(
            field,
            format!("{ms} ms is not a positive duration"),
        ));
    }
    let n = (ms * fs / 1000.0).round();
    if n < 1.0 {
        return Err(Error::config(
            field,
            format!("{ms} ms is less than one sample at {fs} Hz"),
        ));
    }
    Ok(n as usize)
}

/// Offset = per-channel mean of every sample of `trials`; MVC = peak of the
/// `rms_window`-sample moving RMS of the offset-removed trials (step one sample,
/// within each trial; a trial shorter than the window contributes its whole RMS).
pub fn calibration_from_trials(trials: &[&Trial], rms_window: usize) -> Result<Calibration> {
    let offset = channel_means(trials)?;
    let mvc = peak_moving_rms(trials, &offset, rms_window)?;
    Ok(Calibration { offset, mvc })
}

/// No offset (amplitude envelopes): MVC = peak of the `rms_window`-sample moving RMS of
/// the trials as recorded.
pub fn calibration_without_offset(trials: &[&Trial], rms_window: usize) -> Result<Calibration> {
    let offset = vec![0.0; channel_means(trials)?.len()];
    let mvc = peak_moving_rms(trials, &offset, rms_window)?;
    Ok(Calibration { offset, mvc })
}

/// Offset from `trials` as in [`calibration_from_trials`], MVC from a separate calibration
/// recording (`mvc_trials`, offset-removed with the same offset).
pub fn calibration_with_mvc_recording(
    trials: &[&Trial],
    mvc_trials: &[&Trial],
    rms_window: usize,
) -> Result<Calibration> {
    let offset = channel_means(trials)?;
    let mvc = peak_moving_rms(mvc_trials, &offset, rms_window)?;
    Ok(Calibration { offset, mvc })
}

/// Whether to remove the channel offset: `[signal] remove_offset` when set, otherwise
/// whether `data` holds a negative sample. Raw sEMG is bipolar around its offset; a
/// recording with no negative sample anywhere is already rectified or an amplitude
/// envelope, whose level is the information the offset removal would destroy.
pub fn resolve_offset(signal: &SignalConfig, data: &Dataset) -> bool {
    signal.remove_offset.unwrap_or_else(|| {
        data.trials
            .iter()
            .any(|t| t.samples.iter().any(|&v| v < 0.0))
    })
}

/// One calibration per subject of `data`, each from all of that subject's trials (or, when
/// `signal.mvc_recording` is set, the MVC from that recording's trials of the same subject).
pub fn calibrate_subjects(
    data: &Dataset,
    signal: &SignalConfig,
) -> Result<Vec<(String, Calibration)>> {
    let filters = signal.filters();
    filter::check(data, &filters)?;
    let window = signal.mvc_window(data.fs)?;
    let mvc_data = match &signal.mvc_recording {
        Some(path) => {
            let mut d = Dataset::load(path, Some(data.fs))?;
            filter::apply(&mut d, &filters)?;
            Some(d)
        }
        None => None,
    };
    let remove = resolve_offset(signal, data);
    // Subjects are calibrated side by side; results (and the first error) in subject order.
    let subjects = data.subjects();
    let calibrated: Vec<Result<(String, Calibration)>> = subjects
        .into_par_iter()
        .map(|subject| -> Result<(String, Calibration)> {
            let trials: Vec<&Trial> = data
                .trials
                .iter()
                .filter(|t| t.subject == subject)
                .collect();
            let cal =
                match &mvc_data {
                    None if !remove => calibration_without_offset(&trials, window)?,
                    None => calibration_from_trials(&trials, window)?,
                    Some(m) => {
                        let mvc: Vec<&Trial> =
                            m.trials.iter().filter(|t| t.subject == subject).collect();
                        if mvc.is_empty() {
                            return Err(Error::config(
                        "signal.mvc_recording",
                        format!("the calibration recording holds no trials of subject `{subject}`"),
                    ));
                        }
                        let mut c = calibration_with_mvc_recording(&trials, &mvc, window)?;
                        if !remove {
                            let zero = vec![0.0; c.offset.len()];
                            c = Calibration {
                                mvc: peak_moving_rms(&mvc, &zero, window)?,
                                offset: zero,
                            };
                        }
                        c
                    }
                };
            Ok((subject, cal))
        })
        .collect();
    calibrated.into_iter().collect()
}

fn channel_means(trials: &[&Trial]) -> Result<Vec<f64>> {
    let first = trials
        .first()
        .ok_or_else(|| Error::data("calibration", "no trials to calibrate from"))?;
    let ch = first.samples.ncols();
    let mut sum = vec![0.0; ch];
    let mut count = 0usize;
    for t in trials {
        if t.samples.ncols() != ch {
            return Err(Error::data(
                t.describe(),
                format!("{} channels, expected {ch}", t.samples.ncols()),
            ));
        }
        for row in t.samples.rows() {
            for (s, v) in sum.iter_mut().zip(row) {
                *s += v;
            }
        }
        count += t.samples.nrows();
    }
    if count == 0 {
        return Err(Error::data("calibration", "trials hold no samples"));
    }
    Ok(sum.into_iter().map(|s| s / count as f64).collect())
}

fn peak_moving_rms(trials: &[&Trial], offset: &[f64], window: usize) -> Result<Vec<f64>> {
    let ch = offset.len();
    let mut peak = vec![0.0f64; ch];
    for t in trials {
        if t.samples.ncols() != ch {
            return Err(Error::data(
                t.describe(),
                format!("{} channels, expected {ch}", t.samples.ncols()),
            ));
        }
        let n = t.samples.nrows();
        if n == 0 {
            continue;
        }
        for (c, p) in peak.iter_mut().enumerate() {
            let col = t.samples.column(c);
            let sq = |i: usize| {
                let d = col[i] - offset[c];
                d * d
            };
            let w = window.min(n);
            // Running sum of squares, refreshed exactly each window to bound rounding drift.
            let mut acc: f64 = (0..w).map(sq).sum();
            let mut best = acc;
            for i in w..n {
                if (i - w) % window == 0 {
                    acc = (i + 1 - w..=i).map(sq).sum();
                } else {
                    acc += sq(i) - sq(i - w);
                }
                best = best.max(acc);
            }
            *p = p.max((best.max(0.0) / w as f64).sqrt());
        }
    }
    for (c, &p) in peak.iter().enumerate() {
        if p.is_nan() || p <= 0.0 {
            return Err(Error::data(
                format!("MVC, channel {}", c + 1),
                "signal is flat (moving RMS is zero everywhere): cannot normalise",
            ));
        }
    }
    Ok(peak)
}

/// `[low, high]` and nothing more: serde's fixed-size arrays take a longer TOML array and
/// drop the rest, so a third edge would pass unseen.
fn exactly_two<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<[f64; 2]>, D::Error> {
    let v: Option<Vec<f64>> = serde::Deserialize::deserialize(d)?;
    match v.as_deref() {
        None => Ok(None),
        Some(&[lo, hi]) => Ok(Some([lo, hi])),
        Some(other) => Err(serde::de::Error::custom(format!(
            "{} values; give two band edges, [low, high]",
            other.len()
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{array, Array2};
    use std::path::PathBuf;

    fn trial(samples: Array2<f64>) -> Trial {
        Trial {
            subject: "s".into(),
            label: "a".into(),
            trial: 0,
            source: PathBuf::from("x"),
            samples,
        }
    }

    #[test]
    fn envelopes_keep_their_level_and_bipolar_signals_lose_their_offset() {
        let data = |samples: Array2<f64>| Dataset {
            fs: 500.0,
            channels: 1,
            classes: vec!["a".into()],
            trials: vec![trial(samples)],
            rest_label: None,
            filtered: None,
            channel_labels: crate::io::numbered_channels(1),
            channel_units: vec![String::new()],
        };
        let envelope = data(Array2::from_shape_fn((500, 1), |(i, _)| {
            2.0 + (i % 50) as f64
        }));
        let bipolar = data(Array2::from_shape_fn((500, 1), |(i, _)| {
            0.1 + ((i as f64) * 0.7).sin()
        }));
        let auto = SignalConfig::default();
        assert!(!resolve_offset(&auto, &envelope));
        assert!(resolve_offset(&auto, &bipolar));
        let cal = &calibrate_subjects(&envelope, &auto).unwrap()[0].1;
        assert_eq!(cal.offset, vec![0.0]);
        // The MVC is the peak moving RMS of the envelope itself, not of its deviation.
        assert!(cal.mvc[0] > 25.0, "{:?}", cal.mvc);
        let forced = SignalConfig {
            remove_offset: Some(true),
            ..SignalConfig::default()
        };
        assert!(calibrate_subjects(&envelope, &forced).unwrap()[0].1.offset[0] > 20.0);
    }

    #[test]
    fn windows_start_at_zero_and_fit() {
        let w = Windowing { len: 125, inc: 125 };
        assert_eq!(w.starts(3000).count(), 24);
        assert_eq!(w.starts(124).count(), 0);
        let w = Windowing { len: 4, inc: 3 };
        assert_eq!(w.starts(10).collect::<Vec<_>>(), vec![0, 3, 6]);
    }

    #[test]
    fn moving_rms_matches_brute_force() {
        let n = 1000;
        let x: Vec<f64> = (0..n)
            .map(|i| ((i * 7919) % 101) as f64 / 50.0 - 1.0 + (i as f64 / 300.0))
            .collect();
        let t = trial(Array2::from_shape_vec((n, 1), x.clone()).unwrap());
        let cal = calibration_from_trials(&[&t], 125).unwrap();
        let mean = x.iter().sum::<f64>() / n as f64;
        let brute = (0..=n - 125)
            .map(|s| {
                (x[s..s + 125]
                    .iter()
                    .map(|v| (v - mean).powi(2))
                    .sum::<f64>()
                    / 125.0)
                    .sqrt()
            })
            .fold(0.0, f64::max);
        assert!((cal.offset[0] - mean).abs() < 1e-12);
        assert!((cal.mvc[0] - brute).abs() < 1e-12 * brute);
    }

    #[test]
    fn conditioning_and_errors() {
        let cal = Calibration {
            offset: vec![1.0, -1.0],
            mvc: vec![2.0, 4.0],
        };
        let raw = array![[3.0, 3.0], [1.0, -1.0]];
        let mut out = cal.buffer(2);
        cal.condition(raw.view(), out.view_mut()).unwrap();
        assert_eq!(out, array![[1.0, 0.0], [1.0, 0.0]]);
        let bad = array![[f64::NAN, 3.0], [1.0, -1.0]];
        assert!(cal.condition(bad.view(), out.view_mut()).is_err());
        let flat = trial(Array2::zeros((10, 1)));
        let err = calibration_from_trials(&[&flat], 4)
            .unwrap_err()
            .to_string();
        assert!(err.contains("flat"), "{err}");
    }
}
