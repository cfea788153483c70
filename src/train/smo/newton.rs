//! Newton steps on the free multipliers, between SMO iterations.
//!
//! At large C the dual is badly conditioned and SMO, which moves two multipliers at a time,
//! needs hundreds of iterations per sample (500 000 for one UCI class pair at C = 2^15,
//! γ = 2^−11). Most of them refine the free multipliers (0 < α < C) once the bounded ones
//! have settled. With the bounded ones fixed, the best free ones solve a linear system:
//! for β = y∘α (yG = Kβ − y), the free set F needs yG_F = ρ·1 and Σβ = 0, i.e.
//!
//! ```text
//! K_FF δ = ρ·1 − yG_F,   1ᵀδ = −(Σ of the changes of the samples put on a bound)
//! ```
//!
//! solved by one Cholesky factorisation (`nalgebra`). A free sample that the step would carry
//! out of the box is put on the bound it crosses and the system is solved again without it,
//! for a few rounds. The last solved round's move (balanced, so yᵀα stays 0) is taken as far
//! as it lowers the dual objective and the box allows (an exact line search). SMO then
//! carries on from there, so its stopping rule, and the tolerance of the solution, are
//! unchanged: the steps change the path to the optimum, not where it ends.

use nalgebra::{Cholesky, DMatrix, DVector};

use super::{in_low, in_up, update_gradient, Work};

/// Rounds of putting samples on their bounds and solving again.
const ROUNDS: usize = 8;

/// Added to the diagonal of K_FF, relative to its mean: ten times the relative rounding of
/// the `f32` kernel, so the factorisation does not fail on a matrix that is singular only
/// by rounding, and small enough not to damp the step (1e-4 did, measured on UCI).
const RIDGE: f64 = 1e-6;

/// When to try a step: the solver's work since the last try (samples scanned), scaled by
/// the current factor, must exceed the step's cost (flops of the factorisation and the
/// gradient update). The factor is [`FACTOR_AFTER_SUCCESS`] after a step that was kept,
/// and halves (down to [`FACTOR_MIN`]) after each one that was not, so a solver whose free
/// set is still moving pays little for the tries.
pub(super) struct Schedule {
    work: f64,
    factor: f64,
    /// Steps kept.
    pub(super) taken: usize,
}

const FACTOR_AFTER_SUCCESS: f64 = 4.0;
const FACTOR_MIN: f64 = 1.0 / 16.0;

impl Schedule {
    pub(super) fn new() -> Self {
        Schedule {
            work: 0.0,
            factor: FACTOR_AFTER_SUCCESS,
            taken: 0,
        }
    }

    /// Counts one SMO iteration over `active` samples.
    pub(super) fn iterated(&mut self, active: usize) {
        self.work += active as f64;
    }

    /// Tries a step on `w` if the work since the last try pays for it.
    pub(super) fn maybe_step(&mut self, w: &mut Work<'_>, c: f64) {
        let f = w.free_count(c) as f64;
        if f < 2.0 || self.work * self.factor < f * f * f / 3.0 + f * w.len() as f64 {
            return;
        }
        self.work = 0.0;
        if w.newton(c) {
            self.taken += 1;
            self.factor = FACTOR_AFTER_SUCCESS;
        } else {
            self.factor = (self.factor / 2.0).max(FACTOR_MIN);
        }
    }
}

