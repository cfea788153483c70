//! OpenBCI Cyton (8 channels) and Cyton + Daisy (16) over the board's USB radio dongle, as
//! OpenBCI documents them (Cyton SDK, Cyton data format):
//!
//! - 115 200 baud. A soft reset `v` is answered by a banner ending in `$$$`; `d` restores
//!   the default channel settings; `c` / `C` select 8 / 16 channels; `x…X` sets one
//!   channel (power, gain, input, bias, SRB2, SRB1); `b` starts streaming, `s` stops it.
//! - 33-byte packets: `0xA0`, a sample number (0–255), 8 channels of 24-bit big-endian
//!   two's complement, 6 auxiliary bytes, a footer `0xC0`–`0xC6`.
//! - One packet per sample at 250 Hz. With a Daisy, packets alternate: an even sample
//!   number carries the Daisy's channels 9–16, the odd one after it the board's 1–8, and
//!   the pair is one 16-channel sample at 125 Hz.
//! - Counts scale to µV as 4.5 V / gain / (2²³ − 1); the gain is 24 after a reset.
//!
//! [`packets::CytonSamples`] turns the byte stream into samples for [`super::live::read_live`],
//! which places them by their sample numbers (an in-order counter: the serial line neither
//! repeats nor reorders). [`board::stream`] runs the handshake and starts the board; the board is
//! told to stop (`s`) whenever reading ends, for any reason.

pub mod board;
pub mod packets;

use std::time::Duration;

use serde::Serialize;

use crate::error::{Error, Result};

/// The dongle's baud rate.
pub const BAUD: u32 = 115_200;
/// First byte of every packet.
pub const START: u8 = 0xA0;
/// Bytes per packet.
pub const PACKET_LEN: usize = 33;
/// The lowest footer byte (`0xC0`: accelerometer data in the aux bytes).
pub const FOOTER_FIRST: u8 = 0xC0;
/// The highest footer byte.
pub const FOOTER_LAST: u8 = 0xC6;
/// The ADS1299's reference voltage.
pub const VREF: f64 = 4.5;
/// The gains the ADS1299 offers, indexed by the digit of the channel-setting command.
pub const GAINS: [u8; 7] = [1, 2, 4, 6, 8, 12, 24];
/// The gain after a reset.
pub const DEFAULT_GAIN: u8 = 24;
/// The end of every answer to a command.
pub const END_OF_ANSWER: &[u8] = b"$$$";
/// How long an answer to a command may take.
pub const ANSWER_TIMEOUT: Duration = Duration::from_secs(3);
/// The channel letters of the channel-setting command, channel 1 first.
const CHANNEL_LETTERS: &[u8; 16] = b"12345678QWERTYUI";

/// Which board.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Board {
    /// A Cyton: 8 channels at 250 Hz.
    Cyton,
    /// A Cyton with a Daisy: 16 channels at 125 Hz.
    CytonDaisy,
}

impl Board {
    /// Channels per sample.
    pub fn channels(self) -> usize {
        match self {
            Board::Cyton => 8,
            Board::CytonDaisy => 16,
        }
    }

    /// Samples per second (of all channels).
    pub fn fs_hz(self) -> f64 {
        match self {
            Board::Cyton => 250.0,
            Board::CytonDaisy => 125.0,
        }
    }

    /// Its `--input` scheme.
    pub fn scheme(self) -> &'static str {
        match self {
            Board::Cyton => "cyton",
            Board::CytonDaisy => "cyton-daisy",
        }
    }
}

/// A parsed `cyton:<device>[,gain=N][,channels=LIST][,inputs=bipolar|referential]` (or
/// `cyton-daisy:`): the board, its port, the gain every channel is set to, the channels
/// kept (1-based in the spec, 0-based here; all of them when none are named) and how the
/// electrodes are wired (bipolar unless said).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CytonInput {
    /// Which board.
    pub board: Board,
    /// The dongle's serial device.
    pub device: String,
    /// The gain set on every channel (one of [`GAINS`]).
    pub gain: u8,
    /// The channels kept, 0-based, in the order given.
    pub channels: Vec<usize>,
    /// How the electrodes are wired.
    pub inputs: Inputs,
}

