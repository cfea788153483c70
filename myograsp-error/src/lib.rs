//! One error type for the whole library: every variant names the place it came from.

use std::fmt;
use std::path::{Path, PathBuf};

/// Result alias used throughout myograsp.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong, each variant carrying the file, field or stage it concerns.
#[derive(Debug)]
pub enum Error {
    /// A file could not be opened, read or written.
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// A file's contents are malformed; `location` says where (line, column, byte, array).
    Format {
        /// The file concerned.
        path: PathBuf,
        /// Where in the file, e.g. `line 12, column 3` or `byte 4096`.
        location: String,
        /// What is wrong there.
        message: String,
    },
    /// A recording sampled at another rate than the one expected of it (`--fs`, `[signal]
    /// fs_hz` or a model's); a caller that knows where the expectation came from says so.
    Rate {
        /// The recording.
        path: PathBuf,
        /// Where the file states its rate, e.g. `header`.
        location: String,
        /// The file's rate, Hz.
        file_hz: f64,
        /// The rate expected, Hz.
        expected_hz: f64,
    },
    /// Data that is well-formed but unusable (NaN, wrong channel count, too short, ...).
    Data {
        /// What data, e.g. `female_1.mat, trial cyl/3, channel 2`.
        context: String,
        /// What is wrong with it.
        message: String,
    },
    /// An error of a library or of a higher layer (e.g. `hand::link::LinkError`) met while
    /// doing `context`, kept whole: a caller can downcast it.
    Source {
        /// What was being done, e.g. `writing report.json`.
        context: String,
        /// The library's error.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A stage of a stream found its neighbour gone: the stream is stopping for a reason
    /// reported by another stage (or its input ended).
    Stopped,
    /// A signal asked the command to stop; what it had done is kept and reported.
    Interrupted {
        /// The signal's number (2 for SIGINT, 15 for SIGTERM).
        signal: usize,
        /// What was kept, e.g. `every decision is in d.jsonl`.
        message: String,
    },
    /// A configuration value is invalid; `field` is its dotted TOML path.
    Config {
        /// The setting, e.g. `signal.window_ms`.
        field: String,
        /// Why the value is refused.
        message: String,
    },
}

impl Error {
    /// The process exit code for this error: 128 + the signal's number for a command a
    /// signal stopped (130 for SIGINT, 143 for SIGTERM, as shells report), 1 otherwise.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Interrupted { signal, .. } if *signal < 64 => 128 + *signal as i32,
            _ => 1,
        }
    }

    /// An I/O error on `path`.
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.as_ref().to_path_buf(),
            source,
        }
    }

    /// Malformed contents of `path` at `location`.
    pub fn format(
        path: impl AsRef<Path>,
        location: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Error::Format {
            path: path.as_ref().to_path_buf(),
            location: location.into(),
            message: message.into(),
        }
    }

    /// `path` (its rate stated at `location`) is sampled at `file_hz`, not at `expected_hz`.
    pub fn rate(
        path: impl AsRef<Path>,
        location: impl Into<String>,
        file_hz: f64,
        expected_hz: f64,
    ) -> Self {
        Error::Rate {
            path: path.as_ref().to_path_buf(),
            location: location.into(),
            file_hz,
            expected_hz,
        }
    }

    /// Unusable data described by `context`.
    pub fn data(context: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Data {
            context: context.into(),
            message: message.into(),
        }
    }

    /// A library error met while doing `context`, kept as the source.
    pub fn source(
        context: impl Into<String>,
        source: impl Into<Box<dyn std::error::Error + Send + Sync>>,
    ) -> Self {
        Error::Source {
            context: context.into(),
            source: source.into(),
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

/// `Ok` when `v` lies within `lo..=hi` (NaN never does), else a [`Error::Config`] naming
/// `field`: the range check of every configuration section.
pub fn check_range(field: &str, v: f64, lo: f64, hi: f64) -> Result<()> {
    Ok(myograsp_core::error::check_range(field, v, lo, hi)?)
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Io { path, source } => write!(f, "{}: {}", path.display(), source),
            Error::Format {
                path,
                location,
                message,
            } => {
                if location.is_empty() {
                    write!(f, "{}: {}", path.display(), message)
                } else {
                    write!(f, "{}: {}: {}", path.display(), location, message)
                }
            }
            Error::Rate {
                path,
                location,
                file_hz,
                expected_hz,
            } => write!(
                f,
                "{}: {location}: the file is sampled at {file_hz} Hz, not the {expected_hz} Hz expected",
                path.display()
            ),
            Error::Data { context, message } => write!(f, "{context}: {message}"),
            Error::Config { field, message } => write!(f, "config `{field}`: {message}"),
            Error::Stopped => f.write_str("the stream stopped"),
            Error::Interrupted { signal, message } => {
                write!(f, "stopped by {}: {message}", signal_name(*signal))
            }
            Error::Source { context, source } => write!(f, "{context}: {source}"),
        }
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Error::Io { source, .. } => Some(source),
            Error::Source { source, .. } => Some(source.as_ref()),
            _ => None,
        }
    }
}

/// The name of a signal by its number (SIGINT, SIGTERM and SIGHUP by name).
pub fn signal_name(sig: usize) -> String {
    match sig {
        1 => "SIGHUP".into(),
        2 => "SIGINT".into(),
        15 => "SIGTERM".into(),
        n => format!("signal {n}"),
    }
}

impl From<myograsp_core::Error> for Error {
    fn from(e: myograsp_core::Error) -> Self {
        match e {
            myograsp_core::Error::Data { context, message } => Error::Data { context, message },
            myograsp_core::Error::Config { field, message } => Error::Config { field, message },
        }
    }
}
