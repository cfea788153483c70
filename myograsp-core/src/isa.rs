//! The instruction sets the hot loops (prediction's kernel row and sums, the training
//! solver's scans, the DWT's lanes, the feature registry's exponentials, logarithms and bit
//! counts) are compiled for, chosen at run time: the same source compiled once per set, and
//! the widest the CPU has is used. This is the one place the CPU is asked. Tests and
//! benchmarks can ask for each set by name, so every compiled variant is checked on a
//! machine that has it. Detection needs the `std` feature; without it (a
//! microcontroller) only [`Isa::Portable`] is supported.

use alloc::vec::Vec;

/// One compiled variant of the hot loops.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// Whatever the build target guarantees (SSE2 on x86-64; NEON on aarch64).
    Portable,
    /// x86-64 AVX2 with FMA: 256-bit lanes.
    Avx2Fma,
    /// x86-64 AVX-512 (F and VL) with FMA: 512-bit lanes.
    Avx512,
}

impl Isa {
    /// The widest set this CPU supports.
    pub fn detect() -> Isa {
        if Isa::Avx512.supported() {
            Isa::Avx512
        } else if Isa::Avx2Fma.supported() {
            Isa::Avx2Fma
        } else {
            Isa::Portable
        }
    }

    /// Whether this CPU can run the variant.
    pub fn supported(self) -> bool {
        match self {
            Isa::Portable => true,
            #[cfg(all(target_arch = "x86_64", feature = "std"))]
            Isa::Avx2Fma => {
                std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
            }
            #[cfg(all(target_arch = "x86_64", feature = "std"))]
            Isa::Avx512 => {
                std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512vl")
                    && std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
            }
            #[cfg(not(all(target_arch = "x86_64", feature = "std")))]
            _ => false,
        }
    }

    /// Every variant this CPU can run, narrowest first.
    pub fn available() -> Vec<Isa> {
        [Isa::Portable, Isa::Avx2Fma, Isa::Avx512]
            .into_iter()
            .filter(|i| i.supported())
            .collect()
    }

    /// A short name: `portable`, `avx2+fma`, `avx512`.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Portable => "portable",
            Isa::Avx2Fma => "avx2+fma",
            Isa::Avx512 => "avx512",
        }
    }

    /// Whether this CPU counts the bits of a word in one instruction (`popcnt`).
    pub fn has_popcnt() -> bool {
        #[cfg(all(target_arch = "x86_64", feature = "std"))]
        return std::arch::is_x86_feature_detected!("popcnt");
        #[cfg(not(all(target_arch = "x86_64", feature = "std")))]
        false
    }

    /// Whether the variant includes AVX2 and FMA (the training solver's SIMD scans).
    pub fn has_avx2_fma(self) -> bool {
        matches!(self, Isa::Avx2Fma | Isa::Avx512)
    }

    /// `self` if this CPU supports it, else the portable variant.
    pub fn or_portable(self) -> Isa {
        if self.supported() {
            self
        } else {
            Isa::Portable
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[allow(unused_imports)]
    use crate::prelude::*;

    #[test]
    fn the_detected_set_is_supported_and_listed() {
        let isa = Isa::detect();
        assert!(isa.supported());
        let all = Isa::available();
        assert_eq!(all.first(), Some(&Isa::Portable));
        assert_eq!(all.last(), Some(&isa), "detect picks the widest available");
    }
}
