//! The one-vs-one decision sums Σ yα·K − ρ of every class pair, in the layout prediction
//! reads: per machine, the support vectors at the box bound (coefficient exactly ±C, about
//! half of them) as bare index lists, the others as (index, coefficient). Each entry is then
//! 4 or 12 bytes instead of 12, and these sums stream from memory alongside the support
//! vectors, so bytes are time. The indexed sums run per [`Isa`]: AVX2 loads into eight partial
//! sums, portable scalar loads.

mod single;

use super::pair::PairMachine;
use super::store::Store;
use crate::isa::Isa;
use crate::prelude::*;

/// One machine's slices of [`PairSums`]'s arrays.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Machine {
    /// The class a positive decision votes for.
    pub pos: usize,
    /// The class a negative decision votes for.
    pub neg: usize,
    /// The machine's offset ρ.
    pub rho: f64,
    /// `index[upper.0..upper.1]`: coefficient +C.
    pub upper: (usize, usize),
    /// `index[lower.0..lower.1]`: coefficient −C.
    pub lower: (usize, usize),
    /// `index[free.0..free.1]`, coefficients `coef[free.0 - coef_shift..]`.
    pub free: (usize, usize),
    /// Where the free entries' coefficients start, counted back from their indices.
    pub coef_shift: usize,
}

/// The decision sums of a set of machines, over a kernel row of `count` values followed by
/// one zero (see [`PairSums::kernel_len`]).
#[derive(Clone, Debug)]
pub struct PairSums {
    machines: Vec<Machine>,
    bound: f64,
    index: Store<Vec<u32>, u32>,
    /// Empty for sums read in place ([`Self::from_static`]), which run in `f32` only.
    coef: Vec<f64>,
    /// `coef` rounded to `f32`, for [`Self::decisions_single`].
    coef32: Store<Vec<f32>, f32>,
    count: usize,
}

impl PairSums {
    /// The layout of `machines` over `count` support vectors, for box constraint `c`.
    ///
    /// An index at or past `count` (a model that fails `SvmModel::validate`) is pointed at
    /// the kernel row's trailing zero, so the sums never read out of bounds.
    pub fn new(machines: &[PairMachine], c: f64, count: usize) -> Self {
        let clamp = |s: u32| (s as usize).min(count) as u32;
        let mut index = Vec::new();
        let mut coef = Vec::new();
        let mut out = Vec::with_capacity(machines.len());
        for m in machines {
            let entries = || m.sv.iter().zip(&m.coef);
            let start = index.len();
            index.extend(entries().filter(|(_, &a)| a == c).map(|(&s, _)| clamp(s)));
            let upper = (start, index.len());
            index.extend(entries().filter(|(_, &a)| a == -c).map(|(&s, _)| clamp(s)));
            let lower = (upper.1, index.len());
            let coef_shift = index.len() - coef.len();
            for (&s, &a) in entries().filter(|(_, &a)| a != c && a != -c) {
                index.push(clamp(s));
                coef.push(a);
            }
            out.push(Machine {
                pos: m.pos,
                neg: m.neg,
                rho: m.rho,
                upper,
                lower,
                free: (lower.1, index.len()),
                coef_shift,
            });
        }
        PairSums {
            machines: out,
            bound: c,
            coef32: Store::Owned(coef.iter().map(|&a| a as f32).collect()),
            index: Store::Owned(index),
            coef,
            count,
        }
    }

    /// Each machine's ranges, for [`Self::from_static`].
    pub fn machines(&self) -> &[Machine] {
        &self.machines
    }

    /// The support-vector index of every entry, machine by machine.
    pub fn index(&self) -> &[u32] {
        &self.index
    }

    /// The free entries' coefficients, rounded to `f32`.
    pub fn coef32(&self) -> &[f32] {
        &self.coef32
    }

    /// The box bound C.
    pub fn bound(&self) -> f64 {
        self.bound
    }

    /// Whether the `f64` sums can run: not for sums read in place, which hold `f32`
    /// coefficients only.
    pub fn has_double(&self) -> bool {
        self.coef.len() == self.coef32.len()
    }

