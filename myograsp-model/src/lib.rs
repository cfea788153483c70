//! The decoder on the host: [`features`] builds training's feature tables and the host
//! extractors, [`model`] holds the model file and the [`model::Decoder`] that every command
//! decides through (the core's decision path over whole recordings), and [`metrics`] scores
//! decisions offline.

pub mod features;
pub mod metrics;
pub mod model;

// The lower crates under the names this crate's code uses (`crate::io::Dataset`).
#[cfg(test)]
use myograsp_core::rng;
use myograsp_core::wavelet;
use myograsp_error as error;
use myograsp_hand::control;
use myograsp_io::{io, signal};
