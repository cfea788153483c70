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
pub const LANES: usize = 8;

/// The support vectors rearranged for [`kernel_row`]: blocks of [`LANES`] vectors,
/// dimension-major inside a block (`block[j · LANES + l]` = component `j` of vector `l`), the
/// last block padded with zeros. One distance per lane, no horizontal sums.
#[derive(Clone, Debug)]
pub struct Blocked {
    data: Vec<f64>,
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
                data[b * LANES * dim + j * LANES + l] = *v;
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
fn madd<const FMA: bool>(a: f64, b: f64, c: f64) -> f64 {
    if FMA {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

#[inline(always)]
fn row_generic<const FMA: bool>(x: &[f64], svs: &Blocked, gamma: f64, out: &mut [f64]) {
    let dim = svs.dim;
    for (b, block) in svs.data.chunks_exact(LANES * dim).enumerate() {
        let mut acc = [0.0f64; LANES];
        for (j, col) in block.chunks_exact(LANES).enumerate() {
            let xj = x[j];
            for l in 0..LANES {
                let d = xj - col[l];
                acc[l] = madd::<FMA>(d, d, acc[l]);
            }
        }
        let first = b * LANES;
        let n = LANES.min(out.len().saturating_sub(first));
        for l in 0..n {
            out[first + l] = -gamma * acc[l];
        }
    }
    // A loop of its own, so that the compiler vectorises the exp across the row.
    for k in out.iter_mut() {
        *k = exp_nonpositive(*k);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn row_avx2(x: &[f64], svs: &Blocked, gamma: f64, out: &mut [f64]) {
    row_generic::<true>(x, svs, gamma, out)
}

/// Writes exp(−γ‖x − sv_s‖²) for every support vector `s` into `out` (`svs.count()` long;
/// `x` is `dim` long). Allocates nothing.
pub fn kernel_row(x: &[f64], svs: &Blocked, gamma: f64, out: &mut [f64]) {
    debug_assert!(x.len() == svs.dim && out.len() == svs.count);
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the CPU has just been checked for both features the function enables.
        return unsafe { row_avx2(x, svs, gamma, out) };
    }
    row_generic::<false>(x, svs, gamma, out)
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
    fn kernel_row_equals_the_direct_formula() {
        let dim = 42;
        let svs: Vec<f64> = (0..dim * 37)
            .map(|i| ((i * 31 % 97) as f64 - 48.0) / 40.0)
            .collect();
        let x: Vec<f64> = (0..dim).map(|i| (i as f64 - 20.0) / 30.0).collect();
        let gamma = 2f64.powi(-5);
        let mut out = vec![0.0; 37];
        kernel_row(&x, &Blocked::new(&svs, dim), gamma, &mut out);
        for (s, k) in out.iter().enumerate() {
            let d: f64 = (0..dim).map(|j| (x[j] - svs[s * dim + j]).powi(2)).sum();
            let want = (-gamma * d).exp();
            assert!(((k - want) / want).abs() < 1e-13, "sv {s}: {k} vs {want}");
        }
    }
}
