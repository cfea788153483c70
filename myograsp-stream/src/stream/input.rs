//! `--input` parsed: a recording to replay (and how fast), standard input, a serial port
//! of frames, or an OpenBCI board.

use std::path::{Path, PathBuf};

use super::cyton::CytonInput;
use crate::error::{Error, Result};

/// How fast a replay runs (`--speed`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Speed {
    /// Paced by the sampling rate.
    Realtime,
    /// As fast as the pipeline takes it.
    Max,
}

/// A parsed `--input`.
#[derive(Clone, Debug, PartialEq)]
pub enum Input {
    /// A .mat / .csv file or directory, replayed.
    Replay(PathBuf),
    /// CSV recording format on standard input.
    Stdin,
    /// `serial:<path>[,baud]`.
    Serial {
        /// Device path.
        path: String,
        /// Baud rate.
        baud: u32,
    },
    /// `cyton:<path>[,gain=N][,channels=…][,inputs=…]` or `cyton-daisy:…`: an OpenBCI
    /// board.
    Cyton(CytonInput),
}

impl Input {
    /// Parses `-`/`stdin`, `serial:<path>[,baud]`, `cyton:…`, `cyton-daisy:…`, or a path.
    pub fn parse(spec: &str) -> Result<Self> {
        if spec == "-" || spec == "stdin" {
            return Ok(Input::Stdin);
        }
        if let Some(board) = CytonInput::parse(spec)? {
            return Ok(Input::Cyton(board));
        }
        if let Some(rest) = spec.strip_prefix("serial:") {
            let (path, baud) = parse_serial(rest, "input")?;
            return Ok(Input::Serial { path, baud });
        }
        // `udp:…`, `tcp:…` and the like: a scheme this build does not read, not a file name
        // (one letter before the colon may be a Windows drive).
        if let Some((scheme, _)) = spec.split_once(':') {
            if scheme.len() > 1
                && scheme
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '+')
                && !Path::new(spec).exists()
            {
                return Err(Error::config(
                    "input",
                    format!(
                        "`{scheme}:` is not an input this build reads; give a recording file or directory, `-` for standard input, serial:<device>[,baud], cyton:<device> or cyton-daisy:<device>"
                    ),
                ));
            }
        }
        Ok(Input::Replay(PathBuf::from(spec)))
    }
}

/// Parses the `<path>[,baud]` after `serial:` (default 115 200 baud); `flag` names the
/// option in errors. Shared by `--input` and `--hand`.
pub fn parse_serial(rest: &str, flag: &str) -> Result<(String, u32)> {
    let (path, baud) = match rest.rsplit_once(',') {
        Some((p, b)) => (
            p,
            b.parse::<u32>()
                .map_err(|_| Error::config(flag, format!("`{b}` is not a baud rate")))?,
        ),
        None => (rest, 115_200),
    };
    if path.is_empty() {
        return Err(Error::config(flag, "serial: needs a device path"));
    }
    Ok((path.to_string(), baud))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inputs_parse_and_unknown_schemes_are_named() {
        assert_eq!(Input::parse("-").unwrap(), Input::Stdin);
        assert_eq!(
            Input::parse("serial:/dev/ttyACM0,9600").unwrap(),
            Input::Serial {
                path: "/dev/ttyACM0".into(),
                baud: 9600
            }
        );
        assert_eq!(
            Input::parse("C:rec.csv").unwrap(),
            Input::Replay("C:rec.csv".into())
        );
        let e = Input::parse("udp:127.0.0.1:12345").unwrap_err().to_string();
        assert!(e.contains("input") && e.contains("`udp:`"), "{e}");
    }
}
