//! The decision path of one wearer, planned once: calibration → features → (adaptation) →
//! scaler → PCA → SVM → calibrated confidence. `eval`, `stream` and `bench` all decide
//! through it; after [`Decoder::new`] no step allocates.

use ndarray::{Array2, ArrayView2};

use super::adapt::{Adaptation, FeatureTracker};
use super::file::Model;
use super::probability::Coupling;
use super::svm::PredictScratch;
use crate::error::Result;
use crate::features::FeatureExtractor;
use crate::signal::Calibration;

/// One window's decision.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Decision {
    /// The class decided (one-vs-one vote, as libsvm).
    pub class: usize,
    /// Its confidence in [0, 1]: the coupled Platt probability of `class` when the model has
    /// pair sigmoids, else the share of one-vs-one votes it won.
    pub confidence: f64,
}

/// A model planned for one calibration and adaptation.
pub struct Decoder<'m> {
    model: &'m Model,
    calibration: Calibration,
    extractor: Box<dyn FeatureExtractor>,
    conditioned: Array2<f64>,
    features: Vec<f64>,
    raw_features: Vec<f64>,
    reduced: Vec<f64>,
    scratch: PredictScratch,
    pairs: Vec<(usize, usize)>,
    coupling: Coupling,
    tracker: Option<FeatureTracker>,
}

impl<'m> Decoder<'m> {
    /// Plans `model` for windows conditioned with `calibration`, adapting as `adapt` says
    /// (`Labelled` adaptation happens before, in [`super::adapt::adapt_labelled`]; here it
    /// is the same as `None`).
    pub fn new(model: &'m Model, calibration: Calibration, adapt: Adaptation) -> Result<Self> {
        calibration.validate(model.channels)?;
        let extractor = model
            .config
            .features
            .build(model.windowing.len, model.channels)?;
        let clf = &model.classifier;
        let tracker = match adapt {
            Adaptation::Unsupervised => Some(FeatureTracker::new(&clf.preprocess.scaler)),
            _ => None,
        };
        Ok(Decoder {
            conditioned: calibration.buffer(model.windowing.len),
            features: vec![0.0; extractor.len()],
            raw_features: vec![0.0; extractor.len()],
            reduced: vec![0.0; clf.preprocess.output_len()],
            scratch: clf.svm.scratch(),
            pairs: clf.svm.machines.iter().map(|m| (m.pos, m.neg)).collect(),
            coupling: Coupling::new(model.classes.len()),
            model,
            calibration,
            extractor,
            tracker,
        })
    }

    /// Number of feature values per window.
    pub fn feature_len(&self) -> usize {
        self.features.len()
    }

    /// Conditions a raw window (samples × channels) into `out` (channels × samples).
    pub fn condition(
        &self,
        raw: ArrayView2<'_, f64>,
        out: ndarray::ArrayViewMut2<'_, f64>,
    ) -> Result<()> {
        self.calibration.condition(raw, out)
    }

    /// Extracts the features of a conditioned window into `out`.
    pub fn extract(&mut self, conditioned: ArrayView2<'_, f64>, out: &mut [f64]) -> Result<()> {
        self.extractor.extract(conditioned, out)
    }

    /// Decides a raw window: condition, extract, decide.
    pub fn decide_window(&mut self, raw: ArrayView2<'_, f64>) -> Result<Decision> {
        self.calibration
            .condition(raw, self.conditioned.view_mut())?;
        self.extractor
            .extract(self.conditioned.view(), &mut self.features)?;
        let mut f = std::mem::take(&mut self.features);
        let d = self.decide_features(&mut f);
        self.features = f;
        Ok(d)
    }

    /// Decides from a window's raw feature vector (overwritten by its scaled form). With
    /// unsupervised adaptation the window is decided first and learnt from afterwards.
    pub fn decide_features(&mut self, features: &mut [f64]) -> Decision {
        if let Some(t) = &self.tracker {
            self.raw_features.copy_from_slice(features);
            t.map(features);
        }
        let clf = &self.model.classifier;
        let class = clf.predict_features(features, &mut self.reduced, &mut self.scratch);
        let confidence = match &clf.probability {
            Some(s) => self
                .coupling
                .couple(s, &self.pairs, &self.scratch.decisions)
                .get(class)
                .copied()
                .unwrap_or(0.0),
            None => {
                let k = self.model.classes.len().max(2) - 1;
                self.scratch.votes.get(class).copied().unwrap_or(0) as f64 / k as f64
            }
        };
        if let Some(t) = &mut self.tracker {
            t.learn(&self.raw_features);
        }
        Decision { class, confidence }
    }

    /// One-vs-one votes per class of the latest decision.
    pub fn votes(&self) -> &[u32] {
        &self.scratch.votes
    }
}

/// Where a run's calibration comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CalibrationSource {
    /// The calibration stored in the model (the wearer's, from training).
    Model,
    /// Derived from the session's own recording (offset and MVC of all its samples): needs
    /// the whole recording first, so it is for files, not live streams.
    Session,
}

/// The calibration of each subject of `data` under `source`. `subject` names the model's
/// calibration to use for every one of them; without it each uses its own stored calibration,
/// or the model's only one. Returns (subject, calibration, where it came from).
pub fn calibrations_for(
    model: &Model,
    data: &crate::io::Dataset,
    source: CalibrationSource,
    subject: Option<&str>,
) -> Result<Vec<(String, Calibration, String)>> {
    use crate::error::Error;
    let names = || {
        model
            .calibrations
            .iter()
            .map(|c| c.subject.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    if let Some(s) = subject {
        if model.calibration_for(Some(s)).is_none() {
            return Err(Error::config(
                "--subject",
                format!(
                    "the model has no calibration for `{s}` (it has: {})",
                    names()
                ),
            ));
        }
    }
    match source {
        CalibrationSource::Session => Ok(crate::signal::calibrate_subjects(data, &model.config.signal)?
            .into_iter()
            .map(|(s, c)| (s, c, "session (derived from this recording)".to_string()))
            .collect()),
        CalibrationSource::Model => data
            .subjects()
            .into_iter()
            .map(|s| {
                let found = match subject {
                    Some(named) => model.calibration_for(Some(named)),
                    None => model
                        .calibration_for(Some(&s))
                        .or_else(|| model.calibration_for(None)),
                };
                let c = found.ok_or_else(|| {
                    Error::config(
                        "--subject",
                        format!(
                            "the model has no calibration for `{s}` and holds several ({}): name one with --subject, or use --calibration session",
                            names()
                        ),
                    )
                })?;
                Ok((s, c.calibration.clone(), format!("model (`{}`)", c.subject)))
            })
            .collect(),
    }
}
