//! The trained classifier: front end (z-scoring, PCA) + one-vs-one SVM + pair sigmoids, and
//! its compiled form that predicts.

use ndarray::ArrayView2;
use serde::{Deserialize, Serialize};

use super::preprocess::Preprocessor;
use super::probability::{Coupling, PairSigmoids};
use super::rbf::ROWS_AT_ONCE;
use super::svm::{CompiledSvm, SvmModel};
use crate::error::{Error, Result};
use crate::isa::Isa;
use crate::math::Precision;
use crate::prelude::*;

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
        self.svm.validate()?;
        if self.svm.classes != classes {
            return Err(Error::data(
                "model classifier",
                format!(
                    "SVM has {} classes, the model names {classes}",
                    self.svm.classes
                ),
            ));
        }
        self.validate_front(features, self.svm.machines.len())
    }

    /// The checks of [`Self::validate`] that do not read the SVM's vectors and machines:
    /// the front end against `features` and the SVM's dimension, the sigmoids against
    /// `machines` (for an SVM read in place, [`super::in_place`]).
    pub fn validate_front(&self, features: usize, machines: usize) -> Result<()> {
        self.preprocess.reduction.validate()?;
        if let Some(p) = &self.probability {
            p.validate(machines)?;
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
        Ok(())
    }

    /// Compiles the classifier for prediction on this CPU.
    pub fn compile(&self) -> CompiledClassifier {
        self.compile_for(Isa::detect())
    }

    /// Compiles the classifier with the SVM's hot loops for `isa` (for tests and benchmarks
    /// of each variant).
    pub fn compile_for(&self, isa: Isa) -> CompiledClassifier {
        self.compile_in(isa, Precision::Double)
    }

    /// [`Self::compile_for`], with the SVM's decision sums in `precision`.
    pub fn compile_in(&self, isa: Isa, precision: Precision) -> CompiledClassifier {
        self.with_svm(self.svm.compile_in(isa, precision))
    }

    /// This classifier's front end and sigmoids around `svm`, compiled already (or read in
    /// place, [`super::in_place`]).
    pub fn with_svm(&self, svm: CompiledSvm) -> CompiledClassifier {
        let classes = self.svm.classes;
        CompiledClassifier {
            preprocess: self.preprocess.clone(),
            pairs: svm
                .sums()
                .machines()
                .iter()
                .map(|m| (m.pos, m.neg))
                .collect(),
            svm,
            probability: self.probability.clone(),
            coupling: Coupling::new(classes),
            reduced: vec![0.0; ROWS_AT_ONCE * self.preprocess.output_len()],
            scratch: vec![0.0; self.preprocess.scaler.len()],
            classes,
        }
    }
}

/// One window's decision.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Decision {
    /// The class decided (one-vs-one vote, as libsvm).
    pub class: usize,
    /// Its confidence in [0, 1]: the coupled Platt probability of `class` when the model has
    /// pair sigmoids, else the share of one-vs-one votes it won.
    pub confidence: f64,
}

/// A [`Classifier`] compiled for prediction: the front end, the [`CompiledSvm`] and the
/// confidence coupling, with every buffer owned. Nothing it does after
/// [`Classifier::compile`] allocates. Training's cross-validation scores its folds with
/// this same type, so the search's figures come from the code that ships.
#[derive(Clone, Debug)]
pub struct CompiledClassifier {
    preprocess: Preprocessor,
    svm: CompiledSvm,
    probability: Option<PairSigmoids>,
    pairs: Vec<(usize, usize)>,
    coupling: Coupling,
    reduced: Vec<f64>,
    scratch: Vec<f64>,
    classes: usize,
}

impl CompiledClassifier {
    /// The class of a raw feature vector (overwritten by its scaled form).
    pub fn predict(&mut self, features: &mut [f64]) -> usize {
        let reduced = &mut self.reduced[..self.preprocess.output_len()];
        self.preprocess.apply(features, reduced);
        self.svm.predict(reduced)
    }

