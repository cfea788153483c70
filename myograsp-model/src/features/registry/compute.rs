//! The registry's per-window work: the shared passes a plan needs, then each feature's
//! value from them.

use rustfft::num_complex::Complex;

use super::catalogue::Feature;
use super::formulas::*;
use super::RegistryFeatures;
use crate::features::vmath::{exp_into, from_order_key, ln_into, order_key, sum_by, variance};
use Feature as F;

impl RegistryFeatures {
    /// The per-channel work every feature of this plan shares.
    pub(super) fn prepare(&mut self, x: &[f64]) {
        if self.needs.differences {
            differences(x, &mut self.d1);
            differences(&self.d1, &mut self.d2);
        }
        if self.needs.sorted {
            // Sorted through order-preserving integer keys (faster than a float comparator).
            for (k, &v) in self.sort_keys.iter_mut().zip(x) {
                *k = order_key(v);
            }
            self.sort_keys.sort_unstable();
            for (s, &k) in self.sorted.iter_mut().zip(&self.sort_keys) {
                *s = from_order_key(k);
            }
        }
        if self.needs.log_square {
            let eps = f64::EPSILON;
            let t = &mut self.tmp[..x.len()];
            for (t, &v) in t.iter_mut().zip(x) {
                *t = v * v + eps;
            }
            ln_into(t, &mut self.logsq);
            differences(&self.logsq, &mut self.logsq_d1);
            differences(&self.logsq_d1, &mut self.logsq_d2);
        }
        if let Some(fft) = &self.fft {
            if self.needs.spectrum {
                let scale = 1.0 / x.len() as f64;
                for (k, s) in self.spec.iter_mut().enumerate() {
                    *s = Complex::new(x.get(k).map_or(0.0, |v| v * scale), 0.0);
                }
                fft.process_with_scratch(&mut self.spec, &mut self.fft_scratch);
                for (p, v) in self.power.iter_mut().zip(&self.spec[..self.nfft / 2]) {
                    *p = v.norm_sqr();
                }
            }
            if self.needs.eeg {
                let mean = sum_by(x, |v| v) / x.len() as f64;
                for (k, s) in self.eeg_spec.iter_mut().enumerate() {
                    *s = Complex::new(x.get(k).map_or(0.0, |v| v - mean), 0.0);
                }
                fft.process_with_scratch(&mut self.eeg_spec, &mut self.fft_scratch);
                self.band_power();
            }
        }
        if let Some(plan) = self.dwt.as_mut() {
            // Lengths were fixed at planning; a window of the planned length cannot fail.
            let _ = plan.decompose(x);
        }
    }

