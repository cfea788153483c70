//! EDF+ and BDF+ recordings (European Data Format, 16- and 24-bit samples), read with the
//! `edf-rs` crate. Every ordinary signal is a channel (all at one rate); the annotations give
//! the labels and trials:
//! - an annotation with a duration spans `onset .. onset + duration`;
//! - one without (a marker) spans `onset ..` the next annotation's onset, or the file's end.
//!
//! Samples between annotations belong to no trial. Physical values are computed as EDFlib
//! (and so pyedflib) computes them. The subject is the file stem, as for UCI files.

use std::path::Path;

use edf_rs::file::EDFFile;
use edf_rs::record::Samples;
use edf_rs::EDFSpecifications;
use ndarray::Array2;

use super::dataset::{Dataset, Trial};
use crate::error::{Error, Result};

/// Most samples per channel a recording may hold (a day at 10 kHz).
const MAX_SAMPLES: usize = 864_000_000;

/// Loads an EDF+ or BDF+ file. `fs` must agree with the file's rate when given.
pub fn load(path: &Path, fs: Option<f64>) -> Result<Dataset> {
    // The crate is young; a malformed file must not take the process down.
    match std::panic::catch_unwind(|| read(path, fs)) {
        Ok(r) => r,
        Err(_) => Err(Error::format(
            path,
            "",
            "the EDF reader failed on this file (malformed header, records or annotations)",
        )),
    }
}

/// One annotation: onset and duration in seconds (duration 0 = a marker), and its text.
struct Annotation {
    onset: f64,
    duration: f64,
    text: String,
}

fn read(path: &Path, fs: Option<f64>) -> Result<Dataset> {
    let mut file = EDFFile::open(path).map_err(|e| edf_error(path, "header", e))?;
    let header = file.header.clone();
    // The header's sizes must fit the file before any record is read: a hostile header
    // cannot make the reader allocate beyond the file's own size.
    let len = std::fs::metadata(path)
        .map_err(|e| Error::io(path, e))?
        .len();
    let records = header.get_record_count().ok_or_else(|| {
        Error::format(
            path,
            "header",
            "record count -1: the recording was never finished",
        )
    })?;
    let record_bytes = header.data_record_bytes() as u64;
    let promised = (records as u64)
        .checked_mul(record_bytes)
        .and_then(|b| b.checked_add(header.get_header_bytes() as u64));
    match promised {
        Some(p) if record_bytes > 0 && p <= len => {}
        _ => {
            return Err(Error::format(
                path,
                "header",
                format!(
                    "the header promises {records} data records of {record_bytes} bytes after {} header bytes; the file holds {len} bytes (truncated, or a bad header)",
                    header.get_header_bytes()
                ),
            ))
        }
    }
    match header.get_specification() {
        EDFSpecifications::EDFPlus | EDFSpecifications::BDFPlus => {}
        EDFSpecifications::EDF | EDFSpecifications::BDF => return Err(Error::format(
            path,
            "header",
            "plain EDF/BDF holds no annotations; labels and trials come from EDF+/BDF+ annotations",
        )),
    }
    if !header.is_continuous() {
        return Err(Error::format(
            path,
            "header",
            "discontinuous recording (EDF+D/BDF+D): only continuous files (EDF+C/BDF+C) are read",
        ));
    }
    check_annotations(path, &header, records)?;
    let signals: Vec<_> = header
        .get_signals()
        .iter()
        .filter(|s| !s.is_annotation())
        .cloned()
        .collect();
    let Some(first) = signals.first() else {
        return Err(Error::format(
            path,
            "header",
            "no signals besides annotations",
        ));
    };
    let per_record = first.samples_count;
    let duration = header.get_record_duration();
    if let Some(s) = signals.iter().find(|s| s.samples_count != per_record) {
        return Err(Error::format(
            path,
            "header",
            format!(
                "signal `{}` has {} samples per record, `{}` has {per_record}: every channel must share one rate",
                s.label.trim(),
                s.samples_count,
                first.label.trim()
            ),
        ));
    }
    if !(duration > 0.0 && duration.is_finite()) || per_record == 0 {
        return Err(Error::format(
            path,
            "header",
            format!(
                "record duration {duration} s with {per_record} samples gives no sampling rate"
            ),
        ));
    }
    let rate = per_record as f64 / duration;
    if let Some(given) = fs {
        if (given - rate).abs() > 1e-9 * rate {
            return Err(Error::format(
                path,
                "header",
                format!("file says {rate} Hz, but {given} Hz was given"),
            ));
        }
    }
    // Physical value = bitvalue · (offset + digital), as EDFlib computes it.
    let scale: Vec<(f64, f64)> = signals
        .iter()
        .map(|s| {
            let bit = (s.physical_maximum - s.physical_minimum)
                / f64::from(s.digital_maximum - s.digital_minimum);
            (bit, s.physical_maximum / bit - f64::from(s.digital_maximum))
        })
        .collect();
    if let Some((s, _)) = signals.iter().zip(&scale).find(|(s, (bit, off))| {
        s.digital_maximum <= s.digital_minimum
            || !(bit.is_finite() && *bit != 0.0 && off.is_finite())
    }) {
        return Err(Error::format(
            path,
            "header",
            format!(
                "signal `{}`: its physical ({} to {}) and digital ({} to {}) ranges give no scale (the digital maximum must be above the minimum)",
                s.label.trim(),
                s.physical_minimum,
                s.physical_maximum,
                s.digital_minimum,
                s.digital_maximum
            ),
        ));
    }
    let channels = signals.len();
    let mut columns: Vec<Vec<f64>> = vec![Vec::new(); channels];
    let mut annotations = Vec::new();
    let mut record = 0usize;
    while let Some(r) = file
        .read_record()
        .map_err(|e| edf_error(path, &format!("data record {}", record + 1), e))?
    {
        record += 1;
        if r.raw_signal_samples.len() != channels {
            return Err(Error::format(
                path,
                format!("data record {record}"),
                "the record's signals do not match the header",
            ));
        }
        for ((col, samples), (bit, off)) in
            columns.iter_mut().zip(&r.raw_signal_samples).zip(&scale)
        {
            match samples {
                Samples::Values16Bit(v) => {
                    col.extend(v.iter().map(|&d| bit * (off + f64::from(d))))
                }
                Samples::Values24Bit(v) => {
                    col.extend(v.iter().map(|&d| bit * (off + f64::from(d))))
                }
            }
        }
        if columns[0].len() > MAX_SAMPLES {
            return Err(Error::format(
                path,
                format!("data record {record}"),
                format!("more than {MAX_SAMPLES} samples per channel"),
            ));
        }
        // The time-keeping TAL starts each record with an empty text; any text after it is
        // an annotation at the record's onset like any other, not to be dropped.
        for tal in r.annotations.iter().flatten() {
            for text in &tal.annotations {
                let text = text.trim();
                if !text.is_empty() {
                    annotations.push(Annotation {
                        onset: tal.onset,
                        duration: tal.duration,
                        text: text.to_string(),
                    });
                }
            }
        }
    }
    let n = columns[0].len();
    if n == 0 {
        return Err(Error::format(path, "", "no data records"));
    }
    let (trials, classes) = trials_of(path, rate, &columns, annotations)?;
    Ok(Dataset {
        fs: rate,
        channels,
        classes,
        trials,
        rest_label: None,
        filtered: None,
    })
}

