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

use std::sync::Arc;

use rustfft::num_complex::Complex;
use serde::{Deserialize, Serialize};

use super::fuzzyen::FuzzyEntropy;
use super::sampen::SampleEntropy;
use super::vmath::{exp_into, from_order_key, ln_into, order_key, sum_by, sum_by2, variance};
use crate::error::{Error, Result};
use crate::wavelet::{DwtPlan, Wavelet};
use Feature as F;

/// LibEMG's feature parameters (`[features.libemg]`), by LibEMG's names and defaults.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
#[allow(non_snake_case)]
pub struct LibemgParams {
    /// WAMP: count of |Δx| above this.
    pub WAMP_threshold: f64,
    /// SSC: count of (x₁ − x₀)(x₁ − x₂) at or above this.
    pub SSC_threshold: f64,
    /// AR: model order (Burg, as `librosa.lpc`).
    pub AR_order: usize,
    /// CC: cepstral order.
    pub CC_order: usize,
    /// MAVSLP: segments per window.
    pub MAVSLP_segment: usize,
    /// TM: moment order.
    pub TM_order: i32,
    /// SM: spectral moment order.
    pub SM_order: i32,
    /// SAMPEN: embedding dimension.
    pub SAMPEN_dim: usize,
    /// SAMPEN: tolerance (in standard deviations of the window).
    pub SAMPEN_tolerance: f64,
    /// FUZZYEN: embedding dimension.
    pub FUZZYEN_dim: usize,
    /// FUZZYEN: tolerance (times the window's standard deviation).
    pub FUZZYEN_tolerance: f64,
    /// FUZZYEN: exponent of the fuzzy membership.
    pub FUZZYEN_win: i32,
}

impl Default for LibemgParams {
    fn default() -> Self {
        LibemgParams {
            WAMP_threshold: 2e-3,
            SSC_threshold: 0.0,
            AR_order: 4,
            CC_order: 4,
            MAVSLP_segment: 2,
            TM_order: 3,
            SM_order: 2,
            SAMPEN_dim: 2,
            SAMPEN_tolerance: 0.3,
            FUZZYEN_dim: 2,
            FUZZYEN_tolerance: 0.3,
            FUZZYEN_win: 2,
        }
    }
}

impl LibemgParams {
    /// Checks every value's range; errors name the field.
    pub fn check(&self) -> Result<()> {
        use crate::error::check_range as range;
        let f = |k: &str| format!("features.libemg.{k}");
        range(&f("WAMP_threshold"), self.WAMP_threshold, 0.0, 1e12)?;
        range(&f("SSC_threshold"), self.SSC_threshold, -1e12, 1e12)?;
        range(&f("SAMPEN_tolerance"), self.SAMPEN_tolerance, 1e-9, 1e3)?;
        range(&f("FUZZYEN_tolerance"), self.FUZZYEN_tolerance, 1e-9, 1e3)?;
        let int = |k: &str, v: i64, lo: i64, hi: i64| {
            if (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(Error::config(
                    f(k),
                    format!("{v} is not within {lo}..={hi}"),
                ))
            }
        };
        int("AR_order", self.AR_order as i64, 1, 32)?;
        int("CC_order", self.CC_order as i64, 1, 32)?;
        int("MAVSLP_segment", self.MAVSLP_segment as i64, 2, 64)?;
        int("TM_order", self.TM_order as i64, 1, 10)?;
        int("SM_order", self.SM_order as i64, 0, 10)?;
        int("SAMPEN_dim", self.SAMPEN_dim as i64, 2, 10)?;
        int("FUZZYEN_dim", self.FUZZYEN_dim as i64, 2, 10)?;
        int("FUZZYEN_win", self.FUZZYEN_win as i64, 1, 10)
    }
}

/// LibEMG's feature names, in `get_feature_list()` order.
pub const LIBEMG_FEATURES: [&str; 50] = [
    "MAV",
    "ZC",
    "SSC",
    "WL",
    "LS",
    "MFL",
    "MSR",
    "WAMP",
    "RMS",
    "IAV",
    "DASDV",
    "VAR",
    "M0",
    "M2",
    "M4",
    "SPARSI",
    "IRF",
    "WLF",
    "AR",
    "CC",
    "LD",
    "MAVFD",
    "MAVSLP",
    "MDF",
    "MNF",
    "MNP",
    "MPK",
    "SKEW",
    "KURT",
    "RMSPHASOR",
    "PAP",
    "WLPHASOR",
    "MZP",
    "TM",
    "SM",
    "SAMPEN",
    "FUZZYEN",
    "DFTR",
    "ISD",
    "COR",
    "MDIFF",
    "MLK",
    "ACT",
    "MOB",
    "COMP",
    "WENG",
    "WV",
    "WWL",
    "WENT",
    "MEAN",
];

