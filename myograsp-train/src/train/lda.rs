//! Fitting an LDA ([`crate::model::lda`]): class means and priors, each class's covariance
//! shrunk toward a scaled identity (Ledoit–Wolf's estimate on the class's standardised
//! windows, as scikit-learn's `shrinkage="auto"`, or a fixed shrinkage), pooled with the
//! priors as weights. Closed form: no grid, no iterations. Cross-validation scores its folds
//! with the compiled classifier that ships.

use std::time::Instant;

use ndarray::{Array2, ArrayView2, Axis};
use rayon::prelude::*;

use super::folds::Folds;
use super::prepared::Prepared;
use crate::error::{Error, Result};
use crate::model::classifier::{BackEnd, Classifier};
use crate::model::lda::{
    LdaModel, EM_PRIOR_WINDOWS, LABELLED_COVARIANCE_WEIGHT, LABELLED_MEAN_WEIGHT,
};
use crate::model::preprocess::{PreprocessConfig, Preprocessor};

/// Class means (classes × d), counts and each class's centred rows of `z`.
fn class_rows(
    z: ArrayView2<'_, f64>,
    y: &[usize],
    classes: usize,
) -> Result<(Array2<f64>, Vec<usize>)> {
    let d = z.ncols();
    let mut means = Array2::zeros((classes, d));
    let mut counts = vec![0usize; classes];
    for (row, &c) in z.rows().into_iter().zip(y) {
        if c >= classes {
            return Err(Error::data("LDA", format!("class {c} of {classes}")));
        }
        counts[c] += 1;
        let mut m = means.row_mut(c);
        m += &row;
    }
    if let Some(c) = counts.iter().position(|&n| n == 0) {
        return Err(Error::data(
            "LDA",
            format!("class {c} has no training windows"),
        ));
    }
    for (mut m, &n) in means.rows_mut().into_iter().zip(&counts) {
        m /= n as f64;
    }
    Ok((means, counts))
}

/// Ledoit–Wolf shrinkage of centred rows `x` (scikit-learn's `ledoit_wolf_shrinkage`).
pub fn ledoit_wolf_shrinkage(x: ArrayView2<'_, f64>) -> f64 {
    let (n, p) = x.dim();
    if p == 1 || n == 0 {
        return 0.0;
    }
    let nf = n as f64;
    let cov = x.t().dot(&x);
    let trace: f64 = (0..p).map(|i| cov[[i, i]]).sum::<f64>() / nf;
    let mu = trace / p as f64;
    // Σᵢⱼ (X²ᵀX²)ᵢⱼ = Σₙ (Σᵢ xₙᵢ²)².
    let beta_: f64 = x
        .rows()
        .into_iter()
        .map(|r| r.iter().map(|v| v * v).sum::<f64>().powi(2))
        .sum();
    let delta_ = cov.iter().map(|v| v * v).sum::<f64>() / (nf * nf);
    let beta = (beta_ / nf - delta_) / (p as f64 * nf);
    let delta = (delta_ - 2.0 * mu * trace + p as f64 * mu * mu) / p as f64;
    let beta = beta.min(delta);
    if beta == 0.0 {
        0.0
    } else {
        beta / delta
    }
}

/// One class's covariance of its centred rows `x` with `shrinkage` (`None`: Ledoit–Wolf's
/// on the standardised rows, rescaled, as scikit-learn's `_cov(X, "auto")`; `Some(s)`:
/// scikit-learn's `shrunk_covariance` of the empirical covariance). Also returns the
/// shrinkage used.
fn class_covariance(x: ArrayView2<'_, f64>, shrinkage: Option<f64>) -> (Array2<f64>, f64) {
    let (n, p) = x.dim();
    let nf = n.max(1) as f64;
    let shrink = |emp: Array2<f64>, s: f64| {
        let mu = (0..p).map(|i| emp[[i, i]]).sum::<f64>() / p as f64;
        let mut out = emp * (1.0 - s);
        for i in 0..p {
            out[[i, i]] += s * mu;
        }
        out
    };
    match shrinkage {
        Some(s) => (shrink(x.t().dot(&x) / nf, s), s),
        None => {
            // StandardScaler: population spread, 1 where a feature is constant.
            let scale: Vec<f64> = (0..p)
                .map(|j| {
                    let sd = (x.column(j).iter().map(|v| v * v).sum::<f64>() / nf).sqrt();
                    if sd < 10.0 * f64::EPSILON {
                        1.0
                    } else {
                        sd
                    }
                })
                .collect();
            let mut xs = x.to_owned();
            for (j, mut col) in xs.columns_mut().into_iter().enumerate() {
                col /= scale[j];
            }
            let s = ledoit_wolf_shrinkage(xs.view());
            let mut cov = shrink(xs.t().dot(&xs) / nf, s);
            for i in 0..p {
                for j in 0..p {
                    cov[[i, j]] *= scale[i] * scale[j];
                }
            }
            (cov, s)
        }
    }
}

