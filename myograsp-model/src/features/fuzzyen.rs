//! LibEMG's fuzzy entropy (FUZZYEN): templates of m samples with their own mean removed,
//! and between every two of them the membership e^(−dʷ/r) of their Chebyshev distance d,
//! for m = dim and dim + 1; the value is ln(Φ_m / Φ_m+1) of the mean memberships.
//!
//! Every pair costs an exponential (about 15 000 on 125 samples), and no pair can be skipped
//! exactly: the membership is continuous and never 0. So the work is one pass over the pairs
//! with nothing stored: eight templates side by side take their distances, the exponentials
//! ([`super::vmath`]'s branch-free reduction and polynomial) and the sum in lanes, portable
//! code the compiler vectorises. Each template's row is summed in lanes rather than in
//! NumPy's pairwise order, and −dʷ/r is a product with −1/r, so the value is LibEMG's within
//! rounding, not to the bit (tested against the definition to 1e-12, and against LibEMG in
//! the golden test).

use super::vmath::exp_nonpositive;

/// Templates taken side by side.
const LANES: usize = 8;

/// Planned scratch for one window length and largest embedding dimension.
#[derive(Clone, Debug)]
pub struct FuzzyEntropy {
    n: usize,
    /// Row stride of `rows`: a window's templates and room for a last block read past them.
    stride: usize,
    /// Centred templates, one row per template sample: row `s`, column `c` holds sample
    /// c + s minus template c's mean.
    rows: Vec<f64>,
}

impl FuzzyEntropy {
    /// Scratch for windows of `n` samples and embedding dimensions up to `max_dim`.
    pub fn new(n: usize, max_dim: usize) -> Self {
        let stride = n + LANES;
        FuzzyEntropy {
            n,
            stride,
            rows: vec![0.0; (max_dim + 1) * stride],
        }
    }

    /// FUZZYEN of `x` (the planned length; dimension `dim`, at most the planned one, with
    /// `x.len() ≥ dim + 3`), tolerance `tol` times the window's standard deviation,
    /// membership exponent `win` ≥ 1. `std` is the window's population standard deviation.
    pub fn value(&mut self, x: &[f64], std: f64, dim: usize, tol: f64, win: i32) -> f64 {
        debug_assert_eq!(x.len(), self.n);
        let (n, stride) = (self.n, self.stride);
        let neg_inv_r = -1.0 / (tol * std);
        let mut phi = [0.0f64; 2];
        for (j, phi) in phi.iter_mut().enumerate() {
            let m = dim + j;
            let last = n - m;
            let rows = &mut self.rows[..m * stride];
            for c in 0..=last {
                let mean = x[c..c + m].iter().sum::<f64>() / m as f64;
                for s in 0..m {
                    rows[s * stride + c] = x[c + s] - mean;
                }
            }
            // Zeros after the last template, where a last block reads.
            for row in rows.chunks_exact_mut(stride) {
                row[last + 1..].fill(0.0);
            }
            // LibEMG sums, for each of the first n − m templates, the membership of all
            // n − m + 1 (itself, 1, excluded). The membership is symmetric: each pair among
            // the first n − m counts twice, a pair with the last template once.
            let total = pass_sum(rows, stride, last, win, neg_inv_r);
            *phi = total / (n as f64 - m as f64 - 1.0) / last as f64;
        }
        ((phi[0] + f64::EPSILON) / (phi[1] + f64::EPSILON)).ln()
    }
}

/// The memberships of every template k < `last` against templates k + 1 ..= `last`,
/// weighted 2 (1 for `last`) and summed.
fn pass_sum(rows: &[f64], stride: usize, last: usize, win: i32, neg_inv_r: f64) -> f64 {
    (0..last)
        .map(|k| row_sum_portable(rows, stride, k, last, win, neg_inv_r))
        .sum()
}

/// The first template of the last block of k's row: every block before it lies wholly
/// before `last` (weight 2); the last holds 1 to [`LANES`] templates, ending at `last`.
fn tail_start(k: usize, last: usize) -> usize {
    k + 1 + (last - k - 1) / LANES * LANES
}

/// Adds the last block's memberships `e` (templates `tail` ..) with their weights.
fn add_tail(total: &mut f64, tail: usize, last: usize, e: [f64; LANES]) {
    for (j, e) in (tail..).zip(e) {
        if j < last {
            *total += 2.0 * e;
        } else if j == last {
            *total += e;
        }
    }
}

fn row_sum_portable(
    rows: &[f64],
    stride: usize,
    k: usize,
    last: usize,
    win: i32,
    neg_inv_r: f64,
) -> f64 {
    let block = |j0: usize| {
        let mut d = [0.0f64; LANES];
        for row in rows.chunks_exact(stride) {
            let (t, tk) = (&row[j0..j0 + LANES], row[k]);
            for l in 0..LANES {
                d[l] = d[l].max((t[l] - tk).abs());
            }
        }
        let mut p = d;
        for _ in 1..win {
            for l in 0..LANES {
                p[l] *= d[l];
            }
        }
        p.map(|p| exp_nonpositive(p * neg_inv_r))
    };
    let tail = tail_start(k, last);
    let mut acc = [0.0f64; LANES];
    for j0 in (k + 1..tail).step_by(LANES) {
        for (a, e) in acc.iter_mut().zip(block(j0)) {
            *a += e;
        }
    }
    let mut total = 2.0 * acc.iter().sum::<f64>();
    add_tail(&mut total, tail, last, block(tail));
    total
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// LibEMG's definition, pair by pair with `std`'s exponential.
    fn direct(x: &[f64], dim: usize, tol: f64, win: i32) -> f64 {
        let n = x.len();
        let mean = x.iter().sum::<f64>() / n as f64;
        let std = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
        let r = tol * std;
        let phi = |m: usize| {
            let centred: Vec<Vec<f64>> = (0..=n - m)
                .map(|c| {
                    let mean = x[c..c + m].iter().sum::<f64>() / m as f64;
                    x[c..c + m].iter().map(|v| v - mean).collect()
                })
                .collect();
            let mut total = 0.0;
            for k in 0..n - m {
                for (c, other) in centred.iter().enumerate() {
                    if c != k {
                        let d = centred[k]
                            .iter()
                            .zip(other)
                            .map(|(a, b)| (a - b).abs())
                            .fold(0.0, f64::max);
                        total += (-d.powi(win) / r).exp();
                    }
                }
            }
            total / (n - m - 1) as f64 / (n - m) as f64
        };
        ((phi(dim) + f64::EPSILON) / (phi(dim + 1) + f64::EPSILON)).ln()
    }

    #[test]
    fn matches_the_definition() {
        let mut rng = Rng::new(7);
        for n in [5usize, 6, 9, 12, 17, 40, 125, 131] {
            let x: Vec<f64> = (0..n).map(|_| rng.normal() * 0.1).collect();
            let mean = x.iter().sum::<f64>() / n as f64;
            let std = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
            for (dim, tol, win) in [(2, 0.3, 2), (2, 0.2, 1), (3, 0.5, 3), (4, 1e-3, 2)] {
                if n < dim + 3 {
                    continue;
                }
                let want = direct(&x, dim, tol, win);
                let got = FuzzyEntropy::new(n, 4).value(&x, std, dim, tol, win);
                assert!(
                    (got - want).abs() <= 1e-12 * want.abs().max(1e-3),
                    "n={n} dim={dim} tol={tol} win={win}: {got} against {want}"
                );
            }
        }
    }
}