    /// The class of a raw feature vector (left unchanged).
    pub fn predict_row(&mut self, features: &[f64]) -> usize {
        let mut buf = core::mem::take(&mut self.scratch);
        buf.copy_from_slice(features);
        let class = self.predict(&mut buf);
        self.scratch = buf;
        class
    }

    /// The class of an input already through the front end, from its squared distance to
    /// each support vector ([`CompiledSvm::predict_from_distances`]): what a search uses
    /// to score many models of one fold on distances computed once.
    pub fn predict_from_distances(&mut self, distance: impl Fn(usize) -> f32) -> usize {
        self.svm.predict_from_distances(distance)
    }

    /// The class and its confidence for a raw feature vector (overwritten by its scaled
    /// form).
    pub fn decide(&mut self, features: &mut [f64]) -> Decision {
        let class = self.predict(features);
        let confidence = match &self.probability {
            Some(s) => self
                .coupling
                .couple(s, &self.pairs, self.svm.decisions())
                .get(class)
                .copied()
                .unwrap_or(0.0),
            None => {
                let k = self.classes.max(2) - 1;
                self.svm.votes().get(class).copied().unwrap_or(0) as f64 / k as f64
            }
        };
        Decision { class, confidence }
    }

    /// The class of every row of a raw feature matrix.
    pub fn predict_rows(&mut self, x: ArrayView2<'_, f64>) -> Vec<usize> {
        let mut classes = Vec::with_capacity(x.nrows());
        self.predict_each(x, |_, class, _| classes.push(class));
        classes
    }

    /// Predicts every row of a raw feature matrix as [`Self::predict_row`] would, to the bit,
    /// calling `each(row, class, decisions)` in row order. Rows go through the SVM in groups
    /// ([`CompiledSvm::predict_each`]), which reads the support vectors once per group.
    /// Allocates nothing.
    ///
    /// # Panics
    /// If the rows are not as wide as the classifier's input.
    pub fn predict_each(
        &mut self,
        x: ArrayView2<'_, f64>,
        mut each: impl FnMut(usize, usize, &[f64]),
    ) {
        assert_eq!(x.ncols(), self.scratch.len(), "features per row");
        let out = self.preprocess.output_len();
        if out == 0 {
            // Nothing to group (a model `validate` rejects): one at a time.
            for (i, row) in x.rows().into_iter().enumerate() {
                self.scratch.iter_mut().zip(row).for_each(|(s, &v)| *s = v);
                let mut buf = core::mem::take(&mut self.scratch);
                let class = self.predict(&mut buf);
                self.scratch = buf;
                each(i, class, self.svm.decisions());
            }
            return;
        }
        let mut first = 0;
        while first < x.nrows() {
            let group = (x.nrows() - first).min(ROWS_AT_ONCE);
            for (r, reduced) in self.reduced.chunks_exact_mut(out).take(group).enumerate() {
                for (s, &v) in self.scratch.iter_mut().zip(x.row(first + r)) {
                    *s = v;
                }
                self.preprocess
                    .apply(&mut self.scratch, &mut reduced[..out]);
            }
            self.svm
                .predict_each(&self.reduced[..group * out], |r, class, decisions| {
                    each(first + r, class, decisions)
                });
            first += group;
        }
    }

    /// Raw feature values the classifier takes.
    pub fn input_len(&self) -> usize {
        self.preprocess.scaler.len()
    }

    /// Machine decision values of the latest prediction, in machine order.
    pub fn decisions(&self) -> &[f64] {
        self.svm.decisions()
    }

    /// Votes per class of the latest prediction.
    pub fn votes(&self) -> &[u32] {
        self.svm.votes()
    }

    /// The coupled Platt probability of every class for the latest [`Self::decide`], when
    /// the model has pair sigmoids.
    pub fn probabilities(&self) -> Option<&[f64]> {
        self.probability.as_ref().map(|_| &self.coupling.p[..])
    }

    /// The class pair (pos, neg) of each machine.
    pub fn pairs(&self) -> &[(usize, usize)] {
        &self.pairs
    }

    /// The instruction set of the SVM's hot loops.
    pub fn isa(&self) -> Isa {
        self.svm.isa()
    }
}
