//! The grasp a decision selects: [`GraspId`], an index into a [`GraspTable`] resolved once
//! from a model's classes before any window. Which grasp a class maps to (the `[hand]`
//! labels, the hand's library) is the host's to check (`myograsp::model::grasps`).

use crate::error::{Error, Result};
use crate::prelude::*;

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
    /// The table of classes whose grasps are `grasps` (one name per class, in class order;
    /// `rest` is the open hand).
    pub fn from_grasps<'a>(grasps: impl IntoIterator<Item = &'a str>) -> Result<Self> {
        let mut names = vec!["rest".to_string()];
        let mut of_class = Vec::new();
        for g in grasps {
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

    /// The grasp named `name`, if the table has it.
    pub fn id(&self, name: &str) -> Option<GraspId> {
        self.names
            .iter()
            .position(|n| n == name)
            .and_then(|i| u16::try_from(i).ok())
            .map(GraspId)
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
    #[allow(unused_imports)]
    use crate::prelude::*;

    #[test]
    fn each_distinct_grasp_gets_one_id_and_rest_is_zero() {
        let t = GraspTable::from_grasps(["power", "precision", "rest", "power"]).unwrap();
        assert_eq!(t.len(), 3);
        assert_eq!(t.of_class(0), t.of_class(3));
        assert_eq!(t.of_class(2), GraspId::REST);
        assert_eq!(t.name(t.of_class(1)), "precision");
        assert_eq!(t.id("precision"), Some(t.of_class(1)));
        assert_eq!(t.id("lateral"), None);
        assert_eq!(
            t.of_class(9),
            GraspId::REST,
            "an unknown class opens the hand"
        );
    }
}
