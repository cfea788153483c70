//! The planned multi-level DWT.

use super::{coeff_len, Wavelet};
use crate::error::{Error, Result};
use crate::math::Real;
use crate::prelude::*;

/// A multi-level DWT for one signal length, wavelet and level, with all buffers owned.
///
/// `decompose` reproduces `pywt.wavedec(x, wavelet, mode='symmetric', level)`;
/// `approximation` computes only the low-pass path (the approximation at the last level),
/// which is all the paper's features need. Neither allocates. `T` is the precision it
/// computes in: `f64` (PyWavelets' own), or `f32` for a controller without a double FPU.
#[derive(Clone, Debug)]
pub struct DwtPlan<T: Real = f64> {
    wavelet: Wavelet,
    n: usize,
    /// `lens[l]`: coefficient count after level `l + 1`.
    lens: Vec<usize>,
    /// Filters reversed, so one output is a dot product with a contiguous slice.
    lo_rev: Vec<T>,
    hi_rev: Vec<T>,
    /// Symmetrically extended input of one level (length `len + 2 (taps − 1)`).
    ext: Vec<T>,
    /// Approximation of the current level, and of the one before (ping-pong).
    approx: [Vec<T>; 2],
    /// Which of `approx` holds the final approximation after a run.
    last: usize,
    /// Detail coefficients per level (index 0 = level 1).
    details: Vec<Vec<T>>,
}

impl<T: Real> DwtPlan<T> {
    /// Plans a `level`-level DWT of signals of length `n`.
    pub fn new(n: usize, wavelet: Wavelet, level: usize) -> Result<Self> {
        if n == 0 {
            return Err(Error::config("features.window", "DWT of an empty signal"));
        }
        if level == 0 {
            return Err(Error::config(
                "features.level",
                "DWT level must be at least 1",
            ));
        }
        let taps = wavelet.filter_len();
        let mut lens = Vec::with_capacity(level);
        let mut len = n;
        for _ in 0..level {
            len = coeff_len(len, taps);
            lens.push(len);
        }
        let rev = |f: &[f64]| f.iter().rev().map(|&v| T::from_f64(v)).collect::<Vec<T>>();
        // A signal shorter than the filter grows from level to level, so size by the longest.
        let longest_out = lens.iter().copied().max().unwrap_or(n);
        let longest_in = n.max(longest_out);
        Ok(DwtPlan {
            wavelet,
            n,
            lo_rev: rev(wavelet.dec_lo()),
            hi_rev: rev(wavelet.dec_hi()),
            ext: vec![T::default(); longest_in + 2 * (taps - 1)],
            approx: [
                vec![T::default(); longest_out],
                vec![T::default(); longest_out],
            ],
            last: 0,
            details: lens.iter().map(|&l| vec![T::default(); l]).collect(),
            lens,
        })
    }

    /// The wavelet this plan uses.
    pub fn wavelet(&self) -> Wavelet {
        self.wavelet
    }

    /// The input length this plan was made for.
    pub fn input_len(&self) -> usize {
        self.n
    }

    /// The number of levels.
    pub fn level(&self) -> usize {
        self.lens.len()
    }

    /// Length of the approximation at the last level.
    pub fn approx_len(&self) -> usize {
        self.lens[self.lens.len() - 1]
    }

    /// Computes only the approximation coefficients at the last level and returns them.
    pub fn approximation(&mut self, x: &[T]) -> Result<&[T]> {
        self.run(x, false)?;
        Ok(&self.approx[self.last][..self.approx_len()])
    }

    /// Full decomposition; read the result with [`Self::approx`] and [`Self::detail`].
    pub fn decompose(&mut self, x: &[T]) -> Result<()> {
        self.run(x, true)
    }

    /// Approximation at the last level from the latest run.
    pub fn approx(&self) -> &[T] {
        &self.approx[self.last][..self.approx_len()]
    }

    /// Detail coefficients of `level` (1-based) from the latest [`Self::decompose`].
    pub fn detail(&self, level: usize) -> Option<&[T]> {
        self.details
            .get(level.checked_sub(1)?)
            .map(|d| d.as_slice())
    }

    /// The coefficients in `pywt.wavedec` order: `[cA_L, cD_L, …, cD_1]`.
    pub fn coeffs(&self) -> Vec<&[T]> {
        let mut out = vec![self.approx()];
        out.extend(self.details.iter().rev().map(|d| d.as_slice()));
        out
    }

