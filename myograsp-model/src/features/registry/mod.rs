//! The feature registry: LibEMG's features by their LibEMG names, with LibEMG's parameters
//! and defaults, and EEG band power, each a unit with a name, an output width and a planned,
//! allocation-free computation on a conditioned window. LibEMG's groups are named sets.
//!
//! Values follow LibEMG 2.0's `FeatureExtractor` formula for formula (checked against it in
//! `tests/libemg_golden.rs`), except where LibEMG is wrong or undefined; each exception is
//! listed in `docs/features.md`:
//! - every `*_fs` parameter is the recording's rate (LibEMG defaults to 1000 Hz);
//! - `COMP` is per window and channel (LibEMG sums its fourth moment over the whole batch);
//! - `MAVSLP` with more than two segments keeps each window's slopes together (LibEMG's
//!   reshape mixes windows);
//! - a value that is not finite (a flat window's logarithm or ratio) is 0, as LibEMG's own
//!   `fix_feature_errors=True` makes it, and `WENT` takes 0 · ln 0 as 0.

mod catalogue;
mod compute;
mod formulas;

use std::sync::Arc;

use rustfft::num_complex::Complex;

use super::fuzzyen::FuzzyEntropy;
use super::sampen::SampleEntropy;
use super::vmath::sum_by;
use crate::error::{Error, Result};
use crate::wavelet::{DwtPlan, Wavelet};
use formulas::*;
use Feature as F;

pub use catalogue::{
    group, named_sets, parameters, Feature, LibemgParams, NamedSet, EEG_BANDS, EEG_FEATURES,
    GROUPS, LIBEMG_FEATURES,
};

/// How a feature's values are laid out, as LibEMG lays them out.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Layout {
    /// One value per channel.
    PerChannel,
    /// `k` values per channel, channel-major (AR, CC).
    ChannelMajor(usize),
    /// `k` values per channel, index-major (DFTR bins, wavelet levels, MAVSLP slopes).
    IndexMajor(usize),
    /// Two blocks over channel pairs (i < j): the first value of every pair, then the
    /// second (RMSPHASOR, WLPHASOR).
    Pairs,
}

/// What a window needs computed once for its features.
#[derive(Clone, Copy, Debug, Default)]
struct Needs {
    /// The first and second differences.
    differences: bool,
    spectrum: bool,
    eeg: bool,
    wavelet: bool,
    sorted: bool,
    log_square: bool,
    phasor: bool,
}

/// One planned feature.
#[derive(Clone, Copy, Debug)]
struct Planned {
    feature: Feature,
    layout: Layout,
    /// Output index of value (channel, i), for the per-channel layouts.
    first: usize,
}

/// A planned set of registry features for windows of one length, channel count and rate.
pub struct RegistryFeatures {
    prefix: &'static str,
    params: LibemgParams,
    fs: f64,
    n: usize,
    channels: usize,
    features: Vec<Planned>,
    len: usize,
    needs: Needs,
    // Scratch, sized once.
    tmp: Vec<f64>,
    tmp2: Vec<f64>,
    d1: Vec<f64>,
    d2: Vec<f64>,
    sorted: Vec<f64>,
    sort_keys: Vec<i64>,
    logsq: Vec<f64>,
    logsq_d1: Vec<f64>,
    logsq_d2: Vec<f64>,
    fft: Option<Arc<dyn rustfft::Fft<f64>>>,
    nfft: usize,
    spec: Vec<Complex<f64>>,
    eeg_spec: Vec<Complex<f64>>,
    fft_scratch: Vec<Complex<f64>>,
    power: Vec<f64>,
    /// EEG: the five bands' absolute power of the current channel.
    bands: [f64; 5],
    /// EEG: the band of each one-sided bin (0 ..= nfft / 2), if any.
    band_of: Vec<Option<usize>>,
    dwt: Option<DwtPlan>,
    wavelet_level: usize,
    /// DFTR: each bin's FFT index range (frequencies strictly inside its edges).
    dftr_bins: Vec<(usize, usize)>,
    ar: Vec<f64>,
    ar_prev: Vec<f64>,
    fwd: Vec<f64>,
    bwd: Vec<f64>,
    fuzzy: FuzzyEntropy,
    sampen: SampleEntropy,
    rms: Vec<f64>,
    rms_d: Vec<f64>,
    wl: Vec<f64>,
    wl_d: Vec<f64>,
}

