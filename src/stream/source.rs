//! Sample sources: replay of a recording (real-time or as fast as possible), CSV on stdin,
//! and a serial port speaking the frame format of [`super::frame`].

use std::io::{BufRead, Read};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::error::{Error, Result};
use crate::io::{CsvRecordingReader, Dataset};

use super::frame::{Decoded, FrameDecoder, FrameStats};

/// A contiguous run of samples whose windows start at its first sample: a trial of a
/// recording, or a stretch of a live stream between gaps.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Segment {
    /// Subject (selects the calibration).
    pub subject: String,
    /// Label of the trial, when the source knows it.
    pub label: Option<String>,
    /// Trial id, when the source knows it.
    pub trial: Option<usize>,
    /// Global index of the segment's first sample.
    pub first_sample: u64,
    /// Samples the source lost immediately before this segment (a serial frame-counter
    /// gap); 0 elsewhere.
    pub lost_before: u64,
}

/// What a source hands the pipeline.
pub enum SourceEvent {
    /// A new segment starts with the next sample.
    Segment(Arc<Segment>),
    /// Samples, interleaved by channel (`n × channels` values). They enter the pipeline when
    /// the windowing stage takes them.
    Samples(Vec<f64>),
}

/// How fast a replay runs (`--speed`).
#[derive(Clone, Copy, Debug, PartialEq, clap::ValueEnum)]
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
}

