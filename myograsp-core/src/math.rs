//! The floating-point functions std gives `f64` and a `no_std` crate lacks:
//! `use crate::math::Float as _` and call them as methods, as with std. With the `std`
//! feature (the host) they are std's own, so the host's figures are the platform's to the
//! bit; without it (a microcontroller) they come from `libm`.

/// `f64` methods that need a math library.
pub trait Float: Copy {
    /// Square root (correctly rounded).
    fn sqrt(self) -> Self;
    /// eˣ.
    fn exp(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;
    /// Base-10 logarithm.
    fn log10(self) -> Self;
    /// Base-2 logarithm.
    fn log2(self) -> Self;
    /// xʸ.
    fn powf(self, y: Self) -> Self;
    /// Largest integer not above.
    fn floor(self) -> Self;
    /// Smallest integer not below.
    fn ceil(self) -> Self;
    /// Nearest integer, halves away from zero.
    fn round(self) -> Self;
    /// Sine and cosine.
    fn sin_cos(self) -> (Self, Self);
    /// tanh.
    fn tanh(self) -> Self;
    /// `self · a + b` with one rounding.
    fn mul_add(self, a: Self, b: Self) -> Self;
}

macro_rules! float_impl {
    ($t:ty, $($name:ident($($arg:ident),*) -> $ret:ty = $libm:path;)*) => {
        impl Float for $t {
            $(
                #[inline]
                fn $name(self $(, $arg: $t)*) -> $ret {
                    #[cfg(feature = "std")]
                    return <$t>::$name(self $(, $arg)*);
                    #[cfg(not(feature = "std"))]
                    return $libm(self $(, $arg)*);
                }
            )*
        }
    };
}

float_impl!(
    f64,
    sqrt() -> f64 = libm::sqrt;
    exp() -> f64 = libm::exp;
    ln() -> f64 = libm::log;
    log10() -> f64 = libm::log10;
    log2() -> f64 = libm::log2;
    powf(y) -> f64 = libm::pow;
    floor() -> f64 = libm::floor;
    ceil() -> f64 = libm::ceil;
    round() -> f64 = libm::round;
    sin_cos() -> (f64, f64) = libm::sincos;
    tanh() -> f64 = libm::tanh;
    mul_add(a, b) -> f64 = libm::fma;
);

float_impl!(
    f32,
    sqrt() -> f32 = libm::sqrtf;
    exp() -> f32 = libm::expf;
    ln() -> f32 = libm::logf;
    log10() -> f32 = libm::log10f;
    log2() -> f32 = libm::log2f;
    powf(y) -> f32 = libm::powf;
    floor() -> f32 = libm::floorf;
    ceil() -> f32 = libm::ceilf;
    round() -> f32 = libm::roundf;
    sin_cos() -> (f32, f32) = libm::sincosf;
    tanh() -> f32 = libm::tanhf;
    mul_add(a, b) -> f32 = libm::fmaf;
);

/// The arithmetic the DWT, the feature statistics and the decision sums share, for `f32` and
/// `f64` alike.
pub trait Real:
    Float
    + Default
    + PartialOrd
    + core::ops::Add<Output = Self>
    + core::ops::Sub<Output = Self>
    + core::ops::Mul<Output = Self>
    + core::ops::Div<Output = Self>
    + core::ops::AddAssign
    + core::iter::Sum
{
    /// The value nearest `v`.
    fn from_f64(v: f64) -> Self;
    /// This value as an `f64` (exact).
    fn to_f64(self) -> f64;
    /// |self|.
    fn magnitude(self) -> Self;
    /// Relative size below which a sample or a difference counts as zero in the counting
    /// features: rounding noise in this precision, not signal (1e-10 in `f64`, 1e-5 in `f32`,
    /// about 100 × the rounding of a level-3 approximation).
    const COUNT_TOLERANCE: Self;
}

impl Real for f64 {
    fn from_f64(v: f64) -> Self {
        v
    }
    fn to_f64(self) -> f64 {
        self
    }
    fn magnitude(self) -> Self {
        self.abs()
    }
    const COUNT_TOLERANCE: f64 = 1e-10;
}

impl Real for f32 {
    fn from_f64(v: f64) -> Self {
        v as f32
    }
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    fn magnitude(self) -> Self {
        self.abs()
    }
    const COUNT_TOLERANCE: f32 = 1e-5;
}

/// The precision the decoder computes its wavelet features and decision sums in.
///
/// `Double` (the default) is the host's, and what training scored. `Single` is for a
/// controller whose FPU has no double precision, such as the Cortex-M4F, where `f64` runs in
/// software: it decides the same class on almost every window (tests/embedded.rs measures
/// it) at a fraction of the instructions. The kernel rows are `f32` in both.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Precision {
    /// `f64`.
    #[default]
    Double,
    /// `f32`.
    Single,
}
