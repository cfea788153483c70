//! myograsp: forearm EMG → grasp decisions → a multi-fingered prosthetic hand.
//!
//! The layers are crates, and a crate can name only the crates below it
//! (docs/architecture.md): `myograsp-core` (the no_std decision path: [`signal`]'s
//! per-sample conditioning, [`wavelet`], the compiled classifier), `myograsp-error`
//! ([`Error`]), `myograsp-io` ([`io`], [`signal`], [`emgsim`]), `myograsp-hand`
//! ([`control`], [`hand`]), `myograsp-model` ([`features`], [`model`] with the
//! [`model::Decoder`] every command decides through, [`metrics`]), `myograsp-train`
//! ([`train`]), `myograsp-stream` ([`stream`], [`record`]). This crate is the edge: the
//! [`config`] file, the [`cli`] subcommands and the [`fuzzing`] entry points; it re-exports
//! every layer under one name.

pub mod cli;
pub mod config;
pub mod fuzzing;

pub use myograsp_core::{isa, rng, wavelet};
pub use myograsp_error::{self as error, Error, Result};
pub use myograsp_hand::{control, hand};
pub use myograsp_io::{emgsim, io, signal};
pub use myograsp_model::{features, metrics, model};
pub use myograsp_stream::{record, stream};
pub use myograsp_train::train;
