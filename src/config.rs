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
        let range = |field: &str, v: f64, lo: f64, hi: f64| -> Result<()> {
            if v >= lo && v <= hi {
                Ok(())
            } else {
                Err(Error::config(field, format!("{v} is outside {lo}..={hi}")))
            }
        };
        let s = &self.signal;
        if let Some(fs) = s.fs_hz {
            range("signal.fs_hz", fs, 1.0, 1e6)?;
        }
        range("signal.window_ms", s.window_ms, 1.0, 60_000.0)?;
        range("signal.increment_ms", s.increment_ms, 1.0, 60_000.0)?;
        range("signal.mvc_window_ms", s.mvc_window_ms, 1.0, 60_000.0)?;
        let f = &self.features;
        range("features.level", f.level as f64, 1.0, 8.0)?;
        if f.wavelets.len() > 32 {
            return Err(Error::config("features.wavelets", "at most 32 wavelets"));
        }
        let m = &self.model;
        range("model.components", m.components as f64, 1.0, 10_000.0)?;
        if let Some(v) = m.explained_variance {
            range("model.explained_variance", v, 1e-6, 1.0)?;
        }
        let g = &self.grid;
        range("grid.folds", g.folds as f64, 2.0, 100.0)?;
        range("grid.eval_folds", g.eval_folds as f64, 2.0, 100.0)?;
        // The solver's tolerance: 0, negative or NaN would run every solve to the iteration
        // cap (hours); above 1 stops before learning anything.
        range("grid.eps", g.eps, 1e-9, 1.0)?;
        if g.log2_c.len() > 1000 || g.log2_gamma.len() > 1000 {
            return Err(Error::config("grid", "at most 1000 values per axis"));
        }
        for (field, vals) in [
            ("grid.log2_c", &g.log2_c),
            ("grid.log2_gamma", &g.log2_gamma),
        ] {
            for &v in vals.iter() {
                range(field, v, -40.0, 40.0)?;
            }
        }
        let st = &self.stream;
        range("stream.majority_vote", st.majority_vote as f64, 1.0, 1000.0)?;
        range("stream.reject_below", st.reject_below, 0.0, 1.0)?;
        range("stream.rest_mav", st.rest_mav, 0.0, 1e12)?;
        // A grasp name travels inside a hand command: nothing but a plain token. Whether the
        // library knows it is checked when a stream starts, against the library it drives.
        for (class, grasp) in &self.hand.labels {
            if !crate::stream::is_grasp_token(grasp) {
                return Err(Error::config(
                    format!("hand.labels.{}", serde_json::Value::from(class.as_str())),
                    format!(
                        "{} is not a grasp name (letters, digits, `-`, `_`, `.`; at most 64)",
                        serde_json::Value::from(grasp.as_str())
                    ),
                ));
            }
        }
        Ok(())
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
}
