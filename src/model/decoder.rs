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
        if matches!(run.adapt, Adaptation::Labelled(_)) {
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
        let tracker = match run.adapt {
            Adaptation::Unsupervised => {
                Some(FeatureTracker::new(&model.classifier.preprocess.scaler))
            }
            _ => None,
        };
        let steps = Steps {
            conditioner: Conditioner::new(
                model.signal.filters().design(model.fs_hz)?,
                windowing,
                model.channels,
                crate::signal::clip_run(model.fs_hz),
            ),
            features,
            classify: Classify::new(model.classifier.compile(), tracker),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pushed_samples_are_decided_as_their_windows_are_with_filter_and_adaptation() {
        let data = crate::emgsim::demo_dataset(2).unwrap();
        let mut cfg = crate::config::Config {
            grid: crate::train::GridConfig::point(3.0, -5.0, 2),
            ..Default::default()
        };
        cfg.signal.bandpass_hz = Some([20.0, 200.0]);
        let model = crate::train::train(&data, &cfg, &Default::default()).unwrap();
        let mut live = Decoder::plan_default(&model, Adaptation::Unsupervised).unwrap();
        let mut batch = Decoder::plan_default(&model, Adaptation::Unsupervised).unwrap();
        let mut filtered = data.clone();
        crate::signal::filter::apply(&mut filtered, &model.signal.filters()).unwrap();
        let mut n = 0;
        for (t, ft) in data.trials.iter().zip(&filtered.trials).take(12) {
            live.new_segment();
            let mut pushed = Vec::new();
            for frame in t.samples.rows() {
                let frame = frame.to_vec();
                if let Some(d) = live.push(&t.subject, &frame).unwrap() {
                    pushed.push(d);
                }
            }
            let windows: Vec<_> = model.windowing.windows(ft.samples.view()).collect();
            assert_eq!(pushed.len(), windows.len(), "one decision per window");
            for (p, (_, w)) in pushed.iter().zip(windows) {
                let b = batch.decide_window(&t.subject, w).unwrap();
                assert_eq!(p.decision.map(|d| d.class), b.decision.map(|d| d.class));
                assert_eq!(
                    p.decision.map(|d| d.confidence.to_bits()),
                    b.decision.map(|d| d.confidence.to_bits()),
                    "the same bits"
                );
                assert_eq!(p.grasp, b.grasp);
                n += 1;
            }
        }
        assert!(n >= 90, "{n} windows");
        let e = live
            .push(&data.trials[0].subject, &[0.0])
            .unwrap_err()
            .to_string();
        assert!(e.contains("frame of 1 samples for 2 channels"), "{e}");
    }

    #[test]
    fn a_clipped_window_is_flagged_by_both_paths() {
        let data = crate::emgsim::demo_dataset(2).unwrap();
        let cfg = crate::config::Config {
            grid: crate::train::GridConfig::point(3.0, -5.0, 2),
            ..Default::default()
        };
        let model = crate::train::train(&data, &cfg, &Default::default()).unwrap();
        let mut d = Decoder::plan_default(&model, Adaptation::None).unwrap();
        let t = &data.trials[0];
        let len = model.windowing.len;
        let clean = t.samples.slice(ndarray::s![..len, ..]).to_owned();
        let (_, clipped) = d.decide(&t.subject, clean.view()).unwrap();
        assert!(!clipped);
        assert_eq!(
            d.decide_window(&t.subject, clean.view())
                .unwrap()
                .conditioned
                .flaw,
            None
        );
        // Channel 0 held at its peak for a fifth of the window: a saturated amplifier.
        let mut sat = clean.clone();
        let peak = sat.column(0).iter().fold(0.0f64, |m, v| m.max(v.abs()));
        sat.slice_mut(ndarray::s![10..10 + len / 5, 0]).fill(peak);
        let (_, clipped) = d.decide(&t.subject, sat.view()).unwrap();
        assert!(clipped);
        let w = d.decide_window(&t.subject, sat.view()).unwrap();
        assert_eq!(w.conditioned.flaw, Some(Flaw::Clipped));
        assert_eq!(w.decision, None, "a stream does not decide it");
    }
}
