//! The registry's catalogue: LibEMG's parameters and defaults, every feature's name (the
//! typed [`Feature`]), LibEMG's groups and the named sets built on them.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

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
            features: myograsp_core::features::A3_FEATURES.to_vec(),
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
