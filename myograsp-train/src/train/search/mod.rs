//! Grid search and cross-validation of the whole front end + SVM.
//!
//! A search is a list of [`GammaRow`]s: a γ and the values of C tried at it (a full grid
//! has every C in every row; the coarse-to-fine search's second stage has a few C per row).
//! For each fold the scaler and PCA are fitted on that fold's training windows only. The
//! expensive parts are shared: squared distances are computed once per fold; for each γ the
//! training kernel of each class pair is computed once, then every C is solved on it in
//! ascending order, each warm-started from the previous solution. Class pairs run in
//! parallel on all cores. Each (C, γ) of a fold is then pooled and compiled into the
//! classifier a trained model ships ([`crate::model::CompiledClassifier`]), which decides
//! the fold's validation windows: the search's figures come from the shipped prediction.

use std::path::Path;
use std::time::Instant;

use rayon::prelude::*;

use super::checkpoint::{Checkpoint, Unit};
use super::fit::{max_iter, pair_problem, pool, row_slices, support_of, SolvedPair};
use super::folds::Folds;
use super::grid::select_best;
use super::smo::{self, DenseKernel, Distances, SmoParams};
use crate::error::{Error, Result};
use crate::model::classifier::{BackEnd, Classifier};
use crate::model::report::GridPoint;
use crate::model::svm::class_pairs;

mod fold_data;
mod problem;

use fold_data::{Cache, FoldData, DISTANCE_CACHE_BYTES};
pub use problem::*;

/// Cross-validates every (C, γ) of the full grid `log2_c` × `log2_gamma` over `folds`, each
/// SMO run to the tolerance: [`cross_validate_rows`] of [`full_grid`].
#[allow(clippy::too_many_arguments)]
pub fn cross_validate(
    problem: &CvProblem<'_>,
    folds: &Folds,
    log2_c: &[f64],
    log2_gamma: &[f64],
    eps: f64,
    checkpoint: Option<&Path>,
    progress: &mut dyn FnMut(usize, usize, Option<&GridPoint>),
) -> Result<CvOutcome> {
    cross_validate_rows(
        problem,
        folds,
        &full_grid(log2_c, log2_gamma),
        eps,
        SearchBudget::default(),
        checkpoint,
        progress,
    )
}

/// Cross-validates every point of `rows` over `folds`; `progress(done, total, best)` is
/// called after each (fold, γ) with the number of (point, fold) units done. With a
/// `checkpoint` file, every (fold, γ) unit is saved to it as it completes, and the units it
/// already holds for this search are taken from it instead of computed.
pub fn cross_validate_rows(
    problem: &CvProblem<'_>,
    folds: &Folds,
    rows: &[GammaRow],
    eps: f64,
    budget: SearchBudget,
    checkpoint: Option<&Path>,
    progress: &mut dyn FnMut(usize, usize, Option<&GridPoint>),
) -> Result<CvOutcome> {
    cross_validate_prepared(
        problem,
        folds,
        &mut PreparedFolds::default(),
        rows,
        eps,
        budget,
        checkpoint,
        progress,
    )
}

/// Each fold's front end, fitted on its training windows, with the transformed windows and
/// (memory permitting) their distances: what every search over the same problem and folds
/// shares, so the stages of the coarse-to-fine search fit it once.
#[derive(Default)]
pub struct PreparedFolds {
    /// The folds' assignment they were fitted for (a different one starts afresh).
    assignment: Vec<usize>,
    folds: Vec<Option<FoldData>>,
}