    pub(super) fn scalar(&mut self, f: Feature, x: &[f64]) -> f64 {
        let n = x.len() as f64;
        let d1 = &self.d1;
        let d2 = &self.d2;
        let sum_sq = |v: &[f64]| sum_by(v, |a| a * a);
        let p = &self.params;
        match f {
            F::MAV => sum_by(x, f64::abs) / n,
            F::MEAN => sum_by(x, |v| v) / n,
            F::ZC => x
                .windows(2)
                .filter(|w| (sign(w[1]) - sign(w[0])).abs() == 2.0)
                .count() as f64,
            F::SSC => x
                .windows(3)
                .filter(|w| (w[1] - w[0]) * (w[1] - w[2]) >= p.SSC_threshold)
                .count() as f64,
            F::WL => sum_by(d1, f64::abs),
            F::LS => {
                let s = &self.sorted;
                let b0 = sum_by(x, |v| v) / n;
                let b1 = s
                    .iter()
                    .enumerate()
                    .skip(1)
                    .map(|(i, v)| i as f64 / (n - 1.0) * v)
                    .sum::<f64>()
                    / n;
                2.0 * b1 - b0
            }
            F::MFL => sum_by(d1, f64::abs).log10(),
            F::MSR => {
                // The mean of the principal complex square root.
                let (re, im) = x.iter().fold((0.0, 0.0), |(r, i), &v| {
                    if v >= 0.0 {
                        (r + v.sqrt(), i)
                    } else {
                        (r, i + (-v).sqrt())
                    }
                });
                (re / n).hypot(im / n)
            }
            F::WAMP => d1.iter().filter(|v| v.abs() > p.WAMP_threshold).count() as f64,
            F::RMS => (sum_sq(x) / n).sqrt(),
            F::IAV => sum_by(x, f64::abs),
            F::DASDV => (sum_sq(d1) / (n - 1.0)).sqrt(),
            F::VAR => variance(x),
            F::M0 | F::M2 | F::M4 | F::SPARSI | F::IRF | F::WLF => {
                let (ebp, efp) = if f == F::WLF {
                    (
                        waveform_ratio(d1, d2),
                        waveform_ratio(&self.logsq_d1, &self.logsq_d2),
                    )
                } else {
                    // The six moments' 0.1-th powers, as exp(0.1 · ln v), in lanes together.
                    let mut m = [0.0f64; 6];
                    m[..3].copy_from_slice(&tdpsd_bases(x, d1, d2));
                    m[3..].copy_from_slice(&tdpsd_bases(
                        &self.logsq,
                        &self.logsq_d1,
                        &self.logsq_d2,
                    ));
                    let mut l = [0.0f64; 6];
                    ln_into(&m, &mut l);
                    l.iter_mut().for_each(|v| *v *= 0.1);
                    exp_into(&l, &mut m);
                    let m = m.map(|v| v / 0.1);
                    (tdpsd(f, m[0], m[1], m[2]), tdpsd(f, m[3], m[4], m[5]))
                };
                -2.0 * efp * ebp / (efp * efp + ebp * ebp)
            }
            F::LD => {
                // The scratch can be longer than the window (it also holds wavelet bands).
                let (t, l) = (&mut self.tmp[..x.len()], &mut self.tmp2[..x.len()]);
                for (t, &v) in t.iter_mut().zip(x) {
                    *t = v.abs() + 1.0;
                }
                ln_into(t, l);
                (sum_by(l, |v| v) / n).exp()
            }
            F::MAVFD => sum_by(d1, f64::abs) / (n - 1.0),
            F::MPK => x.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            // scipy.stats: undefined (NaN, then 0) where the variance is within rounding of
            // zero relative to the mean.
            F::SKEW => moment_ratio(x, 3, |m2| m2.powf(1.5)),
            F::KURT => moment_ratio(x, 4, |m2| m2 * m2),
            F::PAP => {
                let (m0, m2, m4) = (sum_sq(x).sqrt(), sum_sq(d1).sqrt(), sum_sq(d2).sqrt());
                m0 / (m4 / m2)
            }
            F::MZP => (sum_sq(d1) / n).sqrt(),
            F::TM => sum_by(x, |v| v.powi(p.TM_order).abs()) / n,
            F::ISD => sum_sq(x),
            F::COR => {
                let isd = sum_sq(x);
                (sum_sq(d1) / n) / ((sum_sq(d2) / n) * isd)
            }
            F::MDIFF => sum_sq(d1) / n,
            F::MLK => (sum_by(x, f64::abs) + f64::EPSILON).ln() / n,
            F::ACT => sum_sq(x) / n,
            F::MOB => ((sum_sq(d1) / n) / (sum_sq(x) / n)).sqrt(),
            F::COMP => ((sum_sq(d2) / n) / (sum_sq(d1) / n)).sqrt(),
            F::SAMPEN => self.sampen.compute(x, p.SAMPEN_dim, p.SAMPEN_tolerance),
            F::FUZZYEN => self.fuzzy.value(
                x,
                variance(x).sqrt(),
                p.FUZZYEN_dim,
                p.FUZZYEN_tolerance,
                p.FUZZYEN_win,
            ),
            F::MDF | F::MNF | F::MNP | F::SM => self.spectral(f),
            // The rest are the EEG bands: every other feature's layout routes it to `multi`.
            _ => self.eeg(f),
        }
    }

    /// MDF, MNF, MNP and SM from the shared spectrum (LibEMG: FFT of `nfft` = the next power
    /// of two, divided by the window length; the first `nfft / 2` bins).
    pub(super) fn spectral(&self, f: Feature) -> f64 {
        let half = self.nfft / 2;
        let fs = self.fs;
        let freq = |k: usize| k as f64 * fs / self.nfft as f64;
        let pow = &self.power[..half];
        let total: f64 = pow.iter().sum();
        match f {
            F::MDF => {
                let mut cum = 0.0;
                let idx = pow
                    .iter()
                    .position(|&p| {
                        cum += p;
                        cum > total / 2.0
                    })
                    .unwrap_or(0);
                (fs / 2.0) * idx as f64 / half as f64
            }
            F::MNF => {
                pow.iter()
                    .enumerate()
                    .map(|(k, p)| p * freq(k))
                    .sum::<f64>()
                    / total
            }
            F::MNP => total / half as f64,
            _ => pow
                .iter()
                .enumerate()
                .map(|(k, p)| p * freq(k).powi(self.params.SM_order))
                .sum(),
        }
    }

