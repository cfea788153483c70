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
//! solved by one Cholesky factorisation (`faer`). A free sample that the step would carry
//! out of the box is put on the bound it crosses and the system is solved again without it,
//! for a few rounds. The last solved round's move (balanced, so yᵀα stays 0) is taken as far
//! as it lowers the dual objective and the box allows (an exact line search). SMO then
//! carries on from there, so its stopping rule, and the tolerance of the solution, are
//! unchanged: the steps change the path to the optimum, not where it ends.

use faer::linalg::solvers::{Llt, Solve};
use faer::{Mat, Side};

use super::{in_low, in_up, update_gradient, DenseKernel, Work};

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

/// The schedule's factor after a kept step. Measured (2026-12-17): on a pooled UCI fold
/// (5 760 samples per pair, γ = 2^−9 and 2^−7, C = 2^−5 … 2^15) the search took 137, 117,
/// 123 and 113 s at 16, 32, 64 and 128 (375 s with nalgebra's Cholesky at 4): SMO there
/// stalls at a violation of about 1e-2 with 1 700 free multipliers, where a step gains a
/// factor of ten. Per UCI subject, 128 made the default training 20–30 % slower (steps on a
/// few hundred free multipliers do not pay as often); at 16 and 32, female_1 and male_2 were
/// as fast or faster, and female_2 2 s slower through its search's path (`docs/training.md`).
const FACTOR_AFTER_SUCCESS: f64 = 32.0;
/// The lowest factor, after tries that were not kept.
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

/// K_FF x = b for a free set F that loses samples from round to round, without a new
/// factorisation per round: one Cholesky factor of a base set B ⊇ F and, for the samples
/// R = B \ F removed since, the Schur complement in the inverse. With Z = K_BB⁻¹ E_R and
/// S = Z_R = (K_BB⁻¹)_RR, x̂ = K_BB⁻¹ b̂ − Z S⁻¹ (K_BB⁻¹ b̂)_R (b̂: b with zeros on R) is zero
/// on R, and its rows on F solve K_FF x = b. A removal costs 2|B|² flops per sample against
/// |F|³/3 for a new factor, so past [`REMOVED_BEFORE_REFACTOR`] of B the system is factored
/// again.
struct FreeSystem {
    /// The factored set (local indices of the working set).
    base: Vec<usize>,
    /// K_BB plus the ridge, factored.
    chol: Llt<f64>,
    /// Per position of `base`: still in F.
    alive: Vec<bool>,
    /// The removed positions, in the order of `z`'s columns.
    removed: Vec<usize>,
    /// K_BB⁻¹ E_R, one column per removed position.
    z: Mat<f64>,
}

/// The share of the base set that may be removed before the system is factored again.
const REMOVED_BEFORE_REFACTOR: f64 = 1.0 / 8.0;

impl FreeSystem {
    /// Factors K_FF (plus the ridge) of `free`; `None` if it is not positive definite.
    fn factor(k: &DenseKernel, free: &[usize]) -> Option<Self> {
        let f = free.len();
        // Column b of K_FF is row free[b] of the symmetric kernel, read contiguously.
        let mut m = Mat::<f64>::from_fn(f, f, |a, b| f64::from(k.row(free[b])[free[a]]));
        let ridge = RIDGE * (0..f).map(|a| m[(a, a)]).sum::<f64>() / f as f64;
        for a in 0..f {
            m[(a, a)] += ridge;
        }
        let chol = m.llt(Side::Lower).ok()?;
        Some(FreeSystem {
            base: free.to_vec(),
            chol,
            alive: vec![true; f],
            removed: Vec::new(),
            z: Mat::zeros(f, 0),
        })
    }

    /// Removes base positions from F; false when so many are removed that the system
    /// should be factored again.
    fn remove(&mut self, positions: &[usize]) -> bool {
        let (b, r) = (self.base.len(), self.removed.len());
        if (r + positions.len()) as f64 > REMOVED_BEFORE_REFACTOR * b as f64 {
            return false;
        }
        let mut e = Mat::<f64>::from_fn(b, positions.len(), |i, j| {
            if i == positions[j] {
                1.0
            } else {
                0.0
            }
        });
        self.chol.solve_in_place(e.as_mut());
        let old = std::mem::replace(&mut self.z, Mat::zeros(0, 0));
        self.z = Mat::from_fn(b, r + positions.len(), |i, j| {
            if j < r {
                old[(i, j)]
            } else {
                e[(i, j - r)]
            }
        });
        for &p in positions {
            self.alive[p] = false;
            self.removed.push(p);
        }
        true
    }

