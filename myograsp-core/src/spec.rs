//! A decoder as data: everything [`Decoder`] needs, planned on the host from a model and a
//! subject, in one serialisable value. A prosthesis's controller receives a spec (embedded
//! at build time, or sent once) and builds the same decision path the host runs.

use serde::{Deserialize, Serialize};

use crate::decoder::{Classify, Conditioner, Decoder, Grasping, Steps};
use crate::error::{Error, Result};
use crate::features::{FeatureExtractor, TimeDomain, WaveletFeatures};
use crate::grasp::GraspTable;
use crate::isa::Isa;
use crate::math::Precision;
use crate::model::adapt::FeatureTracker;
use crate::model::classifier::{Classifier, CompiledClassifier};
use crate::model::in_place::StaticSvm;
use crate::model::smoothing::{Smoother, SmoothingConfig};
use crate::prelude::*;
use crate::signal::{Calibration, FilterDesign, Section, Windowing};

/// The feature sets the core computes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "set", rename_all = "lowercase")]
pub enum FeaturePlan {
    /// The paper's: seven features of the level-`level` DWT approximation per wavelet.
    Paper {
        /// Mother wavelets (PyWavelets names), in output order.
        wavelets: Vec<String>,
        /// DWT level.
        level: usize,
    },
    /// Hudgins' time-domain set: MAV, ZC, SSC, WL.
    Hudgins,
    /// MAV per channel (amplitude envelopes).
    Amplitude,
    /// The logarithm of each channel's MAV.
    #[serde(rename = "log-mav")]
    LogMav,
}

impl FeaturePlan {
    /// The extractor for `window_len`-sample windows of `channels` channels.
    pub fn build(&self, window_len: usize, channels: usize) -> Result<Box<dyn FeatureExtractor>> {
        self.build_in(window_len, channels, Precision::Double)
    }

    /// [`Self::build`], with the wavelet features computed in `precision` (the time-domain
    /// sets are cheap and stay in `f64`).
    pub fn build_in(
        &self,
        window_len: usize,
        channels: usize,
        precision: Precision,
    ) -> Result<Box<dyn FeatureExtractor>> {
        Ok(match self {
            FeaturePlan::Paper { wavelets, level } => {
                if wavelets.is_empty() || wavelets.len() > 32 {
                    return Err(Error::config(
                        "features.wavelets",
                        format!("{} wavelets: give 1 to 32", wavelets.len()),
                    ));
                }
                if !(1..=8).contains(level) {
                    return Err(Error::config(
                        "features.level",
                        format!("{level} is outside 1..=8"),
                    ));
                }
                Box::new(WaveletFeatures::in_precision(
                    wavelets, *level, window_len, channels, precision,
                )?)
            }
            FeaturePlan::Hudgins => Box::new(TimeDomain::hudgins(window_len, channels)),
            FeaturePlan::Amplitude => Box::new(TimeDomain::amplitude(window_len, channels)),
            FeaturePlan::LogMav => Box::new(TimeDomain::log_mav(window_len, channels)),
        })
    }
}

/// One subject's decoder, planned.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DecoderSpec {
    /// Class names, in the classifier's order.
    pub classes: Vec<String>,
    /// The grasp of each class (`rest` opens the hand).
    pub grasps: Vec<String>,
    /// Sampling rate, Hz.
    pub fs_hz: f64,
    /// Channels per frame.
    pub channels: usize,
    /// Window length and increment.
    pub windowing: Windowing,
    /// Shortest flat top that marks a window clipped, samples.
    pub clip_run: usize,
    /// The filter cascade the samples go through first, if any.
    pub filter: Option<Vec<Section>>,
    /// The subject's offset and MVC per channel.
    pub calibration: Calibration,
    /// The features.
    pub features: FeaturePlan,
    /// Scaler, PCA, SVM and pair sigmoids.
    pub classifier: Classifier,
    /// Decision smoothing.
    pub smoothing: SmoothingConfig,
    /// Whether the decoder adapts unsupervised to the wearer's session.
    pub adapt: bool,
    /// Whether that adaptation tracks the feature statistics; false after a labelled refit,
    /// which already fitted the session's features (an LDA's means then learn alone).
    /// Absent in older specs: true.
    #[serde(default = "tracks_features")]
    pub track_features: bool,
}

fn tracks_features() -> bool {
    true
}

impl DecoderSpec {
    /// Checks the parts fit together and builds the decoder, with the subject's
    /// calibration.
    pub fn decoder(&self) -> Result<(Decoder, Calibration)> {
        self.decoder_in(Precision::Double)
    }

    /// [`Self::decoder`] computing its wavelet features and decision sums in `precision`:
    /// [`Precision::Single`] on a controller without a double-precision FPU.
    pub fn decoder_in(&self, precision: Precision) -> Result<(Decoder, Calibration)> {
        self.check_parts()?;
        let features = self
            .features
            .build_in(self.windowing.len, self.channels, precision)?;
        self.classifier
            .validate(features.len(), self.classes.len())?;
        let classifier = self.classifier.compile_in(Isa::detect(), precision);
        self.assemble(features, classifier)
    }

    /// The decoder of a firmware, in `f32`: this spec's calibration, filter, features,
    /// front end and smoothing, around the SVM whose arrays the firmware holds in flash
    /// (`svm`, from this spec's model); the spec's own vectors and machines are not read.
    pub fn decoder_in_place(&self, svm: &StaticSvm) -> Result<(Decoder, Calibration)> {
        self.check_parts()?;
        let features =
            self.features
                .build_in(self.windowing.len, self.channels, Precision::Single)?;
        let model = self.classifier.svm().ok_or_else(|| {
            Error::data(
                "decoder spec",
                "an SVM read in place needs an SVM model; this one is an LDA (decode it with `decoder_in`)",
            )
        })?;
        if model.classes != self.classes.len() {
            return Err(Error::data(
                "decoder spec",
                format!(
                    "{} SVM classes for {} classes",
                    model.classes,
                    self.classes.len()
                ),
            ));
        }
        self.classifier
            .validate_front(features.len(), svm.machines.len())?;
        let classifier = self.classifier.with_svm(svm.compile(model)?);
        self.assemble(features, classifier)
    }

    fn check_parts(&self) -> Result<()> {
        self.calibration.validate(self.channels)?;
        if self.grasps.len() != self.classes.len() {
            return Err(Error::data(
                "decoder spec",
                format!(
                    "{} grasps for {} classes",
                    self.grasps.len(),
                    self.classes.len()
                ),
            ));
        }
        Ok(())
    }

    fn assemble(
        &self,
        features: Box<dyn FeatureExtractor>,
        classifier: CompiledClassifier,
    ) -> Result<(Decoder, Calibration)> {
        let tracker = (self.adapt && self.track_features)
            .then(|| FeatureTracker::new(&self.classifier.preprocess.scaler));
        let steps = Steps {
            conditioner: Conditioner::new(
                self.filter.clone().map(FilterDesign::new),
                self.windowing,
                self.channels,
                self.clip_run,
            ),
            features,
            classify: Classify::new(classifier, tracker, self.adapt),
            grasping: Grasping::new(
                Smoother::new(&self.smoothing, self.classes.len())?,
                GraspTable::from_grasps(self.grasps.iter().map(String::as_str))?,
            ),
        };
        Ok((Decoder::new(steps)?, self.calibration.clone()))
    }
}
