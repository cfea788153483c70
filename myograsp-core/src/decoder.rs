//! The decision path as one object: conditioning (a subject's [`Calibration`]) →
//! features → (adaptation) → scaler → PCA → SVM or LDA → calibrated confidence → smoothing →
//! grasp. Live samples enter by [`Decoder::push`] (filter, window ring, then every step);
//! whole windows by [`Decoder::decide_window`]. Every command decides through it, and a
//! microcontroller does too. After [`Decoder::new`] nothing allocates per window.
//!
//! The steps are public so that the host's stream can run each on its own thread
//! ([`Decoder::into_steps`]) and its benchmark can time each.

use ndarray::{Array2, ArrayView2, ArrayViewMut2};

use crate::error::{Error, Result};
use crate::features::FeatureExtractor;
use crate::grasp::{GraspId, GraspTable};
use crate::model::adapt::FeatureTracker;
use crate::model::classifier::{CompiledClassifier, Decision};
use crate::model::smoothing::{Outcome, Smoother};
use crate::prelude::*;
use crate::signal::{clipped, Calibration, FilterDesign, FilterState, Windowing};
use crate::window::WindowRing;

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

/// Step 1: raw samples → conditioned window, with a subject's calibration.
#[derive(Clone, Debug)]
pub struct Conditioner {
    filter: Option<FilterDesign>,
    windowing: Windowing,
    channels: usize,
    clip_run: usize,
}

impl Conditioner {
    /// Conditioning of `channels` channels windowed by `windowing`, after `filter` (when the
    /// model filters its samples), refusing windows with a flat top of `clip_run` samples
    /// ([`crate::signal::clip_run`]).
    pub fn new(
        filter: Option<FilterDesign>,
        windowing: Windowing,
        channels: usize,
        clip_run: usize,
    ) -> Self {
        Conditioner {
            filter,
            windowing,
            channels,
            clip_run,
        }
    }

    /// A zero-state filter for a new stream segment, when the model filters its samples:
    /// every raw sample goes through it, in order, before it enters a window (offline, the
    /// whole trial went through the same filter, the host's `signal::filter::apply`).
    pub fn filter_state(&self) -> Option<FilterState> {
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
        } else if clipped(raw, clip_run) {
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
#[derive(Clone, Debug)]
pub struct Classify {
    classifier: CompiledClassifier,
    tracker: Option<FeatureTracker>,
    fresh: Option<FeatureTracker>,
    learn_means: bool,
    raw: Vec<f64>,
}

impl Classify {
    /// The classifier step; `tracker` (the scaler's, fresh) when the run tracks the
    /// session's feature statistics, and `learn_means` when an LDA's class means follow the
    /// session (a run adapting unsupervised learns them with or without the tracker; after
    /// a labelled refit, without).
    pub fn new(
        classifier: CompiledClassifier,
        tracker: Option<FeatureTracker>,
        learn_means: bool,
    ) -> Self {
        let n = classifier.input_len();
        Classify {
            classifier,
            tracker: tracker.clone(),
            fresh: tracker,
            learn_means,
            raw: vec![0.0; n],
        }
    }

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
        if self.learn_means {
            // An LDA moves its class means toward the session's (causal EM).
            self.classifier.learn();
        }
        d
    }

    /// One-vs-one votes per class of the latest decision (all zero for an LDA).
    pub fn votes(&self) -> &[u32] {
        self.classifier.votes()
    }

    /// Every class's calibrated probability for the latest decision, when the model has
    /// them (an SVM with pair sigmoids, an LDA).
    pub fn probabilities(&self) -> Option<&[f64]> {
        self.classifier.probabilities()
    }

    /// Starts a new session: adaptation forgets what it learnt.
    pub fn new_session(&mut self) {
        self.tracker.clone_from(&self.fresh);
        self.classifier.new_session();
    }

    /// The compiled classifier.
    pub fn classifier(&self) -> &CompiledClassifier {
        &self.classifier
    }
}

/// Step 4: smoothing and the grasp the hand is sent.
#[derive(Clone, Debug)]
pub struct Grasping {
    smoother: Smoother,
    table: GraspTable,
    current: GraspId,
}

impl Grasping {
    /// Smoothing by `smoother` into the grasps of `table`, starting open (`rest`).
    pub fn new(smoother: Smoother, table: GraspTable) -> Self {
        Grasping {
            smoother,
            table,
            current: GraspId::REST,
        }
    }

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

/// One run's decision path, from raw samples to the grasp: the [`Steps`] in turn, with
/// every buffer owned (nothing allocates per window).
pub struct Decoder {
    steps: Steps,
    ring: WindowRing,
    raw: Array2<f64>,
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
    /// The decision path of `steps`, its buffers sized once.
    pub fn new(steps: Steps) -> Result<Self> {
        let c = &steps.conditioner;
        let (w, ch) = (c.windowing, c.channels);
        if w.len == 0 || w.inc == 0 || ch == 0 {
            return Err(Error::config(
                "signal",
                format!(
                    "a window of {} samples every {} over {ch} channels",
                    w.len, w.inc
                ),
            ));
        }
        let n = steps.features.len();
        if n != steps.classify.classifier.input_len() {
            return Err(Error::data(
                "decoder",
                format!(
                    "the features give {n} values, the classifier takes {}",
                    steps.classify.classifier.input_len()
                ),
            ));
        }
        Ok(Decoder {
            ring: WindowRing::new(w, ch, c.filter_state()),
            raw: Array2::zeros((w.len, ch)),
            conditioned: Array2::zeros((ch, w.len)),
            features: vec![0.0; n],
            steps,
        })
    }

