//! The precomputed kernel matrix the solver iterates on.

use crate::isa::Isa;
use crate::model::rbf::{distance_row_with, Blocked};

/// `rows` side by side, each value rounded to `f32` (kept as `f64`), and their length.
fn rounded_rows(rows: &[&[f64]]) -> (Vec<f64>, usize) {
    let dim = rows.first().map_or(0, |r| r.len());
    let flat = rows
        .iter()
        .flat_map(|r| r.iter().map(|&v| f64::from(v as f32)))
        .collect();
    (flat, dim)
}

/// Squared distances from one set of samples to another (`rows × cols` row-major, `f32`), as
/// the RBF kernel row computes them: the part of a kernel that does not depend on γ,
/// computed once for every γ of a search. Among one set ([`Distances::of`]) they build the
/// training kernels; from validation windows to training ones
/// ([`Distances::between`]), they score every model of a fold
/// ([`crate::model::classifier::CompiledClassifier::predict_from_distances`]).
#[derive(Clone, Debug)]
pub struct Distances {
    cols: usize,
    data: Vec<f32>,
    isa: Isa,
}

impl Distances {
    /// Bytes the distances from `rows` samples to `cols` take.
    pub fn bytes(rows: usize, cols: usize) -> usize {
        rows.saturating_mul(cols)
            .saturating_mul(std::mem::size_of::<f32>())
    }

    /// The distances among `rows` (each `dim` long, rounded to `f32` as
    /// [`DenseKernel::rbf`] rounds them).
    pub fn of(rows: &[&[f64]]) -> Self {
        Self::between(rows, rows)
    }

    /// The distance from each of `from` to each of `to` (all the same length), as
    /// [`crate::model::rbf::distance_row_with`] computes it with `to` as the support
    /// vectors.
    pub fn between(from: &[&[f64]], to: &[&[f64]]) -> Self {
        let isa = Isa::detect();
        let cols = to.len();
        let (flat, dim) = rounded_rows(to);
        let blocked = Blocked::new(&flat, dim);
        let mut data = vec![0f32; from.len() * cols];
        if dim > 0 && cols > 0 {
            for (x, out) in from.iter().zip(data.chunks_exact_mut(cols)) {
                distance_row_with(isa, x, &blocked, out);
            }
        }
        Distances { cols, data, isa }
    }

    /// Distances of sample `i` to every sample.
    pub fn row(&self, i: usize) -> &[f32] {
        &self.data[i * self.cols..(i + 1) * self.cols]
    }

    /// The instruction set they were computed with.
    pub fn isa(&self) -> Isa {
        self.isa
    }
}

thread_local! {
    /// The buffer of the last kernel this thread recycled.
    static SPARE: std::cell::Cell<Vec<f32>> = const { std::cell::Cell::new(Vec::new()) };
}

/// Keeps the larger of `spare`'s buffer and `data` in `spare` (this thread's).
pub(super) fn keep_larger(
    spare: &'static std::thread::LocalKey<std::cell::Cell<Vec<f32>>>,
    data: Vec<f32>,
) {
    let old = spare.take();
    spare.set(if old.capacity() > data.capacity() {
        old
    } else {
        data
    });
}

/// Frees this thread's recycled buffer.
pub(super) fn release_spare() {
    SPARE.take();
}

/// `len` zeros, in this thread's recycled buffer if it has one.
fn zeroed_buffer(len: usize) -> Vec<f32> {
    let mut data = SPARE.take();
    data.clear();
    data.resize(len, 0.0);
    data
}

/// A dense symmetric kernel matrix over the training set, row-major, stored in `f32` to
/// halve memory (the solver accumulates in `f64`).
#[derive(Clone, Debug)]
pub struct DenseKernel {
    pub(super) n: usize,
    pub(super) data: Vec<f32>,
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

    /// The RBF kernel exp(−γ‖xᵢ − xⱼ‖²) of `rows` (each `dim` long), [`ROWS_AT_ONCE`] rows
    /// at a time through the prediction's SIMD kernel rows
    /// ([`crate::model::rbf::kernel_rows_from`]: `f32` distances and exp, as the matrix is
    /// stored). The inputs are rounded to `f32` first, so the matrix is exactly symmetric:
    /// each row is computed from the block of columns holding its diagonal on, and the rest
    /// copied from the rows above.
    ///
    /// [`ROWS_AT_ONCE`]: crate::model::rbf::ROWS_AT_ONCE
    pub fn rbf(rows: &[&[f64]], gamma: f64) -> Self {
        use crate::model::rbf::{kernel_rows_from, Blocked, LANES, ROWS_AT_ONCE};
        let n = rows.len();
        let (flat, dim) = rounded_rows(rows);
        let blocked = Blocked::new(&flat, dim);
        let isa = Isa::detect();
        let mut data = zeroed_buffer(n * n);
        if dim == 0 {
            data.fill(1.0);
            return DenseKernel { n, data };
        }
        for (g, (xs, out)) in flat
            .chunks(ROWS_AT_ONCE * dim)
            .zip(data.chunks_mut(ROWS_AT_ONCE * n))
            .enumerate()
        {
            kernel_rows_from(isa, xs, &blocked, gamma, out, n, g * ROWS_AT_ONCE);
        }
        // Row r was computed from column start(r) on (its group's first row, rounded down
        // to a block), which is at most r: the columns before it come from column r of the
        // rows above, which were computed there. In tiles, to read the rows above in runs.
        const TILE: usize = 64;
        let start = |r: usize| r / ROWS_AT_ONCE * ROWS_AT_ONCE / LANES * LANES;
        for r0 in (0..n).step_by(TILE) {
            let last = (r0 + TILE).min(n) - 1;
            for c0 in (0..start(last)).step_by(TILE) {
                for r in r0..(r0 + TILE).min(n) {
                    for c in c0..(c0 + TILE).min(start(r)) {
                        data[r * n + c] = data[c * n + r];
                    }
                }
            }
        }
        DenseKernel { n, data }
    }

    /// The RBF kernel of the samples `idx` of `distances`: the same matrix, to the bit, as
    /// [`DenseKernel::rbf`] of those samples' rows, for the cost of an exp per entry.
    pub fn rbf_from_distances(distances: &Distances, idx: &[usize], gamma: f64) -> Self {
        use crate::model::rbf::kernel_from_distances;
        let n = idx.len();
        // The runs of consecutive samples in `idx` (a class pair's samples come in runs, one
        // per trial or class): each row is copied run by run.
        let mut runs: Vec<(usize, usize, usize)> = Vec::new();
        for (at, &j) in idx.iter().enumerate() {
            match runs.last_mut() {
                Some((start, from, len)) if *from + *len == j && *start + *len == at => *len += 1,
                _ => runs.push((at, j, 1)),
            }
        }
        let mut data = zeroed_buffer(n * n);
        for (out, &i) in data.chunks_exact_mut(n.max(1)).zip(idx) {
            let src = distances.row(i);
            for &(at, from, len) in &runs {
                out[at..at + len].copy_from_slice(&src[from..from + len]);
            }
            kernel_from_distances(distances.isa, out, gamma);
        }
        DenseKernel { n, data }
    }

    /// Gives the matrix's buffer to this thread for its next [`DenseKernel::rbf`] or
    /// [`DenseKernel::rbf_from_distances`]: a search builds one kernel per class pair and γ
    /// (133 MB each for a pooled UCI fold), and fresh pages for each cost more than filling
    /// them.
    pub fn recycle(self) {
        keep_larger(&SPARE, self.data);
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
