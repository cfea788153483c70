//! The default search: coarse to fine over a (C, γ) grid, each SMO run on an iteration
//! budget.
//!
//! 1. **Coarse, screening**: every other value of each axis of the grid (for the libsvm
//!    grid, log₂ C = −5, −1, …, 15 and log₂ γ = −15, −11, …, 1: 30 of its 110 points),
//!    each run trained on every third training window of its fold (`grid.coarse_window_stride`,
//!    [`super::search::SearchBudget::window_stride`]): a solve costs about a ninth, and the
//!    ranking is close to that of all windows, since neighbouring windows of one contraction
//!    are alike. These points only choose where to look: they are reported apart and are
//!    never the winner.
//! 2. **Fine**, repeated, on all windows: first the screening leaders themselves and their
//!    grid neighbours (one step along either axis or both); then the neighbours, not yet
//!    evaluated, of the leaders, where the leaders are the points within
//!    [`LEADER_MARGIN`] of the best so far (at most [`MAX_LEADERS`]). The search stops when
//!    every neighbour of every leader has been evaluated: the winner is a local optimum of
//!    the grid among all-window points, chosen by the same rule as the exhaustive search
//!    ([`super::grid::select_best`]).
//! 3. **Confirm**: the final leaders again, every run to the tolerance; their converged
//!    figures replace the budgeted ones before the winner is chosen.
//!
//! Every stage uses the same folds. In the coarse and fine stages each binary SMO run stops
//! at the tolerance or after [`super::search::SearchBudget::iterations_per_sample`]
//! iterations per sample, whichever comes first: the budget bounds the cost of the
//! over-fitted points at large C (which the exhaustive search spends most of its time on),
//! and can leave a good large-C point a few tenths of a point below its converged figure,
//! which is what the confirm stage is for. The chosen point's own figures (the 10-fold
//! evaluation, the final model) are computed without a budget, on all windows.

use std::path::Path;
use std::time::Instant;

use super::folds::Folds;
use super::grid::select_best;
use super::search::{cross_validate_prepared, CvProblem, GammaRow, PreparedFolds, SearchBudget};
use crate::error::{Error, Result};
use crate::model::report::{GridPoint, SearchStage};

/// Points within this much CV accuracy of the best (a fraction) are refined around.
pub const LEADER_MARGIN: f64 = 0.005;

/// At most this many leaders are refined around per stage.
pub const MAX_LEADERS: usize = 3;

/// At most this many fine stages (the walk ends sooner on any grid of the presets' size).
const MAX_FINE_STAGES: usize = 8;

/// What a coarse-to-fine search produced.
#[derive(Clone, Debug)]
pub struct CoarseToFine {
    /// Every point evaluated on all training windows (the candidates), in the order the
    /// stages evaluated them.
    pub points: Vec<GridPoint>,
    /// A screening coarse stage's points (trained on part of the windows): they chose the
    /// first fine stage's points. Empty when the coarse stage trained on all windows.
    pub screening: Vec<GridPoint>,
    /// What each stage evaluated and how long it took.
    pub stages: Vec<SearchStage>,
    /// SMO runs stopped at the solver's own iteration cap.
    pub unconverged: usize,
    /// Wall time of the whole search, over every run of a resumed one.
    pub seconds: f64,
}

