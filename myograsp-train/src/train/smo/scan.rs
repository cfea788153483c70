//! The solver's per-iteration scans (WSS2's two halves) and gradient update: plain loops,
//! and AVX2 + FMA versions chosen by the [`Isa`] the solve runs with.

use crate::isa::Isa;

/// The smallest curvature a pair step divides by (libsvm's `TAU`).
pub(super) const TAU: f64 = 1e-12;

/// The first half of WSS2: the largest −yG over I_up (`up`) and its sample, ties to the
/// later one (`usize::MAX` if I_up is empty).
pub fn scan_up(isa: Isa, yg: &[f64], up: &[bool]) -> (f64, usize) {
    #[cfg(target_arch = "x86_64")]
    if isa.has_avx2_fma() {
        // SAFETY: an `Isa` with AVX2 and FMA exists only when detection found them (the
        // type proves it), and the function enables just those.
        return unsafe { scan_up_avx2(yg, up) };
    }
    scan_up_tail(yg, up, 0, f64::NEG_INFINITY, usize::MAX)
}

/// [`scan_up`] from sample `first` on, continuing from the best (`gmax`, `i`) so far.
pub fn scan_up_tail(
    yg: &[f64],
    up: &[bool],
    first: usize,
    mut gmax: f64,
    mut i: usize,
) -> (f64, usize) {
    for (t, (&g, &u)) in yg.iter().zip(up).enumerate().skip(first) {
        if u && -g >= gmax {
            gmax = -g;
            i = t;
        }
    }
    (gmax, i)
}

/// Four flags as a lane mask (all ones where true).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn mask4(flags: &[bool]) -> std::arch::x86_64::__m256d {
    use std::arch::x86_64::*;
    let bytes = u32::from_ne_bytes([
        flags[0] as u8,
        flags[1] as u8,
        flags[2] as u8,
        flags[3] as u8,
    ]);
    _mm256_castsi256_pd(_mm256_cmpgt_epi64(
        _mm256_cvtepu8_epi64(_mm_cvtsi32_si128(bytes as i32)),
        _mm256_setzero_si256(),
    ))
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn scan_up_avx2(yg: &[f64], up: &[bool]) -> (f64, usize) {
    use std::arch::x86_64::*;
    let n = yg.len().min(up.len());
    let body = n - n % 8;
    let neg_inf = _mm256_set1_pd(f64::NEG_INFINITY);
    // Two independent sets of four lanes, so one's blends do not wait on the other's.
    let (mut best, mut idx) = ([neg_inf; 2], [_mm256_set1_pd(-1.0); 2]);
    let mut tv = [
        _mm256_set_pd(3.0, 2.0, 1.0, 0.0),
        _mm256_set_pd(7.0, 6.0, 5.0, 4.0),
    ];
    let step = _mm256_set1_pd(8.0);
    let sign = _mm256_set1_pd(-0.0);
    for base in (0..body).step_by(8) {
        for h in 0..2 {
            let at = base + 4 * h;
            // SAFETY: at + 3 < body ≤ both lengths.
            let g = _mm256_xor_pd(_mm256_loadu_pd(yg.as_ptr().add(at)), sign);
            let u = mask4(&up[at..at + 4]);
            let take = _mm256_and_pd(u, _mm256_cmp_pd::<_CMP_GE_OQ>(g, best[h]));
            best[h] = _mm256_blendv_pd(best[h], g, take);
            idx[h] = _mm256_blendv_pd(idx[h], tv[h], take);
            tv[h] = _mm256_add_pd(tv[h], step);
        }
    }
    let (mut b, mut x) = ([0.0; 8], [0.0; 8]);
    for h in 0..2 {
        _mm256_storeu_pd(b[4 * h..].as_mut_ptr(), best[h]);
        _mm256_storeu_pd(x[4 * h..].as_mut_ptr(), idx[h]);
    }
    let (mut gmax, mut i) = (f64::NEG_INFINITY, usize::MAX);
    for l in 0..8 {
        if x[l] >= 0.0 && (i == usize::MAX || b[l] > gmax || (b[l] == gmax && x[l] as usize > i)) {
            (gmax, i) = (b[l], x[l] as usize);
        }
    }
    scan_up_tail(&yg[..n], &up[..n], body, gmax, i)
}

