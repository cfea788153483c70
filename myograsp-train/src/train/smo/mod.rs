//! A binary C-SVC solver: sequential minimal optimisation with libsvm's second-order
//! working-set selection (Fan, Chen & Lin 2005) and shrinking, on a precomputed dense
//! kernel. Taking the kernel as an argument is what lets a grid search compute it once per
//! γ and fold and reuse it for every C and class pair, and accepting a starting α is what
//! lets C be walked upwards with warm starts (α feasible for C is feasible for any C' ≥ C).

mod kernel;
mod newton;
mod scan;

pub use kernel::{DenseKernel, Distances};

use crate::isa::Isa;
use scan::{scan_low, scan_up, update_gradient, Diagonal};

/// Solver settings.
#[derive(Clone, Copy, Debug)]
pub struct SmoParams {
    /// Box constraint.
    pub c: f64,
    /// Stopping tolerance on the maximal KKT violation (libsvm's default 1e-3).
    pub eps: f64,
    /// Iteration cap; reaching it is reported in [`SmoSolution::converged`].
    pub max_iter: usize,
    /// libsvm's shrinking heuristic: same optimum and stopping rule, fewer operations.
    pub shrinking: bool,
    /// Newton steps on the free multipliers between iterations (`smo::newton`): same optimum
    /// and stopping rule, far fewer iterations at large C.
    pub newton: bool,
}

/// The dual solution.
#[derive(Clone, Debug)]
pub struct SmoSolution {
    /// α ≥ 0 per training sample (the signed coefficient is y·α).
    pub alpha: Vec<f64>,
    /// Bias: the decision function is Σ yᵢαᵢK(xᵢ, x) − ρ.
    pub rho: f64,
    /// Iterations taken.
    pub iterations: usize,
    /// False when `max_iter` stopped the solver before the tolerance was met.
    pub converged: bool,
    /// Times the working set was compacted to the active samples (a diagnostic).
    pub compactions: usize,
    /// Newton steps taken (a diagnostic).
    pub newton_steps: usize,
    /// The C it was solved at.
    pub c: f64,
    /// y ∘ (Qα − e) at `alpha`, every sample's (what [`solve_from`] starts from).
    pub yg: Vec<f64>,
    /// The last Newton step's factored system, which [`solve_from`] starts from.
    newton: newton::Carry,
}

const TAU: f64 = 1e-12;

/// Σ aᵢbᵢ with `a` in `f32`, accumulated in `f64` in eight independent lanes (so the
/// compiler can vectorise it; the order of the additions differs from a plain loop's).
fn dot_f32_f64(a: &[f32], b: &[f64]) -> f64 {
    const L: usize = 8;
    let mut acc = [0f64; L];
    let (ah, at) = a.split_at(a.len() / L * L);
    let (bh, bt) = b.split_at(ah.len().min(b.len()));
    for (ac, bc) in ah.chunks_exact(L).zip(bh.chunks_exact(L)) {
        for l in 0..L {
            acc[l] += f64::from(ac[l]) * bc[l];
        }
    }
    let tail: f64 = at.iter().zip(bt).map(|(&x, &y)| f64::from(x) * y).sum();
    acc.iter().sum::<f64>() + tail
}

/// Solves min ½αᵀQα − eᵀα, 0 ≤ α ≤ C, yᵀα = 0, with Q = (yᵢyⱼKᵢⱼ). `y` holds ±1.
/// `warm` is a starting α (clipped to [0, C]; it must satisfy yᵀα = 0, as the α of the same
/// problem at a smaller C does).
///
/// Internally the solver tracks yG (y times the dual gradient) rather than G: with
/// y² = 1 the gradient update becomes yGₜ += Δᵢ Kᵢₜ + Δⱼ Kⱼₜ for every t, and both
/// working-set scans become branch-free loops over arrays.
///
/// Shrinking (libsvm's heuristic): every `SHRINK_EVERY` iterations, samples at a bound that
/// cannot be part of a violating pair leave the active set: the scans no longer consider
/// them. The solver runs on a working set (all samples, or a compacted subset with its own
/// copy of the kernel) that holds the active samples: once they are fewer than ¾ of it, they
/// become the working set. Scans and gradient updates run contiguously over the working set
/// (inactive samples are masked, and their gradients kept exact), and a compacted kernel is
/// small enough to stay in cache where the full one of a pooled problem is not. Gradients
/// outside the working set go stale and are rebuilt from the kernel rows before the solution
/// is declared optimal, so shrinking changes the speed, never the stopping criterion.
pub fn solve(k: &DenseKernel, y: &[f64], p: SmoParams, warm: Option<&[f64]>) -> SmoSolution {
    solve_inner(k, y, p, warm, None, &newton::Carry::empty())
}

