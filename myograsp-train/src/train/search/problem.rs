//! What a search is asked and what it gives: the rows of (γ, C) it tries, its budget, the
//! problem it cross-validates, its outcome, and the fingerprint a checkpoint is keyed by.

use ndarray::ArrayView2;

use crate::model::preprocess::PreprocessConfig;
use crate::model::report::GridPoint;
use crate::train::checkpoint::{Fingerprint, RESULTS_REVISION};
use crate::train::folds::Folds;

/// One γ of a search and the values of C tried at it.
#[derive(Clone, Debug, PartialEq)]
pub struct GammaRow {
    /// log₂ γ.
    pub log2_gamma: f64,
    /// log₂ C values, walked in ascending order with warm starts.
    pub log2_c: Vec<f64>,
}

/// The rows of the full grid `log2_c` × `log2_gamma`.
pub fn full_grid(log2_c: &[f64], log2_gamma: &[f64]) -> Vec<GammaRow> {
    log2_gamma
        .iter()
        .map(|&g| GammaRow {
            log2_gamma: g,
            log2_c: log2_c.to_vec(),
        })
        .collect()
}

/// How hard each binary SMO run of a search may work, and on how much of its fold.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SearchBudget {
    /// Stop each run after this many iterations per training sample of its class pair and use
    /// the α reached (`None`: run to the tolerance, with only the solver's generous cap). The
    /// iterations a run spends after its decisions have settled move CV accuracy by hundredths
    /// of a point, and they are most of the cost of over-fitted (large C) points.
    pub iterations_per_sample: Option<usize>,
    /// Train on every `window_stride`-th training window of each fold, in recording order
    /// (1: all; 0 is taken as 1). The front end is still fitted on all of them, and every
    /// validation window is scored. With s, a solve costs about 1/s² of one on all windows:
    /// a screening stage's ranking, not a final figure (neighbouring windows of a
    /// contraction are alike, so a third of them rank (C, γ) much as all of them do).
    pub window_stride: usize,
}

impl SearchBudget {
    /// Whether the run trains on the training window at `position` in its fold's training
    /// list ([`Self::window_stride`]).
    pub fn trains_on(&self, position: usize) -> bool {
        position.is_multiple_of(self.window_stride.max(1))
    }
}

impl Default for SearchBudget {
    /// Every run to the tolerance, on every training window.
    fn default() -> Self {
        SearchBudget {
            iterations_per_sample: None,
            window_stride: 1,
        }
    }
}

/// Everything a cross-validation run produced.
#[derive(Clone, Debug)]
pub struct CvOutcome {
    /// One entry per point, in the order of the rows, and within a row by ascending C.
    pub points: Vec<GridPoint>,
    /// Predicted class of every window for every point (`predictions[p][w]`).
    pub predictions: Vec<Vec<u8>>,
    /// SMO runs that stopped at the solver's own iteration cap (a pathological problem).
    pub unconverged: usize,
    /// SMO runs that the [`SearchBudget`] stopped before the tolerance was met (by design).
    pub budget_stops: usize,
    /// For a one-point run: every window's pair decision values (in the compiled
    /// classifier's pair order) from the fold that held it out.
    pub decisions: Option<Vec<Vec<f64>>>,
    /// Wall time.
    pub seconds: f64,
}

/// One point's decisions on a fold's validation windows: each window's class, and (for a
/// one-point run) its pair decision values.
pub(super) type Decided = (Vec<u8>, Option<Vec<Vec<f64>>>);

/// Inputs shared by every fold.
pub struct CvProblem<'a> {
    /// Raw features, windows × features.
    pub x: ArrayView2<'a, f64>,
    /// Class of each window.
    pub y: &'a [usize],
    /// Number of classes.
    pub classes: usize,
    /// Rows of the feature matrix (wavelets), for `wavelet` PCA.
    pub matrix_rows: usize,
    /// Front-end settings.
    pub preprocess: &'a PreprocessConfig,
}

/// A fingerprint of everything the results of a cross-validation depend on (for
/// [`Checkpoint`]s).
pub fn search_fingerprint(
    problem: &CvProblem<'_>,
    folds: &Folds,
    rows: &[GammaRow],
    eps: f64,
    budget: SearchBudget,
) -> u64 {
    let mut h = Fingerprint::default();
    h.usizes([
        RESULTS_REVISION as usize,
        problem.x.nrows(),
        problem.x.ncols(),
        problem.classes,
        problem.matrix_rows,
    ])
    .f64s(problem.x.iter().copied())
    .usizes(problem.y.iter().copied())
    .usizes([folds.k()])
    .usizes(folds.assignment().iter().copied())
    .usizes([rows.len()]);
    for r in rows {
        h.f64s([r.log2_gamma])
            .usizes([r.log2_c.len()])
            .f64s(r.log2_c.iter().copied());
    }
    h.f64s([eps])
        .usizes([
            budget.iterations_per_sample.map_or(0, |k| k + 1),
            budget.window_stride.max(1),
        ])
        .bytes(
            serde_json::to_string(problem.preprocess)
                .unwrap_or_default()
                .as_bytes(),
        );
    h.finish()
}