/// yGₜ += Δᵢ Kᵢₜ + Δⱼ Kⱼₜ over the working set.
pub fn update_gradient(isa: Isa, yg: &mut [f64], ki: &[f32], kj: &[f32], dai: f64, daj: f64) {
    #[cfg(target_arch = "x86_64")]
    if isa.has_avx2_fma() {
        // SAFETY: as in `scan_up`: the CPU has AVX2 and FMA.
        return unsafe { update_gradient_avx2(yg, ki, kj, dai, daj) };
    }
    update_gradient_generic(yg, ki, kj, dai, daj)
}

#[inline(always)]
fn update_gradient_generic(yg: &mut [f64], ki: &[f32], kj: &[f32], dai: f64, daj: f64) {
    for ((g, &a), &b) in yg.iter_mut().zip(ki).zip(kj) {
        *g += dai * a as f64 + daj * b as f64;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn update_gradient_avx2(yg: &mut [f64], ki: &[f32], kj: &[f32], dai: f64, daj: f64) {
    update_gradient_generic(yg, ki, kj, dai, daj)
}

/// Lanes of [`scan_low`].
const SCAN_LANES: usize = 8;

/// The second half of WSS2: over I_low (`low`), the largest yG, and the sample j with the
/// largest gain (gmax + yGⱼ)² / (Kᵢᵢ + Kⱼⱼ − 2Kᵢⱼ) among those with gmax + yGⱼ > 0 (ties
/// to the later j; `usize::MAX` if none). Gains are compared by cross-multiplying, as
/// num·den' ≥ num'·den, so there is no division per sample, and the loop runs branch-free
/// in [`SCAN_LANES`] independent lanes that the compiler turns into SIMD.
pub fn scan_low(
    isa: Isa,
    yg: &[f64],
    low: &[bool],
    diag: Diagonal<'_>,
    ki: &[f32],
    gmax: f64,
    kii: f64,
) -> (f64, usize) {
    #[cfg(target_arch = "x86_64")]
    if isa.has_avx2_fma() {
        // SAFETY: as in `scan_up`: the CPU has AVX2 and FMA.
        return unsafe {
            match diag {
                Diagonal::Each(d) => scan_low_avx2::<false>(yg, low, d, 0.0, ki, gmax, kii),
                Diagonal::All(u) => scan_low_avx2::<true>(yg, low, &[], u, ki, gmax, kii),
            }
        };
    }
    scan_low_generic(yg, low, diag, ki, gmax, kii)
}

/// The kernel's diagonal Kₜₜ as [`scan_low`] reads it.
#[derive(Clone, Copy, Debug)]
pub enum Diagonal<'a> {
    /// One value per sample.
    Each(&'a [f64]),
    /// One value for every sample (1 in an RBF kernel): nothing to read per sample, which
    /// takes 8 of the 21 bytes the scan reads per sample.
    All(f64),
}

impl Diagonal<'_> {
    /// Kₜₜ.
    #[inline(always)]
    fn at(&self, t: usize) -> f64 {
        match self {
            Diagonal::Each(d) => d[t],
            Diagonal::All(u) => *u,
        }
    }

    /// How many samples it covers, at most (`usize::MAX` for [`Diagonal::All`]).
    fn len(&self) -> usize {
        match self {
            Diagonal::Each(d) => d.len(),
            Diagonal::All(_) => usize::MAX,
        }
    }
}

/// The AVX2 body of [`scan_low`]: with `UNIFORM`, Kₜₜ is `uniform` for every sample and
/// `diag` is not read.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn scan_low_avx2<const UNIFORM: bool>(
    yg: &[f64],
    low: &[bool],
    diag: &[f64],
    uniform: f64,
    ki: &[f32],
    gmax: f64,
    kii: f64,
) -> (f64, usize) {
    use std::arch::x86_64::*;
    const L: usize = SCAN_LANES;
    let mut n = yg.len().min(low.len()).min(ki.len());
    if !UNIFORM {
        n = n.min(diag.len());
    }
    let body = n - n % L;
    let neg_inf = _mm256_set1_pd(f64::NEG_INFINITY);
    let (vgmax, vkii, vtau, two) = (
        _mm256_set1_pd(gmax),
        _mm256_set1_pd(kii),
        _mm256_set1_pd(TAU),
        _mm256_set1_pd(2.0),
    );
    // Kᵢᵢ + Kₜₜ when it is the same for every t.
    let vsum = _mm256_add_pd(vkii, _mm256_set1_pd(uniform));
    let zero = _mm256_setzero_pd();
    // Two independent sets of four lanes (samples base..base+4 and base+4..base+8), so the
    // blends of one do not wait on the other's.
    let mut g2 = [neg_inf; 2];
    let mut num = [zero; 2];
    let mut den = [_mm256_set1_pd(1.0); 2];
    // Indices as f64 (exact below 2⁵³); −1 for none.
    let mut idx = [_mm256_set1_pd(-1.0); 2];
    let mut tv = [
        _mm256_set_pd(3.0, 2.0, 1.0, 0.0),
        _mm256_set_pd(7.0, 6.0, 5.0, 4.0),
    ];
    let step = _mm256_set1_pd(L as f64);
    for base in (0..body).step_by(L) {
        for h in 0..2 {
            let at = base + 4 * h;
            // SAFETY: at + 3 < body ≤ the length of every slice read.
            let v = _mm256_loadu_pd(yg.as_ptr().add(at));
            let sum = if UNIFORM {
                vsum
            } else {
                _mm256_add_pd(vkii, _mm256_loadu_pd(diag.as_ptr().add(at)))
            };
            let k = _mm256_cvtps_pd(_mm_loadu_ps(ki.as_ptr().add(at)));
            let lo = mask4(&low[at..at + 4]);
            g2[h] = _mm256_max_pd(g2[h], _mm256_blendv_pd(neg_inf, v, lo));
            let diff = _mm256_add_pd(vgmax, v);
            let quad = _mm256_max_pd(_mm256_fnmadd_pd(two, k, sum), vtau);
            let sq = _mm256_mul_pd(diff, diff);
            let better =
                _mm256_cmp_pd::<_CMP_GE_OQ>(_mm256_mul_pd(sq, den[h]), _mm256_mul_pd(num[h], quad));
            let take = _mm256_and_pd(
                _mm256_and_pd(lo, _mm256_cmp_pd::<_CMP_GT_OQ>(diff, zero)),
                better,
            );
            num[h] = _mm256_blendv_pd(num[h], sq, take);
            den[h] = _mm256_blendv_pd(den[h], quad, take);
            idx[h] = _mm256_blendv_pd(idx[h], tv[h], take);
            tv[h] = _mm256_add_pd(tv[h], step);
        }
    }
    let (mut a_g2, mut a_num, mut a_den, mut a_idx) = ([0.0; L], [0.0; L], [0.0; L], [0.0; L]);
    for h in 0..2 {
        _mm256_storeu_pd(a_g2[4 * h..].as_mut_ptr(), g2[h]);
        _mm256_storeu_pd(a_num[4 * h..].as_mut_ptr(), num[h]);
        _mm256_storeu_pd(a_den[4 * h..].as_mut_ptr(), den[h]);
        _mm256_storeu_pd(a_idx[4 * h..].as_mut_ptr(), idx[h]);
    }
    let lanes = LaneBests {
        g2: a_g2,
        num: a_num,
        den: a_den,
        idx: a_idx.map(|i| if i < 0.0 { usize::MAX } else { i as usize }),
    };
    let diag = if UNIFORM {
        Diagonal::All(uniform)
    } else {
        Diagonal::Each(&diag[body..n])
    };
    lanes.finish(
        &yg[body..n],
        &low[body..n],
        diag,
        &ki[body..n],
        body,
        gmax,
        kii,
    )
}

