//! The decision record (`--decisions`): one JSON object per decision, written by
//! `serde_json` so every string is escaped and no number is `inf` or `NaN`, as a line of a
//! JSONL file or as one UDP datagram; or LibEMG's text messages (`libemg+udp:`,
//! `libemg+tcp:`), which LibEMG-driven games, prosthesis bridges and Unity scenes read.
//!
//! LibEMG's `OnlineEMGClassifier` sends, per decision, either its predictions form,
//! `<class index>\n` (−1 for a rejected decision), or its probabilities form: every
//! class's probability to two decimals, then the time in seconds since the Unix epoch,
//! joined by spaces. Over UDP one message is one datagram; over TCP LibEMG is the server
//! that a listener connects to, and so is myograsp.

use std::io::Write;
use std::net::{SocketAddr, TcpListener, TcpStream, ToSocketAddrs, UdpSocket};
use std::path::PathBuf;
use std::time::Duration;

use serde::Serialize;

use crate::error::{Error, Result};

/// Where `--decisions` sends the records.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DecisionSink {
    /// A JSONL file, one record per line.
    File(PathBuf),
    /// One datagram per record to this address (`udp:<port>` is loopback).
    Udp(SocketAddr),
    /// LibEMG's text messages: a datagram each to the address (`libemg+udp:`), or over a
    /// TCP connection a listener makes to the address (`libemg+tcp:`).
    Libemg {
        /// UDP or TCP.
        transport: Transport,
        /// The address: sent to (UDP), or listened on (TCP).
        addr: SocketAddr,
        /// Which of LibEMG's messages.
        form: LibemgForm,
    },
}

/// How LibEMG's messages travel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Transport {
    /// One datagram per message.
    Udp,
    /// A stream a listener connects to.
    Tcp,
}

/// Which of LibEMG's two messages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LibemgForm {
    /// `<class index>\n`.
    Predictions,
    /// Every class's probability, then a timestamp.
    Probabilities,
}

impl DecisionSink {
    /// Parses `udp:<port>`, `udp:<host>:<port>`, `libemg+udp:…` / `libemg+tcp:…` (each with
    /// an optional `,probabilities`), or a file path.
    pub fn parse(spec: &str) -> Result<Self> {
        let bad = |why: String| Error::config("decisions", format!("`{spec}`: {why}"));
        let (scheme, rest) = if let Some(r) = spec.strip_prefix("udp:") {
            ("udp", r)
        } else if let Some(r) = spec.strip_prefix("libemg+udp:") {
            ("libemg+udp", r)
        } else if let Some(r) = spec.strip_prefix("libemg+tcp:") {
            ("libemg+tcp", r)
        } else {
            return Ok(DecisionSink::File(PathBuf::from(spec)));
        };
        let (rest, form) = match rest.split_once(',') {
            None => (rest, LibemgForm::Predictions),
            Some((r, "probabilities")) if scheme != "udp" => (r, LibemgForm::Probabilities),
            Some((_, other)) => {
                return Err(bad(format!(
                    "`{other}` is not an option{}",
                    if scheme == "udp" {
                        ""
                    } else {
                        "; LibEMG's forms are the predictions (the default) and `,probabilities`"
                    }
                )))
            }
        };
        let target = if rest.parse::<u16>().is_ok() {
            format!("127.0.0.1:{rest}")
        } else {
            rest.to_string()
        };
        let addr = target
            .to_socket_addrs()
            .map_err(|e| {
                bad(format!(
                    "not a host and port ({e}); use {scheme}:<port> or {scheme}:<host>:<port>"
                ))
            })?
            .next()
            .ok_or_else(|| bad("the host has no address".into()))?;
        if addr.port() == 0 && scheme != "libemg+tcp" {
            return Err(bad("port 0 cannot be sent to".into()));
        }
        Ok(match scheme {
            "udp" => DecisionSink::Udp(addr),
            "libemg+udp" => DecisionSink::Libemg {
                transport: Transport::Udp,
                addr,
                form,
            },
            _ => DecisionSink::Libemg {
                transport: Transport::Tcp,
                addr,
                form,
            },
        })
    }

