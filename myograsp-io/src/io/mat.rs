//! A strict reader for MATLAB level-5 MAT-files: numeric matrices, plain or zlib-compressed.
//!
//! Written for this project rather than taken from a crate so that every malformed file
//! gives an error naming the byte offset and the array, never a panic, and so that no size
//! field read from the file can make it allocate more than the file holds.

use std::io::Read;
use std::path::Path;

use crate::error::{Error, Result};

/// One numeric array from a MAT-file, converted to `f64`, column-major as MATLAB stores it.
#[derive(Clone, Debug, PartialEq)]
pub struct MatArray {
    /// The variable name.
    pub name: String,
    /// Dimensions (at least two).
    pub dims: Vec<usize>,
    /// Real part, column-major (the first index varies fastest).
    pub data: Vec<f64>,
}

impl MatArray {
    /// Rows and columns of a two-dimensional array, `None` for more dimensions.
    pub fn shape2(&self) -> Option<(usize, usize)> {
        match self.dims.as_slice() {
            [r, c] => Some((*r, *c)),
            _ => None,
        }
    }

    /// Element (row, col) of a two-dimensional array.
    pub fn at(&self, row: usize, col: usize) -> f64 {
        self.data[col * self.dims[0] + row]
    }
}

/// What one file may make the reader hold, inflated bytes and decoded values together:
/// at least this much, whatever the file's size.
pub const BUDGET_FLOOR: u64 = 96 << 20;
/// ... and otherwise this many times the file's size. With the decoded arrays copied once
/// into trials, a command stays within max(256 MB, 20 × the file's size)
/// (`docs/reliability.md`).
pub const BUDGET_PER_FILE_BYTE: u64 = 6;

/// The allocation budget of a file of `len` bytes.
pub fn budget_for(len: usize) -> u64 {
    BUDGET_FLOOR.max(BUDGET_PER_FILE_BYTE.saturating_mul(len as u64))
}

const MI_INT8: u32 = 1;
const MI_UINT8: u32 = 2;
const MI_INT16: u32 = 3;
const MI_UINT16: u32 = 4;
const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_SINGLE: u32 = 7;
const MI_DOUBLE: u32 = 9;
const MI_INT64: u32 = 12;
const MI_UINT64: u32 = 13;
const MI_MATRIX: u32 = 14;
const MI_COMPRESSED: u32 = 15;
const MI_UTF8: u32 = 16;

/// Reads every numeric array of the MAT-file at `path`. Cells, structs, character and
/// sparse arrays are skipped; their names are returned in the second element.
pub fn read_mat(path: &Path) -> Result<(Vec<MatArray>, Vec<String>)> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    parse_mat(&bytes, path)
}

/// Parses MAT-file `bytes`; `path` is only used in error messages.
pub fn parse_mat(bytes: &[u8], path: &Path) -> Result<(Vec<MatArray>, Vec<String>)> {
    if bytes.len() < 128 {
        return Err(Error::format(
            path,
            format!("byte {}", bytes.len()),
            "file ends inside the 128-byte MAT-file header (truncated or not a MAT-file)",
        ));
    }
    let little = match &bytes[126..128] {
        b"IM" => true,
        b"MI" => false,
        _ => {
            return Err(Error::format(
                path,
                "byte 126",
                "no MATLAB 5 endian indicator (`IM`/`MI`): not a level-5 MAT-file \
                 (MATLAB v4 and v7.3/HDF5 files are not supported)",
            ))
        }
    };
    let mut p = Parser {
        path,
        little,
        arrays: Vec::new(),
        skipped: Vec::new(),
        budget: budget_for(bytes.len()),
        limit: budget_for(bytes.len()),
    };
    p.elements(bytes, 128, 0)?;
    Ok((p.arrays, p.skipped))
}

struct Parser<'a> {
    path: &'a Path,
    little: bool,
    arrays: Vec<MatArray>,
    skipped: Vec<String>,
    /// Bytes the file may still make us hold (inflated elements, decoded values), shared
    /// by every element however deeply compressed elements nest.
    budget: u64,
    /// The budget the file started with.
    limit: u64,
}

/// One data element: its type, payload, and the offset just past it.
struct Element<'b> {
    kind: u32,
    data: &'b [u8],
    next: usize,
}

impl<'a> Parser<'a> {
    fn err(&self, at: usize, inflated: usize, msg: impl Into<String>) -> Error {
        let loc = if inflated > 0 {
            format!("compressed element at byte {inflated}, inflated offset {at}")
        } else {
            format!("byte {at}")
        };
        Error::format(self.path, loc, msg)
    }

