//! The trained classifier (front end + SVM) and an allocation-free predictor that runs it
//! on raw windows.

use ndarray::{Array2, ArrayView2};
use serde::{Deserialize, Serialize};

use super::preprocess::Preprocessor;
use super::svm::{PredictScratch, SvmModel};
use crate::error::{Error, Result};
use crate::features::{FeatureConfig, FeatureExtractor};
use crate::signal::Calibration;

/// Scaler → reduction → SVM.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Classifier {
    /// Fitted z-scoring and PCA.
    pub preprocess: Preprocessor,
    /// The one-vs-one SVM.
    pub svm: SvmModel,
}

impl Classifier {
    /// Checks that the parts fit together for `features` input values and `classes` classes.
    pub fn validate(&self, features: usize, classes: usize) -> Result<()> {
        self.preprocess.reduction.validate()?;
        self.svm.validate()?;
        let p = &self.preprocess;
        let bad = |m: String| Err(Error::data("model classifier", m));
        if p.scaler.len() != features || p.scaler.scale.len() != features {
            return bad(format!(
                "scaler has {} features, the feature set gives {features}",
                p.scaler.len()
            ));
        }
        if p.scaler
            .mean
            .iter()
            .chain(&p.scaler.scale)
            .any(|v| !v.is_finite())
            || p.scaler.scale.iter().any(|&s| s <= 0.0)
        {
            return bad("scaler holds non-finite or non-positive values".into());
        }
        if p.reduction.input_len() != features {
            return bad(format!(
                "reduction takes {} values, the feature set gives {features}",
                p.reduction.input_len()
            ));
        }
        if p.reduction.output_len() != self.svm.dim {
            return bad(format!(
                "reduction gives {} values, the SVM takes {}",
                p.reduction.output_len(),
                self.svm.dim
            ));
        }
        if self.svm.classes != classes {
            return bad(format!(
                "SVM has {} classes, the model names {classes}",
                self.svm.classes
            ));
        }
        Ok(())
    }

    /// Predicts the class of a raw feature vector `features` (overwritten by its scaled
    /// form); `reduced` must hold the reduction's output length.
    pub fn predict_features(
        &self,
        features: &mut [f64],
        reduced: &mut [f64],
        scratch: &mut PredictScratch,
    ) -> usize {
        self.preprocess.apply(features, reduced);
        self.svm.predict(reduced, scratch)
    }

    /// Predicts every row of a raw feature matrix.
    pub fn predict_rows(&self, x: ArrayView2<'_, f64>) -> Vec<usize> {
        let mut scratch = self.svm.scratch();
        let mut reduced = vec![0.0; self.preprocess.output_len()];
        let mut buf = vec![0.0; x.ncols()];
        x.rows()
            .into_iter()
            .map(|r| {
                buf.iter_mut().zip(r).for_each(|(b, v)| *b = *v);
                self.predict_features(&mut buf, &mut reduced, &mut scratch)
            })
            .collect()
    }
}

/// Everything needed to classify raw windows, with every buffer owned: after `new`,
/// [`Predictor::predict`] allocates nothing.
pub struct Predictor<'m> {
    classifier: &'m Classifier,
    calibration: Calibration,
    extractor: Box<dyn FeatureExtractor>,
    conditioned: Array2<f64>,
    features: Vec<f64>,
    reduced: Vec<f64>,
    scratch: PredictScratch,
}

impl<'m> Predictor<'m> {
    /// A predictor for `window_len`-sample windows conditioned with `calibration`.
    pub fn new(
        classifier: &'m Classifier,
        features: &FeatureConfig,
        calibration: Calibration,
        window_len: usize,
    ) -> Result<Self> {
        let extractor = features.build(window_len, calibration.channels())?;
        Ok(Predictor {
            conditioned: calibration.buffer(window_len),
            features: vec![0.0; extractor.len()],
            reduced: vec![0.0; classifier.preprocess.output_len()],
            scratch: classifier.svm.scratch(),
            classifier,
            calibration,
            extractor,
        })
    }

    /// Classifies one raw window (samples × channels).
    pub fn predict(&mut self, raw: ArrayView2<'_, f64>) -> Result<usize> {
        self.calibration
            .condition(raw, self.conditioned.view_mut())?;
        self.extractor
            .extract(self.conditioned.view(), &mut self.features)?;
        Ok(self.classifier.predict_features(
            &mut self.features,
            &mut self.reduced,
            &mut self.scratch,
        ))
    }

    /// Votes per class of the latest prediction (one-vs-one, out of k(k−1)/2).
    pub fn votes(&self) -> &[u32] {
        &self.scratch.votes
    }
}