    /// Whether the sink needs every class's probability (LibEMG's probabilities form).
    pub fn needs_probabilities(&self) -> bool {
        matches!(
            self,
            DecisionSink::Libemg {
                form: LibemgForm::Probabilities,
                ..
            }
        )
    }
}

/// Largest UDP payload over IPv4 (65 535 − 8 − 20 bytes).
pub const MAX_DATAGRAM: usize = 65_507;

/// An open [`DecisionSink`].
pub enum DecisionWriter {
    /// A buffered file, its path (for errors), and whether every record is flushed as it
    /// is written (live inputs).
    File(std::io::BufWriter<std::fs::File>, PathBuf, bool),
    /// A socket, the listener's address and the datagram buffer (reused).
    Udp(UdpSocket, SocketAddr, Vec<u8>),
    /// LibEMG's messages: where they go, the form, the message buffer (reused).
    Libemg(LibemgLink, LibemgForm, String),
}

/// Where LibEMG's messages go.
pub enum LibemgLink {
    /// A socket and the listener's address.
    Udp(UdpSocket, SocketAddr),
    /// The listener's connection and its address.
    Tcp(TcpStream, SocketAddr),
}

/// How long `libemg+tcp:` waits for its listener to connect before the stream starts.
pub const LISTENER_WAIT: Duration = Duration::from_secs(60);

impl DecisionWriter {
    /// Creates the file, or binds a socket of the listener's address family. With
    /// `flush_each`, every record reaches the file as it is written (a live session killed
    /// any way keeps every decision made).
    pub fn open(sink: &DecisionSink, flush_each: bool) -> Result<Self> {
        match sink {
            DecisionSink::File(p) => Ok(DecisionWriter::File(
                std::io::BufWriter::new(std::fs::File::create(p).map_err(|e| Error::io(p, e))?),
                p.clone(),
                flush_each,
            )),
            DecisionSink::Udp(addr) => Ok(DecisionWriter::Udp(
                udp_socket(*addr)?,
                *addr,
                Vec::with_capacity(512),
            )),
            DecisionSink::Libemg {
                transport: Transport::Udp,
                addr,
                form,
            } => Ok(DecisionWriter::Libemg(
                LibemgLink::Udp(udp_socket(*addr)?, *addr),
                *form,
                String::with_capacity(512),
            )),
            DecisionSink::Libemg {
                transport: Transport::Tcp,
                addr,
                form,
            } => {
                let listener = TcpListener::bind(addr)
                    .map_err(|e| Error::source(format!("listening on tcp:{addr}"), e))?;
                let at = listener.local_addr().unwrap_or(*addr);
                eprintln!(
                    "waiting up to {} s for a LibEMG listener to connect to {at}…",
                    LISTENER_WAIT.as_secs()
                );
                let (conn, peer) = accept_within(&listener, LISTENER_WAIT).map_err(|e| {
                    Error::source(format!("waiting for a LibEMG listener on tcp:{at}"), e)
                })?;
                let _ = conn.set_nodelay(true);
                eprintln!("LibEMG listener connected from {peer}");
                Ok(DecisionWriter::Libemg(
                    LibemgLink::Tcp(conn, peer),
                    *form,
                    String::with_capacity(512),
                ))
            }
        }
    }