/// Searches the grid `log2_c` × `log2_gamma` (each ascending) coarse to fine over `folds`.
/// The coarse stage trains on every `coarse_window_stride`-th training window of each fold
/// (1: all; see [`SearchBudget::window_stride`]); with more than 1 its points only screen,
/// and the first fine stage evaluates its leaders again on all windows, with their
/// neighbours. It falls back to all windows when a fold would keep fewer than
/// [`MIN_SCREENING_WINDOWS`] of some class. `progress(units_done, leader)` is called as
/// (point, fold) units complete.
#[allow(clippy::too_many_arguments)]
pub fn search(
    problem: &CvProblem<'_>,
    folds: &Folds,
    log2_c: &[f64],
    log2_gamma: &[f64],
    eps: f64,
    budget: SearchBudget,
    coarse_window_stride: usize,
    checkpoint: Option<&Path>,
    progress: &mut dyn FnMut(usize, Option<&GridPoint>),
) -> Result<CoarseToFine> {
    let t0 = Instant::now();
    // Wall time that earlier runs of a resumed search spent (each stage's cross-validation
    // reports its own, from the checkpoint), so the report gives the whole search's time.
    let mut earlier_runs = 0.0f64;
    if log2_c.is_empty() || log2_gamma.is_empty() {
        return Err(Error::config("grid", "the search's grid has no points"));
    }
    let coarse = |axis: &[f64]| -> Vec<usize> { (0..axis.len()).step_by(2).collect() };
    let (ci0, gi0) = (coarse(log2_c), coarse(log2_gamma));
    // Which grid points (γ index, C index) have been evaluated on all windows, and their
    // results.
    let mut evaluated = vec![vec![false; log2_c.len()]; log2_gamma.len()];
    let mut points: Vec<GridPoint> = Vec::new();
    let mut index_of: Vec<(usize, usize)> = Vec::new();
    let mut screening: Vec<GridPoint> = Vec::new();
    let mut stages = Vec::new();
    let mut unconverged = 0;
    let mut pending: Vec<(usize, usize)> = gi0
        .iter()
        .flat_map(|&g| ci0.iter().map(move |&c| (g, c)))
        .collect();
    let coarse_stride = screening_stride(problem, folds, coarse_window_stride);
    let mut stage = 0;
    // Every stage runs on the same folds: their front ends are fitted once.
    let mut prepared = PreparedFolds::default();
    while !pending.is_empty() {
        let t = Instant::now();
        // Only the coarse stage may screen.
        let stride = if stage == 0 { coarse_stride } else { 1 };
        let rows = rows_of(&pending, log2_c, log2_gamma);
        let base = (points.len() + screening.len()) * folds.k();
        let earlier = select_best(&points).cloned();
        let out = cross_validate_prepared(
            problem,
            folds,
            &mut prepared,
            &rows,
            eps,
            SearchBudget {
                window_stride: stride,
                ..budget
            },
            checkpoint,
            &mut |done, _, best| {
                let leader = match (best, earlier.as_ref()) {
                    (Some(b), Some(e)) => Some(if b.cv_accuracy > e.cv_accuracy { b } else { e }),
                    (b, e) => b.or(e),
                };
                progress(base + done, leader);
            },
        )?;
        unconverged += out.unconverged;
        earlier_runs += (out.seconds - t.elapsed().as_secs_f64()).max(0.0);
        stages.push(SearchStage {
            name: if stage == 0 {
                "coarse".into()
            } else {
                format!("fine {stage}")
            },
            points: out.points.len(),
            seconds: out.seconds,
            budget_stops: out.budget_stops,
            window_stride: stride,
        });
        stage += 1;
        if stride > 1 {
            // Screening: its leaders and their neighbours are evaluated next, on all windows.
            screening = out.points;
            pending = Vec::new();
            for p in leaders(&screening) {
                let at = (
                    position(log2_gamma, screening[p].log2_gamma),
                    position(log2_c, screening[p].log2_c),
                );
                add_with_neighbours(&mut pending, at, true, &evaluated);
            }
            continue;
        }
        for p in &out.points {
            let gi = position(log2_gamma, p.log2_gamma);
            let ci = position(log2_c, p.log2_c);
            evaluated[gi][ci] = true;
            index_of.push((gi, ci));
        }
        points.extend(out.points);
        if stage > MAX_FINE_STAGES {
            break;
        }
        // The leaders' neighbours not yet evaluated.
        pending = Vec::new();
        for &at in leaders(&points).iter().map(|&p| &index_of[p]) {
            add_with_neighbours(&mut pending, at, false, &evaluated);
        }
    }
    // Confirm: the leaders again without a budget (each row's C walked upwards from the
    // smallest leader's), so the final choice among them ranks them as the exhaustive search
    // would. A budget-stopped run's α can leave a large-C leader a few tenths of a point
    // below its converged accuracy.
    if budget.iterations_per_sample.is_some() {
        let t = Instant::now();
        let lead = leaders(&points);
        let chosen: Vec<(usize, usize)> = lead.iter().map(|&p| index_of[p]).collect();
        let rows = rows_of(&chosen, log2_c, log2_gamma);
        let out = cross_validate_prepared(
            problem,
            folds,
            &mut prepared,
            &rows,
            eps,
            SearchBudget::default(),
            checkpoint,
            &mut |done, _, best| {
                progress((points.len() + screening.len()) * folds.k() + done, best)
            },
        )?;
        unconverged += out.unconverged;
        earlier_runs += (out.seconds - t.elapsed().as_secs_f64()).max(0.0);
        stages.push(SearchStage {
            name: "confirm".into(),
            points: out.points.len(),
            seconds: out.seconds,
            budget_stops: out.budget_stops,
            window_stride: 1,
        });
        for q in out.points {
            if let Some(p) = points
                .iter_mut()
                .find(|p| p.log2_c == q.log2_c && p.log2_gamma == q.log2_gamma)
            {
                *p = q;
            }
        }
    }
    Ok(CoarseToFine {
        points,
        screening,
        stages,
        unconverged,
        seconds: t0.elapsed().as_secs_f64() + earlier_runs,
    })
}