/// EEG band power: absolute (`DELTA` … `GAMMA`) and relative (`RDELTA` … `RGAMMA`).
pub const EEG_FEATURES: [&str; 10] = [
    "DELTA", "THETA", "ALPHA", "BETA", "GAMMA", "RDELTA", "RTHETA", "RALPHA", "RBETA", "RGAMMA",
];

/// The EEG bands in Hz, `[lo, hi)`.
pub const EEG_BANDS: [(f64, f64); 5] = [
    (0.5, 4.0),
    (4.0, 8.0),
    (8.0, 13.0),
    (13.0, 30.0),
    (30.0, 45.0),
];

/// A registry feature: LibEMG's by its name, or an EEG band power. Names are parsed to it
/// once, when a set is planned; every window dispatches on it.
#[allow(clippy::upper_case_acronyms, non_camel_case_types, missing_docs)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Feature {
    MAV,
    ZC,
    SSC,
    WL,
    LS,
    MFL,
    MSR,
    WAMP,
    RMS,
    IAV,
    DASDV,
    VAR,
    M0,
    M2,
    M4,
    SPARSI,
    IRF,
    WLF,
    AR,
    CC,
    LD,
    MAVFD,
    MAVSLP,
    MDF,
    MNF,
    MNP,
    MPK,
    SKEW,
    KURT,
    RMSPHASOR,
    PAP,
    WLPHASOR,
    MZP,
    TM,
    SM,
    SAMPEN,
    FUZZYEN,
    DFTR,
    ISD,
    COR,
    MDIFF,
    MLK,
    ACT,
    MOB,
    COMP,
    WENG,
    WV,
    WWL,
    WENT,
    MEAN,
    DELTA,
    THETA,
    ALPHA,
    BETA,
    GAMMA,
    RDELTA,
    RTHETA,
    RALPHA,
    RBETA,
    RGAMMA,
}

impl Feature {
    /// Every registry feature: LibEMG's in `get_feature_list()` order, then the EEG bands.
    pub const ALL: [Feature; 60] = [
        Feature::MAV,
        Feature::ZC,
        Feature::SSC,
        Feature::WL,
        Feature::LS,
        Feature::MFL,
        Feature::MSR,
        Feature::WAMP,
        Feature::RMS,
        Feature::IAV,
        Feature::DASDV,
        Feature::VAR,
        Feature::M0,
        Feature::M2,
        Feature::M4,
        Feature::SPARSI,
        Feature::IRF,
        Feature::WLF,
        Feature::AR,
        Feature::CC,
        Feature::LD,
        Feature::MAVFD,
        Feature::MAVSLP,
        Feature::MDF,
        Feature::MNF,
        Feature::MNP,
        Feature::MPK,
        Feature::SKEW,
        Feature::KURT,
        Feature::RMSPHASOR,
        Feature::PAP,
        Feature::WLPHASOR,
        Feature::MZP,
        Feature::TM,
        Feature::SM,
        Feature::SAMPEN,
        Feature::FUZZYEN,
        Feature::DFTR,
        Feature::ISD,
        Feature::COR,
        Feature::MDIFF,
        Feature::MLK,
        Feature::ACT,
        Feature::MOB,
        Feature::COMP,
        Feature::WENG,
        Feature::WV,
        Feature::WWL,
        Feature::WENT,
        Feature::MEAN,
        Feature::DELTA,
        Feature::THETA,
        Feature::ALPHA,
        Feature::BETA,
        Feature::GAMMA,
        Feature::RDELTA,
        Feature::RTHETA,
        Feature::RALPHA,
        Feature::RBETA,
        Feature::RGAMMA,
    ];

