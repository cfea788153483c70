//! Frame ordering of a live source: where each frame's counter puts it. A frame is next in
//! order, follows a short gap that is bridged (the missing samples interpolated, the windows
//! that hold them flagged), follows a long gap (a new segment), repeats the last frame (a
//! retransmission), arrives late (after its slot was bridged), or shows that the device
//! restarted its counter. A repeated or swapped frame is never read as a wrap of the
//! counter, i.e. as 65 535 lost frames.
//!
//! Counters differ by device ([`CounterSpace`]): myograsp's frame format counts to 65 536
//! and its links may repeat or reorder frames; an OpenBCI Cyton counts samples to 256 over
//! a serial line that does neither, so there every counter ahead is a gap.

use serde::Serialize;

/// How far behind the expected counter a frame may be and still count as late (reordered)
/// rather than as a device that restarted its counter.
pub const LATE_HORIZON: u32 = 64;

/// A device's frame counter: it wraps at `modulus`, and a counter up to `behind` steps
/// behind the expected one is a repeat, a late frame or a restart; any other is ahead.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CounterSpace {
    /// The counter wraps to 0 at this value (at least 2).
    pub modulus: u32,
    /// How far behind the expected counter a frame is still read as behind (1: only a
    /// repeat of the last frame), at most half the modulus.
    pub behind: u32,
}

impl CounterSpace {
    /// myograsp's frame format: 16 bits, half of them behind (repeats and reordering).
    pub const FRAME: CounterSpace = CounterSpace {
        modulus: 1 << 16,
        behind: 1 << 15,
    };

    /// A serial line that neither repeats nor reorders, counting to `modulus`: only the
    /// last counter again is behind, every other one is a gap ahead.
    pub const fn in_order(modulus: u32) -> CounterSpace {
        CounterSpace { modulus, behind: 1 }
    }
}

/// Where a frame goes, from its counter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Placement {
    /// The next frame.
    Next,
    /// `missing` frames were lost before it, at most the bridging limit: interpolate them.
    Bridge {
        /// Frames missing.
        missing: u64,
    },
    /// More frames were lost before it than may be bridged: a new segment starts.
    Gap {
        /// Frames missing.
        missing: u64,
    },
    /// The same counter as the frame before (a retransmission): dropped.
    Duplicate,
    /// Behind the expected counter by at most [`LATE_HORIZON`]: its slot was already
    /// bridged or filled; dropped.
    Late,
    /// Far behind: the device restarted its counter. A new segment starts; how much was
    /// lost is unknown.
    Restart,
}

/// What the sequencer met over a stream.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct SequenceStats {
    /// Samples interpolated across short gaps.
    pub bridged: u64,
    /// Short gaps bridged.
    pub bridges: u64,
    /// Frames lost in gaps too long to bridge.
    pub lost: u64,
    /// Gaps too long to bridge (each starts a new segment).
    pub gaps: u64,
    /// Repeated frames dropped.
    pub duplicates: u64,
    /// Late (reordered) frames dropped.
    pub late: u64,
    /// Times the device restarted its counter.
    pub restarts: u64,
}

/// Places frames by their counters (see the module documentation).
#[derive(Clone, Debug)]
pub struct Sequencer {
    /// The counter of the last frame taken.
    last: Option<u32>,
    /// The counter's range.
    space: CounterSpace,
    /// Longest gap bridged, in frames (0: every gap starts a new segment).
    bridge_limit: u64,
    /// Counts so far.
    pub stats: SequenceStats,
}

impl Sequencer {
    /// A sequencer for `space`'s counters that bridges gaps of at most `bridge_limit`
    /// frames.
    pub fn new(space: CounterSpace, bridge_limit: u64) -> Self {
        Sequencer {
            last: None,
            space,
            bridge_limit,
            stats: SequenceStats::default(),
        }
    }

