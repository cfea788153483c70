//! The grasp library: every grasp as data (fingers used, target postures on the dynamic
//! constraints, expected object contact, force target and limit) and the thesis's
//! preprogrammed tasks (fuzzy set points). Loaded from TOML (`docs/configs/grasps.toml`
//! is built in) and validated once, so the controllers never see an impossible target.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::kinematics::{curl, max_curl};
use super::{Finger, JOINT_LIMITS_DEG, POSITION_FULL_SCALE, THUMB_ROTATION_LIMIT_DEG};
use crate::error::{Error, Result};

/// The built-in library (the file shipped in the repository).
pub const BUILTIN_TOML: &str = include_str!("../../../docs/configs/grasps.toml");

/// Defaults shared by every grasp.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraspDefaults {
    /// Fingertip force to hold, N.
    pub force_n: f64,
    /// Fingertip force never to exceed, N.
    pub limit_n: f64,
    /// |force − target| that counts as holding, N.
    pub tolerance_n: f64,
    /// Fingertip force that means contact, N.
    pub contact_n: f64,
    /// The guarded approach covers this many degrees of MCP before the expected contact.
    pub approach_margin_deg: f64,
}

/// What one grasp asks of one finger (TOML, degrees).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FingerSpec {
    /// MCP target of a curl along the dynamic constraints.
    pub curl_deg: Option<f64>,
    /// Explicit [MCP, PIP, DIP] posture instead of a curl.
    pub joints_deg: Option<Vec<f64>>,
    /// MCP angle at which the standard object meets the fingertip.
    pub contact_deg: Option<f64>,
    /// Thumb opposition (fourth joint).
    pub rotation_deg: Option<f64>,
    /// Force target for this finger, N.
    pub force_n: Option<f64>,
    /// Force limit for this finger, N.
    pub limit_n: Option<f64>,
}

/// One grasp (TOML).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraspSpec {
    /// Name the classifier's label mapping and `>>HG<name>Z` use.
    pub name: String,
    /// What it is.
    #[serde(default)]
    pub description: String,
    /// The standard object.
    #[serde(default)]
    pub object: String,
    /// Force target for every finger of the grasp, N.
    pub force_n: Option<f64>,
    /// Force limit for every finger of the grasp, N.
    pub limit_n: Option<f64>,
    /// Used fingers by id (`a` little … `e` thumb).
    pub fingers: BTreeMap<String, FingerSpec>,
}

/// A thesis task (`>>HP<code>Z`): fuzzy set points in 10-bit position units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskSpec {
    /// Two-letter code (GB, PP, TP, KP, WO).
    pub code: String,
    /// What it is.
    pub name: String,
    /// Set points per finger id: [MCP, PIP, DIP] (+ rotation for the thumb).
    pub setpoints: BTreeMap<String, Vec<u16>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LibraryFile {
    defaults: GraspDefaults,
    grasps: Vec<GraspSpec>,
    tasks: Vec<TaskSpec>,
}

/// One finger's part in a grasp, resolved to radians and newtons.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FingerGoal {
    /// Whether the grasp uses the finger (unused fingers open).
    pub used: bool,
    /// Target joint angles (MCP, PIP, DIP, rotation), rad.
    pub joints: [f64; 4],
    /// Whether the target is a curl on the dynamic constraints.
    pub on_constraints: bool,
    /// Expected contact as an MCP angle, rad.
    pub contact: Option<f64>,
    /// Force target, N.
    pub force_n: f64,
    /// Force limit, N.
    pub limit_n: f64,
}

/// A validated grasp.
#[derive(Clone, Debug, PartialEq)]
pub struct Grasp {
    /// Name.
    pub name: String,
    /// Description.
    pub description: String,
    /// Standard object.
    pub object: String,
    /// Per finger, in [`Finger::ALL`] order.
    pub fingers: [FingerGoal; 5],
}

/// A validated task: set points per finger in position units.
#[derive(Clone, Debug, PartialEq)]
pub struct Task {
    /// Code.
    pub code: String,
    /// Name.
    pub name: String,
    /// Set points per finger (the thumb's fourth is its rotation; others repeat 0).
    pub setpoints: [[u16; 4]; 5],
}

