//! Fitting a model: the SMO solver, the grouped grid search and its checkpoints,
//! cross-validation at the chosen point, the final fit, and the labelled refit of
//! adaptation. What a model does once trained lives in `myograsp-model`.

pub mod train;

// The lower crates under the names this crate's code uses (`crate::model::Model`).
use myograsp_core::{isa, rng};
use myograsp_error as error;
use myograsp_io::{io, signal};
use myograsp_model::{features, metrics, model};
