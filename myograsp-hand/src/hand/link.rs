//! The serial link. [`serve`] runs a simulated hand behind the protocol on a serial port
//! (`myograsp hand --port`), in real time; [`HandClient`] is the host's end (the stream's
//! `--hand serial:<path>`): one command line out, one answer line back, with a timeout and
//! retries. Either end losing the link is reported, and the hand is put in its safe state.

use std::io::{Read, Write};
use std::time::{Duration, Instant};

use super::protocol::{parse, Line, LineSplitter, Reply};
use super::system::{HandSetup, HandSystem};
use crate::error::{Error, Result};

/// What a [`serve`] session did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ServeSummary {
    /// Lines answered `<<OK`, `<<ST` or help.
    pub accepted: u64,
    /// Lines answered `<<ERR`.
    pub refused: u64,
    /// Simulated seconds run.
    pub seconds: f64,
}

/// How a hand link failed: the hand layer's error, carried as the source of an
/// [`Error::Source`] naming the link.
#[derive(Debug)]
pub enum LinkError {
    /// The other end closed the link.
    Closed,
    /// Reading or writing failed.
    Lost(std::io::Error),
    /// The hand answered `<<ERR`.
    Refused {
        /// The command line.
        command: String,
        /// The hand's reason.
        reason: String,
    },
    /// No acknowledgement within the retries; `echo` is a wrong echo the hand gave instead.
    Unanswered {
        /// The command line.
        command: String,
        /// Tries made.
        tries: u32,
        /// Timeout of each, ms.
        timeout_ms: u128,
        /// The command a late or wrong `<<OK` echoed.
        echo: Option<String>,
    },
}

impl std::fmt::Display for LinkError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LinkError::Closed => f.write_str("link lost: the hand closed it"),
            LinkError::Lost(e) => write!(f, "link lost: {e}"),
            LinkError::Refused { command, reason } => write!(f, "`{command}` refused: {reason}"),
            LinkError::Unanswered {
                command,
                tries,
                timeout_ms,
                echo,
            } => match echo {
                Some(echo) => write!(
                    f,
                    "`{command}` was not acknowledged after {tries} tries of {timeout_ms} ms: the hand answered `<<OK {}` (a wrong echo)",
                    echo.escape_debug()
                ),
                None => write!(f, "no answer to `{command}` after {tries} tries of {timeout_ms} ms"),
            },
        }
    }
}

impl std::error::Error for LinkError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            LinkError::Lost(e) => Some(e),
            _ => None,
        }
    }
}

/// A read that found nothing yet (not a lost link).
fn quiet(e: &std::io::Error) -> bool {
    use std::io::ErrorKind::*;
    matches!(e.kind(), TimedOut | WouldBlock | Interrupted)
}

fn io_err(path: &str, e: serialport::Error) -> Error {
    Error::source(format!("opening serial port {path}"), e)
}

/// Serves the protocol on `port` until the link is lost (an error, after the hand has been
/// put in its safe state) or `until` returns true.
pub fn serve(
    path: &str,
    baud: u32,
    setup: HandSetup,
    until: &mut dyn FnMut(&ServeSummary) -> bool,
) -> Result<ServeSummary> {
    let mut port = serialport::new(path, baud)
        .timeout(Duration::from_millis(1))
        .open()
        .map_err(|e| io_err(path, e))?;
    let mut writer = port.try_clone().map_err(|e| io_err(path, e))?;
    serve_on(&mut port, &mut writer, path, setup, until)
}

