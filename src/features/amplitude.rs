//! The amplitude set: the mean absolute value of each channel. For recordings that are
//! already amplitude envelopes (MyoBock-type electrodes), where the window's level per
//! channel is the whole signal and zero crossings or slope changes of the envelope say
//! little.

use ndarray::ArrayView2;

use super::wavelet_features::check_shape;
use super::{stats, FeatureExtractor};
use crate::error::{Error, Result};

/// MAV per channel: `amplitude.ch<k>.mav`.
#[derive(Clone, Debug)]
pub struct Amplitude {
    window_len: usize,
    channels: usize,
}

impl Amplitude {
    /// An extractor for `window_len`-sample windows of `channels` channels.
    pub fn new(window_len: usize, channels: usize) -> Self {
        Amplitude {
            window_len,
            channels,
        }
    }
}

impl FeatureExtractor for Amplitude {
    fn len(&self) -> usize {
        self.channels
    }

    fn names(&self) -> Vec<String> {
        (1..=self.channels)
            .map(|ch| format!("amplitude.ch{ch}.mav"))
            .collect()
    }

    fn window_len(&self) -> usize {
        self.window_len
    }

    fn channels(&self) -> usize {
        self.channels
    }

    fn extract(&mut self, window: ArrayView2<'_, f64>, out: &mut [f64]) -> Result<()> {
        check_shape(
            window,
            self.channels,
            self.window_len,
            out.len(),
            self.len(),
        )?;
        for (c, row) in window.rows().into_iter().enumerate() {
            let x = row.as_slice().ok_or_else(|| {
                Error::data("feature extraction", "window rows must be contiguous")
            })?;
            out[c] = stats::mav(x);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_mav_per_channel() {
        let w = ndarray::arr2(&[[1.0, -3.0, 2.0, 0.0], [0.5, 0.5, -0.5, -0.5]]);
        let mut a = Amplitude::new(4, 2);
        let mut out = [0.0; 2];
        a.extract(w.view(), &mut out).unwrap();
        assert_eq!(out, [1.5, 0.5]);
        assert_eq!(a.names(), ["amplitude.ch1.mav", "amplitude.ch2.mav"]);
    }
}
