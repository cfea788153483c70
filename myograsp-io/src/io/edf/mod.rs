//! EDF and BDF recordings (European Data Format, 16- and 24-bit samples), plain or EDF+/BDF+,
//! continuous or discontinuous, read by a reader of our own (the format is small; see
//! docs/architecture.md). The chosen signals become the channels (`[io] channels`, else
//! every ordinary signal; they must share one rate). Labels and trials come from:
//! - the EDF+/BDF+ annotations: one with a duration spans `onset .. onset + duration`, a
//!   marker spans to the next annotation's onset or the end (a marker at the very end, such
//!   as `REC STOP`, spans nothing);
//! - else (no annotation spans a sample) a Biosemi `Status` channel's trigger codes (`[io] trigger_mask` of its bits, the
//!   low 16 by default): a run of one non-zero code is a trial labelled by the code, a
//!   pulse (held under 0.1 s) lasts to the next code;
//! - else nothing: the file is one unlabelled recording per segment, which `stream`,
//!   `plot` and `features` read and `train` refuses.
//!
//! An EDF+D/BDF+D file whose records are back to back reads as continuous; otherwise it is
//! split into segments at the gaps, and no trial crosses a gap. Physical values are
//! computed as EDFlib (and so pyedflib) computes them. The subject is the file stem.

mod header;
mod records;
mod spans;

use std::io::BufReader;
use std::path::Path;

use ndarray::Array2;

use super::channels::resolve;
use super::continuous::IoConfig;
use super::dataset::{Dataset, Trial};
use crate::error::{Error, Result};

/// How many times over the trials may cover the recording (each copies its samples).
const MAX_COVERAGE: usize = 3;

/// Loads an EDF/BDF file (plain or +C/+D). `fs` must agree with the file's rate when given.
pub fn load(path: &Path, fs: Option<f64>, io: &IoConfig) -> Result<Dataset> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let len = file.metadata().map_err(|e| Error::io(path, e))?.len();
    let mut r = BufReader::with_capacity(1 << 16, file);
    let header = header::read(&mut r, path, len)?;
    let plan = plan(&header, path, io)?;
    let first = &header.signals[plan.signals[0]];
    let rate = first.per_record as f64 / header.record_seconds;
    if let Some(given) = fs {
        if (given - rate).abs() > 1e-9 * rate {
            return Err(Error::rate(path, "header", rate, given));
        }
    }
    let records = records::read(&mut r, path, &header, &plan)?;
    let n = records.columns[0].len();
    if n == 0 {
        return Err(Error::format(path, "", "no data records"));
    }
    let segments = spans::segments(
        &records.onsets,
        first.per_record,
        header.record_seconds,
        path,
    )?;
    // Annotations first, then trigger codes; a file whose annotations span nothing (a lone
    // `REC STOP` at the end) or that has neither is one unlabelled recording per segment.
    let mut spans = spans::from_annotations(records.annotations, &segments, rate, path)?;
    if spans.is_empty() {
        spans = records
            .codes
            .as_deref()
            .map(|c| spans::from_codes(c, &segments, rate))
            .unwrap_or_default();
    }
    if spans.is_empty() {
        spans = spans::unlabelled(&segments);
    }
    let (trials, classes) = trials_of(path, &records.columns, spans)?;
    let signal = |i: &usize| &header.signals[*i];
    Ok(Dataset {
        fs: rate,
        channels: plan.signals.len(),
        classes,
        trials,
        rest_label: None,
        filtered: None,
        channel_labels: plan
            .signals
            .iter()
            .map(|i| signal(i).label.clone())
            .collect(),
        channel_units: plan
            .signals
            .iter()
            .map(|i| signal(i).unit.clone())
            .collect(),
    })
}

