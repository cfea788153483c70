//! A binary C-SVC solver: sequential minimal optimisation with libsvm's second-order
//! working-set selection (Fan, Chen & Lin 2005) and shrinking, on a precomputed dense
//! kernel. Taking the kernel as an argument is what lets a grid search compute it once per
//! γ and fold and reuse it for every C and class pair, and accepting a starting α is what
//! lets C be walked upwards with warm starts (α feasible for C is feasible for any C' ≥ C).

/// A dense symmetric kernel matrix over the training set, row-major, stored in `f32` to
/// halve memory (the solver accumulates in `f64`).
#[derive(Clone, Debug)]
pub struct DenseKernel {
    n: usize,
    data: Vec<f32>,
}

impl DenseKernel {
    /// Builds an `n × n` kernel from a function of (i, j), evaluated for j ≥ i and mirrored.
    pub fn from_fn(n: usize, mut k: impl FnMut(usize, usize) -> f64) -> Self {
        let mut data = vec![0f32; n * n];
        for i in 0..n {
            for j in i..n {
                let v = k(i, j) as f32;
                data[i * n + j] = v;
                data[j * n + i] = v;
            }
        }
        DenseKernel { n, data }
    }

    /// Wraps row-major `data` of an `n × n` matrix.
    pub fn from_vec(n: usize, data: Vec<f32>) -> Option<Self> {
        (data.len() == n * n).then_some(DenseKernel { n, data })
    }

    /// Size of the training set.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether the kernel is empty.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Row `i`.
    pub fn row(&self, i: usize) -> &[f32] {
        &self.data[i * self.n..(i + 1) * self.n]
    }
}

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
}

const TAU: f64 = 1e-12;

/// Solves min ½αᵀQα − eᵀα, 0 ≤ α ≤ C, yᵀα = 0, with Q = (yᵢyⱼKᵢⱼ). `y` holds ±1.
/// `warm` is a starting α (clipped to [0, C]; it must satisfy yᵀα = 0, as the α of the same
/// problem at a smaller C does).
///
/// Internally the solver tracks yG (y times the dual gradient) rather than G: with
/// y² = 1 the gradient update becomes yGₜ += Δᵢ Kᵢₜ + Δⱼ Kⱼₜ for every t, and both
/// working-set scans become branch-free loops over arrays, which the compiler vectorises.
pub fn solve(k: &DenseKernel, y: &[f64], p: SmoParams, warm: Option<&[f64]>) -> SmoSolution {
    let n = k.len();
    let c = p.c;
    let mut alpha: Vec<f64> = match warm {
        Some(w) if w.len() == n => w.iter().map(|a| a.clamp(0.0, c)).collect(),
        _ => vec![0.0; n],
    };
    // yG = y ∘ (Qα − e) = K(y∘α) − y.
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
    // The diagonal, read once: reading it through the rows inside the selection loop would
    // touch a new cache line per candidate.
    let diag: Vec<f64> = (0..n).map(|t| k.row(t)[t] as f64).collect();
    // I_up (α can move in the +y direction) and I_low (in the −y direction).
    let mut up: Vec<bool> = alpha.iter().zip(y).map(|(&a, &y)| in_up(a, y, c)).collect();
    let mut low: Vec<bool> = alpha
        .iter()
        .zip(y)
        .map(|(&a, &y)| in_low(a, y, c))
        .collect();
    let mut iterations = 0;
    let mut converged = false;
    // Shrinking (libsvm's heuristic): every `SHRINK_EVERY` iterations, samples at a bound
    // that cannot be part of a violating pair are dropped from `active`, so both scans and
    // the gradient update touch only the active set. Their gradients go stale and are
    // rebuilt from the kernel rows before the solution is declared optimal, so shrinking
    // changes the speed, never the stopping criterion.
    let mut active: Vec<usize> = (0..n).collect();
    let mut unshrunk = false;
    let mut counter = SHRINK_EVERY.min(n).max(1);
    while iterations < p.max_iter {
        counter -= 1;
        if counter == 0 && p.shrinking {
            counter = SHRINK_EVERY.min(n).max(1);
            shrink(
                &mut active,
                &mut yg,
                &alpha,
                y,
                k,
                &up,
                &low,
                p.eps,
                &mut unshrunk,
            );
        }
        let Some((i, j)) = select(&active, &yg, &up, &low, &diag, k, p.eps) else {
            if active.len() < n {
                // Optimal on the active set: check it on the whole problem.
                reconstruct(&active, &mut yg, &alpha, y, k);
                active = (0..n).collect();
                counter = 1;
                if let Some(pair) = select(&active, &yg, &up, &low, &diag, k, p.eps) {
                    step(
                        pair, &mut alpha, &mut yg, &mut up, &mut low, y, k, &diag, c, &active,
                    );
                    iterations += 1;
                    continue;
                }
            }
            converged = true;
            break;
        };
        iterations += 1;
        step(
            (i, j),
            &mut alpha,
            &mut yg,
            &mut up,
            &mut low,
            y,
            k,
            &diag,
            c,
            &active,
        );
    }
    if !converged && active.len() < n {
        reconstruct(&active, &mut yg, &alpha, y, k);
    }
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
    }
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

