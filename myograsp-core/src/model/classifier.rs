//! The trained classifier: front end (z-scoring, PCA) + back end (the one-vs-one SVM with
//! its pair sigmoids, or an LDA), and its compiled form that predicts.

use ndarray::ArrayView2;
use serde::{Deserialize, Serialize};

pub use super::back_end::{BackEnd, ClassifierKind};
use super::lda::{CompiledLda, LdaModel};
use super::preprocess::Preprocessor;
use super::probability::{Coupling, PairSigmoids};
use super::rbf::ROWS_AT_ONCE;
use super::svm::{CompiledSvm, SvmModel};
use crate::error::{Error, Result};
use crate::isa::Isa;
use crate::math::Precision;
use crate::prelude::*;

/// Scaler → reduction → SVM or LDA. In the model file the back end is the `svm` field
/// (with `probability`) or the `lda` field.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ClassifierFields", into = "ClassifierFields")]
pub struct Classifier {
    /// Fitted z-scoring and PCA.
    pub preprocess: Preprocessor,
    /// The SVM or LDA after it.
    pub back: BackEnd,
}

/// The stored form of a [`Classifier`]: exactly one of `svm` and `lda`.
#[derive(Clone, Serialize, Deserialize)]
struct ClassifierFields {
    preprocess: Preprocessor,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    svm: Option<SvmModel>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    probability: Option<PairSigmoids>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    lda: Option<LdaModel>,
}

impl TryFrom<ClassifierFields> for Classifier {
    type Error = String;
    fn try_from(f: ClassifierFields) -> core::result::Result<Self, String> {
        let back = match (f.svm, f.lda) {
            (Some(svm), None) => BackEnd::Svm {
                svm,
                probability: f.probability,
            },
            (None, Some(lda)) if f.probability.is_none() => BackEnd::Lda(lda),
            (None, Some(_)) => return Err("an LDA classifier has no pair sigmoids".into()),
            (Some(_), Some(_)) => {
                return Err("the classifier holds both `svm` and `lda`; give one".into())
            }
            (None, None) => return Err("the classifier holds neither `svm` nor `lda`".into()),
        };
        Ok(Classifier {
            preprocess: f.preprocess,
            back,
        })
    }
}

impl From<Classifier> for ClassifierFields {
    fn from(c: Classifier) -> Self {
        let (svm, probability, lda) = match c.back {
            BackEnd::Svm { svm, probability } => (Some(svm), probability, None),
            BackEnd::Lda(lda) => (None, None, Some(lda)),
        };
        ClassifierFields {
            preprocess: c.preprocess,
            svm,
            probability,
            lda,
        }
    }
}

impl Classifier {
    /// The SVM, when the back end is one.
    pub fn svm(&self) -> Option<&SvmModel> {
        match &self.back {
            BackEnd::Svm { svm, .. } => Some(svm),
            BackEnd::Lda(_) => None,
        }
    }

    /// The SVM's pair sigmoids, when the back end is an SVM that has them.
    pub fn probability(&self) -> Option<&PairSigmoids> {
        match &self.back {
            BackEnd::Svm { probability, .. } => probability.as_ref(),
            BackEnd::Lda(_) => None,
        }
    }

    /// Whether every decision carries calibrated class probabilities (an SVM with pair
    /// sigmoids, or an LDA's posteriors).
    pub fn has_probabilities(&self) -> bool {
        match &self.back {
            BackEnd::Svm { probability, .. } => probability.is_some(),
            BackEnd::Lda(_) => true,
        }
    }

    /// The back end's kind.
    pub fn kind(&self) -> ClassifierKind {
        match &self.back {
            BackEnd::Svm { .. } => ClassifierKind::Svm,
            BackEnd::Lda(_) => ClassifierKind::Lda,
        }
    }

    /// The back end's class count.
    pub fn classes(&self) -> usize {
        match &self.back {
            BackEnd::Svm { svm, .. } => svm.classes,
            BackEnd::Lda(lda) => lda.classes,
        }
    }

    /// The back end's input dimension.
    fn back_dim(&self) -> usize {
        match &self.back {
            BackEnd::Svm { svm, .. } => svm.dim,
            BackEnd::Lda(lda) => lda.dim,
        }
    }

    /// Checks that the parts fit together for `features` input values and `classes` classes.
    pub fn validate(&self, features: usize, classes: usize) -> Result<()> {
        let machines = match &self.back {
            BackEnd::Svm { svm, .. } => {
                svm.validate()?;
                svm.machines.len()
            }
            BackEnd::Lda(lda) => {
                lda.validate()?;
                0
            }
        };
        if self.classes() != classes {
            return Err(Error::data(
                "model classifier",
                format!(
                    "the {} has {} classes, the model names {classes}",
                    self.kind().as_str().to_uppercase(),
                    self.classes()
                ),
            ));
        }
        self.validate_front(features, machines)
    }

