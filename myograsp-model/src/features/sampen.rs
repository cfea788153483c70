//! LibEMG's sample entropy (SAMPEN) without comparing every pair of templates one by one.
//!
//! Two templates of length m match when each of their m samples is within the tolerance of
//! the other's. Per pair of *samples* that is one comparison, and the sample pairs within the
//! tolerance of sample i are, in sorted order, one contiguous run (the rounded difference is
//! monotone in either sample). So: sort the z-scored window once, find each sample's run with
//! two pointers, and write its neighbours as a row of bits through prefix bitsets of the
//! sorted order. Template k matches template c when bit c + r of row k + r is set for every
//! r < m: m shifted ANDs of bit rows and a population count per template, O(n²/64) words in
//! all. The comparisons are exactly the direct method's (`(zₐ − z_b).abs() <= tol`), so the
//! counts, and the value, are the same to the bit (tested against [`direct`]).
//!
//! A window of at most 128 samples keeps each bit row in one `u128`. Portable code: the
//! registry's per-feature time is no user's figure (a window's SAMPEN takes microseconds
//! beside a 250 ms budget), so no intrinsics.

use super::vmath::{order_key, sum_by};

/// Planned scratch for one window length.
pub struct SampleEntropy {
    n: usize,
    /// 64-bit words per bit row.
    words: usize,
    z: Vec<f64>,
    /// (order-preserving key of zᵢ, i), sorted.
    order: Vec<(i64, u32)>,
    /// `prefix[s]`: the bits of the samples at sorted positions below s ((n + 1) rows).
    prefix: Vec<u64>,
    /// `rows[i]`: the bits of the samples within the tolerance of sample i (n rows).
    rows: Vec<u64>,
    /// The current template's match row.
    acc: Vec<u64>,
}

impl SampleEntropy {
    /// Scratch for `n`-sample windows.
    pub fn new(n: usize) -> Self {
        let words = n.div_ceil(64).max(1);
        SampleEntropy {
            n,
            words,
            z: vec![0.0; n],
            order: vec![(0, 0); n],
            prefix: vec![0; (n + 1) * words],
            rows: vec![0; n * words],
            acc: vec![0; words],
        }
    }

    /// SAMPEN of `x` (its planned length) for templates of `dim` and `dim + 1` samples.
    pub fn compute(&mut self, x: &[f64], dim: usize, tol: f64) -> f64 {
        let n = self.n.min(x.len());
        let nf = n as f64;
        let mean = sum_by(x, |v| v) / nf;
        let std = super::vmath::variance(x).sqrt();
        for (z, v) in self.z.iter_mut().zip(x) {
            *z = (v - mean) / std;
        }
        if n > u32::MAX as usize
            || n <= dim + 1
            || tol.is_nan()
            || tol <= 0.0
            || self.z[..n].iter().any(|v| !v.is_finite())
        {
            // A flat window (0 / 0), or a tolerance no pair can meet: the definition directly.
            return from_counts(n, dim, |m| direct_count(&self.z[..n], m, tol));
        }
        let counts = if n <= 128 {
            self.narrow(n, dim, tol)
        } else {
            self.neighbour_rows(n, tol);
            self.counts(n, dim)
        };
        from_counts(n, dim, |m| counts[m - dim])
    }

    /// Sorts the z-scored samples (with their indices) into `order`.
    fn sort(&mut self, n: usize) {
        for (o, (i, &v)) in self.order.iter_mut().zip(self.z[..n].iter().enumerate()) {
            *o = (order_key(v), i as u32);
        }
        self.order[..n].sort_unstable();
    }

    /// Windows of at most 128 samples: a bit row is one `u128`, the counts as in
    /// [`Self::neighbour_rows`] and [`Self::counts`], but each row holds only the bits above
    /// its own (template k's matches c > k read bit c + r of row k + r).
    fn narrow(&mut self, n: usize, dim: usize, tol: f64) -> [usize; 2] {
        let mut rows = [0u128; 128];
        self.sort(n);
        let (z, order) = (&self.z[..n], &self.order[..n]);
        let mut prefix = [0u128; 129];
        for (s, &(_, i)) in order.iter().enumerate() {
            prefix[s + 1] = prefix[s] | (1u128 << i);
        }
        neighbour_runs(z, order, tol, |i, lo, hi| {
            rows[i] = prefix[hi + 1] & !prefix[lo] & above(i)
        });
        narrow_counts(&rows, n, dim)
    }