/// The library.
#[derive(Clone, Debug, PartialEq)]
pub struct GraspLibrary {
    /// Shared defaults.
    pub defaults: GraspDefaults,
    /// Grasps by name, in file order.
    pub grasps: Vec<Grasp>,
    /// Tasks by code.
    pub tasks: Vec<Task>,
}

/// Most grasps a library may hold (the stream carries at most 32 classes).
pub const MAX_GRASPS: usize = 256;

/// Longest grasp name, in bytes: `>>HG<name>Z` and its answer `<<OK >>HG<name>Z` must fit
/// the protocol's 64-byte line.
pub const MAX_GRASP_NAME: usize = 32;

/// The one rule for a grasp name, shared by the grasp library, `[hand.labels]` and the hand
/// protocol: 1 to [`MAX_GRASP_NAME`] ASCII letters, digits, `-` or `_`. A name the library
/// accepts is one the protocol carries.
pub fn is_grasp_name(name: &[u8]) -> bool {
    !name.is_empty()
        && name.len() <= MAX_GRASP_NAME
        && name
            .iter()
            .all(|c| c.is_ascii_alphanumeric() || *c == b'-' || *c == b'_')
}

impl GraspLibrary {
    /// The lowest fingertip limit any used finger of any grasp has, with that grasp's name
    /// and finger, N.
    pub fn lowest_limit(&self) -> Option<(f64, &str, Finger)> {
        self.grasps
            .iter()
            .flat_map(|g| {
                Finger::ALL
                    .into_iter()
                    .filter(|f| g.fingers[f.index()].used)
                    .map(move |f| (g.fingers[f.index()].limit_n, g.name.as_str(), f))
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
    }

    /// The built-in library.
    pub fn builtin() -> Self {
        // The built-in file is validated by a unit test, so this cannot fail at run time.
        Self::from_toml(BUILTIN_TOML, "built-in grasp library").expect("built-in library is valid")
    }

    /// Loads a library file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::from_toml(&text, &path.display().to_string())
    }

    /// Parses and validates TOML; errors name `place`, the grasp and the finger.
    pub fn from_toml(text: &str, place: &str) -> Result<Self> {
        let file: LibraryFile =
            toml::from_str(text).map_err(|e| Error::config(place, e.to_string()))?;
        let d = &file.defaults;
        let bad = |what: String| Error::config(place, what);
        for (k, v) in [
            ("force_n", d.force_n),
            ("limit_n", d.limit_n),
            ("tolerance_n", d.tolerance_n),
            ("contact_n", d.contact_n),
            ("approach_margin_deg", d.approach_margin_deg),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(format!(
                    "defaults.{k} = {v}: must be a positive number"
                )));
            }
        }
        if file.grasps.len() > MAX_GRASPS {
            return Err(bad(format!(
                "{} grasps; a library holds at most {MAX_GRASPS}",
                file.grasps.len()
            )));
        }
        let lim = JOINT_LIMITS_DEG.map(f64::to_radians);
        let mut grasps: Vec<Grasp> = Vec::new();
        for g in &file.grasps {
            let at = |what: String| bad(format!("grasp `{}`: {what}", g.name));
            if !is_grasp_name(g.name.as_bytes()) {
                return Err(at(format!(
                    "a name is 1–{MAX_GRASP_NAME} letters, digits, `-` or `_`"
                )));
            }
            if grasps.iter().any(|o| o.name == g.name) || g.name == "rest" || g.name == "open" {
                return Err(at(
                    "the name is taken (`rest` and `open` are reserved)".into()
                ));
            }
            let mut fingers = [FingerGoal::open(d.force_n, d.limit_n); 5];
            for (id, f) in &g.fingers {
                let finger = Finger::from_id_str(id).ok_or_else(|| {
                    at(format!(
                        "unknown finger `{id}` (a little, b ring, c middle, d index, e thumb)"
                    ))
                })?;
                let fat = |what: String| at(format!("finger {id}: {what}"));
                let force = f.force_n.or(g.force_n).unwrap_or(d.force_n);
                let limit = f.limit_n.or(g.limit_n).unwrap_or(d.limit_n);
                if !(force > 0.0 && limit > force + d.tolerance_n && limit.is_finite()) {
                    return Err(fat(format!(
                        "force {force} N and limit {limit} N: need 0 < force < limit − tolerance"
                    )));
                }
                // Contact is what ends the approach: detected at or above the force to hold,
                // the approach runs on at speed into the object and overshoots past the
                // force guard (3.85 N of contact reached 4.27 N against a 4 N limit).
                if d.contact_n > 0.5 * force {
                    return Err(fat(format!(
                        "contact_n {} N is above half the force to hold ({force} N): contact must be found well before the grip force",
                        d.contact_n
                    )));
                }
                let (joints3, on_constraints) = match (f.curl_deg, &f.joints_deg) {
                    (Some(c), None) => {
                        let c = c.to_radians();
                        if !(c > 0.0 && c <= max_curl(lim) + 1e-9) {
                            return Err(fat(format!(
                                "curl_deg must be in (0, {:.1}]",
                                max_curl(lim).to_degrees()
                            )));
                        }
                        (curl(c), true)
                    }
                    (None, Some(j)) => {
                        if j.len() != 3 {
                            return Err(fat("joints_deg needs [MCP, PIP, DIP]".into()));
                        }
                        let mut q = [0.0; 3];
                        for k in 0..3 {
                            if !(j[k] >= 0.0 && j[k] <= JOINT_LIMITS_DEG[k]) {
                                return Err(fat(format!(
                                    "joints_deg[{k}] = {} outside 0–{}°",
                                    j[k], JOINT_LIMITS_DEG[k]
                                )));
                            }
                            q[k] = j[k].to_radians();
                        }
                        (q, false)
                    }
                    _ => return Err(fat("give exactly one of curl_deg and joints_deg".into())),
                };
                let contact = match f.contact_deg {
                    Some(c) if c > 0.0 && c.to_radians() < joints3[0] => Some(c.to_radians()),
                    Some(c) => {
                        return Err(fat(format!(
                            "contact_deg = {c}: must lie between 0 and the target MCP angle"
                        )))
                    }
                    None => None,
                };
                let rotation = match (finger, f.rotation_deg) {
                    (_, None) => 0.0,
                    (Finger::Thumb, Some(r)) if (0.0..=THUMB_ROTATION_LIMIT_DEG).contains(&r) => {
                        r.to_radians()
                    }
                    (Finger::Thumb, Some(r)) => {
                        return Err(fat(format!(
                            "rotation_deg = {r} outside 0–{THUMB_ROTATION_LIMIT_DEG}°"
                        )))
                    }
                    (_, Some(_)) => return Err(fat("only the thumb (e) has a rotation".into())),
                };
                fingers[finger.index()] = FingerGoal {
                    used: true,
                    joints: [joints3[0], joints3[1], joints3[2], rotation],
                    on_constraints,
                    contact,
                    force_n: force,
                    limit_n: limit,
                };
            }
            if !fingers.iter().any(|f| f.used) {
                return Err(at("uses no finger".into()));
            }
            grasps.push(Grasp {
                name: g.name.clone(),
                description: g.description.clone(),
                object: g.object.clone(),
                fingers,
            });
        }
        let mut tasks: Vec<Task> = Vec::new();
        for t in &file.tasks {
            let at = |what: String| bad(format!("task `{}`: {what}", t.code));
            if t.code.len() != 2 || !t.code.chars().all(|c| c.is_ascii_uppercase()) {
                return Err(at("a code is two capital letters".into()));
            }
            if tasks.iter().any(|o| o.code == t.code) {
                return Err(at("the code is taken".into()));
            }
            let mut setpoints = [[0u16; 4]; 5];
            for f in Finger::ALL {
                let v = t
                    .setpoints
                    .get(&f.id().to_string())
                    .ok_or_else(|| at(format!("no set points for finger {}", f.id())))?;
                let want = f.joints();
                if v.len() != want {
                    return Err(at(format!("finger {} needs {want} set points", f.id())));
                }
                for (k, &p) in v.iter().enumerate() {
                    if p > POSITION_FULL_SCALE {
                        return Err(at(format!(
                            "finger {} set point {p} above {POSITION_FULL_SCALE}",
                            f.id()
                        )));
                    }
                    setpoints[f.index()][k] = p;
                }
            }
            if let Some(k) = t
                .setpoints
                .keys()
                .find(|k| Finger::from_id_str(k).is_none())
            {
                return Err(at(format!("unknown finger `{k}`")));
            }
            tasks.push(Task {
                code: t.code.clone(),
                name: t.name.clone(),
                setpoints,
            });
        }
        Ok(GraspLibrary {
            defaults: file.defaults,
            grasps,
            tasks,
        })
    }

    /// The grasp called `name`.
    pub fn grasp(&self, name: &str) -> Option<&Grasp> {
        self.grasps.iter().find(|g| g.name == name)
    }

    /// The task with `code`.
    pub fn task(&self, code: &str) -> Option<&Task> {
        self.tasks.iter().find(|t| t.code == code)
    }

    /// Every grasp name, in library order.
    pub fn grasp_names(&self) -> Vec<String> {
        self.grasps.iter().map(|g| g.name.clone()).collect()
    }

    /// Every grasp name, for error messages.
    pub fn names(&self) -> String {
        self.grasps
            .iter()
            .map(|g| g.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    }
}

