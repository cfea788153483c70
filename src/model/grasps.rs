//! Classes to grasps: the `[hand.labels]` map, and the table a decoder resolves from it once,
//! so a decision carries a [`GraspId`] and no grasp name is looked up or allocated per
//! window.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Class name → grasp name (TOML `[hand.labels]`); unmapped classes keep their own name.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HandConfig {
    /// The label mapping.
    pub labels: BTreeMap<String, String>,
}

impl Default for HandConfig {
    fn default() -> Self {
        let pairs = [
            ("cyl", "power"),
            ("tip", "precision"),
            ("hook", "hook"),
            ("lat", "pinch"),
            ("palm", "palm-up"),
            ("spher", "oblique"),
        ];
        HandConfig {
            labels: pairs
                .iter()
                .map(|(a, b)| (a.to_string(), b.to_string()))
                .collect(),
        }
    }
}

impl HandConfig {
    /// Checks that every grasp name is a plain token: a name travels inside a hand command.
    /// Whether the library knows it is checked when a stream starts, against the library
    /// it drives.
    pub fn check(&self) -> Result<()> {
        for (class, grasp) in &self.labels {
            if !is_grasp_token(grasp) {
                return Err(Error::config(
                    format!("hand.labels.{}", serde_json::Value::from(class.as_str())),
                    format!(
                        "{} is not a grasp name (letters, digits, `-`, `_`, `.`; at most 64)",
                        serde_json::Value::from(grasp.as_str())
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// Whether `name` may travel in a hand command ([`crate::control::grasps::is_grasp_name`]).
pub fn is_grasp_token(name: &str) -> bool {
    crate::control::grasps::is_grasp_name(name.as_bytes())
}

impl HandConfig {
    /// The grasp of a class name.
    pub fn grasp_of<'a>(&'a self, class: &'a str) -> &'a str {
        self.labels.get(class).map(String::as_str).unwrap_or(class)
    }
}

/// A grasp of a [`GraspTable`]: an index into its names. [`GraspId::REST`] is `rest`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct GraspId(u16);

impl GraspId {
    /// The open hand, `rest`.
    pub const REST: GraspId = GraspId(0);

    /// The index into the table's names.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// Every class of a model resolved to a grasp: checked once, before any window.
#[derive(Clone, Debug, PartialEq)]
pub struct GraspTable {
    /// Grasp names, `rest` first; each distinct grasp once.
    names: Vec<String>,
    /// The grasp of each class.
    of_class: Vec<GraspId>,
}

impl GraspTable {
    /// Resolves `classes` through `labels`. With `library` (the grasps the hand it drives
    /// knows), every class must map to one of them or to `rest`, by a name a hand command
    /// can carry: an unmapped class is an error now, not a command the hand would be sent
    /// later.
    pub fn resolve(
        classes: &[String],
        labels: &HandConfig,
        library: Option<&[String]>,
    ) -> Result<Self> {
        labels.check()?;
        let mut names = vec!["rest".to_string()];
        let mut of_class = Vec::with_capacity(classes.len());
        for c in classes {
            let g = labels.grasp_of(c);
            if library.is_some() && !is_grasp_token(g) {
                return Err(Error::config(
                    "hand.labels",
                    format!(
                        "class {} has no grasp name that a hand command can carry; map it in [hand.labels]",
                        serde_json::Value::from(c.as_str())
                    ),
                ));
            }
            if let Some(lib) = library {
                if g != "rest" && !lib.iter().any(|n| n == g) {
                    return Err(Error::config(
                        "hand.labels",
                        format!(
                            "class {} maps to {}, which is not a grasp of the library (rest, {}); map it in [hand.labels]",
                            serde_json::Value::from(c.as_str()),
                            serde_json::Value::from(g),
                            lib.join(", ")
                        ),
                    ));
                }
            }
            let id = match names.iter().position(|n| n == g) {
                Some(i) => i,
                None => {
                    names.push(g.to_string());
                    names.len() - 1
                }
            };
            of_class.push(GraspId(u16::try_from(id).map_err(|_| {
                Error::config("hand.labels", "more than 65 535 distinct grasps")
            })?));
        }
        Ok(GraspTable { names, of_class })
    }

    /// The grasp of class `c`.
    pub fn of_class(&self, c: usize) -> GraspId {
        self.of_class.get(c).copied().unwrap_or(GraspId::REST)
    }

    /// The grasp a labelled window should be given: its class's grasp, `rest` for `rest`,
    /// `None` for a label that is neither (not judged).
    pub fn expected(&self, classes: &[String], label: &str) -> Option<GraspId> {
        match classes.iter().position(|c| c == label) {
            Some(c) => Some(self.of_class(c)),
            None => (label == "rest").then_some(GraspId::REST),
        }
    }

    /// The name of a grasp.
    pub fn name(&self, g: GraspId) -> &str {
        self.name_at(g.index())
    }

    /// The name of the `i`-th grasp (`rest` is 0).
    pub fn name_at(&self, i: usize) -> &str {
        self.names.get(i).map_or("rest", String::as_str)
    }

    /// Number of distinct grasps, `rest` included.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Never true: `rest` is always there.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classes_resolve_once_and_unknown_grasps_are_refused() {
        let classes: Vec<String> = ["cyl", "tip", "rest"].map(String::from).to_vec();
        let labels = HandConfig::default();
        let t = GraspTable::resolve(&classes, &labels, None).unwrap();
        assert_eq!(t.name(t.of_class(0)), "power");
        assert_eq!(t.name(t.of_class(1)), "precision");
        assert_eq!(t.of_class(2), GraspId::REST);
        assert_eq!(t.expected(&classes, "rest"), Some(GraspId::REST));
        assert_eq!(t.expected(&classes, "other"), None);
        let lib = vec!["power".to_string()];
        let e = GraspTable::resolve(&classes, &labels, Some(&lib))
            .unwrap_err()
            .to_string();
        assert!(e.contains("\"tip\"") && e.contains("precision"), "{e}");
    }
}
