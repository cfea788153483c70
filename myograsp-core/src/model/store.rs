//! Values a compiled model either owns or borrows for the program's whole life: on a
//! controller, a model compiled at build time is read in place from flash, and only the
//! buffers of one decision take RAM.

use core::ops::Deref;

/// Owned values (`O`, e.g. a `Vec<T>`), or a `'static` slice of them.
#[derive(Clone, Debug)]
pub enum Store<O, T: 'static> {
    /// Computed at run time, on the heap.
    Owned(O),
    /// Compiled into the program (flash on a controller).
    Static(&'static [T]),
}

impl<O: Deref<Target = [T]>, T> Deref for Store<O, T> {
    type Target = [T];

    fn deref(&self) -> &[T] {
        match self {
            Store::Owned(o) => o,
            Store::Static(s) => s,
        }
    }
}
