//! Fitting a classifier: the one-vs-one SVM (each pair solved by [`super::smo`]), the front
//! end before it, and the pair sigmoids of its confidence.

use ndarray::ArrayView2;
use rayon::prelude::*;

use super::folds::Folds;
use super::prepared::Prepared;
use super::smo::{self, DenseKernel, SmoParams};
use crate::error::{Error, Result};
use crate::model::classifier::{BackEnd, Classifier};
use crate::model::preprocess::{PreprocessConfig, Preprocessor};
use crate::model::probability::PairSigmoids;
use crate::model::report::GridPoint;
use crate::model::svm::{class_pairs, FitParams, PairMachine, SvmModel};

/// One solved class pair before its support vectors are pooled: (pos, neg, training rows
/// of the support vectors, their yα, ρ).
pub type SolvedPair = (usize, usize, Vec<usize>, Vec<f64>, f64);

/// The rows of `x` as slices (`context` names the caller if `x` is not in standard layout).
pub fn row_slices<'a>(x: ArrayView2<'a, f64>, context: &str) -> Result<Vec<&'a [f64]>> {
    let all = x
        .to_slice()
        .ok_or_else(|| Error::data(context, "rows not contiguous"))?;
    Ok(all.chunks_exact(x.ncols().max(1)).collect())
}

/// Pools solved class pairs into one model over the rows `rows` their indices refer to: a
/// window is one class, so it may serve several pairs but is stored once. Also returns the
/// row each pooled support vector came from.
pub fn pool(
    solved: Vec<SolvedPair>,
    rows: &[&[f64]],
    classes: usize,
    c: f64,
    gamma: f64,
) -> (SvmModel, Vec<usize>) {
    let dim = rows.first().map_or(0, |r| r.len());
    let mut global = vec![u32::MAX; rows.len()];
    let mut support_vectors = Vec::new();
    let mut count = 0u32;
    let mut sv_rows = Vec::new();
    let mut machines = Vec::with_capacity(solved.len());
    for (a, b, sv, coef, rho) in solved {
        let mut ids = Vec::with_capacity(sv.len());
        for i in sv {
            if global[i] == u32::MAX {
                global[i] = count;
                count += 1;
                sv_rows.push(i);
                support_vectors.extend_from_slice(rows[i]);
            }
            ids.push(global[i]);
        }
        machines.push(PairMachine {
            pos: a,
            neg: b,
            sv: ids,
            coef,
            rho,
        });
    }
    (
        SvmModel {
            gamma,
            c,
            classes,
            dim,
            support_vectors,
            machines,
        },
        sv_rows,
    )
}

/// The binary problem of classes `a` (+1) and `b` (−1): positions in `y` and their signs.
pub fn pair_problem(y: &[usize], a: usize, b: usize) -> (Vec<usize>, Vec<f64>) {
    let idx: Vec<usize> = (0..y.len()).filter(|&i| y[i] == a || y[i] == b).collect();
    let sign = idx
        .iter()
        .map(|&i| if y[i] == a { 1.0 } else { -1.0 })
        .collect();
    (idx, sign)
}

/// The support vectors of a solution over `idx`: (position in `y`, yα) where α > 0.
pub fn support_of(alpha: &[f64], idx: &[usize], sign: &[f64]) -> Vec<(usize, f64)> {
    alpha
        .iter()
        .enumerate()
        .filter(|(_, &a)| a > 0.0)
        .map(|(s, &a)| (idx[s], a * sign[s]))
        .collect()
}

/// Iteration cap of one binary fit: generous, so it only stops pathological cases.
pub fn max_iter(n: usize) -> usize {
    (100 * n).max(10_000_000)
}

/// Fits an SVM on all class pairs of `x` (windows × dim) with labels `y` in 0..classes.
pub fn fit_svm(
    x: ArrayView2<'_, f64>,
    y: &[usize],
    classes: usize,
    p: FitParams,
) -> Result<SvmModel> {
    fit_svm_with_rows(x, y, classes, p).map(|(m, _)| m)
}