/// Per-lane bests of [`scan_low`], then the tail and the combination of the lanes.
struct LaneBests {
    g2: [f64; SCAN_LANES],
    num: [f64; SCAN_LANES],
    den: [f64; SCAN_LANES],
    idx: [usize; SCAN_LANES],
}

impl LaneBests {
    fn new() -> Self {
        LaneBests {
            g2: [f64::NEG_INFINITY; SCAN_LANES],
            num: [0.0; SCAN_LANES],
            den: [1.0; SCAN_LANES],
            idx: [usize::MAX; SCAN_LANES],
        }
    }

    /// Sample `t` (its values given) in lane `l`.
    #[inline(always)]
    fn push(
        &mut self,
        l: usize,
        t: usize,
        (lo, v, d, k): (bool, f64, f64, f32),
        gmax: f64,
        kii: f64,
    ) {
        if lo && v > self.g2[l] {
            self.g2[l] = v;
        }
        let diff = gmax + v;
        let quad = (kii + d - 2.0 * k as f64).max(TAU);
        let sq = diff * diff;
        if lo && diff > 0.0 && sq * self.den[l] >= self.num[l] * quad {
            self.num[l] = sq;
            self.den[l] = quad;
            self.idx[l] = t;
        }
    }

    /// Adds the tail samples (`first` is the index of the first), then combines the lanes:
    /// the largest gain, ties to the later sample.
    #[allow(clippy::too_many_arguments)]
    fn finish(
        mut self,
        yg: &[f64],
        low: &[bool],
        diag: Diagonal<'_>,
        ki: &[f32],
        first: usize,
        gmax: f64,
        kii: f64,
    ) -> (f64, usize) {
        let n = yg.len().min(low.len()).min(ki.len()).min(diag.len());
        for o in 0..n {
            let sample = (low[o], yg[o], diag.at(o), ki[o]);
            self.push(o % SCAN_LANES, first + o, sample, gmax, kii);
        }
        let (mut gmax2, mut j, mut bn, mut bd) = (f64::NEG_INFINITY, usize::MAX, 0.0, 1.0);
        for l in 0..SCAN_LANES {
            gmax2 = gmax2.max(self.g2[l]);
            if self.idx[l] == usize::MAX {
                continue;
            }
            let (a, b) = (self.num[l] * bd, bn * self.den[l]);
            if j == usize::MAX || a > b || (a == b && self.idx[l] > j) {
                (j, bn, bd) = (self.idx[l], self.num[l], self.den[l]);
            }
        }
        (gmax2, j)
    }
}

