//! The registry's formulas that are not one expression: LibEMG's DFTR bins, TD-PSD, Burg's
//! AR coefficients, the wavelet family's logarithms and entropies, scipy's moment ratios.

use super::catalogue::Feature;
use crate::features::vmath::{ln_into, sum_by, sum_by2};
use Feature as F;

/// DFTR's upper bin edges in Hz (LibEMG); the first bin starts at 20 Hz.
pub(super) const DFTR_UPPER: [f64; 6] = [92.0, 163.0, 235.0, 305.0, 378.0, 450.0];

/// `out[i] = x[i + 1] − x[i]` (`out` one shorter than `x`), over slices so that the loop
/// runs in lanes.
pub(super) fn differences(x: &[f64], out: &mut [f64]) {
    for ((o, a), b) in out.iter_mut().zip(x).zip(&x[1..]) {
        *o = b - a;
    }
}

pub(super) fn dftr_bins(fs: f64) -> usize {
    DFTR_UPPER.iter().filter(|&&u| u < fs / 2.0).count()
}

pub(super) fn finite(v: f64) -> f64 {
    if v.is_finite() {
        v
    } else {
        0.0
    }
}

pub(super) fn sign(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The log-moment of Khushaba's TD-PSD features, as LibEMG's `closure`, from the three
/// moments after their 0.1-th power and division by 0.1.
pub(super) fn tdpsd(f: Feature, m0: f64, m2: f64, m4: f64) -> f64 {
    match f {
        F::M0 => m0.abs().ln(),
        F::M2 => (m0 - m2).abs().ln(),
        F::M4 => (m0 - m4).abs().ln(),
        F::SPARSI => {
            let s = ((m0 - m2) * (m0 - m4)).abs().sqrt() / m0;
            s.abs().ln()
        }
        _ => (m2 / (m0 * m4).sqrt()).abs().ln(),
    }
}

/// The three root moments of the TD-PSD family before LibEMG's 0.1-th power: of the signal
/// `w` and of its first and second differences.
pub(super) fn tdpsd_bases(w: &[f64], d1: &[f64], d2: &[f64]) -> [f64; 3] {
    let n = w.len() as f64;
    let sum_sq = |v: &[f64]| sum_by(v, |a| a * a);
    [
        sum_sq(w).sqrt() / (n - 1.0),
        (sum_sq(d1) / (n - 1.0)).sqrt(),
        (sum_sq(d2) / (n - 1.0)).sqrt(),
    ]
}

/// WLF's term: the root of the first differences' length over the second's.
pub(super) fn waveform_ratio(d1: &[f64], d2: &[f64]) -> f64 {
    let a: f64 = sum_by(d1, f64::abs);
    let b: f64 = sum_by(d2, f64::abs);
    (a / b).sqrt().abs().ln()
}

/// Burg's method as `librosa.lpc`: the AR coefficients of `order` into `ar` (coefficient 0
/// is 1), with `prev`, `fwd` and `bwd` as scratch.
pub(super) fn burg(
    x: &[f64],
    order: usize,
    ar: &mut [f64],
    prev: &mut [f64],
    fwd: &mut [f64],
    bwd: &mut [f64],
) {
    let n = x.len();
    let eps = f64::MIN_POSITIVE;
    let (mut ar, mut prev) = (ar, prev);
    ar.fill(0.0);
    prev.fill(0.0);
    ar[0] = 1.0;
    prev[0] = 1.0;
    // fwd = x[1..], bwd = x[..n-1]; after order i the forward error starts at i (it loses
    // its first value per order) and the backward error loses its last.
    let mut len = n - 1;
    fwd[..len].copy_from_slice(&x[1..]);
    bwd[..len].copy_from_slice(&x[..n - 1]);
    let mut den = sum_by2(&fwd[..len], &bwd[..len], |f, b| f * f + b * b);
    let mut swapped = false;
    for i in 0..order {
        let k = -2.0 * sum_by2(&fwd[i..i + len], &bwd[..len], |f, b| b * f) / (den + eps);
        std::mem::swap(&mut ar, &mut prev);
        swapped = !swapped;
        for j in 1..=i + 1 {
            ar[j] = prev[j] + k * prev[i + 1 - j];
        }
        for t in 0..len {
            let f = fwd[i + t];
            let b = bwd[t];
            fwd[i + t] = f + k * b;
            bwd[t] = b + k * f;
        }
        let q = 1.0 - k * k;
        den = q * den - bwd[len - 1] * bwd[len - 1] - fwd[i] * fwd[i];
        len -= 1;
    }
    if swapped {
        // The result is in the caller's `prev` buffer: hand it back in `ar`.
        prev[..=order].copy_from_slice(&ar[..=order]);
    }
}

/// What WENG, WV or WWL take the logarithm of for one band `c`.
pub(super) fn wavelet_log_argument(f: Feature, c: &[f64]) -> f64 {
    match f {
        F::WENG => sum_by(c, |v| v * v) + 1e-10,
        F::WV => {
            let n = c.len() as f64;
            let m = sum_by(c, |v| v * v) / n;
            sum_by(c, |v| (v * v - m).powi(2)) / n + 1e-10
        }
        _ => {
            let (a, b) = (&c[..c.len().saturating_sub(1)], c.get(1..).unwrap_or(&[]));
            sum_by2(a, b, |u, v| (v * v - u * u).abs()) + 1e-10
        }
    }
}

/// WENT of each band (`band(i)` for `out[i]`): the entropy −Σ p ln p of its energy shares
/// p = c² / Σc² (0 · ln 0 taken as 0). Every band's shares go into `p` one after another so
/// that their logarithms take one pass through the lanes (`p` and `ln_p`: scratch at least
/// as long as all the bands together).
pub(super) fn wavelet_entropies<'a>(
    band: impl Fn(usize) -> &'a [f64],
    p: &mut [f64],
    ln_p: &mut [f64],
    out: &mut [f64],
) {
    let mut end = 0;
    for i in 0..out.len() {
        let c = band(i);
        let share = 1.0 / sum_by(c, |v| v * v);
        for (p, v) in p[end..end + c.len()].iter_mut().zip(c) {
            *p = v * v * share;
        }
        end += c.len();
    }
    ln_into(&p[..end], &mut ln_p[..end]);
    let mut start = 0;
    for (i, o) in out.iter_mut().enumerate() {
        let range = start..start + band(i).len();
        let entropy = -sum_by2(&p[range.clone()], &ln_p[range.clone()], |p, l| {
            if p > 0.0 {
                p * l
            } else {
                0.0
            }
        });
        *o = finite(entropy);
        start = range.end;
    }
}

/// The `k`-th central moment of `x` over `norm` of the second (scipy.stats' skewness and
/// kurtosis): NaN where the variance is within rounding of zero relative to the mean.
pub(super) fn moment_ratio(x: &[f64], k: i32, norm: impl Fn(f64) -> f64) -> f64 {
    let n = x.len() as f64;
    let m = sum_by(x, |v| v) / n;
    let m2 = sum_by(x, |v| (v - m).powi(2)) / n;
    let mk = sum_by(x, |v| (v - m).powi(k)) / n;
    if m2 <= (f64::EPSILON * m).powi(2) {
        f64::NAN
    } else {
        mk / norm(m2)
    }
}