/// [`solve`] warm-started from `prev`, a solution of the same problem (same kernel and
/// labels) at a C no larger: its α is feasible as it stands, and its gradient is reused
/// instead of recomputed from the kernel (O(n · support vectors) saved per solve of a C
/// path). α scaled by C / C_prev is feasible too (the bounds scale, yᵀα stays 0) and its
/// gradient follows in O(n): yG = s·(yG_prev + y) − y. The start with the lower dual
/// objective is taken (the scaled one keeps the multipliers at the old bound at the new one,
/// which is where most of them end at large C).
pub fn solve_from(k: &DenseKernel, y: &[f64], p: SmoParams, prev: &SmoSolution) -> SmoSolution {
    let s = p.c / prev.c;
    if s > 1.0 && s.is_finite() && prev.alpha.len() == y.len() && prev.yg.len() == y.len() {
        // ½αᵀQα − eᵀα = ½ Σ αᵢ (yᵢ·yGᵢ − 1), since yᵢ·yGᵢ = (Qα)ᵢ − 1.
        let objective = |alpha: &[f64], yg: &[f64]| -> f64 {
            0.5 * alpha
                .iter()
                .zip(yg)
                .zip(y)
                .map(|((a, g), y)| a * (y * g - 1.0))
                .sum::<f64>()
        };
        let alpha: Vec<f64> = prev
            .alpha
            .iter()
            .map(|&a| if a >= prev.c { p.c } else { (a * s).min(p.c) })
            .collect();
        let yg: Vec<f64> = prev
            .yg
            .iter()
            .zip(y)
            .map(|(g, y)| s * (g + y) - y)
            .collect();
        if objective(&alpha, &yg) < objective(&prev.alpha, &prev.yg) {
            return solve_inner(k, y, p, Some(&alpha), Some(&yg), &prev.newton);
        }
    }
    solve_inner(k, y, p, Some(&prev.alpha), Some(&prev.yg), &prev.newton)
}

