//! The Cyton's 33-byte packets: their 24-bit values, and a reader that survives garbage and
//! cut packets and pairs a Daisy's halves.

use super::{Board, CytonInput, PacketStats, FOOTER_FIRST, FOOTER_LAST, PACKET_LEN, START};
use crate::stream::live::SampleDecoder;
use crate::stream::sequence::CounterSpace;

/// A 24-bit big-endian two's-complement value.
pub fn int24(b: [u8; 3]) -> i32 {
    // The top byte into the top of an i32, then an arithmetic shift back: sign-extended.
    i32::from_be_bytes([b[0], b[1], b[2], 0]) >> 8
}

/// Writes one packet: `counts` (each within 24 bits, else clamped) for 8 channels, zero aux
/// bytes, the standard footer. The emulator and the tests build streams with it.
pub fn encode_packet(sample: u8, counts: &[i32; 8], out: &mut Vec<u8>) {
    out.push(START);
    out.push(sample);
    for &c in counts {
        let c = c.clamp(-(1 << 23), (1 << 23) - 1);
        out.extend_from_slice(&c.to_be_bytes()[1..]);
    }
    out.extend_from_slice(&[0; 6]);
    out.push(FOOTER_FIRST);
}

/// The Cyton's packets as samples: 8 (or, with a Daisy, 16 paired) channels scaled to µV,
/// of which the chosen ones are handed on, counted by sample number (Cyton) or pair
/// number (Daisy).
#[derive(Debug)]
pub struct CytonSamples {
    board: Board,
    scale: f64,
    keep: Vec<usize>,
    buf: Vec<u8>,
    /// A Daisy half waiting for its board half: its sample number and counts.
    daisy_half: Option<(u8, [i32; 8])>,
    /// The kept channels' values of the latest sample, µV.
    kept: Vec<f64>,
    /// Counts so far.
    pub stats: PacketStats,
}

impl CytonSamples {
    /// Samples of `input`'s board, channels and gain.
    pub fn new(input: &CytonInput) -> Self {
        CytonSamples {
            board: input.board,
            scale: input.scale(),
            keep: input.channels.clone(),
            buf: Vec::with_capacity(4096),
            daisy_half: None,
            kept: vec![0.0; input.channels.len()],
            stats: PacketStats::default(),
        }
    }

    /// Hands on the sample `counts` (all of the board's channels) under `counter`.
    fn emit(&mut self, counter: u32, counts: &[i32], on: &mut dyn FnMut(u32, &[f64])) {
        for (k, &c) in self.kept.iter_mut().zip(&self.keep) {
            *k = f64::from(counts[c]) * self.scale;
        }
        on(counter, &self.kept);
    }
}

impl SampleDecoder for CytonSamples {
    fn channels(&self) -> usize {
        self.keep.len()
    }

    fn counters(&self) -> CounterSpace {
        match self.board {
            Board::Cyton => CounterSpace::in_order(256),
            Board::CytonDaisy => CounterSpace::in_order(128),
        }
    }