/// [`cross_validate_rows`] with the folds' front ends taken from `prepared`, and those it
/// lacks fitted into it. `prepared` must only ever be used with one `problem`.
#[allow(clippy::too_many_arguments)]
pub fn cross_validate_prepared(
    problem: &CvProblem<'_>,
    folds: &Folds,
    prepared: &mut PreparedFolds,
    rows: &[GammaRow],
    eps: f64,
    budget: SearchBudget,
    checkpoint: Option<&Path>,
    progress: &mut dyn FnMut(usize, usize, Option<&GridPoint>),
) -> Result<CvOutcome> {
    let t0 = Instant::now();
    // Each row's C ascending: the order of the warm starts and of the results.
    let rows: Vec<GammaRow> = rows
        .iter()
        .map(|r| {
            let mut c = r.log2_c.clone();
            c.sort_by(f64::total_cmp);
            GammaRow {
                log2_gamma: r.log2_gamma,
                log2_c: c,
            }
        })
        .collect();
    if rows.is_empty()
        || rows.iter().any(|r| {
            r.log2_c.is_empty()
                || !r.log2_gamma.is_finite()
                || r.log2_c.iter().any(|c| !c.is_finite())
        })
    {
        return Err(Error::config(
            "grid",
            "a search needs at least one γ, each with at least one C, all finite",
        ));
    }
    let mut saved = match checkpoint {
        Some(p) => Some(Checkpoint::open(
            p,
            search_fingerprint(problem, folds, &rows, eps, budget),
        )?),
        None => None,
    };
    let earlier_seconds = saved.as_ref().map_or(0.0, |c| c.seconds());
    let n = problem.x.nrows();
    if problem.y.len() != n {
        return Err(Error::data(
            "cross-validation",
            "one label per window needed",
        ));
    }
    let k = folds.k();
    // Point p of row r, C index ci: offset[r] + ci.
    let mut offset = Vec::with_capacity(rows.len());
    let mut n_points = 0;
    for r in &rows {
        offset.push(n_points);
        n_points += r.log2_c.len();
    }
    let mut correct = vec![vec![0usize; k]; n_points];
    let mut fold_sizes = vec![0usize; k];
    let mut predictions = vec![vec![0u8; n]; n_points];
    // A one-point run (an evaluation) also keeps every window's pair decision values.
    let single = n_points == 1;
    let mut decisions: Option<Vec<Vec<f64>>> = single.then(|| vec![Vec::new(); n]);
    let (mut unconverged, mut budget_stops) = (0usize, 0usize);
    let total_units = n_points * k;
    let mut done = 0usize;
    let pairs = class_pairs(problem.classes);
    let splits: Vec<(Vec<usize>, Vec<usize>)> = (0..k).map(|f| folds.split(f)).collect();
    // Units (fold, γ row) still to compute, and how many of each fold's.
    let mut pending: Vec<(usize, usize)> = Vec::new();
    let mut left = vec![0usize; k];
    for f in 0..k {
        let (train, val) = &splits[f];
        fold_sizes[f] = val.len();
        if train.is_empty() || val.is_empty() {
            return Err(Error::data(
                "cross-validation",
                format!("fold {f} is empty"),
            ));
        }
        // Units saved by an earlier run: restored, not computed.
        for (gi, row) in rows.iter().enumerate() {
            let Some(u) = saved.as_ref().and_then(|c| c.unit(f, gi)) else {
                pending.push((f, gi));
                left[f] += 1;
                continue;
            };
            let nc = row.log2_c.len();
            if u.correct.len() != nc
                || u.predictions.len() != nc
                || u.predictions.iter().any(|p| p.len() != val.len())
            {
                return Err(Error::data(
                    checkpoint.map_or(String::new(), |p| p.display().to_string()),
                    format!("checkpoint unit (fold {f}, γ {gi}) has the wrong shape"),
                ));
            }
            for ci in 0..nc {
                let p = offset[gi] + ci;
                correct[p][f] = u.correct[ci];
                for (vi, &w) in val.iter().enumerate() {
                    predictions[p][w] = u.predictions[ci][vi];
                }
            }
            if let Some(all) = decisions.as_mut() {
                match &u.decisions {
                    Some(d) if d.len() == val.len() => {
                        for (vi, &w) in val.iter().enumerate() {
                            all[w] = d[vi].clone();
                        }
                    }
                    // Saved without them: the outcome has none, and training fits the
                    // sigmoids by their own cross-validation.
                    _ => decisions = None,
                }
            }
            unconverged += u.unconverged;
            budget_stops += u.budget_stops;
            done += nc;
            progress(
                done,
                total_units,
                best_so_far(&correct, &fold_sizes, &left, &rows).as_ref(),
            );
        }
    }
    // Each fold with pending units and not yet prepared: its front end fitted on its training
    // windows, and its distances if every fold's fit.
    if prepared.assignment != folds.assignment() || prepared.folds.len() != k {
        prepared.assignment = folds.assignment().to_vec();
        prepared.folds = (0..k).map(|_| None).collect();
    }
    // Bytes of each kind of cached distance over all folds: (training, validation).
    let (training_bytes, validation_bytes) =
        splits.iter().fold((0usize, 0usize), |(a, b), (t, v)| {
            (
                a.saturating_add(Distances::bytes(t.len(), t.len())),
                b.saturating_add(Distances::bytes(v.len(), t.len())),
            )
        });
    let cache = Cache {
        training: training_bytes <= DISTANCE_CACHE_BYTES,
        // Worth it only when several models score the same validation windows.
        validation: n_points > 1 && validation_bytes <= DISTANCE_CACHE_BYTES,
    };
    let fitted: Vec<(usize, FoldData)> = (0..k)
        .into_par_iter()
        .filter(|&f| left[f] > 0 && prepared.folds[f].is_none())
        .map(|f| {
            let (train, val) = &splits[f];
            Ok((f, FoldData::fit(problem, train, val, f, cache)?))
        })
        .collect::<Result<Vec<_>>>()?;
    for (f, d) in fitted {
        prepared.folds[f] = Some(d);
    }
    let prepared = &prepared.folds;
    let fold_rows: Vec<Option<Vec<&[f64]>>> = prepared
        .iter()
        .map(|p| {
            p.as_ref()
                .map(|d| row_slices(d.zt.view(), "cross-validation"))
                .transpose()
        })
        .collect::<Result<Vec<_>>>()?;
    // Every pending unit runs side by side (each one's class pairs in parallel too, so the
    // cores stay busy while the last, largest solves finish); this thread records each unit
    // as it completes, in whatever order, into its own slots.
    let solve_unit = |(f, gi): (usize, usize)| {
        // A unit is pending only in a fold that has pending units, which were prepared.
        let fd = prepared[f]
            .as_ref()
            .expect("a pending unit's fold is prepared");
        let z_rows: &[&[f64]] = fold_rows[f].as_deref().expect("prepared with its rows");
        let (yt, pre) = (&fd.yt, &fd.pre);
        let val = &splits[f].1;
        let row = &rows[gi];
        let nc = row.log2_c.len();
        let gamma = row.log2_gamma.exp2();
        // For each pair: its solution at each C (ascending, each warm-started from the
        // previous), over the fold's training rows.
        let solved: Vec<(Vec<SolvedPair>, usize, usize)> = pairs
            .par_iter()
            .map(|&(a, b)| {
                let (idx, sign): (Vec<usize>, Vec<f64>) = {
                    let (idx, sign) = pair_problem(yt, a, b);
                    idx.into_iter()
                        .zip(sign)
                        .filter(|&(i, _)| budget.trains_on(i))
                        .unzip()
                };
                let m = idx.len();
                let kern = match &fd.distances {
                    Some(d) => DenseKernel::rbf_from_distances(d, &idx, gamma),
                    None => {
                        let pair_rows: Vec<&[f64]> = idx.iter().map(|&s| z_rows[s]).collect();
                        DenseKernel::rbf(&pair_rows, gamma)
                    }
                };
                let cap = budget
                    .iterations_per_sample
                    .map_or(max_iter(m), |b| b.saturating_mul(m).clamp(1, max_iter(m)));
                let mut prev: Option<smo::SmoSolution> = None;
                let mut per_c = Vec::with_capacity(nc);
                let (mut stuck, mut stopped) = (0, 0);
                for &lc in &row.log2_c {
                    let params = SmoParams {
                        c: lc.exp2(),
                        eps,
                        max_iter: cap,
                        shrinking: true,
                        newton: true,
                    };
                    let sol = match &prev {
                        Some(p) => smo::solve_from(&kern, &sign, params, p),
                        None => smo::solve(&kern, &sign, params, None),
                    };
                    if !sol.converged {
                        if cap < max_iter(m) {
                            stopped += 1;
                        } else {
                            stuck += 1;
                        }
                    }
                    let (sv, coef): (Vec<usize>, Vec<f64>) =
                        support_of(&sol.alpha, &idx, &sign).into_iter().unzip();
                    per_c.push((a, b, sv, coef, sol.rho));
                    prev = Some(sol);
                }
                kern.recycle();
                (per_c, stuck, stopped)
            })
            .collect();
        let unit_unconverged = solved.iter().map(|s| s.1).sum::<usize>();
        let unit_stopped = solved.iter().map(|s| s.2).sum::<usize>();
        // Each C's model, pooled and compiled as a trained model is, decides the fold's
        // validation windows from their raw features: the figures come from the
        // prediction code that ships.
        let mut by_c: Vec<Vec<SolvedPair>> = vec![Vec::with_capacity(pairs.len()); nc];
        for (per_c, _, _) in solved {
            for (ci, s) in per_c.into_iter().enumerate() {
                by_c[ci].push(s);
            }
        }
        let decided: Vec<Decided> = by_c
            .into_par_iter()
            .enumerate()
            .map(|(ci, s)| {
                let (svm, sv_rows) = pool(s, z_rows, problem.classes, row.log2_c[ci].exp2(), gamma);
                let mut clf = Classifier {
                    preprocess: pre.clone(),
                    back: BackEnd::Svm {
                        svm,
                        probability: None,
                    },
                }
                .compile();
                let mut decisions = single.then(|| Vec::with_capacity(val.len()));
                let mut keep = |class: usize, d: &[f64]| {
                    if let Some(all) = decisions.as_mut() {
                        all.push(d.to_vec());
                    }
                    class as u8
                };
                let classes: Vec<u8> = match &fd.val_distances {
                    Some(d) if d.isa() == clf.isa() => (0..val.len())
                        .map(|vi| {
                            let d = d.row(vi);
                            let svm = clf.svm().expect("the classifier was compiled from an SVM");
                            let class = svm.predict_from_distances(|s| d[sv_rows[s]]);
                            keep(class, svm.decisions())
                        })
                        .collect(),
                    _ => {
                        let mut classes = Vec::with_capacity(val.len());
                        clf.predict_each(fd.val_x.view(), |_, class, d| {
                            classes.push(keep(class, d))
                        });
                        classes
                    }
                };
                (classes, decisions)
            })
            .collect();
        (f, gi, decided, unit_unconverged, unit_stopped)
    };
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::scope(|scope| -> Result<()> {
        scope.spawn(|| {
            pending.par_iter().for_each_with(tx, |tx, &unit| {
                // The receiver outlives the senders (it is dropped after the scope).
                let _ = tx.send(solve_unit(unit));
            });
        });
        for (f, gi, decided, unit_unconverged, unit_stopped) in rx.iter() {
            let val = &splits[f].1;
            left[f] -= 1;
            let nc = rows[gi].log2_c.len();
            unconverged += unit_unconverged;
            budget_stops += unit_stopped;
            for (ci, (classes_of, dec)) in decided.into_iter().enumerate() {
                if let (Some(all), Some(dec)) = (decisions.as_mut(), dec) {
                    for (&w, d) in val.iter().zip(dec) {
                        all[w] = d;
                    }
                }
                let p = offset[gi] + ci;
                for (vi, &w) in val.iter().enumerate() {
                    predictions[p][w] = classes_of[vi];
                    if classes_of[vi] as usize == problem.y[w] {
                        correct[p][f] += 1;
                    }
                }
            }
            if let Some(c) = saved.as_mut() {
                let unit = Unit {
                    fold: f,
                    gamma_index: gi,
                    correct: (0..nc).map(|ci| correct[offset[gi] + ci][f]).collect(),
                    predictions: (0..nc)
                        .map(|ci| {
                            let p = &predictions[offset[gi] + ci];
                            val.iter().map(|&w| p[w]).collect()
                        })
                        .collect(),
                    unconverged: unit_unconverged,
                    budget_stops: unit_stopped,
                    decisions: decisions
                        .as_ref()
                        .map(|all| val.iter().map(|&w| all[w].clone()).collect()),
                };
                c.record(unit, earlier_seconds + t0.elapsed().as_secs_f64())?;
            }
            done += nc;
            progress(
                done,
                total_units,
                best_so_far(&correct, &fold_sizes, &left, &rows).as_ref(),
            );
        }
        Ok(())
    })?;
    smo::release_buffers();
    Ok(CvOutcome {
        points: points_from(&correct, &fold_sizes, k, &rows),
        predictions,
        unconverged,
        budget_stops,
        decisions,
        seconds: earlier_seconds + t0.elapsed().as_secs_f64(),
    })
}

