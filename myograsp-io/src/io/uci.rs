//! The UCI "sEMG for Basic Hand movements" layout: MAT-files holding `<grasp>_ch<k>`
//! matrices, one trial per row, row i of every channel recorded together.

use std::path::Path;

use ndarray::Array2;

use super::dataset::{check_finite, Dataset, Trial};
use super::mat::MatArray;
use crate::error::{Error, Result};

/// The database's sampling rate; MAT-files do not record it.
pub const DEFAULT_FS: f64 = 500.0;

/// Reads the UCI layout from the parsed `arrays` of the MAT-file at `path`; the subject is
/// the file stem.
pub fn load_arrays(arrays: &[MatArray], path: &Path, fs: f64) -> Result<Dataset> {
    if !(fs.is_finite() && fs > 0.0) {
        return Err(Error::config(
            "signal.fs_hz",
            format!("{fs} is not a sampling rate"),
        ));
    }
    let subject = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("subject")
        .to_string();
    // grasp → channel matrices, in order of first appearance.
    let mut grasps: Vec<(String, Vec<(usize, &MatArray)>)> = Vec::new();
    for a in arrays {
        let Some((grasp, k)) = a.name.rsplit_once("_ch") else {
            continue;
        };
        let Ok(k) = k.parse::<usize>() else { continue };
        if grasp.is_empty() {
            continue;
        }
        if k == 0 {
            // Not dropped silently: a file numbering its channels from 0 would lose one.
            return Err(Error::format(
                path,
                format!("array `{}`", a.name),
                "UCI-layout channels are numbered from 1 (`<grasp>_ch1`, `_ch2`, …)",
            ));
        }
        match grasps.iter_mut().find(|(g, _)| g == grasp) {
            Some((_, chans)) => chans.push((k, a)),
            None => grasps.push((grasp.to_string(), vec![(k, a)])),
        }
    }
    if grasps.is_empty() {
        let names: Vec<&str> = arrays.iter().map(|a| a.name.as_str()).collect();
        return Err(Error::format(
            path,
            "",
            format!(
                "unknown layout: no `<grasp>_ch<k>` matrices (numeric arrays found: [{}])",
                names.join(", ")
            ),
        ));
    }
    let mut channels = None;
    let mut trials = Vec::new();
    let mut classes = Vec::new();
    for (grasp, mut chans) in grasps {
        chans.sort_by_key(|(k, _)| *k);
        for (i, (k, a)) in chans.iter().enumerate() {
            if *k != i + 1 {
                return Err(Error::format(
                    path,
                    format!("array `{}`", a.name),
                    format!("channels of `{grasp}` must be numbered 1..N without gaps or repeats"),
                ));
            }
        }
        let n_ch = chans.len();
        match channels {
            None => channels = Some(n_ch),
            Some(c) if c != n_ch => {
                return Err(Error::format(
                    path,
                    format!("grasp `{grasp}`"),
                    format!("{n_ch} channels, other grasps have {c}"),
                ))
            }
            _ => {}
        }
        let (rows, cols) = chans[0].1.shape2().ok_or_else(|| {
            Error::format(
                path,
                format!("array `{}`", chans[0].1.name),
                "not a 2-D matrix",
            )
        })?;
        for (_, a) in &chans {
            if a.shape2() != Some((rows, cols)) {
                return Err(Error::format(
                    path,
                    format!("array `{}`", a.name),
                    format!(
                        "shape {:?} differs from `{}` ({rows} × {cols})",
                        a.dims, chans[0].1.name
                    ),
                ));
            }
        }
        if cols == 0 {
            return Err(Error::format(
                path,
                format!("array `{}`", chans[0].1.name),
                "trials hold no samples",
            ));
        }
        // Each array is read in its own (column-major) order, sample by sample across the
        // trials, and scattered into the trials' row-major sample matrices.
        let mut samples: Vec<Vec<f64>> = vec![vec![0.0; cols * n_ch]; rows];
        for (c, (_, a)) in chans.iter().enumerate() {
            for (s, column) in a.data.chunks_exact(rows.max(1)).take(cols).enumerate() {
                for (row, (&v, trial)) in column.iter().zip(samples.iter_mut()).enumerate() {
                    if !super::dataset::sample_in_range(v) {
                        check_finite(v, path, || {
                            format!("array `{}`, trial row {row}, sample {s}", a.name)
                        })?;
                    }
                    trial[s * n_ch + c] = v;
                }
            }
        }
        for (row, data) in samples.into_iter().enumerate() {
            let samples = Array2::from_shape_vec((cols, n_ch), data)
                .map_err(|e| Error::format(path, format!("grasp `{grasp}`"), e.to_string()))?;
            trials.push(Trial {
                subject: subject.clone(),
                label: grasp.clone(),
                trial: row,
                source: path.to_path_buf(),
                samples,
            });
        }
        classes.push(grasp);
    }
    Ok(Dataset {
        fs,
        channels: channels.unwrap_or(0),
        classes,
        trials,
        rest_label: None,
        filtered: None,
        channel_labels: super::dataset::numbered_channels(channels.unwrap_or(0)),
        channel_units: vec![String::new(); channels.unwrap_or(0)],
    })
}
