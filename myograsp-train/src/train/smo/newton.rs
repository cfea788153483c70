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
//! solved through a Cholesky factorisation (`faer`). A free sample that the step would carry
//! out of the box is put on the bound it crosses and the system is solved again without it,
//! for a few rounds. The last solved round's move (balanced, so yᵀα stays 0) is taken as far
//! as it lowers the dual objective and the box allows (an exact line search). SMO then
//! carries on from there, so its stopping rule, and the tolerance of the solution, are
//! unchanged: the steps change the path to the optimum, not where it ends.
//!
//! Between two steps, and from one C of a path to the next, the free set changes by a few
//! samples, so a step updates the last one's factor ([`FreeSystem::update`]: samples added
//! by bordering, removed through the Schur complement) instead of factoring again. Once the
//! free set stops changing, SMO only refines what a step solves at once, so the schedule
//! tries a step sooner then ([`QUIET_CHECKS`]).

use faer::Mat;

use super::free_system::FreeSystem;
use super::kernel::DenseKernel;
use super::scan::update_gradient;
use super::work::{in_low, in_up, Work};

/// Rounds of putting samples on their bounds and solving again.
const ROUNDS: usize = 8;

/// When to try a step: the solver's work since the last try (samples scanned), scaled by
/// the current factor, must exceed the step's cost (flops of a fresh factorisation and of
/// the gradient update; an update of the last factor costs less, which the schedule does not
/// count). The factor is [`FACTOR_AFTER_SUCCESS`] after a step that was kept, and halves
/// (down to [`FACTOR_MIN`]) after each one that was not, so a solver whose free set is still
/// moving pays little for the tries. A free set that has stopped changing
/// ([`QUIET_CHECKS`]) is what a step solves exactly, so then a step is tried at
/// [`QUIET_FACTOR`].
pub(super) struct Schedule {
    work: f64,
    factor: f64,
    /// Samples that entered or left the free set since the last check.
    crossings: usize,
    /// Consecutive checks with at most one crossing.
    quiet: usize,
    /// The last step's system, which the next one updates if it can.
    system: Option<FreeSystem>,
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
/// Checks (one per shrinking pass) in a row with at most one sample entering or leaving the
/// free set, after which the set counts as settled.
const QUIET_CHECKS: usize = 2;
/// The schedule's factor while the free set is settled. Measured (2026-12-17) on the pooled
/// fold above (γ = 2^−9, 2^−7): 120 s without the rule, 105 s with it (107 s at 4 checks),
/// 92 s once steps also update the last factor and carry it from C to C.
const QUIET_FACTOR: f64 = 256.0;

impl Schedule {
    /// A schedule starting from the system `carry` holds (from the solve the current one is
    /// warm-started from), if any.
    pub(super) fn new(carry: &Carry) -> Self {
        Schedule {
            work: 0.0,
            factor: FACTOR_AFTER_SUCCESS,
            crossings: 0,
            quiet: 0,
            system: carry.take(),
            taken: 0,
        }
    }

    /// The last step's system, for the next solve of the path.
    pub(super) fn into_carry(self) -> Carry {
        Carry(std::sync::Mutex::new(self.system))
    }

    /// Counts one SMO iteration over `active` samples, `crossed` of which entered or left
    /// the free set.
    pub(super) fn iterated(&mut self, active: usize, crossed: usize) {
        self.work += active as f64;
        self.crossings += crossed;
    }

    /// Tries a step on `w` if the work since the last try pays for it.
    pub(super) fn maybe_step(&mut self, w: &mut Work<'_>, full: &DenseKernel, c: f64) {
        self.quiet = if self.crossings <= 1 {
            self.quiet + 1
        } else {
            0
        };
        self.crossings = 0;
        let f = w.free_count(c) as f64;
        let cost = f * f * f / 3.0 + f * w.len() as f64;
        let settled = self.quiet >= QUIET_CHECKS && self.work * QUIET_FACTOR >= cost;
        if f < 2.0 || !(settled || self.work * self.factor >= cost) {
            return;
        }
        self.work = 0.0;
        self.quiet = 0;
        if w.newton(c, full, &mut self.system) {
            self.taken += 1;
            self.factor = FACTOR_AFTER_SUCCESS;
        } else {
            self.factor = (self.factor / 2.0).max(FACTOR_MIN);
        }
    }
}

/// The factored system a solve ended with, handed to the solve warm-started from it (a
/// cache: a clone is empty, and it is taken once).
pub struct Carry(std::sync::Mutex<Option<FreeSystem>>);

impl Carry {
    /// No system.
    pub(super) fn empty() -> Self {
        Carry(std::sync::Mutex::new(None))
    }

    fn take(&self) -> Option<FreeSystem> {
        // A poisoned lock only means another thread panicked while holding the cache.
        self.0.lock().map_or(None, |mut s| s.take())
    }
}

impl Clone for Carry {
    fn clone(&self) -> Self {
        Carry::empty()
    }
}

impl std::fmt::Debug for Carry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Carry")
    }
}

