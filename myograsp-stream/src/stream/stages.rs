//! The stream's stages: thin thread adapters around the [`Decoder`](crate::model::Decoder)'s
//! steps. Each takes messages from upstream, runs its step, and passes the result on; a
//! stage whose neighbour hung up ends with [`StageEnd::Stopped`], so the stage that failed
//! first is the one reported.

use std::sync::Arc;
use std::time::Instant;

use crossbeam_channel::{Receiver, Sender};
use ndarray::{ArrayView2, ArrayViewMut2};

use super::source::{Segment, SourceEvent};
use super::summary::MAX_CLASSES;
use crate::error::Error;
use crate::features::FeatureExtractor;
use crate::model::decoder::{Classify, Conditioner, Flaw};
use crate::model::Calibrations;
use crate::model::Decision;
use crate::signal::Calibration;
use myograsp_core::window::WindowRing;

/// How a stage ended, when not by its input running out.
#[derive(Debug)]
pub enum StageEnd {
    /// A neighbouring stage hung up: the stream is stopping for a reason found elsewhere.
    Stopped,
    /// This stage failed.
    Failed(Error),
}

impl From<Error> for StageEnd {
    fn from(e: Error) -> Self {
        StageEnd::Failed(e)
    }
}

impl From<myograsp_core::Error> for StageEnd {
    fn from(e: myograsp_core::Error) -> Self {
        StageEnd::Failed(e.into())
    }
}

/// A stage's result.
pub type StageResult<T = ()> = std::result::Result<T, StageEnd>;

/// A failure of `stage`.
pub fn stage_err(stage: &str, e: impl std::fmt::Display) -> Error {
    Error::data(format!("stream stage `{stage}`"), e.to_string())
}

/// What travels with a window through the stages.
pub struct WindowMeta {
    /// Sequence number, from 0.
    pub seq: u64,
    /// Global index of its last sample.
    pub end_sample: u64,
    /// First sample within its segment.
    pub start: usize,
    /// The segment it belongs to.
    pub segment: Arc<Segment>,
    /// Mean absolute conditioned value.
    pub mav: f64,
    /// Why it must not be decided.
    pub flaw: Option<Flaw>,
    /// Samples of the window interpolated across short gaps of the source (decided all
    /// the same, and flagged in the decision record).
    pub bridged: u32,
    /// When its samples entered the pipeline.
    pub entered: Instant,
}

/// A conditioned window (channels × samples, row-major).
pub struct WindowMsg {
    /// Its metadata.
    pub meta: WindowMeta,
    /// The conditioned samples.
    pub data: Vec<f64>,
}

/// A window's features.
pub struct FeatureMsg {
    /// Its metadata.
    pub meta: WindowMeta,
    /// The raw feature vector.
    pub features: Vec<f64>,
}

/// A window's decision.
pub struct DecisionMsg {
    /// Its metadata.
    pub meta: WindowMeta,
    /// The classifier's decision (`None` for a flawed window).
    pub decision: Option<Decision>,
    /// One-vs-one votes per class.
    pub votes: [u32; MAX_CLASSES],
    /// Every class's calibrated probability, when the model has them and the window was
    /// decided.
    pub probabilities: Option<[f64; MAX_CLASSES]>,
}

/// Channels of the windowing stage.
pub struct WindowingIo {
    /// Source events in.
    pub rx: Receiver<SourceEvent>,
    /// Windows out.
    pub tx: Sender<WindowMsg>,
    /// Window buffers coming back for reuse.
    pub free: Receiver<Vec<f64>>,
    /// One credit per window allowed in flight.
    pub credits: Receiver<()>,
}

