//! The RBF kernel row of one input against every support vector, the prediction's hot loop:
//! k_s = exp(−γ‖x − sv_s‖²). The support vectors are interleaved in blocks of [`LANES`]
//! ([`Blocked`]) so that the distances accumulate side by side in SIMD lanes, then a
//! branch-free `f32` exp runs on the block while it is still in registers. The same code is
//! compiled once per [`Isa`] and the widest the CPU has is used. With more vectors than the
//! L2 cache holds, the time is set by how fast they stream in, not by the arithmetic.

use super::aligned::AlignedF32;
use super::store::Store;
use crate::error::{Error, Result};
use crate::isa::Isa;
// `format!`, and `Float`: libm's `mul_add` without std, std's own with it.
#[allow(unused_imports)]
use crate::prelude::*;

/// e^x in `f32` for x ≤ 0: within 1.5e-7 relative of the exact value above −87 (see the
/// tests), 0 below −87, where e^x < 1.7e-38 and cannot change a decision value. (The input
/// is itself a rounded `f32`, accurate to a few 1e-7 of γ‖x − sv‖²: a wider exp would
/// compute digits the input does not have.) Range reduction to 2ⁿ·e^r with |r| ≤ ln2/2, a
/// degree-7 Taylor polynomial (truncation below 6e-9), 2ⁿ written into the exponent bits.
#[inline(always)]
fn exp_nonpositive<const FMA: bool>(x: f32) -> f32 {
    const LOG2E: f32 = core::f32::consts::LOG2_E;
    // ln 2 split so that n·LN2_HI is exact for |n| < 2^9.
    const LN2_HI: f32 = 0.693_145_75; // 0x3f31_7200: nine trailing zero bits
    const LN2_LO: f32 = 1.428_606_8e-6;
    // Adding and subtracting 1.5·2^23 rounds to the nearest integer (ties to even).
    const ROUND: f32 = 12_582_912.0;
    const FLOOR: f32 = -87.0;
    let xc = x.max(FLOOR);
    let t = madd::<FMA>(xc, LOG2E, ROUND);
    let n = t - ROUND;
    let r = madd::<FMA>(-n, LN2_LO, madd::<FMA>(-n, LN2_HI, xc));
    let mut p: f32 = 1.0 / 5_040.0;
    for c in [
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
        1.0,
    ] {
        p = madd::<FMA>(p, r, c);
    }
    // 2^n: n sits in the low bits of t's mantissa.
    let n_bits = (t.to_bits() as i32).wrapping_sub(ROUND.to_bits() as i32);
    let scale = f32::from_bits(((n_bits + 127) as u32) << 23);
    if x < FLOOR {
        0.0
    } else {
        p * scale
    }
}

/// Support vectors per block of the SIMD layout.
pub const LANES: usize = 64;

/// Largest support-vector component a model file may hold: support vectors live in the
/// z-scored (and reduced) feature space, where a trained model's values are a few units.
pub const MAX_SUPPORT_VALUE: f64 = 1e12;

/// The support vectors rearranged for [`kernel_row`]: blocks of [`LANES`] vectors,
/// dimension-major inside a block (`block[j · LANES + l]` = component `j` of vector `l`), the
/// last block padded with zeros. One distance per lane, no horizontal sums.
#[derive(Clone, Debug)]
pub struct Blocked {
    data: Store<AlignedF32, f32>,
    dim: usize,
    count: usize,
}

impl Blocked {
    /// Rearranges `count` row-major vectors of `dim` values.
    pub fn new(svs: &[f64], dim: usize) -> Self {
        let count = svs.len().checked_div(dim).unwrap_or(0);
        let blocks = count.div_ceil(LANES);
        let mut data = AlignedF32::zeroed(blocks * LANES * dim);
        for (s, sv) in svs.chunks_exact(dim.max(1)).enumerate() {
            let (b, l) = (s / LANES, s % LANES);
            for (j, v) in sv.iter().enumerate() {
                data[b * LANES * dim + j * LANES + l] = *v as f32;
            }
        }
        Blocked {
            data: Store::Owned(data),
            dim,
            count,
        }
    }

