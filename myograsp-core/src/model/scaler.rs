//! Z-scoring, fitted on training windows only.

use ndarray::{Array2, ArrayView2};
use serde::{Deserialize, Serialize};

#[cfg(feature = "std")]
use crate::error::{Error, Result};
use crate::prelude::*;

/// Per-feature mean and standard deviation; a constant feature gets scale 1.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scaler {
    /// Subtracted from each feature.
    pub mean: Vec<f64>,
    /// Each centred feature is divided by this (population standard deviation).
    pub scale: Vec<f64>,
}

impl Scaler {
    /// Fits on the rows of `x` (windows × features). Host only (the `std` feature).
    #[cfg(feature = "std")]
    pub fn fit(x: ArrayView2<'_, f64>) -> Result<Self> {
        if x.nrows() == 0 {
            return Err(Error::data("scaler", "no training windows"));
        }
        let mean = x
            .mean_axis(ndarray::Axis(0))
            .map(|m| m.to_vec())
            .unwrap_or_default();
        let scale = x
            .std_axis(ndarray::Axis(0), 0.0)
            .iter()
            .map(|&s| if s > 1e-12 && s.is_finite() { s } else { 1.0 })
            .collect();
        Ok(Scaler { mean, scale })
    }

    /// Number of features.
    pub fn len(&self) -> usize {
        self.mean.len()
    }

    /// Whether the scaler has no features.
    pub fn is_empty(&self) -> bool {
        self.mean.is_empty()
    }

    /// Scales one vector in place.
    pub fn apply(&self, x: &mut [f64]) {
        for ((v, m), s) in x.iter_mut().zip(&self.mean).zip(&self.scale) {
            *v = (*v - m) / s;
        }
    }

    /// Scales every row of `x` into a new matrix.
    pub fn transform(&self, x: ArrayView2<'_, f64>) -> Array2<f64> {
        let mut out = x.to_owned();
        for mut row in out.rows_mut() {
            if let Some(r) = row.as_slice_mut() {
                self.apply(r);
            }
        }
        out
    }
}