/// Adds to `pending` the grid neighbours of `at` (γ index, C index: one step along either
/// axis or both), and `at` itself if `itself`, that are not evaluated or pending yet.
fn add_with_neighbours(
    pending: &mut Vec<(usize, usize)>,
    (gi, ci): (usize, usize),
    itself: bool,
    evaluated: &[Vec<bool>],
) {
    for dg in [-1isize, 0, 1] {
        for dc in [-1isize, 0, 1] {
            if (dg, dc) == (0, 0) && !itself {
                continue;
            }
            let (g, c) = (gi as isize + dg, ci as isize + dc);
            if g < 0 || c < 0 {
                continue;
            }
            let (g, c) = (g as usize, c as usize);
            let inside = evaluated.get(g).is_some_and(|row| c < row.len());
            if inside && !evaluated[g][c] && !pending.contains(&(g, c)) {
                pending.push((g, c));
            }
        }
    }
}

/// A screening stage keeps at least this many training windows of every class in every
/// fold, or trains on all of them.
pub const MIN_SCREENING_WINDOWS: usize = 20;

/// `stride`, or 1 when some fold would keep fewer than [`MIN_SCREENING_WINDOWS`] training
/// windows of some class with it.
fn screening_stride(problem: &CvProblem<'_>, folds: &Folds, stride: usize) -> usize {
    if stride <= 1 {
        return 1;
    }
    let budget = SearchBudget {
        window_stride: stride,
        ..SearchBudget::default()
    };
    let enough = (0..folds.k()).all(|f| {
        let (train, _) = folds.split(f);
        let mut kept = vec![0usize; problem.classes];
        for (i, &w) in train.iter().enumerate() {
            if budget.trains_on(i) {
                if let Some(n) = kept.get_mut(problem.y[w]) {
                    *n += 1;
                }
            }
        }
        kept.iter().all(|&n| n >= MIN_SCREENING_WINDOWS)
    });
    if enough {
        stride
    } else {
        1
    }
}

/// Indices into `points` of the leaders: within [`LEADER_MARGIN`] of the best, best first
/// (ties by the selection rule: lower γ, then lower C), at most [`MAX_LEADERS`].
fn leaders(points: &[GridPoint]) -> Vec<usize> {
    let Some(best) = select_best(points) else {
        return Vec::new();
    };
    let mut idx: Vec<usize> = (0..points.len())
        .filter(|&p| points[p].cv_accuracy >= best.cv_accuracy - LEADER_MARGIN)
        .collect();
    idx.sort_by(|&a, &b| {
        let (pa, pb) = (&points[a], &points[b]);
        pb.cv_accuracy
            .total_cmp(&pa.cv_accuracy)
            .then(pa.gamma.total_cmp(&pb.gamma))
            .then(pa.c.total_cmp(&pb.c))
    });
    idx.truncate(MAX_LEADERS);
    idx
}

/// The points (γ index, C index) grouped into one row per γ.
fn rows_of(points: &[(usize, usize)], log2_c: &[f64], log2_gamma: &[f64]) -> Vec<GammaRow> {
    let mut gammas: Vec<usize> = points.iter().map(|p| p.0).collect();
    gammas.sort_unstable();
    gammas.dedup();
    gammas
        .iter()
        .map(|&g| GammaRow {
            log2_gamma: log2_gamma[g],
            log2_c: {
                let mut c: Vec<usize> = points.iter().filter(|p| p.0 == g).map(|p| p.1).collect();
                c.sort_unstable();
                c.into_iter().map(|c| log2_c[c]).collect()
            },
        })
        .collect()
}