/// How many times over the annotations' trials may cover the recording (each copies its
/// samples).
const MAX_COVERAGE: usize = 3;

/// Cuts the channels into one trial per annotation (see the module documentation).
fn trials_of(
    path: &Path,
    fs: f64,
    columns: &[Vec<f64>],
    mut annotations: Vec<Annotation>,
) -> Result<(Vec<Trial>, Vec<String>)> {
    let n = columns[0].len();
    let end_s = n as f64 / fs;
    if annotations.is_empty() {
        return Err(Error::format(
            path,
            "annotations",
            "no annotations: labels and trials come from EDF+ annotations",
        ));
    }
    annotations.sort_by(|a, b| a.onset.total_cmp(&b.onset));
    let subject = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("subject")
        .to_string();
    let mut labels = super::labels::LabelIndex::new();
    let mut trials = Vec::new();
    // Each trial copies its samples: annotations that overlap may cover the recording a few
    // times over, not once per annotation.
    let budget = MAX_COVERAGE * n;
    let mut covered = 0usize;
    for (i, a) in annotations.iter().enumerate() {
        if !(a.onset.is_finite() && a.onset >= 0.0 && a.onset < end_s) {
            return Err(Error::format(
                path,
                "annotations",
                format!(
                    "`{}` at {} s is outside the recording (0 .. {end_s} s)",
                    a.text, a.onset
                ),
            ));
        }
        let start = (a.onset * fs).round() as usize;
        let stop = if a.duration > 0.0 && a.duration.is_finite() {
            ((a.onset + a.duration) * fs).round() as usize
        } else {
            annotations[i + 1..]
                .iter()
                .find(|b| b.onset > a.onset)
                .map(|b| (b.onset * fs).round() as usize)
                .unwrap_or(n)
        }
        .min(n);
        if stop <= start {
            continue;
        }
        covered += stop - start;
        if covered > budget {
            return Err(Error::format(
                path,
                "annotations",
                format!(
                    "the annotations up to `{}` at {} s cover the recording more than {MAX_COVERAGE} times over; trials come from annotations that mark parts of it",
                    a.text, a.onset
                ),
            ));
        }
        let trial = labels.next_trial(&a.text, path, "annotations")?;
        let mut samples = Array2::zeros((stop - start, columns.len()));
        for (c, col) in columns.iter().enumerate() {
            samples
                .column_mut(c)
                .iter_mut()
                .zip(&col[start..stop])
                .for_each(|(d, &v)| *d = v);
        }
        trials.push(Trial {
            subject: subject.clone(),
            label: a.text.clone(),
            trial,
            source: path.to_path_buf(),
            samples,
        });
    }
    Ok((trials, labels.into_names()))
}

