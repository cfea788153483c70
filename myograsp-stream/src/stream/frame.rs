//! The serial EMG frame format and a resynchronising decoder.
//!
//! ```text
//! 0xA5 0x5A | counter: u16 LE | channels: u8 (1..=32) | channels × f32 LE | checksum: u8
//! ```
//! The checksum is the XOR of every byte from the counter to the last value. The counter
//! increments by one per frame (one sample of every channel) and wraps at 65 536.

/// First sync byte.
pub const SYNC0: u8 = 0xA5;
/// Second sync byte.
pub const SYNC1: u8 = 0x5A;
/// Most channels a frame may carry.
pub const MAX_CHANNELS: usize = 32;

/// Encodes one frame.
pub fn encode(counter: u16, values: &[f32], out: &mut Vec<u8>) {
    out.push(SYNC0);
    out.push(SYNC1);
    let start = out.len();
    out.extend_from_slice(&counter.to_le_bytes());
    out.push(values.len() as u8);
    for v in values {
        out.extend_from_slice(&v.to_le_bytes());
    }
    let sum = out[start..].iter().fold(0u8, |a, b| a ^ b);
    out.push(sum);
}

/// Counts of what the decoder met.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct FrameStats {
    /// Frames decoded.
    pub frames: u64,
    /// Frames whose checksum failed (dropped, decoder resynchronised).
    pub bad_checksum: u64,
    /// Headers with a channel count out of range, or frames of another channel count.
    pub bad_channels: u64,
    /// Well-formed frames (their checksum right) carrying another channel count than
    /// expected: a device configured for other channels.
    pub other_width: u64,
    /// The channel count those frames carried (the latest).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub other_channels: Option<u8>,
    /// Bytes skipped while looking for a sync pattern.
    pub skipped_bytes: u64,
    /// Frames carrying a non-finite value (passed on; their windows are rejected).
    pub non_finite: u64,
}

/// What [`FrameDecoder::push`] hands back per decoded frame.
#[derive(Debug, PartialEq)]
pub enum Decoded<'a> {
    /// A good frame and its counter ([`super::sequence::Sequencer`] places it).
    Frame {
        /// The frame counter.
        counter: u16,
        /// One value per channel.
        values: &'a [f64],
    },
}

/// A byte-stream decoder: feed it whatever the port returns; it finds frames, checks them,
/// and survives garbage, cut frames and bad checksums.
#[derive(Debug)]
pub struct FrameDecoder {
    channels: usize,
    buf: Vec<u8>,
    values: Vec<f64>,
    /// Well-formed frames of another width since the last good frame.
    other_run: u64,
    /// Counts so far.
    pub stats: FrameStats,
}

impl FrameDecoder {
    /// A decoder for frames of `channels` channels.
    pub fn new(channels: usize) -> Self {
        FrameDecoder {
            channels,
            buf: Vec::with_capacity(4096),
            values: vec![0.0; channels],
            other_run: 0,
            stats: FrameStats::default(),
        }
    }

    /// Channels per frame.
    pub fn channels(&self) -> usize {
        self.channels
    }

    fn frame_len(n: usize) -> usize {
        2 + 2 + 1 + 4 * n + 1
    }