/// As [`fit_svm`], also returning the row of `x` each pooled support vector came from.
pub fn fit_svm_with_rows(
    x: ArrayView2<'_, f64>,
    y: &[usize],
    classes: usize,
    p: FitParams,
) -> Result<(SvmModel, Vec<usize>)> {
    let n = x.nrows();
    if n != y.len() {
        return Err(Error::data(
            "SVM fit",
            format!("{n} windows but {} labels", y.len()),
        ));
    }
    for c in 0..classes {
        if !y.contains(&c) {
            return Err(Error::data(
                "SVM fit",
                format!("class {c} has no training windows"),
            ));
        }
    }
    let rows = row_slices(x, "SVM fit")?;
    let pairs = class_pairs(classes);
    let solved: Vec<SolvedPair> = pairs
        .par_iter()
        .map(|&(a, b)| {
            let (idx, sign) = pair_problem(y, a, b);
            let pair_rows: Vec<&[f64]> = idx.iter().map(|&s| rows[s]).collect();
            let k = DenseKernel::rbf(&pair_rows, p.gamma);
            let sol = smo::solve(
                &k,
                &sign,
                SmoParams {
                    c: p.c,
                    eps: p.eps,
                    max_iter: max_iter(idx.len()),
                    shrinking: true,
                    newton: true,
                },
                None,
            );
            let (sv, coef): (Vec<usize>, Vec<f64>) =
                support_of(&sol.alpha, &idx, &sign).into_iter().unzip();
            (a, b, sv, coef, sol.rho)
        })
        .collect();
    Ok(pool(solved, &rows, classes, p.c, p.gamma))
}

/// Fits scaler, reduction and SVM at `point` on the windows in `rows` (all when `None`).
pub fn fit_classifier(
    prep: &Prepared,
    pre_cfg: &PreprocessConfig,
    rows: Option<&[usize]>,
    classes: usize,
    point: &GridPoint,
    eps: f64,
) -> Result<Classifier> {
    let all: Vec<usize>;
    let rows = match rows {
        Some(r) => r,
        None => {
            all = (0..prep.y.len()).collect();
            &all
        }
    };
    let x = prep.table.values.select(ndarray::Axis(0), rows);
    let y: Vec<usize> = rows.iter().map(|&w| prep.y[w]).collect();
    let spec = FitSpec {
        matrix_rows: prep.matrix_rows,
        preprocess: pre_cfg,
        classes,
        svm: FitParams {
            c: point.c,
            gamma: point.gamma,
            eps,
        },
    };
    fit_on(x.view(), &y, &spec).map(|(c, _)| c)
}

/// How to fit a classifier: the front end's settings, the class count and the SVM point.
#[derive(Clone, Copy, Debug)]
pub struct FitSpec<'a> {
    /// Rows of the feature matrix (wavelets) for `wavelet` PCA; 1 otherwise.
    pub matrix_rows: usize,
    /// Scaling and reduction settings.
    pub preprocess: &'a PreprocessConfig,
    /// Number of classes.
    pub classes: usize,
    /// C, γ and the solver tolerance.
    pub svm: FitParams,
}

/// Fits scaler, reduction and SVM on raw feature rows `x` with classes `y`; also returns
/// the rows of `x` that became support vectors.
pub fn fit_on(
    x: ndarray::ArrayView2<'_, f64>,
    y: &[usize],
    spec: &FitSpec<'_>,
) -> Result<(Classifier, Vec<usize>)> {
    let preprocess = Preprocessor::fit(x, spec.matrix_rows, spec.preprocess)?;
    let z = preprocess.transform(x);
    let (svm, sv_rows) = fit_svm_with_rows(z.view(), y, spec.classes, spec.svm)?;
    Ok((
        Classifier {
            preprocess,
            back: BackEnd::Svm {
                svm,
                probability: None,
            },
        },
        sv_rows,
    ))
}

