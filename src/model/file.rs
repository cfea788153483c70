//! The model file: versioned JSON holding everything a stream needs to reproduce training's
//! numbers (configuration, classes, calibration, front end, SVM) and the training report.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::classifier::Classifier;
use super::report::TrainReport;
use crate::config::Config;
use crate::error::{Error, Result};
use crate::signal::{Calibration, Windowing};

/// The `format` field of every model file.
pub const MODEL_FORMAT: &str = "myograsp-model";
/// The model file version this build reads and writes.
pub const MODEL_VERSION: u32 = 1;

/// One subject's calibration, stored by name.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SubjectCalibration {
    /// Subject name as in the training data.
    pub subject: String,
    /// Offset and MVC per channel.
    #[serde(flatten)]
    pub calibration: Calibration,
}

/// Raw feature rows (before scaling and reduction) kept from training, with their classes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainingWindows {
    /// Values per row (the feature set's width).
    pub dim: usize,
    /// Rows, row-major (count × dim).
    pub features: Vec<f64>,
    /// Class index of each row.
    pub classes: Vec<usize>,
}

impl TrainingWindows {
    /// The rows `keep` of `x` with their classes from `y`.
    pub fn from_rows(x: ndarray::ArrayView2<'_, f64>, y: &[usize], keep: &[usize]) -> Self {
        let mut features = Vec::with_capacity(keep.len() * x.ncols());
        for &r in keep {
            features.extend(x.row(r).iter());
        }
        TrainingWindows {
            dim: x.ncols(),
            features,
            classes: keep.iter().map(|&r| y[r]).collect(),
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.classes.len()
    }

    /// Whether no rows are kept.
    pub fn is_empty(&self) -> bool {
        self.classes.is_empty()
    }

    /// Checks shapes and values against a feature width and class count.
    pub fn validate(&self, dim: usize, classes: usize) -> Result<()> {
        if self.dim != dim
            || self.features.len() != self.classes.len() * dim
            || self.classes.iter().any(|&c| c >= classes)
            || self.features.iter().any(|v| !v.is_finite())
        {
            return Err(Error::data(
                "model training_windows",
                format!(
                    "{} values for {} rows of {} (the feature set gives {dim}), classes below {classes}, all finite",
                    self.features.len(),
                    self.classes.len(),
                    self.dim
                ),
            ));
        }
        Ok(())
    }
}

/// A trained model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Model {
    /// Always [`MODEL_FORMAT`].
    pub format: String,
    /// Always [`MODEL_VERSION`] for files this build writes.
    pub version: u32,
    /// The myograsp version that wrote it.
    pub created_by: String,
    /// Class names, in the order of the SVM's class indices.
    pub classes: Vec<String>,
    /// Sampling rate of the training data, Hz.
    pub fs_hz: f64,
    /// Channel count.
    pub channels: usize,
    /// Window geometry in samples.
    pub windowing: Windowing,
    /// The full configuration used for training.
    pub config: Config,
    /// Calibration of every training subject.
    pub calibrations: Vec<SubjectCalibration>,
    /// The classifier.
    pub classifier: Classifier,
    /// What the model keeps of its training data for refits (`myograsp adapt`): the raw
    /// feature rows of its support vectors, with their classes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub training_windows: Option<TrainingWindows>,
    /// How it was trained and how well it did.
    pub report: Option<TrainReport>,
    /// Present when `myograsp adapt` refitted it to a new session: what was used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub adaptation: Option<super::adapt::AdaptationRecord>,
}

impl Model {
    /// Writes the model as pretty JSON.
    pub fn save(&self, path: &Path) -> Result<()> {
        let text = serde_json::to_string(self).map_err(|e| Error::data("model", e.to_string()))?;
        std::fs::write(path, text).map_err(|e| Error::io(path, e))
    }