impl Work<'_> {
    /// Active samples strictly inside the box.
    fn free_count(&self, c: f64) -> usize {
        (0..self.len())
            .filter(|&l| self.is_active[l] && self.alpha[l] > 0.0 && self.alpha[l] < c)
            .count()
    }

    /// One Newton step on the active free samples (see the module doc); whether one was
    /// taken.
    fn newton(&mut self, c: f64) -> bool {
        let mut free: Vec<usize> = (0..self.len())
            .filter(|&l| self.is_active[l] && self.alpha[l] > 0.0 && self.alpha[l] < c)
            .collect();
        let k = self.kernel.get();
        // Samples put on a bound, and their change of β.
        let mut bounded: Vec<(usize, f64)> = Vec::new();
        // The last solved round's whole move: the samples put on bounds before it, and its
        // step of the others (balanced: Σ Δβ = 0).
        let mut moves: Vec<(usize, f64)> = Vec::new();
        for _ in 0..ROUNDS {
            let f = free.len();
            if f < 2 {
                break;
            }
            let mut m = DMatrix::<f64>::from_fn(f, f, |a, b| f64::from(k.row(free[a])[free[b]]));
            let ridge = RIDGE * m.diagonal().sum() / f as f64;
            for a in 0..f {
                m[(a, a)] += ridge;
            }
            let Some(chol) = Cholesky::new(m) else {
                break;
            };
            // The free samples' yG after the bounded ones' moves.
            let g = DVector::from_iterator(
                f,
                free.iter().map(|&l| {
                    let row = k.row(l);
                    self.yg[l]
                        + bounded
                            .iter()
                            .map(|&(t, d)| d * f64::from(row[t]))
                            .sum::<f64>()
                }),
            );
            let balance = -bounded.iter().map(|&(_, d)| d).sum::<f64>();
            let u = chol.solve(&g);
            let v = chol.solve(&DVector::from_element(f, 1.0));
            let rho = (balance + u.sum()) / v.sum();
            let delta: Vec<f64> = (0..f).map(|a| rho * v[a] - u[a]).collect();
            if !delta.iter().all(|d| d.is_finite()) {
                break;
            }
            moves.clone_from(&bounded);
            moves.extend(free.iter().copied().zip(delta.iter().copied()));
            let mut inside = Vec::with_capacity(f);
            let mut out = Vec::new();
            for (a, &l) in free.iter().enumerate() {
                let to = self.alpha[l] + self.y[l] * delta[a];
                if to < 0.0 {
                    out.push((l, -self.y[l] * self.alpha[l]));
                } else if to > c {
                    out.push((l, self.y[l] * (c - self.alpha[l])));
                } else {
                    inside.push(l);
                }
            }
            if out.is_empty() {
                break;
            }
            bounded.extend(out);
            free = inside;
        }
        // Along the move Δβ the objective ½βᵀKβ − yᵀβ (gradient yG) changes by
        // t·gᵀΔβ + ½t²·ΔβᵀKΔβ: the step is the minimising t, no longer than the box allows.
        let (mut slope, mut curvature) = (0.0, 0.0);
        for &(i, di) in &moves {
            let row = k.row(i);
            let quad: f64 = moves.iter().map(|&(j, dj)| dj * f64::from(row[j])).sum();
            slope += di * self.yg[i];
            curvature += di * quad;
        }
        if !(slope < 0.0 && curvature > 0.0) {
            return false;
        }
        let mut t = (-slope / curvature).min(1.0);
        for &(l, d) in &moves {
            let da = self.y[l] * d;
            if da > 0.0 {
                t = t.min((c - self.alpha[l]) / da);
            } else if da < 0.0 {
                t = t.min(-self.alpha[l] / da);
            }
        }
        if t.is_nan() || t <= 0.0 {
            return false;
        }
        let mut coeffs = Vec::with_capacity(moves.len());
        for &(l, d) in &moves {
            let old = self.alpha[l];
            let mut new = (old + t * self.y[l] * d).clamp(0.0, c);
            // A sample put on a bound lands on it exactly, not a rounding away.
            if c - new <= 1e-12 * c {
                new = c;
            } else if new <= 1e-12 * c {
                new = 0.0;
            }
            self.alpha[l] = new;
            coeffs.push((l, (new - old) * self.y[l]));
            self.up[l] = in_up(new, self.y[l], c);
            self.low[l] = in_low(new, self.y[l], c);
            // The moved samples are active.
            self.sel_up[l] = self.up[l];
            self.sel_low[l] = self.low[l];
        }
        for pair in coeffs.chunks(2) {
            let (i, di) = pair[0];
            let (j, dj) = pair.get(1).copied().unwrap_or((i, 0.0));
            update_gradient(self.isa, &mut self.yg, k.row(i), k.row(j), di, dj);
        }
        true
    }
}
