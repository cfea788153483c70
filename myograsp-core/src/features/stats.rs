//! Scalar descriptors of a sequence; the formulas are written out in `docs/features.md`.
//! Each takes `f64` or `f32` samples ([`Real`]) and computes in their precision.

use crate::math::Real;

/// Σ x.
pub fn sum<T: Real>(x: &[T]) -> T {
    x.iter().copied().sum()
}

/// Mean absolute value, (1/N) Σ |x|; 0 for an empty slice.
pub fn mav<T: Real>(x: &[T]) -> T {
    if x.is_empty() {
        return T::default();
    }
    x.iter().map(|v| v.magnitude()).sum::<T>() / T::from_f64(x.len() as f64)
}

/// Sample variance with N − 1 in the denominator; 0 when N < 2.
pub fn variance<T: Real>(x: &[T]) -> T {
    let n = x.len();
    if n < 2 {
        return T::default();
    }
    let mean = sum(x) / T::from_f64(n as f64);
    x.iter().map(|&v| (v - mean) * (v - mean)).sum::<T>() / T::from_f64((n - 1) as f64)
}

/// Relative size below which an `f64` sample or a difference counts as zero: coefficients
/// that are equal in exact arithmetic (common on quantised recordings) differ by rounding
/// noise only, and that noise must not decide a count ([`Real::COUNT_TOLERANCE`] in `f32`).
pub const COUNT_TOLERANCE: f64 = <f64 as Real>::COUNT_TOLERANCE;

/// The noise floor of `x` for the counts: the precision's tolerance · max|x|.
pub fn noise_floor<T: Real>(x: &[T]) -> T {
    T::COUNT_TOLERANCE * peak(x)
}

/// max |x| (0 for an empty slice).
pub fn peak<T: Real>(x: &[T]) -> T {
    x.iter().fold(T::default(), |m, v| {
        let a = v.magnitude();
        if a > m {
            a
        } else {
            m
        }
    })
}

/// Sign changes along the sequence of non-zero samples: samples with |x| ≤ 1e-10 · max|x|
/// (1e-5 in `f32`) count as zero and are skipped, so `+, 0, −` is one crossing and `+, 0, +`
/// none.
pub fn zero_crossings<T: Real>(x: &[T]) -> usize {
    zero_crossings_above(x, noise_floor(x))
}

/// [`zero_crossings`] with a given noise floor.
pub fn zero_crossings_above<T: Real>(x: &[T], tol: T) -> usize {
    let mut count = 0;
    let mut prev_positive: Option<bool> = None;
    for &v in x {
        if v.magnitude() <= tol {
            continue;
        }
        let positive = v > T::default();
        if prev_positive.is_some_and(|p| p != positive) {
            count += 1;
        }
        prev_positive = Some(positive);
    }
    count
}

/// Turning points (slope sign changes): interior samples strictly above both neighbours or
/// strictly below both, where a difference of at most the noise floor counts as equal
/// (a plateau, not a turn).
pub fn turning_points<T: Real>(x: &[T]) -> usize {
    turning_points_above(x, noise_floor(x))
}

/// [`turning_points`] with a given noise floor.
pub fn turning_points_above<T: Real>(x: &[T], tol: T) -> usize {
    let zero = T::default();
    x.windows(3)
        .filter(|w| {
            let (l, r) = (w[1] - w[0], w[1] - w[2]);
            l.magnitude() > tol && r.magnitude() > tol && (l > zero) == (r > zero)
        })
        .count()
}

/// Waveform length, Σ `|x[i] − x[i−1]|`.
pub fn waveform_length<T: Real>(x: &[T]) -> T {
    x.windows(2).map(|w| (w[1] - w[0]).magnitude()).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    #[allow(unused_imports)]
    use crate::prelude::*;

    #[test]
    fn zero_samples_are_skipped_for_crossings() {
        assert_eq!(zero_crossings(&[1.0, 0.0, -1.0]), 1);
        assert_eq!(zero_crossings(&[1.0, 0.0, 1.0]), 0);
        assert_eq!(zero_crossings(&[0.0, 0.0]), 0);
        assert_eq!(zero_crossings(&[-2.0, 3.0, -1.0, -1.0, 4.0]), 3);
    }

    #[test]
    fn turning_points_ignore_plateaus() {
        assert_eq!(turning_points(&[0.0, 1.0, 0.0, 1.0]), 2);
        assert_eq!(turning_points(&[0.0, 1.0, 1.0, 0.0]), 0);
        assert_eq!(turning_points(&[1.0, 2.0]), 0);
        // A rounding-level bump on a plateau is not a turn.
        assert_eq!(turning_points(&[0.0, 1.0, 1.0 + 1e-15, 1.0, 0.0]), 0);
        assert_eq!(zero_crossings(&[1.0, -1e-14, 1.0]), 0);
    }

    #[test]
    fn moments() {
        let x = [1.0f64, -2.0, 3.0, -4.0];
        assert_eq!(sum(&x), -2.0);
        assert_eq!(mav(&x), 2.5);
        // mean −0.5; squared deviations 2.25 + 2.25 + 12.25 + 12.25 = 29; / 3
        assert!((variance(&x) - 29.0 / 3.0).abs() < 1e-15);
        assert_eq!(variance(&[5.0]), 0.0);
        assert_eq!(waveform_length(&x), 3.0 + 5.0 + 7.0);
    }
}