/// Folds for fitting the pair sigmoids: 5, grouped by trial where every class has 5 trials
/// or more, else by window.
const SIGMOID_FOLDS: usize = 5;

/// Platt sigmoids for a classifier fitted as `spec` on `x`, `y`: every window's decision
/// values come from a model that did not see its trial (`group`; its window, where a class
/// has too few trials for grouped folds), as libsvm does with its internal cross-validation.
pub fn fit_sigmoids(
    x: ndarray::ArrayView2<'_, f64>,
    y: &[usize],
    group: &[usize],
    spec: &FitSpec<'_>,
    seed: u64,
) -> Result<PairSigmoids> {
    let classes = spec.classes;
    let trials_per_class = (0..classes)
        .map(|k| {
            let mut g: Vec<usize> = (0..y.len())
                .filter(|&w| y[w] == k)
                .map(|w| group[w])
                .collect();
            g.sort_unstable();
            g.dedup();
            g.len()
        })
        .min()
        .unwrap_or(0);
    let by_window: Vec<usize> = (0..y.len()).collect();
    let groups = if trials_per_class >= SIGMOID_FOLDS {
        group
    } else {
        &by_window
    };
    let folds = Folds::grouped_stratified(groups, y, SIGMOID_FOLDS, seed)?;
    let pairs = class_pairs(classes);
    let mut values = PairValues::new(pairs.len());
    for f in 0..folds.k() {
        let (train, val) = folds.split(f);
        if val.is_empty() {
            continue;
        }
        let xt = x.select(ndarray::Axis(0), &train);
        let yt: Vec<usize> = train.iter().map(|&w| y[w]).collect();
        let (clf, _) = fit_on(xt.view(), &yt, spec)?;
        let mut clf = clf.compile();
        let mut buf = vec![0.0; x.ncols()];
        for &w in &val {
            buf.iter_mut().zip(x.row(w)).for_each(|(b, v)| *b = *v);
            clf.predict(&mut buf);
            values.add(clf.pairs(), y[w], clf.values());
        }
    }
    Ok(values.fit())
}

/// Platt sigmoids from every window's held-out pair decision values (`decisions[w]`, in the
/// order of `pairs`), as [`fit_sigmoids`] computes them from its own folds: an evaluation's
/// out-of-fold decisions serve as well and cost no further fits. `None` if a window lacks
/// its values.
pub fn sigmoids_from_decisions(
    y: &[usize],
    decisions: &[Vec<f64>],
    pairs: &[(usize, usize)],
) -> Option<PairSigmoids> {
    if decisions.len() != y.len() || decisions.iter().any(|d| d.len() != pairs.len()) {
        return None;
    }
    let mut values = PairValues::new(pairs.len());
    for (&yw, dw) in y.iter().zip(decisions) {
        values.add(pairs, yw, dw);
    }
    Some(values.fit())
}

/// Each class pair's held-out decision values and whether each came from the pair's
/// positive class: what its Platt sigmoid is fitted on.
struct PairValues {
    dec: Vec<Vec<f64>>,
    pos: Vec<Vec<bool>>,
}

impl PairValues {
    fn new(pairs: usize) -> Self {
        PairValues {
            dec: vec![Vec::new(); pairs],
            pos: vec![Vec::new(); pairs],
        }
    }

    /// A window of class `class` with decision values `decisions` (in the order of `pairs`):
    /// kept for the pairs it belongs to.
    fn add(&mut self, pairs: &[(usize, usize)], class: usize, decisions: &[f64]) {
        for (m, (&(a, b), &d)) in pairs.iter().zip(decisions).enumerate() {
            if class == a || class == b {
                self.dec[m].push(d);
                self.pos[m].push(class == a);
            }
        }
    }