/// WSS2 over the active set: i maximises −yGᵢ over I_up; j over I_low maximises the
/// second-order gain (gmax + yGⱼ)² / ‖φᵢ − φⱼ‖², the curvature Kᵢᵢ + Kⱼⱼ − 2Kᵢⱼ being
/// independent of the labels. `None` when the maximal violation is below `eps`.
fn select(
    active: &[usize],
    yg: &[f64],
    up: &[bool],
    low: &[bool],
    diag: &[f64],
    k: &DenseKernel,
    eps: f64,
) -> Option<(usize, usize)> {
    let mut gmax = f64::NEG_INFINITY;
    let mut i = usize::MAX;
    if active.len() == yg.len() {
        // Everything active: a contiguous loop the compiler vectorises.
        for t in 0..yg.len() {
            let v = if up[t] { -yg[t] } else { f64::NEG_INFINITY };
            if v >= gmax && up[t] {
                gmax = v;
                i = t;
            }
        }
    } else {
        for &t in active {
            if up[t] && -yg[t] >= gmax {
                gmax = -yg[t];
                i = t;
            }
        }
    }
    if i == usize::MAX {
        return None;
    }
    let ki = k.row(i);
    let kii = diag[i];
    let mut gmax2 = f64::NEG_INFINITY;
    let mut best_gain = f64::NEG_INFINITY;
    let mut j = usize::MAX;
    for &t in active {
        if !low[t] {
            continue;
        }
        let v = yg[t];
        gmax2 = gmax2.max(v);
        let diff = gmax + v;
        if diff > 0.0 {
            let quad = (kii + diag[t] - 2.0 * ki[t] as f64).max(TAU);
            let gain = diff * diff / quad;
            if gain >= best_gain {
                best_gain = gain;
                j = t;
            }
        }
    }
    if gmax + gmax2 < eps || j == usize::MAX {
        return None;
    }
    Some((i, j))
}

/// One analytic two-variable step on (i, j) and the gradient update over `active`.
#[allow(clippy::too_many_arguments)]
fn step(
    (i, j): (usize, usize),
    alpha: &mut [f64],
    yg: &mut [f64],
    up: &mut [bool],
    low: &mut [bool],
    y: &[f64],
    k: &DenseKernel,
    diag: &[f64],
    c: f64,
    active: &[usize],
) {
    let (ki, kj) = (k.row(i), k.row(j));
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
    up[i] = in_up(ai, yi, c);
    low[i] = in_low(ai, yi, c);
    up[j] = in_up(aj, y[j], c);
    low[j] = in_low(aj, y[j], c);
    let (dai, daj) = ((ai - old_ai) * yi, (aj - old_aj) * y[j]);
    if active.len() == yg.len() {
        for ((g, &a), &b) in yg.iter_mut().zip(ki).zip(kj) {
            *g += dai * a as f64 + daj * b as f64;
        }
    } else {
        for &t in active {
            yg[t] += dai * ki[t] as f64 + daj * kj[t] as f64;
        }
    }
}

/// Drops from `active` the samples at a bound that cannot join a violating pair; once the
/// violation is within 10·eps, first restores the whole set (once), as libsvm does, so the
/// final iterations see every sample.
#[allow(clippy::too_many_arguments)]
fn shrink(
    active: &mut Vec<usize>,
    yg: &mut [f64],
    alpha: &[f64],
    y: &[f64],
    k: &DenseKernel,
    up: &[bool],
    low: &[bool],
    eps: f64,
    unshrunk: &mut bool,
) {
    let (mut gmax1, mut gmax2) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
    for &t in active.iter() {
        if up[t] {
            gmax1 = gmax1.max(-yg[t]);
        }
        if low[t] {
            gmax2 = gmax2.max(yg[t]);
        }
    }
    if !*unshrunk && gmax1 + gmax2 <= eps * 10.0 {
        *unshrunk = true;
        if active.len() < yg.len() {
            reconstruct(active, yg, alpha, y, k);
            *active = (0..yg.len()).collect();
        }
    }
    // A sample only in I_low can only be j, which needs gmax1 + yGₜ > 0; one only in I_up
    // can only be i, which needs −yGₜ > −gmax2.
    active.retain(|&t| match (up[t], low[t]) {
        (false, true) => -yg[t] <= gmax1,
        (true, false) => yg[t] <= gmax2,
        _ => true,
    });
}

