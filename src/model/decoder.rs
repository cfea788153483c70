//! The decision path of one run, planned once from a validated model: conditioning (the
//! run's [`Calibrations`]) → features → (adaptation) → scaler → PCA → SVM → calibrated
//! confidence → smoothing → grasp. `eval`, `stream` and `bench` all decide through it, and
//! training's cross-validation scores its folds with its classifier step
//! ([`CompiledClassifier`]). After [`Decoder::plan`] no step allocates per window (a
//! subject's calibration is resolved once, at its first window).
//!
//! The steps are public fields so that the stream can run each on its own thread
//! ([`Decoder::into_steps`]) and the benchmark can time each; [`Decoder::decide_window`]
//! runs them in turn.

use ndarray::{Array2, ArrayView2, ArrayViewMut2};

use super::adapt::{Adaptation, FeatureTracker};
use super::calibrations::Calibrations;
use super::classifier::{CompiledClassifier, Decision};
use super::file::Model;
use super::grasps::{GraspId, GraspTable};
use super::smoothing::{Outcome, Smoother, SmoothingConfig};
use crate::error::{Error, Result};
use crate::features::FeatureExtractor;
use crate::signal::{Calibration, Windowing};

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

/// Why a window was not decided.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Flaw {
    /// A sample is NaN or infinite.
    NonFinite,
    /// A sample is beyond the recording range, or the calibration cannot condition it.
    OutOfRange,
    /// A channel sits at its peak for a run of samples (amplifier saturation).
    Clipped,
}

impl Flaw {
    /// The name written in decision records.
    pub fn as_str(self) -> &'static str {
        match self {
            Flaw::NonFinite => "non-finite",
            Flaw::OutOfRange => "out of range",
            Flaw::Clipped => "clipped",
        }
    }
}

/// A conditioned window's check: a flaw, or its amplitude.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Conditioned {
    /// Why the window must not be decided, if it must not.
    pub flaw: Option<Flaw>,
    /// Mean absolute conditioned value (MVC units, all channels); 0 for a flawed window.
    pub mav: f64,
}

/// Step 1: raw samples → conditioned window, with the run's calibrations.
pub struct Conditioner {
    filter: Option<crate::signal::FilterDesign>,
    calibrations: Calibrations,
    windowing: Windowing,
    channels: usize,
    clip_run: usize,
}

impl Conditioner {
    /// The calibration of `subject` (its first use resolves it; an unknown subject is an
    /// error under the run's policy).
    pub fn calibration(&mut self, subject: &str) -> Result<&Calibration> {
        self.calibrations.of(subject)
    }

    /// A zero-state filter for a new stream segment, when the model filters its samples:
    /// every raw sample goes through it, in order, before it enters a window (offline, the
    /// whole trial went through the same filter, `signal::filter::apply`).
    pub fn filter_state(&self) -> Option<crate::signal::FilterState> {
        self.filter.as_ref().map(|d| d.state(self.channels))
    }

    /// The window geometry.
    pub fn windowing(&self) -> Windowing {
        self.windowing
    }

    /// Channel count.
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// Conditions a raw window (samples × channels) into `out` (channels × samples) and
    /// checks it: a non-finite, out-of-range or clipped window is flawed, and its `out`
    /// must not be used.
    pub fn condition(
        &self,
        cal: &Calibration,
        raw: ArrayView2<'_, f64>,
        out: ArrayViewMut2<'_, f64>,
    ) -> Conditioned {
        Self::check(self.clip_run, cal, raw, out)
    }

    fn check(
        clip_run: usize,
        cal: &Calibration,
        raw: ArrayView2<'_, f64>,
        mut out: ArrayViewMut2<'_, f64>,
    ) -> Conditioned {
        let flaw = if cal.condition(raw, out.view_mut()).is_err() {
            if raw.iter().any(|v| !v.is_finite()) {
                Some(Flaw::NonFinite)
            } else {
                Some(Flaw::OutOfRange)
            }
        } else if crate::signal::clipped(raw, clip_run) {
            Some(Flaw::Clipped)
        } else {
            None
        };
        let mav = if flaw.is_none() {
            out.iter().map(|v| v.abs()).sum::<f64>() / out.len().max(1) as f64
        } else {
            0.0
        };
        Conditioned { flaw, mav }
    }
}

/// Step 3: features → class and confidence, with unsupervised adaptation when planned.
pub struct Classify {
    classifier: CompiledClassifier,
    tracker: Option<FeatureTracker>,
    fresh: Option<FeatureTracker>,
    raw: Vec<f64>,
}

impl Classify {
    /// Decides from a window's raw feature vector (overwritten by its scaled form). With
    /// unsupervised adaptation the window is decided first and learnt from afterwards.
    pub fn decide(&mut self, features: &mut [f64]) -> Decision {
        if let Some(t) = &self.tracker {
            self.raw.copy_from_slice(features);
            t.map(features);
        }
        let d = self.classifier.decide(features);
        if let Some(t) = &mut self.tracker {
            t.learn(&self.raw);
        }
        d
    }

    /// One-vs-one votes per class of the latest decision.
    pub fn votes(&self) -> &[u32] {
        self.classifier.votes()
    }

