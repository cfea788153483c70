//! The data records: the chosen signals' samples in physical units, a trigger channel's
//! codes, each record's onset and the annotations (TALs: time-stamped annotation lists).

use std::io::Read;
use std::path::Path;

use super::header::{Header, Kind, Plus};
use crate::error::{Error, Result};

/// Most samples per channel a recording may hold (a day at 10 kHz).
pub const MAX_SAMPLES: usize = 864_000_000;

/// One annotation: onset and duration in seconds (`None`: a marker), and its text.
#[derive(Clone, Debug, PartialEq)]
pub struct Annotation {
    /// Seconds after the file's start.
    pub onset: f64,
    /// Seconds it lasts; `None` (or 0) for a marker.
    pub duration: Option<f64>,
    /// Its text, trimmed.
    pub text: String,
}

/// What the records hold, for the signals asked for.
#[derive(Debug, Default)]
pub struct Records {
    /// One column of physical values per chosen signal.
    pub columns: Vec<Vec<f64>>,
    /// The trigger channel's codes (masked), at the chosen signals' rate.
    pub codes: Option<Vec<u32>>,
    /// Each record's onset in seconds after the file's start.
    pub onsets: Vec<f64>,
    /// Every non-empty annotation text.
    pub annotations: Vec<Annotation>,
}

/// What to read: the chosen signals (header indices) and the trigger channel with its mask.
pub struct Plan {
    /// Header indices of the signals that become channels.
    pub signals: Vec<usize>,
    /// Header index of the trigger channel and the bits of its codes.
    pub status: Option<(usize, u32)>,
}

/// Reads every data record of `header` from `r` (positioned after the header).
pub fn read(r: &mut impl Read, path: &Path, header: &Header, plan: &Plan) -> Result<Records> {
    let kind = header.kind;
    let per_record = plan
        .signals
        .first()
        .map(|&i| header.signals[i].per_record)
        .unwrap_or(0);
    if (header.records as u128) * (per_record as u128) > MAX_SAMPLES as u128 {
        return Err(Error::format(
            path,
            "header",
            format!("more than {MAX_SAMPLES} samples per channel"),
        ));
    }
    let scales: Vec<(f64, f64)> = plan
        .signals
        .iter()
        .map(|&i| {
            let s = &header.signals[i];
            s.scale().ok_or_else(|| {
                Error::format(
                    path,
                    "header",
                    format!(
                        "signal `{}`: its physical ({} to {}) and digital ({} to {}) ranges give no scale (equal physical limits, or a digital maximum not above the minimum); leave it out with [io] channels",
                        s.label, s.physical.0, s.physical.1, s.digital.0, s.digital.1
                    ),
                )
            })
        })
        .collect::<Result<_>>()?;
    let total = header.records * per_record;
    let mut out = Records {
        // One allocation per column (`vec![v; n]` would clone `v` without its capacity).
        columns: (0..plan.signals.len())
            .map(|_| Vec::with_capacity(total))
            .collect(),
        codes: plan.status.map(|_| Vec::with_capacity(total)),
        onsets: Vec::with_capacity(header.records),
        annotations: Vec::new(),
    };
    let annotation_signals: Vec<usize> = (0..header.signals.len())
        .filter(|&i| header.signals[i].is_annotations())
        .collect();
    let mut buf = vec![0u8; header.record_bytes];
    for rec in 0..header.records {
        let place = || format!("data record {}", rec + 1);
        r.read_exact(&mut buf)
            .map_err(|e| Error::format(path, place(), format!("cut short: {e}")))?;
        for (column, (&i, &(bit, off))) in
            out.columns.iter_mut().zip(plan.signals.iter().zip(&scales))
        {
            let s = &header.signals[i];
            let bytes = s.bytes_in(&buf, kind);
            column.extend(digital(bytes, kind).map(|d| bit * (off + d as f64)));
        }
        if let (Some((i, mask)), Some(codes)) = (plan.status, out.codes.as_mut()) {
            let s = &header.signals[i];
            let bytes = s.bytes_in(&buf, kind);
            let raw: Vec<u32> = digital(bytes, kind).map(|d| d as u32 & mask).collect();
            // At the channels' rate: sample j of a record takes the code at the same time.
            codes.extend((0..per_record).map(|j| {
                raw.get(j * s.per_record / per_record.max(1))
                    .copied()
                    .unwrap_or(0)
            }));
        }
        let mut onset = None;
        for (k, &i) in annotation_signals.iter().enumerate() {
            let s = &header.signals[i];
            let bytes = s.bytes_in(&buf, kind);
            let tals = parse_tals(bytes)
                .map_err(|m| Error::format(path, format!("{}, annotations", place()), m))?;
            for (t, tal) in tals.into_iter().enumerate() {
                // The record's first TAL is its time-keeping one: an empty first text.
                if k == 0
                    && t == 0
                    && header.plus != Plus::Plain
                    && tal.texts.first().is_some_and(|x| x.is_empty())
                {
                    onset = Some(tal.onset);
                }
                for text in &tal.texts {
                    let text = text.trim();
                    if !text.is_empty() {
                        out.annotations.push(Annotation {
                            onset: tal.onset,
                            duration: tal.duration,
                            text: text.to_string(),
                        });
                    }
                }
            }
        }
        let start = match (header.plus, onset) {
            (_, Some(o)) => o,
            (Plus::Discontinuous, None) => {
                return Err(Error::format(
                    path,
                    format!("{}, annotations", place()),
                    "no time-keeping annotation: an EDF+D/BDF+D record must state its onset",
                ))
            }
            // Continuous files without one: records back to back.
            _ => rec as f64 * header.record_seconds,
        };
        out.onsets.push(start);
    }
    Ok(out)
}

