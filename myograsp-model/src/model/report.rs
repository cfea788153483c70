//! The training report, stored in the model file and written with `--report`.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::metrics::Metrics;

/// How the grid search went.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridReport {
    /// `fast`, `libsvm`, `paper` or `custom`.
    pub preset: String,
    /// Number of (C, γ) points.
    pub points: usize,
    /// Folds of the search.
    pub folds: usize,
    /// Fold seed.
    pub seed: u64,
    /// Wall time of the search, over every run of a resumed one (from its checkpoint).
    pub seconds: f64,
    /// The chosen point.
    pub best: GridPoint,
    /// Binary SMO runs that hit the iteration cap.
    pub unconverged: usize,
    /// Every point.
    pub table: Vec<GridPoint>,
    /// The stages of a coarse-to-fine search (empty for an exhaustive grid).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub stages: Vec<SearchStage>,
    /// A coarse-to-fine search's screening points, trained on part of each fold's windows:
    /// they chose where the search went on, and are not candidates themselves (`table` has
    /// those).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub screening: Vec<GridPoint>,
}

/// One stage of a coarse-to-fine search.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SearchStage {
    /// `coarse`, `fine 1`, `fine 2`, …
    pub name: String,
    /// Points evaluated in this stage.
    pub points: usize,
    /// Wall time of the stage, over every run of a resumed one.
    pub seconds: f64,
    /// Binary SMO runs the iteration budget stopped before the tolerance.
    pub budget_stops: usize,
    /// Its runs trained on every `window_stride`-th training window of each fold (1: all;
    /// more: a screening stage, whose points are in [`GridReport::screening`]).
    #[serde(default = "one")]
    pub window_stride: usize,
}

fn one() -> usize {
    1
}

/// Cross-validated figures at the chosen (C, γ).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CvReport {
    /// Number of folds (grouped by trial, stratified by class).
    pub folds: usize,
    /// Accuracy, confusion, recall, precision.
    #[serde(flatten)]
    pub metrics: Metrics,
    /// Window accuracy of each fold.
    pub fold_accuracy: Vec<f64>,
    /// Wall time.
    pub seconds: f64,
}

/// Leave-one-subject-out figures: train on all subjects but one, test on that one.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LosoReport {
    /// Figures of each held-out subject.
    pub subjects: BTreeMap<String, Metrics>,
    /// Mean over subjects of the window accuracy.
    pub mean_accuracy_window: f64,
    /// Mean over subjects of the trial (majority vote) accuracy.
    pub mean_accuracy_trial_vote: f64,
}

/// Everything about one trained model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainReport {
    /// Class names in model order.
    pub classes: Vec<String>,
    /// Subjects whose data trained the model.
    pub subjects: Vec<String>,
    /// The recording files that trained it (canonical paths).
    #[serde(default)]
    pub sources: Vec<String>,
    /// Windows used.
    pub windows: usize,
    /// Trials used.
    pub trials: usize,
    /// Length of the feature vector.
    pub feature_dim: usize,
    /// Length after the reduction (the classifier's input).
    pub reduced_dim: usize,
    /// The SVM's grid search (an LDA has none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grid: Option<GridReport>,
    /// Cross-validation at the chosen point.
    pub cv: CvReport,
    /// Leave-one-subject-out, when asked for.
    pub loso: Option<LosoReport>,
    /// Support vectors of the final model (0 for an LDA).
    pub support_vectors: usize,
    /// Wall time of the whole training.
    pub seconds: f64,
}

/// Mean figures over subjects.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeanFigures {
    /// Mean window accuracy.
    pub accuracy_window: f64,
    /// Mean trial (majority vote) accuracy.
    pub accuracy_trial_vote: f64,
}

/// `--per-subject`: one report per subject.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PerSubjectReport {
    /// Class names.
    pub classes: Vec<String>,
    /// Each subject's report.
    pub subjects: BTreeMap<String, TrainReport>,
    /// Means of the 10-fold CV figures over subjects.
    pub mean: MeanFigures,
    /// Wall time.
    pub seconds: f64,
}

/// One evaluated grid point.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridPoint {
    /// log₂ C.
    pub log2_c: f64,
    /// log₂ γ.
    pub log2_gamma: f64,
    /// C.
    pub c: f64,
    /// γ.
    pub gamma: f64,
    /// Mean over folds of the window accuracy.
    pub cv_accuracy: f64,
    /// Window accuracy of each fold.
    pub fold_accuracy: Vec<f64>,
}
