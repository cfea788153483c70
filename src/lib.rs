//! myograsp: forearm EMG → grasp decisions → a multi-fingered prosthetic hand.
//!
//! The modules are layers, and a module imports only lower ones (`tests/layers.rs`,
//! docs/architecture.md): [`io`] (recordings in) → [`signal`] (conditioning, windows) →
//! [`wavelet`] (DWT) → [`features`] → [`model`] (the compiled classifier and the
//! [`model::Decoder`], the decision path of every command) → [`hand`] → [`stream`] (the live
//! pipeline around the decoder's steps) → [`train`] (fitting and the grid search) →
//! [`config`] (the TOML settings) → [`cli`] (the subcommands). [`control`] (grasp planning,
//! finger controllers) and [`metrics`] sit low, beside [`io`].

// Numerical kernels index several arrays with one loop variable (matrix entries, filter
// taps); iterator chains would hide the mathematics they follow.
#![allow(clippy::needless_range_loop)]
// Every public item says what it is.
#![warn(missing_docs)]

pub mod cli;
pub mod config;
pub mod control;
pub mod emgsim;
pub mod error;
pub mod features;
pub mod fuzzing;
pub mod hand;
pub mod io;
pub mod metrics;
pub mod model;
pub mod record;
pub mod signal;
pub mod stream;
pub mod train;

pub use error::{Error, Result};
// The decision path's lower layers live in the no_std core, shared with the firmware.
pub use myograsp_core::{isa, rng, wavelet};
