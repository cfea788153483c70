//! Cross-validation progress saved to a file after every (fold, γ) unit, so that a long grid
//! search that is stopped (a pooled search with the libsvm grid takes hours) resumes where it
//! was instead of starting again. A unit holds the fold's predictions for every C of its γ;
//! the results of a resumed search are the same as those of an uninterrupted one.
//!
//! One file may hold several searches (the grid search and the evaluation, every subject of
//! `--per-subject`), each under a fingerprint of everything its results depend on: the
//! feature values, labels, fold assignment, grid, solver tolerance, front-end settings and
//! [`RESULTS_REVISION`].

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Format version of the checkpoint file.
pub const CHECKPOINT_VERSION: u32 = 1;

/// Revision of the code that computes a unit's results: the SMO solver and prediction. Bump
/// it with any change that can move a single prediction (3: folds are decided by the
/// shipped compiled classifier; 4: training kernels in `f32` through the SIMD kernel row;
/// 5: Newton steps in the solver; 6: AVX2 distances summed in component order); a search
/// saved by another revision is then started afresh instead of being mixed with this
/// revision's units.
pub const RESULTS_REVISION: u32 = 6;

/// The results of one (fold, γ) unit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Unit {
    /// Fold index.
    pub fold: usize,
    /// Index of γ in the grid's γ axis.
    pub gamma_index: usize,
    /// Correct validation windows for each C (in the C axis order).
    pub correct: Vec<usize>,
    /// Predicted class of each validation window (in the fold's order), for each C.
    pub predictions: Vec<Vec<u8>>,
    /// SMO runs of the unit that stopped at the solver's iteration cap.
    pub unconverged: usize,
    /// SMO runs of the unit that the search's budget stopped (see
    /// [`super::search::SearchBudget`]).
    #[serde(default)]
    pub budget_stops: usize,
    /// A one-point search's pair decision values of each validation window (in the fold's
    /// order), from which training fits the probability sigmoids.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decisions: Option<Vec<Vec<f64>>>,
}