    /// Its name (LibEMG's, or the EEG band's).
    pub fn name(self) -> &'static str {
        match self {
            Feature::MAV => "MAV",
            Feature::ZC => "ZC",
            Feature::SSC => "SSC",
            Feature::WL => "WL",
            Feature::LS => "LS",
            Feature::MFL => "MFL",
            Feature::MSR => "MSR",
            Feature::WAMP => "WAMP",
            Feature::RMS => "RMS",
            Feature::IAV => "IAV",
            Feature::DASDV => "DASDV",
            Feature::VAR => "VAR",
            Feature::M0 => "M0",
            Feature::M2 => "M2",
            Feature::M4 => "M4",
            Feature::SPARSI => "SPARSI",
            Feature::IRF => "IRF",
            Feature::WLF => "WLF",
            Feature::AR => "AR",
            Feature::CC => "CC",
            Feature::LD => "LD",
            Feature::MAVFD => "MAVFD",
            Feature::MAVSLP => "MAVSLP",
            Feature::MDF => "MDF",
            Feature::MNF => "MNF",
            Feature::MNP => "MNP",
            Feature::MPK => "MPK",
            Feature::SKEW => "SKEW",
            Feature::KURT => "KURT",
            Feature::RMSPHASOR => "RMSPHASOR",
            Feature::PAP => "PAP",
            Feature::WLPHASOR => "WLPHASOR",
            Feature::MZP => "MZP",
            Feature::TM => "TM",
            Feature::SM => "SM",
            Feature::SAMPEN => "SAMPEN",
            Feature::FUZZYEN => "FUZZYEN",
            Feature::DFTR => "DFTR",
            Feature::ISD => "ISD",
            Feature::COR => "COR",
            Feature::MDIFF => "MDIFF",
            Feature::MLK => "MLK",
            Feature::ACT => "ACT",
            Feature::MOB => "MOB",
            Feature::COMP => "COMP",
            Feature::WENG => "WENG",
            Feature::WV => "WV",
            Feature::WWL => "WWL",
            Feature::WENT => "WENT",
            Feature::MEAN => "MEAN",
            Feature::DELTA => "DELTA",
            Feature::THETA => "THETA",
            Feature::ALPHA => "ALPHA",
            Feature::BETA => "BETA",
            Feature::GAMMA => "GAMMA",
            Feature::RDELTA => "RDELTA",
            Feature::RTHETA => "RTHETA",
            Feature::RALPHA => "RALPHA",
            Feature::RBETA => "RBETA",
            Feature::RGAMMA => "RGAMMA",
        }
    }

    /// The feature a name stands for (case-insensitive).
    pub fn parse(name: &str) -> Option<Feature> {
        Feature::ALL
            .into_iter()
            .find(|f| f.name().eq_ignore_ascii_case(name))
    }

    /// An EEG feature's band (0 = delta … 4 = gamma) and whether it is relative (`R…`).
    pub fn eeg_band(self) -> Option<(usize, bool)> {
        use Feature::*;
        Some(match self {
            DELTA => (0, false),
            THETA => (1, false),
            ALPHA => (2, false),
            BETA => (3, false),
            GAMMA => (4, false),
            RDELTA => (0, true),
            RTHETA => (1, true),
            RALPHA => (2, true),
            RBETA => (3, true),
            RGAMMA => (4, true),
            _ => return None,
        })
    }
}

/// LibEMG's feature groups (`get_feature_groups()`), and `EEG` (band power).
pub fn group(name: &str) -> Option<&'static [&'static str]> {
    Some(match name {
        "HTD" => &["MAV", "ZC", "SSC", "WL"],
        "TSTD" => &[
            "MAVFD", "DASDV", "WAMP", "ZC", "MFL", "SAMPEN", "M0", "M2", "M4", "SPARSI", "IRF",
            "WLF",
        ],
        "DFTR" => &["DFTR"],
        "ITD" => &["ISD", "COR", "MDIFF", "MLK"],
        "HJORTH" => &["ACT", "MOB", "COMP"],
        "LS4" => &["LS", "MFL", "MSR", "WAMP"],
        "LS9" => &[
            "LS", "MFL", "MSR", "WAMP", "ZC", "RMS", "IAV", "DASDV", "VAR",
        ],
        "TDPSD" => &["M0", "M2", "M4", "SPARSI", "IRF", "WLF"],
        "TDAR" => &["MAV", "ZC", "SSC", "WL", "AR"],
        "MSWT" => &["WENG", "WV", "WWL", "WENT"],
        "EEG" => &EEG_FEATURES,
        _ => return None,
    })
}

/// The group names [`group`] knows.
pub const GROUPS: [&str; 11] = [
    "HTD", "TSTD", "DFTR", "ITD", "HJORTH", "LS4", "LS9", "TDPSD", "TDAR", "MSWT", "EEG",
];

