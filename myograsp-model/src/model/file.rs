//! The model file: versioned JSON holding what the model needs to reproduce training's
//! numbers (windowing, conditioning, features, front end, SVM, calibrations) and where it
//! came from (the training report). Run-time settings (smoothing, grasp labels, the hand)
//! are not in it: they come from each run's configuration.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::back_end::ClassifierConfig;
use super::classifier::Classifier;
use super::preprocess::PreprocessConfig;
use super::report::TrainReport;
use crate::error::{Error, Result};
use crate::features::FeatureConfig;
use crate::signal::{Calibration, SignalConfig, Windowing};

/// The `format` field of every model file.
pub const MODEL_FORMAT: &str = "myograsp-model";
/// The model file version this build writes (3: the classifier may be an LDA, and its
/// settings are stored). It also reads version 2 (an SVM, the same fields otherwise) and
/// version 1, which stored the whole training configuration in one `config` field (its
/// run-time sections are ignored).
pub const MODEL_VERSION: u32 = 3;

/// How the model's SVM was solved, so a refit ([`crate::train::adapt`]) solves the same way.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolverSettings {
    /// SMO stopping tolerance.
    pub eps: f64,
    /// Seed of the fold assignments (the sigmoids' folds).
    pub seed: u64,
}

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
    /// Class names, in the order of the classifier's class indices.
    pub classes: Vec<String>,
    /// Sampling rate of the training data, Hz.
    pub fs_hz: f64,
    /// Channel count.
    pub channels: usize,
    /// Window geometry in samples.
    pub windowing: Windowing,
    /// Conditioning and windowing settings (offset, MVC, window and increment).
    pub signal: SignalConfig,
    /// The feature set.
    pub features: FeatureConfig,
    /// Scaling and reduction settings the classifier's front end was fitted with.
    pub preprocess: PreprocessConfig,
    /// Which classifier was fitted, and how (`[classifier]`).
    #[serde(default)]
    pub classifier_settings: ClassifierConfig,
    /// How the SVM was solved.
    pub solver: SolverSettings,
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
    /// One subject's decoder as data ([`myograsp_core::spec::DecoderSpec`]), for a
    /// controller that runs the core: the calibration of `subject` (the model's only one when
    /// `None`), the filter designed at the model's rate, class → grasp through `hand`, and
    /// `smoothing`. Only the feature sets the core computes can be exported.
    pub fn decoder_spec(
        &self,
        subject: Option<&str>,
        hand: &super::grasps::HandConfig,
        smoothing: &super::smoothing::SmoothingConfig,
        adapt: bool,
    ) -> Result<myograsp_core::spec::DecoderSpec> {
        let cal = self.calibration_for(subject).ok_or_else(|| {
            let names: Vec<&str> = self
                .calibrations
                .iter()
                .map(|c| c.subject.as_str())
                .collect();
            Error::config(
                "subject",
                match subject {
                    Some(s) => format!("the model has no calibration of `{s}`"),
                    None => format!(
                        "the model holds {} calibrations ({}); say whose",
                        names.len(),
                        names.join(", ")
                    ),
                },
            )
        })?;
        hand.check()?;
        Ok(myograsp_core::spec::DecoderSpec {
            classes: self.classes.clone(),
            grasps: self
                .classes
                .iter()
                .map(|c| hand.grasp_of(c).to_string())
                .collect(),
            fs_hz: self.fs_hz,
            channels: self.channels,
            windowing: self.windowing,
            clip_run: crate::signal::clip_run(self.fs_hz),
            filter: self
                .signal
                .filters()
                .design(self.fs_hz)?
                .map(|d| d.sections().to_vec()),
            calibration: cal.calibration.clone(),
            features: self.features.plan()?,
            classifier: self.classifier.clone(),
            smoothing: smoothing.clone(),
            adapt,
            track_features: self.tracks_features_when_adapting(),
        })
    }

    /// Whether unsupervised adaptation tracks the session's feature statistics. Not after a
    /// labelled refit: the refit already fitted the session's features, and the tracker's
    /// target (the front end's statistics) no longer describes a whole session. An LDA's
    /// means then learn alone; a refitted SVM has no unsupervised step
    /// (docs/cross-session.md).
    pub fn tracks_features_when_adapting(&self) -> bool {
        !self
            .adaptation
            .as_ref()
            .is_some_and(|a| a.kind == super::adapt::AdaptationKind::Labelled)
    }

    /// What `--adapt unsupervised` does with this model, in words for a run's output.
    pub fn unsupervised_steps(&self) -> &'static str {
        let lda = matches!(self.classifier.back, super::classifier::BackEnd::Lda(_));
        match (self.tracks_features_when_adapting(), lda) {
            (true, true) => "feature tracking and EM of the class means",
            (true, false) => "feature tracking",
            (false, true) => {
                "EM of the class means, without feature tracking after the labelled refit"
            }
            (false, false) => {
                "nothing after the labelled refit: an SVM then decides as with `none`"
            }
        }
    }

    /// Writes the model as pretty JSON.
    pub fn save(&self, path: &Path) -> Result<()> {
        let text = serde_json::to_string(self)
            .map_err(|e| Error::source(format!("writing {}", path.display()), e))?;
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
        let mut value = value;
        match value.get("version").and_then(|v| v.as_u64()) {
            Some(v) if v == MODEL_VERSION as u64 => {}
            // Version 2 holds an SVM and no `classifier_settings`, whose default is the SVM.
            Some(2) => {}
            Some(1) => upgrade_v1(&mut value).map_err(|m| Error::format(path, "", m))?,
            other => {
                return Err(Error::format(
                    path,
                    "field `version`",
                    format!(
                        "unknown model version {other:?}; this build reads versions 1 to {MODEL_VERSION}"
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
        self.signal.check()?;
        self.features.check()?;
        self.preprocess.check()?;
        self.classifier_settings.check()?;
        if self.classifier_settings.kind != self.classifier.kind() {
            return Err(Error::data(
                "model",
                format!(
                    "the classifier is an {} and its settings say {}",
                    self.classifier.kind().as_str(),
                    self.classifier_settings.kind.as_str()
                ),
            ));
        }
        if !(self.solver.eps >= 1e-9 && self.solver.eps <= 1.0) {
            return Err(Error::data(
                "model solver",
                format!("eps {} is outside 1e-9..=1", self.solver.eps),
            ));
        }
        if !(self.fs_hz >= 1.0 && self.fs_hz <= 1e6) || self.channels == 0 || self.channels > 1024 {
            return Err(Error::data(
                "model",
                format!("fs {} Hz, {} channels", self.fs_hz, self.channels),
            ));
        }
        if self.classes.len() < 2 {
            return Err(Error::data("model", "fewer than two classes"));
        }
        if self.windowing != self.signal.windowing(self.fs_hz)? {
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
            .features
            .build(self.fs_hz, self.windowing.len, self.channels)?;
        if let Some(t) = &self.training_windows {
            t.validate(extractor.len(), self.classes.len())?;
        }
        Ok(self
            .classifier
            .validate(extractor.len(), self.classes.len())?)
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

    /// Whether `path` (a recording, or a directory of them) is or holds one of the
    /// recordings the model was trained on, as its report names them: figures measured on it
    /// are in-sample. Paths are compared as the files they name.
    pub fn holds_training_recordings(&self, path: &Path) -> bool {
        let Some(report) = &self.report else {
            return false;
        };
        let path = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
        report
            .sources
            .iter()
            .any(|s| Path::new(s).starts_with(&path))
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

    /// The class of `trial` for scoring: its class index, or `None` when its label is the
    /// recording's rest label (`rest_label`, or `rest`) and the model has no such class (a
    /// session recorded with rest between grasps, for a model of grasps only). Any other
    /// label the model does not know is an error naming its file.
    pub fn scored_class(
        &self,
        trial: &crate::io::Trial,
        rest_label: Option<&str>,
    ) -> Result<Option<usize>> {
        match self.class_of(trial) {
            Ok(c) => Ok(Some(c)),
            Err(_) if trial.label == rest_label.unwrap_or("rest") || trial.label == "rest" => {
                Ok(None)
            }
            Err(e) => Err(e),
        }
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

/// Rewrites a version-1 model (one `config` field with every section) as version 2: the
/// sections the model needs become its own fields; `stream`, `hand`, `io` and the grid's
/// axes were run-time or search settings and are dropped.
fn upgrade_v1(value: &mut serde_json::Value) -> std::result::Result<(), String> {
    let obj = value
        .as_object_mut()
        .ok_or("a version-1 model must be a JSON object")?;
    let config = obj
        .remove("config")
        .ok_or("a version-1 model needs its `config` field")?;
    let section = |name: &str| config.get(name).cloned().unwrap_or(serde_json::json!({}));
    let grid = section("grid");
    let defaults = SolverSettings {
        eps: 1e-3,
        seed: 42,
    };
    let solver = SolverSettings {
        eps: grid
            .get("eps")
            .and_then(|v| v.as_f64())
            .unwrap_or(defaults.eps),
        seed: grid
            .get("seed")
            .and_then(|v| v.as_u64())
            .unwrap_or(defaults.seed),
    };
    obj.insert("signal".into(), section("signal"));
    obj.insert("features".into(), section("features"));
    obj.insert("preprocess".into(), section("model"));
    obj.insert(
        "solver".into(),
        serde_json::to_value(solver).map_err(|e| e.to_string())?,
    );
    obj.insert("version".into(), MODEL_VERSION.into());
    Ok(())
}