    /// Takes `bytes` from the file's budget, or fails naming the element.
    fn spend(&mut self, bytes: u64, at: usize, inflated: usize, what: &str) -> Result<()> {
        if bytes > self.budget {
            return Err(self.err(
                at,
                inflated,
                format!(
                    "{what} would take the file past its allocation budget of {} MiB \
                     (max({} MiB, {} × the file's size)): a decompression bomb or a corrupt size",
                    self.limit >> 20,
                    BUDGET_FLOOR >> 20,
                    BUDGET_PER_FILE_BYTE
                ),
            ));
        }
        self.budget -= bytes;
        Ok(())
    }

    fn u32_at(&self, buf: &[u8], at: usize) -> u32 {
        let b = [buf[at], buf[at + 1], buf[at + 2], buf[at + 3]];
        if self.little {
            u32::from_le_bytes(b)
        } else {
            u32::from_be_bytes(b)
        }
    }

    /// Reads the element starting at `at` in `buf`; `padded` aligns the next one to 8 bytes.
    fn element<'b>(
        &self,
        buf: &'b [u8],
        at: usize,
        inflated: usize,
        padded: bool,
    ) -> Result<Element<'b>> {
        if buf.len() - at < 8 {
            return Err(self.err(
                at,
                inflated,
                "file ends inside a data element tag (truncated)",
            ));
        }
        let first = self.u32_at(buf, at);
        if first >> 16 != 0 {
            // Small data element: type and size packed into 4 bytes, payload in the next 4.
            let size = (first >> 16) as usize;
            if size > 4 {
                return Err(self.err(at, inflated, format!("small data element of {size} bytes")));
            }
            return Ok(Element {
                kind: first & 0xffff,
                data: &buf[at + 4..at + 4 + size],
                next: at + 8,
            });
        }
        let size = self.u32_at(buf, at + 4) as usize;
        let start = at + 8;
        if buf.len() - start < size {
            return Err(self.err(
                at,
                inflated,
                format!(
                    "data element of {size} bytes but only {} remain (truncated file)",
                    buf.len() - start
                ),
            ));
        }
        let mut next = start + size;
        if padded {
            next = (next + 7) & !7;
        }
        Ok(Element {
            kind: first,
            data: &buf[start..start + size],
            next: next.min(buf.len()),
        })
    }

    /// Top-level elements of `buf` from `at` to its end.
    fn elements(&mut self, buf: &[u8], mut at: usize, inflated: usize) -> Result<()> {
        while at < buf.len() {
            let el = self.element(buf, at, inflated, true)?;
            match el.kind {
                MI_MATRIX => self.matrix(el.data, at + 8, inflated)?,
                MI_COMPRESSED => {
                    let mut out = Vec::new();
                    let mut z = flate2::read::ZlibDecoder::new(el.data).take(self.budget + 1);
                    z.read_to_end(&mut out).map_err(|e| {
                        self.err(at, inflated, format!("corrupt compressed element: {e}"))
                    })?;
                    self.spend(out.len() as u64, at, inflated, "compressed element")?;
                    let base = if inflated > 0 { inflated } else { at };
                    self.elements(&out, 0, base)?;
                    // Compressed elements are not padded to 8 bytes.
                    at = at + 8 + el.data.len();
                    continue;
                }
                _ => {} // other top-level elements (e.g. subsystem data) carry no arrays
            }
            at = el.next;
        }
        Ok(())
    }

    /// Parses one miMATRIX payload starting at offset `base` of its buffer.
    fn matrix(&mut self, m: &[u8], base: usize, inflated: usize) -> Result<()> {
        if m.is_empty() {
            return Ok(()); // an empty matrix element
        }
        let flags = self.element(m, 0, inflated, true)?;
        if flags.kind != MI_UINT32 || flags.data.len() < 8 {
            return Err(self.err(base, inflated, "array flags sub-element missing"));
        }
        let class = self.u32_at(flags.data, 0) & 0xff;
        let complex = self.u32_at(flags.data, 0) & 0x0800 != 0;
        let dims_el = self.element(m, flags.next, inflated, true)?;
        if dims_el.kind != MI_INT32 || dims_el.data.len() % 4 != 0 || dims_el.data.len() < 8 {
            return Err(self.err(
                base + flags.next,
                inflated,
                "dimensions sub-element malformed",
            ));
        }
        let dims: Vec<usize> = (0..dims_el.data.len() / 4)
            .map(|i| self.u32_at(dims_el.data, 4 * i) as i32)
            .map(|d| d.max(0) as usize)
            .collect();
        let name_el = self.element(m, dims_el.next, inflated, true)?;
        if name_el.kind != MI_INT8 && name_el.kind != MI_UTF8 {
            return Err(self.err(
                base + dims_el.next,
                inflated,
                "array name sub-element missing",
            ));
        }
        let name = String::from_utf8_lossy(name_el.data).into_owned();
        // Numeric classes: mxDOUBLE (6) .. mxUINT64 (15). Others are skipped.
        if !(6..=15).contains(&class) {
            self.skipped.push(name);
            return Ok(());
        }
        let count = dims
            .iter()
            .try_fold(1usize, |acc, &d| acc.checked_mul(d))
            .ok_or_else(|| {
                self.err(
                    base,
                    inflated,
                    format!("array `{name}`: dimensions overflow"),
                )
            })?;
        let real = self.element(m, name_el.next, inflated, true)?;
        let decoded = (count as u64).saturating_mul(8);
        self.spend(decoded, base, inflated, &format!("array `{name}`"))?;
        let data = self.numbers(real.kind, real.data, count).map_err(|msg| {
            self.err(
                base + name_el.next,
                inflated,
                format!("array `{name}`: {msg}"),
            )
        })?;
        if complex {
            return Err(self.err(
                base,
                inflated,
                format!("array `{name}` is complex; EMG recordings must be real"),
            ));
        }
        self.arrays.push(MatArray { name, dims, data });
        Ok(())
    }

    fn numbers(&self, kind: u32, d: &[u8], count: usize) -> std::result::Result<Vec<f64>, String> {
        let le = self.little;
        // One loop per element type, so each compiles to a plain conversion.
        macro_rules! convert {
            ($t:ty) => {{
                const WIDTH: usize = std::mem::size_of::<$t>();
                if count.checked_mul(WIDTH) != Some(d.len()) {
                    return Err(format!(
                        "{} bytes of values for {count} elements of {WIDTH} bytes",
                        d.len()
                    ));
                }
                let (whole, _) = d.as_chunks::<WIDTH>();
                if le {
                    whole
                        .iter()
                        .map(|&b| <$t>::from_le_bytes(b) as f64)
                        .collect()
                } else {
                    whole
                        .iter()
                        .map(|&b| <$t>::from_be_bytes(b) as f64)
                        .collect()
                }
            }};
        }
        Ok(match kind {
            MI_INT8 => convert!(i8),
            MI_UINT8 => convert!(u8),
            MI_INT16 => convert!(i16),
            MI_UINT16 => convert!(u16),
            MI_INT32 => convert!(i32),
            MI_UINT32 => convert!(u32),
            MI_SINGLE => convert!(f32),
            MI_DOUBLE => convert!(f64),
            MI_INT64 => convert!(i64),
            MI_UINT64 => convert!(u64),
            other => return Err(format!("unsupported data type {other} for numeric values")),
        })
    }
}