/// The parameters (by LibEMG's name) a registry feature reads; `*_fs` is always the
/// recording's rate.
pub fn parameters(name: &str) -> &'static [&'static str] {
    match name {
        "WAMP" => &["WAMP_threshold"],
        "SSC" => &["SSC_threshold"],
        "AR" => &["AR_order"],
        "CC" => &["CC_order"],
        "MAVSLP" => &["MAVSLP_segment"],
        "TM" => &["TM_order"],
        "SM" => &["SM_order", "fs"],
        "SAMPEN" => &["SAMPEN_dim", "SAMPEN_tolerance"],
        "FUZZYEN" => &["FUZZYEN_dim", "FUZZYEN_tolerance", "FUZZYEN_win"],
        "MDF" | "MNF" | "DFTR" | "WENG" | "WV" | "WWL" | "WENT" => &["fs"],
        n if EEG_FEATURES.contains(&n) => &["fs"],
        _ => &[],
    }
}

/// One named feature set, as `[features]` selects it.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedSet {
    /// The set's name (`paper`, `hudgins`, a LibEMG group …).
    pub name: &'static str,
    /// The `[features]` lines that select it.
    pub selects: String,
    /// Its features per channel, in output order.
    pub features: Vec<&'static str>,
}

/// Every named set myograsp computes: its own (`paper`, `hudgins`, `amplitude`, computed by
/// their own extractors), LibEMG's groups, and EEG band power (computed by the registry).
pub fn named_sets() -> Vec<NamedSet> {
    let mut out = vec![
        NamedSet {
            name: "paper",
            selects: "set = \"paper\"  (per wavelet of `wavelets`, level `level`)".into(),
            features: super::A3_FEATURES.to_vec(),
        },
        NamedSet {
            name: "hudgins",
            selects: "set = \"hudgins\"".into(),
            features: vec!["mav", "zc", "ssc", "wl"],
        },
        NamedSet {
            name: "amplitude",
            selects: "set = \"amplitude\"".into(),
            features: vec!["mav"],
        },
    ];
    for g in GROUPS {
        let set = if g == "EEG" { "eeg" } else { "libemg" };
        out.push(NamedSet {
            name: g,
            selects: format!("set = \"{set}\"\ngroup = \"{g}\""),
            features: group(g).map(|f| f.to_vec()).unwrap_or_default(),
        });
    }
    out
}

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

    /// The per-channel work every feature of this plan shares.
    fn prepare(&mut self, x: &[f64]) {
        if self.needs.differences {
            differences(x, &mut self.d1);
            differences(&self.d1, &mut self.d2);
        }
        if self.needs.sorted {
            // Sorted through order-preserving integer keys (faster than a float comparator).
            for (k, &v) in self.sort_keys.iter_mut().zip(x) {
                *k = order_key(v);
            }
            self.sort_keys.sort_unstable();
            for (s, &k) in self.sorted.iter_mut().zip(&self.sort_keys) {
                *s = from_order_key(k);
            }
        }
        if self.needs.log_square {
            let eps = f64::EPSILON;
            let t = &mut self.tmp[..x.len()];
            for (t, &v) in t.iter_mut().zip(x) {
                *t = v * v + eps;
            }
            ln_into(t, &mut self.logsq);
            differences(&self.logsq, &mut self.logsq_d1);
            differences(&self.logsq_d1, &mut self.logsq_d2);
        }
        if let Some(fft) = &self.fft {
            if self.needs.spectrum {
                let scale = 1.0 / x.len() as f64;
                for (k, s) in self.spec.iter_mut().enumerate() {
                    *s = Complex::new(x.get(k).map_or(0.0, |v| v * scale), 0.0);
                }
                fft.process_with_scratch(&mut self.spec, &mut self.fft_scratch);
                for (p, v) in self.power.iter_mut().zip(&self.spec[..self.nfft / 2]) {
                    *p = v.norm_sqr();
                }
            }
            if self.needs.eeg {
                let mean = sum_by(x, |v| v) / x.len() as f64;
                for (k, s) in self.eeg_spec.iter_mut().enumerate() {
                    *s = Complex::new(x.get(k).map_or(0.0, |v| v - mean), 0.0);
                }
                fft.process_with_scratch(&mut self.eeg_spec, &mut self.fft_scratch);
                self.band_power();
            }
        }
        if let Some(plan) = self.dwt.as_mut() {
            // Lengths were fixed at planning; a window of the planned length cannot fail.
            let _ = plan.decompose(x);
        }
    }

    fn scalar(&mut self, f: Feature, x: &[f64]) -> f64 {
        let n = x.len() as f64;
        let d1 = &self.d1;
        let d2 = &self.d2;
        let sum_sq = |v: &[f64]| sum_by(v, |a| a * a);
        let p = &self.params;
        match f {
            F::MAV => sum_by(x, f64::abs) / n,
            F::MEAN => sum_by(x, |v| v) / n,
            F::ZC => x
                .windows(2)
                .filter(|w| (sign(w[1]) - sign(w[0])).abs() == 2.0)
                .count() as f64,
            F::SSC => x
                .windows(3)
                .filter(|w| (w[1] - w[0]) * (w[1] - w[2]) >= p.SSC_threshold)
                .count() as f64,
            F::WL => sum_by(d1, f64::abs),
            F::LS => {
                let s = &self.sorted;
                let b0 = sum_by(x, |v| v) / n;
                let b1 = s
                    .iter()
                    .enumerate()
                    .skip(1)
                    .map(|(i, v)| i as f64 / (n - 1.0) * v)
                    .sum::<f64>()
                    / n;
                2.0 * b1 - b0
            }
            F::MFL => sum_by(d1, f64::abs).log10(),
            F::MSR => {
                // The mean of the principal complex square root.
                let (re, im) = x.iter().fold((0.0, 0.0), |(r, i), &v| {
                    if v >= 0.0 {
                        (r + v.sqrt(), i)
                    } else {
                        (r, i + (-v).sqrt())
                    }
                });
                (re / n).hypot(im / n)
            }
            F::WAMP => d1.iter().filter(|v| v.abs() > p.WAMP_threshold).count() as f64,
            F::RMS => (sum_sq(x) / n).sqrt(),
            F::IAV => sum_by(x, f64::abs),
            F::DASDV => (sum_sq(d1) / (n - 1.0)).sqrt(),
            F::VAR => variance(x),
            F::M0 | F::M2 | F::M4 | F::SPARSI | F::IRF | F::WLF => {
                let (ebp, efp) = if f == F::WLF {
                    (
                        waveform_ratio(d1, d2),
                        waveform_ratio(&self.logsq_d1, &self.logsq_d2),
                    )
                } else {
                    // The six moments' 0.1-th powers, as exp(0.1 · ln v), in lanes together.
                    let mut m = [0.0f64; 6];
                    m[..3].copy_from_slice(&tdpsd_bases(x, d1, d2));
                    m[3..].copy_from_slice(&tdpsd_bases(
                        &self.logsq,
                        &self.logsq_d1,
                        &self.logsq_d2,
                    ));
                    let mut l = [0.0f64; 6];
                    ln_into(&m, &mut l);
                    l.iter_mut().for_each(|v| *v *= 0.1);
                    exp_into(&l, &mut m);
                    let m = m.map(|v| v / 0.1);
                    (tdpsd(f, m[0], m[1], m[2]), tdpsd(f, m[3], m[4], m[5]))
                };
                -2.0 * efp * ebp / (efp * efp + ebp * ebp)
            }
            F::LD => {
                // The scratch can be longer than the window (it also holds wavelet bands).
                let (t, l) = (&mut self.tmp[..x.len()], &mut self.tmp2[..x.len()]);
                for (t, &v) in t.iter_mut().zip(x) {
                    *t = v.abs() + 1.0;
                }
                ln_into(t, l);
                (sum_by(l, |v| v) / n).exp()
            }
            F::MAVFD => sum_by(d1, f64::abs) / (n - 1.0),
            F::MPK => x.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            // scipy.stats: undefined (NaN, then 0) where the variance is within rounding of
            // zero relative to the mean.
            F::SKEW => moment_ratio(x, 3, |m2| m2.powf(1.5)),
            F::KURT => moment_ratio(x, 4, |m2| m2 * m2),
            F::PAP => {
                let (m0, m2, m4) = (sum_sq(x).sqrt(), sum_sq(d1).sqrt(), sum_sq(d2).sqrt());
                m0 / (m4 / m2)
            }
            F::MZP => (sum_sq(d1) / n).sqrt(),
            F::TM => sum_by(x, |v| v.powi(p.TM_order).abs()) / n,
            F::ISD => sum_sq(x),
            F::COR => {
                let isd = sum_sq(x);
                (sum_sq(d1) / n) / ((sum_sq(d2) / n) * isd)
            }
            F::MDIFF => sum_sq(d1) / n,
            F::MLK => (sum_by(x, f64::abs) + f64::EPSILON).ln() / n,
            F::ACT => sum_sq(x) / n,
            F::MOB => ((sum_sq(d1) / n) / (sum_sq(x) / n)).sqrt(),
            F::COMP => ((sum_sq(d2) / n) / (sum_sq(d1) / n)).sqrt(),
            F::SAMPEN => self.sampen.compute(x, p.SAMPEN_dim, p.SAMPEN_tolerance),
            F::FUZZYEN => self.fuzzy.value(
                x,
                variance(x).sqrt(),
                p.FUZZYEN_dim,
                p.FUZZYEN_tolerance,
                p.FUZZYEN_win,
            ),
            F::MDF | F::MNF | F::MNP | F::SM => self.spectral(f),
            // The rest are the EEG bands: every other feature's layout routes it to `multi`.
            _ => self.eeg(f),
        }
    }

    /// MDF, MNF, MNP and SM from the shared spectrum (LibEMG: FFT of `nfft` = the next power
    /// of two, divided by the window length; the first `nfft / 2` bins).
    fn spectral(&self, f: Feature) -> f64 {
        let half = self.nfft / 2;
        let fs = self.fs;
        let freq = |k: usize| k as f64 * fs / self.nfft as f64;
        let pow = &self.power[..half];
        let total: f64 = pow.iter().sum();
        match f {
            F::MDF => {
                let mut cum = 0.0;
                let idx = pow
                    .iter()
                    .position(|&p| {
                        cum += p;
                        cum > total / 2.0
                    })
                    .unwrap_or(0);
                (fs / 2.0) * idx as f64 / half as f64
            }
            F::MNF => {
                pow.iter()
                    .enumerate()
                    .map(|(k, p)| p * freq(k))
                    .sum::<f64>()
                    / total
            }
            F::MNP => total / half as f64,
            _ => pow
                .iter()
                .enumerate()
                .map(|(k, p)| p * freq(k).powi(self.params.SM_order))
                .sum(),
        }
    }

    /// The five bands' absolute power, once per channel: the one-sided periodogram of the
    /// mean-removed window (`scipy.signal.periodogram`, boxcar, `nfft` = next power of two,
    /// density scaling) summed over each band's bins × bin width, in the signal's units
    /// squared.
    fn band_power(&mut self) {
        let n = self.n as f64;
        let df = self.fs / self.nfft as f64;
        self.bands = [0.0; 5];
        for (k, (v, band)) in self.eeg_spec.iter().zip(&self.band_of).enumerate() {
            if let Some(b) = *band {
                let one_sided = if k == 0 || k == self.nfft / 2 {
                    1.0
                } else {
                    2.0
                };
                self.bands[b] += one_sided * v.norm_sqr() / (self.fs * n) * df;
            }
        }
    }

    /// An EEG feature: a band's absolute power, or (`R…`) its share of the five.
    fn eeg(&self, f: Feature) -> f64 {
        let Some((band, relative)) = f.eeg_band() else {
            return f64::NAN;
        };
        if relative {
            self.bands[band] / sum_by(&self.bands, |v| v)
        } else {
            self.bands[band]
        }
    }

    fn multi(&mut self, f: Feature, x: &[f64], k: usize, out: &mut [f64]) {
        match f {
            F::AR => {
                burg(
                    x,
                    k,
                    &mut self.ar,
                    &mut self.ar_prev,
                    &mut self.fwd,
                    &mut self.bwd,
                );
                for (o, a) in out.iter_mut().zip(&self.ar[1..=k]) {
                    *o = finite(*a);
                }
            }
            F::CC => {
                // LibEMG's recursion on the AR coefficients of order CC_order.
                burg(
                    x,
                    k,
                    &mut self.ar,
                    &mut self.ar_prev,
                    &mut self.fwd,
                    &mut self.bwd,
                );
                let ar = &self.ar[1..=k];
                out[0] = -ar[0];
                for p in 1..k {
                    let mut acc = 0.0;
                    if k > 2 {
                        for l in 1..p {
                            acc += ar[p] * out[p - l] * (1.0 - l as f64 / p as f64);
                        }
                    }
                    out[p] = if k > 2 { -ar[p] - acc } else { 0.0 };
                }
                out.iter_mut().for_each(|v| *v = finite(*v));
            }
            F::DFTR => {
                for (o, &(a, b)) in out.iter_mut().zip(&self.dftr_bins) {
                    let sum: f64 = self.spec[a..b].iter().map(|v| v.norm()).sum();
                    *o = finite((sum / (b - a) as f64).powf(2.0 / 3.0));
                }
            }
            F::MAVSLP => {
                let seg = self.params.MAVSLP_segment;
                // Python's round: halves to even.
                let m = (x.len() as f64 / seg as f64).round_ties_even() as usize;
                let mav = |i: usize| {
                    let s = &x[(i * m).min(x.len())..((i + 1) * m).min(x.len())];
                    sum_by(s, f64::abs) / s.len() as f64
                };
                for (i, o) in out.iter_mut().enumerate() {
                    *o = finite(mav(i + 1) - mav(i));
                }
            }
            _ => {
                // WENG, WV, WWL, WENT over [cA_L, cD_L, …, cD_1] of sym8 at level L.
                let Some(plan) = self.dwt.as_ref() else {
                    out.fill(0.0);
                    return;
                };
                let level = self.wavelet_level;
                let band = |i: usize| -> &[f64] {
                    if i == 0 {
                        plan.approx()
                    } else {
                        plan.detail(level + 1 - i).unwrap_or(&[])
                    }
                };
                if f == F::WENT {
                    wavelet_entropies(band, &mut self.tmp, &mut self.tmp2, out);
                } else {
                    // Each band's argument of the logarithm, then every band's logarithm in
                    // one pass through the lanes.
                    let args = &mut self.tmp[..out.len()];
                    for (i, a) in args.iter_mut().enumerate() {
                        *a = wavelet_log_argument(f, band(i));
                    }
                    ln_into(args, out);
                    out.iter_mut().for_each(|v| *v = finite(*v));
                }
            }
        }
    }
}

