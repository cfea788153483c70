//! myograsp's CSV recording format (documented in `docs/recording-format.md`):
//!
//! ```text
//! # fs_hz: 500
//! # subject: s01
//! trial,label,ch1,ch2
//! 0,cyl,0.1432,-0.0213
//! ```
//!
//! Metadata lines (`# key: value`) come first; `fs_hz` is required unless the rate is given
//! on the command line. The header names the columns: `label`, `trial` and `sample` are
//! reserved (all optional), every other column is a channel, in order. One row per sample.
//! A trial is a run of consecutive rows with the same label and trial id.

use std::collections::HashSet;
use std::fs::File;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};

use ndarray::Array2;

use super::dataset::{check_finite, Dataset, Trial};
use crate::error::{Error, Result};

/// An incremental reader: metadata and header on construction, then one sample per call,
/// reusing its buffers (no allocation per sample), so it also serves live streams on stdin.
pub struct CsvRecordingReader<R: BufRead> {
    path: PathBuf,
    fs: Option<f64>,
    subject: Option<String>,
    channel_names: Vec<String>,
    columns: usize,
    label_col: Option<usize>,
    trial_col: Option<usize>,
    channel_cols: Vec<usize>,
    rows: csv::Reader<R>,
    record: csv::ByteRecord,
    /// Lines consumed before the CSV reader took over (metadata + header).
    line_offset: u64,
    values: Vec<f64>,
    label: String,
    non_finite_ok: bool,
}

/// One sample as returned by [`CsvRecordingReader::next_sample`].
#[derive(Debug)]
pub struct CsvSample<'a> {
    /// One value per channel.
    pub values: &'a [f64],
    /// The row's label (empty when the file has no label column).
    pub label: &'a str,
    /// The row's trial id, when the file has a trial column.
    pub trial: Option<u64>,
    /// 1-based line number in the file.
    pub line: u64,
}

impl<R: BufRead> CsvRecordingReader<R> {
    /// Reads the metadata and header; `path` names the source in error messages.
    pub fn new(mut reader: R, path: &Path) -> Result<Self> {
        let mut fs = None;
        let mut subject = None;
        let mut line_no = 0u64;
        let mut line = String::new();
        let header = loop {
            line.clear();
            line_no += 1;
            let n = reader.read_line(&mut line).map_err(|e| {
                if e.kind() == std::io::ErrorKind::InvalidData {
                    Error::format(path, format!("line {line_no}"), "not valid UTF-8 text")
                } else {
                    Error::io(path, e)
                }
            })?;
            if n == 0 {
                return Err(Error::format(
                    path,
                    format!("line {line_no}"),
                    "empty recording: no header line",
                ));
            }
            let mut text = line.trim_end_matches(['\n', '\r']);
            if line_no == 1 {
                // A byte-order mark some editors write: not part of the first line's text.
                text = text.strip_prefix('\u{feff}').unwrap_or(text);
            }
            if let Some(meta) = text.strip_prefix('#') {
                if let Some((k, v)) = meta.split_once(':') {
                    let key = k.trim();
                    if (key == "fs_hz" && fs.is_some()) || (key == "subject" && subject.is_some()) {
                        return Err(Error::format(
                            path,
                            format!("line {line_no}"),
                            format!("metadata `{key}` is given twice"),
                        ));
                    }
                    match key {
                        "fs_hz" => {
                            let v = v.trim();
                            let rate: f64 = v
                                .parse()
                                .ok()
                                .filter(|r: &f64| r.is_finite() && *r > 0.0)
                                .ok_or_else(|| {
                                    Error::format(
                                        path,
                                        format!("line {line_no}"),
                                        format!("fs_hz `{v}` is not a positive number"),
                                    )
                                })?;
                            fs = Some(rate);
                        }
                        "subject" => subject = Some(v.trim().to_string()),
                        _ => {} // other metadata is kept by the user, ignored here
                    }
                }
                continue;
            }
            if text.trim().is_empty() {
                continue;
            }
            break text.to_string();
        };
        // The header is a CSV record like the rows: quotes are honoured.
        let names: Vec<String> = {
            let mut rd = csv::ReaderBuilder::new()
                .has_headers(false)
                .from_reader(header.as_bytes());
            let mut rec = csv::StringRecord::new();
            rd.read_record(&mut rec).map_err(|e| {
                Error::format(path, format!("line {line_no}"), format!("header: {e}"))
            })?;
            rec.iter().map(|s| s.trim().to_string()).collect()
        };
        let mut seen = HashSet::new();
        let (mut label_col, mut trial_col, mut channel_cols, mut channel_names) =
            (None, None, Vec::new(), Vec::new());
        for (i, n) in names.iter().enumerate() {
            if n.is_empty() {
                return Err(Error::format(
                    path,
                    format!("line {line_no}, column {}", i + 1),
                    "empty column name in header",
                ));
            }
            if !seen.insert(n.as_str()) {
                return Err(Error::format(
                    path,
                    format!("line {line_no}, column {}", i + 1),
                    format!("column `{n}` appears twice in the header"),
                ));
            }
            match n.as_str() {
                "label" => label_col = Some(i),
                "trial" => trial_col = Some(i),
                "sample" => {}
                _ => {
                    channel_cols.push(i);
                    channel_names.push(n.clone());
                }
            }
        }
        if channel_cols.is_empty() {
            return Err(Error::format(
                path,
                format!("line {line_no}"),
                "header names no channel columns (only label/trial/sample)",
            ));
        }
        let rows = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .from_reader(reader);
        Ok(CsvRecordingReader {
            non_finite_ok: false,
            path: path.to_path_buf(),
            fs,
            subject,
            columns: names.len(),
            values: vec![0.0; channel_cols.len()],
            channel_names,
            label_col,
            trial_col,
            channel_cols,
            rows,
            record: csv::ByteRecord::new(),
            line_offset: line_no,
            label: String::new(),
        })
    }