    /// Writes one record: a line of the file, or a datagram. Nobody listening on the
    /// datagram's port is not an error (the decisions are offered, as LibEMG's are).
    pub fn write(&mut self, record: &DecisionRecord<'_>) -> Result<()> {
        match self {
            DecisionWriter::File(w, p, flush_each) => {
                let r = record.write_line(w);
                let r = if *flush_each {
                    r.and_then(|_| w.flush())
                } else {
                    r
                };
                r.map_err(|e| Error::io(p.as_path(), e))
            }
            DecisionWriter::Udp(socket, addr, buf) => {
                buf.clear();
                serde_json::to_writer(&mut *buf, record)
                    .map_err(|e| Error::source("encoding a decision", e))?;
                if buf.len() > MAX_DATAGRAM {
                    // Only a segment's label can grow a record past a datagram (class and
                    // grasp names are short, scores at most 32): sent without it.
                    let short = DecisionRecord {
                        label: None,
                        ..*record
                    };
                    buf.clear();
                    serde_json::to_writer(&mut *buf, &short)
                        .map_err(|e| Error::source("encoding a decision", e))?;
                }
                send_datagram(socket, *addr, buf)
            }
            DecisionWriter::Libemg(link, form, msg) => {
                msg.clear();
                libemg_message(record, *form, msg);
                match link {
                    LibemgLink::Udp(socket, addr) => send_datagram(socket, *addr, msg.as_bytes()),
                    LibemgLink::Tcp(conn, peer) => {
                        // LibEMG's TCP probabilities have no end of their own: a line each.
                        if *form == LibemgForm::Probabilities {
                            msg.push('\n');
                        }
                        conn.write_all(msg.as_bytes()).map_err(|e| {
                            Error::source(
                                format!("sending a decision to the LibEMG listener at {peer}"),
                                e,
                            )
                        })
                    }
                }
            }
        }
    }

    /// Flushes a file (datagrams are sent as they are written).
    pub fn flush(&mut self) -> Result<()> {
        match self {
            DecisionWriter::File(w, p, _) => w.flush().map_err(|e| Error::io(p.as_path(), e)),
            DecisionWriter::Udp(..) | DecisionWriter::Libemg(..) => Ok(()),
        }
    }
}

/// A socket of `addr`'s family to send datagrams to it from.
fn udp_socket(addr: SocketAddr) -> Result<UdpSocket> {
    let local = if addr.is_ipv4() {
        "0.0.0.0:0"
    } else {
        "[::]:0"
    };
    UdpSocket::bind(local).map_err(|e| Error::source(format!("binding a UDP socket for {addr}"), e))
}

/// Sends one datagram; nobody listening on its port is not an error (the decisions are
/// offered, as LibEMG's are).
fn send_datagram(socket: &UdpSocket, addr: SocketAddr, bytes: &[u8]) -> Result<()> {
    match socket.send_to(bytes, addr) {
        Ok(_) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => Ok(()),
        Err(e) => Err(Error::source(
            format!("sending a decision to udp:{addr}"),
            e,
        )),
    }
}

/// Accepts one connection on `listener` within `wait`.
fn accept_within(
    listener: &TcpListener,
    wait: Duration,
) -> std::io::Result<(TcpStream, SocketAddr)> {
    listener.set_nonblocking(true)?;
    let deadline = std::time::Instant::now() + wait;
    loop {
        match listener.accept() {
            Ok((conn, peer)) => {
                conn.set_nonblocking(false)?;
                return Ok((conn, peer));
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                if std::time::Instant::now() >= deadline {
                    return Err(std::io::Error::new(
                        std::io::ErrorKind::TimedOut,
                        format!("no listener connected within {} s", wait.as_secs()),
                    ));
                }
                std::thread::sleep(Duration::from_millis(10));
            }
            Err(e) => return Err(e),
        }
    }
}

/// Writes `record` as LibEMG's message of `form` onto `out`: the class index after
/// smoothing (−1 when nothing was decided, as LibEMG's rejection), or every class's
/// probability to two decimals (all 0.00 for a window not decided) and the time.
pub fn libemg_message(record: &DecisionRecord<'_>, form: LibemgForm, out: &mut String) {
    use std::fmt::Write as _;
    match form {
        LibemgForm::Predictions => {
            let _ = match record.decided {
                Some(c) => writeln!(out, "{c}"),
                None => writeln!(out, "-1"),
            };
        }
        LibemgForm::Probabilities => {
            for i in 0..record.scores.len() {
                let p = record.probabilities.and_then(|p| p.get(i)).copied();
                let _ = write!(out, "{:.2} ", p.unwrap_or(0.0));
            }
            let now = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0.0, |d| d.as_secs_f64());
            let _ = write!(out, "{now}");
        }
    }
}