/// The serving loop over any byte stream (tests use a pipe or a pty).
pub fn serve_on(
    reader: &mut dyn Read,
    writer: &mut dyn Write,
    name: &str,
    setup: HandSetup,
    until: &mut dyn FnMut(&ServeSummary) -> bool,
) -> Result<ServeSummary> {
    let mut hand = HandSystem::new(setup)?;
    let mut lines = LineSplitter::default();
    let mut buf = [0u8; 256];
    let mut pending = Vec::new();
    let mut summary = ServeSummary::default();
    let t0 = Instant::now();
    let dt = hand.master().dt();
    let mut lost: Option<String> = None;
    while lost.is_none() && !until(&summary) {
        match reader.read(&mut buf) {
            Ok(0) => lost = Some("the other end closed the link".into()),
            Ok(n) => lines.push(&buf[..n], &mut pending),
            Err(e) if quiet(&e) => {}
            Err(e) => lost = Some(e.to_string()),
        }
        for line in pending.drain(..) {
            let reply = match line {
                Line::TooLong => Reply::Err(format!(
                    "line longer than {} bytes, ignored",
                    super::protocol::MAX_LINE
                )),
                // One answer per line, an empty one too (the protocol's promise).
                Line::Text(t) if t.is_empty() => Reply::Err("empty line".into()),
                Line::Text(t) => match parse(&t) {
                    Ok(cmd) => hand.execute(&cmd),
                    Err(e) => Reply::Err(e.0),
                },
            };
            if matches!(reply, Reply::Err(_)) {
                summary.refused += 1;
            } else {
                summary.accepted += 1;
            }
            let out = format!("{}\r\n", reply.encode());
            if let Err(e) = writer
                .write_all(out.as_bytes())
                .and_then(|_| writer.flush())
            {
                lost = Some(e.to_string());
                break;
            }
        }
        // Real time: run the ticks the wall clock owes.
        let due = (t0.elapsed().as_secs_f64() / dt) as u64;
        let behind = due.saturating_sub(hand.master().ticks());
        if behind > 0 {
            hand.run_ticks(behind.min(50))?;
        }
        summary.seconds = hand.plant().time_s();
    }
    if let Some(why) = lost {
        hand.safe_state();
        hand.run_ticks(1)?;
        return Err(Error::data(
            format!("hand link {name}"),
            format!("link lost ({why}); every finger stopped (safe state)"),
        ));
    }
    Ok(summary)
}

/// The host's end of a hand link.
pub struct HandClient {
    port: Box<dyn serialport::SerialPort>,
    name: String,
    splitter: LineSplitter,
    pending: std::collections::VecDeque<Line>,
    /// How long to wait for an answer.
    pub timeout: Duration,
    /// How many times a command is sent again after a timeout or garbage.
    pub retries: u32,
}

impl HandClient {
    /// Opens the link.
    pub fn open(path: &str, baud: u32) -> Result<Self> {
        let port = serialport::new(path, baud)
            .timeout(Duration::from_millis(5))
            .open()
            .map_err(|e| io_err(path, e))?;
        Ok(HandClient {
            port,
            name: path.to_string(),
            splitter: LineSplitter::default(),
            pending: Default::default(),
            timeout: Duration::from_millis(200),
            retries: 2,
        })
    }

    fn err(&self, source: LinkError) -> Error {
        Error::source(format!("hand link {}", self.name), source)
    }

    fn read_line(&mut self, deadline: Instant) -> Result<Option<String>> {
        let mut buf = [0u8; 256];
        loop {
            if let Some(l) = self.pending.pop_front() {
                return Ok(Some(match l {
                    Line::Text(t) => String::from_utf8_lossy(&t).into_owned(),
                    Line::TooLong => String::from("<overlong line>"),
                }));
            }
            if Instant::now() >= deadline {
                return Ok(None);
            }
            match self.port.read(&mut buf) {
                Ok(0) => return Err(self.err(LinkError::Closed)),
                Ok(n) => {
                    let mut v = Vec::new();
                    self.splitter.push(&buf[..n], &mut v);
                    self.pending.extend(v);
                }
                Err(e) if quiet(&e) => {}
                Err(e) => return Err(self.err(LinkError::Lost(e))),
            }
        }
    }