    /// Fills `rows` from the sorted order.
    fn neighbour_rows(&mut self, n: usize, tol: f64) {
        let w = self.words;
        self.sort(n);
        let (z, order) = (&self.z[..n], &self.order[..n]);
        // Prefix bitsets of the sorted order.
        self.prefix[..w].fill(0);
        for (s, &(_, i)) in order.iter().enumerate() {
            let (done, rest) = self.prefix.split_at_mut((s + 1) * w);
            for (d, &v) in rest[..w].iter_mut().zip(&done[s * w..]) {
                *d = v;
            }
            rest[i as usize / 64] |= 1u64 << (i % 64);
        }
        let (rows, prefix) = (&mut self.rows, &self.prefix);
        neighbour_runs(z, order, tol, |i, lo, hi| {
            let row = &mut rows[i * w..(i + 1) * w];
            let (below, upto) = (&prefix[lo * w..], &prefix[(hi + 1) * w..]);
            for ((r, &b), &u) in row.iter_mut().zip(below).zip(upto) {
                *r = u & !b;
            }
        });
    }

    /// LibEMG's counts (see [`direct_count`]) for templates of length `dim` and `dim + 1`,
    /// in one pass: a template's match row for `dim + 1` is its row for `dim` and one more
    /// shifted row.
    fn counts(&mut self, n: usize, dim: usize) -> [usize; 2] {
        counts_generic(&self.rows, &mut self.acc, self.words, n, dim)
    }
}

#[inline(always)]
fn counts_generic(rows: &[u64], acc: &mut [u64], w: usize, n: usize, dim: usize) -> [usize; 2] {
    let mut totals = [0usize; 2];
    for k in 0..n - dim {
        let row = |i: usize| &rows[i * w..(i + 1) * w];
        // (A loop: for a row of a few words `copy_from_slice` is a `memmove` call.)
        for (a, &v) in acc.iter_mut().zip(row(k)) {
            *a = v;
        }
        for r in 1..dim {
            and_shifted(acc, row(k + r), r);
        }
        totals[0] += count_row(acc, k, n - dim);
        // Template k exists for length dim + 1 while k < n − dim − 1.
        if k + 1 < n - dim {
            and_shifted(acc, row(k + dim), dim);
            totals[1] += count_row(acc, k, n - dim - 1);
        }
    }
    totals
}

/// acc &= row >> r over the multi-word rows (bit c + r of the row lands on bit c), 0 < r < 64.
#[inline(always)]
fn and_shifted(acc: &mut [u64], row: &[u64], r: usize) {
    let w = acc.len();
    for q in 0..w {
        let hi = if q + 1 < w { row[q + 1] << (64 - r) } else { 0 };
        acc[q] &= (row[q] >> r) | hi;
    }
}

/// Matches c of template k: those with k < c < last count twice, c = last once.
#[inline(always)]
fn count_row(acc: &[u64], k: usize, last: usize) -> usize {
    let mut inner = 0usize;
    for (q, &a) in acc.iter().enumerate() {
        let start = q * 64;
        let mut word = a;
        // Keep bits c in (k, last).
        if start + 64 > last {
            word &= if last > start {
                (1u64 << (last - start)) - 1
            } else {
                0
            };
        }
        if start <= k {
            let drop = k + 1 - start;
            word &= if drop >= 64 { 0 } else { !((1u64 << drop) - 1) };
        }
        inner += word.count_ones() as usize;
    }
    2 * inner + ((acc[last / 64] >> (last % 64)) & 1) as usize
}

/// The counts of [`direct_count`] for lengths `dim` and `dim + 1` from the bit rows of a
/// window of n <= 128 samples, row i holding only bits j with i < j < n.
///
/// Template k's match row (the AND of row k + r shifted by r, r < m) then holds only
/// matches c with k < c <= n − m: bit c of the last shifted row is bit c + m − 1 of a row,
/// zero from c = n − m + 1 on. Matches below the last template count twice, the last once.
#[inline(always)]
fn narrow_counts(rows: &[u128; 128], n: usize, dim: usize) -> [usize; 2] {
    let count =
        |acc: u128, last: usize| 2 * acc.count_ones() as usize - ((acc >> last) & 1) as usize;
    let mut totals = [0usize; 2];
    for k in 0..n - dim {
        let mut acc = rows[k];
        for r in 1..dim {
            acc &= rows[k + r] >> r;
        }
        totals[0] += count(acc, n - dim);
        if k + 1 < n - dim {
            acc &= rows[k + dim] >> dim;
            totals[1] += count(acc, n - dim - 1);
        }
    }
    totals
}