fn solve_inner(
    k: &DenseKernel,
    y: &[f64],
    p: SmoParams,
    warm: Option<&[f64]>,
    warm_yg: Option<&[f64]>,
    carry: &newton::Carry,
) -> SmoSolution {
    let n = k.len();
    let c = p.c;
    let mut alpha: Vec<f64> = match warm {
        Some(w) if w.len() == n => w.iter().map(|a| a.clamp(0.0, c)).collect(),
        _ => vec![0.0; n],
    };
    // The given gradient holds only if clamping left α as it was.
    let unchanged = warm.is_some_and(|w| w.len() == n && w.iter().zip(&alpha).all(|(a, b)| a == b));
    // yG = y ∘ (Qα − e) = K(y∘α) − y.
    let mut yg: Vec<f64> = match warm_yg {
        Some(g) if unchanged && g.len() == n => g.to_vec(),
        _ => {
            let mut yg: Vec<f64> = y.iter().map(|v| -v).collect();
            for j in 0..n {
                if alpha[j] > 0.0 {
                    let row = k.row(j);
                    let aj = alpha[j] * y[j];
                    for (g, &kv) in yg.iter_mut().zip(row) {
                        *g += aj * kv as f64;
                    }
                }
            }
            yg
        }
    };
    let mut iterations = 0;
    let mut converged = false;
    let mut w = Work::full(k, y, &alpha, &yg, c);
    let mut compactions = 0;
    let mut unshrunk = false;
    let mut counter = SHRINK_EVERY.min(n).max(1);
    let mut newton = newton::Schedule::new(carry);
    let periodic = p.shrinking || p.newton;
    while iterations < p.max_iter {
        // (Counted only when something is periodic: otherwise it would run below zero.)
        if periodic && counter > 0 {
            counter -= 1;
        }
        if p.newton {
            newton.iterated(w.active, w.crossed);
        }
        let due = periodic && counter == 0;
        if due {
            counter = SHRINK_EVERY.min(n).max(1);
        }
        if due && p.shrinking {
            let (gmax1, gmax2) = w.violation();
            if !unshrunk && gmax1 + gmax2 <= p.eps * 10.0 {
                // Near the end: once, restore the whole problem, as libsvm does, so the final
                // iterations see every sample.
                unshrunk = true;
                if w.active < n {
                    w = w.unshrink(k, y, &mut alpha, &mut yg, c);
                }
            }
            w.shrink(gmax1, gmax2);
            if w.active * 4 < w.len() * 3 {
                w = w.compact(&mut alpha, &mut yg);
                compactions += 1;
            }
        }
        if due && p.newton {
            newton.maybe_step(&mut w, k, c);
        }
        let Some(pair) = w.select(p.eps) else {
            if w.active < n {
                // Optimal on the active set: check it on the whole problem.
                w = w.unshrink(k, y, &mut alpha, &mut yg, c);
                counter = 1;
                if let Some(pair) = w.select(p.eps) {
                    w.step(pair, c);
                    iterations += 1;
                    continue;
                }
            }
            converged = true;
            break;
        };
        iterations += 1;
        w.step(pair, c);
    }
    w.write_back(&mut alpha, &mut yg);
    if w.len() < n {
        w.rebuild_outside(k, y, &alpha, &mut yg);
    }
    w.recycle();
    // ρ: the average of yᵢGᵢ over free vectors, else the middle of the feasible interval.
    let (mut ub, mut lb, mut sum_free, mut n_free) = (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0);
    for t in 0..n {
        // y·G = y·(y·yG) = yG·y² … G = y·yG, so yᵢGᵢ = yGᵢ.
        let v = yg[t];
        let at_upper = alpha[t] >= c;
        let at_lower = alpha[t] <= 0.0;
        if at_upper {
            if y[t] < 0.0 {
                ub = ub.min(v);
            } else {
                lb = lb.max(v);
            }
        } else if at_lower {
            if y[t] > 0.0 {
                ub = ub.min(v);
            } else {
                lb = lb.max(v);
            }
        } else {
            n_free += 1;
            sum_free += v;
        }
    }
    let rho = if n_free > 0 {
        sum_free / n_free as f64
    } else if ub.is_finite() && lb.is_finite() {
        (ub + lb) / 2.0
    } else {
        0.0
    };
    SmoSolution {
        alpha,
        rho,
        iterations,
        converged,
        compactions,
        newton_steps: newton.taken,
        newton: newton.into_carry(),
        yg,
        c,
    }
}

/// Frees the kernel buffers every thread of the global pool keeps for reuse
/// ([`DenseKernel::recycle`], compactions): for the end of a search.
pub fn release_buffers() {
    rayon::broadcast(|_| {
        SPARE_KERNEL.take();
        kernel::release_spare();
    });
    SPARE_KERNEL.take();
    kernel::release_spare();
}

thread_local! {
    /// The buffer of the last compacted kernel this thread dropped.
    static SPARE_KERNEL: std::cell::Cell<Vec<f32>> = const { std::cell::Cell::new(Vec::new()) };
}

/// Iterations between two shrinking passes (libsvm's `min(l, 1000)`).
const SHRINK_EVERY: usize = 1000;

fn in_up(a: f64, y: f64, c: f64) -> bool {
    if y > 0.0 {
        a < c
    } else {
        a > 0.0
    }
}

fn in_low(a: f64, y: f64, c: f64) -> bool {
    if y > 0.0 {
        a > 0.0
    } else {
        a < c
    }
}