    /// Starts a new session: adaptation forgets what it learnt.
    pub fn new_session(&mut self) {
        self.tracker.clone_from(&self.fresh);
    }

    /// The compiled classifier.
    pub fn classifier(&self) -> &CompiledClassifier {
        &self.classifier
    }
}

/// Step 4: smoothing and the grasp the hand is sent.
pub struct Grasping {
    smoother: Smoother,
    table: GraspTable,
    current: GraspId,
}

impl Grasping {
    /// Smooths one window's decision (`None`: the window was flawed and is rejected) and
    /// returns the outcome with the grasp the hand holds after it: a rejected window keeps
    /// the current grasp.
    pub fn push(&mut self, decision: Option<Decision>, mav: f64) -> (Outcome, GraspId) {
        let outcome = match decision {
            Some(d) => self.smoother.push(d.class, d.confidence, mav),
            None => Outcome::Rejected,
        };
        match outcome {
            Outcome::Class(c) => self.current = self.table.of_class(c),
            Outcome::Rest => self.current = GraspId::REST,
            Outcome::Rejected => {}
        }
        (outcome, self.current)
    }

    /// The grasp table.
    pub fn table(&self) -> &GraspTable {
        &self.table
    }
}

/// The steps of a [`Decoder`], each owned, for one thread each.
pub struct Steps {
    /// Raw → conditioned.
    pub conditioner: Conditioner,
    /// Conditioned → features.
    pub features: Box<dyn FeatureExtractor>,
    /// Features → decision.
    pub classify: Classify,
    /// Decision → grasp.
    pub grasping: Grasping,
}

/// One run's decision path, planned.
pub struct Decoder {
    steps: Steps,
    conditioned: Array2<f64>,
    features: Vec<f64>,
}

/// A decided window.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindowDecision {
    /// The classifier's decision; `None` for a flawed window.
    pub decision: Option<Decision>,
    /// Its check.
    pub conditioned: Conditioned,
    /// What smoothing made of it.
    pub outcome: Outcome,
    /// The grasp the hand holds after it.
    pub grasp: GraspId,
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
        let n = features.len();
        let fresh = match run.adapt {
            Adaptation::Unsupervised => {
                Some(FeatureTracker::new(&model.classifier.preprocess.scaler))
            }
            _ => None,
        };
        Ok(Decoder {
            steps: Steps {
                conditioner: Conditioner {
                    filter: model.signal.filters().design(model.fs_hz)?,
                    calibrations: run.calibrations,
                    windowing,
                    channels: model.channels,
                    clip_run: crate::signal::clip_run(model.fs_hz),
                },
                features,
                classify: Classify {
                    classifier: model.classifier.compile(),
                    tracker: fresh.clone(),
                    fresh,
                    raw: vec![0.0; n],
                },
                grasping: Grasping {
                    smoother: Smoother::new(run.smoothing, model.classes.len())?,
                    table: run.grasps,
                    current: GraspId::REST,
                },
            },
            conditioned: Array2::zeros((model.channels, windowing.len)),
            features: vec![0.0; n],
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

    /// Decides one raw window (samples × channels) of `subject`: every step in turn.
    pub fn decide_window(
        &mut self,
        subject: &str,
        raw: ArrayView2<'_, f64>,
    ) -> Result<WindowDecision> {
        let s = &mut self.steps;
        let c = &mut s.conditioner;
        let cal = c.calibrations.of(subject)?;
        let conditioned = Conditioner::check(c.clip_run, cal, raw, self.conditioned.view_mut());
        let decision = match conditioned.flaw {
            Some(_) => None,
            None => {
                s.features
                    .extract(self.conditioned.view(), &mut self.features)?;
                Some(s.classify.decide(&mut self.features))
            }
        };
        let (outcome, grasp) = s.grasping.push(decision, conditioned.mav);
        Ok(WindowDecision {
            decision,
            conditioned,
            outcome,
            grasp,
        })
    }

    /// Decides one raw window of `subject` through conditioning, features and the
    /// classifier, without smoothing, and whether the window is clipped: every window gets a
    /// class (a window the calibration cannot condition is an error), where a stream would
    /// reject a clipped one. Offline evaluation scores this.
    pub fn decide(&mut self, subject: &str, raw: ArrayView2<'_, f64>) -> Result<(Decision, bool)> {
        let s = &mut self.steps;
        let c = &mut s.conditioner;
        let cal = c.calibrations.of(subject)?;
        cal.condition(raw, self.conditioned.view_mut())?;
        let clipped = crate::signal::clipped(raw, c.clip_run);
        s.features
            .extract(self.conditioned.view(), &mut self.features)?;
        Ok((s.classify.decide(&mut self.features), clipped))
    }

    /// Starts a new session (a new recording): adaptation forgets what it learnt.
    pub fn new_session(&mut self) {
        self.steps.classify.new_session();
    }

    /// The steps, borrowed (to time each).
    pub fn steps_mut(&mut self) -> &mut Steps {
        &mut self.steps
    }

    /// The steps, owned (to run each on its own thread).
    pub fn into_steps(self) -> Steps {
        self.steps
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