/// The digital values of one signal's bytes in a record (little-endian two's complement).
fn digital(bytes: &[u8], kind: Kind) -> impl Iterator<Item = i32> + '_ {
    bytes
        .chunks_exact(kind.sample_bytes())
        .map(move |b| match kind {
            Kind::Edf => i32::from(i16::from_le_bytes([b[0], b[1]])),
            Kind::Bdf => i32::from_le_bytes([0, b[0], b[1], b[2]]) >> 8,
        })
}

/// One time-stamped annotation list.
#[derive(Debug, PartialEq)]
struct Tal {
    onset: f64,
    duration: Option<f64>,
    texts: Vec<String>,
}

/// Parses an annotations signal's bytes in one record: TALs `+onset[\x15duration]\x14`
/// `[text\x14]…\x00`, then NUL padding.
fn parse_tals(bytes: &[u8]) -> std::result::Result<Vec<Tal>, String> {
    if bytes.last().is_some_and(|&b| b != 0) {
        return Err("no NUL at the end of the annotation bytes".into());
    }
    let mut out = Vec::new();
    for tal in bytes.split(|&b| b == 0).filter(|t| !t.is_empty()) {
        let Some(body) = tal.strip_suffix(&[0x14]) else {
            return Err("a TAL does not end in 0x14 before its NUL".into());
        };
        let mut parts = body.split(|&b| b == 0x14);
        let head = parts.next().unwrap_or_default();
        let (onset, duration) = match head.iter().position(|&b| b == 0x15) {
            Some(p) => (&head[..p], Some(&head[p + 1..])),
            None => (head, None),
        };
        let onset = time(onset, true).ok_or_else(|| {
            format!(
                "TAL onset `{}` is not +seconds or -seconds",
                String::from_utf8_lossy(onset)
            )
        })?;
        let duration = match duration {
            Some(d) => Some(time(d, false).ok_or_else(|| {
                format!(
                    "TAL duration `{}` is not seconds",
                    String::from_utf8_lossy(d)
                )
            })?),
            None => None,
        };
        let texts = parts
            .map(|t| String::from_utf8_lossy(t).into_owned())
            .collect();
        out.push(Tal {
            onset,
            duration,
            texts,
        });
    }
    Ok(out)
}

/// A TAL time: `[+-]digits[.digits]` (the sign required for onsets, absent for durations).
fn time(b: &[u8], signed: bool) -> Option<f64> {
    let digits = if signed {
        match b.first() {
            Some(b'+') | Some(b'-') => &b[1..],
            _ => return None,
        }
    } else {
        b
    };
    let ok = !digits.is_empty()
        && digits.iter().all(|c| c.is_ascii_digit() || *c == b'.')
        && digits.iter().filter(|&&c| c == b'.').count() <= 1
        && digits[0] != b'.';
    if !ok {
        return None;
    }
    std::str::from_utf8(b)
        .ok()?
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tals_parse_as_the_edf_plus_specification_writes_them() {
        let bytes =
            b"+0\x14\x14\x00+1.5\x152\x14cyl\x14\x00+600\x14REC STOP\x14two\x14\x00\x00\x00";
        let t = parse_tals(bytes).unwrap();
        assert_eq!(t.len(), 3);
        assert_eq!(
            t[0],
            Tal {
                onset: 0.0,
                duration: None,
                texts: vec!["".into()]
            }
        );
        assert_eq!(t[1].onset, 1.5);
        assert_eq!(t[1].duration, Some(2.0));
        assert_eq!(t[1].texts, ["cyl"]);
        assert_eq!(t[2].texts, ["REC STOP", "two"]);
        for bad in [
            &b"+0\x14\x14"[..],       // no NUL
            b"0\x14\x14\x00",         // no sign
            b"+1e5\x14\x14\x00",      // not digits
            b"+1\x15-2\x14x\x14\x00", // negative duration
            b"+1\x14x\x00",           // no final 0x14
            b"+\xc3\x14x\x14\x00",    // not ASCII
        ] {
            assert!(parse_tals(bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn bdf_samples_are_sign_extended_24_bit() {
        let v: Vec<i32> =
            digital(&[0xFF, 0xFF, 0xFF, 0x00, 0x00, 0x80, 0x01, 0, 0], Kind::Bdf).collect();
        assert_eq!(v, [-1, -8_388_608, 1]);
        let v: Vec<i32> = digital(&[0x00, 0x80, 0xFF, 0x7F], Kind::Edf).collect();
        assert_eq!(v, [-32768, 32767]);
    }
}