/// The kernel the solver iterates on: the caller's, or a compacted copy.
enum WorkKernel<'k> {
    Full(&'k DenseKernel),
    Compact(DenseKernel),
}

impl WorkKernel<'_> {
    fn get(&self) -> &DenseKernel {
        match self {
            WorkKernel::Full(k) => k,
            WorkKernel::Compact(k) => k,
        }
    }
}

/// The solver's state on its working set: `ids[l]` is the sample at local index `l`, and
/// every array is indexed locally.
struct Work<'k> {
    /// The instruction set of the scans, chosen once per solve.
    isa: Isa,
    ids: Vec<usize>,
    kernel: WorkKernel<'k>,
    y: Vec<f64>,
    alpha: Vec<f64>,
    yg: Vec<f64>,
    /// The kernel's diagonal, read once: reading it through the rows inside the selection
    /// loop would touch a new cache line per candidate.
    diag: Vec<f64>,
    /// The diagonal's one value when every sample has it (an RBF kernel's 1): the selection
    /// scan then reads nothing of it per sample.
    uniform_diag: Option<f64>,
    /// I_up (α can move in the +y direction) and I_low (in the −y direction).
    up: Vec<bool>,
    low: Vec<bool>,
    /// `up` and `low` of the active samples, false for the shrunk ones: what the scans see.
    sel_up: Vec<bool>,
    sel_low: Vec<bool>,
    /// Whether each sample is active, and how many are.
    is_active: Vec<bool>,
    active: usize,
    /// How many of the last step's pair entered or left the free set.
    crossed: usize,
}

impl<'k> Work<'k> {
    /// Every sample, active, on the caller's kernel.
    fn full(k: &'k DenseKernel, y: &[f64], alpha: &[f64], yg: &[f64], c: f64) -> Self {
        let n = k.len();
        let up: Vec<bool> = alpha.iter().zip(y).map(|(&a, &y)| in_up(a, y, c)).collect();
        let low: Vec<bool> = alpha
            .iter()
            .zip(y)
            .map(|(&a, &y)| in_low(a, y, c))
            .collect();
        let diag: Vec<f64> = (0..n).map(|t| k.row(t)[t] as f64).collect();
        let uniform_diag = diag
            .first()
            .copied()
            .filter(|&d0| diag.iter().all(|&d| d == d0));
        Work {
            isa: Isa::detect(),
            ids: (0..n).collect(),
            kernel: WorkKernel::Full(k),
            y: y.to_vec(),
            alpha: alpha.to_vec(),
            yg: yg.to_vec(),
            diag,
            uniform_diag,
            sel_up: up.clone(),
            sel_low: low.clone(),
            up,
            low,
            is_active: vec![true; n],
            active: n,
            crossed: 0,
        }
    }

    fn len(&self) -> usize {
        self.ids.len()
    }

    fn kernel(&self) -> &DenseKernel {
        self.kernel.get()
    }

    /// Copies α and yG of the working set into the problem's arrays.
    fn write_back(&self, alpha: &mut [f64], yg: &mut [f64]) {
        for (l, &g) in self.ids.iter().enumerate() {
            alpha[g] = self.alpha[l];
            yg[g] = self.yg[l];
        }
    }

    /// Rebuilds yG of the samples outside the working set from the rows of `k` (`alpha`
    /// must be current): yGₜ = Σⱼ yⱼαⱼKₜⱼ − yₜ, rows being symmetric.
    fn rebuild_outside(&self, k: &DenseKernel, y: &[f64], alpha: &[f64], yg: &mut [f64]) {
        let n = yg.len();
        let mut inside = vec![false; n];
        for &g in &self.ids {
            inside[g] = true;
        }
        let ay: Vec<f64> = alpha.iter().zip(y).map(|(a, y)| a * y).collect();
        for t in (0..n).filter(|&t| !inside[t]) {
            yg[t] = dot_f32_f64(k.row(t), &ay) - y[t];
        }
    }