    fn run(&mut self, x: &[T], with_details: bool) -> Result<()> {
        if x.len() != self.n {
            return Err(Error::data(
                format!(
                    "DWT ({}, planned for {} samples)",
                    self.wavelet.name(),
                    self.n
                ),
                format!("got a signal of {} samples", x.len()),
            ));
        }
        let taps = self.lo_rev.len();
        let mut src_len = self.n;
        for l in 0..self.lens.len() {
            let out_len = self.lens[l];
            // Level 1 reads the caller's signal; later levels the previous approximation.
            let (cur, prev) = if l % 2 == 0 { (0, 1) } else { (1, 0) };
            {
                let src: &[T] = if l == 0 {
                    x
                } else {
                    &self.approx[prev][..src_len]
                };
                extend_symmetric(src, taps - 1, &mut self.ext[..src_len + 2 * (taps - 1)]);
            }
            let ext_len = src_len + 2 * (taps - 1);
            let ext = &self.ext[..ext_len];
            let (a0, a1) = self.approx.split_at_mut(1);
            let dst = if cur == 0 { &mut a0[0] } else { &mut a1[0] };
            convolve_down(ext, &self.lo_rev, &mut dst[..out_len]);
            if with_details {
                convolve_down(ext, &self.hi_rev, &mut self.details[l][..out_len]);
            }
            self.last = cur;
            src_len = out_len;
        }
        Ok(())
    }
}

/// Writes `src` with `pad` samples of half-sample symmetric extension on each side
/// (PyWavelets' `symmetric`: … x1 x0 | x0 x1 … xn−1 | xn−1 xn−2 …), reflecting again as
/// often as needed when the signal is shorter than the padding.
fn extend_symmetric<T: Copy>(src: &[T], pad: usize, ext: &mut [T]) {
    let n = src.len();
    ext[pad..pad + n].copy_from_slice(src);
    if pad <= n {
        // One reflection on each side: the mirror images, without the modulo below.
        for (e, s) in ext[..pad].iter_mut().zip(src[..pad].iter().rev()) {
            *e = *s;
        }
        for (e, s) in ext[pad + n..pad + n + pad].iter_mut().zip(src.iter().rev()) {
            *e = *s;
        }
        return;
    }
    let period = 2 * n;
    let mirror = |i: isize| -> T {
        let m = i.rem_euclid(period as isize) as usize;
        if m < n {
            src[m]
        } else {
            src[period - 1 - m]
        }
    };
    for m in 0..pad {
        ext[m] = mirror(m as isize - pad as isize);
        ext[pad + n + m] = mirror((n + m) as isize);
    }
}

/// `$fixed!(T)` for the filter lengths with a fixed-size loop (even, 2 to 20), `$other`
/// for the rest.
macro_rules! by_taps {
    ($taps:expr, $fixed:ident, $other:expr) => {
        match $taps {
            2 => $fixed!(2),
            4 => $fixed!(4),
            6 => $fixed!(6),
            8 => $fixed!(8),
            10 => $fixed!(10),
            12 => $fixed!(12),
            14 => $fixed!(14),
            16 => $fixed!(16),
            18 => $fixed!(18),
            20 => $fixed!(20),
            _ => $other,
        }
    };
}

/// `out[k] = Σ_j h[j] · x[2k + 1 − j]` (j ascending, PyWavelets' summation order), where
/// `filt_rev` is h reversed and `ext` the extended signal: the taps of output k are the
/// contiguous slice `ext[2k + 1 .. 2k + 1 + taps]`, walked from its end. Filter lengths 2
/// to 20 take a loop of fixed length (unrolled). Portable code, no intrinsics: AVX2 lanes
/// saved about 0.25 µs of the 1.4 µs that the five level-3 approximations of a 125-sample
/// channel take, half a microsecond of a decision (EPYC VM, 2026-12-22).
// Out of line, as one function per precision with every filter length unrolled: inlined
// into `run`, its loops came out a quarter slower (sym4, EPYC, 2026-12-22).
#[inline(never)]
fn convolve_down<T: Real>(ext: &[T], filt_rev: &[T], out: &mut [T]) {
    macro_rules! fixed {
        ($t:literal) => {
            convolve_fixed::<T, $t>(ext, filt_rev, out)
        };
    }
    by_taps!(filt_rev.len(), fixed, {
        let taps = filt_rev.len();
        for (k, o) in out.iter_mut().enumerate() {
            let s = &ext[2 * k + 1..2 * k + 1 + taps];
            *o = s
                .iter()
                .rev()
                .zip(filt_rev.iter().rev())
                .map(|(&a, &b)| a * b)
                .sum();
        }
    })
}

