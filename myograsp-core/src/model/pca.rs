//! Dimensionality reduction after z-scoring: the paper's PCA over the wavelet axis,
//! standard PCA over the flattened feature vector, or none.

use ndarray::{Array2, ArrayView2};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::prelude::*;

/// Which reduction to fit (TOML `model.reduction`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ReductionKind {
    /// The paper's: a wavelets × wavelets covariance pooled over windows and feature
    /// columns; project the wavelets × (7·channels) matrix on the first components.
    #[default]
    Wavelet,
    /// Standard PCA of the flattened feature vector.
    Feature,
    /// No reduction.
    None,
}

/// A fitted reduction.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Reduction {
    /// `out[k, f] = Σ_w basis[k][w] · (x[w, f] − mean[w])`, flattened component-major.
    Wavelet {
        /// Rows of the feature matrix (number of wavelets).
        rows: usize,
        /// Columns of the feature matrix (7 · channels).
        cols: usize,
        /// Pooled mean of the wavelet-axis vectors.
        mean: Vec<f64>,
        /// Components × rows.
        basis: Vec<Vec<f64>>,
        /// Eigenvalues of all components, descending.
        eigenvalues: Vec<f64>,
    },
    /// `out[k] = Σ_j basis[k][j] · (x[j] − mean[j])`.
    Feature {
        /// Mean of the training vectors.
        mean: Vec<f64>,
        /// Components × features.
        basis: Vec<Vec<f64>>,
        /// Eigenvalues of all components, descending.
        eigenvalues: Vec<f64>,
    },
    /// Identity on `dim` features.
    None {
        /// Input (and output) length.
        dim: usize,
    },
}

impl Reduction {
    /// Fits `kind` on z-scored training windows `x`. `rows` is the number of wavelets
    /// (for `Wavelet`); `components` the count kept, or, when `explained_variance` is given
    /// (`Feature` only), the smallest count reaching that share of the variance. Training
    /// is the host's: it needs the `std` feature.
    #[cfg(feature = "std")]
    pub fn fit(
        kind: ReductionKind,
        x: ArrayView2<'_, f64>,
        rows: usize,
        components: usize,
        explained_variance: Option<f64>,
    ) -> Result<Self> {
        let (n, d) = x.dim();
        if n < 2 {
            return Err(Error::data("PCA", "fewer than two training windows"));
        }
        match kind {
            ReductionKind::None => Ok(Reduction::None { dim: d }),
            ReductionKind::Wavelet => {
                if rows == 0 || d % rows != 0 {
                    return Err(Error::config(
                        "model.reduction",
                        format!("`wavelet` PCA needs a wavelets × features matrix; {d} values do not split into {rows} rows"),
                    ));
                }
                if components == 0 || components > rows {
                    return Err(Error::config(
                        "model.components",
                        format!("{components} components of a {rows}-row matrix"),
                    ));
                }
                let cols = d / rows;
                let count = (n * cols) as f64;
                let mut mean = vec![0.0; rows];
                for r in x.rows() {
                    for w in 0..rows {
                        for f in 0..cols {
                            mean[w] += r[w * cols + f];
                        }
                    }
                }
                mean.iter_mut().for_each(|m| *m /= count);
                let mut cov = vec![vec![0.0; rows]; rows];
                for r in x.rows() {
                    for f in 0..cols {
                        for a in 0..rows {
                            let va = r[a * cols + f] - mean[a];
                            for b in a..rows {
                                cov[a][b] += va * (r[b * cols + f] - mean[b]);
                            }
                        }
                    }
                }
                for a in 0..rows {
                    for b in a..rows {
                        cov[a][b] /= count - 1.0;
                        cov[b][a] = cov[a][b];
                    }
                }
                let (eigenvalues, vectors) = symmetric_eigen(cov);
                Ok(Reduction::Wavelet {
                    rows,
                    cols,
                    mean,
                    basis: vectors.into_iter().take(components).collect(),
                    eigenvalues,
                })
            }
            ReductionKind::Feature => {
                let mean: Vec<f64> = (0..d).map(|j| x.column(j).sum() / n as f64).collect();
                let mut cov = vec![vec![0.0; d]; d];
                for r in x.rows() {
                    for a in 0..d {
                        let va = r[a] - mean[a];
                        for b in a..d {
                            cov[a][b] += va * (r[b] - mean[b]);
                        }
                    }
                }
                for a in 0..d {
                    for b in a..d {
                        cov[a][b] /= (n - 1) as f64;
                        cov[b][a] = cov[a][b];
                    }
                }
                let (eigenvalues, vectors) = symmetric_eigen(cov);
                let keep = match explained_variance {
                    Some(share) => {
                        if !(share > 0.0 && share <= 1.0) {
                            return Err(Error::config(
                                "model.explained_variance",
                                format!("{share} is not in (0, 1]"),
                            ));
                        }
                        let total: f64 = eigenvalues.iter().map(|v| v.max(0.0)).sum();
                        let mut acc = 0.0;
                        let mut k = 0;
                        for v in &eigenvalues {
                            acc += v.max(0.0);
                            k += 1;
                            if acc >= share * total {
                                break;
                            }
                        }
                        k
                    }
                    None => {
                        if components == 0 || components > d {
                            return Err(Error::config(
                                "model.components",
                                format!("{components} components of {d} features"),
                            ));
                        }
                        components
                    }
                };
                Ok(Reduction::Feature {
                    mean,
                    basis: vectors.into_iter().take(keep).collect(),
                    eigenvalues,
                })
            }
        }
    }