    fn fit(self) -> PairSigmoids {
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for (d, p) in self.dec.iter().zip(&self.pos) {
            let (pa, pb) = fit_sigmoid(d, p);
            a.push(pa);
            b.push(pb);
        }
        PairSigmoids { a, b }
    }
}

/// Fits one Platt sigmoid to decision values `dec` with labels `pos` (true = the positive
/// class), as libsvm's `sigmoid_train`. Returns (A, B).
pub fn fit_sigmoid(dec: &[f64], pos: &[bool]) -> (f64, f64) {
    let prior1 = pos.iter().filter(|&&p| p).count() as f64;
    let prior0 = pos.len() as f64 - prior1;
    let (max_iter, min_step, sigma, eps) = (100, 1e-10, 1e-12, 1e-5);
    let hi = (prior1 + 1.0) / (prior1 + 2.0);
    let lo = 1.0 / (prior0 + 2.0);
    let t: Vec<f64> = pos.iter().map(|&p| if p { hi } else { lo }).collect();
    let objective = |a: f64, b: f64| -> f64 {
        dec.iter()
            .zip(&t)
            .map(|(&f, &ti)| {
                let x = f * a + b;
                if x >= 0.0 {
                    ti * x + (-x).exp().ln_1p()
                } else {
                    (ti - 1.0) * x + x.exp().ln_1p()
                }
            })
            .sum()
    };
    let (mut a, mut b) = (0.0, ((prior0 + 1.0) / (prior1 + 1.0)).ln());
    let mut fval = objective(a, b);
    for _ in 0..max_iter {
        let (mut h11, mut h22, mut h21, mut g1, mut g2) = (sigma, sigma, 0.0, 0.0, 0.0);
        for (&f, &ti) in dec.iter().zip(&t) {
            let x = f * a + b;
            let (p, q) = if x >= 0.0 {
                ((-x).exp() / (1.0 + (-x).exp()), 1.0 / (1.0 + (-x).exp()))
            } else {
                (1.0 / (1.0 + x.exp()), x.exp() / (1.0 + x.exp()))
            };
            let d2 = p * q;
            h11 += f * f * d2;
            h22 += d2;
            h21 += f * d2;
            let d1 = ti - p;
            g1 += f * d1;
            g2 += d1;
        }
        if g1.abs() < eps && g2.abs() < eps {
            break;
        }
        let det = h11 * h22 - h21 * h21;
        let da = -(h22 * g1 - h21 * g2) / det;
        let db = -(-h21 * g1 + h11 * g2) / det;
        let gd = g1 * da + g2 * db;
        let mut step = 1.0;
        while step >= min_step {
            let (na, nb) = (a + step * da, b + step * db);
            let nf = objective(na, nb);
            if nf < fval + 1e-4 * step * gd {
                (a, b, fval) = (na, nb, nf);
                break;
            }
            step /= 2.0;
        }
        if step < min_step {
            break;
        }
    }
    (a, b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::isa::Isa;
    use crate::rng::Rng;

    /// Three Gaussian-ish clusters in 6 dimensions.
    fn problem(rng: &mut Rng) -> (ndarray::Array2<f64>, Vec<usize>) {
        let (n, dim) = (150, 6);
        let y: Vec<usize> = (0..n).map(|i| i % 3).collect();
        let x = ndarray::Array2::from_shape_fn((n, dim), |(i, j)| {
            (if j == y[i] { 1.5 } else { 0.0 }) + rng.normal()
        });
        (x, y)
    }

    #[test]
    fn fast_prediction_agrees_with_the_direct_formula() {
        let mut rng = Rng::new(7);
        let (x, y) = problem(&mut rng);
        let p = FitParams {
            c: 4.0,
            gamma: 0.3,
            eps: 1e-3,
        };
        let model = fit_svm(x.view(), &y, 3, p).unwrap();
        let mut checked = 0;
        for _ in 0..500 {
            let q: Vec<f64> = (0..6).map(|_| 2.0 * rng.normal()).collect();
            let d = model.decision_values(&q);
            // f32 distances move a decision value by far less than this.
            if d.iter().all(|v| v.abs() > 1e-6) {
                for isa in Isa::available() {
                    let mut compiled = model.compile_for(isa);
                    let class = compiled.predict(&q);
                    assert_eq!(class, model.vote(&d), "{isa:?}, {q:?}");
                    for (fast, direct) in compiled.decisions().iter().zip(&d) {
                        assert!((fast - direct).abs() < 1e-6, "{isa:?}: {fast} vs {direct}");
                    }
                    // From distances computed apart: the same class and decisions to the bit.
                    let decisions = compiled.decisions().to_vec();
                    let svs = crate::model::rbf::Blocked::new(&model.support_vectors, 6);
                    let mut dist = vec![0f32; model.support_count()];
                    crate::model::rbf::distance_row_with(compiled.isa(), &q, &svs, &mut dist);
                    assert_eq!(compiled.predict_from_distances(|s| dist[s]), class);
                    assert_eq!(
                        compiled
                            .decisions()
                            .iter()
                            .map(|v| v.to_bits())
                            .collect::<Vec<_>>(),
                        decisions.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                        "{isa:?}"
                    );
                }
                checked += 1;
            }
        }
        assert!(checked > 490, "only {checked} queries had clear margins");
    }

    #[test]
    fn inputs_predicted_in_groups_get_what_each_gets_alone() {
        let mut rng = Rng::new(5);
        let (x, y) = problem(&mut rng);
        let p = FitParams {
            c: 2.0,
            gamma: 0.2,
            eps: 1e-3,
        };
        let model = fit_svm(x.view(), &y, 3, p).unwrap();
        // Two full groups and a part of one.
        let count = 2 * crate::model::rbf::ROWS_AT_ONCE + 5;
        let xs: Vec<f64> = (0..count * 6).map(|_| 2.0 * rng.normal()).collect();
        for isa in Isa::available() {
            let mut alone = model.compile_for(isa);
            let want: Vec<(usize, Vec<u64>)> = xs
                .chunks_exact(6)
                .map(|q| {
                    let class = alone.predict(q);
                    (
                        class,
                        alone.decisions().iter().map(|v| v.to_bits()).collect(),
                    )
                })
                .collect();
            let mut grouped = model.compile_for(isa);
            let mut got = Vec::new();
            grouped.predict_each(&xs, |i, class, d| {
                got.push((i, class, d.iter().map(|v| v.to_bits()).collect::<Vec<_>>()))
            });
            assert_eq!(got.len(), count, "{isa:?}: one call per input");
            for (i, (at, class, d)) in got.into_iter().enumerate() {
                assert_eq!(at, i, "{isa:?}: in order");
                assert_eq!((class, d), want[i].clone(), "{isa:?}: input {i}");
            }
        }
    }

    #[test]
    fn a_sigmoid_fits_separable_and_noisy_values() {
        // Decision values whose sign agrees with the label 80 % of the time.
        let dec: Vec<f64> = (0..200).map(|i| (i as f64 - 100.0) / 50.0).collect();
        let pos: Vec<bool> = (0..200)
            .map(|i| if i % 5 == 0 { i < 100 } else { i >= 100 })
            .collect();
        let (a, b) = fit_sigmoid(&dec, &pos);
        assert!(
            a < 0.0,
            "a positive decision means the positive class: A = {a}"
        );
        assert!(b.abs() < 0.3, "balanced classes: B = {b}");
        let s = PairSigmoids {
            a: vec![a],
            b: vec![b],
        };
        let far = s.pair_probability(0, 2.0);
        assert!(far > 0.8 && far < 0.999, "{far}");
        assert!((s.pair_probability(0, 0.0) - 0.5).abs() < 0.08);
    }
}