impl RegistryFeatures {
    /// Plans `names` (LibEMG or EEG feature names, case-insensitive; in output order) for
    /// `n`-sample windows of `channels` channels at `fs` Hz. `prefix` starts every column
    /// name (`libemg` or `eeg`).
    pub fn new(
        prefix: &'static str,
        names: &[String],
        params: &LibemgParams,
        fs: f64,
        n: usize,
        channels: usize,
    ) -> Result<Self> {
        params.check()?;
        if names.is_empty() {
            return Err(Error::config("features.names", "no features named"));
        }
        if !(fs.is_finite() && fs > 0.0) {
            return Err(Error::config(
                "signal.fs_hz",
                format!("{fs} Hz is not a rate"),
            ));
        }
        let nfft = n.next_power_of_two();
        let wavelet_level = ((fs / 2.0).ln() / 2f64.ln() - 1.0).floor().max(1.0) as usize;
        let mut needs = Needs::default();
        let mut features = Vec::new();
        let mut len = 0usize;
        for raw in names {
            let feature = Feature::parse(raw).ok_or_else(|| {
                Error::config(
                    "features.names",
                    format!("`{raw}` is not a LibEMG feature or EEG band (see docs/features.md)"),
                )
            })?;
            let name = feature.name();
            if features.iter().any(|f: &Planned| f.feature == feature) {
                return Err(Error::config(
                    "features.names",
                    format!("`{name}` is named twice"),
                ));
            }
            let bins = dftr_bins(fs);
            let layout = match feature {
                F::AR => Layout::ChannelMajor(params.AR_order),
                F::CC => Layout::ChannelMajor(params.CC_order),
                F::DFTR => Layout::IndexMajor(bins),
                F::MAVSLP => Layout::IndexMajor(params.MAVSLP_segment - 1),
                F::WENG | F::WV | F::WWL | F::WENT => Layout::IndexMajor(wavelet_level + 1),
                F::RMSPHASOR | F::WLPHASOR => Layout::Pairs,
                _ => Layout::PerChannel,
            };
            if feature == F::DFTR && bins == 0 {
                return Err(Error::config(
                    "features.names",
                    format!("DFTR has no bin below the Nyquist frequency of {fs} Hz"),
                ));
            }
            if feature == F::MAVSLP && n < params.MAVSLP_segment {
                return Err(Error::config(
                    "features.libemg.MAVSLP_segment",
                    format!("{} segments of a {n}-sample window", params.MAVSLP_segment),
                ));
            }
            let min_len = match feature {
                F::SAMPEN => params.SAMPEN_dim + 3,
                F::FUZZYEN => params.FUZZYEN_dim + 3,
                F::AR => params.AR_order + 2,
                F::CC => params.CC_order + 2,
                _ => 3,
            };
            if n < min_len {
                return Err(Error::config(
                    "signal.window_ms",
                    format!("{name} needs windows of at least {min_len} samples, not {n}"),
                ));
            }
            needs.differences |= matches!(
                feature,
                F::WL
                    | F::MFL
                    | F::WAMP
                    | F::DASDV
                    | F::MAVFD
                    | F::PAP
                    | F::MZP
                    | F::COR
                    | F::MDIFF
                    | F::MOB
                    | F::COMP
                    | F::M0
                    | F::M2
                    | F::M4
                    | F::SPARSI
                    | F::IRF
                    | F::WLF
                    | F::RMSPHASOR
                    | F::WLPHASOR
            );
            match feature {
                F::MDF | F::MNF | F::MNP | F::SM | F::DFTR => needs.spectrum = true,
                F::WENG | F::WV | F::WWL | F::WENT => needs.wavelet = true,
                F::LS => needs.sorted = true,
                F::RMSPHASOR | F::WLPHASOR => needs.phasor = true,
                F::M0 | F::M2 | F::M4 | F::SPARSI | F::IRF | F::WLF => needs.log_square = true,
                f if f.eeg_band().is_some() => needs.eeg = true,
                _ => {}
            }
            let width = match layout {
                Layout::PerChannel => channels,
                Layout::ChannelMajor(k) | Layout::IndexMajor(k) => k * channels,
                Layout::Pairs => channels * channels.saturating_sub(1),
            };
            features.push(Planned {
                feature,
                layout,
                first: len,
            });
            len += width;
        }
        if len == 0 {
            return Err(Error::config(
                "features.names",
                "the features give no values (a phasor feature needs two channels)",
            ));
        }
        let fft = (needs.spectrum || needs.eeg)
            .then(|| rustfft::FftPlanner::<f64>::new().plan_fft_forward(nfft));
        let scratch_len = fft.as_ref().map_or(0, |f| f.get_inplace_scratch_len());
        let dwt = if needs.wavelet {
            Some(DwtPlan::new(n, Wavelet::by_name("sym8")?, wavelet_level)?)
        } else {
            None
        };
        // `tmp` and `tmp2` hold a window, or every wavelet band one after another (more than
        // a window: each level keeps taps − 1 samples of its extension).
        let scratch_n = dwt.as_ref().map_or(n, |p| {
            let bands: usize = (1..=p.level())
                .filter_map(|l| p.detail(l).map(<[f64]>::len))
                .sum::<usize>()
                + p.approx_len();
            bands.max(n)
        });
        let ar_order = params.AR_order.max(params.CC_order);
        Ok(RegistryFeatures {
            prefix,
            params: params.clone(),
            fs,
            n,
            channels,
            features,
            len,
            needs,
            tmp: vec![0.0; scratch_n],
            tmp2: vec![0.0; scratch_n],
            d1: vec![0.0; n - 1],
            d2: vec![0.0; n - 2],
            sorted: vec![0.0; n],
            sort_keys: vec![0; n],
            logsq: vec![0.0; n],
            logsq_d1: vec![0.0; n - 1],
            logsq_d2: vec![0.0; n - 2],
            fft,
            nfft,
            spec: vec![Complex::new(0.0, 0.0); nfft],
            eeg_spec: vec![Complex::new(0.0, 0.0); nfft],
            fft_scratch: vec![Complex::new(0.0, 0.0); scratch_len],
            power: vec![0.0; nfft / 2 + 1],
            bands: [0.0; 5],
            band_of: (0..=nfft / 2)
                .map(|k| {
                    let f = k as f64 * (fs / nfft as f64);
                    EEG_BANDS.iter().position(|&(lo, hi)| f >= lo && f < hi)
                })
                .collect(),
            dwt,
            wavelet_level,
            dftr_bins: {
                let f = |k: usize| k as f64 * fs / nfft as f64;
                let mut lo = 20.0;
                let mut bins = Vec::new();
                for &hi in DFTR_UPPER.iter().take(dftr_bins(fs)) {
                    let inside: Vec<usize> =
                        (0..nfft / 2).filter(|&k| f(k) > lo && f(k) < hi).collect();
                    // An empty range gives 0 / 0, which `finite` turns into 0 as LibEMG's fix.
                    bins.push(
                        inside
                            .first()
                            .map_or((0, 0), |&a| (a, inside[inside.len() - 1] + 1)),
                    );
                    lo = hi;
                }
                bins
            },
            ar: vec![0.0; ar_order + 1],
            ar_prev: vec![0.0; ar_order + 1],
            fwd: vec![0.0; n],
            bwd: vec![0.0; n],
            fuzzy: FuzzyEntropy::new(n, params.FUZZYEN_dim),
            sampen: SampleEntropy::new(n),
            rms: vec![0.0; channels],
            rms_d: vec![0.0; channels],
            wl: vec![0.0; channels],
            wl_d: vec![0.0; channels],
        })
    }

