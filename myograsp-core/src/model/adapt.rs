//! How a model meets a new session (`--adapt`): `none` keeps it as stored; `unsupervised`
//! tracks the session's feature statistics causally (a window is decided before it is learnt
//! from), here; `labelled:k` refits the classifier on the first k repetitions of each class
//! (`myograsp::train::adapt`); `labelled:k+unsupervised` refits so and then adapts
//! unsupervised. See `docs/cross-session.md`.

use core::str::FromStr;

use serde::{Deserialize, Serialize};

use super::scaler::Scaler;
use crate::error::{Error, Result};
use crate::prelude::*;

/// How a model meets a new session.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(tag = "kind", content = "repetitions", rename_all = "lowercase")]
pub enum Adaptation {
    /// The stored model and calibration.
    None,
    /// Causal tracking of the session's feature mean and spread, no labels.
    Unsupervised,
    /// Refit with the first k labelled repetitions of each class of the session.
    Labelled(usize),
    /// Refit as [`Adaptation::Labelled`], then adapt unsupervised for the rest of the
    /// session: what `myograsp adapt` followed by `stream --adapt unsupervised` does.
    #[serde(rename = "labelled+unsupervised")]
    LabelledThenUnsupervised(usize),
}

/// Which kind of adaptation, without its parameters: what reports and model files record.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AdaptationKind {
    /// No adaptation.
    None,
    /// Causal tracking of the feature statistics.
    Unsupervised,
    /// A labelled refit.
    Labelled,
    /// A labelled refit, then unsupervised adaptation.
    #[serde(rename = "labelled+unsupervised")]
    LabelledThenUnsupervised,
}

impl AdaptationKind {
    /// The name used on the command line and in reports.
    pub fn as_str(self) -> &'static str {
        match self {
            AdaptationKind::None => "none",
            AdaptationKind::Unsupervised => "unsupervised",
            AdaptationKind::Labelled => "labelled",
            AdaptationKind::LabelledThenUnsupervised => "labelled+unsupervised",
        }
    }
}

impl core::fmt::Display for AdaptationKind {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl Adaptation {
    /// Its kind.
    pub fn kind(&self) -> AdaptationKind {
        match self {
            Adaptation::None => AdaptationKind::None,
            Adaptation::Unsupervised => AdaptationKind::Unsupervised,
            Adaptation::Labelled(_) => AdaptationKind::Labelled,
            Adaptation::LabelledThenUnsupervised(_) => AdaptationKind::LabelledThenUnsupervised,
        }
    }

    /// The repetitions per class a labelled refit takes first, if it makes one.
    pub fn labelled_repetitions(&self) -> Option<usize> {
        match *self {
            Adaptation::Labelled(k) | Adaptation::LabelledThenUnsupervised(k) => Some(k),
            _ => None,
        }
    }

    /// How the decoder adapts after any labelled refit: `None` or `Unsupervised`.
    pub fn after_refit(&self) -> Adaptation {
        match self {
            Adaptation::Unsupervised | Adaptation::LabelledThenUnsupervised(_) => {
                Adaptation::Unsupervised
            }
            _ => Adaptation::None,
        }
    }
}

/// As `--adapt` spells it (`none`, `unsupervised`, `labelled:2`): what [`FromStr`] reads.
impl core::fmt::Display for Adaptation {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Adaptation::Labelled(k) => write!(f, "labelled:{k}"),
            Adaptation::LabelledThenUnsupervised(k) => write!(f, "labelled:{k}+unsupervised"),
            other => f.write_str(other.kind().as_str()),
        }
    }
}

impl FromStr for Adaptation {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "none" => Ok(Adaptation::None),
            "unsupervised" => Ok(Adaptation::Unsupervised),
            _ => match s.strip_prefix("labelled:") {
                Some(rest) => {
                    let (k, then) = match rest.strip_suffix("+unsupervised") {
                        Some(k) => (k, true),
                        None => (rest, false),
                    };
                    match k.parse::<usize>() {
                        Ok(k) if (1..=1000).contains(&k) => Ok(if then {
                            Adaptation::LabelledThenUnsupervised(k)
                        } else {
                            Adaptation::Labelled(k)
                        }),
                        _ => Err(Error::config(
                            "adaptation",
                            format!(
                                "`{s}`: labelled:<k> takes a repetition count from 1 to 1000"
                            ),
                        )),
                    }
                }
                None => Err(Error::config(
                    "adaptation",
                    format!(
                        "`{s}`: expected none, unsupervised, labelled:<k> or labelled:<k>+unsupervised"
                    ),
                )),
            },
        }
    }
}

/// Prior weight of the training statistics, in windows (100 s of 250 ms windows): the
/// session's statistics take over gradually. Chosen by measurement on both multi-day sets
/// (docs/cross-session.md): a prior of 40 windows followed each session too eagerly and lost
/// accuracy on unibo-inail; a prior of 1 000 or more helped unibo-inail a little more and
/// myo-armband less. At 400 it decided better than `none` on both sets, with both
/// configurations measured.
pub const TRACKER_PRIOR_WINDOWS: f64 = 400.0;
/// Memory of the tracker, in windows (10 min of 250 ms windows): older windows fade, so the
/// estimate follows a slow drift within a long session.
pub const TRACKER_MEMORY_WINDOWS: f64 = 2400.0;

