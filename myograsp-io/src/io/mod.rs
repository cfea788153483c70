//! Recordings in: the UCI sEMG layout and continuous labelled recordings (NinaPro, UniBo)
//! in MATLAB v5 files, and myograsp's CSV format, all read into one [`Dataset`] of labelled
//! [`Trial`]s.

pub mod channels;
pub mod continuous;
pub mod csv_recording;
mod dataset;
pub mod edf;
pub mod labels;
pub mod mat;
mod uci;

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::error::{Error, Result};

pub use channels::ChannelRef;
pub use continuous::IoConfig;
pub use csv_recording::{write_recording, CsvRecordingReader, CsvSample, RecordingWriter};
pub use dataset::{numbered_channels, sample_in_range, Dataset, Trial, MAX_SAMPLE_MAGNITUDE};

impl Dataset {
    /// Loads a `.mat` file (UCI layout), a `.csv` recording, an EDF+/BDF+ file (`.edf`,
    /// `.bdf`), or a directory of them.
    /// `fs` gives the sampling rate where the files do not (MAT-files); for CSV files,
    /// which state their rate, a different `fs` is an error.
    pub fn load(path: &Path, fs: Option<f64>) -> Result<Dataset> {
        Self::load_all(&[path.to_path_buf()], fs, &IoConfig::default())
    }

    /// Loads every path (files or directories, see [`Self::load`]) into one dataset, reading
    /// continuous MAT recordings with `io`'s variable names.
    pub fn load_all(paths: &[PathBuf], fs: Option<f64>, io: &IoConfig) -> Result<Dataset> {
        let mut files = Vec::new();
        for p in paths {
            files.extend(Self::files_of(p)?);
        }
        for (i, file) in files.iter().enumerate() {
            if files[..i].contains(file) {
                return Err(Error::format(file, "", "given twice"));
            }
        }
        // Files are read side by side (decompressing and parsing are per file); the first
        // error in file order is reported, and the parts are merged in file order.
        let loaded: Vec<Result<(Dataset, Option<&'static str>)>> = files
            .par_iter()
            .map(|file| -> Result<(Dataset, Option<&'static str>)> {
                let ext = extension(file);
                let (mut d, rest) = match ext.as_deref() {
                    Some("mat") => {
                        let (arrays, _skipped) = mat::read_mat(file)?;
                        let fs = fs.unwrap_or(uci::DEFAULT_FS);
                        if continuous::is_continuous(&arrays, io) {
                            let (d, rest) = continuous::load(&arrays, file, fs, io)?;
                            (d, Some(rest))
                        } else {
                            (uci::load_arrays(&arrays, file, fs)?, None)
                        }
                    }
                    Some("csv") => (csv_recording::load(file, fs)?, None),
                    // EDF/BDF choose their channels from the header, before the rates are
                    // compared.
                    Some("edf") | Some("bdf") => (edf::load(file, fs, io)?, None),
                    _ => {
                        return Err(Error::format(
                            file,
                            "",
                            "unknown recording layout: expected a .mat (UCI layout), .csv, .edf or .bdf file",
                        ))
                    }
                };
                let edf = matches!(ext.as_deref(), Some("edf") | Some("bdf"));
                if let (Some(chosen), false) = (&io.channels, edf) {
                    let keep = channels::resolve(chosen, &d.channel_labels, file)?;
                    d.select_channels(&keep);
                }
                if let Some(names) = &io.class_names {
                    d.rename_classes(names);
                }
                Ok((d, rest))
            })
            .collect();
        let mut parts = Vec::with_capacity(files.len());
        let mut layout_rest = None;
        for (file, part) in files.iter().zip(loaded) {
            let (part, rest) = part?;
            if let Some(r) = rest {
                layout_rest.get_or_insert(r);
            }
            parts.push((file.clone(), part));
        }
        let mut all = Self::merge(parts)?;
        let named = |label: String| match &io.class_names {
            Some(names) => names.get(&label).cloned().unwrap_or(label),
            None => label,
        };
        all.rest_label = io
            .rest_label
            .clone()
            .or_else(|| layout_rest.map(|r| named(r.to_string())))
            .or_else(|| all.classes.iter().find(|c| *c == "rest").cloned());
        Ok(all)
    }

    /// The recordings a path names: itself, or a directory's .mat, .csv, .edf and .bdf
    /// files, sorted.
    fn files_of(path: &Path) -> Result<Vec<PathBuf>> {
        let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
        let files = if meta.is_dir() {
            let mut files: Vec<PathBuf> = std::fs::read_dir(path)
                .map_err(|e| Error::io(path, e))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    matches!(
                        extension(p).as_deref(),
                        Some("mat") | Some("csv") | Some("edf") | Some("bdf")
                    )
                })
                .collect();
            files.sort();
            if files.is_empty() {
                return Err(Error::format(
                    path,
                    "",
                    "directory holds no .mat, .csv, .edf or .bdf recordings",
                ));
            }
            files
        } else {
            vec![path.to_path_buf()]
        };
        Ok(files)
    }

    /// Joins per-file datasets, checking that rates and channel counts agree.
    fn merge(parts: Vec<(PathBuf, Dataset)>) -> Result<Dataset> {
        let mut iter = parts.into_iter();
        let (first_path, mut all) = iter
            .next()
            .ok_or_else(|| Error::data("dataset", "no recordings"))?;
        for (path, part) in iter {
            if part.channels != all.channels {
                return Err(Error::format(
                    &path,
                    "",
                    format!(
                        "{} channels, but {} has {}",
                        part.channels,
                        first_path.display(),
                        all.channels
                    ),
                ));
            }
            if part.fs != all.fs {
                return Err(Error::format(
                    &path,
                    "",
                    format!(
                        "sampled at {} Hz, but {} at {} Hz",
                        part.fs,
                        first_path.display(),
                        all.fs
                    ),
                ));
            }
            let mut seen: std::collections::HashSet<String> = all.classes.iter().cloned().collect();
            for c in part.classes {
                if seen.insert(c.clone()) {
                    all.classes.push(c);
                }
            }
            all.trials.extend(part.trials);
        }
        Ok(all)
    }
}

fn extension(p: &Path) -> Option<String> {
    p.extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
}
