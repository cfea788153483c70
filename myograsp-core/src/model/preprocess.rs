//! Scaler and reduction fitted together on training windows: the classifier's front end.

use ndarray::{Array2, ArrayView2};
use serde::{Deserialize, Serialize};

use super::pca::{Reduction, ReductionKind};
use super::scaler::Scaler;
use crate::error::Result;

/// How to fit the front end (TOML `[model]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PreprocessConfig {
    /// `wavelet` (the paper's), `feature` (standard PCA) or `none`.
    pub reduction: ReductionKind,
    /// Components kept (`wavelet`: of the wavelet axis, default 3; `feature`: of the vector).
    pub components: usize,
    /// For `feature` PCA: keep the fewest components explaining this share instead.
    pub explained_variance: Option<f64>,
    /// Training on several sessions (recording files): map each session's raw features
    /// onto the pooled statistics of all of them, (x − μₛ)/σₛ · σ + μ, before the scaler,
    /// so the classifier learns the classes and not the sessions' offsets and gains (a new
    /// session is mapped the same way, causally, by `--adapt unsupervised`).
    pub per_session: bool,
}

impl Default for PreprocessConfig {
    fn default() -> Self {
        PreprocessConfig {
            reduction: ReductionKind::Wavelet,
            components: 3,
            explained_variance: None,
            per_session: false,
        }
    }
}

impl PreprocessConfig {
    /// Checks every value's range; errors name the field.
    pub fn check(&self) -> Result<()> {
        use crate::error::check_range as range;
        range("model.components", self.components as f64, 1.0, 10_000.0)?;
        if let Some(v) = self.explained_variance {
            range("model.explained_variance", v, 1e-6, 1.0)?;
        }
        Ok(())
    }
}

/// A fitted scaler followed by a fitted reduction.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Preprocessor {
    /// Z-scoring.
    pub scaler: Scaler,
    /// PCA (or identity).
    pub reduction: Reduction,
}

impl Preprocessor {
    /// Fits on training rows `x`; `rows` is the number of wavelets of the feature matrix.
    #[cfg(feature = "std")]
    pub fn fit(x: ArrayView2<'_, f64>, rows: usize, cfg: &PreprocessConfig) -> Result<Self> {
        let scaler = Scaler::fit(x)?;
        let z = scaler.transform(x);
        let reduction = Reduction::fit(
            cfg.reduction,
            z.view(),
            rows,
            cfg.components,
            cfg.explained_variance,
        )?;
        Ok(Preprocessor { scaler, reduction })
    }

    /// Output length.
    pub fn output_len(&self) -> usize {
        self.reduction.output_len()
    }

    /// Transforms every row.
    pub fn transform(&self, x: ArrayView2<'_, f64>) -> Array2<f64> {
        self.reduction.transform(self.scaler.transform(x).view())
    }

    /// Transforms one vector: `x` is scaled in place, the result written to `out`.
    pub fn apply(&self, x: &mut [f64], out: &mut [f64]) {
        self.scaler.apply(x);
        self.reduction.apply(x, out);
    }
}