/// One decision as `--decisions` writes it (see `docs/streaming.md`).
#[derive(Debug, Serialize)]
pub struct DecisionRecord<'a> {
    /// Window sequence number, from 0.
    pub seq: u64,
    /// Global index of the window's last sample.
    pub window_end_sample: u64,
    /// First sample of the window within its segment.
    pub start_sample: usize,
    /// The segment's label, when the source knows it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub label: Option<&'a str>,
    /// The segment's trial, when the source knows it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub trial: Option<usize>,
    /// The class decided (empty for a flawed window).
    pub class: &'a str,
    /// The grasp the hand holds after this decision.
    pub grasp: &'a str,
    /// `class`, `rest`, `rejected` or `invalid`.
    pub smoothing: &'static str,
    /// Why a window was invalid.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub flaw: Option<&'static str>,
    /// Samples of the window interpolated across a short gap of the source.
    #[serde(skip_serializing_if = "is_zero")]
    pub bridged: u32,
    /// Mean absolute conditioned value.
    pub mav: f64,
    /// One-vs-one votes per class.
    pub scores: &'a [u32],
    /// Confidence of the decided class (to 1e-6).
    pub confidence: f64,
    /// Last sample in → hand command written, µs (to 0.1).
    pub latency_us: f64,
    /// The class after smoothing, by index in the model's order (`None`: rejected,
    /// invalid, or a rest the model has no class for). LibEMG's messages carry it.
    #[serde(skip)]
    pub decided: Option<usize>,
    /// Every class's calibrated probability, when the model has them and the window was
    /// decided. LibEMG's probabilities form carries them.
    #[serde(skip)]
    pub probabilities: Option<&'a [f64]>,
}

impl DecisionRecord<'_> {
    /// Writes the record as one JSON line.
    pub fn write_line(&self, w: &mut impl Write) -> std::io::Result<()> {
        serde_json::to_writer(&mut *w, self).map_err(std::io::Error::other)?;
        w.write_all(b"\n")
    }
}

fn is_zero(n: &u32) -> bool {
    *n == 0
}

/// `v` rounded to `decimals` decimal places, as the record shows it.
pub fn rounded(v: f64, decimals: i32) -> f64 {
    let scale = 10f64.powi(decimals);
    (v * scale).round() / scale
}

/// One decision of a `--decisions` JSONL, placed on the recording's sample axis.
#[derive(Clone, Debug, PartialEq)]
pub struct Decided {
    /// Global index of the window's last sample (the replay's sample count).
    pub end_sample: u64,
    /// The class decided, or `None` for a window decided invalid or rejected.
    pub class: Option<String>,
}