/// Windowing and conditioning: the core's [`WindowRing`] of the latest samples per segment
/// (filtered as they enter), unrolled into a window every increment, conditioned with the
/// segment subject's calibration.
pub fn windowing(
    conditioner: Conditioner,
    mut calibrations: Calibrations,
    io: WindowingIo,
    realtime: bool,
) -> StageResult {
    let (len, ch) = (conditioner.windowing().len, conditioner.channels());
    let mut ring = WindowRing::new(conditioner.windowing(), ch, conditioner.filter_state());
    let mut raw = ndarray::Array2::<f64>::zeros((len, ch));
    let mut global = 0u64;
    let mut seq = 0u64;
    let mut segment: Option<(Arc<Segment>, Calibration)> = None;
    // Which samples of the ring were interpolated, how many of them are in the window, and
    // how many of the samples still to come are.
    let mut bridged_ring = vec![false; len];
    let mut bridged_in_ring = 0u32;
    let mut bridged_next = 0u64;
    for ev in io.rx {
        match ev {
            SourceEvent::Segment(s) => {
                let cal = calibrations.of(&s.subject)?.clone();
                segment = Some((s, cal));
                ring.reset();
                bridged_ring.fill(false);
                bridged_in_ring = 0;
                bridged_next = 0;
            }
            SourceEvent::Bridged(n) => bridged_next += n,
            SourceEvent::Samples(data) => {
                // The samples enter the pipeline now (time spent queued in front of it in
                // `--speed max` is the replay's, not the pipeline's).
                let entered = Instant::now();
                let (seg, cal) = segment
                    .as_ref()
                    .ok_or_else(|| stage_err("windowing", "samples before a segment"))?;
                for sample in data.chunks_exact(ch) {
                    let is_bridged = bridged_next > 0;
                    bridged_next = bridged_next.saturating_sub(1);
                    let slot = ring.slot_of(ring.count());
                    let was_bridged = std::mem::replace(&mut bridged_ring[slot], is_bridged);
                    bridged_in_ring =
                        bridged_in_ring + u32::from(is_bridged) - u32::from(was_bridged);
                    let window_ends = ring.push(sample);
                    global += 1;
                    if !window_ends {
                        continue;
                    }
                    io.credits.recv().map_err(|_| StageEnd::Stopped)?;
                    // Waiting for a credit is the replay being held back, not pipeline
                    // latency: the window enters when it may proceed.
                    let entered = if realtime { entered } else { Instant::now() };
                    ring.unroll_into(raw.view_mut());
                    let mut buf = io.free.try_recv().unwrap_or_else(|_| vec![0.0; ch * len]);
                    let view = ArrayViewMut2::from_shape((ch, len), &mut buf)
                        .map_err(|e| stage_err("windowing", e))?;
                    let checked = conditioner.condition(cal, raw.view(), view);
                    let meta = WindowMeta {
                        seq,
                        end_sample: global - 1,
                        start: ring.count() - len,
                        segment: seg.clone(),
                        mav: checked.mav,
                        flaw: checked.flaw,
                        bridged: bridged_in_ring,
                        entered,
                    };
                    seq += 1;
                    io.tx
                        .send(WindowMsg { meta, data: buf })
                        .map_err(|_| StageEnd::Stopped)?;
                }
            }
        }
    }
    Ok(())
}

/// Channels of the features stage.
pub struct FeaturesIo {
    /// Windows in.
    pub rx: Receiver<WindowMsg>,
    /// Features out.
    pub tx: Sender<FeatureMsg>,
    /// Window buffers sent back.
    pub free_back: Sender<Vec<f64>>,
    /// Feature buffers coming back for reuse.
    pub free: Receiver<Vec<f64>>,
}

/// Feature extraction of every sound window (`channels` × `len` samples); `panic_at` injects
/// a fault at that window (the reliability tests).
pub fn features(
    mut ex: Box<dyn FeatureExtractor>,
    (channels, len): (usize, usize),
    panic_at: Option<u64>,
    io: FeaturesIo,
) -> StageResult {
    let n = ex.len();
    for msg in io.rx {
        if panic_at == Some(msg.meta.seq) {
            panic!("injected fault: features stage at window {}", msg.meta.seq);
        }
        let mut f = io.free.try_recv().unwrap_or_else(|_| vec![0.0; n]);
        if msg.meta.flaw.is_none() {
            let view = ArrayView2::from_shape((channels, len), &msg.data)
                .map_err(|e| stage_err("features", e))?;
            ex.extract(view, &mut f)?;
        }
        let _ = io.free_back.try_send(msg.data);
        io.tx
            .send(FeatureMsg {
                meta: msg.meta,
                features: f,
            })
            .map_err(|_| StageEnd::Stopped)?;
    }
    Ok(())
}

/// Channels of the classifier stage.
pub struct ClassifyIo {
    /// Features in.
    pub rx: Receiver<FeatureMsg>,
    /// Decisions out.
    pub tx: Sender<DecisionMsg>,
    /// Feature buffers sent back.
    pub free_back: Sender<Vec<f64>>,
}

/// The classifier (with unsupervised adaptation when planned) on every sound window.
pub fn classify(mut step: Classify, classes: usize, io: ClassifyIo) -> StageResult {
    for mut msg in io.rx {
        let mut votes = [0u32; MAX_CLASSES];
        let mut probabilities = None;
        let decision = if msg.meta.flaw.is_none() {
            let d = step.decide(&mut msg.features);
            votes[..classes].copy_from_slice(step.votes());
            probabilities = step.probabilities().map(|p| {
                let mut all = [0.0; MAX_CLASSES];
                all[..classes].copy_from_slice(&p[..classes]);
                all
            });
            Some(d)
        } else {
            None
        };
        let _ = io.free_back.try_send(msg.features);
        io.tx
            .send(DecisionMsg {
                meta: msg.meta,
                decision,
                votes,
                probabilities,
            })
            .map_err(|_| StageEnd::Stopped)?;
    }
    Ok(())
}