/// Causal feature-statistics tracking: each raw feature is mapped from the session's running
/// mean and spread onto the training's, x ← (x − μₛ)/σₛ · σₜ + μₜ, so the stored scaler, PCA
/// and SVM see features distributed as in training. Starts at the training statistics.
#[derive(Clone, Debug)]
pub struct FeatureTracker {
    train_mean: Vec<f64>,
    train_sd: Vec<f64>,
    mean: Vec<f64>,
    var: Vec<f64>,
    count: f64,
}

impl FeatureTracker {
    /// A tracker starting at the training statistics held by `scaler`.
    pub fn new(scaler: &Scaler) -> Self {
        FeatureTracker {
            train_mean: scaler.mean.clone(),
            train_sd: scaler.scale.clone(),
            mean: scaler.mean.clone(),
            var: scaler.scale.iter().map(|s| s * s).collect(),
            count: TRACKER_PRIOR_WINDOWS,
        }
    }

    /// Maps a raw feature vector in place with the statistics learnt so far.
    pub fn map(&self, x: &mut [f64]) {
        for (i, v) in x.iter_mut().enumerate() {
            // A session spread below a thousandth of training's is a flat feature, not a
            // thousandfold gain: the floor keeps the map bounded.
            let sd = self.var[i].sqrt().max(1e-3 * self.train_sd[i]);
            *v = (*v - self.mean[i]) / sd * self.train_sd[i] + self.train_mean[i];
        }
    }

    /// Learns from one raw feature vector (after it was decided).
    pub fn learn(&mut self, x: &[f64]) {
        self.count = (self.count + 1.0).min(TRACKER_MEMORY_WINDOWS);
        let w = 1.0 / self.count;
        for (i, &v) in x.iter().enumerate() {
            if !v.is_finite() {
                continue;
            }
            let d = v - self.mean[i];
            self.mean[i] += w * d;
            self.var[i] = (1.0 - w) * (self.var[i] + w * d * d);
        }
    }
}

/// What a labelled refit did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdaptationRecord {
    /// Always [`AdaptationKind::Labelled`] (the field names the kind in the model file).
    pub kind: AdaptationKind,
    /// Repetitions of each class used.
    pub repetitions: usize,
    /// Windows of the session used with their labels.
    pub labelled_windows: usize,
    /// The stored model's accuracy on those windows before the refit.
    pub stored_accuracy_on_labelled: f64,
    /// Training windows kept beside them (0 when they were left out).
    pub kept_training_windows: usize,
    /// The session's files.
    pub sessions: Vec<String>,
}

#[cfg(test)]
mod tests {
    use super::*;
    #[allow(unused_imports)]
    use crate::prelude::*;

    #[test]
    fn adaptation_names_parse() {
        assert_eq!("none".parse::<Adaptation>().unwrap(), Adaptation::None);
        assert_eq!(
            "labelled:3".parse::<Adaptation>().unwrap(),
            Adaptation::Labelled(3)
        );
        assert_eq!(
            "labelled:2+unsupervised".parse::<Adaptation>().unwrap(),
            Adaptation::LabelledThenUnsupervised(2)
        );
        for a in [
            Adaptation::None,
            Adaptation::Unsupervised,
            Adaptation::Labelled(4),
            Adaptation::LabelledThenUnsupervised(1),
        ] {
            assert_eq!(a.to_string().parse::<Adaptation>().unwrap(), a);
        }
        for bad in [
            "labelled:0",
            "labelled:x",
            "labelled",
            "semi",
            "labelled:0+unsupervised",
            "labelled:1+none",
        ] {
            let e = bad.parse::<Adaptation>().unwrap_err().to_string();
            assert!(e.contains("adaptation"), "{e}");
        }
    }

    #[test]
    fn the_tracker_maps_a_shifted_session_onto_training() {
        let scaler = Scaler {
            mean: vec![1.0, 10.0],
            scale: vec![0.5, 2.0],
        };
        let mut t = FeatureTracker::new(&scaler);
        let mut x = [1.0, 10.0];
        t.map(&mut x);
        assert_eq!(x, [1.0, 10.0], "untrained, the map is the identity");
        // A session whose features are doubled and offset.
        let mut rng = crate::rng::Rng::new(5);
        for _ in 0..20_000 {
            let v = [
                2.0 * (1.0 + 0.5 * rng.normal()) + 3.0,
                2.0 * (10.0 + 2.0 * rng.normal()) + 3.0,
            ];
            t.learn(&v);
        }
        let mut x = [2.0 * 1.5 + 3.0, 2.0 * 8.0 + 3.0];
        t.map(&mut x);
        assert!(
            (x[0] - 1.5).abs() < 0.05 && (x[1] - 8.0).abs() < 0.2,
            "{x:?}"
        );
    }
}
