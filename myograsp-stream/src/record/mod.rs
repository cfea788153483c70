//! Guided recording sessions (`myograsp record`): a cue schedule read from a protocol file
//! (rest, then each grasp in turn, with a countdown, for a number of repetitions, as
//! BioPatRec's recording sessions run), and a recorder that labels every incoming sample
//! with the phase it falls in and writes it to a myograsp CSV as it arrives.
//!
//! The schedule runs on the **sample count**, not the wall clock: with a live amplifier the
//! two agree, and a recording on standard input is labelled exactly the same way. A gap
//! that the source reports (serial frames lost by the counter) advances the schedule by the
//! lost samples, so the labels stay aligned with the cues the wearer saw; the lost samples
//! are counted and reported, never invented. See `docs/recording.md`.

mod protocol;
mod recorder;

pub use protocol::{Block, CueSpec, MvcSpec, Phase, PhaseKind, Protocol};
pub use recorder::{Cue, Gap, RecordReport, Recorder};