/// The best point over the folds with no unit left (`left[f] == 0`), for the progress
/// report: a mean over a fold still running would count its pending γ as wrong. `None` until
/// a fold is complete.
fn best_so_far(
    correct: &[Vec<usize>],
    sizes: &[usize],
    left: &[usize],
    rows: &[GammaRow],
) -> Option<GridPoint> {
    let complete: Vec<usize> = (0..left.len()).filter(|&f| left[f] == 0).collect();
    if complete.is_empty() {
        return None;
    }
    let mut partial = points_from(correct, sizes, left.len(), rows);
    for p in partial.iter_mut() {
        p.fold_accuracy = complete.iter().map(|&f| p.fold_accuracy[f]).collect();
        p.cv_accuracy = p.fold_accuracy.iter().sum::<f64>() / complete.len() as f64;
    }
    select_best(&partial).cloned()
}

fn points_from(
    correct: &[Vec<usize>],
    sizes: &[usize],
    folds_done: usize,
    rows: &[GammaRow],
) -> Vec<GridPoint> {
    let mut out = Vec::with_capacity(correct.len());
    for row in rows {
        let lg = row.log2_gamma;
        for &lc in &row.log2_c {
            let p = out.len();
            let fold_accuracy: Vec<f64> = (0..folds_done)
                .map(|f| correct[p][f] as f64 / sizes[f].max(1) as f64)
                .collect();
            out.push(GridPoint {
                log2_c: lc,
                log2_gamma: lg,
                c: lc.exp2(),
                gamma: lg.exp2(),
                cv_accuracy: fold_accuracy.iter().sum::<f64>() / folds_done.max(1) as f64,
                fold_accuracy,
            });
        }
    }
    out
}

