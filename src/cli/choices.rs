//! The command line's choices among library enums: clap's `ValueEnum` lives here, at the
//! edge, and each choice converts into the library's own type.

use crate::control::ControlMode;
use crate::model::CalibrationSource;
use crate::stream::Speed;
use crate::train::{GridPreset, KeepTraining};

/// A `ValueEnum` mirror of a library enum with the same variants, and its conversion.
macro_rules! choice {
    ($(#[$m:meta])* $name:ident => $lib:ident { $($(#[$vm:meta])* $v:ident),+ $(,)? }) => {
        $(#[$m])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
        pub enum $name {
            $($(#[$vm])* $v),+
        }

        impl From<$name> for $lib {
            fn from(c: $name) -> Self {
                match c {
                    $($name::$v => $lib::$v),+
                }
            }
        }
    };
}

choice! {
    /// `--calibration`: where a run's calibration comes from.
    CalibrationArg => CalibrationSource {
        /// The calibration stored in the model (the wearer's, from training).
        Model,
        /// Derived from the session's own recording (files, not live streams).
        Session,
    }
}

choice! {
    /// `--controller`: which controller drives the fingers.
    ControllerArg => ControlMode {
        /// Guarded approach, then PID on fingertip force.
        Pid,
        /// Fuzzy position control with tactile stops.
        Fuzzy,
    }
}

choice! {
    /// `--grid`: a built-in grid.
    GridArg => GridPreset {
        /// Coarse to fine over the libsvm grid (`docs/training.md`).
        Fast,
        /// The libsvm guide's grid: log₂ C = −5, −3, …, 15; log₂ γ = −15, −13, …, 3.
        Libsvm,
        /// Kakoty & Hazarika's grid: log₂ C = −5 … 5; log₂ γ = 2.0 … 3.8 step 0.2.
        Paper,
        /// `[grid] log2_c` × `log2_gamma` as the configuration gives them.
        Custom,
    }
}

choice! {
    /// `--keep-training`: whether a labelled refit keeps the model's training windows.
    KeepArg => KeepTraining {
        /// When the stored model still decides the session's labelled windows well.
        Auto,
        /// Always.
        Always,
        /// Never: the session's windows alone.
        Never,
    }
}

choice! {
    /// `--speed`: how fast a replay runs.
    SpeedArg => Speed {
        /// Paced by the sampling rate.
        Realtime,
        /// As fast as the pipeline takes it.
        Max,
    }
}
