//! The decision path of one run, planned once from a validated model: the core's
//! [`myograsp_core::decoder::Decoder`] (conditioning → features → (adaptation) → scaler →
//! PCA → SVM → calibrated confidence → smoothing → grasp) with the run's [`Calibrations`],
//! one per subject. `eval`, `stream` and `bench` all decide through it, and training's
//! cross-validation scores its folds with its classifier step ([`CompiledClassifier`]).
//! After [`Decoder::plan`] no step allocates per window (a subject's calibration is
//! resolved once, at its first window).

use ndarray::ArrayView2;

use super::adapt::{Adaptation, FeatureTracker};
use super::calibrations::Calibrations;
use super::classifier::Decision;
use super::file::Model;
use super::grasps::GraspTable;
use super::smoothing::{Smoother, SmoothingConfig};
use crate::error::{Error, Result};
use crate::signal::Calibration;

pub use myograsp_core::decoder::{
    Classify, Conditioned, Conditioner, Flaw, Grasping, Steps, WindowDecision,
};

/// What a run adds to the model: whose calibrations, how to adapt, how to smooth, and the
/// grasp of every class.
pub struct RunPlan<'a> {
    /// The calibrations of the run's subjects.
    pub calibrations: Calibrations,
    /// `None` or `Unsupervised` (a labelled refit is a new model, made beforehand).
    pub adapt: Adaptation,
    /// Decision smoothing.
    pub smoothing: &'a SmoothingConfig,
    /// Class → grasp, resolved.
    pub grasps: GraspTable,
}

/// One run's decision path, planned: the core's decoder and the calibration of each subject.
pub struct Decoder {
    core: myograsp_core::decoder::Decoder,
    calibrations: Calibrations,
}

impl Decoder {
    /// Plans `model` for a run: compiles the classifier for this CPU, builds the feature
    /// plan, and takes the run's calibrations, smoothing and grasp table.
    pub fn plan(model: &Model, run: RunPlan<'_>) -> Result<Decoder> {
        if run.adapt.labelled_repetitions().is_some() {
            return Err(Error::config(
                "adaptation",
                "a decoder adapts `none` or `unsupervised`; a labelled refit is a new model (`myograsp adapt`)",
            ));
        }
        for r in run.calibrations.resolved() {
            r.calibration.validate(model.channels)?;
        }
        let windowing = model.windowing;
        let features = model
            .features
            .build(model.fs_hz, windowing.len, model.channels)?;
        let adapts = run.adapt == Adaptation::Unsupervised;
        let tracker = (adapts && model.tracks_features_when_adapting())
            .then(|| FeatureTracker::new(&model.classifier.preprocess.scaler));
        let steps = Steps {
            conditioner: Conditioner::new(
                model.signal.filters().design(model.fs_hz)?,
                windowing,
                model.channels,
                crate::signal::clip_run(model.fs_hz),
            ),
            features,
            classify: Classify::new(model.classifier.compile(), tracker, adapts),
            grasping: Grasping::new(
                Smoother::new(run.smoothing, model.classes.len())?,
                run.grasps,
            ),
        };
        Ok(Decoder {
            core: myograsp_core::decoder::Decoder::new(steps)?,
            calibrations: run.calibrations,
        })
    }

    /// Plans `model` with its stored calibrations (any subject gets the model's only one),
    /// adaptation `adapt`, no smoothing and the default labels: for tests, benchmarks and
    /// offline use.
    pub fn plan_default(model: &Model, adapt: Adaptation) -> Result<Decoder> {
        let calibrations = Calibrations::resolve(
            model,
            super::calibrations::CalibrationSource::Model,
            None,
            None,
            super::calibrations::UnknownSubject::UseOnly,
        )?;
        Self::plan(
            model,
            RunPlan {
                calibrations,
                adapt,
                smoothing: &SmoothingConfig::default(),
                grasps: crate::model::grasps::resolve_grasps(
                    &model.classes,
                    &super::grasps::HandConfig::default(),
                    None,
                )?,
            },
        )
    }

    /// The calibration of `subject` (its first use resolves it; an unknown subject is an
    /// error under the run's policy).
    pub fn calibration(&mut self, subject: &str) -> Result<&Calibration> {
        self.calibrations.of(subject)
    }

    /// Decides one raw window (samples × channels) of `subject`: every step in turn.
    pub fn decide_window(
        &mut self,
        subject: &str,
        raw: ArrayView2<'_, f64>,
    ) -> Result<WindowDecision> {
        let cal = self.calibrations.of(subject)?;
        Ok(self.core.decide_window(cal, raw)?)
    }

    /// Decides one raw window of `subject` through conditioning, features and the
    /// classifier, without smoothing, and whether the window is clipped
    /// ([`myograsp_core::decoder::Decoder::decide`]). Offline evaluation scores this.
    pub fn decide(&mut self, subject: &str, raw: ArrayView2<'_, f64>) -> Result<(Decision, bool)> {
        let cal = self.calibrations.of(subject)?;
        Ok(self.core.decide(cal, raw)?)
    }

    /// Pushes one live frame (one raw sample per channel) of `subject`: the decision of the
    /// window it ends, if it ends one ([`myograsp_core::decoder::Decoder::push`]).
    pub fn push(&mut self, subject: &str, frame: &[f64]) -> Result<Option<WindowDecision>> {
        let cal = self.calibrations.of(subject)?;
        Ok(self.core.push(cal, frame)?)
    }

    /// A new live segment: the window ring empties and the filter restarts.
    pub fn new_segment(&mut self) {
        self.core.new_segment();
    }

    /// Starts a new session (a new recording): adaptation forgets what it learnt.
    pub fn new_session(&mut self) {
        self.core.new_session();
    }

    /// The steps, borrowed (to time each), and the calibrations.
    pub fn steps_mut(&mut self) -> (&mut Steps, &mut Calibrations) {
        (self.core.steps_mut(), &mut self.calibrations)
    }

    /// The steps and the calibrations, owned (to run each step on its own thread).
    pub fn into_steps(self) -> (Steps, Calibrations) {
        (self.core.into_steps(), self.calibrations)
    }
}
