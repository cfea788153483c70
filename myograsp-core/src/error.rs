//! The core's errors: data it cannot use and settings it refuses, each naming the place.
//! The host library wraps them in its own error type, which adds files and I/O.

use alloc::string::String;
use core::fmt;

/// Result alias of the core.
pub type Result<T, E = Error> = core::result::Result<T, E>;

/// What the decision path can refuse.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Error {
    /// Data that is well-formed but unusable (NaN, wrong channel count, too short, ...).
    Data {
        /// What data, e.g. `DWT (sym4, planned for 125 samples)`.
        context: String,
        /// What is wrong with it.
        message: String,
    },
    /// A setting is invalid; `field` is its dotted configuration path.
    Config {
        /// The setting, e.g. `features.wavelets`.
        field: String,
        /// Why the value is refused.
        message: String,
    },
}

impl Error {
    /// Unusable data described by `context`.
    pub fn data(context: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Data {
            context: context.into(),
            message: message.into(),
        }
    }

    /// An invalid setting.
    pub fn config(field: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Config {
            field: field.into(),
            message: message.into(),
        }
    }
}

/// `Ok` when `v` lies within `lo..=hi` (NaN never does), else a config error naming `field`.
pub fn check_range(field: &str, v: f64, lo: f64, hi: f64) -> Result<()> {
    if v >= lo && v <= hi {
        Ok(())
    } else {
        Err(Error::config(
            field,
            alloc::format!("{v} is outside {lo}..={hi}"),
        ))
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Data { context, message } => write!(f, "{context}: {message}"),
            Error::Config { field, message } => write!(f, "config `{field}`: {message}"),
        }
    }
}

impl core::error::Error for Error {}