    fn push(&mut self, bytes: &[u8], on: &mut dyn FnMut(u32, &[f64])) {
        self.buf.extend_from_slice(bytes);
        let mut at = 0;
        while at < self.buf.len() {
            if self.buf[at] != START {
                at += 1;
                self.stats.skipped_bytes += 1;
                continue;
            }
            if self.buf.len() - at < PACKET_LEN {
                break;
            }
            let p: [u8; PACKET_LEN] = match self.buf[at..at + PACKET_LEN].try_into() {
                Ok(p) => p,
                Err(_) => break,
            };
            if !(FOOTER_FIRST..=FOOTER_LAST).contains(&p[PACKET_LEN - 1]) {
                // Not a packet here: the start byte was data, or the packet was cut.
                self.stats.bad_footer += 1;
                self.stats.skipped_bytes += 1;
                at += 1;
                continue;
            }
            at += PACKET_LEN;
            self.stats.packets += 1;
            let sample = p[1];
            let mut counts = [0i32; 8];
            for (c, v) in counts.iter_mut().enumerate() {
                *v = int24([p[2 + 3 * c], p[3 + 3 * c], p[4 + 3 * c]]);
            }
            match self.board {
                Board::Cyton => self.emit(u32::from(sample), &counts, on),
                Board::CytonDaisy if sample.is_multiple_of(2) => {
                    if self.daisy_half.replace((sample, counts)).is_some() {
                        self.stats.unpaired += 1;
                    }
                }
                Board::CytonDaisy => match self.daisy_half.take() {
                    Some((even, daisy)) if even.wrapping_add(1) == sample => {
                        let mut both = [0i32; 16];
                        both[..8].copy_from_slice(&counts);
                        both[8..].copy_from_slice(&daisy);
                        self.emit(u32::from(even / 2), &both, on);
                    }
                    Some(_) => self.stats.unpaired += 2,
                    None => self.stats.unpaired += 1,
                },
            }
        }
        self.buf.drain(..at);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stream::cyton::uv_per_count;

    fn input(spec: &str) -> CytonInput {
        CytonInput::parse(spec).unwrap().unwrap()
    }

    fn collect(d: &mut CytonSamples, bytes: &[u8]) -> Vec<(u32, Vec<f64>)> {
        let mut out = Vec::new();
        d.push(bytes, &mut |c, v| out.push((c, v.to_vec())));
        out
    }

    #[test]
    fn counts_are_24_bit_twos_complement_scaled_by_the_gain() {
        assert_eq!(int24([0x7F, 0xFF, 0xFF]), 8_388_607);
        assert_eq!(int24([0x80, 0x00, 0x00]), -8_388_608);
        assert_eq!(int24([0xFF, 0xFF, 0xFF]), -1);
        assert_eq!(int24([0x00, 0x01, 0x00]), 256);
        // Full scale is ±Vref / gain.
        assert!((8_388_607.0 * uv_per_count(24) - 187_500.0).abs() < 1e-6);
        assert!((uv_per_count(1) - 4.5e6 / 8_388_607.0).abs() < 1e-12);
        let mut p = Vec::new();
        encode_packet(7, &[1, -1, 1 << 23, -(1 << 24), 0, 2, 3, 4], &mut p);
        assert_eq!(p.len(), PACKET_LEN);
        let mut d = CytonSamples::new(&input("cyton:x,gain=1"));
        let got = collect(&mut d, &p);
        let counts: Vec<i64> = got[0]
            .1
            .iter()
            .map(|v| (v / uv_per_count(1)).round() as i64)
            .collect();
        assert_eq!(
            counts,
            [1, -1, 8_388_607, -8_388_608, 0, 2, 3, 4],
            "clamped"
        );
        assert_eq!(got[0].0, 7);
    }

    #[test]
    fn garbage_and_cut_packets_are_skipped_split_anywhere() {
        let mut bytes = vec![0x01, START, 0x02];
        for s in 0..4u8 {
            if s == 2 {
                let mut cut = Vec::new();
                encode_packet(s, &[9; 8], &mut cut);
                bytes.extend_from_slice(&cut[..20]);
                continue;
            }
            encode_packet(s, &[i32::from(s) * 100; 8], &mut bytes);
        }
        for split in 0..bytes.len() {
            let mut d = CytonSamples::new(&input("cyton:x,channels=2"));
            let mut got = collect(&mut d, &bytes[..split]);
            got.extend(collect(&mut d, &bytes[split..]));
            let counters: Vec<u32> = got.iter().map(|g| g.0).collect();
            assert_eq!(counters, [0, 1, 3], "split {split}");
            assert!((got[2].1[0] - 300.0 * uv_per_count(24)).abs() < 1e-12);
            assert_eq!(d.stats.packets, 3);
        }
    }

    #[test]
    fn daisy_pairs_an_even_packet_with_the_odd_one_after_it() {
        let mut bytes = Vec::new();
        // Pairs (0,1) and (2,3); then 4 whose board half is lost; then (6,7); then a lone 9.
        for s in [0u8, 1, 2, 3, 4, 6, 7, 9] {
            let base = if s % 2 == 0 { 900 } else { 100 };
            encode_packet(s, &[base + i32::from(s); 8], &mut bytes);
        }
        let mut d = CytonSamples::new(&input("cyton-daisy:x,gain=1,channels=1+9"));
        let got = collect(&mut d, &bytes);
        let counters: Vec<u32> = got.iter().map(|g| g.0).collect();
        assert_eq!(counters, [0, 1, 3]);
        let counts: Vec<Vec<i64>> = got
            .iter()
            .map(|g| {
                g.1.iter()
                    .map(|v| (v / uv_per_count(1)).round() as i64)
                    .collect()
            })
            .collect();
        assert_eq!(counts, [vec![101, 900], vec![103, 902], vec![107, 906]]);
        assert_eq!(d.stats.unpaired, 2, "4 without 5, 9 without 8");
    }
}
