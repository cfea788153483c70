//! A binary C-SVC solver: sequential minimal optimisation with libsvm's second-order
//! working-set selection (Fan, Chen & Lin 2005) and shrinking, on a precomputed dense
//! kernel. Taking the kernel as an argument is what lets a grid search compute it once per
//! γ and fold and reuse it for every C and class pair, and accepting a starting α is what
//! lets C be walked upwards with warm starts (α feasible for C is feasible for any C' ≥ C).

mod free_system;
mod kernel;
mod newton;
mod scan;
mod work;

pub use kernel::{DenseKernel, Distances};

use work::{Work, SHRINK_EVERY, SPARE_KERNEL};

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

#[cfg(test)]
mod tests;
