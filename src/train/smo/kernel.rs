//! The precomputed kernel matrix the solver iterates on.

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

    /// The RBF kernel exp(−γ‖xᵢ − xⱼ‖²) of `rows` (each `dim` long), one row at a time
    /// through the prediction's SIMD kernel row ([`crate::model::rbf::kernel_row`]: `f32`
    /// distances and exp, as the matrix is stored). The inputs are rounded to `f32` first, so
    /// the matrix is exactly symmetric.
    pub fn rbf(rows: &[&[f64]], gamma: f64) -> Self {
        use crate::model::rbf::{kernel_row, Blocked, Sweep};
        let n = rows.len();
        let dim = rows.first().map_or(0, |r| r.len());
        let flat: Vec<f64> = rows
            .iter()
            .flat_map(|r| r.iter().map(|&v| f64::from(v as f32)))
            .collect();
        let blocked = Blocked::new(&flat, dim);
        let mut data = vec![0f32; n * n];
        if dim == 0 {
            data.fill(1.0);
        } else {
            for (x, out) in flat.chunks_exact(dim).zip(data.chunks_exact_mut(n)) {
                kernel_row(x, &blocked, gamma, out, Sweep::Forward);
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
