//! The (C, γ) grids: the built-in presets, an explicit one, and the rule that picks the
//! winner.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::model::report::GridPoint;

/// Named grids, or an explicit one (TOML `[grid]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GridConfig {
    /// `fast` (default), `libsvm`, `paper`, or `custom` (then `log2_c` and `log2_gamma` are
    /// used).
    pub preset: GridPreset,
    /// log₂ C values for `custom`.
    pub log2_c: Vec<f64>,
    /// log₂ γ values for `custom`.
    pub log2_gamma: Vec<f64>,
    /// Folds of the search.
    pub folds: usize,
    /// Folds of the evaluation with the chosen (C, γ).
    pub eval_folds: usize,
    /// Seed of the fold assignment.
    pub seed: u64,
    /// SMO stopping tolerance.
    pub eps: f64,
    /// `fast` only: each binary SMO run of the search stops after this many iterations per
    /// training sample if the tolerance is not met by then (the chosen point's evaluation
    /// and final model always run to the tolerance).
    pub iterations_per_sample: usize,
    /// `fast` only: the coarse stage trains on every n-th training window of each fold
    /// (1: all) and only screens; its leaders are evaluated again on all windows.
    pub coarse_window_stride: usize,
}

/// The built-in grids.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GridPreset {
    /// Coarse to fine over the libsvm grid, its SMO runs on an iteration budget, the leaders
    /// confirmed to the tolerance (`docs/training.md`): the exhaustive grid's accuracy in a
    /// fraction of its time.
    Fast,
    /// log₂ C = −5, −3, …, 15; log₂ γ = −15, −13, …, 3 (the libsvm guide's; 110 points).
    Libsvm,
    /// log₂ C = −5 … 5 step 1; log₂ γ = 2.0 … 3.8 step 0.2 (Kakoty & Hazarika; 110 points).
    Paper,
    /// `log2_c` × `log2_gamma` as given.
    Custom,
}

impl Default for GridConfig {
    fn default() -> Self {
        GridConfig {
            preset: GridPreset::Fast,
            log2_c: Vec::new(),
            log2_gamma: Vec::new(),
            folds: 5,
            eval_folds: 10,
            seed: 42,
            eps: 1e-3,
            iterations_per_sample: 10,
            coarse_window_stride: 3,
        }
    }
}

impl GridConfig {
    /// Checks every value's range, so no grid can run for hours by mistake; errors name the
    /// field.
    pub fn check(&self) -> Result<()> {
        use crate::error::check_range as range;
        range("grid.folds", self.folds as f64, 2.0, 100.0)?;
        range("grid.eval_folds", self.eval_folds as f64, 2.0, 100.0)?;
        // The solver's tolerance: 0, negative or NaN would run every solve to the iteration
        // cap (hours); above 1 stops before learning anything.
        range("grid.eps", self.eps, 1e-9, 1.0)?;
        range(
            "grid.iterations_per_sample",
            self.iterations_per_sample as f64,
            1.0,
            1e6,
        )?;
        range(
            "grid.coarse_window_stride",
            self.coarse_window_stride as f64,
            1.0,
            64.0,
        )?;
        if self.log2_c.len() > 1000 || self.log2_gamma.len() > 1000 {
            return Err(Error::config("grid", "at most 1000 values per axis"));
        }
        for (field, vals) in [
            ("grid.log2_c", &self.log2_c),
            ("grid.log2_gamma", &self.log2_gamma),
        ] {
            for &v in vals.iter() {
                range(field, v, -40.0, 40.0)?;
            }
        }
        Ok(())
    }

    /// A one-point grid at (2^`log2_c`, 2^`log2_gamma`), searched and evaluated with `folds`
    /// folds: for a known-good point (benchmarks, demos, tests).
    pub fn point(log2_c: f64, log2_gamma: f64, folds: usize) -> Self {
        GridConfig {
            preset: GridPreset::Custom,
            log2_c: vec![log2_c],
            log2_gamma: vec![log2_gamma],
            folds,
            eval_folds: folds,
            ..GridConfig::default()
        }
    }

    /// The (log₂ C, log₂ γ) axes of the grid.
    pub fn axes(&self) -> Result<(Vec<f64>, Vec<f64>)> {
        let (c, g) = match self.preset {
            GridPreset::Fast | GridPreset::Libsvm => (
                (0..11).map(|i| -5.0 + 2.0 * i as f64).collect(),
                (0..10).map(|i| -15.0 + 2.0 * i as f64).collect(),
            ),
            GridPreset::Paper => (
                (0..11).map(|i| -5.0 + i as f64).collect(),
                (0..10).map(|i| 2.0 + 0.2 * i as f64).collect(),
            ),
            GridPreset::Custom => (self.log2_c.clone(), self.log2_gamma.clone()),
        };
        if c.is_empty() || g.is_empty() || c.iter().chain(&g).any(|v| !v.is_finite()) {
            return Err(Error::config(
                "grid",
                "log2_c and log2_gamma must be non-empty lists of numbers",
            ));
        }
        Ok((c, g))
    }
}

/// The winner: the highest mean CV accuracy; ties (within 1e-12) go to the lowest γ, then
/// the lowest C (the paper's rule against over-fitting).
pub fn select_best(points: &[GridPoint]) -> Option<&GridPoint> {
    let top = points
        .iter()
        .map(|p| p.cv_accuracy)
        .fold(f64::NEG_INFINITY, f64::max);
    points
        .iter()
        .filter(|p| p.cv_accuracy >= top - 1e-12)
        .min_by(|a, b| a.gamma.total_cmp(&b.gamma).then(a.c.total_cmp(&b.c)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(log2_c: f64, log2_gamma: f64, acc: f64) -> GridPoint {
        GridPoint {
            log2_c,
            log2_gamma,
            c: log2_c.exp2(),
            gamma: log2_gamma.exp2(),
            cv_accuracy: acc,
            fold_accuracy: vec![acc],
        }
    }

    #[test]
    fn ties_go_to_lowest_gamma_then_lowest_c() {
        let grid = vec![
            pt(3.0, 1.0, 0.80),
            pt(1.0, 2.0, 0.80),
            pt(5.0, -1.0, 0.80 - 1e-13), // within 1e-12: still a tie, and the lowest γ
            pt(-1.0, -1.0, 0.80),        // same γ, lower C: wins
            pt(0.0, -3.0, 0.79),         // lower γ but worse
        ];
        let best = select_best(&grid).unwrap();
        assert_eq!((best.log2_c, best.log2_gamma), (-1.0, -1.0));
        let grid = vec![pt(0.0, 0.0, 0.5), pt(0.0, 1.0, 0.5 + 2e-12)];
        assert_eq!(
            select_best(&grid).unwrap().log2_gamma,
            1.0,
            "beyond 1e-12 is not a tie"
        );
    }

    #[test]
    fn presets_have_110_points() {
        for preset in [GridPreset::Libsvm, GridPreset::Paper] {
            let g = GridConfig {
                preset,
                ..GridConfig::default()
            };
            let (c, gm) = g.axes().unwrap();
            assert_eq!(c.len() * gm.len(), 110);
        }
        let g = GridConfig {
            preset: GridPreset::Paper,
            ..GridConfig::default()
        };
        let (c, gm) = g.axes().unwrap();
        assert_eq!((c[0], c[10]), (-5.0, 5.0));
        assert!((gm[0] - 2.0).abs() < 1e-12 && (gm[9] - 3.8).abs() < 1e-12);
    }
}