    /// The checks of [`Self::validate`] that do not read the back end's arrays: the front
    /// end against `features` and the back end's dimension, the sigmoids against
    /// `machines` (for an SVM read in place, [`super::in_place`]).
    pub fn validate_front(&self, features: usize, machines: usize) -> Result<()> {
        self.preprocess.reduction.validate()?;
        if let Some(p) = self.probability() {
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
        if p.reduction.output_len() != self.back_dim() {
            return bad(format!(
                "reduction gives {} values, the {} takes {}",
                p.reduction.output_len(),
                self.kind().as_str().to_uppercase(),
                self.back_dim()
            ));
        }
        Ok(())
    }

    /// Compiles the classifier for prediction on this CPU (the model must pass
    /// [`Self::validate`]).
    pub fn compile(&self) -> CompiledClassifier {
        self.compile_for(Isa::detect())
    }

    /// Compiles the classifier with the SVM's hot loops for `isa` (for tests and benchmarks
    /// of each variant).
    pub fn compile_for(&self, isa: Isa) -> CompiledClassifier {
        self.compile_in(isa, Precision::Double)
    }

    /// [`Self::compile_for`], with the SVM's decision sums in `precision` (an LDA decides in
    /// `f64`: its few multiply-adds per class cost little in software).
    ///
    /// # Panics
    /// If an LDA's covariance is not positive definite, which [`Self::validate`] refuses.
    pub fn compile_in(&self, isa: Isa, precision: Precision) -> CompiledClassifier {
        match &self.back {
            BackEnd::Svm { svm, .. } => self.with_svm(svm.compile_in(isa, precision)),
            BackEnd::Lda(lda) => {
                let lda = lda
                    .compile()
                    .expect("a validated LDA's covariance is positive definite");
                self.assemble(CompiledBackEnd::Lda(lda))
            }
        }
    }

    /// This classifier's front end and sigmoids around `svm`, compiled already (or read in
    /// place, [`super::in_place`]).
    pub fn with_svm(&self, svm: CompiledSvm) -> CompiledClassifier {
        let classes = self.classes();
        self.assemble(CompiledBackEnd::Svm {
            pairs: svm
                .sums()
                .machines()
                .iter()
                .map(|m| (m.pos, m.neg))
                .collect(),
            svm,
            probability: self.probability().cloned(),
            coupling: Coupling::new(classes),
        })
    }

    fn assemble(&self, back: CompiledBackEnd) -> CompiledClassifier {
        let classes = self.classes();
        CompiledClassifier {
            preprocess: self.preprocess.clone(),
            back,
            reduced: vec![0.0; ROWS_AT_ONCE * self.preprocess.output_len()],
            scratch: vec![0.0; self.preprocess.scaler.len()],
            no_votes: vec![0; classes],
            classes,
        }
    }
}

/// One window's decision.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Decision {
    /// The class decided (one-vs-one vote, as libsvm; an LDA's largest discriminant).
    pub class: usize,
    /// Its confidence in [0, 1]: the coupled Platt probability of `class` when the model has
    /// pair sigmoids, an LDA's posterior, else the share of one-vs-one votes it won.
    pub confidence: f64,
}

/// A compiled back end. One lives in each decoder, so the variants' sizes do not matter.
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)]
enum CompiledBackEnd {
    Svm {
        svm: CompiledSvm,
        probability: Option<PairSigmoids>,
        pairs: Vec<(usize, usize)>,
        coupling: Coupling,
    },
    Lda(CompiledLda),
}

/// A [`Classifier`] compiled for prediction: the front end, the compiled back end and the
/// confidence coupling, with every buffer owned. Nothing it does after
/// [`Classifier::compile`] allocates. Training's cross-validation scores its folds with
/// this same type, so the search's figures come from the code that ships.
#[derive(Clone, Debug)]
pub struct CompiledClassifier {
    preprocess: Preprocessor,
    back: CompiledBackEnd,
    reduced: Vec<f64>,
    scratch: Vec<f64>,
    no_votes: Vec<u32>,
    classes: usize,
}

impl CompiledClassifier {
    /// The class of a raw feature vector (overwritten by its scaled form).
    pub fn predict(&mut self, features: &mut [f64]) -> usize {
        let reduced = &mut self.reduced[..self.preprocess.output_len()];
        self.preprocess.apply(features, reduced);
        match &mut self.back {
            CompiledBackEnd::Svm { svm, .. } => svm.predict(reduced),
            CompiledBackEnd::Lda(lda) => lda.predict(reduced),
        }
    }

    /// The class of a raw feature vector (left unchanged).
    pub fn predict_row(&mut self, features: &[f64]) -> usize {
        let mut buf = core::mem::take(&mut self.scratch);
        buf.copy_from_slice(features);
        let class = self.predict(&mut buf);
        self.scratch = buf;
        class
    }

