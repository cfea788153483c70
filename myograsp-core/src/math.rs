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
