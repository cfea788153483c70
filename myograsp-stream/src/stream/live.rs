//! The reading loop of a live device (a serial amplifier speaking [`super::frame`]'s
//! format, an OpenBCI board): bytes from a port through a [`SampleDecoder`], placed by
//! their counters, out as segments and samples, until the port closes or fails, the
//! source falls silent, or a stop is asked for.

use std::io::Read;
use std::sync::Arc;
use std::time::Instant;

use crate::error::{Error, Result};

use super::frame::{Decoded, FrameDecoder};
use super::sequence::{interpolate, CounterSpace, Placement, Sequencer};
use super::source::{
    take_chunk, LiveOptions, Segment, SourceEnd, SourceEvent, SourceStats, Watch, CHUNK, POLL,
};

/// A live device's byte stream read as samples: bytes in, each sample's counter and its
/// values (one per channel, in the source's units) out. myograsp's frame format and the
/// OpenBCI Cyton's packets are two.
pub trait SampleDecoder {
    /// Values per sample.
    fn channels(&self) -> usize;
    /// The range of the counters it hands out.
    fn counters(&self) -> CounterSpace;
    /// Takes what the port returned and calls `on_sample` for every sample it completes,
    /// in order.
    fn push(&mut self, bytes: &[u8], on_sample: &mut dyn FnMut(u32, &[f64]));
    /// An error that must end the source now (a device sending other channels than
    /// expected), if one was met.
    fn check(&self) -> Result<()> {
        Ok(())
    }
}

/// The frame format of [`super::frame`] as a [`SampleDecoder`]: frames of another channel
/// count, `limit` of them with no good frame between, end the source.
pub struct FrameSamples {
    /// The frame decoder (its counts are the source's).
    pub decoder: FrameDecoder,
    limit: u64,
}

impl FrameSamples {
    /// Frames of `channels` channels; `live` gives the other-width limit.
    pub fn new(channels: usize, live: &LiveOptions) -> Self {
        FrameSamples {
            decoder: FrameDecoder::new(channels),
            limit: live.other_width_limit,
        }
    }
}

impl SampleDecoder for FrameSamples {
    fn channels(&self) -> usize {
        self.decoder.channels()
    }

    fn counters(&self) -> CounterSpace {
        CounterSpace::FRAME
    }

    fn push(&mut self, bytes: &[u8], on_sample: &mut dyn FnMut(u32, &[f64])) {
        self.decoder
            .push(bytes, |Decoded::Frame { counter, values }| {
                on_sample(u32::from(counter), values)
            });
    }

    fn check(&self) -> Result<()> {
        match self.decoder.other_width_run() {
            Some((run, other)) if run >= self.limit => Err(Error::data(
                "serial input",
                format!(
                    "the device sends frames of {other} channels; {} are expected (the model's, or the protocol's `channels`)",
                    self.decoder.channels()
                ),
            )),
            _ => Ok(()),
        }
    }
}

/// Reads frames from a serial port until it closes, fails, stalls or is stopped (see
/// [`read_live`]).
pub fn serial(
    path: &str,
    baud: u32,
    channels: usize,
    subject: &str,
    live: &LiveOptions,
    watch: &Watch,
    mut emit: impl FnMut(SourceEvent) -> Result<()>,
) -> Result<SourceStats> {
    let mut port = serialport::new(path, baud)
        .timeout(POLL)
        .open()
        .map_err(|e| Error::source(format!("opening serial port {path}"), e))?;
    let mut frames = FrameSamples::new(channels, live);
    let read = read_live(&mut port, &mut frames, subject, live, watch, &mut emit)?;
    Ok(SourceStats {
        frames: Some(frames.decoder.stats.clone()),
        ..read
    })
}

