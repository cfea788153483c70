//! Causal IIR filters of the raw samples (`[signal] bandpass_hz`, `notch_hz`): a Butterworth
//! band-pass designed by `sci-rs` (a port of `scipy.signal.butter`) and one
//! `scipy.signal.iirnotch` section per mains harmonic, run as one cascade of second-order
//! sections (transposed direct form II, as `scipy.signal.sosfilt`), band-pass first.
//!
//! The same [`FilterState`] runs offline (a trial from its first sample) and live (a stream
//! segment from its first sample), so a replayed file and its batch windows see identical
//! samples. See `docs/signal.md`.

use crate::error::{Error, Result};
use crate::io::Dataset;
pub use myograsp_core::signal::filter::{FilterDesign, FilterState, Section};

/// The filter settings of `[signal]` ([`super::SignalConfig::filters`]).
#[derive(Clone, Debug, PartialEq)]
pub struct FilterConfig {
    /// Mains frequency in Hz (50 or 60) to notch out, with its harmonics; unset: no notch.
    pub notch_hz: Option<f64>,
    /// How many multiples of `notch_hz` to notch (1 = the fundamental only). Multiples at or
    /// above the Nyquist frequency are left out.
    pub notch_harmonics: usize,
    /// Quality factor of each notch (centre frequency / −3 dB width).
    pub notch_q: f64,
    /// Band-pass edges in Hz, `[low, high]`; unset: no band-pass.
    pub bandpass_hz: Option<[f64; 2]>,
    /// Butterworth order of the band-pass prototype (the band-pass has twice as many poles).
    pub bandpass_order: usize,
}

impl Default for FilterConfig {
    fn default() -> Self {
        FilterConfig {
            notch_hz: None,
            notch_harmonics: 3,
            notch_q: 30.0,
            bandpass_hz: None,
            bandpass_order: 4,
        }
    }
}

impl FilterConfig {
    /// Whether any filter is set.
    pub fn is_active(&self) -> bool {
        self.notch_hz.is_some() || self.bandpass_hz.is_some()
    }

    /// Checks the values that do not depend on the sampling rate; errors name the field.
    pub fn check(&self) -> Result<()> {
        use crate::error::check_range as range;
        if let Some(f) = self.notch_hz {
            range("signal.notch_hz", f, 1.0, 100_000.0)?;
        }
        if !(1..=20).contains(&self.notch_harmonics) {
            return Err(Error::config(
                "signal.notch_harmonics",
                format!("{} is not within 1..=20", self.notch_harmonics),
            ));
        }
        range("signal.notch_q", self.notch_q, 0.5, 1000.0)?;
        if let Some([lo, hi]) = self.bandpass_hz {
            range("signal.bandpass_hz", lo, 0.01, 500_000.0)?;
            range("signal.bandpass_hz", hi, 0.01, 500_000.0)?;
            if lo >= hi {
                return Err(Error::config(
                    "signal.bandpass_hz",
                    format!("the low edge {lo} Hz is not below the high edge {hi} Hz"),
                ));
            }
        }
        if !(1..=8).contains(&self.bandpass_order) {
            return Err(Error::config(
                "signal.bandpass_order",
                format!("{} is not within 1..=8", self.bandpass_order),
            ));
        }
        Ok(())
    }

    /// The filter cascade at `fs` Hz, or `None` when no filter is set. A band-pass edge or
    /// the notch's fundamental at or above the Nyquist frequency is an error naming the field.
    pub fn design(&self, fs: f64) -> Result<Option<FilterDesign>> {
        self.check()?;
        if !self.is_active() {
            return Ok(None);
        }
        let nyquist = fs / 2.0;
        let mut sections = Vec::new();
        if let Some([lo, hi]) = self.bandpass_hz {
            if hi >= nyquist {
                return Err(Error::config(
                    "signal.bandpass_hz",
                    format!(
                        "the high edge {hi} Hz is not below the Nyquist frequency ({nyquist} Hz) of a {fs} Hz recording"
                    ),
                ));
            }
            let bp = butterworth_bandpass(self.bandpass_order, lo, hi, fs)?;
            if !bp.iter().all(Section::is_stable) {
                return Err(Error::config(
                    "signal.bandpass_hz",
                    format!(
                        "[{lo}, {hi}] Hz of order {} at {fs} Hz gives an unstable filter (edges too close to 0 or to each other for this rate)",
                        self.bandpass_order
                    ),
                ));
            }
            sections.extend(bp);
        }
        if let Some(f0) = self.notch_hz {
            if f0 >= nyquist {
                return Err(Error::config(
                    "signal.notch_hz",
                    format!(
                        "{f0} Hz is not below the Nyquist frequency ({nyquist} Hz) of a {fs} Hz recording"
                    ),
                ));
            }
            for k in 1..=self.notch_harmonics {
                let f = k as f64 * f0;
                if f >= nyquist {
                    break;
                }
                let n = notch(f, self.notch_q, fs);
                if !n.is_stable() {
                    return Err(Error::config(
                        "signal.notch_q",
                        format!(
                            "a notch at {f} Hz with Q {} at {fs} Hz is unstable (its width passes the Nyquist frequency): raise Q",
                            self.notch_q
                        ),
                    ));
                }
                sections.push(n);
            }
        }
        Ok(Some(FilterDesign::new(sections)))
    }
}

