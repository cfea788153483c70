//! Window features: the paper's seven features of the DWT approximation (the 5 × 14
//! matrix) and the Hudgins time-domain set, behind one [`FeatureExtractor`] interface.
//!
//! An extractor is built once for a window length and channel count and then fills a
//! caller-owned slice per window without allocating. Input windows are *conditioned*
//! (see [`crate::signal`]) and laid out channel-major: one contiguous row per channel.

mod fuzzyen;
pub mod registry;
mod sampen;
mod table;
mod vmath;

// The extractors the decision path runs on a microcontroller too live in the core.
pub use myograsp_core::features::{
    mav, sum, turning_points, variance, waveform_length, zero_crossings, FeatureExtractor,
    TimeDomain, WaveletFeatures, A3_FEATURES, COUNT_TOLERANCE,
};
pub use myograsp_core::spec::FeaturePlan;
pub use table::{FeatureTable, WindowMeta};

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Which feature set to compute.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum FeatureSet {
    /// The paper's: 7 features of the level-`L` DWT approximation for each wavelet.
    #[default]
    Paper,
    /// Hudgins' time-domain set: MAV, ZC, SSC, WL of the conditioned window.
    Hudgins,
    /// MAV per channel, for recordings that are already amplitude envelopes.
    Amplitude,
    /// ln MAV per channel (`log-mav`): a gain becomes an offset.
    #[serde(rename = "log-mav")]
    LogMav,
    /// LibEMG's features by name (`names` or `group`), columns `libemg.ch<k>.<NAME>`.
    Libemg,
    /// EEG band power (delta … gamma, absolute and relative), columns `eeg.ch<k>.<BAND>`.
    Eeg,
}

/// Feature settings (TOML section `[features]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FeatureConfig {
    /// The feature set.
    pub set: FeatureSet,
    /// Mother wavelets for the `paper` set, in output order.
    pub wavelets: Vec<String>,
    /// DWT level whose approximation is described.
    pub level: usize,
    /// `libemg` / `eeg` sets: the features by name, in output order (LibEMG's names,
    /// case-insensitive; `eeg`: DELTA … GAMMA, RDELTA … RGAMMA).
    pub names: Vec<String>,
    /// `libemg` / `eeg` sets: a named group instead of `names` (LibEMG's HTD, TSTD, DFTR,
    /// ITD, HJORTH, LS4, LS9, TDPSD, TDAR, MSWT; EEG).
    pub group: Option<String>,
    /// LibEMG's feature parameters by LibEMG's names (`[features.libemg]`).
    pub libemg: registry::LibemgParams,
}

impl Default for FeatureConfig {
    fn default() -> Self {
        FeatureConfig {
            set: FeatureSet::Paper,
            wavelets: ["sym4", "coif2", "db4", "bior4.4", "haar"]
                .map(String::from)
                .to_vec(),
            level: 3,
            names: Vec::new(),
            group: None,
            libemg: registry::LibemgParams::default(),
        }
    }
}

impl FeatureConfig {
    /// Checks every value's range; errors name the field.
    pub fn check(&self) -> Result<()> {
        crate::error::check_range("features.level", self.level as f64, 1.0, 8.0)?;
        if self.wavelets.len() > 32 {
            return Err(Error::config("features.wavelets", "at most 32 wavelets"));
        }
        self.libemg.check()?;
        if matches!(self.set, FeatureSet::Libemg | FeatureSet::Eeg) {
            self.registry_names()?;
        }
        Ok(())
    }