    /// The five bands' absolute power, once per channel: the one-sided periodogram of the
    /// mean-removed window (`scipy.signal.periodogram`, boxcar, `nfft` = next power of two,
    /// density scaling) summed over each band's bins × bin width, in the signal's units
    /// squared.
    pub(super) fn band_power(&mut self) {
        let n = self.n as f64;
        let df = self.fs / self.nfft as f64;
        self.bands = [0.0; 5];
        for (k, (v, band)) in self.eeg_spec.iter().zip(&self.band_of).enumerate() {
            if let Some(b) = *band {
                let one_sided = if k == 0 || k == self.nfft / 2 {
                    1.0
                } else {
                    2.0
                };
                self.bands[b] += one_sided * v.norm_sqr() / (self.fs * n) * df;
            }
        }
    }

    /// An EEG feature: a band's absolute power, or (`R…`) its share of the five.
    pub(super) fn eeg(&self, f: Feature) -> f64 {
        let Some((band, relative)) = f.eeg_band() else {
            return f64::NAN;
        };
        if relative {
            self.bands[band] / sum_by(&self.bands, |v| v)
        } else {
            self.bands[band]
        }
    }

    pub(super) fn multi(&mut self, f: Feature, x: &[f64], k: usize, out: &mut [f64]) {
        match f {
            F::AR => {
                burg(
                    x,
                    k,
                    &mut self.ar,
                    &mut self.ar_prev,
                    &mut self.fwd,
                    &mut self.bwd,
                );
                for (o, a) in out.iter_mut().zip(&self.ar[1..=k]) {
                    *o = finite(*a);
                }
            }
            F::CC => {
                // LibEMG's recursion on the AR coefficients of order CC_order.
                burg(
                    x,
                    k,
                    &mut self.ar,
                    &mut self.ar_prev,
                    &mut self.fwd,
                    &mut self.bwd,
                );
                let ar = &self.ar[1..=k];
                out[0] = -ar[0];
                for p in 1..k {
                    let mut acc = 0.0;
                    if k > 2 {
                        for l in 1..p {
                            acc += ar[p] * out[p - l] * (1.0 - l as f64 / p as f64);
                        }
                    }
                    out[p] = if k > 2 { -ar[p] - acc } else { 0.0 };
                }
                out.iter_mut().for_each(|v| *v = finite(*v));
            }
            F::DFTR => {
                for (o, &(a, b)) in out.iter_mut().zip(&self.dftr_bins) {
                    let sum: f64 = self.spec[a..b].iter().map(|v| v.norm()).sum();
                    *o = finite((sum / (b - a) as f64).powf(2.0 / 3.0));
                }
            }
            F::MAVSLP => {
                let seg = self.params.MAVSLP_segment;
                // Python's round: halves to even.
                let m = (x.len() as f64 / seg as f64).round_ties_even() as usize;
                let mav = |i: usize| {
                    let s = &x[(i * m).min(x.len())..((i + 1) * m).min(x.len())];
                    sum_by(s, f64::abs) / s.len() as f64
                };
                for (i, o) in out.iter_mut().enumerate() {
                    *o = finite(mav(i + 1) - mav(i));
                }
            }
            _ => {
                // WENG, WV, WWL, WENT over [cA_L, cD_L, …, cD_1] of sym8 at level L.
                let Some(plan) = self.dwt.as_ref() else {
                    out.fill(0.0);
                    return;
                };
                let level = self.wavelet_level;
                let band = |i: usize| -> &[f64] {
                    if i == 0 {
                        plan.approx()
                    } else {
                        plan.detail(level + 1 - i).unwrap_or(&[])
                    }
                };
                if f == F::WENT {
                    wavelet_entropies(band, &mut self.tmp, &mut self.tmp2, out);
                } else {
                    // Each band's argument of the logarithm, then every band's logarithm in
                    // one pass through the lanes.
                    let args = &mut self.tmp[..out.len()];
                    for (i, a) in args.iter_mut().enumerate() {
                        *a = wavelet_log_argument(f, band(i));
                    }
                    ln_into(args, out);
                    out.iter_mut().for_each(|v| *v = finite(*v));
                }
            }
        }
    }
}
