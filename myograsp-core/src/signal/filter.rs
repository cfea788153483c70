//! The causal IIR filter cascade of the raw samples: second-order sections in transposed
//! direct form II, as `scipy.signal.sosfilt`. Designing it (`[signal] bandpass_hz`,
//! `notch_hz`) is the host's (`myograsp::signal::filter`); running it is here, so that a
//! trial offline, a stream segment live and a microcontroller's samples see the same
//! arithmetic.

use ndarray::Array2;

use super::sample_in_range;
use crate::prelude::*;

/// One second-order section: numerator `b`, denominator `[1, a1, a2]`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Section {
    /// b0, b1, b2.
    pub b: [f64; 3],
    /// a1, a2 (a0 = 1).
    pub a: [f64; 2],
}

impl Section {
    /// Whether every coefficient is finite.
    pub fn is_finite(&self) -> bool {
        self.b.iter().chain(&self.a).all(|v| v.is_finite())
    }

    /// Both poles strictly inside the unit circle (the stability triangle of
    /// 1 + a1 z⁻¹ + a2 z⁻²), with coefficients finite.
    pub fn is_stable(&self) -> bool {
        let [a1, a2] = self.a;
        self.is_finite() && a2.abs() < 1.0 && a1.abs() < 1.0 + a2
    }
}

/// A designed cascade of second-order sections.
#[derive(Clone, Debug, PartialEq)]
pub struct FilterDesign {
    sections: Vec<Section>,
}

impl FilterDesign {
    /// The cascade of `sections`, in the order they run.
    pub fn new(sections: Vec<Section>) -> Self {
        FilterDesign { sections }
    }

    /// The sections, in the order they run.
    pub fn sections(&self) -> &[Section] {
        &self.sections
    }

    /// A zero state for `channels` channels.
    pub fn state(&self, channels: usize) -> FilterState {
        FilterState {
            sections: self.sections.clone(),
            channels,
            z: vec![[0.0; 2]; self.sections.len() * channels],
        }
    }
}

/// The running state of a cascade over every channel: filters one frame (one sample of each
/// channel) at a time, allocating nothing.
#[derive(Clone, Debug)]
pub struct FilterState {
    sections: Vec<Section>,
    channels: usize,
    z: Vec<[f64; 2]>,
}

impl FilterState {
    /// Back to zero state (a new trial or stream segment).
    pub fn reset(&mut self) {
        self.z.iter_mut().for_each(|z| *z = [0.0; 2]);
    }

    /// Channel count.
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// Filters one frame in place. A sample that is not finite or not within the sample
    /// range is passed on unchanged (its window is then refused as flawed) and leaves the
    /// channel's state as it was, so one bad sample cannot poison the rest of a segment.
    #[inline]
    pub fn process(&mut self, frame: &mut [f64]) {
        let n = self.sections.len();
        for (c, x) in frame.iter_mut().enumerate().take(self.channels) {
            if !sample_in_range(*x) {
                continue;
            }
            let z = &mut self.z[c * n..(c + 1) * n];
            let mut v = *x;
            for (s, z) in self.sections.iter().zip(z.iter_mut()) {
                let y = s.b[0] * v + z[0];
                z[0] = s.b[1] * v - s.a[0] * y + z[1];
                z[1] = s.b[2] * v - s.a[1] * y;
                v = y;
            }
            *x = v;
        }
    }

    /// Filters a whole recording (samples × channels) in place, from zero state.
    pub fn run(&mut self, samples: &mut Array2<f64>) {
        self.reset();
        for mut row in samples.rows_mut() {
            match row.as_slice_mut() {
                Some(frame) => self.process(frame),
                None => {
                    let mut frame: Vec<f64> = row.to_vec();
                    self.process(&mut frame);
                    row.iter_mut().zip(frame).for_each(|(r, v)| *r = v);
                }
            }
        }
    }
}