    /// Input length.
    pub fn input_len(&self) -> usize {
        match self {
            Reduction::Wavelet { rows, cols, .. } => rows * cols,
            Reduction::Feature { mean, .. } => mean.len(),
            Reduction::None { dim } => *dim,
        }
    }

    /// Output length.
    pub fn output_len(&self) -> usize {
        match self {
            Reduction::Wavelet { cols, basis, .. } => basis.len() * cols,
            Reduction::Feature { basis, .. } => basis.len(),
            Reduction::None { dim } => *dim,
        }
    }

    /// Projects one vector `x` (input length) into `out` (output length); no allocation.
    pub fn apply(&self, x: &[f64], out: &mut [f64]) {
        match self {
            Reduction::Wavelet {
                cols, mean, basis, ..
            } => {
                for (k, b) in basis.iter().enumerate() {
                    for f in 0..*cols {
                        let mut acc = 0.0;
                        for (w, bw) in b.iter().enumerate() {
                            acc += bw * (x[w * cols + f] - mean[w]);
                        }
                        out[k * cols + f] = acc;
                    }
                }
            }
            Reduction::Feature { mean, basis, .. } => {
                for (o, b) in out.iter_mut().zip(basis) {
                    *o = b
                        .iter()
                        .zip(x.iter().zip(mean))
                        .map(|(bj, (xj, mj))| bj * (xj - mj))
                        .sum();
                }
            }
            Reduction::None { .. } => out.copy_from_slice(x),
        }
    }

    /// Projects every row of `x`.
    pub fn transform(&self, x: ArrayView2<'_, f64>) -> Array2<f64> {
        let mut out = Array2::zeros((x.nrows(), self.output_len()));
        for (r, mut o) in x.rows().into_iter().zip(out.rows_mut()) {
            if let (Some(r), Some(o)) = (r.as_slice(), o.as_slice_mut()) {
                self.apply(r, o);
            } else {
                let r = r.to_vec();
                let mut tmp = vec![0.0; self.output_len()];
                self.apply(&r, &mut tmp);
                o.assign(&ndarray::ArrayView1::from(&tmp));
            }
        }
        out
    }

