//! myograsp: forearm EMG → grasp decisions → a multi-fingered prosthetic hand.
//!
//! The modules follow the data, and lower ones never import higher ones:
//! [`io`] (recordings in) → [`signal`] (conditioning, windows) → [`wavelet`] (DWT) →
//! [`features`] (the 5 × 14 matrix and other sets). [`config`] holds the TOML settings,
//! [`cli`] the subcommands.

// Numerical kernels index several arrays with one loop variable (matrix entries, filter
// taps); iterator chains would hide the mathematics they follow.
#![allow(clippy::needless_range_loop)]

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
pub mod rng;
pub mod signal;
pub mod stream;
pub mod train;
pub mod wavelet;

pub use error::{Error, Result};