    /// Places the frame with `counter` and counts it. The first frame is [`Placement::Next`].
    /// Counters at or beyond the modulus are taken modulo it.
    pub fn place(&mut self, counter: u32) -> Placement {
        let m = self.space.modulus.max(2);
        let counter = counter % m;
        let Some(last) = self.last else {
            self.last = Some(counter);
            return Placement::Next;
        };
        // Steps past the expected counter, in 0..m.
        let ahead = (counter + m - (last + 1) % m) % m;
        let placement = if ahead == 0 {
            Placement::Next
        } else if ahead < m - self.space.behind.clamp(1, m / 2) {
            let missing = u64::from(ahead);
            if missing <= self.bridge_limit {
                self.stats.bridged += missing;
                self.stats.bridges += 1;
                Placement::Bridge { missing }
            } else {
                self.stats.lost += missing;
                self.stats.gaps += 1;
                Placement::Gap { missing }
            }
        } else {
            // Behind: `back` frames before the expected one (1 = the last frame again).
            let back = m - ahead;
            if back == 1 {
                self.stats.duplicates += 1;
                return Placement::Duplicate;
            }
            if back <= LATE_HORIZON {
                self.stats.late += 1;
                return Placement::Late;
            }
            self.stats.restarts += 1;
            Placement::Restart
        };
        self.last = Some(counter);
        placement
    }
}

/// Writes the `missing` samples between `from` and `to` (one value per channel each),
/// linearly interpolated, interleaved by channel, onto `out`.
pub fn interpolate(from: &[f64], to: &[f64], missing: u64, out: &mut Vec<f64>) {
    let steps = (missing + 1) as f64;
    for k in 1..=missing {
        let t = k as f64 / steps;
        out.extend(from.iter().zip(to).map(|(a, b)| a + (b - a) * t));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn places(bridge: u64, counters: &[u32]) -> (Vec<Placement>, SequenceStats) {
        let mut s = Sequencer::new(CounterSpace::FRAME, bridge);
        let p = counters.iter().map(|&c| s.place(c)).collect();
        (p, s.stats)
    }

    #[test]
    fn a_repeated_frame_is_a_duplicate_not_a_wrap() {
        let (p, st) = places(4, &[7, 8, 8, 9]);
        use Placement::*;
        assert_eq!(p, [Next, Next, Duplicate, Next]);
        assert_eq!(st.duplicates, 1);
        assert_eq!(st.lost + st.bridged, 0);
    }

    #[test]
    fn swapped_frames_bridge_one_and_drop_the_late_one() {
        use Placement::*;
        let (p, st) = places(4, &[1, 3, 2, 4, 5]);
        assert_eq!(p, [Next, Bridge { missing: 1 }, Late, Next, Next]);
        assert_eq!((st.bridged, st.late, st.lost), (1, 1, 0));
    }

    #[test]
    fn gaps_beyond_the_limit_start_segments_and_the_counter_wraps() {
        use Placement::*;
        let (p, st) = places(2, &[65534, 65535, 0, 3, 10, 11]);
        assert_eq!(
            p,
            [
                Next,
                Next,
                Next,
                Bridge { missing: 2 },
                Gap { missing: 6 },
                Next
            ]
        );
        assert_eq!((st.bridged, st.lost, st.gaps), (2, 6, 1));
    }

    #[test]
    fn a_counter_far_behind_is_a_restart() {
        use Placement::*;
        let (p, st) = places(2, &[5000, 5001, 0, 1]);
        assert_eq!(p, [Next, Next, Restart, Next]);
        assert_eq!(st.restarts, 1);
    }

    #[test]
    fn an_in_order_counter_reads_everything_ahead_as_a_gap() {
        use Placement::*;
        let mut s = Sequencer::new(CounterSpace::in_order(256), 8);
        let p: Vec<_> = [254, 255, 0, 2, 2, 200, 199].map(|c| s.place(c)).into();
        assert_eq!(
            p,
            [
                Next,
                Next,
                Next,
                Bridge { missing: 1 },
                Duplicate,
                Gap { missing: 197 },
                Gap { missing: 254 }
            ]
        );
        assert_eq!((s.stats.lost, s.stats.late, s.stats.restarts), (451, 0, 0));
    }

    #[test]
    fn interpolation_is_linear_between_the_neighbours() {
        let mut out = Vec::new();
        interpolate(&[0.0, 10.0], &[3.0, -2.0], 2, &mut out);
        assert_eq!(out, [1.0, 6.0, 2.0, 2.0]);
    }
}
