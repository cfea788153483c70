//! The sums in `f32`, for a controller without a double FPU, and the sums read in place from
//! arrays compiled into its flash ([`super::super::in_place`]).

use super::{Machine, PairSums};
use crate::error::{Error, Result};
use crate::model::store::Store;
use crate::prelude::*;

impl PairSums {
    /// Sums laid out as [`Self::machines`], [`Self::index`] and [`Self::coef32`] gave them,
    /// read in place, for [`Self::decisions_single`] only (a model compiled into a
    /// controller's flash). Errors when a range leaves the arrays, an index is not below
    /// `count`, or a coefficient is not finite or outside the box |coef| ≤ C.
    pub fn from_static(
        machines: Vec<Machine>,
        bound: f64,
        index: &'static [u32],
        coef32: &'static [f32],
        count: usize,
    ) -> Result<Self> {
        let bad = |m: String| Err(Error::data("compiled SVM", m));
        let range = |r: (usize, usize)| r.0 <= r.1 && r.1 <= index.len();
        for (k, m) in machines.iter().enumerate() {
            let coefs = m
                .free
                .0
                .checked_sub(m.coef_shift)
                .zip(m.free.1.checked_sub(m.coef_shift));
            let fits = range(m.upper)
                && range(m.lower)
                && range(m.free)
                && coefs.is_some_and(|(a, b)| b <= coef32.len() && a <= b)
                && m.rho.is_finite();
            if !fits {
                return bad(format!("machine {k} ({}/{}) is malformed", m.pos, m.neg));
            }
        }
        if index.iter().any(|&s| s as usize > count) {
            return bad(format!("an index beyond the {count} support vectors"));
        }
        let box_c = (bound * (1.0 + 1e-6)) as f32;
        if !(bound > 0.0 && bound.is_finite())
            || coef32.iter().any(|a| !a.is_finite() || a.abs() > box_c)
        {
            return bad(format!(
                "a coefficient outside the box |coef| ≤ C = {bound}"
            ));
        }
        Ok(PairSums {
            machines,
            bound,
            index: Store::Static(index),
            coef: Vec::new(),
            coef32: Store::Static(coef32),
            count,
        })
    }

    /// [`Self::decisions_with`] accumulated in `f32` (each machine's three sums; the last
    /// combination with C and ρ in `f64`), for a controller without a double FPU
    /// ([`crate::math::Precision::Single`]). Within a few `f32` roundings of each sum's
    /// magnitude of the `f64` values; portable, and safe (indexed loads).
    ///
    /// # Panics
    /// If `kernel` is shorter than [`Self::kernel_len`] or `out` than [`Self::len`].
    pub fn decisions_single(&self, kernel: &[f32], out: &mut [f64]) {
        assert!(kernel.len() >= self.kernel_len() && out.len() >= self.machines.len());
        let kernel = &kernel[..self.kernel_len()];
        let bare = |idx: &[u32]| -> f32 {
            let mut acc = [0.0f32; 4];
            let mut chunks = idx.chunks_exact(4);
            for c in &mut chunks {
                for j in 0..4 {
                    acc[j] += kernel[c[j] as usize];
                }
            }
            let tail: f32 = chunks.remainder().iter().map(|&i| kernel[i as usize]).sum();
            (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
        };
        for (m, o) in self.machines.iter().zip(out.iter_mut()) {
            let up = bare(&self.index[m.upper.0..m.upper.1]);
            let low = bare(&self.index[m.lower.0..m.lower.1]);
            let idx = &self.index[m.free.0..m.free.1];
            let coef = &self.coef32[m.free.0 - m.coef_shift..m.free.1 - m.coef_shift];
            let mut acc = [0.0f32; 4];
            let mut pairs = idx.chunks_exact(4).zip(coef.chunks_exact(4));
            for (i, a) in &mut pairs {
                for j in 0..4 {
                    // Not `mul_add`: without std it is libm's, in software.
                    acc[j] += a[j] * kernel[i[j] as usize];
                }
            }
            let body = idx.len() / 4 * 4;
            let tail: f32 = idx[body..]
                .iter()
                .zip(&coef[body..])
                .map(|(&i, &a)| a * kernel[i as usize])
                .sum();
            let free = (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail;
            *o = self.bound * f64::from(up - low) + f64::from(free) - m.rho;
        }
    }
}
