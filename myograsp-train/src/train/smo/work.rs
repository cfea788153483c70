//! The solver's state on its working set: the kernel it iterates on (the caller's or a
//! compacted copy), the multipliers and gradients, the index sets, and one step of the
//! maximal-violating-pair selection and update.

use super::kernel::DenseKernel;
use super::scan::{scan_low, scan_up, update_gradient, Diagonal, TAU};
use crate::isa::Isa;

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

thread_local! {
    /// The buffer of the last compacted kernel this thread dropped.
    pub(super) static SPARE_KERNEL: std::cell::Cell<Vec<f32>> = const { std::cell::Cell::new(Vec::new()) };
}

/// Iterations between two shrinking passes (libsvm's `min(l, 1000)`).
pub(super) const SHRINK_EVERY: usize = 1000;

pub(super) fn in_up(a: f64, y: f64, c: f64) -> bool {
    if y > 0.0 {
        a < c
    } else {
        a > 0.0
    }
}

pub(super) fn in_low(a: f64, y: f64, c: f64) -> bool {
    if y > 0.0 {
        a > 0.0
    } else {
        a < c
    }
}

/// The kernel the solver iterates on: the caller's, or a compacted copy.
pub(super) enum WorkKernel<'k> {
    Full(&'k DenseKernel),
    Compact(DenseKernel),
}

impl WorkKernel<'_> {
    pub(super) fn get(&self) -> &DenseKernel {
        match self {
            WorkKernel::Full(k) => k,
            WorkKernel::Compact(k) => k,
        }
    }
}

/// The solver's state on its working set: `ids[l]` is the sample at local index `l`, and
/// every array is indexed locally.
pub(super) struct Work<'k> {
    /// The instruction set of the scans, chosen once per solve.
    pub(super) isa: Isa,
    pub(super) ids: Vec<usize>,
    pub(super) kernel: WorkKernel<'k>,
    pub(super) y: Vec<f64>,
    pub(super) alpha: Vec<f64>,
    pub(super) yg: Vec<f64>,
    /// The kernel's diagonal, read once: reading it through the rows inside the selection
    /// loop would touch a new cache line per candidate.
    pub(super) diag: Vec<f64>,
    /// The diagonal's one value when every sample has it (an RBF kernel's 1): the selection
    /// scan then reads nothing of it per sample.
    pub(super) uniform_diag: Option<f64>,
    /// I_up (α can move in the +y direction) and I_low (in the −y direction).
    pub(super) up: Vec<bool>,
    pub(super) low: Vec<bool>,
    /// `up` and `low` of the active samples, false for the shrunk ones: what the scans see.
    pub(super) sel_up: Vec<bool>,
    pub(super) sel_low: Vec<bool>,
    /// Whether each sample is active, and how many are.
    pub(super) is_active: Vec<bool>,
    pub(super) active: usize,
    /// How many of the last step's pair entered or left the free set.
    pub(super) crossed: usize,
}

impl<'k> Work<'k> {
    /// Every sample, active, on the caller's kernel.
    pub(super) fn full(k: &'k DenseKernel, y: &[f64], alpha: &[f64], yg: &[f64], c: f64) -> Self {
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

    pub(super) fn len(&self) -> usize {
        self.ids.len()
    }

    pub(super) fn kernel(&self) -> &DenseKernel {
        self.kernel.get()
    }

    /// Copies α and yG of the working set into the problem's arrays.
    pub(super) fn write_back(&self, alpha: &mut [f64], yg: &mut [f64]) {
        for (l, &g) in self.ids.iter().enumerate() {
            alpha[g] = self.alpha[l];
            yg[g] = self.yg[l];
        }
    }

    /// Rebuilds yG of the samples outside the working set from the rows of `k` (`alpha`
    /// must be current): yGₜ = Σⱼ yⱼαⱼKₜⱼ − yₜ, rows being symmetric.
    pub(super) fn rebuild_outside(
        &self,
        k: &DenseKernel,
        y: &[f64],
        alpha: &[f64],
        yg: &mut [f64],
    ) {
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
    pub(super) fn compact(self, alpha: &mut [f64], yg: &mut [f64]) -> Self {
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
    pub(super) fn recycle(self) {
        if let WorkKernel::Compact(k) = self.kernel {
            super::kernel::keep_larger(&SPARE_KERNEL, k.data);
        }
    }

    /// Back to every sample, active, on the caller's kernel `k`, with the gradients of the
    /// samples outside the working set rebuilt.
    pub(super) fn unshrink(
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
    pub(super) fn violation(&self) -> (f64, f64) {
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
    pub(super) fn shrink(&mut self, gmax1: f64, gmax2: f64) {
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
    pub(super) fn select(&self, eps: f64) -> Option<(usize, usize)> {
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
    pub(super) fn step(&mut self, (i, j): (usize, usize), c: f64) {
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