    /// The registry features a `libemg` or `eeg` set names: `names`, else `group`'s, else
    /// (for `eeg`) every band.
    pub fn registry_names(&self) -> Result<Vec<String>> {
        match (&self.group, self.names.is_empty()) {
            (Some(_), false) => Err(Error::config(
                "features.group",
                "give `names` or `group`, not both",
            )),
            (Some(g), true) => registry::group(&g.to_ascii_uppercase())
                .map(|n| n.iter().map(|s| s.to_string()).collect())
                .ok_or_else(|| {
                    Error::config(
                        "features.group",
                        format!(
                            "`{g}` is not a group; groups: {}",
                            registry::GROUPS.join(", ")
                        ),
                    )
                }),
            (None, false) => Ok(self.names.clone()),
            (None, true) if self.set == FeatureSet::Eeg => Ok(registry::EEG_FEATURES
                .iter()
                .map(|s| s.to_string())
                .collect()),
            (None, true) => Err(Error::config(
                "features.names",
                "the libemg set needs `names = [\"MAV\", …]` or `group = \"TDPSD\"`",
            )),
        }
    }

    /// The core's typed plan of a `paper`, `hudgins`, `amplitude` or `log-mav` set (what a controller
    /// running `myograsp-core` computes); the registry's `libemg` and `eeg` sets run on the
    /// host only.
    pub fn plan(&self) -> Result<FeaturePlan> {
        match self.set {
            FeatureSet::Paper => {
                if !(1..=8).contains(&self.level) {
                    return Err(Error::config(
                        "features.level",
                        format!("{} is outside 1..=8", self.level),
                    ));
                }
                Ok(FeaturePlan::Paper {
                    wavelets: self.wavelets.clone(),
                    level: self.level,
                })
            }
            FeatureSet::Hudgins => Ok(FeaturePlan::Hudgins),
            FeatureSet::Amplitude => Ok(FeaturePlan::Amplitude),
            FeatureSet::LogMav => Ok(FeaturePlan::LogMav),
            FeatureSet::Libemg | FeatureSet::Eeg => Err(Error::config(
                "features.set",
                "the libemg and eeg sets run on the host only; a controller's core computes the paper, hudgins, amplitude and log-mav sets",
            )),
        }
    }

    /// Checks the settings and builds the extractor for `window_len` samples × `channels`
    /// recorded at `fs` Hz (the rate spectral features and LibEMG's `*_fs` parameters use).
    pub fn build(
        &self,
        fs: f64,
        window_len: usize,
        channels: usize,
    ) -> Result<Box<dyn FeatureExtractor>> {
        if channels == 0 {
            return Err(Error::config(
                "features",
                "no channels to extract features from",
            ));
        }
        if window_len < 2 {
            return Err(Error::config(
                "signal.window_ms",
                format!("a window of {window_len} sample(s) is too short for features"),
            ));
        }
        Ok(match self.set {
            FeatureSet::Paper
            | FeatureSet::Hudgins
            | FeatureSet::Amplitude
            | FeatureSet::LogMav => self.plan()?.build(window_len, channels)?,
            FeatureSet::Libemg | FeatureSet::Eeg => Box::new(registry::RegistryFeatures::new(
                if self.set == FeatureSet::Eeg {
                    "eeg"
                } else {
                    "libemg"
                },
                &self.registry_names()?,
                &self.libemg,
                fs,
                window_len,
                channels,
            )?),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_names_follow_wavelet_channel_feature_order() {
        let ex = FeatureConfig::default().build(500.0, 125, 2).unwrap();
        let names = ex.names();
        assert_eq!(names.len(), 70);
        assert_eq!(names[0], "sym4.ch1.energy");
        assert_eq!(names[6], "sym4.ch1.sum");
        assert_eq!(names[7], "sym4.ch2.energy");
        assert_eq!(names[14], "coif2.ch1.energy");
        assert_eq!(names[69], "haar.ch2.sum");
    }

    #[test]
    fn bad_settings_name_the_field() {
        let cfg = FeatureConfig {
            wavelets: vec!["db99".into()],
            ..FeatureConfig::default()
        };
        let err = cfg.build(500.0, 125, 2).err().unwrap().to_string();
        assert!(
            err.contains("features.wavelets") && err.contains("db99"),
            "{err}"
        );
        let cfg = FeatureConfig {
            level: 0,
            ..FeatureConfig::default()
        };
        let err = cfg.build(500.0, 125, 2).err().unwrap().to_string();
        assert!(err.contains("features.level"), "{err}");
    }
}
