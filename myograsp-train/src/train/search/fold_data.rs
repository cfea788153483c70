//! One fold of a search: its front end fitted on its training windows, the windows through
//! it, and the squared distances the fold keeps.

use super::problem::CvProblem;
use crate::error::{Error, Result};
use crate::model::preprocess::Preprocessor;
use crate::train::fit::row_slices;
use crate::train::smo::Distances;

/// One fold's front end, fitted on its training windows, and those windows transformed.
pub(super) struct FoldData {
    pub(super) pre: Preprocessor,
    pub(super) yt: Vec<usize>,
    pub(super) zt: ndarray::Array2<f64>,
    /// The validation windows' raw features, in fold order.
    pub(super) val_x: ndarray::Array2<f64>,
    /// The transformed windows' squared distances, when every fold's fit in
    /// [`DISTANCE_CACHE_BYTES`].
    pub(super) distances: Option<Distances>,
    /// The validation windows' squared distances (through the front end) to the training
    /// windows, when several points are scored and every fold's fit in
    /// [`DISTANCE_CACHE_BYTES`]: each model of the fold decides from them.
    pub(super) val_distances: Option<Distances>,
}

/// Which distances the folds keep.
#[derive(Clone, Copy)]
pub(super) struct Cache {
    pub(super) training: bool,
    pub(super) validation: bool,
}

/// The most memory the folds' cached distances of each kind may take together. UCI DB1
/// per subject with five folds takes 240 MB among training windows and 60 MB from the
/// validation ones; a pooled fold alone would take 1.2 GB among its training windows, so
/// pooled searches compute each pair's kernel from its rows.
pub(super) const DISTANCE_CACHE_BYTES: usize = 512 << 20;

impl FoldData {
    /// Fits fold `f`'s front end on `train`, and computes the distances `cache` asks for.
    pub(super) fn fit(
        problem: &CvProblem<'_>,
        train: &[usize],
        val: &[usize],
        f: usize,
        cache: Cache,
    ) -> Result<Self> {
        let yt: Vec<usize> = train.iter().map(|&w| problem.y[w]).collect();
        for c in 0..problem.classes {
            if !yt.contains(&c) {
                return Err(Error::data(
                    "cross-validation",
                    format!("fold {f}: class {c} has no training windows"),
                ));
            }
        }
        let xt = problem.x.select(ndarray::Axis(0), train);
        let pre = Preprocessor::fit(xt.view(), problem.matrix_rows, problem.preprocess)?;
        let zt = pre.transform(xt.view());
        let train_rows = row_slices(zt.view(), "cross-validation")?;
        let distances = cache.training.then(|| Distances::of(&train_rows));
        // Each validation window through the front end as the compiled classifier takes it
        // (`Preprocessor::apply` on a copy of its raw features).
        let val_distances = cache.validation.then(|| {
            let mut raw = vec![0.0; problem.x.ncols()];
            let reduced: Vec<Vec<f64>> = val
                .iter()
                .map(|&w| {
                    raw.iter_mut()
                        .zip(problem.x.row(w))
                        .for_each(|(r, &v)| *r = v);
                    let mut out = vec![0.0; zt.ncols()];
                    pre.apply(&mut raw, &mut out);
                    out
                })
                .collect();
            let from: Vec<&[f64]> = reduced.iter().map(Vec::as_slice).collect();
            Distances::between(&from, &train_rows)
        });
        Ok(FoldData {
            val_x: problem.x.select(ndarray::Axis(0), val),
            pre,
            yt,
            zt,
            distances,
            val_distances,
        })
    }
}