    /// Length of the kernel row [`Self::decisions`] reads: `count` values and a zero.
    pub fn kernel_len(&self) -> usize {
        self.count + 1
    }

    /// Number of machines.
    pub fn len(&self) -> usize {
        self.machines.len()
    }

    /// Whether there are no machines.
    pub fn is_empty(&self) -> bool {
        self.machines.is_empty()
    }

    /// The (pos, neg) classes of machine `m`.
    pub fn classes_of(&self, m: usize) -> (usize, usize) {
        (self.machines[m].pos, self.machines[m].neg)
    }

    /// Writes each machine's decision value into `out` (one per machine), from `kernel`
    /// ([`Self::kernel_len`] long, last value zero), with the widest instruction set the
    /// CPU has. Allocates nothing.
    ///
    /// # Panics
    /// If `kernel` is shorter than [`Self::kernel_len`] or `out` than [`Self::len`].
    pub fn decisions(&self, kernel: &[f32], out: &mut [f64]) {
        self.decisions_with(Isa::detect(), kernel, out)
    }

    /// [`Self::decisions`] compiled for `isa`.
    pub fn decisions_with(&self, isa: Isa, kernel: &[f32], out: &mut [f64]) {
        if !self.has_double() {
            // Read in place: `f32` coefficients only.
            return self.decisions_single(kernel, out);
        }
        assert!(kernel.len() >= self.kernel_len() && out.len() >= self.machines.len());
        let kernel = &kernel[..self.kernel_len()];
        #[cfg(not(target_arch = "x86_64"))]
        let _ = isa;
        #[cfg(target_arch = "x86_64")]
        if isa.has_avx2_fma() {
            // SAFETY: an `Isa` with AVX2 and FMA exists only when detection found them, and
            // every index is at most `count` (`new` clamps them) < `kernel.len()`.
            return unsafe { self.run_avx2(kernel, out) };
        }
        // SAFETY: as above, every index is below `kernel.len()`.
        unsafe { self.run::<Portable>(kernel, out) }
    }

    /// Whether [`Self::decisions_of_four`] has a body for `isa` (AVX2).
    pub fn has_four(isa: Isa) -> bool {
        cfg!(target_arch = "x86_64") && isa.has_avx2_fma()
    }

