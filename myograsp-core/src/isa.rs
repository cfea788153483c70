//! The instruction sets the hot loops (prediction's kernel row and sums, the training
//! solver's scans; everything else is portable code) are compiled for, chosen at run time: the same source compiled once per set, and
//! the widest the CPU has is used. This is the one place the CPU is asked, and an [`Isa`]
//! value is its answer: no other code can make one (a type that proves the detection).
//! Tests and benchmarks run every set the machine has, so every compiled variant is
//! checked on a machine that has it. Detection needs the `std` feature; without it (a
//! microcontroller) only [`Isa::PORTABLE`] is.

use alloc::vec::Vec;

/// One compiled variant of the hot loops. A value is a proof: it is the portable set, or a
/// set this CPU was found to have ([`Isa::detect`], [`Isa::avx2_fma`], [`Isa::available`]),
/// since nothing else can make one. So a kernel that needs AVX2 and FMA may call them when
/// [`Isa::has_avx2_fma`] says so, whoever handed it the value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Isa(Set);

/// The sets, private so that only detection makes an [`Isa`] of one beyond the portable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Set {
    Portable,
    Avx2Fma,
}

impl Isa {
    /// Whatever the build target guarantees (SSE2 on x86-64; NEON on aarch64): always
    /// there.
    pub const PORTABLE: Isa = Isa(Set::Portable);

    /// x86-64 AVX2 with FMA (256-bit lanes), if this CPU has it. AVX-512 CPUs run these.
    pub fn avx2_fma() -> Option<Isa> {
        #[cfg(all(target_arch = "x86_64", feature = "std"))]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            return Some(Isa(Set::Avx2Fma));
        }
        None
    }

    /// The widest set this CPU supports.
    pub fn detect() -> Isa {
        Isa::avx2_fma().unwrap_or(Isa::PORTABLE)
    }

    /// Every set this CPU can run, narrowest first.
    pub fn available() -> Vec<Isa> {
        core::iter::once(Isa::PORTABLE)
            .chain(Isa::avx2_fma())
            .collect()
    }

    /// A short name: `portable`, `avx2+fma`.
    pub fn name(self) -> &'static str {
        match self.0 {
            Set::Portable => "portable",
            Set::Avx2Fma => "avx2+fma",
        }
    }

    /// Whether this is the AVX2 + FMA set, which detection found on this CPU.
    pub fn has_avx2_fma(self) -> bool {
        self.0 == Set::Avx2Fma
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[allow(unused_imports)]
    use crate::prelude::*;

    #[test]
    fn the_detected_set_is_the_widest_listed() {
        let isa = Isa::detect();
        let all = Isa::available();
        assert_eq!(all.first(), Some(&Isa::PORTABLE));
        assert_eq!(all.last(), Some(&isa), "detect picks the widest available");
    }
}