    /// The active samples become the working set, with a copy of their kernel: made in
    /// place from a compacted one, and into this thread's spare buffer from the caller's
    /// (a pooled problem compacts thousands of times, and fresh pages for each copy cost
    /// more than the copy).
    fn compact(self, alpha: &mut [f64], yg: &mut [f64]) -> Self {
        self.write_back(alpha, yg);
        let keep: Vec<usize> = (0..self.len()).filter(|&l| self.is_active[l]).collect();
        let m = keep.len();
        let pick = |v: &[f64]| keep.iter().map(|&l| v[l]).collect::<Vec<f64>>();
        let pick_b = |v: &[bool]| keep.iter().map(|&l| v[l]).collect::<Vec<bool>>();
        let ids = keep.iter().map(|&l| self.ids[l]).collect();
        let (y, alpha, yg, diag) = (
            pick(&self.y),
            pick(&self.alpha),
            pick(&self.yg),
            pick(&self.diag),
        );
        let (up, low) = (pick_b(&self.up), pick_b(&self.low));
        let (sel_up, sel_low) = (pick_b(&self.sel_up), pick_b(&self.sel_low));
        let data = match self.kernel {
            WorkKernel::Compact(DenseKernel { n, mut data }) => {
                // Entry (r, c) moves from (keep[r], keep[c]): to an index no larger than its
                // own, and after every entry before it was read, since `keep` ascends.
                for (r, &a) in keep.iter().enumerate() {
                    for (col, &b) in keep.iter().enumerate() {
                        data[r * m + col] = data[a * n + b];
                    }
                }
                data.truncate(m * m);
                data
            }
            WorkKernel::Full(k) => {
                let mut data = SPARE_KERNEL.take();
                data.clear();
                data.reserve(m * m);
                for &a in &keep {
                    let src = k.row(a);
                    data.extend(keep.iter().map(|&b| src[b]));
                }
                data
            }
        };
        Work {
            isa: self.isa,
            ids,
            kernel: WorkKernel::Compact(DenseKernel { n: m, data }),
            y,
            alpha,
            yg,
            diag,
            uniform_diag: self.uniform_diag,
            up,
            low,
            sel_up,
            sel_low,
            is_active: vec![true; m],
            active: m,
            crossed: 0,
        }
    }

    /// Gives a compacted kernel's buffer to this thread's spare, for the next compaction.
    fn recycle(self) {
        if let WorkKernel::Compact(k) = self.kernel {
            kernel::keep_larger(&SPARE_KERNEL, k.data);
        }
    }

    /// Back to every sample, active, on the caller's kernel `k`, with the gradients of the
    /// samples outside the working set rebuilt.
    fn unshrink(
        self,
        k: &'k DenseKernel,
        y: &[f64],
        alpha: &mut [f64],
        yg: &mut [f64],
        c: f64,
    ) -> Self {
        self.write_back(alpha, yg);
        self.rebuild_outside(k, y, alpha, yg);
        self.recycle();
        Work::full(k, y, alpha, yg, c)
    }

    /// The maximal violations over the active samples: max −yG over I_up, max yG over I_low.
    fn violation(&self) -> (f64, f64) {
        let (mut gmax1, mut gmax2) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        for ((&g, &u), &l) in self.yg.iter().zip(&self.sel_up).zip(&self.sel_low) {
            if u {
                gmax1 = gmax1.max(-g);
            }
            if l {
                gmax2 = gmax2.max(g);
            }
        }
        (gmax1, gmax2)
    }

    /// Deactivates the samples at a bound that cannot join a violating pair, given the
    /// maximal violations.
    fn shrink(&mut self, gmax1: f64, gmax2: f64) {
        for t in 0..self.len() {
            if !self.is_active[t] {
                continue;
            }
            // A sample only in I_low can only be j, which needs gmax1 + yGₜ > 0; one only in
            // I_up can only be i, which needs −yGₜ > −gmax2.
            let keep = match (self.up[t], self.low[t]) {
                (false, true) => -self.yg[t] <= gmax1,
                (true, false) => self.yg[t] <= gmax2,
                _ => true,
            };
            if !keep {
                self.is_active[t] = false;
                self.sel_up[t] = false;
                self.sel_low[t] = false;
                self.active -= 1;
            }
        }
    }