impl Input {
    /// Parses `-`/`stdin`, `serial:<path>[,baud]`, or a path.
    pub fn parse(spec: &str) -> Result<Self> {
        if spec == "-" || spec == "stdin" {
            return Ok(Input::Stdin);
        }
        if let Some(rest) = spec.strip_prefix("serial:") {
            let (path, baud) = parse_serial(rest, "--input")?;
            return Ok(Input::Serial { path, baud });
        }
        // `udp:…`, `tcp:…` and the like: a scheme this build does not read, not a file name
        // (one letter before the colon may be a Windows drive).
        if let Some((scheme, _)) = spec.split_once(':') {
            if scheme.len() > 1
                && scheme.chars().all(|c| c.is_ascii_alphanumeric())
                && !Path::new(spec).exists()
            {
                return Err(Error::config(
                    "--input",
                    format!(
                        "`{scheme}:` is not an input this build reads; give a recording file or directory, `-` for standard input, or serial:<device>[,baud]"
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

/// Counts a source reports at the end.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct SourceStats {
    /// Samples delivered.
    pub samples: u64,
    /// Frame decoder counts (serial sources).
    pub frames: Option<FrameStats>,
    /// Why the source ended.
    pub ended: SourceEnd,
}

/// Why a source stopped delivering samples.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum SourceEnd {
    /// A replayed recording's last sample was delivered.
    EndOfRecording,
    /// Standard input ended.
    #[default]
    EndOfInput,
    /// The serial port reported end of input.
    PortClosed,
    /// The serial link failed (the device vanished, a read error): the stream stopped
    /// early, and the decisions so far were all written.
    LinkLost(String),
}

impl std::fmt::Display for SourceEnd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SourceEnd::EndOfRecording => f.write_str("end of recording"),
            SourceEnd::EndOfInput => f.write_str("end of input"),
            SourceEnd::PortClosed => f.write_str("end of input (port closed)"),
            SourceEnd::LinkLost(why) => write!(f, "link lost: {why}"),
        }
    }
}

impl serde::Serialize for SourceEnd {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// Samples per message from replay and stdin sources.
pub const CHUNK: usize = 25;

/// Takes the pending samples out of `buf` (leaving an empty buffer of the same capacity) as
/// one `Samples` event, or `None` when nothing is pending.
fn take_chunk(buf: &mut Vec<f64>) -> Option<SourceEvent> {
    if buf.is_empty() {
        return None;
    }
    let cap = buf.capacity();
    Some(SourceEvent::Samples(std::mem::replace(
        buf,
        Vec::with_capacity(cap),
    )))
}

/// Replays `data`'s trials back to back in dataset order (files by name; in a UCI file the
/// grasps in file order and the trials by row; in a CSV file in file order).
pub fn replay(
    data: &Dataset,
    speed: Speed,
    fs: f64,
    mut emit: impl FnMut(SourceEvent) -> Result<()>,
) -> Result<SourceStats> {
    let ch = data.channels;
    let start = Instant::now();
    let mut global = 0u64;
    for t in &data.trials {
        emit(SourceEvent::Segment(Arc::new(Segment {
            subject: t.subject.clone(),
            label: Some(t.label.clone()),
            trial: Some(t.trial),
            first_sample: global,
            lost_before: 0,
        })))?;
        let n = t.samples.nrows();
        let mut i = 0;
        while i < n {
            let m = CHUNK.min(n - i);
            let mut data = Vec::with_capacity(m * ch);
            for r in i..i + m {
                data.extend(t.samples.row(r).iter());
            }
            global += m as u64;
            i += m;
            if speed == Speed::Realtime {
                let due = start + Duration::from_secs_f64(global as f64 / fs);
                let now = Instant::now();
                if due > now {
                    std::thread::sleep(due - now);
                }
            }
            emit(SourceEvent::Samples(data))?;
        }
    }
    Ok(SourceStats {
        samples: global,
        frames: None,
        ended: SourceEnd::EndOfRecording,
    })
}

/// Reads the CSV recording format from `reader` (standard input), segmenting at every change
/// of label or trial, as the file loader does.
pub fn csv_stream<R: BufRead>(
    reader: R,
    channels: usize,
    fs: f64,
    default_subject: &str,
    mut emit: impl FnMut(SourceEvent) -> Result<()>,
) -> Result<SourceStats> {
    let name = Path::new("<stdin>");
    // Live samples: a burst of NaN is the device's, rejected window by window downstream.
    let mut rd = CsvRecordingReader::new(reader, name)?.allow_non_finite();
    if let Some(stated) = rd.fs() {
        if (stated - fs).abs() > 1e-9 {
            return Err(Error::format(
                name,
                "metadata",
                format!("sampled at {stated} Hz (`# fs_hz`), the model at {fs} Hz"),
            ));
        }
    }
    if rd.channel_names().len() != channels {
        return Err(Error::format(
            name,
            "header",
            format!(
                "{} channels, the model needs {channels}",
                rd.channel_names().len()
            ),
        ));
    }
    let subject = rd.subject().unwrap_or(default_subject).to_string();
    let mut global = 0u64;
    let mut key: Option<(String, Option<u64>)> = None;
    let mut buf: Vec<f64> = Vec::with_capacity(CHUNK * channels);
    while let Some(s) = rd.next_sample()? {
        let same = matches!(&key, Some((l, t)) if l == s.label && *t == s.trial);
        if !same {
            if let Some(ev) = take_chunk(&mut buf) {
                emit(ev)?;
            }
            key = Some((s.label.to_string(), s.trial));
            emit(SourceEvent::Segment(Arc::new(Segment {
                subject: subject.clone(),
                label: (!s.label.is_empty()).then(|| s.label.to_string()),
                trial: s.trial.map(|t| t as usize),
                first_sample: global,
                lost_before: 0,
            })))?;
        }
        buf.extend_from_slice(s.values);
        global += 1;
        if buf.len() == CHUNK * channels {
            if let Some(ev) = take_chunk(&mut buf) {
                emit(ev)?;
            }
        }
    }
    if let Some(ev) = take_chunk(&mut buf) {
        emit(ev)?;
    }
    Ok(SourceStats {
        samples: global,
        frames: None,
        ended: SourceEnd::EndOfInput,
    })
}

/// Reads frames from a serial port until it closes or fails. A gap in the frame counter
/// (frames lost) starts a new segment, so no window spans missing samples.
pub fn serial(
    path: &str,
    baud: u32,
    channels: usize,
    subject: &str,
    mut emit: impl FnMut(SourceEvent) -> Result<()>,
) -> Result<SourceStats> {
    let mut port = serialport::new(path, baud)
        .timeout(Duration::from_millis(50))
        .open()
        .map_err(|e| Error::source(format!("opening serial port {path}"), e))?;
    read_frames(&mut port, channels, subject, &mut emit)
}

/// The frame-reading loop of [`serial`], over any byte reader (tests use a pipe).
pub fn read_frames(
    port: &mut dyn Read,
    channels: usize,
    subject: &str,
    emit: &mut dyn FnMut(SourceEvent) -> Result<()>,
) -> Result<SourceStats> {
    let mut dec = FrameDecoder::new(channels);
    let mut bytes = vec![0u8; 4096];
    let mut buf: Vec<f64> = Vec::with_capacity(CHUNK * channels);
    let mut global = 0u64;
    let mut started = false;
    let mut events: Vec<SourceEvent> = Vec::new();
    let ended = loop {
        let n = match port.read(&mut bytes) {
            Ok(0) => break SourceEnd::PortClosed,
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {
                if let Some(ev) = take_chunk(&mut buf) {
                    emit(ev)?;
                }
                continue;
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => break SourceEnd::LinkLost(e.to_string()),
        };
        dec.push(&bytes[..n], |Decoded::Frame { gap, values }| {
            if !started || gap > 0 {
                events.extend(take_chunk(&mut buf));
                events.push(SourceEvent::Segment(Arc::new(Segment {
                    subject: subject.to_string(),
                    label: None,
                    trial: None,
                    first_sample: global,
                    lost_before: gap,
                })));
                started = true;
            }
            buf.extend_from_slice(values);
            global += 1;
            if buf.len() == CHUNK * channels {
                events.extend(take_chunk(&mut buf));
            }
        });
        // What this read completed goes out now, so a slow link adds no latency.
        events.extend(take_chunk(&mut buf));
        for ev in events.drain(..) {
            emit(ev)?;
        }
    };
    Ok(SourceStats {
        samples: global,
        frames: Some(dec.stats.clone()),
        ended,
    })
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
        assert!(e.contains("--input") && e.contains("`udp:`"), "{e}");
    }
}