    /// Column names: `<prefix>.ch<k>.<NAME>`, `<prefix>.ch<k>.<NAME><i>` (1-based) for a
    /// feature with several values per channel, `<prefix>.ch<a>-ch<b>.<NAME><1|2>` for a
    /// channel pair's.
    pub fn names(&self) -> Vec<String> {
        let mut out = vec![String::new(); self.len];
        for f in &self.features {
            let p = self.prefix;
            match f.layout {
                Layout::PerChannel => {
                    for c in 0..self.channels {
                        out[f.first + c] = format!("{p}.ch{}.{}", c + 1, f.feature.name());
                    }
                }
                Layout::ChannelMajor(k) => {
                    for c in 0..self.channels {
                        for i in 0..k {
                            out[f.first + c * k + i] =
                                format!("{p}.ch{}.{}{}", c + 1, f.feature.name(), i + 1);
                        }
                    }
                }
                Layout::IndexMajor(k) => {
                    for i in 0..k {
                        for c in 0..self.channels {
                            out[f.first + i * self.channels + c] =
                                format!("{p}.ch{}.{}{}", c + 1, f.feature.name(), i + 1);
                        }
                    }
                }
                Layout::Pairs => {
                    let pairs = self.channels * self.channels.saturating_sub(1) / 2;
                    let mut q = 0;
                    for a in 0..self.channels {
                        for b in a + 1..self.channels {
                            out[f.first + q] =
                                format!("{p}.ch{}-ch{}.{}1", a + 1, b + 1, f.feature.name());
                            out[f.first + pairs + q] =
                                format!("{p}.ch{}-ch{}.{}2", a + 1, b + 1, f.feature.name());
                            q += 1;
                        }
                    }
                }
            }
        }
        out
    }

