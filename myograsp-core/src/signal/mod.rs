//! Conditioning, identical offline, live and on a microcontroller: per-channel DC offset
//! removal and MVC normalisation (both stateless per sample, with values fixed at
//! calibration), the check for clipped windows, windowing as views into a recording, and
//! the causal filter cascade ([`filter`]). Estimating a calibration from recordings is the
//! host's (`myograsp::signal`). See `docs/signal.md`.

use ndarray::{Array2, ArrayView2, ArrayViewMut2};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::prelude::*;

pub mod filter;

pub use filter::{FilterDesign, FilterState, Section};

/// The largest sample magnitude accepted, in the recording's units. It is far above any
/// amplifier's range (a 24-bit converter counts to 8.4e6; microvolts of sEMG stay below 1e5),
/// and far enough below f64's range that squares and sums of a window stay finite. Files
/// with a larger sample are refused, and stream windows holding one are marked invalid.
pub const MAX_SAMPLE_MAGNITUDE: f64 = 1e12;

/// Whether `v` is a usable sample: finite and within [`MAX_SAMPLE_MAGNITUDE`].
#[inline]
pub fn sample_in_range(v: f64) -> bool {
    v.abs() <= MAX_SAMPLE_MAGNITUDE
}

/// Smallest and largest MVC and offset magnitudes a calibration may hold.
pub const MVC_RANGE: (f64, f64) = (1e-12, MAX_SAMPLE_MAGNITUDE);

/// Window length and increment in samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Windowing {
    /// Samples per window.
    pub len: usize,
    /// Samples between window starts.
    pub inc: usize,
}

impl Windowing {
    /// Start samples of the windows of an `n`-sample trial: 0, inc, 2·inc, … while the
    /// window fits.
    pub fn starts(&self, n: usize) -> impl Iterator<Item = usize> {
        let (len, inc) = (self.len, self.inc);
        (0..)
            .map(move |k| k * inc)
            .take_while(move |s| s + len <= n)
    }

    /// The windows of a recording (samples × channels) as (start sample, samples ×
    /// channels view); no copy.
    pub fn windows<'a>(
        &self,
        samples: ArrayView2<'a, f64>,
    ) -> impl Iterator<Item = (usize, ArrayView2<'a, f64>)> + 'a {
        let len = self.len;
        self.starts(samples.nrows())
            .map(move |s| (s, samples.slice_move(ndarray::s![s..s + len, ..])))
    }
}

/// A subject's calibration: per-channel DC offset and MVC, stored with the model and used
/// unchanged when streaming.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Subtracted from each channel.
    pub offset: Vec<f64>,
    /// Each offset-removed channel is divided by this.
    pub mvc: Vec<f64>,
}

impl Calibration {
    /// Number of channels.
    pub fn channels(&self) -> usize {
        self.offset.len()
    }

    /// Checks that the calibration fits `channels` channels and holds usable values.
    pub fn validate(&self, channels: usize) -> Result<()> {
        if self.offset.len() != channels || self.mvc.len() != channels {
            return Err(Error::data(
                "calibration",
                format!(
                    "{} offsets and {} MVC values for {channels} channels",
                    self.offset.len(),
                    self.mvc.len()
                ),
            ));
        }
        for (c, (&o, &m)) in self.offset.iter().zip(&self.mvc).enumerate() {
            if !(sample_in_range(o) && m >= MVC_RANGE.0 && m <= MVC_RANGE.1) {
                return Err(Error::data(
                    format!("calibration, channel {}", c + 1),
                    format!(
                        "offset {o}, MVC {m}: the MVC must be within {:e}..={:e} and the offset within ±{:e}",
                        MVC_RANGE.0, MVC_RANGE.1, MAX_SAMPLE_MAGNITUDE
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Conditions a raw window (samples × channels) into `out` (channels × samples, rows
    /// contiguous): (x − offset) / MVC. Allocates nothing; rejects non-finite samples.
    pub fn condition(
        &self,
        raw: ArrayView2<'_, f64>,
        mut out: ArrayViewMut2<'_, f64>,
    ) -> Result<()> {
        let (n, ch) = raw.dim();
        if ch != self.offset.len() || out.dim() != (ch, n) {
            return Err(Error::data(
                "conditioning",
                format!(
                    "window of {ch} channels × {n} samples, calibration for {} channels, output {:?}",
                    self.offset.len(),
                    out.dim()
                ),
            ));
        }
        for c in 0..ch {
            let (o, inv) = (self.offset[c], 1.0 / self.mvc[c]);
            let src = raw.column(c);
            let mut dst = out.row_mut(c);
            for (d, &x) in dst.iter_mut().zip(src.iter()) {
                if !sample_in_range(x) {
                    return Err(Error::data(
                        format!("conditioning, channel {}", c + 1),
                        format!("sample is {x}: not finite or beyond ±{MAX_SAMPLE_MAGNITUDE:e}"),
                    ));
                }
                *d = (x - o) * inv;
            }
        }
        Ok(())
    }

    /// A channels × `len` buffer for [`Self::condition`].
    pub fn buffer(&self, len: usize) -> Array2<f64> {
        Array2::zeros((self.offset.len(), len))
    }
}

/// Shortest flat top that counts as clipping, s: a run of samples at a channel's largest
/// magnitude in the window this long (at least 4 samples) means the amplifier or converter
/// saturated, or the channel is stuck. Measured on UCI DB1 (43 200 channel-windows of
/// 250 ms at 500 Hz): no run of 4 at the peak; 6 runs of 3.
pub const CLIP_RUN_S: f64 = 0.008;

/// Samples in a [`CLIP_RUN_S`] run at `fs` (at least 4).
pub fn clip_run(fs: f64) -> usize {
    ((CLIP_RUN_S * fs).round() as usize).max(4)
}

/// Whether a raw window (samples × channels) is clipped on any channel: `run` or more
/// consecutive samples at that channel's largest magnitude. Allocates nothing.
#[inline]
pub fn clipped(raw: ndarray::ArrayView2<f64>, run: usize) -> bool {
    raw.columns().into_iter().any(|col| {
        let peak = col.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let mut n = 0usize;
        col.iter().any(|x| {
            n = if x.abs() == peak { n + 1 } else { 0 };
            n >= run
        })
    })
}