    /// Each machine's decision value for four inputs at once, from their kernel rows
    /// interleaved (`kernel4[4s + w]`: input `w`'s value for vector `s`, for `s` up to and
    /// including the trailing zero, [`Self::kernel_len`] of them), into `out[4m + w]`. The
    /// same values, to the bit, as [`Self::decisions_with`] for AVX2 on each input's row:
    /// each of the eight partial sums that path keeps is kept here too, for four inputs side
    /// by side, so an entry is one load of four values instead of four loads. Only AVX2 has
    /// this body ([`Self::has_four`]); for another `isa` nothing is written and it returns
    /// false.
    ///
    /// # Panics
    /// If `kernel4` is shorter than 4 × [`Self::kernel_len`] or `out` than 4 × [`Self::len`].
    pub fn decisions_of_four(&self, isa: Isa, kernel4: &[f32], out: &mut [f64]) -> bool {
        assert!(kernel4.len() >= 4 * self.kernel_len() && out.len() >= 4 * self.machines.len());
        if !self.has_double() {
            return false;
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = isa;
        #[cfg(target_arch = "x86_64")]
        if Self::has_four(isa) {
            // SAFETY: an `Isa` with AVX2 and FMA exists only when detection found them, and every
            // index is at most `count` (`new` clamps them), so 4·index + 3 < kernel4.len().
            unsafe { self.four_avx2(kernel4, out) };
            return true;
        }
        false
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn four_avx2(&self, kernel4: &[f32], out: &mut [f64]) {
        use core::arch::x86_64::*;
        let bound = _mm256_set1_pd(self.bound);
        for (m, o) in self.machines.iter().zip(out.chunks_exact_mut(4)) {
            let up = sum_of_four::<false>(&self.index[m.upper.0..m.upper.1], &[], kernel4);
            let low = sum_of_four::<false>(&self.index[m.lower.0..m.lower.1], &[], kernel4);
            let free = sum_of_four::<true>(
                &self.index[m.free.0..m.free.1],
                &self.coef[m.free.0 - m.coef_shift..m.free.1 - m.coef_shift],
                kernel4,
            );
            let d = _mm256_sub_pd(
                _mm256_add_pd(_mm256_mul_pd(bound, _mm256_sub_pd(up, low)), free),
                _mm256_set1_pd(m.rho),
            );
            _mm256_storeu_pd(o.as_mut_ptr(), d);
        }
    }

    /// The sums by the indexed sums `G`. Safety: every index < `kernel.len()`.
    #[inline(always)]
    unsafe fn run<G: Gather>(&self, kernel: &[f32], out: &mut [f64]) {
        for (m, o) in self.machines.iter().zip(out.iter_mut()) {
            let up = G::sum::<false>(&self.index[m.upper.0..m.upper.1], &[], kernel);
            let low = G::sum::<false>(&self.index[m.lower.0..m.lower.1], &[], kernel);
            let free = G::sum::<true>(
                &self.index[m.free.0..m.free.1],
                &self.coef[m.free.0 - m.coef_shift..m.free.1 - m.coef_shift],
                kernel,
            );
            *o = self.bound * (up - low) + free - m.rho;
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn run_avx2(&self, kernel: &[f32], out: &mut [f64]) {
        self.run::<Avx2>(kernel, out)
    }
}

/// Indexed sums over a kernel row: Σ coef · kernel[i] over `idx`, or with `WEIGHTED` false
/// the bare Σ kernel[i] (`coef` is then not read). Safety: every index < `kernel.len()`,
/// `coef` is as long as `idx` when weighted, and the caller has the instruction set the
/// implementation uses.
trait Gather {
    unsafe fn sum<const WEIGHTED: bool>(idx: &[u32], coef: &[f64], kernel: &[f32]) -> f64;
}

/// The scalar sum of entries `from..` (the SIMD bodies' remainder, or everything).
/// Safety: as [`Gather::sum`].
#[inline(always)]
unsafe fn scalar_tail<const WEIGHTED: bool>(
    idx: &[u32],
    coef: &[f64],
    kernel: &[f32],
    from: usize,
) -> f64 {
    let mut total = 0.0;
    for e in from..idx.len() {
        let k = f64::from(*kernel.get_unchecked(*idx.get_unchecked(e) as usize));
        total += if WEIGHTED {
            *coef.get_unchecked(e) * k
        } else {
            k
        };
    }
    total
}

/// Scalar loads, four partial sums (one dependent chain would wait on each addition).
struct Portable;

impl Gather for Portable {
    #[inline(always)]
    unsafe fn sum<const WEIGHTED: bool>(idx: &[u32], coef: &[f64], kernel: &[f32]) -> f64 {
        let mut acc = [0.0f64; 4];
        let body = idx.len() / 4 * 4;
        for e in (0..body).step_by(4) {
            for j in 0..4 {
                let k = f64::from(*kernel.get_unchecked(*idx.get_unchecked(e + j) as usize));
                acc[j] += if WEIGHTED {
                    *coef.get_unchecked(e + j) * k
                } else {
                    k
                };
            }
        }
        (acc[0] + acc[1]) + (acc[2] + acc[3]) + scalar_tail::<WEIGHTED>(idx, coef, kernel, body)
    }
}

/// AVX2 with FMA: eight partial sums (entry `e` of each group of eight in partial `e mod 8`),
/// as two vectors of four lanes would keep them, each entry loaded on its own. The same value
/// to the bit as the hardware gathers into those lanes ([`Avx2Gather`], tested): the same
/// fused multiply-adds per partial, combined in the same order. Loads, because on AMD Zen 3
/// a gather of four is microcoded and slower than four loads (2026-12-18, `benches/predict`).
/// Safety: as [`Gather::sum`], and the caller has FMA (else `mul_add` is a library call).
#[cfg(target_arch = "x86_64")]
struct Avx2;

#[cfg(target_arch = "x86_64")]
impl Gather for Avx2 {
    #[inline(always)]
    unsafe fn sum<const WEIGHTED: bool>(idx: &[u32], coef: &[f64], kernel: &[f32]) -> f64 {
        let mut acc = [0.0f64; 8];
        let body = idx.len() / 8 * 8;
        // Plain loops and no closures: a closure could be compiled without the target features.
        for i in (0..body).step_by(8) {
            for (l, a) in acc.iter_mut().enumerate() {
                let k = f64::from(*kernel.get_unchecked(*idx.get_unchecked(i + l) as usize));
                *a = if WEIGHTED {
                    (*coef.get_unchecked(i + l)).mul_add(k, *a)
                } else {
                    *a + k
                };
            }
        }
        // Two vectors' lanes added (partials l and l + 4), then (v0 + v2) + (v1 + v3).
        let v = [
            acc[0] + acc[4],
            acc[1] + acc[5],
            acc[2] + acc[6],
            acc[3] + acc[7],
        ];
        ((v[0] + v[2]) + (v[1] + v[3])) + scalar_tail::<WEIGHTED>(idx, coef, kernel, body)
    }
}

/// [`Avx2`]'s sums through AVX2 gathers, 4 lanes × 2 accumulators: what the loads are held to.
#[cfg(all(test, target_arch = "x86_64"))]
struct Avx2Gather;

#[cfg(all(test, target_arch = "x86_64"))]
impl Gather for Avx2Gather {
    #[inline(always)]
    unsafe fn sum<const WEIGHTED: bool>(idx: &[u32], coef: &[f64], kernel: &[f32]) -> f64 {
        use core::arch::x86_64::*;
        let (mut a0, mut a1) = (_mm256_setzero_pd(), _mm256_setzero_pd());
        let body = idx.len() / 8 * 8;
        let (p, c, k) = (idx.as_ptr(), coef.as_ptr(), kernel.as_ptr());
        for i in (0..body).step_by(8) {
            let i0 = _mm_loadu_si128(p.add(i) as *const __m128i);
            let i1 = _mm_loadu_si128(p.add(i + 4) as *const __m128i);
            let k0 = _mm256_cvtps_pd(_mm_i32gather_ps::<4>(k, i0));
            let k1 = _mm256_cvtps_pd(_mm_i32gather_ps::<4>(k, i1));
            if WEIGHTED {
                a0 = _mm256_fmadd_pd(_mm256_loadu_pd(c.add(i)), k0, a0);
                a1 = _mm256_fmadd_pd(_mm256_loadu_pd(c.add(i + 4)), k1, a1);
            } else {
                a0 = _mm256_add_pd(a0, k0);
                a1 = _mm256_add_pd(a1, k1);
            }
        }
        let v = _mm256_add_pd(a0, a1);
        let h = _mm_add_pd(_mm256_castpd256_pd128(v), _mm256_extractf128_pd::<1>(v));
        _mm_cvtsd_f64(_mm_add_sd(h, _mm_unpackhi_pd(h, h)))
            + scalar_tail::<WEIGHTED>(idx, coef, kernel, body)
    }
}

/// [`Avx2::sum`] for four interleaved kernel rows (`kernel4[4s + w]`), lane `w` of the
/// result for row `w`: the same eight partial sums (entry `e` of each group of eight in
/// partial `e mod 8`), combined in the same order, then the same sequential tail.
/// Safety: 4·index + 3 < `kernel4.len()` for every index, `coef` as long as `idx` when
/// weighted, and the CPU has AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx2,fma")]
unsafe fn sum_of_four<const WEIGHTED: bool>(
    idx: &[u32],
    coef: &[f64],
    kernel4: &[f32],
) -> core::arch::x86_64::__m256d {
    use core::arch::x86_64::*;
    let mut acc = [_mm256_setzero_pd(); 8];
    let body = idx.len() / 8 * 8;
    let (p, c, k) = (idx.as_ptr(), coef.as_ptr(), kernel4.as_ptr());
    // Plain loops and no closures: a closure could be compiled without the target features.
    for i in (0..body).step_by(8) {
        for (l, a) in acc.iter_mut().enumerate() {
            let kv = _mm256_cvtps_pd(_mm_loadu_ps(k.add(4 * *p.add(i + l) as usize)));
            *a = if WEIGHTED {
                _mm256_fmadd_pd(_mm256_set1_pd(*c.add(i + l)), kv, *a)
            } else {
                _mm256_add_pd(*a, kv)
            };
        }
    }
    // Avx2::sum: v = a0 + a1, then (v0 + v2) + (v1 + v3).
    let v = [
        _mm256_add_pd(acc[0], acc[4]),
        _mm256_add_pd(acc[1], acc[5]),
        _mm256_add_pd(acc[2], acc[6]),
        _mm256_add_pd(acc[3], acc[7]),
    ];
    let total = _mm256_add_pd(_mm256_add_pd(v[0], v[2]), _mm256_add_pd(v[1], v[3]));
    let mut tail = _mm256_setzero_pd();
    for e in body..idx.len() {
        let kv = _mm256_cvtps_pd(_mm_loadu_ps(k.add(4 * *p.add(e) as usize)));
        tail = _mm256_add_pd(
            tail,
            if WEIGHTED {
                _mm256_mul_pd(_mm256_set1_pd(*c.add(e)), kv)
            } else {
                kv
            },
        );
    }
    _mm256_add_pd(total, tail)
}

#[cfg(test)]
mod tests {
    use super::*;
    #[allow(unused_imports)]
    use crate::prelude::*;
    use crate::rng::Rng;

    /// Direct sums in `f64`, in the machines' own order.
    fn direct(machines: &[PairMachine], kernel: &[f32]) -> Vec<f64> {
        machines
            .iter()
            .map(|m| {
                m.sv.iter()
                    .zip(&m.coef)
                    .map(|(&s, &a)| a * f64::from(kernel.get(s as usize).copied().unwrap_or(0.0)))
                    .sum::<f64>()
                    - m.rho
            })
            .collect()
    }

    /// Machines over `count` vectors with lengths around the SIMD widths, so bodies and tails
    /// both run; about half the coefficients at ±`c` as in a trained model.
    fn random_machines(rng: &mut Rng, count: usize, c: f64) -> Vec<PairMachine> {
        (0..12)
            .map(|m| {
                let n = [0, 1, 7, 8, 15, 16, 17, 33, 64, 99, 300, 650][m];
                let sv = (0..n).map(|_| rng.below(count) as u32).collect();
                let coef = (0..n)
                    .map(|_| match rng.below(4) {
                        0 => c,
                        1 => -c,
                        _ => c * (2.0 * rng.uniform() - 1.0),
                    })
                    .collect();
                PairMachine {
                    pos: m % 3,
                    neg: 3,
                    sv,
                    coef,
                    rho: rng.normal(),
                }
            })
            .collect()
    }

    /// Random machines over `count` = 700 vectors at C = 2, their sums, a kernel row (with
    /// its trailing zero) and the direct sums of that row.
    fn fixture(seed: u64) -> (Vec<PairMachine>, PairSums, Vec<f32>, Vec<f64>) {
        let mut rng = Rng::new(seed);
        let (count, c) = (700, 2.0);
        let machines = random_machines(&mut rng, count, c);
        let sums = PairSums::new(&machines, c, count);
        let mut kernel: Vec<f32> = (0..count).map(|_| rng.uniform() as f32).collect();
        kernel.push(0.0);
        let want = direct(&machines, &kernel);
        (machines, sums, kernel, want)
    }

    #[test]
    fn single_precision_sums_are_within_f32_rounding_of_the_direct_ones() {
        let (machines, sums, kernel, want) = fixture(11);
        let mut got = vec![f64::NAN; machines.len()];
        sums.decisions_single(&kernel, &mut got);
        for (m, (g, w)) in got.iter().zip(&want).enumerate() {
            // Each of n terms rounded once in f32 and summed: n·2⁻²⁴ of the terms' magnitude.
            let n = machines[m].coef.len() as f64 + 1.0;
            let scale: f64 = machines[m].coef.iter().map(|a| a.abs()).sum::<f64>() + 1.0;
            assert!((g - w).abs() <= n * 6e-8 * scale, "machine {m}: {g} vs {w}");
        }
    }

    #[test]
    fn every_variant_gives_the_direct_sums() {
        let (machines, sums, kernel, want) = fixture(5);
        let mut rng = Rng::new(6);
        let count = sums.kernel_len() - 1;
        for isa in Isa::available() {
            let mut got = vec![f64::NAN; machines.len()];
            sums.decisions_with(isa, &kernel, &mut got);
            for (m, (g, w)) in got.iter().zip(&want).enumerate() {
                let scale: f64 = machines[m].coef.iter().map(|a| a.abs()).sum::<f64>() + 1.0;
                assert!(
                    (g - w).abs() <= 1e-14 * scale,
                    "{isa:?}, machine {m}: {g} vs {w}"
                );
            }
        }
        assert_eq!(sums.classes_of(4), (1, 3));
        // Four rows at once: each one's AVX2 sums, to the bit.
        let rows: Vec<Vec<f32>> = (0..4)
            .map(|_| {
                let mut row: Vec<f32> = (0..count).map(|_| rng.uniform() as f32).collect();
                row.push(0.0);
                row
            })
            .collect();
        let mut kernel4 = vec![0.0f32; 4 * sums.kernel_len()];
        for (w, row) in rows.iter().enumerate() {
            for (s, &k) in row.iter().enumerate() {
                kernel4[4 * s + w] = k;
            }
        }
        for isa in Isa::available() {
            let mut four = vec![f64::NAN; 4 * machines.len()];
            let done = sums.decisions_of_four(isa, &kernel4, &mut four);
            assert_eq!(done, PairSums::has_four(isa), "{isa:?}");
            if !done {
                continue;
            }
            for (w, row) in rows.iter().enumerate() {
                let mut one = vec![f64::NAN; machines.len()];
                sums.decisions_with(isa, row, &mut one);
                for (m, &d) in one.iter().enumerate() {
                    assert_eq!(
                        d.to_bits(),
                        four[4 * m + w].to_bits(),
                        "{isa:?}, row {w}, machine {m}"
                    );
                }
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn run_gathers(sums: &PairSums, kernel: &[f32], out: &mut [f64]) {
        sums.run::<Avx2Gather>(kernel, out)
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_avx2_loads_sum_what_the_hardware_gathers_sum_to_the_bit() {
        let Some(avx2) = Isa::avx2_fma() else {
            return;
        };
        let mut rng = Rng::new(9);
        for (count, c) in [(700, 2.0), (5_000, 1e3), (40, 0.01)] {
            let machines = random_machines(&mut rng, count, c);
            let sums = PairSums::new(&machines, c, count);
            let mut kernel: Vec<f32> = (0..count)
                .map(|_| (rng.uniform() as f32).powi(1 + rng.below(6) as i32))
                .collect();
            kernel.push(0.0);
            let (mut loads, mut gathers) = (vec![0.0; 12], vec![1.0; 12]);
            sums.decisions_with(avx2, &kernel, &mut loads);
            // SAFETY: the CPU has AVX2 and FMA (checked above); `new` clamps every index.
            unsafe { run_gathers(&sums, &kernel, &mut gathers) };
            for (m, (l, g)) in loads.iter().zip(&gathers).enumerate() {
                assert_eq!(
                    l.to_bits(),
                    g.to_bits(),
                    "{count} vectors, machine {m}: {l} vs {g}"
                );
            }
        }
    }

    #[test]
    fn indices_past_the_vectors_read_the_trailing_zero() {
        let machines = vec![PairMachine {
            pos: 0,
            neg: 1,
            sv: vec![0, 9, 1, 40],
            coef: vec![1.0, -1.0, 0.5, 0.25],
            rho: 0.0,
        }];
        let sums = PairSums::new(&machines, 1.0, 2);
        assert_eq!(sums.kernel_len(), 3);
        for isa in Isa::available() {
            let mut out = [0.0];
            sums.decisions_with(isa, &[0.5, 0.25, 0.0], &mut out);
            assert_eq!(out[0], 0.5 + 0.5 * 0.25, "{isa:?}");
        }
    }
}