/// `scipy.signal.iirnotch(f, q, fs)`: a second-order notch at `f` Hz of −3 dB width f / q.
fn notch(f: f64, q: f64, fs: f64) -> Section {
    let w0 = 2.0 * f / fs;
    let bw = w0 / q * std::f64::consts::PI;
    let w0 = w0 * std::f64::consts::PI;
    let gb = 1.0 / 2f64.sqrt();
    let beta = (1.0 - gb * gb).sqrt() / gb * (bw / 2.0).tan();
    let gain = 1.0 / (1.0 + beta);
    let c = -2.0 * w0.cos();
    Section {
        b: [gain, gain * c, gain],
        a: [gain * c, 2.0 * gain - 1.0],
    }
}

/// `scipy.signal.butter(order, [lo, hi], btype='bandpass', fs=fs, output='sos')`, designed by
/// sci-rs.
fn butterworth_bandpass(order: usize, lo: f64, hi: f64, fs: f64) -> Result<Vec<Section>> {
    use sci_rs::signal::filter::design::{
        butter_dyn, DigitalFilter, FilterBandType, FilterOutputType,
    };
    let filter = butter_dyn(
        order,
        vec![lo, hi],
        Some(FilterBandType::Bandpass),
        Some(false),
        Some(FilterOutputType::Sos),
        Some(fs),
    );
    let DigitalFilter::Sos(sos) = filter else {
        return Err(Error::config(
            "signal.bandpass_hz",
            "the band-pass design gave no second-order sections",
        ));
    };
    let sections: Vec<Section> = sos
        .sos
        .iter()
        .map(|s| Section {
            b: [s.b[0] / s.a[0], s.b[1] / s.a[0], s.b[2] / s.a[0]],
            a: [s.a[1] / s.a[0], s.a[2] / s.a[0]],
        })
        .collect();
    if sections.len() != order || sections.iter().any(|s| !s.is_finite()) {
        return Err(Error::config(
            "signal.bandpass_hz",
            format!("[{lo}, {hi}] Hz at {fs} Hz gave no usable order-{order} design"),
        ));
    }
    Ok(sections)
}

/// How a dataset filtered with `filters` records it in [`Dataset::filtered`]: `None` when no
/// filter is set (the samples stay as recorded).
fn key(filters: &FilterConfig) -> Option<String> {
    filters.is_active().then(|| format!("{filters:?}"))
}

/// Filters every trial of `data` with `filters` (each from zero state, as a stream segment
/// starts) and records the settings in [`Dataset::filtered`], so that a dataset is never
/// filtered twice. A dataset already filtered with other settings is an error.
pub fn apply(data: &mut Dataset, filters: &FilterConfig) -> Result<()> {
    let want = key(filters);
    if data.filtered == want {
        return Ok(());
    }
    if let Some(done) = &data.filtered {
        return Err(Error::data(
            "filters",
            format!("the recordings were already filtered with other settings ({done})"),
        ));
    }
    if let Some(design) = filters.design(data.fs)? {
        let mut state = design.state(data.channels);
        for t in &mut data.trials {
            state.run(&mut t.samples);
        }
    }
    data.filtered = want;
    Ok(())
}

/// `data` as `filters` want it: itself when it already is (or no filter is set), else a
/// filtered copy ([`apply`]).
pub fn filtered<'a>(
    data: &'a Dataset,
    filters: &FilterConfig,
) -> Result<std::borrow::Cow<'a, Dataset>> {
    if data.filtered == key(filters) {
        return Ok(std::borrow::Cow::Borrowed(data));
    }
    let mut copy = data.clone();
    apply(&mut copy, filters)?;
    Ok(std::borrow::Cow::Owned(copy))
}

