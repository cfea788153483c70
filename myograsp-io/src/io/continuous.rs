//! Continuous labelled recordings in MAT-files: one samples × channels matrix and per-sample
//! label (and optional repetition) vectors, the layout of NinaPro (`emg`, `restimulus` else
//! `stimulus`, `rerepetition` else `repetition`) and of the UniBo-INAIL dataset (`emg`,
//! `relabel`, `gestureCounter`). A trial is a maximal run of one label and repetition.

use std::collections::BTreeMap;
use std::path::Path;

use ndarray::Array2;
use serde::{Deserialize, Serialize};

use super::channels::ChannelRef;
use super::dataset::{check_finite, Dataset, Trial};
use super::mat::MatArray;
use crate::error::{Error, Result};

/// Recording-layout settings (TOML section `[io]`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IoConfig {
    /// The samples × channels variable of a continuous MAT recording (default: `emg`).
    pub emg_variable: Option<String>,
    /// The per-sample label variable (default: `restimulus`, `stimulus` or `relabel`,
    /// whichever the file holds, in that order).
    pub label_variable: Option<String>,
    /// The per-sample repetition variable (default: `rerepetition`, `repetition` or
    /// `gestureCounter`; none when the file holds none).
    pub repetition_variable: Option<String>,
    /// The label of the rest class, for the active error rate and the labelled-adaptation
    /// schedule (default: `0` for NinaPro files, `1` for UniBo-INAIL files, else `rest`).
    pub rest_label: Option<String>,
    /// The channels to read, by label or 1-based index, in this order (default: every
    /// signal; EDF/BDF: every signal but annotations and a `Status` trigger channel).
    pub channels: Option<Vec<ChannelRef>>,
    /// Names for numbered classes (`{ 1 = "rest", 2 = "power" }`): a label equal to a key
    /// (a continuous MAT class, a BDF trigger code) reads as its name.
    pub class_names: Option<BTreeMap<String, String>>,
    /// The bits of a BDF `Status` channel that carry trigger codes (default `0xFFFF`, the
    /// 16 trigger inputs; Biosemi's upper 8 bits are system status).
    pub trigger_mask: Option<u32>,
}

/// A detected continuous layout: which variables hold what.
struct Layout<'a> {
    emg: &'a MatArray,
    labels: &'a MatArray,
    repetitions: Option<&'a MatArray>,
    rest: &'static str,
}

/// Whether `arrays` look like a continuous recording (they hold the EMG matrix variable).
pub fn is_continuous(arrays: &[MatArray], io: &IoConfig) -> bool {
    let emg = io.emg_variable.as_deref().unwrap_or("emg");
    arrays.iter().any(|a| a.name == emg)
}

fn find<'a>(arrays: &'a [MatArray], name: &str) -> Option<&'a MatArray> {
    arrays.iter().find(|a| a.name == name)
}

fn detect<'a>(arrays: &'a [MatArray], io: &IoConfig, path: &Path) -> Result<Layout<'a>> {
    let names = || {
        let n: Vec<&str> = arrays.iter().map(|a| a.name.as_str()).collect();
        format!("[{}]", n.join(", "))
    };
    let emg_name = io.emg_variable.as_deref().unwrap_or("emg");
    let emg = find(arrays, emg_name).ok_or_else(|| {
        Error::format(
            path,
            "",
            format!(
                "no `{emg_name}` matrix for a continuous recording (numeric arrays found: {})",
                names()
            ),
        )
    })?;
    let pick = |configured: &Option<String>, defaults: &[&'static str]| -> Option<&'a MatArray> {
        match configured {
            Some(n) => find(arrays, n),
            None => defaults.iter().find_map(|n| find(arrays, n)),
        }
    };
    let labels =
        pick(&io.label_variable, &["restimulus", "stimulus", "relabel"]).ok_or_else(|| {
            let wanted = io
                .label_variable
                .clone()
                .unwrap_or_else(|| "restimulus, stimulus or relabel".into());
            Error::format(
                path,
                "",
                format!(
                "no per-sample label variable ({wanted}) beside `{emg_name}`: no known layout fits \
                 (NinaPro: emg + restimulus/stimulus; UniBo: emg + relabel; UCI: `<grasp>_ch<k>` \
                 matrices; others: name them in [io]); numeric arrays found: {}",
                names()
            ),
            )
        })?;
    if io.repetition_variable.is_some() && pick(&io.repetition_variable, &[]).is_none() {
        return Err(Error::format(
            path,
            "",
            format!(
                "no `{}` variable (io.repetition_variable); numeric arrays found: {}",
                io.repetition_variable.as_deref().unwrap_or_default(),
                names()
            ),
        ));
    }
    let repetitions = pick(
        &io.repetition_variable,
        &["rerepetition", "repetition", "gestureCounter"],
    );
    // The rest label by layout: UniBo's `relabel` counts from 1 (rest), NinaPro's stimuli
    // from 0 (rest).
    let rest = if labels.name == "relabel" {
        "1"
    } else if labels.name == "restimulus" || labels.name == "stimulus" {
        "0"
    } else {
        "rest"
    };
    Ok(Layout {
        emg,
        labels,
        repetitions,
        rest,
    })
}