    /// Number of values per window.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no values are produced (never, once planned).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Fills `out` from one window: `channels` rows of `n` samples, back to back.
    pub fn extract_rows(&mut self, data: &[f64], out: &mut [f64]) {
        let n = self.n;
        for (c, x) in data.chunks_exact(n).enumerate().take(self.channels) {
            self.prepare(x);
            for k in 0..self.features.len() {
                let f = self.features[k];
                match f.layout {
                    Layout::PerChannel => {
                        out[f.first + c] = finite(self.scalar(f.feature, x));
                    }
                    Layout::ChannelMajor(k) => {
                        let at = f.first + c * k;
                        self.multi(f.feature, x, k, &mut out[at..at + k]);
                    }
                    Layout::IndexMajor(k) => {
                        let mut vals = [0.0f64; 64];
                        self.multi(f.feature, x, k, &mut vals[..k]);
                        for (i, v) in vals[..k].iter().enumerate() {
                            out[f.first + i * self.channels + c] = *v;
                        }
                    }
                    Layout::Pairs => {}
                }
            }
            if self.needs.phasor {
                // Per-channel magnitudes for the phasor features.
                let n = x.len() as f64;
                self.rms[c] = (sum_by(x, |v| v * v) / n).sqrt();
                self.rms_d[c] = (sum_by(&self.d1, |v| v * v) / (n - 1.0)).sqrt();
                self.wl[c] = sum_by(&self.d1, f64::abs);
                self.wl_d[c] = sum_by(&self.d2, f64::abs);
            }
        }
        for f in self.features.iter().filter(|f| f.layout == Layout::Pairs) {
            let (a_mag, d_mag) = if f.feature == F::RMSPHASOR {
                (&self.rms, &self.rms_d)
            } else {
                (&self.wl, &self.wl_d)
            };
            let ch = self.channels;
            let pairs = ch * (ch - 1) / 2;
            let unit = |k: usize| {
                let t = k as f64 * 2.0 * std::f64::consts::PI / ch as f64;
                // LibEMG holds the unit phasors in complex64.
                Complex::new(t.cos() as f32 as f64, t.sin() as f32 as f64)
            };
            let mut q = 0;
            for i in 0..ch {
                for j in i + 1..ch {
                    let dr = (unit(i) * a_mag[i] - unit(j) * a_mag[j]).norm();
                    let dd = (unit(i) * d_mag[i] - unit(j) * d_mag[j]).norm();
                    out[f.first + q] = finite(dr.ln());
                    out[f.first + pairs + q] = finite((dr / dd).ln());
                    q += 1;
                }
            }
        }
    }
}