/// Fits an LDA on front-end outputs `z` (windows × d) with classes `y`.
pub fn fit_lda(
    z: ArrayView2<'_, f64>,
    y: &[usize],
    classes: usize,
    shrinkage: Option<f64>,
) -> Result<LdaModel> {
    if z.nrows() != y.len() || z.nrows() == 0 {
        return Err(Error::data(
            "LDA",
            format!("{} windows for {} labels", z.nrows(), y.len()),
        ));
    }
    let d = z.ncols();
    let (means, counts) = class_rows(z, y, classes)?;
    let n = y.len() as f64;
    let priors: Vec<f64> = counts.iter().map(|&c| c as f64 / n).collect();
    let mut pooled = Array2::<f64>::zeros((d, d));
    let mut shrinkages = Vec::with_capacity(classes);
    for c in 0..classes {
        let rows: Vec<usize> = (0..y.len()).filter(|&i| y[i] == c).collect();
        let mut xc = z.select(Axis(0), &rows);
        xc -= &means.row(c);
        let (cov, s) = class_covariance(xc.view(), shrinkage);
        pooled.scaled_add(priors[c], &cov);
        shrinkages.push(s);
    }
    // Exactly symmetric, whatever the rounding of the sums.
    for i in 0..d {
        for j in 0..i {
            let m = 0.5 * (pooled[[i, j]] + pooled[[j, i]]);
            pooled[[i, j]] = m;
            pooled[[j, i]] = m;
        }
    }
    let model = LdaModel {
        classes,
        dim: d,
        means: means.iter().copied().collect(),
        covariance: pooled.iter().copied().collect(),
        priors,
        shrinkage: shrinkages,
        em_prior_windows: EM_PRIOR_WINDOWS,
        labelled_mean_weight: LABELLED_MEAN_WEIGHT,
        labelled_covariance_weight: LABELLED_COVARIANCE_WEIGHT,
    };
    model.validate().map_err(|e| {
        Error::data(
            "LDA",
            format!("{e} (a feature constant within every class? try `[classifier] shrinkage`)"),
        )
    })?;
    Ok(model)
}

/// Fits the front end and an LDA on raw feature rows `x` with classes `y`.
pub fn fit_lda_classifier(
    x: ArrayView2<'_, f64>,
    y: &[usize],
    matrix_rows: usize,
    preprocess: &PreprocessConfig,
    classes: usize,
    shrinkage: Option<f64>,
) -> Result<Classifier> {
    let front = Preprocessor::fit(x, matrix_rows, preprocess)?;
    let z = front.transform(x);
    let lda = fit_lda(z.view(), y, classes, shrinkage)?;
    Ok(Classifier {
        preprocess: front,
        back: BackEnd::Lda(lda),
    })
}

/// The front end and an LDA fitted on the windows `rows` of `prep`.
pub fn fit_lda_on_rows(
    prep: &Prepared,
    rows: &[usize],
    preprocess: &PreprocessConfig,
    classes: usize,
    shrinkage: Option<f64>,
) -> Result<Classifier> {
    let y: Vec<usize> = rows.iter().map(|&w| prep.y[w]).collect();
    fit_lda_classifier(
        prep.table.values.select(Axis(0), rows).view(),
        &y,
        prep.matrix_rows,
        preprocess,
        classes,
        shrinkage,
    )
}

