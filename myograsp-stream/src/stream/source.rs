//! Sample sources: replay of a recording (real-time or as fast as possible), CSV on stdin;
//! the live devices' reading loop is [`super::live`]'s. Live sources are
//! watched ([`Watch`]): a stop request (a signal) or a silence longer than the limit ends
//! them with the reason, as a lost link does, so the stream can put the hand in its safe
//! state.

use std::io::{BufRead, Read};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::error::{Error, Result};
use crate::io::{CsvRecordingReader, Dataset};

use super::cyton::PacketStats;
use super::frame::FrameStats;
use super::sequence::SequenceStats;

pub use super::input::{parse_serial, Input, Speed};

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
    /// The next this many samples are interpolated across a short gap (frames lost), not
    /// measured: the windows that hold them are flagged.
    Bridged(u64),
}

/// A request to stop, shared between a signal handler (or any other thread) and the
/// sources: 0 while running, else the number of the signal that asked.
#[derive(Clone, Debug, Default)]
pub struct StopFlag(Arc<AtomicUsize>);

impl StopFlag {
    /// A flag that is not raised.
    pub fn new() -> Self {
        StopFlag::default()
    }

    /// The shared cell (for `signal_hook::flag::register_usize`).
    pub fn cell(&self) -> Arc<AtomicUsize> {
        self.0.clone()
    }

    /// Asks every source watching this flag to stop; `signal` says who asked (non-zero).
    pub fn raise(&self, signal: usize) {
        self.0.store(signal.max(1), Ordering::SeqCst);
    }

    /// The signal that asked to stop, if one did.
    pub fn raised(&self) -> Option<usize> {
        match self.0.load(Ordering::SeqCst) {
            0 => None,
            s => Some(s),
        }
    }
}

/// How a live source is watched: stop requests, and the longest silence allowed once
/// samples have started to arrive (`[stream] source_timeout_ms`).
#[derive(Clone, Debug, Default)]
pub struct Watch {
    /// Any of these raised stops the source (a signal handler's, the pipeline's own).
    pub stop: Vec<StopFlag>,
    /// No sample for this long ends the source as stalled (`None`: wait forever).
    pub silence: Option<Duration>,
}

/// The value a pipeline raises its own [`StopFlag`] with when it stops for a reason found
/// downstream (a failed stage, a lost hand link), so a source waiting for bytes ends too.
pub const PIPELINE_STOP: usize = usize::MAX;

impl Watch {
    /// Why the source must end now, if it must: a stop request, or silence since
    /// `last_sample` (the silence only counts once a sample has arrived).
    pub fn check(&self, last_sample: Option<Instant>) -> Option<SourceEnd> {
        if let Some(sig) = self.stop.iter().find_map(StopFlag::raised) {
            return Some(SourceEnd::Interrupted(sig));
        }
        let (limit, last) = (self.silence?, last_sample?);
        let quiet = last.elapsed();
        (quiet > limit).then_some(SourceEnd::Stalled {
            ms: quiet.as_millis() as u64,
        })
    }
}

/// The name of a signal number, or of the pipeline's own stop.
pub fn signal_name(sig: usize) -> String {
    match sig {
        PIPELINE_STOP => "the stream stopping".into(),
        n => crate::error::signal_name(n),
    }
}

/// How live frames are sequenced: gaps of at most `bridge_limit` frames are interpolated.
#[derive(Clone, Copy, Debug)]
pub struct LiveOptions {
    /// Longest gap bridged, in frames (`[stream] bridge_gap_samples`).
    pub bridge_limit: u64,
    /// Well-formed frames of another channel count, with no good frame between them, that
    /// end the source with an error naming both counts.
    pub other_width_limit: u64,
}

impl Default for LiveOptions {
    fn default() -> Self {
        LiveOptions {
            bridge_limit: 8,
            other_width_limit: 16,
        }
    }
}

/// Counts a source reports at the end.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct SourceStats {
    /// Samples delivered (bridged ones included).
    pub samples: u64,
    /// Frame decoder counts (serial sources).
    pub frames: Option<FrameStats>,
    /// Packet counts (an OpenBCI board).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub packets: Option<PacketStats>,
    /// Where the frame counters placed the frames: gaps bridged and not, duplicates, late
    /// frames (serial sources).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sequence: Option<SequenceStats>,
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
    /// No sample arrived for longer than the source timeout: the device stalled.
    Stalled {
        /// Milliseconds without a sample when it was noticed.
        ms: u64,
    },
    /// The reader stopped taking samples because it had all it needed (a recording whose
    /// schedule is over).
    Taken,
    /// A stop was asked for: the signal's number ([`PIPELINE_STOP`] when the stream
    /// stopped it for a reason found downstream).
    Interrupted(usize),
}

impl SourceEnd {
    /// Whether this end is a fault of the source (a serial device closed, lost or
    /// stalled: an amplifier has no end of its own), not its input running out or a stop
    /// that was asked for.
    pub fn is_fault(&self) -> bool {
        matches!(
            self,
            SourceEnd::PortClosed | SourceEnd::LinkLost(_) | SourceEnd::Stalled { .. }
        )
    }
}