impl myograsp_core::features::FeatureExtractor for RegistryFeatures {
    fn len(&self) -> usize {
        self.len
    }

    fn names(&self) -> Vec<String> {
        RegistryFeatures::names(self)
    }

    fn extract(
        &mut self,
        window: ndarray::ArrayView2<'_, f64>,
        out: &mut [f64],
    ) -> myograsp_core::Result<()> {
        myograsp_core::features::check_shape(window, self.channels, self.n, out.len(), self.len)?;
        let data = window.as_slice().ok_or_else(|| {
            myograsp_core::Error::data("features", "window rows are not contiguous")
        })?;
        self.extract_rows(data, out);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_feature_name_parses_to_its_feature_and_eeg_bands_are_typed() {
        for f in Feature::ALL {
            assert_eq!(Feature::parse(&f.name().to_ascii_lowercase()), Some(f));
        }
        assert_eq!(
            Feature::ALL.len(),
            LIBEMG_FEATURES.len() + EEG_FEATURES.len()
        );
        assert_eq!(Feature::DELTA.eeg_band(), Some((0, false)));
        assert_eq!(Feature::RALPHA.eeg_band(), Some((2, true)));
        assert_eq!(Feature::MAV.eeg_band(), None);
        assert_eq!(Feature::parse("BAND0"), None);
    }

    use super::*;

    fn all() -> Vec<String> {
        LIBEMG_FEATURES
            .iter()
            .chain(EEG_FEATURES.iter())
            .map(|s| s.to_string())
            .collect()
    }

    #[test]
    fn a_flat_window_gives_finite_values_and_pairs_are_named() {
        let mut ex =
            RegistryFeatures::new("libemg", &all(), &LibemgParams::default(), 500.0, 125, 3)
                .unwrap();
        let mut out = vec![f64::NAN; ex.len()];
        ex.extract_rows(&[0.0; 375], &mut out);
        assert!(out.iter().all(|v| v.is_finite()), "{out:?}");
        let names = ex.names();
        assert_eq!(names.len(), ex.len());
        assert!(names.contains(&"libemg.ch1-ch3.RMSPHASOR1".to_string()));
        assert!(names.contains(&"libemg.ch2-ch3.WLPHASOR2".to_string()));
        // sym8 at 500 Hz: level 6, so 7 coefficient bands per channel.
        assert!(names.contains(&"libemg.ch3.WENT7".to_string()));
        assert!(!names.contains(&"libemg.ch3.WENT8".to_string()));
        assert!(names.contains(&"libemg.ch1.RGAMMA".to_string()));
        let unique: std::collections::BTreeSet<_> = names.iter().collect();
        assert_eq!(unique.len(), names.len());
    }

    #[test]
    fn every_feature_at_extreme_rates_lengths_and_parameters_is_finite_or_refused() {
        let lo = LibemgParams {
            AR_order: 1,
            CC_order: 1,
            MAVSLP_segment: 2,
            TM_order: 1,
            SM_order: 0,
            SAMPEN_dim: 2,
            FUZZYEN_dim: 2,
            FUZZYEN_win: 1,
            ..LibemgParams::default()
        };
        let hi = LibemgParams {
            AR_order: 32,
            CC_order: 32,
            MAVSLP_segment: 64,
            TM_order: 10,
            SM_order: 10,
            SAMPEN_dim: 10,
            SAMPEN_tolerance: 1e3,
            FUZZYEN_dim: 10,
            FUZZYEN_tolerance: 1e-9,
            FUZZYEN_win: 10,
            ..LibemgParams::default()
        };
        let mut planned = 0;
        for fs in [1.0, 3.0, 40.0, 200.0, 1e6] {
            for n in [3usize, 13, 64, 65, 300] {
                for p in [&lo, &hi, &LibemgParams::default()] {
                    for name in all() {
                        let Ok(mut ex) = RegistryFeatures::new(
                            "libemg",
                            std::slice::from_ref(&name),
                            p,
                            fs,
                            n,
                            2,
                        ) else {
                            continue;
                        };
                        planned += 1;
                        let mut out = vec![f64::NAN; ex.len()];
                        let wave: Vec<f64> = (0..2 * n)
                            .map(|i| ((i * 7919) % 101) as f64 / 50.0 - 1.0)
                            .collect();
                        for data in [wave, vec![0.0; 2 * n], vec![1e6; 2 * n]] {
                            ex.extract_rows(&data, &mut out);
                            assert!(out.iter().all(|v| v.is_finite()), "{name} fs {fs} n {n}");
                        }
                    }
                }
            }
        }
        assert!(planned > 1000, "{planned}");
    }

    #[test]
    fn a_feature_planned_with_all_others_gives_what_it_gives_alone() {
        // Shared scratch must not carry one feature's values into another's (the scratch
        // also holds wavelet bands, longer than a very short window).
        let mut rng = crate::rng::Rng::new(21);
        let names = all();
        for (n, fs) in [(5usize, 1000.0), (9, 500.0), (125, 500.0)] {
            let channels = 2;
            let data: Vec<f64> = (0..n * channels).map(|_| rng.normal() * 0.1).collect();
            let p = LibemgParams {
                AR_order: 2,
                CC_order: 2,
                MAVSLP_segment: 2,
                ..LibemgParams::default()
            };
            let mut together =
                RegistryFeatures::new("libemg", &names, &p, fs, n, channels).unwrap();
            let mut all_out = vec![0.0; together.len()];
            together.extract_rows(&data, &mut all_out);
            let all_names = together.names();
            for name in &names {
                let mut alone = RegistryFeatures::new(
                    "libemg",
                    std::slice::from_ref(name),
                    &p,
                    fs,
                    n,
                    channels,
                )
                .unwrap();
                let mut out = vec![0.0; alone.len()];
                alone.extract_rows(&data, &mut out);
                for (col, v) in alone.names().iter().zip(&out) {
                    let at = all_names.iter().position(|c| c == col).unwrap();
                    assert_eq!(
                        v.to_bits(),
                        all_out[at].to_bits(),
                        "{col}, n = {n}: {v} alone"
                    );
                }
            }
        }
    }

    #[test]
    fn groups_and_bad_names_and_short_windows_are_handled() {
        assert_eq!(group("TDPSD").unwrap().len(), 6);
        assert!(GROUPS.iter().all(|g| group(g).is_some()));
        assert!(GROUPS
            .iter()
            .flat_map(|g| group(g).unwrap().iter())
            .all(|n| Feature::parse(n).is_some()));
        let p = LibemgParams::default();
        let e = RegistryFeatures::new("libemg", &["NOPE".into()], &p, 500.0, 125, 2)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("NOPE"), "{e}");
        let e = RegistryFeatures::new("libemg", &["SAMPEN".into()], &p, 500.0, 4, 2)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("at least 5 samples"), "{e}");
        // One channel has no pairs: a phasor feature alone gives no values.
        assert!(RegistryFeatures::new("libemg", &["RMSPHASOR".into()], &p, 500.0, 125, 1).is_err());
        // At 40 Hz no DFTR bin lies below Nyquist.
        assert!(RegistryFeatures::new("libemg", &["DFTR".into()], &p, 40.0, 125, 1).is_err());
    }
}
