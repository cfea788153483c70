//! The decision record: one JSON object per decision (`--decisions`), written by
//! `serde_json` so every string is escaped and no number is `inf` or `NaN`: as a line of a
//! JSONL file, or as one UDP datagram (LibEMG's tools listen on 127.0.0.1:12346).

use std::io::Write;
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::path::PathBuf;

use serde::Serialize;

use crate::error::{Error, Result};

/// Where `--decisions` sends the records.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DecisionSink {
    /// A JSONL file, one record per line.
    File(PathBuf),
    /// One datagram per record to this address (`udp:<port>` is loopback).
    Udp(SocketAddr),
}

impl DecisionSink {
    /// Parses `udp:<port>`, `udp:<host>:<port>` or a file path.
    pub fn parse(spec: &str) -> Result<Self> {
        let Some(rest) = spec.strip_prefix("udp:") else {
            return Ok(DecisionSink::File(PathBuf::from(spec)));
        };
        let bad = |why: String| Error::config("decisions", format!("`{spec}`: {why}"));
        let target = if rest.parse::<u16>().is_ok() {
            format!("127.0.0.1:{rest}")
        } else {
            rest.to_string()
        };
        let addr = target
            .to_socket_addrs()
            .map_err(|e| {
                bad(format!(
                    "not a host and port ({e}); use udp:<port> or udp:<host>:<port>"
                ))
            })?
            .next()
            .ok_or_else(|| bad("the host has no address".into()))?;
        if addr.port() == 0 {
            return Err(bad("port 0 cannot be sent to".into()));
        }
        Ok(DecisionSink::Udp(addr))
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
}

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
            DecisionSink::Udp(addr) => {
                let local = if addr.is_ipv4() {
                    "0.0.0.0:0"
                } else {
                    "[::]:0"
                };
                let socket = UdpSocket::bind(local)
                    .map_err(|e| Error::source(format!("binding a UDP socket for {addr}"), e))?;
                Ok(DecisionWriter::Udp(socket, *addr, Vec::with_capacity(512)))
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
                match socket.send_to(buf, *addr) {
                    Ok(_) => Ok(()),
                    Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => Ok(()),
                    Err(e) => Err(Error::source(
                        format!("sending a decision to udp:{addr}"),
                        e,
                    )),
                }
            }
        }
    }

    /// Flushes a file (datagrams are sent as they are written).
    pub fn flush(&mut self) -> Result<()> {
        match self {
            DecisionWriter::File(w, p, _) => w.flush().map_err(|e| Error::io(p.as_path(), e)),
            DecisionWriter::Udp(..) => Ok(()),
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
        };
        w.write(&record).unwrap();
        let mut buf = vec![0u8; 1 << 17];
        let n = listener.recv(&mut buf).unwrap();
        let v: serde_json::Value = serde_json::from_slice(&buf[..n]).unwrap();
        assert_eq!(v["seq"], 7);
        assert!(v.get("label").is_none(), "{n} bytes");
    }
}