/// The saved progress of one search.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
struct Search {
    /// Wall time spent on the search so far, in seconds, over every run.
    seconds: f64,
    units: Vec<Unit>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
struct FileContents {
    format: String,
    version: u32,
    searches: BTreeMap<String, Search>,
}

const FORMAT: &str = "myograsp-checkpoint";

/// A checkpoint file opened for one search (the one named by its fingerprint).
#[derive(Debug)]
pub struct Checkpoint {
    path: PathBuf,
    key: String,
    contents: FileContents,
}

impl Checkpoint {
    /// Opens `path` for the search `fingerprint`: its saved units if the file has them, none
    /// if the file does not exist yet. A file that is not a checkpoint, or of another
    /// version, is an error (it is not overwritten).
    pub fn open(path: &Path, fingerprint: u64) -> Result<Self> {
        let key = format!("{fingerprint:016x}");
        let contents = match std::fs::read_to_string(path) {
            Ok(text) => {
                let c: FileContents = serde_json::from_str(&text).map_err(|e| {
                    Error::data(
                        path.display().to_string(),
                        format!("not a readable checkpoint ({e}); delete it to start afresh"),
                    )
                })?;
                if c.format != FORMAT || c.version != CHECKPOINT_VERSION {
                    return Err(Error::data(
                        path.display().to_string(),
                        format!(
                            "checkpoint format {:?} version {} (this build reads {FORMAT:?} \
                             version {CHECKPOINT_VERSION}); delete it to start afresh",
                            c.format, c.version
                        ),
                    ));
                }
                c
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => FileContents {
                format: FORMAT.into(),
                version: CHECKPOINT_VERSION,
                searches: BTreeMap::new(),
            },
            Err(e) => return Err(Error::io(path, e)),
        };
        Ok(Checkpoint {
            path: path.to_path_buf(),
            key,
            contents,
        })
    }

    fn search(&self) -> Option<&Search> {
        self.contents.searches.get(&self.key)
    }

    /// The saved unit of (`fold`, `gamma_index`), if any.
    pub fn unit(&self, fold: usize, gamma_index: usize) -> Option<&Unit> {
        self.search()?
            .units
            .iter()
            .find(|u| u.fold == fold && u.gamma_index == gamma_index)
    }

    /// Wall time the earlier runs spent on this search.
    pub fn seconds(&self) -> f64 {
        self.search().map_or(0.0, |s| s.seconds)
    }

    /// Number of saved units of this search.
    pub fn units(&self) -> usize {
        self.search().map_or(0, |s| s.units.len())
    }

    /// Adds `unit`, sets the search's total wall time to `seconds`, and rewrites the file
    /// (through a temporary file and a rename, so a stop mid-write leaves the old one).
    pub fn record(&mut self, unit: Unit, seconds: f64) -> Result<()> {
        let s = self.contents.searches.entry(self.key.clone()).or_default();
        s.units
            .retain(|u| !(u.fold == unit.fold && u.gamma_index == unit.gamma_index));
        s.units.push(unit);
        s.seconds = seconds;
        let text = serde_json::to_string(&self.contents)
            .map_err(|e| Error::source(format!("writing {}", self.path.display()), e))?;
        let mut tmp = self.path.clone().into_os_string();
        tmp.push(".tmp");
        let tmp = PathBuf::from(tmp);
        std::fs::write(&tmp, text).map_err(|e| Error::io(&tmp, e))?;
        std::fs::rename(&tmp, &self.path).map_err(|e| Error::io(&self.path, e))
    }
}

/// FNV-1a, 64 bits: a stable hash (unlike `std`'s, the same in every build) for
/// fingerprints.
#[derive(Clone, Debug)]
pub struct Fingerprint(u64);

impl Default for Fingerprint {
    fn default() -> Self {
        Fingerprint(0xcbf2_9ce4_8422_2325)
    }
}

impl Fingerprint {
    /// Adds bytes.
    pub fn bytes(&mut self, b: &[u8]) -> &mut Self {
        for &x in b {
            self.0 ^= u64::from(x);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
        self
    }

    /// Adds numbers by their bit patterns.
    pub fn f64s(&mut self, v: impl IntoIterator<Item = f64>) -> &mut Self {
        for x in v {
            self.bytes(&x.to_bits().to_le_bytes());
        }
        self
    }

    /// Adds integers.
    pub fn usizes(&mut self, v: impl IntoIterator<Item = usize>) -> &mut Self {
        for x in v {
            self.bytes(&(x as u64).to_le_bytes());
        }
        self
    }

    /// The hash.
    pub fn finish(&self) -> u64 {
        self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit(fold: usize, gamma_index: usize) -> Unit {
        Unit {
            fold,
            gamma_index,
            correct: vec![3, 4],
            predictions: vec![vec![0, 1, 2], vec![1, 1, 2]],
            unconverged: 0,
            budget_stops: 0,
            decisions: None,
        }
    }

    #[test]
    fn units_survive_a_reopen_and_searches_stay_apart() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ck.json");
        let mut a = Checkpoint::open(&path, 1).unwrap();
        assert_eq!(a.units(), 0);
        a.record(unit(0, 0), 1.5).unwrap();
        a.record(unit(0, 1), 2.5).unwrap();
        let mut b = Checkpoint::open(&path, 2).unwrap();
        assert_eq!(b.units(), 0, "another fingerprint sees none of it");
        b.record(unit(1, 0), 9.0).unwrap();
        let a = Checkpoint::open(&path, 1).unwrap();
        assert_eq!(a.units(), 2);
        assert_eq!(a.unit(0, 1), Some(&unit(0, 1)));
        assert_eq!(a.unit(1, 0), None);
        assert_eq!(a.seconds(), 2.5);
        assert_eq!(Checkpoint::open(&path, 2).unwrap().units(), 1);
    }

    #[test]
    fn a_foreign_or_corrupt_file_is_refused_not_overwritten() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ck.json");
        std::fs::write(
            &path,
            "{\"format\":\"myograsp-checkpoint\",\"version\":99,\"searches\":{}}",
        )
        .unwrap();
        let e = Checkpoint::open(&path, 1).unwrap_err().to_string();
        assert!(e.contains("version 99"), "{e}");
        std::fs::write(&path, "{\"format\":").unwrap();
        let e = Checkpoint::open(&path, 1).unwrap_err().to_string();
        assert!(e.contains("ck.json") && e.contains("checkpoint"), "{e}");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "{\"format\":");
    }

    #[test]
    fn fingerprints_see_every_bit() {
        let h = |v: f64| Fingerprint::default().f64s([1.0, v]).finish();
        assert_ne!(h(0.0), h(-0.0));
        assert_ne!(h(1.0), h(f64::from_bits(1.0f64.to_bits() + 1)));
        assert_eq!(h(2.0), h(2.0));
    }
}
