//! The trained classifier: front end (z-scoring, PCA) + one-vs-one SVM + pair sigmoids.

use ndarray::ArrayView2;
use serde::{Deserialize, Serialize};

use super::preprocess::Preprocessor;
use super::probability::PairSigmoids;
use super::svm::{PredictScratch, SvmModel};
use crate::error::{Error, Result};

/// Scaler → reduction → SVM.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Classifier {
    /// Fitted z-scoring and PCA.
    pub preprocess: Preprocessor,
    /// The one-vs-one SVM.
    pub svm: SvmModel,
    /// Platt sigmoids of the class pairs, for calibrated confidences (absent in models
    /// trained before they existed: their confidence is the vote share).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub probability: Option<PairSigmoids>,
}

impl Classifier {
    /// Checks that the parts fit together for `features` input values and `classes` classes.
    pub fn validate(&self, features: usize, classes: usize) -> Result<()> {
        self.preprocess.reduction.validate()?;
        self.svm.validate()?;
        if let Some(p) = &self.probability {
            p.validate(self.svm.machines.len())?;
        }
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
            || p.scaler.scale.iter().any(|&s| s <= 1e-300)
            || p.scaler
                .mean
                .iter()
                .chain(&p.scaler.scale)
                .any(|v| v.abs() > 1e30)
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