    /// WSS2 over the active samples: i maximises −yGᵢ over I_up; j over I_low maximises the
    /// second-order gain (gmax + yGⱼ)² / ‖φᵢ − φⱼ‖², the curvature Kᵢᵢ + Kⱼⱼ − 2Kᵢⱼ being
    /// independent of the labels. `None` when the maximal violation is below `eps`. Ties go
    /// to the later sample.
    fn select(&self, eps: f64) -> Option<(usize, usize)> {
        let (yg, up, low, diag) = (&self.yg, &self.sel_up, &self.sel_low, &self.diag);
        let (gmax, i) = scan_up(self.isa, yg, up);
        if i == usize::MAX {
            return None;
        }
        let ki = &self.kernel().row(i)[..yg.len()];
        let d = match self.uniform_diag {
            Some(u) => Diagonal::All(u),
            None => Diagonal::Each(diag),
        };
        let (gmax2, j) = scan_low(self.isa, yg, low, d, ki, gmax, diag[i]);
        if gmax + gmax2 < eps || j == usize::MAX {
            return None;
        }
        Some((i, j))
    }

    /// One analytic two-variable step on (i, j), and the gradient update over the whole
    /// working set.
    fn step(&mut self, (i, j): (usize, usize), c: f64) {
        // The field, not `self.kernel()`: the arrays below are borrowed mutably alongside.
        let k = self.kernel.get();
        let (ki, kj) = (k.row(i), k.row(j));
        let (y, diag) = (&self.y, &self.diag);
        let alpha = &mut self.alpha;
        let yg = &mut self.yg;
        let yi = y[i];
        let (old_ai, old_aj) = (alpha[i], alpha[j]);
        let qij = yi * y[j] * ki[j] as f64;
        let (qii, qjj) = (diag[i], diag[j]);
        let (gi, gj) = (yg[i] * yi, yg[j] * y[j]);
        let (mut ai, mut aj) = (old_ai, old_aj);
        if yi != y[j] {
            let quad = (qii + qjj + 2.0 * qij).max(TAU);
            let delta = (-gi - gj) / quad;
            let diff = ai - aj;
            ai += delta;
            aj += delta;
            if diff > 0.0 {
                if aj < 0.0 {
                    aj = 0.0;
                    ai = diff;
                }
            } else if ai < 0.0 {
                ai = 0.0;
                aj = -diff;
            }
            if diff > 0.0 {
                if ai > c {
                    ai = c;
                    aj = c - diff;
                }
            } else if aj > c {
                aj = c;
                ai = c + diff;
            }
        } else {
            let quad = (qii + qjj - 2.0 * qij).max(TAU);
            let delta = (gi - gj) / quad;
            let sum = ai + aj;
            ai -= delta;
            aj += delta;
            if sum > c {
                if ai > c {
                    ai = c;
                    aj = sum - c;
                }
            } else if aj < 0.0 {
                aj = 0.0;
                ai = sum;
            }
            if sum > c {
                if aj > c {
                    aj = c;
                    ai = sum - c;
                }
            } else if ai < 0.0 {
                ai = 0.0;
                aj = sum;
            }
        }
        alpha[i] = ai;
        alpha[j] = aj;
        let free = |a: f64| a > 0.0 && a < c;
        self.crossed =
            usize::from(free(old_ai) != free(ai)) + usize::from(free(old_aj) != free(aj));
        for t in [i, j] {
            self.up[t] = in_up(alpha[t], y[t], c);
            self.low[t] = in_low(alpha[t], y[t], c);
            // i and j are active.
            self.sel_up[t] = self.up[t];
            self.sel_low[t] = self.low[t];
        }
        let (dai, daj) = ((ai - old_ai) * yi, (aj - old_aj) * y[j]);
        update_gradient(self.isa, yg, ki, kj, dai, daj);
    }
}

#[cfg(test)]
mod tests;
