//! What follows the front end: its kind as configured, and the fitted back end.

use serde::{Deserialize, Serialize};

use super::lda::LdaModel;
use super::probability::PairSigmoids;
use super::svm::SvmModel;

/// Which classifier follows the front end (TOML `[classifier] kind`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ClassifierKind {
    /// One-vs-one RBF SVM, (C, γ) by grid search (the paper's).
    #[default]
    Svm,
    /// Linear discriminant analysis: no grid, fitted in closed form.
    Lda,
}

impl ClassifierKind {
    /// The name in configurations and reports.
    pub fn as_str(self) -> &'static str {
        match self {
            ClassifierKind::Svm => "svm",
            ClassifierKind::Lda => "lda",
        }
    }
}

/// What decides after the front end.
#[derive(Clone, Debug, PartialEq)]
pub enum BackEnd {
    /// The paper's one-vs-one RBF SVM.
    Svm {
        /// The machines and their support vectors.
        svm: SvmModel,
        /// Platt sigmoids of the class pairs, for calibrated confidences (absent in models
        /// trained before they existed: their confidence is the vote share).
        probability: Option<PairSigmoids>,
    },
    /// Linear discriminant analysis with a pooled, shrunk covariance.
    Lda(LdaModel),
}