/// How a channel's electrodes are wired to the board.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Inputs {
    /// Each channel's pair on its N and P pins (surface EMG): SRB2 off.
    Bipolar,
    /// Every channel against a common reference on SRB2 (EEG): the board's default.
    Referential,
}

impl CytonInput {
    /// Parses an `--input` naming an OpenBCI board; `Ok(None)` when the spec names
    /// another input. `channels=` takes 1-based numbers joined by `+`, and ranges
    /// `a-b`: `channels=1-4`, `channels=1+3+9-12`.
    pub fn parse(spec: &str) -> Result<Option<Self>> {
        let (board, rest) = if let Some(r) = spec.strip_prefix("cyton-daisy:") {
            (Board::CytonDaisy, r)
        } else if let Some(r) = spec.strip_prefix("cyton:") {
            (Board::Cyton, r)
        } else {
            return Ok(None);
        };
        let bad = |why: String| Error::config("input", format!("`{spec}`: {why}"));
        let mut parts = rest.split(',');
        let device = parts.next().unwrap_or_default().to_string();
        if device.is_empty() {
            return Err(bad(format!(
                "{}: needs the dongle's serial device, e.g. {}:/dev/ttyUSB0",
                board.scheme(),
                board.scheme()
            )));
        }
        let mut input = CytonInput {
            board,
            device,
            gain: DEFAULT_GAIN,
            channels: (0..board.channels()).collect(),
            inputs: Inputs::Bipolar,
        };
        for part in parts {
            match part.split_once('=') {
                Some(("gain", g)) => {
                    input.gain = g
                        .parse::<u8>()
                        .ok()
                        .filter(|g| GAINS.contains(g))
                        .ok_or_else(|| bad(format!("gain `{g}`: the ADS1299 offers {GAINS:?}")))?;
                }
                Some(("channels", list)) => {
                    input.channels = parse_channels(list, board.channels()).map_err(bad)?;
                }
                Some(("inputs", "bipolar")) => input.inputs = Inputs::Bipolar,
                Some(("inputs", "referential")) => input.inputs = Inputs::Referential,
                Some(("inputs", other)) => {
                    return Err(bad(format!(
                        "inputs `{other}`: bipolar (each channel's N and P pins, EMG) or referential (SRB2, EEG)"
                    )))
                }
                _ => {
                    return Err(bad(format!(
                        "`{part}` is not an option; give gain=N, channels=LIST (e.g. channels=1-4) or inputs=bipolar|referential"
                    )))
                }
            }
        }
        Ok(Some(input))
    }

    /// Checks that what reads this board (`who`: the model, the protocol) expects its
    /// rate and the number of channels kept.
    pub fn check_fits(&self, who: &str, fs_hz: f64, channels: usize) -> Result<()> {
        let scheme = self.board.scheme();
        if (fs_hz - self.fs_hz()).abs() > 1e-9 {
            return Err(Error::config(
                "input",
                format!(
                    "{scheme}: samples at {} Hz, {who} at {fs_hz} Hz{}",
                    self.fs_hz(),
                    match self.board {
                        Board::Cyton if (fs_hz - 125.0).abs() < 1e-9 =>
                            "; with a Daisy, give cyton-daisy:",
                        Board::CytonDaisy if (fs_hz - 250.0).abs() < 1e-9 =>
                            "; without the Daisy, give cyton:",
                        _ => "",
                    }
                ),
            ));
        }
        if channels != self.channels.len() {
            return Err(Error::config(
                "input",
                format!(
                    "{scheme}: {} channels kept of the board's {}, {who} needs {channels}; choose them with `,channels=` (e.g. {scheme}:{},channels=1-{channels})",
                    self.channels.len(),
                    self.board.channels(),
                    self.device,
                ),
            ));
        }
        Ok(())
    }

    /// The board's sampling rate.
    pub fn fs_hz(&self) -> f64 {
        self.board.fs_hz()
    }

    /// µV per count at this input's gain.
    pub fn scale(&self) -> f64 {
        uv_per_count(self.gain)
    }