/// Checks that `data` went through `filters` (the windows of a model must see the samples
/// it was trained on); errors say what to do.
pub fn check(data: &Dataset, filters: &FilterConfig) -> Result<()> {
    if data.filtered == key(filters) {
        return Ok(());
    }
    Err(Error::data(
        "filters",
        match &data.filtered {
            None => format!(
                "the recordings are unfiltered but the settings filter them ({filters:?}): filter them first (signal::filter::apply)"
            ),
            Some(done) => format!("the recordings were filtered with other settings ({done})"),
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edges_at_or_above_nyquist_are_refused_by_name() {
        let f = FilterConfig {
            bandpass_hz: Some([20.0, 450.0]),
            ..FilterConfig::default()
        };
        let e = f.design(500.0).unwrap_err().to_string();
        assert!(
            e.contains("signal.bandpass_hz") && e.contains("250 Hz"),
            "{e}"
        );
        assert!(f.design(1000.0).unwrap().is_some());
        let n = FilterConfig {
            notch_hz: Some(60.0),
            ..FilterConfig::default()
        };
        assert!(n
            .design(100.0)
            .unwrap_err()
            .to_string()
            .contains("signal.notch_hz"));
        // At 200 Hz only 50 Hz fits below Nyquist (100 Hz is Nyquist itself).
        let fifty = FilterConfig {
            notch_hz: Some(50.0),
            ..FilterConfig::default()
        };
        assert_eq!(fifty.design(200.0).unwrap().unwrap().sections().len(), 1);
        assert_eq!(fifty.design(1000.0).unwrap().unwrap().sections().len(), 3);
        let bad = FilterConfig {
            bandpass_hz: Some([200.0, 20.0]),
            ..FilterConfig::default()
        };
        assert!(bad.check().unwrap_err().to_string().contains("not below"));
    }

    #[test]
    fn extreme_settings_design_or_refuse_and_designs_stay_bounded() {
        // Every edge the checks allow, at rates from 1 Hz to 1 MHz: a design or an error,
        // never a panic; a design's step response stays bounded.
        let mut designed = 0;
        for fs in [1.0, 3.0, 200.0, 500.0, 2000.0, 1e6] {
            for (lo, hi) in [
                (0.01, 0.02),
                (0.01, 0.49),
                (20.0, 450.0),
                (1.0, 2.0),
                (100.0, 499_000.0),
            ] {
                for order in [1, 2, 5, 8] {
                    for notch in [None, Some(1.0), Some(50.0), Some(60.0), Some(100_000.0)] {
                        let f = FilterConfig {
                            notch_hz: notch,
                            notch_harmonics: 20,
                            notch_q: 0.5,
                            bandpass_hz: Some([lo, hi]),
                            bandpass_order: order,
                        };
                        let Ok(Some(d)) = f.design(fs) else { continue };
                        designed += 1;
                        let mut st = d.state(1);
                        let mut peak = 0.0f64;
                        for _ in 0..2000 {
                            let mut x = [1.0];
                            st.process(&mut x);
                            peak = peak.max(x[0].abs());
                        }
                        assert!(peak.is_finite() && peak < 1e6, "{f:?} at {fs} Hz: {peak}");
                    }
                }
            }
        }
        assert!(designed > 100, "{designed}");
    }

    #[test]
    fn a_bad_sample_passes_through_and_leaves_the_state_alone() {
        let f = FilterConfig {
            notch_hz: Some(50.0),
            bandpass_hz: Some([20.0, 200.0]),
            ..FilterConfig::default()
        };
        let d = f.design(500.0).unwrap().unwrap();
        let (mut a, mut b) = (d.state(1), d.state(1));
        let xs: Vec<f64> = (0..200).map(|i| ((i * 37) % 11) as f64 - 5.0).collect();
        let mut out_a = Vec::new();
        let mut out_b = Vec::new();
        for (i, &x) in xs.iter().enumerate() {
            let mut fa = [x];
            a.process(&mut fa);
            out_a.push(fa[0]);
            if i == 100 {
                let mut nan = [f64::NAN];
                b.process(&mut nan);
                assert!(nan[0].is_nan());
                let mut huge = [1e300];
                b.process(&mut huge);
                assert_eq!(huge[0], 1e300);
            }
            let mut fb = [x];
            b.process(&mut fb);
            out_b.push(fb[0]);
        }
        assert_eq!(out_a, out_b);
    }
}