    /// The compiled SVM, when the back end is one: its decision values, votes, class pairs
    /// and distance-based prediction, which a search and its tests use.
    pub fn svm(&mut self) -> Option<&mut CompiledSvm> {
        match &mut self.back {
            CompiledBackEnd::Svm { svm, .. } => Some(svm),
            CompiledBackEnd::Lda(_) => None,
        }
    }

    /// The compiled LDA, when the back end is one.
    pub fn lda(&mut self) -> Option<&mut CompiledLda> {
        match &mut self.back {
            CompiledBackEnd::Lda(lda) => Some(lda),
            CompiledBackEnd::Svm { .. } => None,
        }
    }

    /// The class and its confidence for a raw feature vector (overwritten by its scaled
    /// form).
    pub fn decide(&mut self, features: &mut [f64]) -> Decision {
        let class = self.predict(features);
        let confidence = match &mut self.back {
            CompiledBackEnd::Svm {
                svm,
                probability: Some(s),
                pairs,
                coupling,
            } => coupling
                .couple(s, pairs, svm.decisions())
                .get(class)
                .copied()
                .unwrap_or(0.0),
            CompiledBackEnd::Svm {
                svm,
                probability: None,
                ..
            } => {
                let k = self.classes.max(2) - 1;
                svm.votes().get(class).copied().unwrap_or(0) as f64 / k as f64
            }
            CompiledBackEnd::Lda(lda) => lda.posteriors().get(class).copied().unwrap_or(0.0),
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
    /// calling `each(row, class, values)` in row order, with `values` the SVM's machine
    /// decisions or the LDA's class discriminants. An SVM takes rows in groups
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
        if out == 0 || matches!(self.back, CompiledBackEnd::Lda(_)) {
            // One at a time: an LDA reads a few numbers per class, and a zero-width front
            // end (a model `validate` rejects) has nothing to group.
            for (i, row) in x.rows().into_iter().enumerate() {
                self.scratch.iter_mut().zip(row).for_each(|(s, &v)| *s = v);
                let mut buf = core::mem::take(&mut self.scratch);
                let class = self.predict(&mut buf);
                self.scratch = buf;
                each(i, class, self.values());
            }
            return;
        }
        let CompiledBackEnd::Svm { svm, .. } = &mut self.back else {
            unreachable!("the LDA returned above")
        };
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
            svm.predict_each(&self.reduced[..group * out], |r, class, decisions| {
                each(first + r, class, decisions)
            });
            first += group;
        }
    }

    /// Raw feature values the classifier takes.
    pub fn input_len(&self) -> usize {
        self.preprocess.scaler.len()
    }

    /// The latest prediction's values: the SVM's machine decisions in machine order, or
    /// the LDA's discriminant per class.
    pub fn values(&self) -> &[f64] {
        match &self.back {
            CompiledBackEnd::Svm { svm, .. } => svm.decisions(),
            CompiledBackEnd::Lda(lda) => lda.scores(),
        }
    }

    /// The class pair (pos, neg) of each SVM machine (none for an LDA).
    pub fn pairs(&self) -> &[(usize, usize)] {
        match &self.back {
            CompiledBackEnd::Svm { pairs, .. } => pairs,
            CompiledBackEnd::Lda(_) => &[],
        }
    }

    /// Votes per class of the latest prediction (an SVM's one-vs-one votes; all zero for
    /// an LDA, which does not vote).
    pub fn votes(&self) -> &[u32] {
        match &self.back {
            CompiledBackEnd::Svm { svm, .. } => svm.votes(),
            CompiledBackEnd::Lda(_) => &self.no_votes,
        }
    }

    /// Every class's calibrated probability for the latest [`Self::decide`]: the coupled
    /// Platt probabilities when the SVM has pair sigmoids, an LDA's posteriors.
    pub fn probabilities(&self) -> Option<&[f64]> {
        match &self.back {
            CompiledBackEnd::Svm {
                probability: Some(_),
                coupling,
                ..
            } => Some(&coupling.p[..]),
            CompiledBackEnd::Svm { .. } => None,
            CompiledBackEnd::Lda(lda) => Some(lda.posteriors()),
        }
    }

    /// Unsupervised adaptation of the back end after a decision: an LDA's causal EM step
    /// of its class means ([`CompiledLda::learn`]); an SVM has none of its own.
    pub fn learn(&mut self) {
        if let CompiledBackEnd::Lda(lda) = &mut self.back {
            lda.learn();
        }
    }

    /// Starts a new session: what [`Self::learn`] learnt is forgotten.
    pub fn new_session(&mut self) {
        if let CompiledBackEnd::Lda(lda) = &mut self.back {
            lda.new_session();
        }
    }

    /// The instruction set of the SVM's hot loops (portable for an LDA).
    pub fn isa(&self) -> Isa {
        match &self.back {
            CompiledBackEnd::Svm { svm, .. } => svm.isa(),
            CompiledBackEnd::Lda(_) => Isa::PORTABLE,
        }
    }
}