/// DFTR's upper bin edges in Hz (LibEMG); the first bin starts at 20 Hz.
const DFTR_UPPER: [f64; 6] = [92.0, 163.0, 235.0, 305.0, 378.0, 450.0];

/// `out[i] = x[i + 1] − x[i]` (`out` one shorter than `x`), over slices so that the loop
/// runs in lanes.
fn differences(x: &[f64], out: &mut [f64]) {
    for ((o, a), b) in out.iter_mut().zip(x).zip(&x[1..]) {
        *o = b - a;
    }
}

fn dftr_bins(fs: f64) -> usize {
    DFTR_UPPER.iter().filter(|&&u| u < fs / 2.0).count()
}

fn finite(v: f64) -> f64 {
    if v.is_finite() {
        v
    } else {
        0.0
    }
}

fn sign(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The log-moment of Khushaba's TD-PSD features, as LibEMG's `closure`, from the three
/// moments after their 0.1-th power and division by 0.1.
fn tdpsd(f: Feature, m0: f64, m2: f64, m4: f64) -> f64 {
    match f {
        F::M0 => m0.abs().ln(),
        F::M2 => (m0 - m2).abs().ln(),
        F::M4 => (m0 - m4).abs().ln(),
        F::SPARSI => {
            let s = ((m0 - m2) * (m0 - m4)).abs().sqrt() / m0;
            s.abs().ln()
        }
        _ => (m2 / (m0 * m4).sqrt()).abs().ln(),
    }
}

/// The three root moments of the TD-PSD family before LibEMG's 0.1-th power: of the signal
/// `w` and of its first and second differences.
fn tdpsd_bases(w: &[f64], d1: &[f64], d2: &[f64]) -> [f64; 3] {
    let n = w.len() as f64;
    let sum_sq = |v: &[f64]| sum_by(v, |a| a * a);
    [
        sum_sq(w).sqrt() / (n - 1.0),
        (sum_sq(d1) / (n - 1.0)).sqrt(),
        (sum_sq(d2) / (n - 1.0)).sqrt(),
    ]
}

/// WLF's term: the root of the first differences' length over the second's.
fn waveform_ratio(d1: &[f64], d2: &[f64]) -> f64 {
    let a: f64 = sum_by(d1, f64::abs);
    let b: f64 = sum_by(d2, f64::abs);
    (a / b).sqrt().abs().ln()
}

/// Burg's method as `librosa.lpc`: the AR coefficients of `order` into `ar` (coefficient 0
/// is 1), with `prev`, `fwd` and `bwd` as scratch.
fn burg(
    x: &[f64],
    order: usize,
    ar: &mut [f64],
    prev: &mut [f64],
    fwd: &mut [f64],
    bwd: &mut [f64],
) {
    let n = x.len();
    let eps = f64::MIN_POSITIVE;
    let (mut ar, mut prev) = (ar, prev);
    ar.fill(0.0);
    prev.fill(0.0);
    ar[0] = 1.0;
    prev[0] = 1.0;
    // fwd = x[1..], bwd = x[..n-1]; after order i the forward error starts at i (it loses
    // its first value per order) and the backward error loses its last.
    let mut len = n - 1;
    fwd[..len].copy_from_slice(&x[1..]);
    bwd[..len].copy_from_slice(&x[..n - 1]);
    let mut den = sum_by2(&fwd[..len], &bwd[..len], |f, b| f * f + b * b);
    let mut swapped = false;
    for i in 0..order {
        let k = -2.0 * sum_by2(&fwd[i..i + len], &bwd[..len], |f, b| b * f) / (den + eps);
        std::mem::swap(&mut ar, &mut prev);
        swapped = !swapped;
        for j in 1..=i + 1 {
            ar[j] = prev[j] + k * prev[i + 1 - j];
        }
        for t in 0..len {
            let f = fwd[i + t];
            let b = bwd[t];
            fwd[i + t] = f + k * b;
            bwd[t] = b + k * f;
        }
        let q = 1.0 - k * k;
        den = q * den - bwd[len - 1] * bwd[len - 1] - fwd[i] * fwd[i];
        len -= 1;
    }
    if swapped {
        // The result is in the caller's `prev` buffer: hand it back in `ar`.
        prev[..=order].copy_from_slice(&ar[..=order]);
    }
}

/// What WENG, WV or WWL take the logarithm of for one band `c`.
fn wavelet_log_argument(f: Feature, c: &[f64]) -> f64 {
    match f {
        F::WENG => sum_by(c, |v| v * v) + 1e-10,
        F::WV => {
            let n = c.len() as f64;
            let m = sum_by(c, |v| v * v) / n;
            sum_by(c, |v| (v * v - m).powi(2)) / n + 1e-10
        }
        _ => {
            let (a, b) = (&c[..c.len().saturating_sub(1)], c.get(1..).unwrap_or(&[]));
            sum_by2(a, b, |u, v| (v * v - u * u).abs()) + 1e-10
        }
    }
}

/// WENT of each band (`band(i)` for `out[i]`): the entropy −Σ p ln p of its energy shares
/// p = c² / Σc² (0 · ln 0 taken as 0). Every band's shares go into `p` one after another so
/// that their logarithms take one pass through the lanes (`p` and `ln_p`: scratch at least
/// as long as all the bands together).
fn wavelet_entropies<'a>(
    band: impl Fn(usize) -> &'a [f64],
    p: &mut [f64],
    ln_p: &mut [f64],
    out: &mut [f64],
) {
    let mut end = 0;
    for i in 0..out.len() {
        let c = band(i);
        let share = 1.0 / sum_by(c, |v| v * v);
        for (p, v) in p[end..end + c.len()].iter_mut().zip(c) {
            *p = v * v * share;
        }
        end += c.len();
    }
    ln_into(&p[..end], &mut ln_p[..end]);
    let mut start = 0;
    for (i, o) in out.iter_mut().enumerate() {
        let range = start..start + band(i).len();
        let entropy = -sum_by2(&p[range.clone()], &ln_p[range.clone()], |p, l| {
            if p > 0.0 {
                p * l
            } else {
                0.0
            }
        });
        *o = finite(entropy);
        start = range.end;
    }
}

impl super::FeatureExtractor for RegistryFeatures {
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

/// The `k`-th central moment of `x` over `norm` of the second (scipy.stats' skewness and
/// kurtosis): NaN where the variance is within rounding of zero relative to the mean.
fn moment_ratio(x: &[f64], k: i32, norm: impl Fn(f64) -> f64) -> f64 {
    let n = x.len() as f64;
    let m = sum_by(x, |v| v) / n;
    let m2 = sum_by(x, |v| (v - m).powi(2)) / n;
    let mk = sum_by(x, |v| (v - m).powi(k)) / n;
    if m2 <= (f64::EPSILON * m).powi(2) {
        f64::NAN
    } else {
        mk / norm(m2)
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
