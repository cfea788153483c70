//! One class pair's binary machine as trained and stored: what the SVM ([`super::svm`])
//! pools and the decision sums ([`super::decision`]) are laid out from.

use serde::{Deserialize, Serialize};

use crate::prelude::*;

/// One binary machine: class `pos` (decision > 0) against class `neg`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairMachine {
    /// The class voted for when the decision value is positive.
    pub pos: usize,
    /// The class voted for otherwise.
    pub neg: usize,
    /// Indices into the pooled support vectors.
    pub sv: Vec<u32>,
    /// yᵢαᵢ for each of `sv`.
    pub coef: Vec<f64>,
    /// Bias ρ: decision = Σ coef · K − ρ.
    pub rho: f64,
}
