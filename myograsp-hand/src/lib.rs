//! The hand, below the decoder and knowing nothing of it: [`control`] turns a grasp into
//! per-finger targets and drives the five finger controllers and their master; [`hand`] is
//! the simulated hand, the ASCII command protocol, the system behind it and the serial link.

pub mod control;
pub mod hand;

// The lower crates under the names this crate's code uses (`crate::error::Error`).
use myograsp_core::rng;
use myograsp_error as error;
