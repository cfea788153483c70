//! The Newton step's linear system on the free multipliers, K_FF x = b, kept factored
//! (`faer`'s Cholesky) while the free set changes by a few samples from step to step.

use faer::linalg::solvers::{Llt, Solve};
use faer::{Mat, Side};

use super::kernel::DenseKernel;

/// Added to the diagonal of K_FF, relative to its mean: ten times the relative rounding of
/// the `f32` kernel, so the factorisation does not fail on a matrix that is singular only
/// by rounding, and small enough not to damp the step (1e-4 did, measured on UCI).
pub(super) const RIDGE: f64 = 1e-6;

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
pub(super) struct FreeSystem {
    /// The samples of the positions: the base's, then the added ones.
    pub(super) ids: Vec<usize>,
    /// How many positions the base has.
    pub(super) base: usize,
    /// K_BB plus the ridge, factored.
    pub(super) chol: Llt<f64>,
    /// The ridge added to the diagonal.
    pub(super) ridge: f64,
    /// K_BA (base × added) and K_BB⁻¹ K_BA.
    pub(super) k_ba: Mat<f64>,
    pub(super) w: Mat<f64>,
    /// S_A plus the ridge, factored; `None` when nothing was added.
    pub(super) added: Option<Llt<f64>>,
    /// Per position: still in F.
    pub(super) alive: Vec<bool>,
    /// The removed positions, in the order of `z`'s columns.
    pub(super) removed: Vec<usize>,
    /// K_PP⁻¹ E_R, one column per removed position.
    pub(super) z: Mat<f64>,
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
    pub(super) fn factor(k: &DenseKernel, free: &[usize]) -> Option<Self> {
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
    pub(super) fn update(mut self, k: &DenseKernel, free: &[usize]) -> Option<Self> {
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
    pub(super) fn remove(&mut self, positions: &[usize]) -> bool {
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
    pub(super) fn solve(&self, rhs: Mat<f64>) -> Option<Mat<f64>> {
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
