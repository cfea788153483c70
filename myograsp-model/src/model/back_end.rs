//! Which classifier follows the front end (TOML `[classifier]`): the paper's RBF SVM, or
//! LDA with a shrunk pooled covariance.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

pub use myograsp_core::model::classifier::ClassifierKind;

/// Classifier settings (TOML `[classifier]`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClassifierConfig {
    /// `svm` (default) or `lda`.
    pub kind: ClassifierKind,
    /// LDA: shrinkage of each class's covariance toward a scaled identity, 0 to 1; absent,
    /// Ledoit–Wolf's estimate per class (scikit-learn's `shrinkage="auto"`).
    pub shrinkage: Option<f64>,
}

impl ClassifierConfig {
    /// Checks every value's range; errors name the field.
    pub fn check(&self) -> Result<()> {
        if let Some(s) = self.shrinkage {
            crate::error::check_range("classifier.shrinkage", s, 0.0, 1.0)?;
            if self.kind != ClassifierKind::Lda {
                return Err(Error::config(
                    "classifier.shrinkage",
                    "only an LDA (`kind = \"lda\"`) is shrunk",
                ));
            }
        }
        Ok(())
    }
}
