//! The EDF/BDF header: 256 bytes of recording fields, then 256 bytes per signal, all ASCII
//! fields (Biosemi's BDF version field is 0xFF followed by `BIOSEMI`).

use std::io::Read;
use std::path::Path;

use crate::error::{Error, Result};

/// Most signals a header may declare (EDFlib's limit): a hostile header cannot ask for a
/// large read.
pub const MAX_SIGNALS: usize = 4096;

/// Which of the formats the file is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// 16-bit samples.
    Edf,
    /// 24-bit samples (Biosemi).
    Bdf,
}

impl Kind {
    /// Bytes per sample.
    pub fn sample_bytes(self) -> usize {
        match self {
            Kind::Edf => 2,
            Kind::Bdf => 3,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Kind::Edf => "EDF",
            Kind::Bdf => "BDF",
        }
    }
}

/// Whether the file is EDF+/BDF+, and then whether its records are declared contiguous.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Plus {
    /// Plain EDF/BDF: no annotations signal, records back to back.
    Plain,
    /// EDF+C/BDF+C.
    Continuous,
    /// EDF+D/BDF+D: each record's onset is in its time-keeping annotation.
    Discontinuous,
}

/// One signal's header fields.
#[derive(Clone, Debug)]
pub struct Signal {
    /// Its label, trimmed (`EMG1`, `Status`, `EDF Annotations`).
    pub label: String,
    /// Its physical dimension, trimmed (`uV`).
    pub unit: String,
    /// Physical minimum and maximum.
    pub physical: (f64, f64),
    /// Digital minimum and maximum.
    pub digital: (i64, i64),
    /// Samples in each data record.
    pub per_record: usize,
    /// Byte offset of its samples within a data record.
    pub offset: usize,
}

impl Signal {
    /// Whether it is the EDF+/BDF+ annotations signal.
    pub fn is_annotations(&self) -> bool {
        self.label == "EDF Annotations" || self.label == "BDF Annotations"
    }

    /// Whether it is a trigger channel: Biosemi's `Status` (or a `Trigger` channel, as
    /// MNE reads them).
    pub fn is_status(&self) -> bool {
        self.label.eq_ignore_ascii_case("status") || self.label.eq_ignore_ascii_case("trigger")
    }

    /// Its samples' bytes in one data record.
    pub fn bytes_in<'a>(&self, record: &'a [u8], kind: Kind) -> &'a [u8] {
        &record[self.offset..self.offset + self.per_record * kind.sample_bytes()]
    }

    /// Physical value = bit · (offset + digital), as EDFlib (and so pyedflib) computes it;
    /// `None` when the ranges give no scale.
    pub fn scale(&self) -> Option<(f64, f64)> {
        let (pmin, pmax) = self.physical;
        let (dmin, dmax) = self.digital;
        if dmax <= dmin {
            return None;
        }
        let bit = (pmax - pmin) / (dmax - dmin) as f64;
        let off = pmax / bit - dmax as f64;
        (bit.is_finite() && bit != 0.0 && off.is_finite()).then_some((bit, off))
    }
}

/// The whole header.
#[derive(Clone, Debug)]
pub struct Header {
    /// EDF or BDF.
    pub kind: Kind,
    /// Plain, continuous or discontinuous.
    pub plus: Plus,
    /// Data records (from the file's size when the header says -1).
    pub records: usize,
    /// Seconds each data record spans.
    pub record_seconds: f64,
    /// Bytes of one data record.
    pub record_bytes: usize,
    /// The signals in file order.
    pub signals: Vec<Signal>,
}

impl Header {
    /// The file's format, for messages (`BDF+C`).
    pub fn describe(&self) -> String {
        let plus = match self.plus {
            Plus::Plain => "",
            Plus::Continuous => "+C",
            Plus::Discontinuous => "+D",
        };
        format!("{}{plus}", self.kind.name())
    }
}

