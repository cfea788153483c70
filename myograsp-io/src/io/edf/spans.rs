//! Where the trials lie: the recording's contiguous segments (split where an EDF+D record
//! does not start as the one before ends), and the labelled sample ranges given by the
//! annotations, by a trigger channel's codes, or by neither (unlabelled).

use std::ops::Range;
use std::path::Path;

use super::records::Annotation;
use crate::error::{Error, Result};

/// A trigger code held for less than this is a pulse marking an onset: its trial lasts to
/// the next code (as a marker annotation lasts to the next annotation).
pub const PULSE_SECONDS: f64 = 0.1;

/// A run of records back to back.
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    /// Its start, seconds after the file's start.
    pub start_s: f64,
    /// Index of its first sample among all samples read.
    pub first: usize,
    /// Its samples.
    pub len: usize,
}

/// A labelled (or, with an empty label, unlabelled) range of samples.
pub type Span = (String, Range<usize>);

/// Splits the records into segments at every gap in their onsets.
pub fn segments(
    onsets: &[f64],
    per_record: usize,
    record_seconds: f64,
    path: &Path,
) -> Result<Vec<Segment>> {
    let fs = per_record as f64 / record_seconds;
    let tolerance = 0.5 / fs;
    let mut out: Vec<Segment> = Vec::new();
    for (r, &onset) in onsets.iter().enumerate() {
        if let Some(last) = out.last_mut() {
            let due = last.start_s + last.len as f64 / fs;
            if (onset - due).abs() <= tolerance {
                last.len += per_record;
                continue;
            }
            if onset < due {
                return Err(Error::format(
                    path,
                    format!("data record {}, annotations", r + 1),
                    format!(
                        "the record starts at {onset} s, before the one before it ends ({due} s)"
                    ),
                ));
            }
        }
        out.push(Segment {
            start_s: onset,
            first: r * per_record,
            len: per_record,
        });
    }
    Ok(out)
}

/// The sample ranges of `t0 .. t1` seconds, one per segment it meets.
fn ranges(segments: &[Segment], fs: f64, t0: f64, t1: f64) -> Vec<Range<usize>> {
    segments
        .iter()
        .filter_map(|s| {
            let end = s.start_s + s.len as f64 / fs;
            let (a, b) = (t0.max(s.start_s), t1.min(end));
            let at =
                |t: f64| s.first + (((t - s.start_s) * fs).round().max(0.0) as usize).min(s.len);
            let r = at(a)..at(b);
            (b > a && r.end > r.start).then_some(r)
        })
        .collect()
}

/// The spans of the annotations: one with a duration spans `onset .. onset + duration`, a
/// marker spans to the next annotation's onset or the recording's end. A marker at the very
/// end (`REC STOP`) spans nothing; an onset outside the recording is refused.
pub fn from_annotations(
    mut annotations: Vec<Annotation>,
    segments: &[Segment],
    fs: f64,
    path: &Path,
) -> Result<Vec<Span>> {
    let (Some(first), Some(last)) = (segments.first(), segments.last()) else {
        return Ok(Vec::new());
    };
    let (start, end) = (first.start_s, last.start_s + last.len as f64 / fs);
    let tolerance = 0.5 / fs;
    annotations.sort_by(|a, b| a.onset.total_cmp(&b.onset));
    let mut out = Vec::new();
    for (i, a) in annotations.iter().enumerate() {
        if !(a.onset >= start - tolerance && a.onset <= end + tolerance) {
            return Err(Error::format(
                path,
                "annotations",
                format!(
                    "`{}` at {} s is outside the recording ({start} .. {end} s)",
                    a.text, a.onset
                ),
            ));
        }
        let stop = match a.duration {
            Some(d) if d > 0.0 => a.onset + d,
            _ => annotations[i + 1..]
                .iter()
                .find(|b| b.onset > a.onset)
                .map_or(end, |b| b.onset),
        };
        for r in ranges(segments, fs, a.onset, stop) {
            out.push((a.text.clone(), r));
        }
    }
    Ok(out)
}