/// [`convolve_down`] for a filter of `T` taps.
#[inline(always)]
fn convolve_fixed<R: Real, const T: usize>(ext: &[R], filt_rev: &[R], out: &mut [R]) {
    let mut h = [R::default(); T];
    h.copy_from_slice(filt_rev);
    for (k, o) in out.iter_mut().enumerate() {
        let s: &[R; T] = ext[2 * k + 1..2 * k + 1 + T]
            .try_into()
            .expect("slice of length T");
        let mut acc = R::default();
        for t in (0..T).rev() {
            acc += s[t] * h[t];
        }
        *o = acc;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[allow(unused_imports)]
    use crate::prelude::*;

    /// Direct evaluation of the definition, with the mirror computed per tap.
    fn naive_level(x: &[f64], h: &[f64]) -> Vec<f64> {
        let n = x.len() as isize;
        let f = h.len();
        let at = |i: isize| {
            let m = i.rem_euclid(2 * n);
            if m < n {
                x[m as usize]
            } else {
                x[(2 * n - 1 - m) as usize]
            }
        };
        (0..coeff_len(x.len(), f))
            .map(|k| {
                (0..f)
                    .map(|j| h[j] * at(2 * k as isize + 1 - j as isize))
                    .sum()
            })
            .collect()
    }

    #[test]
    fn the_f32_plan_is_within_f32_rounding_of_the_f64_one() {
        for name in ["haar", "db4", "sym4", "coif2", "bior4.4"] {
            let w = Wavelet::by_name(name).unwrap();
            let n = 125;
            let x: Vec<f64> = (0..n).map(|i| ((i * 37 % 11) as f64 - 5.0) * 0.3).collect();
            let x32: Vec<f32> = x.iter().map(|&v| v as f32).collect();
            let mut wide = DwtPlan::<f64>::new(n, w, 3).unwrap();
            let mut narrow = DwtPlan::<f32>::new(n, w, 3).unwrap();
            let a = wide.approximation(&x).unwrap().to_vec();
            let b = narrow.approximation(&x32).unwrap();
            let peak = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for (p, q) in a.iter().zip(b) {
                assert!(
                    (p - f64::from(*q)).abs() <= 1e-6 * peak,
                    "{name}: {p} vs {q}"
                );
            }
        }
    }

    #[test]
    fn matches_naive_convolution_to_the_bit_on_short_and_long_signals() {
        // Every filter length with a fixed loop (2 … 20), and longer ones (coif5: 30).
        for name in [
            "haar", "db2", "db3", "db4", "bior4.4", "coif2", "db7", "sym8", "db9", "sym10",
            "coif5", "bior6.8",
        ] {
            let w = Wavelet::by_name(name).unwrap();
            for n in [1usize, 2, 3, 7, 30, 31, 64, 125, 250] {
                let x: Vec<f64> = (0..n).map(|i| ((i * 37 % 11) as f64 - 5.0) * 0.3).collect();
                let mut plan = DwtPlan::new(n, w, 2).unwrap();
                plan.decompose(&x).unwrap();
                let a1 = naive_level(&x, w.dec_lo());
                let d1 = naive_level(&x, w.dec_hi());
                let a2 = naive_level(&a1, w.dec_lo());
                let d2 = naive_level(&a1, w.dec_hi());
                for (got, want) in [
                    (plan.approx(), &a2),
                    (plan.detail(2).unwrap(), &d2),
                    (plan.detail(1).unwrap(), &d1),
                ] {
                    assert_eq!(got.len(), want.len(), "{name} n={n}");
                    for (g, w) in got.iter().zip(want.iter()) {
                        assert_eq!(g.to_bits(), w.to_bits(), "{name} n={n}: {g} against {w}");
                    }
                }
            }
        }
    }

    #[test]
    fn wrong_length_is_an_error_not_a_panic() {
        let mut plan = DwtPlan::new(10, Wavelet::by_name("db2").unwrap(), 1).unwrap();
        let err = plan.approximation(&[0.0; 9]).unwrap_err().to_string();
        assert!(err.contains("9 samples"), "{err}");
    }
}