/// Synthetic search problems for the tests of this module and of
/// [`super::coarse_to_fine`].
#[cfg(test)]
pub(crate) mod fixture {
    use super::{CvProblem, Folds};
    use crate::model::pca::ReductionKind;
    use crate::model::preprocess::PreprocessConfig;

    /// `classes` noisy classes in `dim` features, trials of `per_trial` windows; the class
    /// shows as a shift of `shift` in the features `j` with `j % classes == class`.
    pub struct Fixture {
        pub x: ndarray::Array2<f64>,
        pub y: Vec<usize>,
        pub group: Vec<usize>,
        pub classes: usize,
        pub pre: PreprocessConfig,
    }

    impl Fixture {
        pub fn new(
            seed: u64,
            classes: usize,
            trials: usize,
            per_trial: usize,
            dim: usize,
            shift: f64,
        ) -> Self {
            let mut rng = crate::rng::Rng::new(seed);
            let n = trials * per_trial;
            let group: Vec<usize> = (0..n).map(|w| w / per_trial).collect();
            let y: Vec<usize> = group.iter().map(|g| g % classes).collect();
            let x = ndarray::Array2::from_shape_fn((n, dim), |(w, j)| {
                (if j % classes == y[w] { shift } else { 0.0 }) + rng.normal()
            });
            Fixture {
                x,
                y,
                group,
                classes,
                pre: PreprocessConfig {
                    reduction: ReductionKind::None,
                    ..PreprocessConfig::default()
                },
            }
        }