/// The spans of a trigger channel: each run of one non-zero code, or, for a pulse (held
/// under [`PULSE_SECONDS`]), from its onset to the next code's. Code 0 is no event. Runs
/// stop at segment ends.
pub fn from_codes(codes: &[u32], segments: &[Segment], fs: f64) -> Vec<Span> {
    let pulse = (PULSE_SECONDS * fs).ceil() as usize;
    let mut out = Vec::new();
    for s in segments {
        let seg = &codes[s.first..(s.first + s.len).min(codes.len())];
        // Runs of equal codes within the segment.
        let mut runs: Vec<(u32, Range<usize>)> = Vec::new();
        for (j, &c) in seg.iter().enumerate() {
            match runs.last_mut() {
                Some((last, r)) if *last == c => r.end = j + 1,
                _ => runs.push((c, j..j + 1)),
            }
        }
        let events: Vec<&(u32, Range<usize>)> = runs.iter().filter(|(c, _)| *c != 0).collect();
        for (k, (code, r)) in events.iter().enumerate() {
            let stop = if r.len() < pulse {
                events.get(k + 1).map_or(seg.len(), |(_, next)| next.start)
            } else {
                r.end
            };
            out.push((code.to_string(), s.first + r.start..s.first + stop));
        }
    }
    out
}

/// One unlabelled span per segment.
pub fn unlabelled(segments: &[Segment]) -> Vec<Span> {
    segments
        .iter()
        .map(|s| (String::new(), s.first..s.first + s.len))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn note(onset: f64, duration: Option<f64>, text: &str) -> Annotation {
        Annotation {
            onset,
            duration,
            text: text.into(),
        }
    }

    #[test]
    fn contiguous_records_are_one_segment_and_gaps_split_them() {
        let p = Path::new("x.edf");
        let one = segments(&[0.0, 1.0, 2.0], 100, 1.0, p).unwrap();
        assert_eq!(
            one,
            [Segment {
                start_s: 0.0,
                first: 0,
                len: 300
            }]
        );
        let two = segments(&[0.5, 1.5, 10.0, 11.0], 100, 1.0, p).unwrap();
        assert_eq!(
            two,
            [
                Segment {
                    start_s: 0.5,
                    first: 0,
                    len: 200
                },
                Segment {
                    start_s: 10.0,
                    first: 200,
                    len: 200
                }
            ]
        );
        let e = segments(&[0.0, 0.5], 100, 1.0, p).unwrap_err().to_string();
        assert!(e.contains("record 2") && e.contains("before"), "{e}");
    }

    #[test]
    fn annotations_map_onto_segments_and_a_marker_at_the_end_spans_nothing() {
        let p = Path::new("x.edf");
        let segs = segments(&[0.0, 1.0, 5.0, 6.0], 100, 1.0, p).unwrap();
        let spans = from_annotations(
            vec![
                note(0.5, Some(1.0), "a"),   // 0.5 .. 1.5 s
                note(1.5, Some(4.0), "b"),   // across the gap: two pieces
                note(6.5, None, "c"),        // marker to the end (7 s)
                note(7.0, None, "REC STOP"), // at the end: nothing
            ],
            &segs,
            100.0,
            p,
        )
        .unwrap();
        let want: Vec<Span> = vec![
            ("a".into(), 50..150),
            ("b".into(), 150..200),
            ("b".into(), 200..250),
            ("c".into(), 350..400),
        ];
        assert_eq!(spans, want);
        let e = from_annotations(vec![note(7.5, None, "late")], &segs, 100.0, p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("`late` at 7.5 s is outside"), "{e}");
    }

    #[test]
    fn trigger_codes_give_held_runs_and_pulses_to_the_next_code() {
        let segs = [Segment {
            start_s: 0.0,
            first: 0,
            len: 100,
        }];
        // 100 Hz: code 3 held 20 samples; a 2-sample pulse of 5 lasting to the code 7 run.
        let mut codes = vec![0u32; 100];
        codes[10..30].fill(3);
        codes[40..42].fill(5);
        codes[60..90].fill(7);
        let spans = from_codes(&codes, &segs, 100.0);
        let want: Vec<Span> = vec![
            ("3".into(), 10..30),
            ("5".into(), 40..60),
            ("7".into(), 60..90),
        ];
        assert_eq!(spans, want);
    }
}