/// The reading loop of a live device, over any byte reader whose reads time out now and
/// then (a serial port; tests use a pty). `decoder` turns bytes into samples, and their
/// counters place every sample ([`Sequencer`]): a short gap is bridged by interpolation
/// (announced with [`SourceEvent::Bridged`]), a longer one starts a new segment, a
/// repeated or late sample is dropped. Ends when the reader closes or fails, the watch
/// trips, or the receiver has all it needs; an error the decoder reports ends it with
/// that error.
pub fn read_live(
    port: &mut dyn Read,
    decoder: &mut dyn SampleDecoder,
    subject: &str,
    live: &LiveOptions,
    watch: &Watch,
    emit: &mut dyn FnMut(SourceEvent) -> Result<()>,
) -> Result<SourceStats> {
    let channels = decoder.channels();
    let mut seq = Sequencer::new(decoder.counters(), live.bridge_limit);
    let mut bytes = vec![0u8; 4096];
    let mut buf: Vec<f64> = Vec::with_capacity(CHUNK * channels);
    let mut previous = vec![0.0f64; channels];
    let mut global = 0u64;
    let mut started = false;
    let mut last_sample: Option<Instant> = None;
    let mut events: Vec<SourceEvent> = Vec::new();
    let ended = loop {
        if let Some(end) = watch.check(last_sample) {
            break end;
        }
        let n = match port.read(&mut bytes) {
            Ok(0) => break SourceEnd::PortClosed,
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => continue,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => break SourceEnd::LinkLost(e.to_string()),
        };
        let before = global;
        decoder.push(&bytes[..n], &mut |counter, values| {
            let placement = seq.place(counter);
            let new_segment = match placement {
                Placement::Duplicate | Placement::Late => return,
                Placement::Next | Placement::Bridge { .. } => !started,
                Placement::Gap { .. } | Placement::Restart => true,
            };
            if new_segment {
                events.extend(take_chunk(&mut buf));
                events.push(SourceEvent::Segment(Arc::new(Segment {
                    subject: subject.to_string(),
                    label: None,
                    trial: None,
                    first_sample: global,
                    lost_before: match placement {
                        Placement::Gap { missing } if started => missing,
                        _ => 0,
                    },
                })));
                started = true;
            } else if let Placement::Bridge { missing } = placement {
                events.extend(take_chunk(&mut buf));
                events.push(SourceEvent::Bridged(missing));
                interpolate(&previous, values, missing, &mut buf);
                global += missing;
                events.extend(take_chunk(&mut buf));
            }
            previous.copy_from_slice(values);
            buf.extend_from_slice(values);
            global += 1;
            if buf.len() >= CHUNK * channels {
                events.extend(take_chunk(&mut buf));
            }
        });
        if global > before {
            last_sample = Some(Instant::now());
        }
        decoder.check()?;
        // What this read completed goes out now, so a slow link adds no latency.
        events.extend(take_chunk(&mut buf));
        // The reader may have all it needs (a recording's schedule is over): the counts so
        // far are still its to report.
        match events.drain(..).try_for_each(&mut *emit) {
            Ok(()) => {}
            Err(Error::Stopped) => break SourceEnd::Taken,
            Err(e) => return Err(e),
        }
    };
    Ok(SourceStats {
        samples: global,
        sequence: Some(seq.stats.clone()),
        ended,
        ..SourceStats::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stream::cyton::packets::{encode_packet, CytonSamples};
    use crate::stream::cyton::CytonInput;

    /// A Cyton's packets with sample numbers 250..=255, 0..=3, (4, 5 lost) 6..=9, (10..=29
    /// lost) 30..=40, read to the end of the bytes.
    #[test]
    fn a_cytons_sample_numbers_bridge_short_gaps_and_split_long_ones() {
        let numbers: Vec<u8> = (250..=255)
            .chain(0..=3)
            .chain(6..=9)
            .chain(30..=40)
            .collect();
        let mut bytes = Vec::new();
        for &n in &numbers {
            encode_packet(n, &[i32::from(n); 8], &mut bytes);
        }
        let input = CytonInput::parse("cyton:x,gain=1,channels=1")
            .unwrap()
            .unwrap();
        let mut samples = CytonSamples::new(&input);
        let mut events = Vec::new();
        let stats = read_live(
            &mut std::io::Cursor::new(bytes),
            &mut samples,
            "w01",
            &LiveOptions {
                bridge_limit: 8,
                ..LiveOptions::default()
            },
            &Watch::default(),
            &mut |ev| {
                events.push(ev);
                Ok(())
            },
        )
        .unwrap();
        assert_eq!(stats.ended, SourceEnd::PortClosed);
        let q = stats.sequence.unwrap();
        assert_eq!((q.bridged, q.bridges, q.lost, q.gaps), (2, 1, 20, 1));
        let mut segments = Vec::new();
        let mut values = Vec::new();
        for ev in events {
            match ev {
                SourceEvent::Segment(s) => segments.push((s.first_sample, s.lost_before)),
                SourceEvent::Samples(v) => values.extend(v),
                SourceEvent::Bridged(n) => assert_eq!(n, 2),
            }
        }
        // Two segments: the first holds 250..=9 with 4 and 5 interpolated (14 + 2 samples).
        assert_eq!(segments, [(0, 0), (16, 20)]);
        let counts: Vec<i64> = values
            .iter()
            .map(|v| (v / input.scale()).round() as i64)
            .collect();
        assert_eq!(
            &counts[8..14],
            [2, 3, 4, 5, 6, 7],
            "4 and 5 bridged linearly"
        );
        assert_eq!(counts.len(), 16 + 11);
        assert_eq!(stats.samples, 27);
    }
}