/// Reads and checks the header of `path` (`len` bytes long) from `r`.
pub fn read(r: &mut impl Read, path: &Path, len: u64) -> Result<Header> {
    let mut main = [0u8; 256];
    r.read_exact(&mut main)
        .map_err(|_| Error::format(path, "header", "shorter than the 256-byte EDF header"))?;
    let kind = match &main[..8] {
        [0xFF, rest @ ..] if rest == b"BIOSEMI" => Kind::Bdf,
        b"0       " => Kind::Edf,
        v => {
            return Err(Error::format(
                path,
                "header, version",
                format!(
                    "{:?}: not an EDF (`0`) or BDF (0xFF `BIOSEMI`) file",
                    String::from_utf8_lossy(v)
                ),
            ))
        }
    };
    let field = |at: usize, len: usize, name: &str| -> Result<String> {
        let bytes = &main[at..at + len];
        if !bytes.is_ascii() {
            return Err(Error::format(path, format!("header, {name}"), "not ASCII"));
        }
        Ok(String::from_utf8_lossy(bytes).trim().to_string())
    };
    let number = |at: usize, len: usize, name: &str| -> Result<f64> {
        let text = field(at, len, name)?;
        text.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| {
                Error::format(
                    path,
                    format!("header, {name}"),
                    format!("`{text}` is not a number"),
                )
            })
    };
    let reserved = field(192, 44, "reserved field")?;
    let plus = if reserved.starts_with("EDF+C") || reserved.starts_with("BDF+C") {
        Plus::Continuous
    } else if reserved.starts_with("EDF+D") || reserved.starts_with("BDF+D") {
        Plus::Discontinuous
    } else {
        Plus::Plain
    };
    let count = |v: f64, name: &str, max: f64| -> Result<usize> {
        if v.fract() == 0.0 && (0.0..=max).contains(&v) {
            Ok(v as usize)
        } else {
            Err(Error::format(
                path,
                format!("header, {name}"),
                format!("{v}: not a count from 0 to {max}"),
            ))
        }
    };
    let ns = count(
        number(252, 4, "number of signals")?,
        "number of signals",
        MAX_SIGNALS as f64,
    )?;
    let header_bytes = count(number(184, 8, "header bytes")?, "header bytes", 1e9)?;
    if header_bytes != 256 * (ns + 1) {
        return Err(Error::format(
            path,
            "header, header bytes",
            format!(
                "{header_bytes}, but {ns} signals take {} bytes",
                256 * (ns + 1)
            ),
        ));
    }
    let record_seconds = number(244, 8, "record duration")?;
    let declared_records = number(236, 8, "number of data records")?;
    let mut rest = vec![0u8; 256 * ns];
    r.read_exact(&mut rest).map_err(|_| {
        Error::format(
            path,
            "header",
            format!("cut inside the {ns} signals' header fields"),
        )
    })?;
    let signals = signals(&rest, ns, kind, path)?;
    let record_bytes: usize = signals
        .iter()
        .map(|s| s.per_record * kind.sample_bytes())
        .sum();
    if record_bytes == 0 {
        return Err(Error::format(
            path,
            "header",
            "data records of 0 bytes: no signal has samples",
        ));
    }
    if record_seconds <= 0.0 && signals.iter().any(|s| !s.is_annotations()) {
        return Err(Error::format(
            path,
            "header, record duration",
            format!("{record_seconds} s: no sampling rate follows"),
        ));
    }
    let data_bytes = len.saturating_sub(header_bytes as u64);
    let records = if declared_records == -1.0 {
        // A recording that was never closed (Biosemi writes -1 until it stops): its records
        // are the whole ones the file holds.
        (data_bytes / record_bytes as u64) as usize
    } else {
        let n = count(declared_records, "number of data records", 1e12)?;
        let promised = (n as u64).saturating_mul(record_bytes as u64);
        if promised > data_bytes {
            return Err(Error::format(
                path,
                "header",
                format!(
                    "the header promises {n} data records of {record_bytes} bytes after {header_bytes} header bytes; the file holds {len} bytes (truncated, or a bad header)"
                ),
            ));
        }
        n
    };
    Ok(Header {
        kind,
        plus,
        records,
        record_seconds,
        record_bytes,
        signals,
    })
}

/// Parses the per-signal fields (each field holds `ns` values side by side).
fn signals(bytes: &[u8], ns: usize, kind: Kind, path: &Path) -> Result<Vec<Signal>> {
    let mut at = 0usize;
    let mut column = |width: usize, name: &'static str| -> Result<Vec<String>> {
        let out = (0..ns)
            .map(|i| {
                let b = &bytes[at + i * width..at + (i + 1) * width];
                if b.is_ascii() {
                    Ok(String::from_utf8_lossy(b).trim().to_string())
                } else {
                    Err(Error::format(
                        path,
                        format!("header, signal {} {name}", i + 1),
                        "not ASCII",
                    ))
                }
            })
            .collect();
        at += width * ns;
        out
    };
    let labels = column(16, "label")?;
    let _transducer = column(80, "transducer")?;
    let units = column(8, "physical dimension")?;
    let pmin = column(8, "physical minimum")?;
    let pmax = column(8, "physical maximum")?;
    let dmin = column(8, "digital minimum")?;
    let dmax = column(8, "digital maximum")?;
    let _prefilter = column(80, "prefiltering")?;
    let counts = column(8, "samples per record")?;
    let (lo, hi) = match kind {
        Kind::Edf => (-32768, 32767),
        Kind::Bdf => (-8_388_608, 8_388_607),
    };
    let mut offset = 0usize;
    let mut out = Vec::with_capacity(ns);
    for i in 0..ns {
        let place = |name: &str| format!("header, signal {} ({}) {name}", i + 1, labels[i]);
        let num = |text: &str, name: &str| -> Result<f64> {
            text.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    Error::format(path, place(name), format!("`{text}` is not a number"))
                })
        };
        let int = |text: &str, name: &str, lo: i64, hi: i64| -> Result<i64> {
            text.parse::<i64>()
                .ok()
                .filter(|v| (lo..=hi).contains(v))
                .ok_or_else(|| {
                    Error::format(
                        path,
                        place(name),
                        format!("`{text}` is not a whole number from {lo} to {hi}"),
                    )
                })
        };
        let per_record = int(&counts[i], "samples per record", 0, 100_000_000)? as usize;
        let s = Signal {
            label: labels[i].clone(),
            unit: units[i].clone(),
            physical: (
                num(&pmin[i], "physical minimum")?,
                num(&pmax[i], "physical maximum")?,
            ),
            digital: (
                int(&dmin[i], "digital minimum", lo, hi)?,
                int(&dmax[i], "digital maximum", lo, hi)?,
            ),
            per_record,
            offset,
        };
        offset += per_record * kind.sample_bytes();
        out.push(s);
    }
    Ok(out)
}
