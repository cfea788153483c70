//! myograsp's decision path from samples to grasp, in one crate that needs no operating
//! system: `#![no_std]` with `alloc`, math from `libm`. The host's commands and a
//! prosthesis's own controller (Cortex-M4F, `thumbv7em-none-eabihf`) decide through this
//! same code.
//!
//! Modules, lowest first: [`error`], [`math`], [`isa`] (which compiled variant of the hot
//! loops runs) and [`rng`]; [`signal`] (calibration, clipping, the filter cascade) and
//! [`window`] (the live window ring); [`wavelet`] (the DWT); [`features`]; [`model`] (the
//! classifier, adaptation, smoothing) and [`grasp`]; [`decoder`], the decision path as one
//! object.

#![no_std]
// Numerical kernels index several arrays with one loop variable (matrix entries, filter
// taps); iterator chains would hide the mathematics they follow.
#![allow(clippy::needless_range_loop)]

extern crate alloc;
#[cfg(any(feature = "std", test))]
extern crate std;

pub mod decoder;
pub mod error;
pub mod features;
pub mod grasp;
pub mod isa;
pub mod math;
pub mod model;
pub mod rng;
pub mod signal;
pub mod spec;
pub mod wavelet;
pub mod window;

pub use error::{Error, Result};

/// What std's prelude gives every module and `no_std` does not: `use crate::prelude::*`.
#[allow(unused_imports)]
mod prelude {
    pub use crate::math::Float as _;
    pub use alloc::borrow::ToOwned;
    pub use alloc::boxed::Box;
    pub use alloc::format;
    pub use alloc::string::{String, ToString};
    pub use alloc::vec;
    pub use alloc::vec::Vec;
}