    /// Lets `nan` and `inf` samples through (a live source: the stream rejects the windows
    /// they fall in and goes on) instead of refusing the file at that line.
    pub fn allow_non_finite(mut self) -> Self {
        self.non_finite_ok = true;
        self
    }

    /// Sampling rate from the metadata, if stated.
    pub fn fs(&self) -> Option<f64> {
        self.fs
    }

    /// Subject from the metadata, if stated.
    pub fn subject(&self) -> Option<&str> {
        self.subject.as_deref()
    }

    /// Channel column names, in order.
    pub fn channel_names(&self) -> &[String] {
        &self.channel_names
    }

    /// Whether the file has a label column.
    pub fn has_labels(&self) -> bool {
        self.label_col.is_some()
    }

    /// The next sample, or `None` at the end of the input.
    pub fn next_sample(&mut self) -> Result<Option<CsvSample<'_>>> {
        let more = self.rows.read_byte_record(&mut self.record).map_err(|e| {
            let line = e
                .position()
                .map(|p| p.line() + self.line_offset)
                .unwrap_or(0);
            Error::format(
                &self.path,
                format!("line {line}"),
                format!("unreadable row: {e}"),
            )
        })?;
        if !more {
            return Ok(None);
        }
        let line = self.record.position().map(|p| p.line()).unwrap_or(0) + self.line_offset;
        if self.record.len() != self.columns {
            return Err(Error::format(
                &self.path,
                format!("line {line}"),
                format!(
                    "{} fields, the header has {} (ragged row or wrong channel count)",
                    self.record.len(),
                    self.columns
                ),
            ));
        }
        for i in 0..self.channel_cols.len() {
            let col = self.channel_cols[i];
            let field = &self.record[col];
            let text = std::str::from_utf8(field).unwrap_or("").trim();
            let where_ = || {
                format!(
                    "line {line}, column {} (`{}`)",
                    col + 1,
                    self.channel_names[i]
                )
            };
            let v: f64 = text.parse().map_err(|_| {
                Error::format(
                    &self.path,
                    where_(),
                    format!("`{}` is not a number", String::from_utf8_lossy(field)),
                )
            })?;
            if !self.non_finite_ok {
                check_finite(v, &self.path, where_)?;
            }
            self.values[i] = v;
        }
        self.label.clear();
        if let Some(col) = self.label_col {
            let field = std::str::from_utf8(&self.record[col]).map_err(|_| {
                Error::format(
                    &self.path,
                    format!("line {line}, column {}", col + 1),
                    "label is not UTF-8",
                )
            })?;
            self.label.push_str(field.trim());
        }
        let trial = match self.trial_col {
            Some(col) => {
                let text = std::str::from_utf8(&self.record[col]).unwrap_or("").trim();
                Some(text.parse::<u64>().map_err(|_| {
                    Error::format(
                        &self.path,
                        format!("line {line}, column {} (`trial`)", col + 1),
                        format!("`{text}` is not a trial number"),
                    )
                })?)
            }
            None => None,
        };
        Ok(Some(CsvSample {
            values: &self.values,
            label: &self.label,
            trial,
            line,
        }))
    }
}