        /// The search problem (no reduction).
        pub fn problem(&self) -> CvProblem<'_> {
            CvProblem {
                x: self.x.view(),
                y: &self.y,
                classes: self.classes,
                matrix_rows: 1,
                preprocess: &self.pre,
            }
        }

        /// `k` grouped folds.
        pub fn folds(&self, k: usize, seed: u64) -> Folds {
            Folds::grouped_stratified(&self.group, &self.y, k, seed).expect("folds")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::pca::ReductionKind;
    use crate::model::preprocess::PreprocessConfig;

    /// Three noisy classes in 6 features, 20 trials of 5 windows each.
    fn small() -> fixture::Fixture {
        fixture::Fixture::new(9, 3, 20, 5, 6, 1.0)
    }

    #[test]
    fn models_scored_from_cached_distances_decide_as_the_classifier_does() {
        // Several points: each fold's validation windows are scored from distances computed
        // once. A one-point run scores them through the compiled classifier's own
        // `predict_row`. Rows of one C each solve the same problems either way, so every
        // window's class must be the same. With a feature PCA, so the front end matters.
        let mut fx = small();
        fx.pre = PreprocessConfig {
            reduction: ReductionKind::Feature,
            components: 4,
            ..PreprocessConfig::default()
        };
        let problem = fx.problem();
        let folds = fx.folds(4, 1);
        let points = [(-3.0, 1.0), (-1.0, 3.0), (0.0, 7.0)];
        let rows: Vec<GammaRow> = points
            .iter()
            .map(|&(lg, lc)| GammaRow {
                log2_gamma: lg,
                log2_c: vec![lc],
            })
            .collect();
        let run = |rows: &[GammaRow]| {
            let budget = SearchBudget::default();
            cross_validate_rows(
                &problem,
                &folds,
                rows,
                1e-3,
                budget,
                None,
                &mut |_, _, _| {},
            )
            .unwrap()
        };
        let many = run(&rows);
        assert!(many.decisions.is_none(), "a many-point run");
        for (p, row) in rows.iter().enumerate() {
            let one = run(std::slice::from_ref(row));
            assert!(one.decisions.is_some(), "a one-point run");
            assert_eq!(one.predictions[0], many.predictions[p], "{row:?}");
            assert_eq!(one.points[0], many.points[p]);
        }
        // The classes are not all one: the comparison can fail.
        let first = many.predictions[1][0];
        assert!(many.predictions[1].iter().any(|&c| c != first));
    }

    #[test]
    fn folds_prepared_once_give_what_fresh_ones_give() {
        let fx = small();
        let problem = fx.problem();
        let rows = |lg: f64, lc: &[f64]| {
            vec![GammaRow {
                log2_gamma: lg,
                log2_c: lc.to_vec(),
            }]
        };
        let mut prepared = PreparedFolds::default();
        let mut check = |folds: &Folds, r: &[GammaRow]| {
            let budget = SearchBudget::default();
            let fresh =
                cross_validate_rows(&problem, folds, r, 1e-3, budget, None, &mut |_, _, _| {})
                    .unwrap();
            let shared = cross_validate_prepared(
                &problem,
                folds,
                &mut prepared,
                r,
                1e-3,
                budget,
                None,
                &mut |_, _, _| {},
            )
            .unwrap();
            assert_eq!(fresh.points, shared.points);
            assert_eq!(fresh.predictions, shared.predictions);
        };
        let folds = fx.folds(4, 1);
        for r in [
            rows(-3.0, &[-1.0, 1.0]),
            rows(-1.0, &[3.0]),
            rows(-3.0, &[5.0]),
        ] {
            check(&folds, &r);
        }
        // Other folds: the preparation starts afresh instead of using the old folds'.
        check(&fx.folds(4, 2), &rows(-1.0, &[1.0]));
    }

    #[test]
    fn a_resumed_search_gives_the_results_of_an_uninterrupted_one() {
        let fx = small();
        let problem = fx.problem();
        let folds = fx.folds(4, 1);
        let (lc, lg) = ([-1.0, 1.0, 3.0], [-3.0, -1.0]);
        let run = |ck: Option<&Path>| {
            cross_validate(&problem, &folds, &lc, &lg, 1e-3, ck, &mut |_, _, _| {}).unwrap()
        };
        let plain = run(None);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ck.json");
        let saved = run(Some(&path));
        assert_eq!(saved.points, plain.points);
        assert_eq!(saved.predictions, plain.predictions);

        // Edits the saved search in the file.
        let edit = |f: &mut dyn FnMut(&mut serde_json::Value)| {
            let mut v: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
            let search = v["searches"].as_object_mut().unwrap().values_mut().next();
            f(search.unwrap());
            std::fs::write(&path, v.to_string()).unwrap();
        };
        // Stopped after some units: drop half of them from the file, then resume.
        edit(&mut |search| {
            let units = search["units"].as_array_mut().unwrap();
            assert_eq!(units.len(), 8, "4 folds × 2 γ");
            units.truncate(3);
        });
        let resumed = run(Some(&path));
        assert_eq!(resumed.points, plain.points);
        assert_eq!(resumed.predictions, plain.predictions);

        // Saved units are used, not recomputed: a doctored one shows in the results.
        let (mut f, mut gi) = (0, 0);
        edit(&mut |search| {
            let u = &mut search["units"][0];
            f = u["fold"].as_u64().unwrap() as usize;
            gi = u["gamma_index"].as_u64().unwrap() as usize;
            u["correct"][0] = serde_json::json!(0);
        });
        let doctored = run(Some(&path));
        let p = gi * lc.len();
        assert_eq!(doctored.points[p].fold_accuracy[f], 0.0);
        assert_ne!(plain.points[p].fold_accuracy[f], 0.0);

        // Another grid is another search: nothing of the first is used.
        let other = cross_validate(
            &problem,
            &folds,
            &lc,
            &[-2.0],
            1e-3,
            Some(&path),
            &mut |_, _, _| {},
        )
        .unwrap();
        assert_eq!(other.points.len(), 3);
        let fresh = cross_validate(
            &problem,
            &folds,
            &lc,
            &[-2.0],
            1e-3,
            None,
            &mut |_, _, _| {},
        )
        .unwrap();
        assert_eq!(other.points, fresh.points);
    }

    #[test]
    fn a_one_point_run_keeps_every_windows_decisions_also_when_resumed() {
        let fx = small();
        let y = &fx.y;
        let problem = fx.problem();
        let folds = fx.folds(4, 1);
        let run = |ck: Option<&Path>| {
            cross_validate(
                &problem,
                &folds,
                &[1.0],
                &[-1.0],
                1e-3,
                ck,
                &mut |_, _, _| {},
            )
            .unwrap()
        };
        let plain = run(None);
        let d = plain
            .decisions
            .as_ref()
            .expect("a one-point run keeps decisions");
        assert_eq!(d.len(), y.len());
        assert!(d.iter().all(|w| w.len() == 3), "three class pairs");
        // Each window's decisions give its predicted class (one-vs-one vote).
        let pairs = class_pairs(3);
        for (w, dw) in d.iter().enumerate() {
            let mut votes = [0; 3];
            for (&(a, b), &v) in pairs.iter().zip(dw) {
                votes[if v > 0.0 { a } else { b }] += 1;
            }
            let top = *votes.iter().max().unwrap();
            assert_eq!(votes[plain.predictions[0][w] as usize], top, "window {w}");
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ck.json");
        let first = run(Some(&path));
        let resumed = run(Some(&path));
        assert_eq!(first.decisions, plain.decisions);
        assert_eq!(
            resumed.decisions, plain.decisions,
            "restored from the checkpoint"
        );
        // A grid run keeps none.
        let grid = cross_validate(
            &problem,
            &folds,
            &[1.0, 3.0],
            &[-1.0],
            1e-3,
            None,
            &mut |_, _, _| {},
        )
        .unwrap();
        assert!(grid.decisions.is_none());
    }

    #[test]
    fn best_so_far_ignores_the_folds_still_running() {
        // 2 γ × 1 C, 2 folds of 10 windows. Fold 0 done: γ index 1 is better. Fold 1 has
        // only γ index 0 done (and well): counting fold 1 would make γ index 0 look best.
        let correct = vec![vec![6, 10], vec![8, 0]];
        let sizes = [10, 10];
        let rows = full_grid(&[0.0], &[-1.0, 1.0]);
        let b = best_so_far(&correct, &sizes, &[0, 1], &rows).unwrap();
        assert_eq!(b.log2_gamma, 1.0);
        assert_eq!(b.cv_accuracy, 0.8);
        assert_eq!(b.fold_accuracy, vec![0.8]);
        // Only fold 1 complete: its figures alone.
        let b = best_so_far(&correct, &sizes, &[1, 0], &rows).unwrap();
        assert_eq!(b.log2_gamma, -1.0);
        assert_eq!(b.cv_accuracy, 1.0);
        // No fold complete: no leader yet.
        assert!(best_so_far(&correct, &sizes, &[1, 1], &rows).is_none());
    }
}