    /// Sends a command line and waits for its answer: `<<OK`/`<<ST` are returned, `<<ERR`
    /// is an error with the hand's reason, and no answer (or garbage) within the timeout is
    /// retried, then an error.
    pub fn request(&mut self, line: &str) -> Result<Reply> {
        let mut other: Option<String> = None;
        for attempt in 0..=self.retries {
            let out = format!("{line}\n");
            self.port
                .write_all(out.as_bytes())
                .and_then(|_| self.port.flush())
                .map_err(|e| self.err(LinkError::Lost(e)))?;
            let deadline = Instant::now() + self.timeout;
            while let Some(l) = self.read_line(deadline)? {
                match Reply::parse(&l) {
                    Ok(Reply::Err(reason)) => {
                        return Err(self.err(LinkError::Refused {
                            command: line.to_string(),
                            reason,
                        }))
                    }
                    // A late answer to an earlier try or command: not this one's.
                    Ok(Reply::Ok(echo)) if echo != line => {
                        other = Some(echo);
                        continue;
                    }
                    Ok(r) => return Ok(r),
                    Err(_) => continue, // garbage: keep listening until the deadline
                }
            }
            if attempt == self.retries {
                break;
            }
        }
        Err(self.err(LinkError::Unanswered {
            command: line.to_string(),
            tries: self.retries + 1,
            timeout_ms: self.timeout.as_millis(),
            echo: other,
        }))
    }

    /// Best effort: stop every finger (used when the host gives up on the link), waiting up
    /// to 100 ms for the acknowledgement so the line is not closed under the command.
    pub fn stop_all(&mut self) {
        let _ = self.port.write_all(b">>HCOF\n");
        let _ = self.port.flush();
        let deadline = Instant::now() + Duration::from_millis(100);
        while let Ok(Some(l)) = self.read_line(deadline) {
            if l == "<<OK >>HCOF" {
                break;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every line gets one answer, an empty one included; the link ends when input does.
    #[cfg(unix)]
    #[test]
    fn a_refusal_is_a_typed_link_error() {
        use std::io::{BufRead, BufReader};
        let (mut master, slave) = serialport::TTYPort::pair().expect("pty pair");
        serialport::SerialPort::set_timeout(&mut master, Duration::from_secs(5)).unwrap();
        let path = serialport::SerialPort::name(&slave).expect("pty name");
        let mut client = HandClient::open(&path, 115_200).unwrap();
        let hand = std::thread::spawn(move || {
            let mut w = master.try_clone_native().unwrap();
            let mut line = String::new();
            BufReader::new(master).read_line(&mut line).unwrap();
            w.write_all(b"<<ERR unknown grasp\n").unwrap();
            (line, w)
        });
        let e = client.request(">>HGjuggleZ").unwrap_err();
        let (line, _master) = hand.join().unwrap();
        assert_eq!(line.trim(), ">>HGjuggleZ");
        let Error::Source { context, source } = &e else {
            panic!("{e:?}")
        };
        assert!(context.contains(&path), "{context}");
        match source.downcast_ref::<LinkError>() {
            Some(LinkError::Refused { command, reason }) => {
                assert_eq!(
                    (command.as_str(), reason.as_str()),
                    (">>HGjuggleZ", "unknown grasp")
                )
            }
            other => panic!("{other:?}"),
        }
        drop(slave);
    }

    #[test]
    fn every_line_is_answered_an_empty_one_too() {
        let mut input: &[u8] = b">>HQZ\n\n\r\n>>HXZ\n";
        let mut output = Vec::new();
        let r = serve_on(
            &mut input,
            &mut output,
            "test",
            HandSetup::default(),
            &mut |_| false,
        );
        assert!(r.is_err(), "the input's end is a lost link");
        let text = String::from_utf8(output).unwrap();
        let answers: Vec<&str> = text.lines().collect();
        assert_eq!(answers.len(), 4, "{text}");
        assert!(answers[0].starts_with("<<ST"), "{text}");
        assert_eq!(answers[1], "<<ERR empty line");
        assert_eq!(answers[2], "<<ERR empty line");
        assert!(answers[3].starts_with("<<ERR"), "{text}");
    }
}
