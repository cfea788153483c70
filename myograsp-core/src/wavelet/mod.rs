//! Discrete wavelet transform: filter banks taken from PyWavelets and a multi-level
//! decomposition that reproduces `pywt.wavedec(x, w, mode='symmetric', level=L)`.
//!
//! A [`DwtPlan`] is built once per (signal length, wavelet, level); it owns every buffer,
//! so decomposing a window afterwards allocates nothing.

mod dwt;
mod tables;

pub use dwt::DwtPlan;

use crate::error::{Error, Result};
use crate::prelude::*;

/// A mother wavelet's analysis (decomposition) filter pair.
#[derive(Clone, Copy, Debug)]
pub struct Wavelet {
    name: &'static str,
    dec_lo: &'static [f64],
    dec_hi: &'static [f64],
}

impl Wavelet {
    /// Looks a wavelet up by its PyWavelets name (`haar`, `db1`..`db10`, `sym2`..`sym10`,
    /// `coif1`..`coif5`, `bior1.1`..`bior6.8`).
    pub fn by_name(name: &str) -> Result<Self> {
        tables::TABLES
            .iter()
            .find(|t| t.name == name)
            .map(|t| Wavelet {
                name: t.name,
                dec_lo: t.dec_lo,
                dec_hi: t.dec_hi,
            })
            .ok_or_else(|| {
                Error::config(
                    "features.wavelets",
                    format!(
                        "unknown wavelet `{name}`; supported: {}",
                        Self::supported().join(", ")
                    ),
                )
            })
    }

    /// The names of every supported wavelet.
    pub fn supported() -> Vec<&'static str> {
        tables::TABLES.iter().map(|t| t.name).collect()
    }

    /// The PyWavelets name.
    pub fn name(&self) -> &'static str {
        self.name
    }

    /// Low-pass decomposition filter (PyWavelets' `dec_lo`).
    pub fn dec_lo(&self) -> &'static [f64] {
        self.dec_lo
    }

    /// High-pass decomposition filter (PyWavelets' `dec_hi`).
    pub fn dec_hi(&self) -> &'static [f64] {
        self.dec_hi
    }

    /// Filter length (number of taps).
    pub fn filter_len(&self) -> usize {
        self.dec_lo.len()
    }
}

/// Output length of one DWT level in PyWavelets' `symmetric` mode: ⌊(n + taps − 1) / 2⌋.
pub fn coeff_len(n: usize, taps: usize) -> usize {
    (n + taps - 1) / 2
}
