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

/// K_FF x = b for a free set F that changes by a few samples from round to round and from
/// step to step, without a new factorisation each time. One Cholesky factor of a base set B,
/// bordered by the samples A added since (S_A = K_AA − K_AB K_BB⁻¹ K_BA, factored), solves
/// on P = B ∪ A; the samples R ⊂ P removed since are taken out through the Schur complement
/// in the inverse: with Z = K_PP⁻¹ E_R and S = Z_R = (K_PP⁻¹)_RR,
/// x̂ = K_PP⁻¹ b̂ − Z S⁻¹ (K_PP⁻¹ b̂)_R (b̂: b with zeros on R) is zero on R, and its rows on
/// F solve K_FF x = b. Each added or removed sample costs 2|B|² flops against |B|³/3 for a
/// new factor, so past [`CHANGED_BEFORE_REFACTOR`] of B the system is factored again.
///
/// Positions hold sample ids (the working set's `ids`), and the entries come from the
/// problem's whole kernel, so a system outlives the working set's compactions and, through
/// [`Carry`], the solve: the next C of a path starts from the free set this one ended on.
struct FreeSystem {
    /// The samples of the positions: the base's, then the added ones.
    ids: Vec<usize>,
    /// How many positions the base has.
    base: usize,
    /// K_BB plus the ridge, factored.
    chol: Llt<f64>,
    /// The ridge added to the diagonal.
    ridge: f64,
    /// K_BA (base × added) and K_BB⁻¹ K_BA.
    k_ba: Mat<f64>,
    w: Mat<f64>,
    /// S_A plus the ridge, factored; `None` when nothing was added.
    added: Option<Llt<f64>>,
    /// Per position: still in F.
    alive: Vec<bool>,
    /// The removed positions, in the order of `z`'s columns.
    removed: Vec<usize>,
    /// K_PP⁻¹ E_R, one column per removed position.
    z: Mat<f64>,
}

/// How a free set differs from a system's.
struct Change {
    /// Sample ids in the set and not in the system.
    joined: Vec<usize>,
    /// Positions of the system whose samples are not in the set.
    left: Vec<usize>,
}

/// The share of the base that may be added and removed before the system is factored again.
const CHANGED_BEFORE_REFACTOR: f64 = 1.0 / 8.0;

impl FreeSystem {
    /// Factors K_FF (plus the ridge) of the samples `free`; `None` if it is not positive
    /// definite.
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
            ids: free.to_vec(),
            base: f,
            chol,
            ridge,
            k_ba: Mat::zeros(f, 0),
            w: Mat::zeros(f, 0),
            added: None,
            alive: vec![true; f],
            removed: Vec::new(),
            z: Mat::zeros(f, 0),
        })
    }

    /// The system for a new free set `free` (sample ids of the whole kernel `k`), from this
    /// one: the samples that left are removed, the ones that joined added. `None` when the
    /// set changed too much: factor it again.
    fn update(mut self, k: &DenseKernel, free: &[usize]) -> Option<Self> {
        let Change { joined, left } = self.change_to(k.len(), free)?;
        if !self.updatable(joined.len() + left.len()) {
            return None;
        }
        if !joined.is_empty() {
            self.ids.extend(joined);
            let (b, a) = (self.base, self.ids.len() - self.base);
            let ids = &self.ids;
            self.k_ba = Mat::from_fn(b, a, |i, j| f64::from(k.row(ids[b + j])[ids[i]]));
            let mut w = self.k_ba.clone();
            self.chol.solve_in_place(w.as_mut());
            let cross = self.k_ba.transpose() * &w;
            let s = Mat::<f64>::from_fn(a, a, |i, j| {
                let diag = if i == j { self.ridge } else { 0.0 };
                f64::from(k.row(ids[b + j])[ids[b + i]]) + diag - cross[(i, j)]
            });
            self.added = Some(s.llt(Side::Lower).ok()?);
            self.w = w;
        }
        self.alive = vec![true; self.ids.len()];
        self.removed.clear();
        self.z = Mat::zeros(self.ids.len(), 0);
        if !left.is_empty() && !self.remove(&left) {
            return None;
        }
        Some(self)
    }

    /// How `free` (sample ids below `n`) differs from this system's set: `None` if an id is
    /// out of range.
    fn change_to(&self, n: usize, free: &[usize]) -> Option<Change> {
        if self.ids.iter().chain(free).any(|&g| g >= n) {
            return None;
        }
        let mut in_free = vec![false; n];
        for &g in free {
            in_free[g] = true;
        }
        let mut known = vec![false; n];
        for &g in &self.ids {
            known[g] = true;
        }
        Some(Change {
            joined: free.iter().copied().filter(|&g| !known[g]).collect(),
            left: (0..self.ids.len())
                .filter(|&p| !in_free[self.ids[p]])
                .collect(),
        })
    }

    /// Whether `changed` more samples, beside those already added, are few enough to update.
    fn updatable(&self, changed: usize) -> bool {
        (self.ids.len() - self.base + changed) as f64 <= CHANGED_BEFORE_REFACTOR * self.base as f64
    }

    /// K_PP⁻¹ `rhs` (one row per position), by the base's factor and the added border.
    fn solve_all(&self, rhs: Mat<f64>) -> Mat<f64> {
        let b = self.base;
        let Some(added) = &self.added else {
            let mut x = rhs;
            self.chol.solve_in_place(x.as_mut());
            return x;
        };
        let a = self.ids.len() - b;
        let cols = rhs.ncols();
        let mut y = Mat::<f64>::from_fn(b, cols, |i, j| rhs[(i, j)]);
        self.chol.solve_in_place(y.as_mut());
        let cross = self.k_ba.transpose() * &y;
        let mut xa = Mat::<f64>::from_fn(a, cols, |i, j| rhs[(b + i, j)] - cross[(i, j)]);
        added.solve_in_place(xa.as_mut());
        let xb = &y - &self.w * &xa;
        Mat::from_fn(
            b + a,
            cols,
            |i, j| if i < b { xb[(i, j)] } else { xa[(i - b, j)] },
        )
    }

    /// Removes positions from F; false when so many are changed that the system should be
    /// factored again.
    fn remove(&mut self, positions: &[usize]) -> bool {
        let (p, r) = (self.ids.len(), self.removed.len());
        if !self.updatable(r + positions.len()) {
            return false;
        }
        let e = Mat::<f64>::from_fn(p, positions.len(), |i, j| {
            if i == positions[j] {
                1.0
            } else {
                0.0
            }
        });
        let e = self.solve_all(e);
        let old = std::mem::replace(&mut self.z, Mat::zeros(0, 0));
        self.z = Mat::from_fn(p, r + positions.len(), |i, j| {
            if j < r {
                old[(i, j)]
            } else {
                e[(i, j - r)]
            }
        });
        for &q in positions {
            self.alive[q] = false;
            self.removed.push(q);
        }
        true
    }

    /// x̂ for the right-hand sides `rhs` (one row per position, zero on the removed ones);
    /// `None` if the Schur complement is not positive definite.
    fn solve(&self, rhs: Mat<f64>) -> Option<Mat<f64>> {
        let x = self.solve_all(rhs);
        let r = self.removed.len();
        if r == 0 {
            return Some(x);
        }
        let s = Mat::<f64>::from_fn(r, r, |i, j| self.z[(self.removed[i], j)]);
        let schur = s.llt(Side::Lower).ok()?;
        let mut w = Mat::<f64>::from_fn(r, x.ncols(), |i, col| x[(self.removed[i], col)]);
        schur.solve_in_place(w.as_mut());
        Some(&x - &self.z * &w)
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
