//! The RBF kernel row of one input against every support vector, the prediction's hot loop:
//! k_s = exp(−γ‖x − sv_s‖²). The support vectors are interleaved in blocks of eight
//! ([`Blocked`]) so that eight distances accumulate side by side in SIMD lanes, then a
//! branch-free exp (range reduction to 2ⁿ·e^r with |r| ≤ ln2/2, a degree-13 Taylor
//! polynomial, the exponent written into the bits) runs on the eight at once. On x86-64 with
//! AVX2 and FMA (detected at run time) the same code is compiled a second time for them.

/// exp(x) for x ≤ 0, to within 2e-16 relative of `f64::exp` above −708; 0 below −708
/// (where e^x < 1e-307 and cannot change a decision value).
#[inline(always)]
fn exp_nonpositive(x: f64) -> f64 {
    const LOG2E: f64 = std::f64::consts::LOG2_E;
    const LN2_HI: f64 = 0.693_147_180_369_123_8;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    // Adding and subtracting 1.5·2^52 rounds to the nearest integer (ties to even).
    const ROUND: f64 = 6_755_399_441_055_744.0;
    let xc = x.max(-708.0);
    let t = xc * LOG2E + ROUND;
    let n = t - ROUND;
    let r = (xc - n * LN2_HI) - n * LN2_LO;
    // e^r by Horner, 1/k! coefficients up to r^13 (truncation below 2e-17 for |r| ≤ 0.347).
    let mut p = 1.0 / 6_227_020_800.0;
    for c in [
        1.0 / 479_001_600.0,
        1.0 / 39_916_800.0,
        1.0 / 3_628_800.0,
        1.0 / 362_880.0,
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
        1.0,
    ] {
        p = p * r + c;
    }
    // 2^n: n sits in the low bits of t's mantissa.
    let n_bits = (t.to_bits() as i64).wrapping_sub(ROUND.to_bits() as i64);
    let scale = f64::from_bits(((n_bits + 1023) as u64) << 52);
    if x < -708.0 {
        0.0
    } else {
        p * scale
    }
}

/// Support vectors per block of the SIMD layout.
pub const LANES: usize = 64;

/// The support vectors rearranged for [`kernel_row`]: blocks of [`LANES`] vectors,
/// dimension-major inside a block (`block[j · LANES + l]` = component `j` of vector `l`), the
/// last block padded with zeros. One distance per lane, no horizontal sums.
#[derive(Clone, Debug)]
pub struct Blocked {
    data: Vec<f32>,
    dim: usize,
    count: usize,
}

impl Blocked {
    /// Rearranges `count` row-major vectors of `dim` values.
    pub fn new(svs: &[f64], dim: usize) -> Self {
        let count = svs.len().checked_div(dim).unwrap_or(0);
        let blocks = count.div_ceil(LANES);
        let mut data = vec![0.0; blocks * LANES * dim];
        for (s, sv) in svs.chunks_exact(dim.max(1)).enumerate() {
            let (b, l) = (s / LANES, s % LANES);
            for (j, v) in sv.iter().enumerate() {
                data[b * LANES * dim + j * LANES + l] = *v as f32;
            }
        }
        Blocked { data, dim, count }
    }