/// Writes numeric 2-D arrays as an uncompressed little-endian level-5 MAT-file (used by
/// tests and fixtures; the layout is MATLAB's own `save -v6`).
pub fn write_mat(arrays: &[MatArray]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut header = [b' '; 128];
    let text = b"MATLAB 5.0 MAT-file, written by myograsp";
    header[..text.len()].copy_from_slice(text);
    header[116..124].fill(0);
    header[124..126].copy_from_slice(&0x0100u16.to_le_bytes());
    header[126..128].copy_from_slice(b"IM");
    out.extend_from_slice(&header);
    for a in arrays {
        let mut m = Vec::new();
        push_el(&mut m, MI_UINT32, &[6u8, 0, 0, 0, 0, 0, 0, 0]); // mxDOUBLE, no flags
        let dims: Vec<u8> = a
            .dims
            .iter()
            .flat_map(|&d| (d as i32).to_le_bytes())
            .collect();
        push_el(&mut m, MI_INT32, &dims);
        push_el(&mut m, MI_INT8, a.name.as_bytes());
        let vals: Vec<u8> = a.data.iter().flat_map(|v| v.to_le_bytes()).collect();
        push_el(&mut m, MI_DOUBLE, &vals);
        push_el(&mut out, MI_MATRIX, &m);
    }
    out
}

fn push_el(out: &mut Vec<u8>, kind: u32, data: &[u8]) {
    out.extend_from_slice(&kind.to_le_bytes());
    out.extend_from_slice(&(data.len() as u32).to_le_bytes());
    out.extend_from_slice(data);
    while !out.len().is_multiple_of(8) {
        out.push(0);
    }
}

#[cfg(test)]
#[path = "mat_tests.rs"]
mod tests;
