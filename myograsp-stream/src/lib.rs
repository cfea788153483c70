//! The live session: [`stream`] reads a source (a file, stdin, a serial frame stream, UDP,
//! an OpenBCI board), runs the decoder's steps on their own threads and sends every decision
//! to the hand and the outputs in order, failing safe; [`record`] runs a guided recording
//! session from a cue schedule.

pub mod record;
pub mod stream;

// The lower crates under the names this crate's code uses (`crate::model::Decoder`).
use myograsp_error as error;
use myograsp_hand::{control, hand};
use myograsp_io::{io, signal};
use myograsp_model::{features, model};