impl FingerGoal {
    /// An unused, open finger.
    pub fn open(force_n: f64, limit_n: f64) -> Self {
        FingerGoal {
            used: false,
            joints: [0.0; 4],
            on_constraints: true,
            contact: None,
            force_n,
            limit_n,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_library_is_valid_and_complete() {
        let lib = GraspLibrary::builtin();
        for g in ["oblique", "hook", "palm-up", "pinch", "power", "precision"] {
            let g = lib.grasp(g).unwrap();
            for f in g.fingers.iter().filter(|f| f.used && f.on_constraints) {
                assert!((f.joints[0] / f.joints[1] - 0.5).abs() < 1e-12);
                assert!((f.joints[1] / f.joints[2] - 1.5).abs() < 1e-12);
            }
        }
        for t in ["GB", "PP", "TP", "KP", "WO"] {
            assert!(lib.task(t).is_some(), "{t}");
        }
    }

    #[test]
    fn bad_libraries_name_the_grasp_and_finger() {
        let base = BUILTIN_TOML;
        let cases = [
            (
                base.replace(
                    "a = { curl_deg = 30.0, contact_deg = 18.0 }",
                    "x = { curl_deg = 30.0 }",
                ),
                "unknown finger `x`",
            ),
            (
                base.replace(
                    "d = { curl_deg = 24.0, contact_deg = 14.0 }",
                    "d = { curl_deg = 50.0 }",
                ),
                "grasp `precision`: finger d: curl_deg",
            ),
            (
                base.replace(
                    "d = { curl_deg = 24.0, contact_deg = 14.0 }",
                    "d = { curl_deg = 24.0, contact_deg = 30.0 }",
                ),
                "contact_deg = 30",
            ),
            (
                base.replace("limit_n = 4.0 ", "limit_n = 2.0 "),
                "need 0 < force < limit",
            ),
            (
                // Accepted before, below the 4 N limit, and reached 4.27 N in `sim`.
                base.replace("contact_n = 0.15 ", "contact_n = 3.85 "),
                "contact_n 3.85 N is above half the force to hold",
            ),
            (
                base.replace("b = [100, 100, 100], c = [160", "b = [100, 100], c = [160"),
                "task `PP`: finger b needs 3",
            ),
            (
                base.replace("e = [270, 318, 0, 50]", "e = [270, 318, 0, 5000]"),
                "above 1023",
            ),
            (
                base.replace("name = \"hook\"", "name = \"power\""),
                "grasp `power`: the name is taken",
            ),
            (
                base.replace("force_n = 3.0 ", "forse_n = 3.0 "),
                "unknown field",
            ),
        ];
        for (text, want) in cases {
            let e = GraspLibrary::from_toml(&text, "lib.toml")
                .unwrap_err()
                .to_string();
            assert!(e.contains("lib.toml") && e.contains(want), "{want}: {e}");
        }
    }
}
