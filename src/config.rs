//! The one TOML configuration file: every setting has a built-in default, and unknown keys
//! are rejected so a typo cannot pass silently.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::features::FeatureConfig;
use crate::io::IoConfig;
use crate::model::{GridConfig, PreprocessConfig};
use crate::signal::SignalConfig;
use crate::stream::{HandConfig, SmoothingConfig};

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
    /// Scaling and reduction in front of the SVM.
    pub model: PreprocessConfig,
    /// The (C, γ) grid search and cross-validation.
    pub grid: GridConfig,
    /// Decision smoothing of the live stream.
    pub stream: SmoothingConfig,
    /// Class names → grasps for the hand.
    pub hand: HandConfig,
}

impl Config {
    /// Reads a TOML file; errors name the file, line and column.
    pub fn load(path: &Path) -> Result<Config> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::parse(&text, path)
    }

    /// Parses TOML `text`; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Config> {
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