/// The bits of a `u128` row above bit i.
#[inline(always)]
fn above(i: usize) -> u128 {
    !(u128::MAX >> (127 - i))
}

/// For each sorted position p, the run [lo, hi] of sorted positions within `tol` of it
/// (`f(sample, lo, hi)`), by two pointers that only move forward: `z` is finite and sorted
/// through `order`, and the rounded difference is monotone in either operand.
fn neighbour_runs(
    z: &[f64],
    order: &[(i64, u32)],
    tol: f64,
    mut f: impl FnMut(usize, usize, usize),
) {
    let n = order.len();
    let at = |p: usize| z[order[p].1 as usize];
    let (mut lo, mut hi) = (0usize, 0usize);
    for p in 0..n {
        let v = at(p);
        while (v - at(lo)).abs() > tol {
            lo += 1;
        }
        hi = hi.max(p);
        while hi + 1 < n && (at(hi + 1) - v).abs() <= tol {
            hi += 1;
        }
        f(order[p].1 as usize, lo, hi);
    }
}

/// SAMPEN from the counts of length `dim` and `dim + 1` (`count(m)`), as LibEMG divides them.
fn from_counts(n: usize, dim: usize, mut count: impl FnMut(usize) -> usize) -> f64 {
    let nf = n as f64;
    let mut results = [0.0f64; 2];
    for (j, r) in results.iter_mut().enumerate() {
        let m = dim + j;
        let last = n - m;
        *r = count(m) as f64 / (nf - dim as f64 - 1.0) / last as f64;
    }
    ((results[0] + f64::EPSILON) / (results[1] + f64::EPSILON)).ln()
}

/// The definition: LibEMG counts, for each of the first n − m templates, the matches among
/// all n − m + 1 (itself excluded). A match is symmetric: each pair among the first n − m
/// counts twice, a pair with the last template once.
fn direct_count(z: &[f64], m: usize, tol: f64) -> usize {
    let close = |a: usize, b: usize| (0..m).all(|r| (z[a + r] - z[b + r]).abs() <= tol);
    let last = z.len() - m;
    let mut total = 0usize;
    for k in 0..last {
        for c in k + 1..last {
            if close(k, c) {
                total += 2;
            }
        }
        if close(k, last) {
            total += 1;
        }
    }
    total
}

/// SAMPEN by the definition, pair by pair (the reference the bit rows are tested against).
#[cfg(test)]
fn direct(x: &[f64], dim: usize, tol: f64) -> f64 {
    let n = x.len();
    let mean = sum_by(x, |v| v) / n as f64;
    let std = super::vmath::variance(x).sqrt();
    let z: Vec<f64> = x.iter().map(|v| (v - mean) / std).collect();
    from_counts(n, dim, |m| direct_count(&z, m, tol))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bit_rows_count_exactly_the_pairs_the_definition_counts() {
        let mut rng = crate::rng::Rng::new(3);
        for n in [5usize, 7, 8, 9, 63, 64, 65, 125, 127, 128, 129, 300] {
            let mut plan = SampleEntropy::new(n);
            for case in 0..6 {
                let x: Vec<f64> = (0..n)
                    .map(|i| match case {
                        // Coarse steps: ties, and differences exactly at the tolerance.
                        0 => (rng.below(5) as f64) * 0.25,
                        1 => (i as f64 * 0.7).sin() + 0.1 * rng.normal(),
                        2 => rng.normal(),
                        3 => {
                            if i % 9 == 0 {
                                1.0
                            } else {
                                0.0
                            }
                        }
                        4 => 2.5,
                        _ => rng.uniform().powi(4) * 1e-3,
                    })
                    .collect();
                for (dim, tol) in [(2, 0.3), (1, 0.3), (3, 0.2), (2, 1e-9), (4, 1.5), (2, 1e3)] {
                    let want = direct(&x, dim, tol);
                    let got = plan.compute(&x, dim, tol);
                    assert_eq!(
                        got.to_bits(),
                        want.to_bits(),
                        "n = {n}, case {case}, dim {dim}, tol {tol}: {got} against {want}"
                    );
                }
            }
        }
    }
}