/// Loads a whole CSV recording into trials. `fs` must agree with the file's `fs_hz` when
/// both are given.
pub fn load(path: &Path, fs: Option<f64>) -> Result<Dataset> {
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    let mut reader = CsvRecordingReader::new(BufReader::new(file), path)?;
    let fs = match (reader.fs(), fs) {
        (Some(a), Some(b)) if (a - b).abs() > 1e-9 => {
            return Err(Error::rate(path, "metadata (fs_hz)", a, b))
        }
        (Some(a), _) => a,
        (None, Some(b)) => b,
        (None, None) => {
            return Err(Error::format(
                path,
                "metadata",
                "no `# fs_hz: <rate>` line; give the sampling rate with --fs",
            ))
        }
    };
    let subject = reader.subject().map(str::to_string).unwrap_or_else(|| {
        path.file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("subject")
            .to_string()
    });
    let channels = reader.channel_names().len();
    let channel_labels = reader.channel_names().to_vec();
    let mut trials: Vec<Trial> = Vec::new();
    let mut labels = super::labels::LabelIndex::new();
    let mut seen: HashSet<(String, u64)> = HashSet::new();
    let mut current: Option<(String, Option<u64>, u64)> = None; // label, trial, first line
    let mut buf: Vec<f64> = Vec::new();
    let mut finish =
        |label: String, trial: Option<u64>, line: u64, buf: &mut Vec<f64>| -> Result<()> {
            let run = labels.next_trial(&label, path, &format!("line {line}"))?;
            let id = match trial {
                Some(t) => {
                    if !seen.insert((label.clone(), t)) {
                        return Err(Error::format(
                            path,
                            format!("line {line}"),
                            format!("trial {t} of `{label}` continues after another trial began"),
                        ));
                    }
                    t as usize
                }
                None => run,
            };
            let rows = buf.len() / channels;
            let samples = Array2::from_shape_vec((rows, channels), std::mem::take(buf))
                .map_err(|e| Error::data(path.display().to_string(), e.to_string()))?;
            trials.push(Trial {
                subject: subject.clone(),
                label,
                trial: id,
                source: path.to_path_buf(),
                samples,
            });
            Ok(())
        };
    while let Some(s) = reader.next_sample()? {
        let same = matches!(&current, Some((l, t, _)) if l == s.label && *t == s.trial);
        if !same {
            if let Some((l, t, line)) = current.take() {
                finish(l, t, line, &mut buf)?;
            }
            current = Some((s.label.to_string(), s.trial, s.line));
        }
        buf.extend_from_slice(s.values);
    }
    match current {
        Some((l, t, line)) => finish(l, t, line, &mut buf)?,
        None => {
            return Err(Error::format(
                path,
                "",
                "recording holds a header but no samples",
            ));
        }
    }
    Ok(Dataset {
        fs,
        channels,
        classes: labels.into_names(),
        trials,
        rest_label: None,
        filtered: None,
        channel_labels: channel_labels.clone(),
        channel_units: vec![String::new(); channels],
    })
}