    /// Pushes one frame of raw samples (one per channel) of a live segment conditioned by
    /// `cal`: filtered into the window ring, and, when a window ends with it, decided by
    /// every step. Frames of one segment must come in order; a new segment begins with
    /// [`Self::new_segment`].
    pub fn push(&mut self, cal: &Calibration, frame: &[f64]) -> Result<Option<WindowDecision>> {
        if frame.len() != self.steps.conditioner.channels {
            return Err(Error::data(
                "decoder input",
                format!(
                    "a frame of {} samples for {} channels",
                    frame.len(),
                    self.steps.conditioner.channels
                ),
            ));
        }
        if !self.ring.push(frame) {
            return Ok(None);
        }
        self.ring.unroll_into(self.raw.view_mut());
        let (steps, conditioned, features) =
            (&mut self.steps, &mut self.conditioned, &mut self.features);
        decide_all(steps, conditioned, features, cal, self.raw.view()).map(Some)
    }

    /// Pushes interleaved frames (`samples.len()` a multiple of the channel count) and
    /// calls `each` with every window decided, in order.
    pub fn push_samples(
        &mut self,
        cal: &Calibration,
        samples: &[f64],
        mut each: impl FnMut(WindowDecision),
    ) -> Result<()> {
        let ch = self.steps.conditioner.channels;
        if !samples.len().is_multiple_of(ch) {
            return Err(Error::data(
                "decoder input",
                format!(
                    "{} samples are not whole frames of {ch} channels",
                    samples.len()
                ),
            ));
        }
        for frame in samples.chunks_exact(ch) {
            if let Some(d) = self.push(cal, frame)? {
                each(d);
            }
        }
        Ok(())
    }

    /// A new live segment (after a gap, or another recording): the window ring empties and
    /// the filter restarts from zero state. Adaptation keeps what it learnt.
    pub fn new_segment(&mut self) {
        self.ring.reset();
    }

    /// Decides one raw window (samples × channels) conditioned by `cal`: every step in
    /// turn. A flawed window is not classified, and keeps the current grasp.
    pub fn decide_window(
        &mut self,
        cal: &Calibration,
        raw: ArrayView2<'_, f64>,
    ) -> Result<WindowDecision> {
        decide_all(
            &mut self.steps,
            &mut self.conditioned,
            &mut self.features,
            cal,
            raw,
        )
    }

    /// Decides one raw window conditioned by `cal` through conditioning, features and the
    /// classifier, without smoothing, and whether the window is clipped: every window gets a
    /// class (a window the calibration cannot condition is an error), where a stream would
    /// reject a clipped one. Offline evaluation scores this.
    pub fn decide(
        &mut self,
        cal: &Calibration,
        raw: ArrayView2<'_, f64>,
    ) -> Result<(Decision, bool)> {
        let s = &mut self.steps;
        cal.condition(raw, self.conditioned.view_mut())?;
        let clipped = clipped(raw, s.conditioner.clip_run);
        s.features
            .extract(self.conditioned.view(), &mut self.features)?;
        Ok((s.classify.decide(&mut self.features), clipped))
    }

    /// Starts a new session (a new recording): adaptation forgets what it learnt, and the
    /// window ring starts a new segment.
    pub fn new_session(&mut self) {
        self.steps.classify.new_session();
        self.ring.reset();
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

/// Every step on one raw window, into the decoder's buffers (a free function so that
/// [`Decoder::push`] can pass its own window buffer beside them).
fn decide_all(
    s: &mut Steps,
    conditioned_buf: &mut Array2<f64>,
    features: &mut [f64],
    cal: &Calibration,
    raw: ArrayView2<'_, f64>,
) -> Result<WindowDecision> {
    let c = &s.conditioner;
    let conditioned = Conditioner::check(c.clip_run, cal, raw, conditioned_buf.view_mut());
    let decision = match conditioned.flaw {
        Some(_) => None,
        None => {
            s.features.extract(conditioned_buf.view(), features)?;
            Some(s.classify.decide(features))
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