/// Checks every data record's annotation bytes before the crate parses them: each TAL (up to
/// its NUL) must end in 0x14 0x00 after an ASCII onset/duration closed by its own 0x14, and
/// the region must end in NUL padding. `edf-rs` 0.2 panics on a TAL whose header holds a
/// non-ASCII byte or no 0x14 (fuzzing found it), and reads past a region without a NUL.
fn check_annotations(
    path: &Path,
    header: &edf_rs::headers::edf_header::EDFHeader,
    records: usize,
) -> Result<()> {
    use std::io::{Read, Seek, SeekFrom};
    let bdf = matches!(
        header.get_specification(),
        EDFSpecifications::BDF | EDFSpecifications::BDFPlus
    );
    let sample_bytes = if bdf { 3 } else { 2 };
    let mut regions = Vec::new();
    let mut offset = 0usize;
    for s in header.get_signals() {
        let bytes = s.samples_count * sample_bytes;
        if s.is_annotation() {
            if s.annotation_char_bytes() != sample_bytes {
                return Err(Error::format(
                    path,
                    "header",
                    format!(
                        "an `{}` signal in a {} file",
                        s.label,
                        if bdf { "BDF" } else { "EDF" }
                    ),
                ));
            }
            regions.push((offset, bytes));
        }
        offset += bytes;
    }
    let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut buf = Vec::new();
    for r in 0..records {
        for &(at, len) in &regions {
            let place = format!("data record {}, annotations", r + 1);
            let start = header.get_header_bytes() + r * header.data_record_bytes() + at;
            buf.resize(len, 0);
            f.seek(SeekFrom::Start(start as u64))
                .and_then(|_| f.read_exact(&mut buf))
                .map_err(|e| Error::io(path, e))?;
            if buf.last() != Some(&0) {
                return Err(Error::format(
                    path,
                    place,
                    "no NUL at the end of the annotation bytes",
                ));
            }
            for tal in buf.split_inclusive(|&b| b == 0).filter(|t| t.len() > 1) {
                // `+onset[\x15duration]\x14[text\x14]…\x00`: an onset header closed by a
                // 0x14 before the final 0x14 0x00.
                let ok = tal.ends_with(&[0x14, 0]) && {
                    let body = &tal[..tal.len() - 2];
                    body.iter()
                        .position(|&b| b == 0x14)
                        .is_some_and(|head| body[..head].is_ascii())
                };
                if !ok {
                    return Err(Error::format(path, place, "a malformed annotation (TAL)"));
                }
            }
        }
    }
    Ok(())
}

fn edf_error(path: &Path, place: &str, e: edf_rs::error::edf_error::EDFError) -> Error {
    Error::source(format!("{}: {place}", path.display()), e)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn note(onset: f64, duration: f64, text: &str) -> Annotation {
        Annotation {
            onset,
            duration,
            text: text.into(),
        }
    }

    #[test]
    fn annotations_that_cover_the_recording_many_times_over_are_refused() {
        let columns = vec![vec![0.0; 1000]];
        let p = Path::new("x.edf");
        // Three whole-file annotations are a cover of 3: read.
        let ok: Vec<Annotation> = (0..3).map(|_| note(0.0, 10.0, "all")).collect();
        let (trials, classes) = trials_of(p, 100.0, &columns, ok).unwrap();
        assert_eq!((trials.len(), classes.len()), (3, 1));
        // 3 000 of them (a 207 KB file took 3.4 GB): refused after the fourth.
        let many: Vec<Annotation> = (0..3000).map(|_| note(0.0, 10.0, "all")).collect();
        let e = trials_of(p, 100.0, &columns, many).unwrap_err().to_string();
        assert!(e.contains("more than 3 times over"), "{e}");
    }
}