/// Reads a `--decisions` JSONL from `reader` (`path` names it in errors): each line's
/// `window_end_sample`, `class` and `smoothing` (an `invalid` or `rejected` decision has no
/// class). Errors name the line; decisions must come in increasing `window_end_sample`.
pub fn read_decisions(
    reader: impl std::io::BufRead,
    path: &std::path::Path,
) -> Result<Vec<Decided>> {
    let mut out: Vec<Decided> = Vec::new();
    for (i, line) in reader.lines().enumerate() {
        let line = line.map_err(|e| Error::io(path, e))?;
        if line.trim().is_empty() {
            continue;
        }
        let place = format!("line {}", i + 1);
        let v: serde_json::Value = serde_json::from_str(&line)
            .map_err(|e| Error::format(path, place.clone(), e.to_string()))?;
        let end = v["window_end_sample"]
            .as_u64()
            .ok_or_else(|| Error::format(path, place.clone(), "no `window_end_sample`"))?;
        let class = v["class"]
            .as_str()
            .ok_or_else(|| Error::format(path, place.clone(), "no `class`"))?;
        let kept = !matches!(v["smoothing"].as_str(), Some("invalid") | Some("rejected"));
        if out.last().is_some_and(|d| d.end_sample >= end) {
            return Err(Error::format(
                path,
                place,
                "decisions out of order (`window_end_sample` must increase)",
            ));
        }
        out.push(Decided {
            end_sample: end,
            class: (kept && !class.is_empty()).then(|| class.to_string()),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_record_too_long_for_a_datagram_is_sent_without_its_label() {
        let listener = UdpSocket::bind("127.0.0.1:0").unwrap();
        listener
            .set_read_timeout(Some(std::time::Duration::from_secs(5)))
            .unwrap();
        let sink = DecisionSink::Udp(listener.local_addr().unwrap());
        let mut w = DecisionWriter::open(&sink, false).unwrap();
        let label = "x".repeat(70_000);
        let record = DecisionRecord {
            seq: 7,
            window_end_sample: 124,
            start_sample: 0,
            label: Some(&label),
            trial: Some(1),
            class: "cyl",
            grasp: "power",
            smoothing: "class",
            flaw: None,
            bridged: 0,
            mav: 0.5,
            scores: &[3, 1],
            confidence: 0.9,
            latency_us: 12.5,
            decided: Some(0),
            probabilities: None,
        };
        w.write(&record).unwrap();
        let mut buf = vec![0u8; 1 << 17];
        let n = listener.recv(&mut buf).unwrap();
        let v: serde_json::Value = serde_json::from_slice(&buf[..n]).unwrap();
        assert_eq!(v["seq"], 7);
        assert!(v.get("label").is_none(), "{n} bytes");
    }

    #[test]
    fn libemg_sinks_parse_and_their_messages_are_libemgs() {
        let udp = DecisionSink::parse("libemg+udp:12346").unwrap();
        assert_eq!(
            udp,
            DecisionSink::Libemg {
                transport: Transport::Udp,
                addr: "127.0.0.1:12346".parse().unwrap(),
                form: LibemgForm::Predictions
            }
        );
        let tcp = DecisionSink::parse("libemg+tcp:127.0.0.1:0,probabilities").unwrap();
        assert!(tcp.needs_probabilities());
        for (spec, says) in [
            ("libemg+udp:127.0.0.1:1,votes", "`votes` is not an option"),
            ("udp:127.0.0.1:1,probabilities", "not an option"),
            ("libemg+udp:nowhere", "libemg+udp:<port>"),
        ] {
            let e = DecisionSink::parse(spec).unwrap_err().to_string();
            assert!(e.contains(says), "{spec}: {e}");
        }
        let p = [0.125, 0.8, 0.075];
        let mut record = DecisionRecord {
            seq: 0,
            window_end_sample: 124,
            start_sample: 0,
            label: None,
            trial: None,
            class: "b",
            grasp: "power",
            smoothing: "class",
            flaw: None,
            bridged: 0,
            mav: 0.5,
            scores: &[1, 2, 0],
            confidence: 0.8,
            latency_us: 1.0,
            decided: Some(1),
            probabilities: Some(&p),
        };
        let mut m = String::new();
        libemg_message(&record, LibemgForm::Predictions, &mut m);
        assert_eq!(m, "1\n");
        m.clear();
        libemg_message(&record, LibemgForm::Probabilities, &mut m);
        let parts: Vec<&str> = m.split(' ').collect();
        assert_eq!(&parts[..3], ["0.12", "0.80", "0.07"], "{m}");
        let t: f64 = parts[3].parse().unwrap();
        assert!(t > 1.7e9, "seconds since the epoch: {m}");
        record.decided = None;
        record.probabilities = None;
        m.clear();
        libemg_message(&record, LibemgForm::Predictions, &mut m);
        assert_eq!(m, "-1\n");
        m.clear();
        libemg_message(&record, LibemgForm::Probabilities, &mut m);
        assert!(m.starts_with("0.00 0.00 0.00 "), "{m}");
    }
}