/// Writes a recording in the CSV format (with `trial` and `label` columns) sample by sample:
/// the metadata lines, then the table through the `csv` writer, so a label or channel name
/// with a comma or quote reads back as written. `myograsp record` writes a session with it as
/// the samples arrive.
pub struct RecordingWriter<W: Write> {
    w: csv::Writer<W>,
    channels: usize,
    number: zmij::Buffer,
}

impl<W: Write> RecordingWriter<W> {
    /// Writes the metadata (`fs_hz`, `subject`, then `extra` as `# key: value` lines) and the
    /// header. A subject, key or value holding a line break is refused.
    pub fn new(
        mut out: W,
        fs: f64,
        subject: &str,
        channel_names: &[String],
        extra: &[(&str, String)],
    ) -> std::io::Result<Self> {
        let bad = |s: &str| s.contains(['\n', '\r']);
        if bad(subject) || extra.iter().any(|(k, v)| bad(k) || bad(v)) {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!("subject name or metadata holds a line break: {subject:?}"),
            ));
        }
        writeln!(out, "# myograsp recording v1")?;
        writeln!(out, "# fs_hz: {fs}")?;
        writeln!(out, "# subject: {subject}")?;
        for (k, v) in extra {
            writeln!(out, "# {k}: {v}")?;
        }
        let mut w = csv::Writer::from_writer(out);
        let header = ["trial", "label"];
        w.write_record(
            header
                .iter()
                .copied()
                .chain(channel_names.iter().map(String::as_str)),
        )?;
        Ok(RecordingWriter {
            w,
            channels: channel_names.len(),
            number: zmij::Buffer::new(),
        })
    }

    /// Writes one sample (one value per channel) of trial `trial` labelled `label`.
    pub fn sample(&mut self, trial: usize, label: &str, values: &[f64]) -> std::io::Result<()> {
        if values.len() != self.channels {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!("{} values for {} channels", values.len(), self.channels),
            ));
        }
        self.w.write_field(trial.to_string())?;
        self.w.write_field(label)?;
        for &v in values {
            self.w.write_field(self.number.format(v))?;
        }
        self.w.write_record(None::<&[u8]>)?;
        Ok(())
    }

    /// Flushes what was written to the underlying writer.
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.w.flush()
    }
}

/// Writes trials in the CSV format through a [`RecordingWriter`].
pub fn write_recording<W: Write>(
    out: W,
    fs: f64,
    subject: &str,
    channel_names: &[String],
    trials: &[Trial],
) -> std::io::Result<()> {
    let mut w = RecordingWriter::new(out, fs, subject, channel_names, &[])?;
    let mut row = Vec::with_capacity(channel_names.len());
    for t in trials {
        for r in t.samples.rows() {
            row.clear();
            row.extend(r.iter().copied());
            w.sample(t.trial, &t.label, &row)?;
        }
    }
    w.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn written_recordings_read_back_with_awkward_labels() {
        let trial = |label: &str, id: usize| Trial {
            subject: "s1".into(),
            label: label.into(),
            trial: id,
            source: "x.csv".into(),
            samples: ndarray::Array2::from_shape_fn((5, 2), |(i, c)| {
                (i as f64 + 0.1) * if c == 0 { 1.0 } else { -3e-7 }
            }),
        };
        let trials = vec![trial("power, wide", 0), trial("say \"hi\"", 1)];
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s1.csv");
        let names = vec!["ch1".to_string(), "ch,2".to_string()];
        write_recording(
            std::fs::File::create(&path).unwrap(),
            500.0,
            "s1",
            &names,
            &trials,
        )
        .unwrap();
        let back = load(&path, None).unwrap();
        assert_eq!(back.trials.len(), 2);
        for (a, b) in back.trials.iter().zip(&trials) {
            assert_eq!((a.label.as_str(), a.trial), (b.label.as_str(), b.trial));
            assert_eq!(a.samples, b.samples, "floats read back bit for bit");
        }
        let refused = write_recording(Vec::new(), 500.0, "a\nb", &names, &trials);
        assert!(refused.is_err());
    }
}
