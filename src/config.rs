//! The one TOML configuration file: every setting has a built-in default, and unknown keys
//! are rejected so a typo cannot pass silently. This is the top layer of settings: each
//! section is defined by the module it configures, and only `cli` and `train` read the
//! whole file (a model stores the sections it needs, a stream is handed its own).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::features::FeatureConfig;
use crate::io::IoConfig;
use crate::model::{ClassifierConfig, PreprocessConfig};
use crate::signal::SignalConfig;
use crate::stream::{HandConfig, StreamConfig};
use crate::train::GridConfig;

/// The whole configuration (see `docs/` for every field).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Recording layouts (variable names of continuous MAT files, the rest label).
    pub io: IoConfig,
    /// Sampling, windowing and calibration.
    pub signal: SignalConfig,
    /// The feature set.
    pub features: FeatureConfig,
    /// Scaling and reduction in front of the classifier.
    pub model: PreprocessConfig,
    /// The classifier: the paper's SVM, or LDA.
    pub classifier: ClassifierConfig,
    /// The (C, γ) grid search and cross-validation.
    pub grid: GridConfig,
    /// Decision smoothing and the live session's guards (timeout, bridging, safe state).
    pub stream: StreamConfig,
    /// Class names → grasps for the hand.
    pub hand: HandConfig,
}

impl Config {
    /// Reads a TOML file; errors name the file, line and column.
    /// A relative `signal.mvc_recording` is resolved against the file's own directory, as
    /// a reader of the file would take it, not against the working directory.
    pub fn load(path: &Path) -> Result<Config> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let mut cfg = Self::parse(&text, path)?;
        if let Some(m) = &cfg.signal.mvc_recording {
            if m.is_relative() {
                let dir = path.parent().unwrap_or(Path::new(""));
                cfg.signal.mvc_recording = Some(dir.join(m));
            }
        }
        Ok(cfg)
    }

    /// Parses TOML `text` and checks every value ([`Self::check`]); `path` names it in
    /// errors.
    pub fn parse(text: &str, path: &Path) -> Result<Config> {
        let cfg: Config = Self::parse_unchecked(text, path)?;
        cfg.check().map_err(|e| {
            let location = match &e {
                Error::Config { field, .. } => line_of(text, field),
                _ => None,
            };
            Error::format(
                path,
                location.map(|l| format!("line {l}")).unwrap_or_default(),
                e.to_string(),
            )
        })?;
        Ok(cfg)
    }

    /// Checks that every value is within its range, so that no setting can make a command
    /// run for hours, allocate without bound, or send the hand anything but a known grasp.
    /// Errors name the field.
    pub fn check(&self) -> Result<()> {
        self.signal.check()?;
        self.features.check()?;
        self.model.check()?;
        self.classifier.check()?;
        self.grid.check()?;
        self.stream.check()?;
        self.hand.check()
    }

    /// Parses TOML `text` without [`Self::check`].
    fn parse_unchecked(text: &str, path: &Path) -> Result<Config> {
        toml::from_str(text).map_err(|e| {
            let location = e
                .span()
                .map(|s| {
                    let before = &text[..s.start.min(text.len())];
                    let line = before.matches('\n').count() + 1;
                    let col = before.len() - before.rfind('\n').map(|i| i + 1).unwrap_or(0) + 1;
                    format!("line {line}, column {col}")
                })
                .unwrap_or_default();
            Error::format(path, location, e.message().to_string())
        })
    }

    /// Loads `path` if given, else the defaults.
    pub fn load_or_default(path: Option<&Path>) -> Result<Config> {
        path.map(Self::load)
            .unwrap_or_else(|| Ok(Config::default()))
    }
}

impl From<&Config> for crate::train::TrainSettings {
    fn from(c: &Config) -> Self {
        crate::train::TrainSettings {
            signal: c.signal.clone(),
            features: c.features.clone(),
            model: c.model.clone(),
            classifier: c.classifier.clone(),
            grid: c.grid.clone(),
        }
    }
}