/// [`scan_low`] in plain loops: the portable path, and what the SIMD one is tested against.
pub fn scan_low_generic(
    yg: &[f64],
    low: &[bool],
    diag: Diagonal<'_>,
    ki: &[f32],
    gmax: f64,
    kii: f64,
) -> (f64, usize) {
    LaneBests::new().finish(yg, low, diag, ki, 0, gmax, kii)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simd_scans_choose_as_the_scalar_ones_ties_included() {
        let mut rng = crate::rng::Rng::new(5);
        for n in [0, 3, 8, 13, 1003] {
            // Values from a small set, so that ties are common.
            let yg: Vec<f64> = (0..n).map(|_| (rng.below(7) as f64 - 3.0) * 0.25).collect();
            let up: Vec<bool> = (0..n).map(|_| rng.below(3) > 0).collect();
            let low: Vec<bool> = (0..n).map(|_| rng.below(3) > 0).collect();
            let diag = vec![1.0; n];
            let ki: Vec<f32> = (0..n).map(|_| rng.below(4) as f32 * 0.25).collect();
            let scalar_up = scan_up_tail(&yg, &up, 0, f64::NEG_INFINITY, usize::MAX);
            for isa in Isa::available() {
                assert_eq!(scan_up(isa, &yg, &up), scalar_up, "{isa:?}, n = {n}");
            }
            // The plain definition: the last maximum.
            let mut want = (f64::NEG_INFINITY, usize::MAX);
            for t in 0..n {
                if up[t] && -yg[t] >= want.0 {
                    want = (-yg[t], t);
                }
            }
            assert_eq!(scalar_up, want);
            for gmax in [0.3, 0.75] {
                let fast = scan_low_generic(&yg, &low, Diagonal::Each(&diag), &ki, gmax, 1.0);
                for isa in Isa::available() {
                    for d in [Diagonal::Each(&diag), Diagonal::All(1.0)] {
                        assert_eq!(
                            fast,
                            scan_low(isa, &yg, &low, d, &ki, gmax, 1.0),
                            "{isa:?}, {d:?}"
                        );
                    }
                }
                // A diagonal that differs per sample is read per sample.
                let varied: Vec<f64> = (0..n).map(|_| 0.5 + 0.5 * rng.below(3) as f64).collect();
                let plain = scan_low_generic(&yg, &low, Diagonal::Each(&varied), &ki, gmax, 1.0);
                for isa in Isa::available() {
                    let got = scan_low(isa, &yg, &low, Diagonal::Each(&varied), &ki, gmax, 1.0);
                    assert_eq!(got, plain, "{isa:?}, varied diagonal");
                }
                // The plain definition, by division: the last sample of the largest gain.
                let (mut g2, mut best, mut j) = (f64::NEG_INFINITY, f64::NEG_INFINITY, usize::MAX);
                for t in (0..n).filter(|&t| low[t]) {
                    g2 = g2.max(yg[t]);
                    let diff = gmax + yg[t];
                    if diff > 0.0 {
                        let gain = diff * diff / (2.0 - 2.0 * ki[t] as f64).max(TAU);
                        if gain >= best {
                            (best, j) = (gain, t);
                        }
                    }
                }
                assert_eq!(fast, (g2, j), "n = {n}, gmax = {gmax}");
            }
        }
    }
}
