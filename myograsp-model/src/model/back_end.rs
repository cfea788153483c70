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
    /// LDA: unsupervised adaptation's weight of the stored class means, in windows per
    /// class (at least 1); absent, 100. Smaller follows a session faster.
    pub em_prior_windows: Option<f64>,
    /// LDA: a labelled refit's weight of the session's class means, 0 to 1; absent, 0.8.
    pub labelled_mean_weight: Option<f64>,
    /// LDA: a labelled refit's weight of the session's covariance, 0 to 1; absent, 0.3.
    pub labelled_covariance_weight: Option<f64>,
}

impl ClassifierConfig {
    /// Checks every value's range; errors name the field.
    pub fn check(&self) -> Result<()> {
        for (field, value, lo, hi) in [
            ("classifier.shrinkage", self.shrinkage, 0.0, 1.0),
            (
                "classifier.em_prior_windows",
                self.em_prior_windows,
                1.0,
                1e6,
            ),
            (
                "classifier.labelled_mean_weight",
                self.labelled_mean_weight,
                0.0,
                1.0,
            ),
            (
                "classifier.labelled_covariance_weight",
                self.labelled_covariance_weight,
                0.0,
                1.0,
            ),
        ] {
            let Some(v) = value else { continue };
            crate::error::check_range(field, v, lo, hi)?;
            if self.kind != ClassifierKind::Lda {
                return Err(Error::config(
                    field,
                    "only an LDA (`kind = \"lda\"`) has it",
                ));
            }
        }
        Ok(())
    }

    /// Writes the configured adaptation weights into a fitted LDA (the stored defaults
    /// stay where nothing is configured).
    pub fn apply_adaptation_weights(&self, lda: &mut myograsp_core::model::lda::LdaModel) {
        if let Some(v) = self.em_prior_windows {
            lda.em_prior_windows = v;
        }
        if let Some(v) = self.labelled_mean_weight {
            lda.labelled_mean_weight = v;
        }
        if let Some(v) = self.labelled_covariance_weight {
            lda.labelled_covariance_weight = v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adaptation_weights_are_checked_and_only_an_lda_takes_them() {
        let lda = |f: fn(&mut ClassifierConfig)| {
            let mut c = ClassifierConfig {
                kind: ClassifierKind::Lda,
                ..Default::default()
            };
            f(&mut c);
            c
        };
        assert!(lda(|c| c.em_prior_windows = Some(20.0)).check().is_ok());
        let e = lda(|c| c.em_prior_windows = Some(0.5))
            .check()
            .unwrap_err()
            .to_string();
        assert!(e.contains("classifier.em_prior_windows"), "{e}");
        let e = lda(|c| c.labelled_mean_weight = Some(1.5))
            .check()
            .unwrap_err()
            .to_string();
        assert!(e.contains("classifier.labelled_mean_weight"), "{e}");
        let mut svm = lda(|c| c.labelled_covariance_weight = Some(0.0));
        svm.kind = ClassifierKind::Svm;
        let e = svm.check().unwrap_err().to_string();
        assert!(
            e.contains("classifier.labelled_covariance_weight") && e.contains("only an LDA"),
            "{e}"
        );
    }
}