/// Recomputes yG for the samples outside `active` from the kernel rows:
/// yGₜ = Σⱼ yⱼαⱼKₜⱼ − yₜ (rows are symmetric, so this is a dot product with row t).
fn reconstruct(active: &[usize], yg: &mut [f64], alpha: &[f64], y: &[f64], k: &DenseKernel) {
    let n = yg.len();
    let mut is_active = vec![false; n];
    for &t in active {
        is_active[t] = true;
    }
    let ay: Vec<f64> = alpha.iter().zip(y).map(|(a, y)| a * y).collect();
    for t in 0..n {
        if !is_active[t] {
            let row = k.row(t);
            let s: f64 = row.iter().zip(&ay).map(|(&kv, &a)| kv as f64 * a).sum();
            yg[t] = s - y[t];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn separable_problem_is_solved_with_margin() {
        // Two clusters on a line; RBF kernel.
        let x: Vec<f64> = vec![-2.0, -1.8, -1.5, -1.2, 1.1, 1.4, 1.9, 2.2];
        let y: Vec<f64> = vec![-1.0, -1.0, -1.0, -1.0, 1.0, 1.0, 1.0, 1.0];
        let g = 0.5;
        let k = DenseKernel::from_fn(8, |i, j| (-g * (x[i] - x[j]).powi(2)).exp());
        let s = solve(
            &k,
            &y,
            SmoParams {
                c: 10.0,
                eps: 1e-6,
                max_iter: 10_000,
                shrinking: true,
            },
            None,
        );
        assert!(s.converged);
        let f = |v: f64| -> f64 {
            (0..8)
                .map(|i| y[i] * s.alpha[i] * (-g * (x[i] - v).powi(2)).exp())
                .sum::<f64>()
                - s.rho
        };
        for i in 0..8 {
            assert!(y[i] * f(x[i]) > 0.99 - 1e-3, "sample {i}: {}", f(x[i]));
        }
        let balance: f64 = (0..8).map(|i| y[i] * s.alpha[i]).sum();
        assert!(balance.abs() < 1e-9);
        // A warm start from the solution converges immediately to the same answer.
        let w = solve(
            &k,
            &y,
            SmoParams {
                c: 10.0,
                eps: 1e-6,
                max_iter: 10_000,
                shrinking: true,
            },
            Some(&s.alpha),
        );
        assert!(w.iterations <= 1, "{}", w.iterations);
    }

    #[test]
    fn shrinking_reaches_the_same_optimum() {
        // Two overlapping 2-D clouds, so many multipliers end at C and many at 0: the case
        // shrinking acts on. Deterministic pseudo-random points.
        let mut rng = crate::rng::Rng::new(7);
        let n = 600;
        let mut pts = Vec::with_capacity(n);
        let mut y = Vec::with_capacity(n);
        for t in 0..n {
            let s = if t % 2 == 0 { 1.0 } else { -1.0 };
            pts.push((rng.normal() + 0.6 * s, rng.normal() - 0.3 * s));
            y.push(s);
        }
        let g = 0.8;
        let k = DenseKernel::from_fn(n, |i, j| {
            let (a, b) = (pts[i], pts[j]);
            (-g * ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2))).exp()
        });
        let dual = |a: &[f64]| -> f64 {
            let mut q = 0.0;
            for i in 0..n {
                for j in 0..n {
                    q += a[i] * a[j] * y[i] * y[j] * k.row(i)[j] as f64;
                }
            }
            0.5 * q - a.iter().sum::<f64>()
        };
        for c in [0.5, 4.0, 64.0] {
            let run = |shrinking| {
                solve(
                    &k,
                    &y,
                    SmoParams {
                        c,
                        eps: 1e-4,
                        max_iter: 1_000_000,
                        shrinking,
                    },
                    None,
                )
            };
            let (full, shrunk) = (run(false), run(true));
            assert!(full.converged && shrunk.converged);
            let (df, ds) = (dual(&full.alpha), dual(&shrunk.alpha));
            assert!(
                (df - ds).abs() <= 1e-4 * df.abs().max(1.0),
                "C={c}: {df} vs {ds}"
            );
            assert!(
                (full.rho - shrunk.rho).abs() < 1e-2,
                "C={c}: ρ {} vs {}",
                full.rho,
                shrunk.rho
            );
            let balance: f64 = (0..n).map(|i| y[i] * shrunk.alpha[i]).sum();
            assert!(balance.abs() < 1e-9);
            // The shrunk solution satisfies the stopping rule on the whole problem.
            let mut yg: Vec<f64> = y.iter().map(|v| -v).collect();
            for j in 0..n {
                for t in 0..n {
                    yg[t] += shrunk.alpha[j] * y[j] * k.row(j)[t] as f64;
                }
            }
            let m_up = (0..n)
                .filter(|&t| in_up(shrunk.alpha[t], y[t], c))
                .map(|t| -yg[t])
                .fold(f64::NEG_INFINITY, f64::max);
            let m_low = (0..n)
                .filter(|&t| in_low(shrunk.alpha[t], y[t], c))
                .map(|t| yg[t])
                .fold(f64::NEG_INFINITY, f64::max);
            assert!(
                m_up + m_low < 1e-4 + 1e-9,
                "C={c}: violation {}",
                m_up + m_low
            );
        }
    }
}