    /// Appends `bytes` and calls `on_frame` for every complete good frame, in order.
    pub fn push(&mut self, bytes: &[u8], mut on_frame: impl FnMut(Decoded<'_>)) {
        self.buf.extend_from_slice(bytes);
        let mut at = 0;
        loop {
            // Find the sync pattern.
            let Some(off) = self.buf[at..].windows(2).position(|w| w == [SYNC0, SYNC1]) else {
                // Keep a trailing SYNC0 that may start the next frame.
                let keep = usize::from(self.buf.last() == Some(&SYNC0) && self.buf.len() > at);
                self.stats.skipped_bytes += (self.buf.len() - at - keep) as u64;
                at = self.buf.len() - keep;
                break;
            };
            self.stats.skipped_bytes += off as u64;
            at += off;
            if self.buf.len() - at < 5 {
                break; // header incomplete
            }
            let n = self.buf[at + 4] as usize;
            if n == 0 || n > MAX_CHANNELS {
                self.stats.bad_channels += 1;
                at += 2; // not a frame: look for the next sync
                continue;
            }
            if n != self.channels {
                // A frame of another width, if its checksum holds: the device sends other
                // channels than expected. Wait for the whole of it before judging.
                let len = Self::frame_len(n);
                if self.buf.len() - at < len {
                    break;
                }
                let frame = &self.buf[at..at + len];
                if frame[2..len - 1].iter().fold(0u8, |a, b| a ^ b) == frame[len - 1] {
                    self.stats.other_width += 1;
                    self.stats.other_channels = Some(n as u8);
                    self.other_run += 1;
                    at += len;
                } else {
                    self.stats.bad_channels += 1;
                    at += 2;
                }
                continue;
            }
            let len = Self::frame_len(n);
            if self.buf.len() - at < len {
                break; // frame incomplete
            }
            let frame = &self.buf[at..at + len];
            let sum = frame[2..len - 1].iter().fold(0u8, |a, b| a ^ b);
            if sum != frame[len - 1] {
                self.stats.bad_checksum += 1;
                at += 2; // a cut or corrupt frame: resynchronise after its sync bytes
                continue;
            }
            let counter = u16::from_le_bytes([frame[2], frame[3]]);
            let mut finite = true;
            for (c, v) in self.values.iter_mut().enumerate() {
                let b = &frame[5 + 4 * c..9 + 4 * c];
                let x = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
                finite &= x.is_finite();
                *v = x as f64;
            }
            self.other_run = 0;
            at += len;
            if !finite {
                // Passed on: the window it falls in is rejected downstream, and dropping it
                // would shift every later window by a sample.
                self.stats.non_finite += 1;
            }
            self.stats.frames += 1;
            on_frame(Decoded::Frame {
                counter,
                values: &self.values,
            });
        }
        self.buf.drain(..at);
    }

    /// Well-formed frames of another channel count met since the last good frame, and that
    /// count: a source that sends only these is configured for other channels.
    pub fn other_width_run(&self) -> Option<(u64, u8)> {
        let n = self.stats.other_channels?;
        (self.other_run > 0).then_some((self.other_run, n))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn collect(d: &mut FrameDecoder, bytes: &[u8]) -> Vec<(u16, Vec<f64>)> {
        let mut out = Vec::new();
        d.push(bytes, |Decoded::Frame { counter, values }| {
            out.push((counter, values.to_vec()))
        });
        out
    }

    #[test]
    fn round_trip_split_anywhere() {
        let mut bytes = Vec::new();
        for i in 0..5u16 {
            encode(i, &[i as f32, -(i as f32)], &mut bytes);
        }
        for split in 0..bytes.len() {
            let mut d = FrameDecoder::new(2);
            let mut got = collect(&mut d, &bytes[..split]);
            got.extend(collect(&mut d, &bytes[split..]));
            assert_eq!(got.len(), 5, "split {split}");
            assert_eq!(got[3].1, vec![3.0, -3.0]);
            assert_eq!(d.stats.skipped_bytes, 0);
        }
    }

    #[test]
    fn garbage_cut_frames_and_bad_checksums_are_counted() {
        let mut bytes = vec![1, 2, 3, SYNC0];
        encode(0, &[1.0, 2.0], &mut bytes);
        let mut cut = Vec::new();
        encode(1, &[3.0, 4.0], &mut cut);
        bytes.extend_from_slice(&cut[..7]); // cut mid-frame
        encode(2, &[5.0, 6.0], &mut bytes);
        let mut bad = Vec::new();
        encode(3, &[7.0, 8.0], &mut bad);
        let last = bad.len() - 1;
        bad[last] ^= 0xFF;
        bytes.extend_from_slice(&bad);
        encode(4, &[9.0, 10.0], &mut bytes);
        let mut d = FrameDecoder::new(2);
        let got = collect(&mut d, &bytes);
        let values: Vec<f64> = got.iter().map(|g| g.1[0]).collect();
        assert_eq!(values, vec![1.0, 5.0, 9.0]);
        let counters: Vec<u16> = got.iter().map(|g| g.0).collect();
        assert_eq!(counters, [0, 2, 4], "frames 1 and 3 dropped");
        assert!(d.stats.bad_checksum >= 1, "{:?}", d.stats);
    }

    #[test]
    fn frames_of_another_width_are_counted_as_such() {
        let mut bytes = Vec::new();
        for i in 0..5u16 {
            encode(i, &[1.0, 2.0, 3.0], &mut bytes);
        }
        let mut d = FrameDecoder::new(2);
        assert!(collect(&mut d, &bytes).is_empty());
        assert_eq!(d.other_width_run(), Some((5, 3)));
        assert_eq!(d.stats.other_width, 5);
        let mut good = Vec::new();
        encode(5, &[1.0, 2.0], &mut good);
        assert_eq!(collect(&mut d, &good).len(), 1);
        assert_eq!(d.other_width_run(), None, "a good frame ends the run");
    }
}