    /// Reads and checks a model file: format, version, then every shape.
    pub fn load(path: &Path) -> Result<Model> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::from_json(&text, path)
    }

    /// Parses and checks model JSON; `path` names it in errors.
    pub fn from_json(text: &str, path: &Path) -> Result<Model> {
        let at = |e: &serde_json::Error| format!("line {}, column {}", e.line(), e.column());
        let value: serde_json::Value = serde_json::from_str(text).map_err(|e| {
            let why = if e.is_eof() {
                "file ends early (truncated?)"
            } else {
                "not valid JSON"
            };
            Error::format(path, at(&e), format!("{why}: {e}"))
        })?;
        let format = value.get("format").and_then(|f| f.as_str());
        if format != Some(MODEL_FORMAT) {
            return Err(Error::format(
                path,
                "field `format`",
                format!("not a myograsp model (format {format:?})"),
            ));
        }
        match value.get("version").and_then(|v| v.as_u64()) {
            Some(v) if v == MODEL_VERSION as u64 => {}
            other => {
                return Err(Error::format(
                    path,
                    "field `version`",
                    format!(
                        "unknown model version {other:?}; this build reads version {MODEL_VERSION}"
                    ),
                ))
            }
        }
        let model: Model = serde_json::from_value(value).map_err(|e| {
            Error::format(
                path,
                "",
                format!("model fields do not match version {MODEL_VERSION}: {e}"),
            )
        })?;
        model
            .validate()
            .map_err(|e| Error::format(path, "", e.to_string()))?;
        Ok(model)
    }

    /// Checks that every part agrees with every other.
    pub fn validate(&self) -> Result<()> {
        self.config.check()?;
        if !(self.fs_hz >= 1.0 && self.fs_hz <= 1e6) || self.channels == 0 || self.channels > 1024 {
            return Err(Error::data(
                "model",
                format!("fs {} Hz, {} channels", self.fs_hz, self.channels),
            ));
        }
        if self.classes.len() < 2 {
            return Err(Error::data("model", "fewer than two classes"));
        }
        if self.windowing != self.config.signal.windowing(self.fs_hz)? {
            return Err(Error::data(
                "model",
                "stored windowing disagrees with its configuration",
            ));
        }
        if self.calibrations.is_empty() {
            return Err(Error::data("model", "no calibration"));
        }
        for c in &self.calibrations {
            c.calibration.validate(self.channels).map_err(|e| {
                Error::data(
                    format!("model calibration of `{}`", c.subject),
                    e.to_string(),
                )
            })?;
        }
        let extractor = self
            .config
            .features
            .build(self.windowing.len, self.channels)?;
        if let Some(t) = &self.training_windows {
            t.validate(extractor.len(), self.classes.len())?;
        }
        self.classifier
            .validate(extractor.len(), self.classes.len())
    }

    /// Checks that recordings (`name` in messages) have this model's channel count and rate.
    pub fn check_fits(&self, data: &crate::io::Dataset, name: &str) -> Result<()> {
        if data.channels != self.channels {
            return Err(Error::data(
                name,
                format!(
                    "{} channels, but the model is for {}",
                    data.channels, self.channels
                ),
            ));
        }
        if (data.fs - self.fs_hz).abs() > 1e-9 {
            return Err(Error::data(
                name,
                format!("sampled at {} Hz, the model at {} Hz", data.fs, self.fs_hz),
            ));
        }
        Ok(())
    }

    /// The class index of `trial`'s label, or an error naming its file.
    pub fn class_of(&self, trial: &crate::io::Trial) -> Result<usize> {
        self.classes
            .iter()
            .position(|c| *c == trial.label)
            .ok_or_else(|| {
                Error::data(
                    trial.source.display().to_string(),
                    format!(
                        "label `{}` is not one of the model's classes ({})",
                        trial.label,
                        self.classes.join(", ")
                    ),
                )
            })
    }

    /// The calibration to use for `subject`: its own if the model has it; with no subject
    /// given, the only one when the model holds a single subject.
    pub fn calibration_for(&self, subject: Option<&str>) -> Option<&SubjectCalibration> {
        match subject {
            Some(s) => self.calibrations.iter().find(|c| c.subject == s),
            None if self.calibrations.len() == 1 => self.calibrations.first(),
            None => None,
        }
    }
}