    /// The commands after the reset that set the board up: its channel count, the
    /// defaults, then every channel: powered, at the gain, normal input, in the bias
    /// drive, and on SRB2 only for referential inputs (bipolar EMG reads each channel's
    /// N pin against its P pin, so SRB2, the common reference, is off).
    pub fn setup_commands(&self) -> Vec<Vec<u8>> {
        let mut cmds = vec![
            match self.board {
                Board::Cyton => b"c".to_vec(),
                Board::CytonDaisy => b"C".to_vec(),
            },
            b"d".to_vec(),
        ];
        let code = GAINS.iter().position(|&g| g == self.gain).unwrap_or(6) as u8;
        let srb2 = match self.inputs {
            Inputs::Bipolar => b'0',
            Inputs::Referential => b'1',
        };
        for &letter in &CHANNEL_LETTERS[..self.board.channels()] {
            cmds.push(vec![
                b'x',
                letter,
                b'0',
                b'0' + code,
                b'0',
                b'1',
                srb2,
                b'0',
                b'X',
            ]);
        }
        cmds
    }
}

/// Parses `1+3+5-8` (1-based, of `available`) to 0-based indices.
fn parse_channels(list: &str, available: usize) -> std::result::Result<Vec<usize>, String> {
    let mut out = Vec::new();
    for item in list.split('+') {
        let num = |s: &str| -> std::result::Result<usize, String> {
            s.trim()
                .parse::<usize>()
                .ok()
                .filter(|&c| (1..=available).contains(&c))
                .ok_or_else(|| format!("channel `{s}`: the board has channels 1-{available}"))
        };
        let (a, b) = match item.split_once('-') {
            Some((a, b)) => (num(a)?, num(b)?),
            None => {
                let c = num(item)?;
                (c, c)
            }
        };
        if a > b {
            return Err(format!("`{item}`: a range runs upwards"));
        }
        for c in a..=b {
            if out.contains(&(c - 1)) {
                return Err(format!("channel {c} is named twice"));
            }
            out.push(c - 1);
        }
    }
    Ok(out)
}

/// µV per count: 4.5 V / gain / (2²³ − 1), in µV.
pub fn uv_per_count(gain: u8) -> f64 {
    VREF / 8_388_607.0 / f64::from(gain) * 1e6
}

/// What the packet reader met over a stream.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct PacketStats {
    /// Packets read.
    pub packets: u64,
    /// Packets whose footer was wrong (a cut or corrupt packet: the reader looked for the
    /// next start byte after its first).
    pub bad_footer: u64,
    /// Bytes skipped while looking for a start byte.
    pub skipped_bytes: u64,
    /// Daisy halves without their other half (dropped: the pair's counter shows the loss).
    pub unpaired: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(spec: &str) -> CytonInput {
        CytonInput::parse(spec).unwrap().unwrap()
    }

    #[test]
    fn specs_parse_and_bad_options_are_named() {
        let c = input("cyton:/dev/ttyUSB0");
        assert_eq!((c.board, c.gain, c.channels.len()), (Board::Cyton, 24, 8));
        let d = input("cyton-daisy:COM3,gain=8,channels=1-2+9+16");
        assert_eq!((d.board, d.gain), (Board::CytonDaisy, 8));
        assert_eq!(d.channels, [0, 1, 8, 15]);
        assert_eq!(CytonInput::parse("serial:/dev/x").unwrap(), None);
        for (spec, says) in [
            ("cyton:", "serial device"),
            ("cyton:/dev/x,gain=3", "gain `3`"),
            ("cyton:/dev/x,channels=9", "channels 1-8"),
            ("cyton:/dev/x,channels=3-1", "upwards"),
            ("cyton:/dev/x,channels=1+1", "twice"),
            ("cyton:/dev/x,baud=9600", "not an option"),
            ("cyton:/dev/x,inputs=mono", "inputs `mono`"),
        ] {
            let e = CytonInput::parse(spec).unwrap_err().to_string();
            assert!(e.contains(says) && e.contains("input"), "{spec}: {e}");
        }
    }

    #[test]
    fn every_channel_is_set_to_the_gain_and_the_wiring() {
        let cmds = input("cyton:x").setup_commands();
        assert_eq!(&cmds[..2], [b"c".to_vec(), b"d".to_vec()]);
        assert_eq!(cmds[2], b"x1060100X", "gain 24, bipolar: SRB2 off");
        let cmds = input("cyton-daisy:x,gain=8,inputs=referential").setup_commands();
        assert_eq!(cmds.len(), 2 + 16);
        assert_eq!(cmds[2], b"x1040110X");
        assert_eq!(cmds[17], b"xI040110X");
    }
}
