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

pub use myograsp_core::grasp::{GraspId, GraspTable};

/// Resolves `classes` through `labels`. With `library` (the grasps the hand it drives
/// knows), every class must map to one of them or to `rest`, by a name a hand command can
/// carry: an unmapped class is an error now, not a command the hand would be sent later.
pub fn resolve_grasps(
    classes: &[String],
    labels: &HandConfig,
    library: Option<&[String]>,
) -> Result<GraspTable> {
    labels.check()?;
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
    }
    Ok(GraspTable::from_grasps(
        classes.iter().map(|c| labels.grasp_of(c)),
    )?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classes_resolve_once_and_unknown_grasps_are_refused() {
        let classes: Vec<String> = ["cyl", "tip", "rest"].map(String::from).to_vec();
        let labels = HandConfig::default();
        let t = resolve_grasps(&classes, &labels, None).unwrap();
        assert_eq!(t.name(t.of_class(0)), "power");
        assert_eq!(t.name(t.of_class(1)), "precision");
        assert_eq!(t.of_class(2), GraspId::REST);
        assert_eq!(t.expected(&classes, "rest"), Some(GraspId::REST));
        assert_eq!(t.expected(&classes, "other"), None);
        let lib = vec!["power".to_string()];
        let e = resolve_grasps(&classes, &labels, Some(&lib))
            .unwrap_err()
            .to_string();
        assert!(e.contains("\"tip\"") && e.contains("precision"), "{e}");
    }
}