/// A per-sample vector's values, checked: `rows` long, finite, whole numbers.
fn vector(a: &MatArray, rows: usize, path: &Path) -> Result<Vec<i64>> {
    let len = match a.shape2() {
        Some((r, 1)) | Some((1, r)) => r,
        _ => {
            return Err(Error::format(
                path,
                format!("variable `{}`", a.name),
                format!("shape {:?}: expected a vector", a.dims),
            ))
        }
    };
    if len != rows {
        return Err(Error::format(
            path,
            format!("variable `{}`", a.name),
            format!("{len} values, but the EMG matrix has {rows} samples"),
        ));
    }
    a.data
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            if !v.is_finite() || v.fract() != 0.0 || v.abs() > 1e15 {
                Err(Error::format(
                    path,
                    format!("variable `{}`, sample {i}", a.name),
                    format!("{v} is not a class or repetition number"),
                ))
            } else {
                Ok(v as i64)
            }
        })
        .collect()
}

/// The subject of a continuous file: the file stem without a trailing `_day_<n>…` or
/// `_session_<n>…` part (`user_4_day_2_posture_1` → `user_4`), so the days of one wearer
/// share the wearer's calibration.
pub fn subject_of(path: &Path) -> String {
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("subject");
    for marker in ["_day_", "_session_", "_day", "_session"] {
        if let Some(i) = stem.find(marker) {
            if i > 0 {
                return stem[..i].to_string();
            }
        }
    }
    stem.to_string()
}