    /// `count` vectors of `dim` values already in this layout, read in place (a model
    /// compiled into a controller's flash, as [`Self::values`] wrote them). Errors when the
    /// length is not that of `count` vectors or a value is not finite.
    pub fn from_static(data: &'static [f32], count: usize, dim: usize) -> Result<Self> {
        let want = count.div_ceil(LANES) * LANES * dim;
        if dim == 0 || data.len() != want {
            return Err(Error::data(
                "support vectors",
                format!(
                    "{} values for {count} vectors of {dim} (need {want})",
                    data.len()
                ),
            ));
        }
        if data
            .iter()
            .any(|v| !v.is_finite() || f64::from(v.abs()) > MAX_SUPPORT_VALUE)
        {
            return Err(Error::data(
                "support vectors",
                "a value is not finite or beyond the largest a model holds",
            ));
        }
        Ok(Blocked {
            data: Store::Static(data),
            dim,
            count,
        })
    }

    /// The values in this layout, padding included (for [`Self::from_static`]).
    pub fn values(&self) -> &[f32] {
        &self.data
    }

    /// Number of vectors.
    pub fn count(&self) -> usize {
        self.count
    }

    /// Values per vector.
    pub fn dim(&self) -> usize {
        self.dim
    }
}

#[inline(always)]
fn madd<const FMA: bool>(a: f32, b: f32, c: f32) -> f32 {
    if FMA {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

/// Which way [`kernel_row`] walks the support vectors. The values are the same either way;
/// alternating the direction between calls means each call starts on the blocks the previous
/// one touched last, which are still in cache when the whole set is larger than it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sweep {
    /// First block to last.
    Forward,
    /// Last block to first.
    Backward,
}

impl Sweep {
    /// The other direction.
    pub fn reversed(self) -> Self {
        match self {
            Sweep::Forward => Sweep::Backward,
            Sweep::Backward => Sweep::Forward,
        }
    }
}

/// ‖x − sv‖² in `f32` for the [`LANES`] vectors of one block (padding lanes included).
///
/// With `FMA` (instantiated only inside functions compiled for AVX2 and FMA) the explicit
/// AVX2 body runs ([`block_distances_avx2`]).
#[inline(always)]
fn block_distances<const FMA: bool>(x: &[f64], block: &[f32]) -> [f32; LANES] {
    #[cfg(target_arch = "x86_64")]
    if FMA {
        // SAFETY: `FMA` is true only in the `*_avx2` entry points, whose
        // callers have checked that the CPU has AVX2 and FMA.
        return unsafe { block_distances_avx2(x, block) };
    }
    // Two accumulators per lane (even and odd components): with one, each lane's chain of
    // dependent multiply-adds, not the arithmetic, would set the pace.
    let mut even = [0.0f32; LANES];
    let mut odd = [0.0f32; LANES];
    let mut cols = block.chunks_exact(2 * LANES).zip(x.chunks_exact(2));
    for (pair, xs) in &mut cols {
        let (c0, c1) = pair.split_at(LANES);
        let (x0, x1) = (xs[0] as f32, xs[1] as f32);
        for l in 0..LANES {
            let d0 = x0 - c0[l];
            even[l] = madd::<FMA>(d0, d0, even[l]);
            let d1 = x1 - c1[l];
            odd[l] = madd::<FMA>(d1, d1, odd[l]);
        }
    }
    if x.len() % 2 == 1 {
        let (col, xj) = (&block[(x.len() - 1) * LANES..], x[x.len() - 1] as f32);
        for l in 0..LANES {
            let d = xj - col[l];
            even[l] = madd::<FMA>(d, d, even[l]);
        }
    }
    for l in 0..LANES {
        even[l] += odd[l];
    }
    even
}

/// [`block_distances`] in AVX2 registers: the 64 lanes' sums in 8 registers, one chain of
/// multiply-adds per register and component, 8 independent chains (enough to hide the
/// multiply-add latency), and nothing spills. The plain loop's even and odd sums would take
/// 16 registers, all AVX2 has, and the compiler kept them on the stack. The sum over the
/// components runs in order, so the values differ from the portable loop's in the last
/// bits; every AVX2 path (kernel rows, cached distances, training kernels) shares this one.
///
/// # Safety
/// The CPU has AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx2,fma")]
unsafe fn block_distances_avx2(x: &[f64], block: &[f32]) -> [f32; LANES] {
    use core::arch::x86_64::*;
    let dim = x.len();
    assert!(
        block.len() >= dim * LANES,
        "a block holds dim × LANES values"
    );
    let mut acc = [_mm256_setzero_ps(); LANES / 8];
    for (j, &xj) in x.iter().enumerate() {
        let xj = _mm256_set1_ps(xj as f32);
        // SAFETY: lanes 8v..8v + 8 ≤ 64 of component row j < dim (asserted above).
        let col = block.as_ptr().add(j * LANES);
        for (v, a) in acc.iter_mut().enumerate() {
            let d = _mm256_sub_ps(xj, _mm256_loadu_ps(col.add(8 * v)));
            *a = _mm256_fmadd_ps(d, d, *a);
        }
    }
    let mut d = [0.0f32; LANES];
    for (v, a) in acc.iter().enumerate() {
        _mm256_storeu_ps(d.as_mut_ptr().add(8 * v), *a);
    }
    d
}

/// exp(−γ‖x − sv‖²) for the (up to) [`LANES`] vectors of one block into `out`.
#[inline(always)]
fn block_kernel<const FMA: bool>(x: &[f64], block: &[f32], gamma: f32, out: &mut [f32]) {
    let d = block_distances::<FMA>(x, block);
    // The whole block in lanes (a fixed count vectorises fully), then the used part out.
    let mut k = [0.0f32; LANES];
    for l in 0..LANES {
        k[l] = exp_nonpositive::<FMA>(-gamma * d[l]);
    }
    out.copy_from_slice(&k[..out.len()]);
}

#[inline(always)]
fn distances_generic<const FMA: bool>(x: &[f64], svs: &Blocked, out: &mut [f32]) {
    let per_block = LANES * svs.dim.max(1);
    for (b, chunk) in out.chunks_mut(LANES).enumerate() {
        let d = block_distances::<FMA>(x, &svs.data[b * per_block..(b + 1) * per_block]);
        chunk.copy_from_slice(&d[..chunk.len()]);
    }
}

#[inline(always)]
fn exp_generic<const FMA: bool>(values: &mut [f32], gamma: f64) {
    let gamma = gamma as f32;
    for v in values.iter_mut() {
        *v = exp_nonpositive::<FMA>(-gamma * *v);
    }
}

#[inline(always)]
fn row_generic<const FMA: bool>(
    x: &[f64],
    svs: &Blocked,
    gamma: f64,
    out: &mut [f32],
    sweep: Sweep,
) {
    // Plain loops, not iterator adapters: their closures could be compiled out of line,
    // without the target features of the caller.
    let per_block = LANES * svs.dim.max(1);
    let blocks = out.len().div_ceil(LANES);
    for i in 0..blocks {
        let b = match sweep {
            Sweep::Forward => i,
            Sweep::Backward => blocks - 1 - i,
        };
        let end = out.len().min((b + 1) * LANES);
        block_kernel::<FMA>(
            x,
            &svs.data[b * per_block..(b + 1) * per_block],
            gamma as f32,
            &mut out[b * LANES..end],
        );
    }
}

/// [`row_generic`] for several inputs at once (`xs` row-major, `svs.dim` apart; row `r`'s
/// values into `out[r · stride..][..svs.count]`): each block of support vectors is read
/// once for all of them while it is in L1, instead of once per input from wherever the
/// whole set fits.
#[inline(always)]
fn rows_generic<const FMA: bool>(
    xs: &[f64],
    svs: &Blocked,
    gamma: f64,
    out: &mut [f32],
    stride: usize,
    first_block: usize,
) {
    let dim = svs.dim.max(1);
    let per_block = LANES * dim;
    let count = svs.count;
    for b in first_block..count.div_ceil(LANES) {
        let block = &svs.data[b * per_block..(b + 1) * per_block];
        let (start, end) = (b * LANES, count.min((b + 1) * LANES));
        for (r, x) in xs.chunks_exact(dim).enumerate() {
            let at = r * stride;
            block_kernel::<FMA>(x, block, gamma as f32, &mut out[at + start..at + end]);
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn rows_avx2(
    xs: &[f64],
    svs: &Blocked,
    gamma: f64,
    out: &mut [f32],
    stride: usize,
    first: usize,
) {
    rows_generic::<true>(xs, svs, gamma, out, stride, first)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn row_avx2(x: &[f64], svs: &Blocked, gamma: f64, out: &mut [f32], sweep: Sweep) {
    row_generic::<true>(x, svs, gamma, out, sweep)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn distances_avx2(x: &[f64], svs: &Blocked, out: &mut [f32]) {
    distances_generic::<true>(x, svs, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn exp_avx2(values: &mut [f32], gamma: f64) {
    exp_generic::<true>(values, gamma)
}

/// The squared distances ‖x − sv_s‖² that [`kernel_row_with`] computes for `isa`, into
/// `out`: with [`kernel_from_distances`] for the same `isa`, the same kernel values to the
/// bit, so distances computed once serve every γ.
pub fn distance_row_with(isa: Isa, x: &[f64], svs: &Blocked, out: &mut [f32]) {
    debug_assert!(x.len() == svs.dim && out.len() == svs.count);
    #[cfg(not(target_arch = "x86_64"))]
    let _ = isa;
    #[cfg(target_arch = "x86_64")]
    if isa.has_avx2_fma() {
        // SAFETY: an `Isa` with AVX2 and FMA exists only when detection found them.
        return unsafe { distances_avx2(x, svs, out) };
    }
    distances_generic::<false>(x, svs, out)
}

/// Replaces each squared distance d in `values` by exp(−γ·d), as [`kernel_row_with`] takes
/// it for `isa`.
pub fn kernel_from_distances(isa: Isa, values: &mut [f32], gamma: f64) {
    #[cfg(not(target_arch = "x86_64"))]
    let _ = isa;
    #[cfg(target_arch = "x86_64")]
    if isa.has_avx2_fma() {
        // SAFETY: as in `distance_row_with`.
        return unsafe { exp_avx2(values, gamma) };
    }
    exp_generic::<false>(values, gamma)
}

/// Writes exp(−γ‖x − sv_s‖²) for every support vector `s` into `out` (`svs.count()` long;
/// `x` is `dim` long), walking the vectors in the direction `sweep`, with the widest
/// instruction set the CPU has. Allocates nothing.
///
/// Distances are accumulated in `f32` from the `f32` support vectors, and exp is taken in
/// `f32`: each value is within γ·2⁻²⁴ (4 Σ(|x|+|sv|)² + (dim + 2)·d) + 1.5e-7 relative of
/// the exact one, d = ‖x − sv‖² (tested). Summed into decision values, that is up to 2.4e-5 on UCI DB1 female_1, against a
/// solver tolerance of 1e-3 (`tests/train_uci.rs` measures it).
pub fn kernel_row(x: &[f64], svs: &Blocked, gamma: f64, out: &mut [f32], sweep: Sweep) {
    kernel_row_with(Isa::detect(), x, svs, gamma, out, sweep)
}

/// [`kernel_row`] compiled for `isa` (the portable variant if the CPU lacks it).
pub fn kernel_row_with(
    isa: Isa,
    x: &[f64],
    svs: &Blocked,
    gamma: f64,
    out: &mut [f32],
    sweep: Sweep,
) {
    debug_assert!(x.len() == svs.dim && out.len() == svs.count);
    #[cfg(not(target_arch = "x86_64"))]
    let _ = isa;
    #[cfg(target_arch = "x86_64")]
    if isa.has_avx2_fma() {
        // SAFETY: as in `distance_row_with`.
        return unsafe { row_avx2(x, svs, gamma, out, sweep) };
    }
    row_generic::<false>(x, svs, gamma, out, sweep)
}

/// Inputs per call of [`kernel_rows_with`] that keep the work per support vector read
/// high while the rows written stay in L2 (8 rows of 17 280 values: 550 KB).
pub const ROWS_AT_ONCE: usize = 8;

/// [`kernel_row_with`] for several inputs (`xs` row-major, `dim` values each; best in
/// groups of [`ROWS_AT_ONCE`]): input `r`'s kernel row into `out[r · stride..][..count]`,
/// the same values to the bit. Allocates nothing.
///
/// # Panics
/// If `xs` is not a whole number of inputs or `out` is too short for them.
pub fn kernel_rows_with(
    isa: Isa,
    xs: &[f64],
    svs: &Blocked,
    gamma: f64,
    out: &mut [f32],
    stride: usize,
) {
    kernel_rows_from(isa, xs, svs, gamma, out, stride, 0)
}

/// [`kernel_rows_with`] for the support vectors from `first` on only (rounded down to a
/// multiple of [`LANES`]; the values before it in `out` are left as they are): for a
/// symmetric matrix, whose lower triangle is a copy of the upper.
///
/// # Panics
/// As [`kernel_rows_with`].
pub fn kernel_rows_from(
    isa: Isa,
    xs: &[f64],
    svs: &Blocked,
    gamma: f64,
    out: &mut [f32],
    stride: usize,
    first: usize,
) {
    let dim = svs.dim.max(1);
    let rows = xs.len() / dim;
    assert!(
        xs.len().is_multiple_of(dim)
            && stride >= svs.count
            && (rows == 0 || out.len() >= (rows - 1) * stride + svs.count),
        "kernel rows: {} values for inputs of {dim}, {} out for stride {stride}",
        xs.len(),
        out.len()
    );
    let first = first / LANES;
    #[cfg(not(target_arch = "x86_64"))]
    let _ = isa;
    #[cfg(target_arch = "x86_64")]
    if isa.has_avx2_fma() {
        // SAFETY: as in `distance_row_with`.
        return unsafe { rows_avx2(xs, svs, gamma, out, stride, first) };
    }
    rows_generic::<false>(xs, svs, gamma, out, stride, first)
}

#[cfg(test)]
mod tests {
    use super::*;
    #[allow(unused_imports)]
    use crate::prelude::*;

    #[test]
    fn exp_is_within_its_stated_error_over_the_whole_range() {
        let mut worst = 0.0f64;
        for i in 0..=4_000_000 {
            let x = (-87.0 * i as f64 / 4_000_000.0) as f32;
            let want = f64::from(x).exp();
            for got in [exp_nonpositive::<false>(x), exp_nonpositive::<true>(x)] {
                worst = worst.max(((f64::from(got) - want) / want).abs());
            }
        }
        std::println!("worst relative error of the f32 exp: {worst:e}");
        assert!(worst < 1.5e-7, "worst relative error {worst:e}");
        for exp in [exp_nonpositive::<false>, exp_nonpositive::<true>] {
            assert_eq!(exp(0.0), 1.0);
            assert_eq!(exp(-87.5), 0.0);
            assert_eq!(exp(-1000.0), 0.0);
            assert_eq!(exp(f32::NEG_INFINITY), 0.0);
        }
    }

    #[test]
    fn kernel_row_is_within_the_f32_error_bound_of_the_direct_formula() {
        // 150 vectors: two full blocks and a partial one; an even and an odd dimension.
        let count = 150;
        let mut rng = crate::rng::Rng::new(11);
        for dim in [42, 5] {
            let svs: Vec<f64> = (0..dim * count).map(|_| 3.0 * rng.normal()).collect();
            let blocked = Blocked::new(&svs, dim);
            for gamma in [2f64.powi(-5), 0.5, 4.0] {
                let x: Vec<f64> = (0..dim).map(|_| 3.0 * rng.normal()).collect();
                for isa in Isa::available() {
                    let mut out = vec![0.0f32; count];
                    kernel_row_with(isa, &x, &blocked, gamma, &mut out, Sweep::Forward);
                    for (s, &k) in out.iter().enumerate() {
                        let k = f64::from(k);
                        let sv = &svs[s * dim..(s + 1) * dim];
                        let d: f64 = x.iter().zip(sv).map(|(a, b)| (a - b).powi(2)).sum();
                        let want = (-gamma * d).exp();
                        // Rounding x and sv to f32 and summing dim squares in f32 moves d by
                        // at most 2⁻²⁴ (4 Σ(|x|+|sv|)² + dim·d); rounding γ and the product
                        // add 2⁻²⁴·2γd; exp turns that into a relative error of that size,
                        // and adds its own 1.5e-7. Below e^−87 the row holds 0.
                        let spread: f64 = x
                            .iter()
                            .zip(sv)
                            .map(|(a, b)| (a.abs() + b.abs()).powi(2))
                            .sum();
                        let bound =
                            gamma * 2f64.powi(-24) * (4.0 * spread + (dim as f64 + 2.0) * d)
                                + 1.5e-7;
                        assert!(
                            (k - want).abs() <= want * bound * 1.01 + 1.7e-38,
                            "{isa:?}, dim {dim}, sv {s}, γ {gamma}: {k} vs {want} (bound {bound:e})"
                        );
                    }
                    let mut d = vec![0.0f32; count];
                    distance_row_with(isa, &x, &blocked, &mut d);
                    let mut from_d = d.clone();
                    kernel_from_distances(isa, &mut from_d, gamma);
                    assert_eq!(
                        out.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                        from_d.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                        "{isa:?}: the kernel from cached distances is the kernel row"
                    );
                    let mut back = vec![0.0f32; count];
                    kernel_row_with(isa, &x, &blocked, gamma, &mut back, Sweep::Backward);
                    assert_eq!(out, back, "{isa:?}: the sweep direction changes no value");
                    // Three inputs at once, x second, rows 7 values apart past the count.
                    let others: Vec<f64> = (0..2 * dim).map(|_| 3.0 * rng.normal()).collect();
                    let xs = [&others[..dim], &x[..], &others[dim..]].concat();
                    let stride = count + 7;
                    let mut rows = vec![f32::NAN; 3 * stride];
                    kernel_rows_with(isa, &xs, &blocked, gamma, &mut rows, stride);
                    for (r, input) in xs.chunks_exact(dim).enumerate() {
                        let mut one = vec![0.0f32; count];
                        kernel_row_with(isa, input, &blocked, gamma, &mut one, Sweep::Forward);
                        let got = &rows[r * stride..r * stride + count];
                        assert_eq!(
                            got.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                            one.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                            "{isa:?}: input {r} of three is its own kernel row"
                        );
                        if r < 2 {
                            let gap = &rows[r * stride + count..(r + 1) * stride];
                            assert!(gap.iter().all(|v| v.is_nan()), "{isa:?}: the gap is kept");
                        }
                    }
                }
            }
        }
    }
}
