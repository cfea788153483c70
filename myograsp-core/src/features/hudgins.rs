//! Time-domain sets of the conditioned window, per channel: Hudgins' (MAV, ZC, SSC, WL) and
//! the amplitude set (MAV alone, for recordings that are already amplitude envelopes, where
//! the window's level per channel is the whole signal) and the log-MAV set (its logarithm:
//! a gain change of the skin contact or the amplifier becomes an offset, which a linear
//! classifier and the session tracker undo more easily than a scale).

use ndarray::ArrayView2;

use super::wavelet_features::check_shape;
use super::{stats, FeatureExtractor};
use crate::error::{Error, Result};
use crate::prelude::*;

/// Names of the Hudgins features per channel, in output order.
pub const HUDGINS_FEATURES: [&str; 4] = ["mav", "zc", "ssc", "wl"];

/// The smallest MAV the log-MAV set takes the logarithm of (conditioned units): a flat
/// channel gives ln(1e-6) ≈ −13.8, not −∞.
pub const LOG_MAV_FLOOR: f64 = 1e-6;

/// A time-domain set: the first `per_channel` of `HUDGINS_FEATURES` (mav, zc, ssc, wl) for each channel,
/// channel-major, named `<set>.ch<k>.<feature>`. ZC and SSC use no amplitude threshold (the
/// same definitions as the paper's `zc` and `tp`).
#[derive(Clone, Debug)]
pub struct TimeDomain {
    set: &'static str,
    per_channel: usize,
    log: bool,
    window_len: usize,
    channels: usize,
}

impl TimeDomain {
    /// Hudgins' set, `hudgins.ch<k>.<mav|zc|ssc|wl>`, for `window_len`-sample windows of
    /// `channels` channels.
    pub fn hudgins(window_len: usize, channels: usize) -> Self {
        TimeDomain {
            set: "hudgins",
            per_channel: 4,
            log: false,
            window_len,
            channels,
        }
    }

    /// The amplitude set, `amplitude.ch<k>.mav`.
    pub fn amplitude(window_len: usize, channels: usize) -> Self {
        TimeDomain {
            set: "amplitude",
            per_channel: 1,
            log: false,
            window_len,
            channels,
        }
    }

    /// The log-MAV set, `log-mav.ch<k>.mav`: ln(max(MAV, [`LOG_MAV_FLOOR`])) per channel.
    pub fn log_mav(window_len: usize, channels: usize) -> Self {
        TimeDomain {
            set: "log-mav",
            per_channel: 1,
            log: true,
            window_len,
            channels,
        }
    }
}

impl FeatureExtractor for TimeDomain {
    fn len(&self) -> usize {
        self.channels * self.per_channel
    }

    fn names(&self) -> Vec<String> {
        (1..=self.channels)
            .flat_map(|ch| {
                HUDGINS_FEATURES[..self.per_channel]
                    .iter()
                    .map(move |f| format!("{}.ch{ch}.{f}", self.set))
            })
            .collect()
    }

    fn extract(&mut self, window: ArrayView2<'_, f64>, out: &mut [f64]) -> Result<()> {
        check_shape(
            window,
            self.channels,
            self.window_len,
            out.len(),
            self.len(),
        )?;
        let k = self.per_channel;
        for (c, row) in window.rows().into_iter().enumerate() {
            let x = row.as_slice().ok_or_else(|| {
                Error::data("feature extraction", "window rows must be contiguous")
            })?;
            let o = &mut out[c * k..c * k + k];
            o[0] = stats::mav(x);
            if self.log {
                o[0] = libm::log(o[0].max(LOG_MAV_FLOOR));
            }
            if k == 4 {
                o[1] = stats::zero_crossings(x) as f64;
                o[2] = stats::turning_points(x) as f64;
                o[3] = stats::waveform_length(x);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[allow(unused_imports)]
    use crate::prelude::*;

    #[test]
    fn amplitude_is_the_mav_of_each_channel() {
        let w = ndarray::arr2(&[[1.0, -3.0, 2.0, 0.0], [0.5, 0.5, -0.5, -0.5]]);
        let mut a = TimeDomain::amplitude(4, 2);
        let mut out = [0.0; 2];
        a.extract(w.view(), &mut out).unwrap();
        assert_eq!(out, [1.5, 0.5]);
        assert_eq!(a.names(), ["amplitude.ch1.mav", "amplitude.ch2.mav"]);
        let mut h = TimeDomain::hudgins(4, 2);
        let mut all = [0.0; 8];
        h.extract(w.view(), &mut all).unwrap();
        assert_eq!((all[0], all[4]), (1.5, 0.5), "the same MAV in Hudgins' set");
        assert_eq!(h.names()[5], "hudgins.ch2.zc");
        let mut l = TimeDomain::log_mav(4, 2);
        let mut logs = [0.0; 2];
        l.extract(w.view(), &mut logs).unwrap();
        assert_eq!(logs, [1.5f64.ln(), 0.5f64.ln()]);
        let flat = ndarray::Array2::<f64>::zeros((2, 4));
        l.extract(flat.view(), &mut logs).unwrap();
        assert_eq!(logs, [LOG_MAV_FLOOR.ln(); 2], "a flat channel is finite");
    }
}