    /// x̂ for the right-hand sides `rhs` (one row per base position, zero on the removed
    /// ones); `None` if the Schur complement is not positive definite.
    fn solve(&self, mut rhs: Mat<f64>) -> Option<Mat<f64>> {
        self.chol.solve_in_place(rhs.as_mut());
        let r = self.removed.len();
        if r == 0 {
            return Some(rhs);
        }
        let s = Mat::<f64>::from_fn(r, r, |i, j| self.z[(self.removed[i], j)]);
        let schur = s.llt(Side::Lower).ok()?;
        let mut w = Mat::<f64>::from_fn(r, rhs.ncols(), |i, col| rhs[(self.removed[i], col)]);
        schur.solve_in_place(w.as_mut());
        Some(&rhs - &self.z * &w)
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
        // The factored system of the free set; rounds that only remove samples update it.
        let mut system: Option<FreeSystem> = None;
        for _ in 0..ROUNDS {
            let f = free.len();
            if f < 2 {
                break;
            }
            if system.is_none() {
                system = FreeSystem::factor(k, &free);
            }
            let Some(sys) = system.as_ref() else {
                break;
            };
            // Two right-hand sides, solved together: the free samples' yG after the bounded
            // ones' moves, and ones (zero on the samples the system has removed).
            let rhs = Mat::<f64>::from_fn(sys.base.len(), 2, |a, col| {
                if !sys.alive[a] {
                    return 0.0;
                }
                if col == 1 {
                    return 1.0;
                }
                let l = sys.base[a];
                let row = k.row(l);
                self.yg[l]
                    + bounded
                        .iter()
                        .map(|&(t, d)| d * f64::from(row[t]))
                        .sum::<f64>()
            });
            let Some(x) = sys.solve(rhs) else {
                break;
            };
            // The free samples, in order, are the system's live positions.
            let live: Vec<usize> = (0..sys.base.len()).filter(|&a| sys.alive[a]).collect();
            let (u, v) = (x.col(0), x.col(1));
            let balance = -bounded.iter().map(|&(_, d)| d).sum::<f64>();
            let rho = (balance + live.iter().map(|&a| u[a]).sum::<f64>())
                / live.iter().map(|&a| v[a]).sum::<f64>();
            let delta: Vec<f64> = live.iter().map(|&a| rho * v[a] - u[a]).collect();
            if !delta.iter().all(|d| d.is_finite()) {
                break;
            }
            moves.clone_from(&bounded);
            moves.extend(free.iter().copied().zip(delta.iter().copied()));
            let mut inside = Vec::with_capacity(f);
            let mut out = Vec::new();
            let mut out_positions = Vec::new();
            for (a, &l) in free.iter().enumerate() {
                let to = self.alpha[l] + self.y[l] * delta[a];
                if to < 0.0 {
                    out.push((l, -self.y[l] * self.alpha[l]));
                    out_positions.push(live[a]);
                } else if to > c {
                    out.push((l, self.y[l] * (c - self.alpha[l])));
                    out_positions.push(live[a]);
                } else {
                    inside.push(l);
                }
            }
            if out.is_empty() {
                break;
            }
            bounded.extend(out);
            free = inside;
            if let Some(sys) = system.as_mut() {
                if !sys.remove(&out_positions) {
                    system = None;
                }
            }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A kernel of scattered points in three dimensions (deterministic), as `DenseKernel`.
    fn kernel(n: usize, gamma: f64) -> DenseKernel {
        let pts: Vec<[f64; 3]> = (0..n)
            .map(|i| {
                let h = |m: usize| ((i * m + 17) % 101) as f64 / 10.0;
                [h(37), h(59), h(83)]
            })
            .collect();
        let mut data = Vec::with_capacity(n * n);
        for a in &pts {
            for b in &pts {
                let d: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
                data.push((-gamma * d).exp() as f32);
            }
        }
        DenseKernel { n, data }
    }

    #[test]
    fn removing_samples_solves_what_a_fresh_factor_of_the_rest_solves() {
        let k = kernel(60, 0.05);
        let free: Vec<usize> = (0..60).filter(|i| i % 5 != 0).collect();
        let mut sys = FreeSystem::factor(&k, &free).expect("positive definite");
        // Two removals (positions of `free`), as two rounds would make them.
        assert!(sys.remove(&[3, 10]));
        assert!(sys.remove(&[0, 20, 41]));
        let rest: Vec<usize> = (0..free.len())
            .filter(|&a| sys.alive[a])
            .map(|a| free[a])
            .collect();
        assert_eq!(rest.len(), free.len() - 5);
        let b = |l: usize, col: usize| if col == 0 { (l as f64).sin() } else { 1.0 };
        let rhs = Mat::<f64>::from_fn(free.len(), 2, |a, col| {
            if sys.alive[a] {
                b(free[a], col)
            } else {
                0.0
            }
        });
        let x = sys
            .solve(rhs)
            .expect("the Schur complement is positive definite");
        let fresh = FreeSystem::factor(&k, &rest).expect("positive definite");
        let y = fresh
            .solve(Mat::from_fn(rest.len(), 2, |a, col| b(rest[a], col)))
            .expect("no removals");
        let live: Vec<usize> = (0..free.len()).filter(|&a| sys.alive[a]).collect();
        for col in 0..2 {
            let scale = (0..rest.len())
                .map(|a| y[(a, col)].abs())
                .fold(0.0, f64::max);
            for (a, &p) in live.iter().enumerate() {
                assert!(
                    (x[(p, col)] - y[(a, col)]).abs() <= 1e-8 * scale,
                    "column {col}, sample {}: {} against {}",
                    rest[a],
                    x[(p, col)],
                    y[(a, col)]
                );
            }
            // Zero on the removed samples.
            for &p in &sys.removed {
                assert!(x[(p, col)].abs() <= 1e-8 * scale);
            }
        }
        // Past the share, the system asks to be factored again.
        let many: Vec<usize> = live.iter().copied().take(free.len() / 8).collect();
        assert!(!sys.remove(&many));
    }
}
