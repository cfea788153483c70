//! A fixed-length `f32` buffer for prediction's support vectors, its first value on a
//! cache-line boundary, so every 64-lane block of vectors starts a line and the AVX2 loads
//! never straddle two. Safe code: a `Vec` a line longer than needed, viewed from its first
//! aligned value.

use core::ops::{Deref, DerefMut};

use crate::prelude::*;

/// A cache line, in bytes.
const LINE: usize = 64;
/// `f32` values per line.
const PER_LINE: usize = LINE / core::mem::size_of::<f32>();

/// An owned, zero-initialised `[f32]` of fixed length, aligned to a cache line.
pub struct AlignedF32 {
    buf: Vec<f32>,
    offset: usize,
    len: usize,
}

impl AlignedF32 {
    /// `len` zeros.
    ///
    /// # Panics
    /// If the size overflows (as `Vec` would).
    pub fn zeroed(len: usize) -> Self {
        let buf = vec![0.0f32; len.checked_add(PER_LINE).expect("buffer size overflows")];
        // The buffer never grows, so its address, and the offset, stay.
        let offset = buf.as_ptr().align_offset(LINE).min(PER_LINE);
        AlignedF32 { buf, offset, len }
    }
}

impl Deref for AlignedF32 {
    type Target = [f32];
    fn deref(&self) -> &[f32] {
        &self.buf[self.offset..self.offset + self.len]
    }
}

impl DerefMut for AlignedF32 {
    fn deref_mut(&mut self) -> &mut [f32] {
        &mut self.buf[self.offset..self.offset + self.len]
    }
}

impl Clone for AlignedF32 {
    /// A new buffer, aligned in its own allocation.
    fn clone(&self) -> Self {
        let mut copy = AlignedF32::zeroed(self.len);
        copy.copy_from_slice(self);
        copy
    }
}

impl core::fmt::Debug for AlignedF32 {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "AlignedF32({} values)", self.len)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_large_and_empty_buffers_are_zeroed_aligned_and_independent() {
        for len in [0, 1, 1000, (1 << 18) + 3] {
            let mut a = AlignedF32::zeroed(len);
            assert_eq!(a.len(), len);
            assert!(a.iter().all(|&v| v == 0.0));
            if len > 0 {
                assert_eq!(a.as_ptr() as usize % LINE, 0, "len {len}");
                a[len - 1] = 2.5;
            }
            let b = a.clone();
            if len > 0 {
                assert_eq!(b.as_ptr() as usize % LINE, 0, "a clone is aligned too");
                a[len - 1] = 1.0;
                assert_eq!(b[len - 1], 2.5, "a clone owns its values");
            }
        }
    }
}