/// Held-out predictions of an LDA cross-validated on `folds`: every window predicted by a
/// front end and LDA fitted without its fold. Returns the predictions (window order), each
/// fold's window accuracy and the wall time.
pub fn cross_validate_lda(
    prep: &Prepared,
    folds: &Folds,
    preprocess: &PreprocessConfig,
    classes: usize,
    shrinkage: Option<f64>,
) -> Result<(Vec<usize>, Vec<f64>, f64)> {
    let t0 = Instant::now();
    let x = prep.table.values.view();
    let per_fold: Vec<(Vec<usize>, Vec<usize>)> = (0..folds.k())
        .into_par_iter()
        .map(|f| {
            let (train, val) = folds.split(f);
            let clf =
                fit_lda_on_rows(prep, &train, preprocess, classes, shrinkage).map_err(|e| {
                    Error::data(format!("cross-validation fold {}", f + 1), e.to_string())
                })?;
            let pred = clf.compile().predict_rows(x.select(Axis(0), &val).view());
            Ok((val, pred))
        })
        .collect::<Result<_>>()?;
    let mut predictions = vec![0; prep.y.len()];
    let mut fold_accuracy = Vec::with_capacity(per_fold.len());
    for (val, pred) in per_fold {
        let right = val
            .iter()
            .zip(&pred)
            .filter(|(&w, &p)| prep.y[w] == p)
            .count();
        fold_accuracy.push(right as f64 / val.len().max(1) as f64);
        for (&w, p) in val.iter().zip(pred) {
            predictions[w] = p;
        }
    }
    Ok((predictions, fold_accuracy, t0.elapsed().as_secs_f64()))
}

/// A labelled LDA refit (after Vidovic et al. 2016): the stored front end kept, each class
/// mean the mix (1 − λ) μ_stored + λ μ_session of the classes the session labels (λ the
/// model's `labelled_mean_weight`; a class it does not label keeps its mean), the
/// covariance (1 − β) Σ_stored + β Σ_session (β its `labelled_covariance_weight`, the
/// session's pooled as in training; kept when a labelled class has a single window). The
/// session's few repetitions describe today's means well and its covariance less so.
pub fn adapt_lda(
    stored: &Classifier,
    x: ArrayView2<'_, f64>,
    y: &[usize],
    shrinkage: Option<f64>,
) -> Result<Classifier> {
    let BackEnd::Lda(old) = &stored.back else {
        return Err(Error::data(
            "labelled adaptation",
            "the model is not an LDA",
        ));
    };
    let z = stored.preprocess.transform(x);
    let (k, d) = (old.classes, old.dim);
    let mut model = old.clone();
    let (lambda, beta) = (old.labelled_mean_weight, old.labelled_covariance_weight);
    let labelled: Vec<usize> = (0..k).filter(|c| y.contains(c)).collect();
    // The session's classes, renumbered so every one has windows.
    let local: Vec<usize> = y
        .iter()
        .map(|c| labelled.iter().position(|l| l == c).unwrap_or(0))
        .collect();
    let (means, counts) = class_rows(z.view(), &local, labelled.len())?;
    for (i, &c) in labelled.iter().enumerate() {
        for j in 0..d {
            let m = &mut model.means[c * d + j];
            *m = (1.0 - lambda) * *m + lambda * means[[i, j]];
        }
    }
    if labelled.len() >= 2 && counts.iter().all(|&n| n >= 2) {
        let session = fit_lda(z.view(), &local, labelled.len(), shrinkage)?;
        for (m, s) in model.covariance.iter_mut().zip(&session.covariance) {
            *m = (1.0 - beta) * *m + beta * s;
        }
    }
    model.validate()?;
    Ok(Classifier {
        preprocess: stored.preprocess.clone(),
        back: BackEnd::Lda(model),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ledoit_wolf_of_white_noise_shrinks_toward_identity_and_of_few_rows_more() {
        let mut rng = myograsp_core::rng::Rng::new(7);
        let noise = |n: usize, rng: &mut myograsp_core::rng::Rng| {
            let mut x = Array2::from_shape_fn((n, 4), |_| rng.normal());
            let m = x.mean_axis(Axis(0)).unwrap();
            x -= &m;
            x
        };
        let many = ledoit_wolf_shrinkage(noise(5000, &mut rng).view());
        let few = ledoit_wolf_shrinkage(noise(8, &mut rng).view());
        assert!((0.0..=1.0).contains(&many) && (0.0..=1.0).contains(&few));
        assert!(few > many, "{few} vs {many}");
    }

    #[test]
    fn a_class_without_windows_is_an_error_naming_it() {
        let z = Array2::from_shape_fn((6, 2), |(i, j)| (i * 2 + j) as f64);
        let e = fit_lda(z.view(), &[0, 0, 0, 2, 2, 2], 3, None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("class 1"), "{e}");
    }
}