impl Work<'_> {
    /// Active samples strictly inside the box.
    fn free_count(&self, c: f64) -> usize {
        (0..self.len())
            .filter(|&l| self.is_active[l] && self.alpha[l] > 0.0 && self.alpha[l] < c)
            .count()
    }

    /// The sample ids of the active samples strictly inside the box.
    fn free_ids(&self, c: f64) -> Vec<usize> {
        (0..self.len())
            .filter(|&l| self.is_active[l] && self.alpha[l] > 0.0 && self.alpha[l] < c)
            .map(|l| self.ids[l])
            .collect()
    }

    /// One Newton step on the active free samples (see the module doc), from the previous
    /// step's `system` when it can be updated; whether one was taken. `full` is the problem's
    /// whole kernel (the working set's may be a compacted copy); `system` is left holding the
    /// last round's system.
    fn newton(&mut self, c: f64, full: &DenseKernel, system: &mut Option<FreeSystem>) -> bool {
        let free_ids = self.free_ids(c);
        if free_ids.len() < 2 {
            return false;
        }
        let k = self.kernel.get();
        // The local index of each sample id.
        let mut local = vec![usize::MAX; full.len()];
        for (l, &g) in self.ids.iter().enumerate() {
            local[g] = l;
        }
        let mut sys = system
            .take()
            .and_then(|s| s.update(full, &free_ids))
            .or_else(|| FreeSystem::factor(full, &free_ids));
        // Samples put on a bound (local index), and their change of β; and per local index,
        // whether it is one of them.
        let mut bounded: Vec<(usize, f64)> = Vec::new();
        let mut on_bound = vec![false; self.len()];
        // The last solved round's whole move: the samples put on bounds before it, and its
        // step of the others (balanced: Σ Δβ = 0).
        let mut moves: Vec<(usize, f64)> = Vec::new();
        for _ in 0..ROUNDS {
            if sys.is_none() {
                // Too many changes for the last factor: the free samples not yet put on a
                // bound, afresh.
                let ids: Vec<usize> = free_ids
                    .iter()
                    .copied()
                    .filter(|&g| !on_bound[local[g]])
                    .collect();
                if ids.len() < 2 {
                    break;
                }
                sys = FreeSystem::factor(full, &ids);
            }
            let Some(s) = sys.as_ref() else {
                break;
            };
            // The free samples (local indices), in the order of the system's live positions.
            let live: Vec<usize> = (0..s.ids.len()).filter(|&a| s.alive[a]).collect();
            if live.len() < 2 {
                break;
            }
            let free: Vec<usize> = live.iter().map(|&a| local[s.ids[a]]).collect();
            // Two right-hand sides, solved together: the free samples' yG after the bounded
            // ones' moves, and ones (zero on the samples the system has removed).
            let mut rhs = Mat::<f64>::zeros(s.ids.len(), 2);
            for (&a, &l) in live.iter().zip(&free) {
                let row = k.row(l);
                rhs[(a, 0)] = self.yg[l]
                    + bounded
                        .iter()
                        .map(|&(t, d)| d * f64::from(row[t]))
                        .sum::<f64>();
                rhs[(a, 1)] = 1.0;
            }
            let Some(x) = s.solve(rhs) else {
                break;
            };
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
                }
            }
            if out.is_empty() {
                break;
            }
            for &(l, _) in &out {
                on_bound[l] = true;
            }
            bounded.extend(out);
            if let Some(s) = sys.as_mut() {
                if !s.remove(&out_positions) {
                    sys = None;
                }
            }
        }
        *system = sys;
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

    #[test]
    fn an_updated_system_solves_what_a_fresh_factor_of_the_new_set_solves() {
        let k = kernel(60, 0.05);
        let first: Vec<usize> = (0..60).filter(|i| i % 5 != 0).collect();
        let sys = FreeSystem::factor(&k, &first).expect("positive definite");
        // Three samples leave the free set, three join it (a step later).
        let mut next: Vec<usize> = first
            .iter()
            .copied()
            .filter(|i| ![1, 7, 33].contains(i))
            .collect();
        next.extend([0, 5, 10]);
        let sys = sys.update(&k, &next).expect("a small change is an update");
        assert_eq!(sys.ids.len(), first.len() + 3);
        let b = |g: usize, col: usize| if col == 0 { (g as f64).cos() } else { 1.0 };
        let rhs = Mat::<f64>::from_fn(sys.ids.len(), 2, |a, col| {
            if sys.alive[a] {
                b(sys.ids[a], col)
            } else {
                0.0
            }
        });
        let x = sys.solve(rhs).expect("positive definite");
        let fresh = FreeSystem::factor(&k, &next).expect("positive definite");
        let y = fresh
            .solve(Mat::from_fn(next.len(), 2, |a, col| b(next[a], col)))
            .expect("no changes");
        for col in 0..2 {
            let scale = (0..next.len())
                .map(|a| y[(a, col)].abs())
                .fold(0.0, f64::max);
            for (a, &g) in next.iter().enumerate() {
                let p = sys.ids.iter().position(|&h| h == g).expect("in the system");
                assert!(sys.alive[p], "sample {g} is free");
                assert!(
                    (x[(p, col)] - y[(a, col)]).abs() <= 1e-8 * scale,
                    "column {col}, sample {g}: {} against {}",
                    x[(p, col)],
                    y[(a, col)]
                );
            }
            for &p in &sys.removed {
                assert!(x[(p, col)].abs() <= 1e-8 * scale);
            }
        }
        // A set that changed by more than the share is factored again.
        let other: Vec<usize> = (0..60).filter(|i| i % 5 != 1).collect();
        assert!(sys.update(&k, &other).is_none());
    }
}
