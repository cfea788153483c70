//! Recordings in, for the host: [`io`] reads every format into one labelled dataset,
//! [`signal`] conditions and windows whole recordings (calibration, the filter cascade, the
//! trial layout), and [`emgsim`] simulates a wearer's recording for examples and tests.

pub mod emgsim;
pub mod io;
pub mod signal;

// The lower crates under the names this crate's code uses (`crate::error::Error`).
use myograsp_core::rng;
use myograsp_error as error;
