//! The live window: a ring of the latest samples of a stream segment, filtered as they
//! arrive, unrolled into time order every window increment. The stream's windowing stage and
//! [`crate::decoder::Decoder::push`] both window through it, so a sample stream is windowed
//! one way wherever it is decided.

use ndarray::ArrayViewMut2;

use crate::prelude::*;
use crate::signal::{FilterState, Windowing};

/// The latest window's worth of samples of one segment, every channel.
#[derive(Clone, Debug)]
pub struct WindowRing {
    windowing: Windowing,
    channels: usize,
    /// `len` frames, frame `k` of the segment at `k % len`.
    ring: Vec<f64>,
    /// Frames in the current segment.
    count: usize,
    filter: Option<FilterState>,
}

impl WindowRing {
    /// An empty ring for `windowing` over `channels` channels; `filter` (zero state) runs on
    /// every frame before it enters.
    pub fn new(windowing: Windowing, channels: usize, filter: Option<FilterState>) -> Self {
        WindowRing {
            windowing,
            channels,
            ring: vec![0.0; windowing.len * channels],
            count: 0,
            filter,
        }
    }

    /// A new segment: no samples, the filter at zero state.
    pub fn reset(&mut self) {
        self.count = 0;
        if let Some(f) = self.filter.as_mut() {
            f.reset();
        }
    }

    /// Frames pushed since the segment began.
    #[inline]
    pub fn count(&self) -> usize {
        self.count
    }

    /// The slot frame `k` of the segment occupies (for bookkeeping kept beside the ring).
    #[inline]
    pub fn slot_of(&self, k: usize) -> usize {
        k % self.windowing.len
    }

    /// Filters one frame (one sample per channel; `frame.len()` must be the channel count)
    /// into the ring, and says whether a window ends with it: the first after `len`
    /// frames, then one every `inc`.
    ///
    /// # Panics
    /// If `frame` is not one sample per channel.
    #[inline]
    pub fn push(&mut self, frame: &[f64]) -> bool {
        assert_eq!(frame.len(), self.channels, "one sample per channel");
        let len = self.windowing.len;
        let at = (self.count % len) * self.channels;
        let slot = &mut self.ring[at..at + self.channels];
        slot.copy_from_slice(frame);
        if let Some(f) = self.filter.as_mut() {
            f.process(slot);
        }
        self.count += 1;
        self.count >= len && (self.count - len).is_multiple_of(self.windowing.inc)
    }

    /// Writes the latest `len` frames in time order into `raw` (samples × channels).
    ///
    /// # Panics
    /// If `raw` is not `len` × channels.
    #[inline]
    pub fn unroll_into(&self, mut raw: ArrayViewMut2<'_, f64>) {
        let (len, ch) = (self.windowing.len, self.channels);
        assert_eq!(raw.dim(), (len, ch), "window shape");
        let first = self.count.saturating_sub(len);
        for k in 0..len {
            let src = (first + k) % len;
            for c in 0..ch {
                raw[[k, c]] = self.ring[src * ch + c];
            }
        }
    }
}
