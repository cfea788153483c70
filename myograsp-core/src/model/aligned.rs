//! A fixed-length `f32` buffer for prediction's support vectors. Above 1 MiB it is aligned
//! to 2 MiB and, on Linux, offered to the kernel for transparent huge pages
//! (`madvise(MADV_HUGEPAGE)`) before it is first written: one physically contiguous page
//! spreads the vectors evenly over the L2 cache's sets, where 4 KiB pages land wherever the
//! kernel puts them. With a set about the size of L2 that decided, process by process,
//! whether prediction took 58 or 89 µs (`docs/architecture.md`). Elsewhere, or with huge pages
//! disabled, it is an ordinary 64-byte-aligned buffer.

use ::alloc::alloc::{self, Layout};
use core::ops::{Deref, DerefMut};
use core::ptr::NonNull;

/// Buffers at least this large get huge-page alignment and advice.
const HUGE_FROM: usize = 1 << 20;
/// The x86-64 and aarch64 transparent huge page size.
const HUGE_PAGE: usize = 2 << 20;
/// A cache line.
const LINE: usize = 64;

/// An owned, zero-initialised `[f32]` of fixed length (see the module documentation).
pub struct AlignedF32 {
    ptr: NonNull<f32>,
    len: usize,
    /// `None` for an empty buffer (nothing allocated).
    layout: Option<Layout>,
}

// SAFETY: the buffer is uniquely owned, like a `Vec<f32>`; nothing is shared behind it.
unsafe impl Send for AlignedF32 {}
// SAFETY: as above; `&AlignedF32` only gives out `&[f32]`.
unsafe impl Sync for AlignedF32 {}

impl AlignedF32 {
    /// `len` zeros.
    ///
    /// # Panics
    /// If the size overflows `isize` (as `Vec` would); aborts if memory runs out.
    pub fn zeroed(len: usize) -> Self {
        let bytes = len.checked_mul(4).expect("buffer size overflows");
        if bytes == 0 {
            return AlignedF32 {
                ptr: NonNull::dangling(),
                len: 0,
                layout: None,
            };
        }
        let huge = bytes >= HUGE_FROM;
        let layout = if huge {
            // Whole huge pages, so the kernel can back all of it with them.
            Layout::from_size_align(bytes.div_ceil(HUGE_PAGE) * HUGE_PAGE, HUGE_PAGE)
        } else {
            Layout::from_size_align(bytes, LINE)
        }
        .expect("buffer size overflows");
        // SAFETY: the layout has a non-zero size.
        let raw = unsafe { alloc::alloc(layout) };
        let Some(ptr) = NonNull::new(raw as *mut f32) else {
            alloc::handle_alloc_error(layout)
        };
        #[cfg(target_os = "linux")]
        if huge {
            // Advice only: if the kernel declines (huge pages off), 4 KiB pages serve.
            // SAFETY: the range is exactly the allocation just made, aligned to a page.
            unsafe {
                libc::madvise(raw as *mut libc::c_void, layout.size(), libc::MADV_HUGEPAGE);
            }
        }
        // SAFETY: the allocation holds at least `len` f32 and is suitably aligned; zero bits
        // are a valid f32. Writing now, after the advice, is what faults the pages in.
        unsafe { core::ptr::write_bytes(ptr.as_ptr(), 0, len) };
        AlignedF32 {
            ptr,
            len,
            layout: Some(layout),
        }
    }
}

impl Deref for AlignedF32 {
    type Target = [f32];
    fn deref(&self) -> &[f32] {
        // SAFETY: `ptr` points to `len` initialised f32 owned by `self` (or is dangling with
        // `len` 0, which `from_raw_parts` allows).
        unsafe { core::slice::from_raw_parts(self.ptr.as_ptr(), self.len) }
    }
}

impl DerefMut for AlignedF32 {
    fn deref_mut(&mut self) -> &mut [f32] {
        // SAFETY: as in `deref`, and `&mut self` makes the access unique.
        unsafe { core::slice::from_raw_parts_mut(self.ptr.as_ptr(), self.len) }
    }
}

impl Drop for AlignedF32 {
    fn drop(&mut self) {
        if let Some(layout) = self.layout {
            // SAFETY: allocated in `zeroed` with this very layout, freed once.
            unsafe { alloc::dealloc(self.ptr.as_ptr() as *mut u8, layout) };
        }
    }
}

impl Clone for AlignedF32 {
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
    #[allow(unused_imports)]
    use crate::prelude::*;

    #[test]
    fn small_large_and_empty_buffers_are_zeroed_aligned_and_independent() {
        for len in [0, 1, 1000, (HUGE_FROM / 4) + 3] {
            let mut a = AlignedF32::zeroed(len);
            assert_eq!(a.len(), len);
            assert!(a.iter().all(|&v| v == 0.0));
            let align = if len * 4 >= HUGE_FROM {
                HUGE_PAGE
            } else {
                LINE
            };
            if len > 0 {
                assert_eq!(a.as_ptr() as usize % align, 0, "len {len}");
                a[len - 1] = 2.5;
            }
            let b = a.clone();
            if len > 0 {
                a[len - 1] = 1.0;
                assert_eq!(b[len - 1], 2.5, "a clone owns its values");
            }
        }
    }
}
