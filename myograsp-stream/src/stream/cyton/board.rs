//! The board's side of a session: the handshake that starts it, the reading loop, and the
//! `s` that stops it whichever way reading ends.

use std::io::{Read, Write};
use std::time::{Duration, Instant};

use super::packets::CytonSamples;
use super::{CytonInput, ANSWER_TIMEOUT, BAUD, END_OF_ANSWER};
use crate::error::{Error, Result};
use crate::stream::live::read_live;
use crate::stream::source::{LiveOptions, SourceEvent, SourceStats, Watch, POLL};

/// Reads until `$$$` ends an answer or `timeout` passes: the answer's text (lossy UTF-8,
/// without the `$$$`), or, on timeout or a closed port, what had come.
fn read_answer<R: Read + ?Sized>(
    port: &mut R,
    timeout: Duration,
) -> std::result::Result<String, String> {
    let deadline = Instant::now() + timeout;
    let mut got: Vec<u8> = Vec::new();
    let mut byte = [0u8; 256];
    while Instant::now() < deadline {
        match port.read(&mut byte) {
            Ok(0) => break,
            Ok(n) => {
                got.extend_from_slice(&byte[..n]);
                if let Some(end) = got
                    .windows(END_OF_ANSWER.len())
                    .position(|w| w == END_OF_ANSWER)
                {
                    return Ok(String::from_utf8_lossy(&got[..end]).trim().to_string());
                }
            }
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::TimedOut | std::io::ErrorKind::Interrupted
                ) => {}
            Err(_) => break,
        }
    }
    Err(String::from_utf8_lossy(&got).trim().to_string())
}

/// A one-line excerpt of what a board said, for an error.
fn excerpt(text: &str) -> String {
    let one: String = text.split_whitespace().collect::<Vec<_>>().join(" ");
    if one.is_empty() {
        "nothing".into()
    } else if one.chars().count() > 120 {
        format!("\"{}…\"", one.chars().take(120).collect::<String>())
    } else {
        format!("\"{one}\"")
    }
}

/// The handshake over `port`: stop a stream left running, soft reset (`v`, the banner must
/// end in `$$$`), select the channel count, restore the defaults, set the gain, start
/// (`b`). Returns the banner's first line (the board's name). Each error names the device
/// and what the board said.
pub fn start<P: Read + Write + ?Sized>(port: &mut P, input: &CytonInput) -> Result<String> {
    let dev = &input.device;
    let refused = |why: String| Error::data(format!("OpenBCI board on {dev}"), why);
    let write = |port: &mut P, cmd: &[u8]| -> Result<()> {
        port.write_all(cmd)
            .and_then(|()| port.flush())
            .map_err(|e| Error::source(format!("writing to the OpenBCI board on {dev}"), e))
    };
    // A board left streaming by a previous session stops, and what it sent is read away
    // with the banner.
    write(port, b"s")?;
    write(port, b"v")?;
    let banner = read_answer(port, ANSWER_TIMEOUT).map_err(|got| {
        refused(format!(
            "no answer to the soft reset `v` ending in `$$$` within {} s (it said {}); is it a Cyton's dongle, and is the board switched on (PC)?",
            ANSWER_TIMEOUT.as_secs(),
            excerpt(&got)
        ))
    })?;
    if banner.contains("Failure") {
        return Err(refused(format!(
            "the dongle answered but the board did not ({}): switch the Cyton on (PC), and keep it within radio range",
            excerpt(&banner)
        )));
    }
    for cmd in input.setup_commands() {
        write(port, &cmd)?;
        let shown = String::from_utf8_lossy(&cmd).to_string();
        let answer = match read_answer(port, ANSWER_TIMEOUT) {
            Ok(a) => a,
            // Older firmware answers `c` on a board without a Daisy with nothing.
            Err(_) if cmd == b"c" => String::new(),
            Err(got) => {
                return Err(refused(format!(
                    "no answer to `{shown}` ending in `$$$` within {} s (it said {})",
                    ANSWER_TIMEOUT.as_secs(),
                    excerpt(&got)
                )))
            }
        };
        let lower = answer.to_ascii_lowercase();
        if cmd == b"C" && lower.contains("no daisy") {
            return Err(refused(format!(
                "no Daisy is attached ({}): use cyton:{dev} for the board's 8 channels",
                excerpt(&answer)
            )));
        }
        if lower.contains("failure") || lower.contains("invalid") {
            return Err(refused(format!(
                "the board refused `{shown}`: {}",
                excerpt(&answer)
            )));
        }
    }
    write(port, b"b")?;
    Ok(banner.lines().next().unwrap_or_default().trim().to_string())
}

/// Reads `input`'s board until the port closes or fails, the board falls silent, or a
/// stop is asked for: opens the dongle, runs the handshake ([`start`]), reads packets
/// through [`read_live`], and sends `s` when reading ends, however it ends (a board that
/// was unplugged cannot hear it, and that is no error).
pub fn stream(
    input: &CytonInput,
    subject: &str,
    live: &LiveOptions,
    watch: &Watch,
    mut emit: impl FnMut(SourceEvent) -> Result<()>,
) -> Result<SourceStats> {
    let dev = &input.device;
    let mut port = serialport::new(dev, BAUD)
        .timeout(POLL)
        .open()
        .map_err(|e| Error::source(format!("opening the OpenBCI dongle {dev}"), e))?;
    let _stop = StopOnDrop(
        port.try_clone()
            .map_err(|e| Error::source(format!("opening the OpenBCI dongle {dev}"), e))?,
    );
    let board = start(&mut port, input)?;
    eprintln!(
        "{}: {board}; {} of {} channels at {} Hz, gain {} ({:.6} µV per count)",
        input.board.scheme(),
        input.channels.len(),
        input.board.channels(),
        input.fs_hz(),
        input.gain,
        input.scale()
    );
    let mut samples = CytonSamples::new(input);
    let read = read_live(&mut port, &mut samples, subject, live, watch, &mut emit)?;
    Ok(SourceStats {
        packets: Some(samples.stats.clone()),
        ..read
    })
}

/// Sends the board `s` (stop streaming) when dropped.
struct StopOnDrop(Box<dyn serialport::SerialPort>);

impl Drop for StopOnDrop {
    fn drop(&mut self) {
        // A lost board cannot be told anything: the write's failure says no more than the
        // source's end already did.
        let _ = self.0.write_all(b"s").and_then(|()| self.0.flush());
    }
}