    /// Number of vectors.
    pub fn count(&self) -> usize {
        self.count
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

/// −γ·‖x − sv‖² for the (up to) [`LANES`] vectors of one block into `out`.
#[inline(always)]
fn block_exponents<const FMA: bool>(x: &[f64], block: &[f32], gamma: f64, out: &mut [f64]) {
    let mut acc = [0.0f32; LANES];
    for (col, &xj) in block.chunks_exact(LANES).zip(x) {
        let xj = xj as f32;
        for l in 0..LANES {
            let d = xj - col[l];
            acc[l] = madd::<FMA>(d, d, acc[l]);
        }
    }
    for (o, a) in out.iter_mut().zip(acc) {
        *o = -gamma * f64::from(a);
    }
}

#[inline(always)]
fn row_generic<const FMA: bool>(
    x: &[f64],
    svs: &Blocked,
    gamma: f64,
    out: &mut [f64],
    sweep: Sweep,
) {
    let blocks = svs
        .data
        .chunks_exact(LANES * svs.dim.max(1))
        .zip(out.chunks_mut(LANES));
    match sweep {
        Sweep::Forward => blocks.for_each(|(b, o)| block_exponents::<FMA>(x, b, gamma, o)),
        Sweep::Backward => blocks
            .rev()
            .for_each(|(b, o)| block_exponents::<FMA>(x, b, gamma, o)),
    }
    // A loop of its own, so that the compiler vectorises the exp across the row.
    for k in out.iter_mut() {
        *k = exp_nonpositive(*k);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn row_avx2(x: &[f64], svs: &Blocked, gamma: f64, out: &mut [f64], sweep: Sweep) {
    row_generic::<true>(x, svs, gamma, out, sweep)
}

/// Writes exp(−γ‖x − sv_s‖²) for every support vector `s` into `out` (`svs.count()` long;
/// `x` is `dim` long), walking the vectors in the direction `sweep`. Allocates nothing.
///
/// Distances are accumulated in `f32` from the `f32` support vectors: the relative error
/// of γ‖x − sv‖² is a few 1e-7 (see the tests), far below what can move a decision.
pub fn kernel_row(x: &[f64], svs: &Blocked, gamma: f64, out: &mut [f64], sweep: Sweep) {
    debug_assert!(x.len() == svs.dim && out.len() == svs.count);
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the CPU has just been checked for both features the function enables.
        return unsafe { row_avx2(x, svs, gamma, out, sweep) };
    }
    row_generic::<false>(x, svs, gamma, out, sweep)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_matches_the_library_over_the_whole_range() {
        let mut worst = 0.0f64;
        for i in 0..=2_000_000 {
            let x = -708.0 * i as f64 / 2_000_000.0;
            let (a, b) = (exp_nonpositive(x), x.exp());
            worst = worst.max(((a - b) / b).abs());
        }
        assert!(worst < 4e-16, "worst relative error {worst:e}");
        assert_eq!(exp_nonpositive(0.0), 1.0);
        assert_eq!(exp_nonpositive(-1000.0), 0.0);
        assert_eq!(exp_nonpositive(f64::NEG_INFINITY), 0.0);
    }

    #[test]
    fn kernel_row_is_within_the_f32_error_bound_of_the_direct_formula() {
        // 150 vectors: two full blocks and a partial one.
        let (dim, count) = (42, 150);
        let mut rng = crate::rng::Rng::new(11);
        let svs: Vec<f64> = (0..dim * count).map(|_| 3.0 * rng.normal()).collect();
        let blocked = Blocked::new(&svs, dim);
        for gamma in [2f64.powi(-5), 0.5, 4.0] {
            let x: Vec<f64> = (0..dim).map(|_| 3.0 * rng.normal()).collect();
            let mut out = vec![0.0; count];
            kernel_row(&x, &blocked, gamma, &mut out, Sweep::Forward);
            for (s, k) in out.iter().enumerate() {
                let sv = &svs[s * dim..(s + 1) * dim];
                let d: f64 = x.iter().zip(sv).map(|(a, b)| (a - b).powi(2)).sum();
                let want = (-gamma * d).exp();
                // Rounding x and sv to f32 and summing dim squares in f32 moves d by at most
                // 2⁻²⁴ (4 Σ(|x|+|sv|)² + dim·d); exp turns that into a relative error γ·Δd.
                let spread: f64 = x
                    .iter()
                    .zip(sv)
                    .map(|(a, b)| (a.abs() + b.abs()).powi(2))
                    .sum();
                let bound = gamma * 2f64.powi(-24) * (4.0 * spread + dim as f64 * d);
                assert!(
                    (k - want).abs() <= want * bound * 1.01 + 1e-300,
                    "sv {s}, γ {gamma}: {k} vs {want} (bound {bound:e})"
                );
            }
            let mut back = vec![0.0; count];
            kernel_row(&x, &blocked, gamma, &mut back, Sweep::Backward);
            assert_eq!(out, back, "the sweep direction changes no value");
        }
    }
}