/// Which signals become channels, and which is the trigger channel.
fn plan(h: &header::Header, path: &Path, io: &IoConfig) -> Result<records::Plan> {
    // Ordinary signals: neither annotations nor the trigger channel.
    let ordinary: Vec<usize> = (0..h.signals.len())
        .filter(|&i| !h.signals[i].is_annotations() && !h.signals[i].is_status())
        .collect();
    let status = (0..h.signals.len()).find(|&i| h.signals[i].is_status());
    let signals = match &io.channels {
        Some(chosen) => {
            let labels: Vec<String> = h.signals.iter().map(|s| s.label.clone()).collect();
            let picked = resolve(chosen, &labels, path)?;
            if let Some(&i) = picked.iter().find(|i| !ordinary.contains(i)) {
                return Err(Error::format(
                    path,
                    "",
                    format!(
                        "[io] channels chooses `{}`, which is {}, not a signal",
                        h.signals[i].label,
                        if h.signals[i].is_status() {
                            "the trigger channel (read as events)"
                        } else {
                            "the annotations"
                        }
                    ),
                ));
            }
            picked
        }
        None => ordinary,
    };
    let Some(&first) = signals.first() else {
        return Err(Error::format(
            path,
            "header",
            format!(
                "no signals besides {} ({} file): nothing to read as EMG",
                if status.is_some() {
                    "the trigger channel and annotations"
                } else {
                    "annotations"
                },
                h.describe()
            ),
        ));
    };
    let per_record = h.signals[first].per_record;
    if let Some(&i) = signals
        .iter()
        .find(|&&i| h.signals[i].per_record != per_record)
    {
        let rate = |i: usize| h.signals[i].per_record as f64 / h.record_seconds;
        return Err(Error::format(
            path,
            "header",
            format!(
                "signal `{}` is sampled at {} Hz, `{}` at {} Hz: the channels must share one rate; choose them with [io] channels (the file's signals: {})",
                h.signals[i].label,
                rate(i),
                h.signals[first].label,
                rate(first),
                h.signals
                    .iter()
                    .filter(|s| !s.is_annotations())
                    .map(|s| format!("`{}` {} Hz", s.label, s.per_record as f64 / h.record_seconds))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ));
    }
    if per_record == 0 {
        return Err(Error::format(
            path,
            "header",
            format!(
                "signal `{}` has no samples per record",
                h.signals[first].label
            ),
        ));
    }
    Ok(records::Plan {
        signals,
        status: status.map(|i| (i, io.trigger_mask.unwrap_or(0xFFFF))),
    })
}

/// Copies each span's samples into a trial, numbering trials per label.
fn trials_of(
    path: &Path,
    columns: &[Vec<f64>],
    spans: Vec<spans::Span>,
) -> Result<(Vec<Trial>, Vec<String>)> {
    let n = columns[0].len();
    let subject = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("subject")
        .to_string();
    let mut labels = super::labels::LabelIndex::new();
    let mut trials = Vec::with_capacity(spans.len());
    // Spans that overlap may cover the recording a few times over, not once per span.
    let budget = MAX_COVERAGE * n;
    let mut covered = 0usize;
    for (label, range) in spans {
        covered += range.len();
        if covered > budget {
            return Err(Error::format(
                path,
                "annotations",
                format!(
                    "the annotations up to `{label}` cover the recording more than {MAX_COVERAGE} times over; trials come from annotations that mark parts of it"
                ),
            ));
        }
        let trial = labels.next_trial(&label, path, "annotations")?;
        let mut samples = Array2::zeros((range.len(), columns.len()));
        for (c, col) in columns.iter().enumerate() {
            samples
                .column_mut(c)
                .iter_mut()
                .zip(&col[range.clone()])
                .for_each(|(d, &v)| *d = v);
        }
        trials.push(Trial {
            subject: subject.clone(),
            label,
            trial,
            source: path.to_path_buf(),
            samples,
        });
    }
    Ok((trials, labels.into_names()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spans_that_cover_the_recording_many_times_over_are_refused() {
        let columns = vec![vec![0.0; 1000]];
        let p = Path::new("x.edf");
        let ok: Vec<spans::Span> = (0..3).map(|_| ("all".to_string(), 0..1000)).collect();
        let (trials, classes) = trials_of(p, &columns, ok).unwrap();
        assert_eq!((trials.len(), classes.len()), (3, 1));
        let many: Vec<spans::Span> = (0..3000).map(|_| ("all".to_string(), 0..1000)).collect();
        let e = trials_of(p, &columns, many).unwrap_err().to_string();
        assert!(e.contains("more than 3 times over"), "{e}");
    }
}