/// The 1-based line of `section.key` in TOML `text`, found by its `[section]` header and a
/// `key =` line after it (enough for the flat sections of this file).
fn line_of(text: &str, field: &str) -> Option<usize> {
    let (section, key) = field.rsplit_once('.')?;
    let mut inside = false;
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.starts_with('[') {
            inside = t.trim_matches(|c| c == '[' || c == ']').trim() == section;
        } else if inside {
            if let Some((k, _)) = t.split_once('=') {
                if k.trim() == key {
                    return Some(i + 1);
                }
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_third_band_edge_is_refused() {
        let e = Config::parse(
            "[signal]\nbandpass_hz = [20.0, 450.0, 999.0]\n",
            Path::new("c.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("3 values") && e.contains("line 2"), "{e}");
    }

    #[test]
    fn a_relative_mvc_recording_is_resolved_against_the_config_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("w01.toml");
        std::fs::write(&p, "[signal]\nmvc_recording = \"w01_mvc.csv\"\n").unwrap();
        let c = Config::load(&p).unwrap();
        assert_eq!(c.signal.mvc_recording, Some(dir.path().join("w01_mvc.csv")));
        std::fs::write(&p, "[signal]\nmvc_recording = \"/abs/m.csv\"\n").unwrap();
        let c = Config::load(&p).unwrap();
        assert_eq!(c.signal.mvc_recording, Some("/abs/m.csv".into()));
    }

    #[test]
    fn unknown_keys_and_bad_types_are_located() {
        let err = Config::parse(
            "[signal]\nwindow_ms = 200\nwindow_msec = 3\n",
            Path::new("c.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(err.starts_with("c.toml: line 3"), "{err}");
        let err = Config::parse("[features]\nlevel = \"three\"\n", Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("line 2"), "{err}");
        let cfg = Config::parse("[signal]\nwindow_ms = 200\n", Path::new("c.toml")).unwrap();
        assert_eq!(cfg.signal.window_ms, 200.0);
        assert_eq!(cfg.features.level, 3);
    }

    #[test]
    fn out_of_range_values_name_their_field() {
        for (text, field) in [
            (
                "[stream]\nmajority_vote = 100000000000\n",
                "stream.majority_vote",
            ),
            ("[grid]\neps = 0.0\n", "grid.eps"),
            ("[grid]\neps = -1.0\n", "grid.eps"),
            ("[grid]\neps = nan\n", "grid.eps"),
            ("[signal]\nfs_hz = nan\n", "signal.fs_hz"),
            ("[signal]\nwindow_ms = inf\n", "signal.window_ms"),
            ("[grid]\nlog2_c = [1e300]\n", "grid.log2_c"),
            (
                "[hand.labels]\ncyl = \"\\n>>HTa1023,1023,1023Z\\n\"\n",
                "hand.labels",
            ),
        ] {
            let err = Config::parse(text, Path::new("c.toml"))
                .unwrap_err()
                .to_string();
            assert!(
                err.contains(field) && err.starts_with("c.toml"),
                "{text}: {err}"
            );
        }
        assert!(Config::parse("[hand.labels]\ncyl = \"power\"\n", Path::new("c.toml")).is_ok());
    }

    #[test]
    fn filters_parse_and_their_edges_are_checked() {
        let cfg = Config::parse(
            "[signal]\nnotch_hz = 50\nbandpass_hz = [20.0, 450.0]\n",
            Path::new("c.toml"),
        )
        .unwrap();
        let f = cfg.signal.filters();
        assert_eq!(
            (f.notch_hz, f.bandpass_hz),
            (Some(50.0), Some([20.0, 450.0]))
        );
        assert_eq!(f.design(2000.0).unwrap().unwrap().sections().len(), 4 + 3);
        let err = Config::parse(
            "[signal]\nbandpass_hz = [450.0, 20.0]\n",
            Path::new("c.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("line 2") && err.contains("bandpass_hz"),
            "{err}"
        );
    }
}