    /// Checks internal shapes (used when loading a model file).
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(Error::data("model reduction", m));
        match self {
            Reduction::Wavelet {
                rows, mean, basis, ..
            } => {
                if mean.len() != *rows || basis.iter().any(|b| b.len() != *rows) || basis.is_empty()
                {
                    return bad(format!("wavelet PCA basis does not match {rows} rows"));
                }
            }
            Reduction::Feature { mean, basis, .. } => {
                if basis.is_empty() || basis.iter().any(|b| b.len() != mean.len()) {
                    return bad(format!(
                        "feature PCA basis does not match {} features",
                        mean.len()
                    ));
                }
            }
            Reduction::None { .. } => {}
        }
        Ok(())
    }
}

/// Eigen-decomposition of a symmetric matrix (nalgebra's `SymmetricEigen`: Householder
/// tridiagonalisation and implicit QR): eigenvalues in descending order and the matching
/// unit eigenvectors, each signed so that its largest-magnitude entry is positive (a
/// deterministic convention). Host only (the `std` feature).
#[cfg(feature = "std")]
pub fn symmetric_eigen(a: Vec<Vec<f64>>) -> (Vec<f64>, Vec<Vec<f64>>) {
    let n = a.len();
    let m = nalgebra::DMatrix::from_fn(n, n, |i, j| a[i][j]);
    let e = nalgebra::SymmetricEigen::new(m);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| e.eigenvalues[j].total_cmp(&e.eigenvalues[i]));
    let values = order.iter().map(|&i| e.eigenvalues[i]).collect();
    let vectors = order
        .iter()
        .map(|&i| {
            let mut col: Vec<f64> = e.eigenvectors.column(i).iter().copied().collect();
            let big = col
                .iter()
                .fold(0.0f64, |m, x| if x.abs() > m.abs() { *x } else { m });
            if big < 0.0 {
                col.iter_mut().for_each(|x| *x = -*x);
            }
            col
        })
        .collect();
    (values, vectors)
}

#[cfg(test)]
mod tests {
    use super::*;
    #[allow(unused_imports)]
    use crate::prelude::*;

    #[test]
    fn the_eigen_decomposition_recovers_a_known_one() {
        // A = Q diag(5, 2, 0.5) Qᵀ for a rotation Q.
        let (c, s) = (0.6f64, 0.8f64);
        let q = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]];
        let d = [5.0, 2.0, 0.5];
        let a: Vec<Vec<f64>> = (0..3)
            .map(|i| {
                (0..3)
                    .map(|j| (0..3).map(|k| q[i][k] * d[k] * q[j][k]).sum())
                    .collect()
            })
            .collect();
        let (vals, vecs) = symmetric_eigen(a.clone());
        for (got, want) in vals.iter().zip(d) {
            assert!((got - want).abs() < 1e-12);
        }
        for (l, v) in vals.iter().zip(&vecs) {
            for i in 0..3 {
                let av: f64 = (0..3).map(|j| a[i][j] * v[j]).sum();
                assert!((av - l * v[i]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn wavelet_pca_shapes_and_variance_order() {
        let mut rng = crate::rng::Rng::new(5);
        let (n, rows, cols) = (300, 5, 14);
        let x = Array2::from_shape_fn((n, rows * cols), |(_, j)| {
            let w = j / cols;
            rng.normal() * (1.0 + w as f64)
        });
        let r = Reduction::fit(ReductionKind::Wavelet, x.view(), rows, 3, None).unwrap();
        assert_eq!(r.output_len(), 42);
        let Reduction::Wavelet { eigenvalues, .. } = &r else {
            panic!()
        };
        assert!(eigenvalues.windows(2).all(|w| w[0] >= w[1]));
        let y = r.transform(x.view());
        assert_eq!(y.dim(), (n, 42));
        let f = Reduction::fit(ReductionKind::Feature, x.view(), rows, 1, Some(0.5)).unwrap();
        assert!(f.output_len() > 1 && f.output_len() < 70);
    }
}