/// Reads a continuous recording from the parsed `arrays` of the MAT-file at `path`.
/// Returns the dataset and the layout's rest label.
pub fn load(
    arrays: &[MatArray],
    path: &Path,
    fs: f64,
    io: &IoConfig,
) -> Result<(Dataset, &'static str)> {
    let layout = detect(arrays, io, path)?;
    let (rows, channels) = layout.emg.shape2().ok_or_else(|| {
        Error::format(
            path,
            format!("variable `{}`", layout.emg.name),
            format!("shape {:?}: expected samples × channels", layout.emg.dims),
        )
    })?;
    if rows == 0 || channels == 0 {
        return Err(Error::format(
            path,
            format!("variable `{}`", layout.emg.name),
            "holds no samples",
        ));
    }
    let labels = vector(layout.labels, rows, path)?;
    let reps = match layout.repetitions {
        Some(r) => vector(r, rows, path)?,
        None => vec![0; rows],
    };
    let subject = subject_of(path);
    let mut trials = Vec::new();
    let mut index = super::labels::LabelIndex::new();
    let mut start = 0;
    while start < rows {
        let mut end = start + 1;
        while end < rows && labels[end] == labels[start] && reps[end] == reps[start] {
            end += 1;
        }
        let label = labels[start].to_string();
        index.next_trial(&label, path, &format!("sample {start}"))?;
        let mut samples = Array2::<f64>::zeros((end - start, channels));
        for s in start..end {
            for c in 0..channels {
                let v = layout.emg.at(s, c);
                check_finite(v, path, || {
                    format!(
                        "variable `{}`, sample {s}, channel {}",
                        layout.emg.name,
                        c + 1
                    )
                })?;
                samples[[s - start, c]] = v;
            }
        }
        trials.push(Trial {
            subject: subject.clone(),
            label,
            trial: trials.len(),
            source: path.to_path_buf(),
            samples,
        });
        start = end;
    }
    // Numbered classes in numeric order (1 2 3 …), not in order of first appearance.
    let mut classes = index.into_names();
    classes.sort_by_key(|c| c.parse::<i64>().unwrap_or(i64::MAX));
    Ok((
        Dataset {
            fs,
            channels,
            classes,
            trials,
            rest_label: None,
            filtered: None,
            channel_labels: super::dataset::numbered_channels(channels),
            channel_units: vec![String::new(); channels],
        },
        layout.rest,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::mat::{parse_mat, write_mat};

    fn arr(name: &str, rows: usize, cols: usize, data: Vec<f64>) -> MatArray {
        MatArray {
            name: name.into(),
            dims: vec![rows, cols],
            data,
        }
    }

    #[test]
    fn runs_of_label_and_repetition_become_trials() {
        let emg = arr("emg", 6, 2, (0..12).map(f64::from).collect());
        let lab = arr("relabel", 6, 1, vec![1., 1., 2., 2., 1., 1.]);
        let rep = arr("gestureCounter", 6, 1, vec![0., 0., 1., 1., 1., 2.]);
        let bytes = write_mat(&[emg, lab, rep]);
        let (arrays, _) = parse_mat(&bytes, Path::new("user_9_day_3_posture_1.mat")).unwrap();
        let path = Path::new("user_9_day_3_posture_1.mat");
        let (d, rest) = load(&arrays, path, 500.0, &IoConfig::default()).unwrap();
        assert_eq!(rest, "1");
        assert_eq!(d.channels, 2);
        assert_eq!(d.classes, vec!["1", "2"]);
        let shape: Vec<(String, usize)> = d
            .trials
            .iter()
            .map(|t| (t.label.clone(), t.samples.nrows()))
            .collect();
        assert_eq!(
            shape,
            vec![
                ("1".into(), 2),
                ("2".into(), 2),
                ("1".into(), 1),
                ("1".into(), 1)
            ]
        );
        assert_eq!(
            d.trials[1].samples[[0, 1]],
            8.0,
            "column-major emg, channel 2"
        );
        assert_eq!(d.trials[0].subject, "user_9");
    }

    #[test]
    fn a_short_vector_or_nan_names_the_variable() {
        let path = Path::new("s.mat");
        let emg = arr("emg", 3, 1, vec![0., 1., 2.]);
        let short = arr("restimulus", 2, 1, vec![0., 1.]);
        let err = load(&[emg.clone(), short], path, 2000.0, &IoConfig::default())
            .err()
            .unwrap()
            .to_string();
        assert!(
            err.contains("`restimulus`") && err.contains("2 values"),
            "{err}"
        );
        let nan = arr("restimulus", 3, 1, vec![0., f64::NAN, 1.]);
        let err = load(&[emg.clone(), nan], path, 2000.0, &IoConfig::default())
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("`restimulus`, sample 1"), "{err}");
        let bad_emg = arr("emg", 3, 1, vec![0., f64::NAN, 1.]);
        let lab = arr("stimulus", 3, 1, vec![0., 0., 1.]);
        let err = load(&[bad_emg, lab], path, 2000.0, &IoConfig::default())
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("`emg`, sample 1, channel 1"), "{err}");
    }

    #[test]
    fn no_layout_lists_the_variables_found() {
        let emg = arr("emg", 3, 1, vec![0., 1., 2.]);
        let other = arr("glove", 3, 1, vec![0., 1., 2.]);
        let err = load(
            &[emg, other],
            Path::new("s.mat"),
            2000.0,
            &IoConfig::default(),
        )
        .err()
        .unwrap()
        .to_string();
        assert!(err.contains("[emg, glove]"), "{err}");
    }

    #[test]
    fn configured_names_are_used() {
        let emg = arr("x", 4, 1, vec![0., 1., 2., 3.]);
        let lab = arr("cls", 4, 1, vec![3., 3., 4., 4.]);
        let io = IoConfig {
            emg_variable: Some("x".into()),
            label_variable: Some("cls".into()),
            ..IoConfig::default()
        };
        let (d, rest) = load(&[emg, lab], Path::new("s.mat"), 100.0, &io).unwrap();
        assert_eq!(d.trials.len(), 2);
        assert_eq!(rest, "rest");
    }
}