/// Index of `v` on `axis` (the axes are the search's own, so it is there).
fn position(axis: &[f64], v: f64) -> usize {
    axis.iter()
        .position(|&a| a == v)
        .unwrap_or_else(|| unreachable!("a searched value comes from its axis"))
}

#[cfg(test)]
mod tests {
    use super::super::search::fixture::Fixture;
    use super::*;

    /// Four noisy classes in 8 features, 32 trials of 6 windows each.
    fn fixture() -> Fixture {
        Fixture::new(5, 4, 32, 6, 8, 0.8)
    }

    /// The libsvm guide's axes: log₂ C = −5, −3, …, 15 and log₂ γ = −15, −13, …, 3.
    fn libsvm_axes() -> (Vec<f64>, Vec<f64>) {
        (
            (0..11).map(|i| -5.0 + 2.0 * i as f64).collect(),
            (0..10).map(|i| -15.0 + 2.0 * i as f64).collect(),
        )
    }

    /// The winner of `points`, after checking that every grid neighbour of it (and at least
    /// four points around it) was evaluated and none is better.
    fn assert_local_optimum<'a>(points: &'a [GridPoint], lc: &[f64], lg: &[f64]) -> &'a GridPoint {
        let best = select_best(points).unwrap();
        let (bg, bc) = (position(lg, best.log2_gamma), position(lc, best.log2_c));
        let mut neighbours = 0;
        for g in bg.saturating_sub(1)..=(bg + 1).min(lg.len() - 1) {
            for c in bc.saturating_sub(1)..=(bc + 1).min(lc.len() - 1) {
                let q = points
                    .iter()
                    .find(|q| q.log2_gamma == lg[g] && q.log2_c == lc[c])
                    .unwrap_or_else(|| panic!("neighbour ({}, {}) not evaluated", lc[c], lg[g]));
                assert!(q.cv_accuracy <= best.cv_accuracy + 1e-12);
                neighbours += 1;
            }
        }
        assert!(neighbours >= 4);
        best
    }

    #[test]
    fn ends_on_a_local_optimum_of_the_grid_in_fewer_points() {
        let fx = fixture();
        let p = fx.problem();
        let folds = fx.folds(4, 3);
        let (lc, lg) = libsvm_axes();
        let mut calls = 0;
        let out = search(
            &p,
            &folds,
            &lc,
            &lg,
            1e-3,
            SearchBudget::default(),
            1,
            None,
            &mut |_, _| calls += 1,
        )
        .unwrap();
        assert!(calls > 0);
        assert!(
            out.points.len() < lc.len() * lg.len(),
            "{}",
            out.points.len()
        );
        assert_eq!(
            out.stages[0].points, 30,
            "the coarse stage: every other value"
        );
        assert_eq!(
            out.stages.iter().map(|s| s.points).sum::<usize>(),
            out.points.len()
        );
        // No point is evaluated twice.
        for (i, a) in out.points.iter().enumerate() {
            for b in &out.points[..i] {
                assert!((a.log2_c, a.log2_gamma) != (b.log2_c, b.log2_gamma));
            }
        }
        let best = assert_local_optimum(&out.points, &lc, &lg);
        // The exhaustive grid on the same folds finds no better point than the local optimum
        // by more than a fold's window or two.
        let full = super::super::search::cross_validate(
            &p,
            &folds,
            &lc,
            &lg,
            1e-3,
            None,
            &mut |_, _, _| {},
        )
        .unwrap();
        let top = select_best(&full.points).unwrap();
        assert!(
            best.cv_accuracy >= top.cv_accuracy - 0.03,
            "{} vs {}",
            best.cv_accuracy,
            top.cv_accuracy
        );
    }

    #[test]
    fn a_resumed_search_reports_the_time_of_every_run() {
        let fx = fixture();
        let p = fx.problem();
        let folds = fx.folds(4, 3);
        let (lc, lg) = ([-1.0, 1.0, 3.0], [-3.0, -1.0, 1.0]);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ck.json");
        let run = || {
            search(
                &p,
                &folds,
                &lc,
                &lg,
                1e-3,
                SearchBudget::default(),
                1,
                Some(&path),
                &mut |_, _| {},
            )
            .unwrap()
        };
        let first = run();
        // As if each stage's earlier runs had taken 1000 s: the resumed search (every unit
        // saved, so nothing recomputed) reports them.
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        for search in v["searches"].as_object_mut().unwrap().values_mut() {
            search["seconds"] = serde_json::json!(1000.0);
        }
        std::fs::write(&path, v.to_string()).unwrap();
        let resumed = run();
        assert_eq!(resumed.points, first.points);
        assert!(resumed.stages.iter().all(|s| s.seconds >= 1000.0));
        assert!(resumed.seconds >= 1000.0 * resumed.stages.len() as f64);
        assert!(first.seconds < 1000.0);
    }

    #[test]
    fn a_budget_stops_runs_and_is_counted() {
        let fx = fixture();
        let p = fx.problem();
        let folds = fx.folds(4, 3);
        let run = |b: Option<usize>| {
            search(
                &p,
                &folds,
                &[9.0, 11.0, 13.0],
                &[-3.0, -1.0],
                1e-3,
                SearchBudget {
                    iterations_per_sample: b,
                    window_stride: 1,
                },
                1,
                None,
                &mut |_, _| {},
            )
            .unwrap()
        };
        let free = run(None);
        let tight = run(Some(1));
        assert_eq!(free.stages.iter().map(|s| s.budget_stops).sum::<usize>(), 0);
        assert!(tight.stages.iter().map(|s| s.budget_stops).sum::<usize>() > 0);
        assert_eq!(tight.unconverged, 0, "budget stops are not solver failures");
    }

    #[test]
    fn a_screening_coarse_stage_hands_its_leaders_to_the_fine_stages() {
        // 4 classes, 48 trials of 8 windows: 4 folds keep 72 training windows a class, 36
        // of them at a stride of 2.
        let fx = Fixture::new(5, 4, 48, 8, 8, 0.8);
        let p = fx.problem();
        let folds = fx.folds(4, 3);
        let (lc, lg) = libsvm_axes();
        let run = |stride| {
            search(
                &p,
                &folds,
                &lc,
                &lg,
                1e-3,
                SearchBudget::default(),
                stride,
                None,
                &mut |_, _| {},
            )
            .unwrap()
        };
        let out = run(2);
        assert_eq!(out.stages[0].window_stride, 2);
        assert_eq!(out.screening.len(), 30, "the coarse points screen");
        assert!(out.stages[1..].iter().all(|s| s.window_stride == 1));
        // The screening leaders are candidates only once evaluated on all windows.
        let lead = leaders(&out.screening);
        assert!(!lead.is_empty());
        for &l in &lead {
            let q = &out.screening[l];
            let full = out
                .points
                .iter()
                .find(|p| (p.log2_c, p.log2_gamma) == (q.log2_c, q.log2_gamma))
                .expect("a screening leader evaluated again");
            assert_ne!(
                full.fold_accuracy, q.fold_accuracy,
                "trained on other windows"
            );
        }
        // Those figures are the all-window ones: those of a search that never screened, but
        // for a window a fold where another C walk warm-started the solver.
        let plain = run(1);
        let mut common = 0;
        for q in &out.points {
            if let Some(r) = plain
                .points
                .iter()
                .find(|r| (r.log2_c, r.log2_gamma) == (q.log2_c, q.log2_gamma))
            {
                for (a, b) in q.fold_accuracy.iter().zip(&r.fold_accuracy) {
                    assert!((a - b).abs() <= 1.01 / 96.0, "{a} vs {b}");
                }
                common += 1;
            }
        }
        assert!(common >= 9, "{common} points in common");
        // The winner is a local optimum of the grid among all-window points.
        assert_local_optimum(&out.points, &lc, &lg);
        // Too few windows a class at that stride: all windows.
        assert_eq!(screening_stride(&p, &folds, 2), 2);
        assert_eq!(screening_stride(&p, &folds, 4), 1, "18 windows a class");
    }
}