impl std::fmt::Display for SourceEnd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SourceEnd::EndOfRecording => f.write_str("end of recording"),
            SourceEnd::EndOfInput => f.write_str("end of input"),
            SourceEnd::PortClosed => f.write_str("link lost: the serial port closed"),
            SourceEnd::LinkLost(why) => write!(f, "link lost: {why}"),
            SourceEnd::Stalled { ms } => write!(f, "source stalled: no sample for {ms} ms"),
            SourceEnd::Taken => f.write_str("the reader had all it needed"),
            SourceEnd::Interrupted(sig) => write!(f, "stopped by {}", signal_name(*sig)),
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
pub(super) fn take_chunk(buf: &mut Vec<f64>) -> Option<SourceEvent> {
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
/// A stop request ends the replay between two chunks.
pub fn replay(
    data: &Dataset,
    speed: Speed,
    fs: f64,
    watch: &Watch,
    mut emit: impl FnMut(SourceEvent) -> Result<()>,
) -> Result<SourceStats> {
    let ch = data.channels;
    let start = Instant::now();
    let mut global = 0u64;
    let stopped = |global| {
        watch.check(None).map(|ended| SourceStats {
            samples: global,
            ended,
            ..SourceStats::default()
        })
    };
    for t in &data.trials {
        emit(SourceEvent::Segment(Arc::new(Segment {
            subject: t.subject.clone(),
            label: (!t.label.is_empty()).then(|| t.label.clone()),
            trial: Some(t.trial),
            first_sample: global,
            lost_before: 0,
        })))?;
        let n = t.samples.nrows();
        let mut i = 0;
        while i < n {
            if let Some(stats) = stopped(global) {
                return Ok(stats);
            }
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
        ended: SourceEnd::EndOfRecording,
        ..SourceStats::default()
    })
}

/// Reads the CSV recording format from standard input under `watch` (see [`csv_stream`]).
/// The reading runs on a thread of its own, so a stop request or a silent writer is
/// noticed while a read would block; that thread is left blocked in its read when the
/// stream ends before standard input does.
pub fn stdin_stream(
    channels: usize,
    fs: f64,
    default_subject: &str,
    watch: &Watch,
    emit: impl FnMut(SourceEvent) -> Result<()>,
) -> Result<SourceStats> {
    let reader = WatchedReader::spawn(std::io::stdin(), watch.clone())?;
    let ended = reader.ended.clone();
    let result = csv_stream(
        std::io::BufReader::with_capacity(1 << 16, reader),
        channels,
        fs,
        default_subject,
        emit,
    );
    let watched = ended.lock().map(|mut e| e.take()).unwrap_or(None);
    match (result, watched) {
        // The watch ended the input: that is why the source ended, whatever the reader
        // made of the cut.
        (Ok(mut stats), Some(end)) => {
            stats.ended = end;
            Ok(stats)
        }
        (Err(Error::Stopped), _) => Err(Error::Stopped),
        (Err(_), Some(end)) => Ok(SourceStats {
            samples: 0,
            ended: end,
            ..SourceStats::default()
        }),
        (r, None) => r,
    }
}

/// A byte reader fed by a thread reading `inner`, whose reads give up with an error when
/// the watch trips (the reason kept in `ended`).
struct WatchedReader {
    rx: crossbeam_channel::Receiver<std::io::Result<Vec<u8>>>,
    pending: Vec<u8>,
    at: usize,
    watch: Watch,
    last: Option<Instant>,
    ended: Arc<std::sync::Mutex<Option<SourceEnd>>>,
}

impl WatchedReader {
    fn spawn(mut inner: impl Read + Send + 'static, watch: Watch) -> Result<Self> {
        let (tx, rx) = crossbeam_channel::bounded(16);
        std::thread::Builder::new()
            .name("stdin-reader".into())
            .spawn(move || loop {
                let mut buf = vec![0u8; 1 << 16];
                match inner.read(&mut buf) {
                    Ok(n) => {
                        buf.truncate(n);
                        if tx.send(Ok(buf)).is_err() || n == 0 {
                            return;
                        }
                    }
                    Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                    Err(e) => {
                        let _ = tx.send(Err(e));
                        return;
                    }
                }
            })
            .map_err(|e| Error::io("stdin reader thread", e))?;
        Ok(WatchedReader {
            rx,
            pending: Vec::new(),
            at: 0,
            watch,
            last: None,
            ended: Arc::default(),
        })
    }
}

impl Read for WatchedReader {
    fn read(&mut self, out: &mut [u8]) -> std::io::Result<usize> {
        while self.at == self.pending.len() {
            if let Some(end) = self.watch.check(self.last) {
                let why = end.to_string();
                if let Ok(mut e) = self.ended.lock() {
                    *e = Some(end);
                }
                return Err(std::io::Error::other(why));
            }
            match self.rx.recv_timeout(POLL) {
                Ok(Ok(b)) if b.is_empty() => return Ok(0),
                Ok(Ok(b)) => {
                    self.pending = b;
                    self.at = 0;
                    self.last = Some(Instant::now());
                }
                Ok(Err(e)) => return Err(e),
                Err(crossbeam_channel::RecvTimeoutError::Timeout) => {}
                Err(crossbeam_channel::RecvTimeoutError::Disconnected) => return Ok(0),
            }
        }
        let n = out.len().min(self.pending.len() - self.at);
        out[..n].copy_from_slice(&self.pending[self.at..self.at + n]);
        self.at += n;
        Ok(n)
    }
}

/// How often a live source looks at its watch while no bytes arrive.
pub const POLL: Duration = Duration::from_millis(20);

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
        ended: SourceEnd::EndOfInput,
        ..SourceStats::default()
    })
}
