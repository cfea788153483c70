//! The default search: coarse to fine over a (C, γ) grid, each SMO run on an iteration
//! budget.
//!
//! 1. **Coarse**: every other value of each axis of the grid (for the libsvm grid, log₂ C =
//!    −5, −1, …, 15 and log₂ γ = −15, −11, …, 1: 30 of its 110 points).
//! 2. **Fine**, repeated: the grid neighbours (one step along either axis or both) of the
//!    leaders not yet evaluated, where the leaders are the points within
//!    [`LEADER_MARGIN`] of the best so far (at most [`MAX_LEADERS`]). The search stops when
//!    every neighbour of every leader has been evaluated: the winner is a local optimum of
//!    the grid, chosen among all evaluated points by the same rule as the exhaustive search
//!    ([`super::grid::select_best`]).
//!
//! 3. **Confirm**: the final leaders again, every run to the tolerance; their converged
//!    figures replace the budgeted ones before the winner is chosen.
//!
//! Every stage uses the same folds. In the coarse and fine stages each binary SMO run stops
//! at the tolerance or after [`super::search::SearchBudget::iterations_per_sample`]
//! iterations per sample, whichever comes first: the budget bounds the cost of the
//! over-fitted points at large C (which the exhaustive search spends most of its time on),
//! and can leave a good large-C point a few tenths of a point below its converged figure,
//! which is what the confirm stage is for. The chosen point's own figures (the 10-fold
//! evaluation, the final model) are computed without a budget.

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
    /// Every evaluated point, coarse first, then each fine stage's.
    pub points: Vec<GridPoint>,
    /// What each stage evaluated and how long it took.
    pub stages: Vec<SearchStage>,
    /// SMO runs stopped at the solver's own iteration cap.
    pub unconverged: usize,
    /// Wall time of the whole search.
    pub seconds: f64,
}

/// Searches the grid `log2_c` × `log2_gamma` (each ascending) coarse to fine over `folds`.
/// `progress(units_done, leader)` is called as (point, fold) units complete.
#[allow(clippy::too_many_arguments)]
pub fn search(
    problem: &CvProblem<'_>,
    folds: &Folds,
    log2_c: &[f64],
    log2_gamma: &[f64],
    eps: f64,
    budget: SearchBudget,
    checkpoint: Option<&Path>,
    progress: &mut dyn FnMut(usize, Option<&GridPoint>),
) -> Result<CoarseToFine> {
    let t0 = Instant::now();
    if log2_c.is_empty() || log2_gamma.is_empty() {
        return Err(Error::config("grid", "the search's grid has no points"));
    }
    let coarse = |axis: &[f64]| -> Vec<usize> { (0..axis.len()).step_by(2).collect() };
    let (ci0, gi0) = (coarse(log2_c), coarse(log2_gamma));
    // Which grid points (γ index, C index) have been evaluated, and their results.
    let mut evaluated = vec![vec![false; log2_c.len()]; log2_gamma.len()];
    let mut points: Vec<GridPoint> = Vec::new();
    let mut index_of: Vec<(usize, usize)> = Vec::new();
    let mut stages = Vec::new();
    let mut unconverged = 0;
    let mut pending: Vec<(usize, usize)> = gi0
        .iter()
        .flat_map(|&g| ci0.iter().map(move |&c| (g, c)))
        .collect();
    let mut stage = 0;
    // Every stage runs on the same folds: their front ends are fitted once.
    let mut prepared = PreparedFolds::default();
    while !pending.is_empty() {
        let t = Instant::now();
        let rows = rows_of(&pending, log2_c, log2_gamma);
        let base = points.len() * folds.k();
        let earlier = select_best(&points).cloned();
        let out = cross_validate_prepared(
            problem,
            folds,
            &mut prepared,
            &rows,
            eps,
            budget,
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
        for p in &out.points {
            let gi = position(log2_gamma, p.log2_gamma);
            let ci = position(log2_c, p.log2_c);
            evaluated[gi][ci] = true;
            index_of.push((gi, ci));
        }
        stages.push(SearchStage {
            name: if stage == 0 {
                "coarse".into()
            } else {
                format!("fine {stage}")
            },
            points: out.points.len(),
            seconds: t.elapsed().as_secs_f64(),
            budget_stops: out.budget_stops,
        });
        points.extend(out.points);
        stage += 1;
        if stage > MAX_FINE_STAGES {
            break;
        }
        // The leaders' neighbours not yet evaluated.
        pending = Vec::new();
        for &(gi, ci) in leaders(&points).iter().map(|&p| &index_of[p]) {
            for dg in [-1isize, 0, 1] {
                for dc in [-1isize, 0, 1] {
                    let (g, c) = (gi as isize + dg, ci as isize + dc);
                    if g < 0
                        || c < 0
                        || g as usize >= log2_gamma.len()
                        || c as usize >= log2_c.len()
                    {
                        continue;
                    }
                    let (g, c) = (g as usize, c as usize);
                    if !evaluated[g][c] && !pending.contains(&(g, c)) {
                        pending.push((g, c));
                    }
                }
            }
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
            &mut |done, _, best| progress(points.len() * folds.k() + done, best),
        )?;
        unconverged += out.unconverged;
        stages.push(SearchStage {
            name: "confirm".into(),
            points: out.points.len(),
            seconds: t.elapsed().as_secs_f64(),
            budget_stops: out.budget_stops,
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
        stages,
        unconverged,
        seconds: t0.elapsed().as_secs_f64(),
    })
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

    #[test]
    fn ends_on_a_local_optimum_of_the_grid_in_fewer_points() {
        let fx = fixture();
        let p = fx.problem();
        let folds = fx.folds(4, 3);
        let lc: Vec<f64> = (0..11).map(|i| -5.0 + 2.0 * i as f64).collect();
        let lg: Vec<f64> = (0..10).map(|i| -15.0 + 2.0 * i as f64).collect();
        let mut calls = 0;
        let out = search(
            &p,
            &folds,
            &lc,
            &lg,
            1e-3,
            SearchBudget::default(),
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
        // Every grid neighbour of the winner was evaluated, and none is better.
        let best = select_best(&out.points).unwrap();
        let (bg, bc) = (position(&lg, best.log2_gamma), position(&lc, best.log2_c));
        let mut neighbours = 0;
        for g in bg.saturating_sub(1)..=(bg + 1).min(lg.len() - 1) {
            for c in bc.saturating_sub(1)..=(bc + 1).min(lc.len() - 1) {
                let q = out
                    .points
                    .iter()
                    .find(|q| q.log2_gamma == lg[g] && q.log2_c == lc[c])
                    .unwrap_or_else(|| panic!("neighbour ({}, {}) not evaluated", lc[c], lg[g]));
                assert!(q.cv_accuracy <= best.cv_accuracy + 1e-12);
                neighbours += 1;
            }
        }
        assert!(neighbours >= 4);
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
                },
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
}
