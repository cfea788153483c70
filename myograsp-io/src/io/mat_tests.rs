//! Tests of the parent module.

use super::*;

fn sample() -> Vec<MatArray> {
    vec![
        MatArray {
            name: "cyl_ch1".into(),
            dims: vec![2, 3],
            data: vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
        },
        MatArray {
            name: "x".into(),
            dims: vec![1, 1],
            data: vec![-0.5],
        },
    ]
}

#[test]
fn round_trips_what_it_writes() {
    let bytes = write_mat(&sample());
    let (arrays, skipped) = parse_mat(&bytes, Path::new("t.mat")).unwrap();
    assert_eq!(arrays, sample());
    assert!(skipped.is_empty());
    assert_eq!(arrays[0].at(1, 2), 6.0);
}

#[test]
fn every_truncation_is_an_error_naming_the_file() {
    let bytes = write_mat(&sample());
    for cut in 0..bytes.len() {
        // A cut exactly between two elements is a valid shorter file.
        if let Err(e) = parse_mat(&bytes[..cut], Path::new("cut.mat")) {
            let msg = e.to_string();
            assert!(msg.starts_with("cut.mat: "), "{msg}");
        }
    }
    let err = parse_mat(&bytes[..200], Path::new("cut.mat")).unwrap_err();
    assert!(err.to_string().contains("truncated"), "{err}");
}

#[test]
fn compressed_elements_are_inflated() {
    use flate2::write::ZlibEncoder;
    use std::io::Write;
    let plain = write_mat(&sample());
    let mut z = ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    z.write_all(&plain[128..]).unwrap();
    let packed = z.finish().unwrap();
    let mut bytes = plain[..128].to_vec();
    bytes.extend_from_slice(&MI_COMPRESSED.to_le_bytes());
    bytes.extend_from_slice(&(packed.len() as u32).to_le_bytes());
    bytes.extend_from_slice(&packed);
    let (arrays, _) = parse_mat(&bytes, Path::new("z.mat")).unwrap();
    assert_eq!(arrays, sample());
}

/// A matrix element whose dimensions multiply past usize: an error, not a panic.
#[test]
fn dimensions_whose_product_overflows_are_refused() {
    let mut m = Vec::new();
    push_el(&mut m, MI_UINT32, &[6u8, 0, 0, 0, 0, 0, 0, 0]);
    let dims: Vec<u8> = [1_824_726_041i32, 1_263_665_316, 8]
        .iter()
        .flat_map(|d| d.to_le_bytes())
        .collect();
    push_el(&mut m, MI_INT32, &dims);
    push_el(&mut m, MI_INT8, b"x");
    push_el(&mut m, MI_DOUBLE, &[0u8; 32]);
    let mut bytes = write_mat(&[]);
    push_el(&mut bytes, MI_MATRIX, &m);
    let err = parse_mat(&bytes, Path::new("o.mat"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("o.mat") && err.contains("`x`"), "{err}");
}

fn compress(data: &[u8]) -> Vec<u8> {
    use flate2::write::ZlibEncoder;
    use std::io::Write;
    let mut z = ZlibEncoder::new(Vec::new(), flate2::Compression::best());
    z.write_all(data).unwrap();
    z.finish().unwrap()
}

/// Compressed zeros, and compressed elements nested in each other, share one budget.
#[test]
fn decompression_bombs_stop_at_the_file_budget() {
    // 200 MiB of zeros in one element: past the 96 MiB floor.
    let zeros = vec![0u8; 200 << 20];
    let packed = compress(&zeros);
    let mut bytes = write_mat(&[]);
    bytes.extend_from_slice(&MI_COMPRESSED.to_le_bytes());
    bytes.extend_from_slice(&(packed.len() as u32).to_le_bytes());
    bytes.extend_from_slice(&packed);
    let err = parse_mat(&bytes, Path::new("z.mat"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("allocation budget"), "{err}");
    // Nested: each level holds 8 copies of the level below, 40 MiB at the fourth.
    let mut inner = vec![0u8; 10 << 20];
    inner[..8].copy_from_slice(&[0u8; 8]);
    let mut level = Vec::new();
    level.extend_from_slice(&99u32.to_le_bytes()); // an element type that carries no array
    level.extend_from_slice(&((10u32 << 20) - 8).to_le_bytes());
    level.extend_from_slice(&inner[8..]);
    for _ in 0..4 {
        let packed = compress(&level);
        let mut el = Vec::new();
        el.extend_from_slice(&MI_COMPRESSED.to_le_bytes());
        el.extend_from_slice(&(packed.len() as u32).to_le_bytes());
        el.extend_from_slice(&packed);
        level = el.repeat(8);
    }
    let mut bytes = write_mat(&[]);
    bytes.extend_from_slice(&level);
    let err = parse_mat(&bytes, Path::new("n.mat"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("allocation budget"), "{err}");
}

/// Top-level compressed elements draw on one budget: three of 40 MiB each fit alone and not
/// together; a corrupt one is reported by its place even when a later one is fine.
#[test]
fn top_level_compressed_elements_share_the_budget() {
    let packed = compress(&vec![0u8; 40 << 20]);
    let element = |payload: &[u8]| {
        let mut el = Vec::new();
        el.extend_from_slice(&MI_COMPRESSED.to_le_bytes());
        el.extend_from_slice(&(payload.len() as u32).to_le_bytes());
        el.extend_from_slice(payload);
        el
    };
    let mut one = write_mat(&[]);
    one.extend_from_slice(&element(&packed));
    assert!(parse_mat(&one, Path::new("one.mat")).is_ok());
    let mut three = write_mat(&[]);
    for _ in 0..3 {
        three.extend_from_slice(&element(&packed));
    }
    let err = parse_mat(&three, Path::new("three.mat"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("allocation budget"), "{err}");
    let mut bad = write_mat(&[]);
    let first_at = bad.len();
    bad.extend_from_slice(&element(b"not zlib at all"));
    bad.extend_from_slice(&element(&compress(&[0u8; 64])));
    let err = parse_mat(&bad, Path::new("bad.mat"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("corrupt compressed element"), "{err}");
    assert!(err.contains(&format!("byte {first_at}")), "{err}");
}

#[test]
fn not_a_mat_file() {
    let err = parse_mat(&[b'x'; 300], Path::new("n.mat")).unwrap_err();
    assert!(err.to_string().contains("endian indicator"), "{err}");
}

/// A level-5 MAT-file of one 1 × n matrix whose values are stored as `kind`, in either byte
/// order (`bytes_of` encodes one value in that order).
fn one_matrix(little: bool, kind: u32, values: &[u8]) -> Vec<u8> {
    let u32b = |x: u32| {
        if little {
            x.to_le_bytes()
        } else {
            x.to_be_bytes()
        }
    };
    let el = |out: &mut Vec<u8>, kind: u32, data: &[u8]| {
        out.extend_from_slice(&u32b(kind));
        out.extend_from_slice(&u32b(data.len() as u32));
        out.extend_from_slice(data);
        while !out.len().is_multiple_of(8) {
            out.push(0);
        }
    };
    let width = match kind {
        MI_INT8 | MI_UINT8 => 1,
        MI_INT16 | MI_UINT16 => 2,
        MI_INT32 | MI_UINT32 | MI_SINGLE => 4,
        _ => 8,
    };
    let mut m = Vec::new();
    let flags = [u32b(6), [0; 4]].concat(); // mxDOUBLE class, real
    el(&mut m, MI_UINT32, &flags);
    let n = (values.len() / width) as u32;
    el(&mut m, MI_INT32, &[u32b(1), u32b(n)].concat());
    el(&mut m, MI_INT8, b"v");
    el(&mut m, kind, values);
    let mut bytes = vec![b' '; 128];
    bytes[124..126].copy_from_slice(&if little {
        0x0100u16.to_le_bytes()
    } else {
        0x0100u16.to_be_bytes()
    });
    bytes[126..128].copy_from_slice(if little { b"IM" } else { b"MI" });
    el(&mut bytes, MI_MATRIX, &m);
    bytes
}

#[test]
fn every_numeric_storage_type_is_read_in_either_byte_order() {
    // MATLAB stores a double matrix in the smallest type that holds its values exactly.
    macro_rules! case {
        ($kind:expr, $t:ty, $vals:expr) => {
            for little in [true, false] {
                let vals: Vec<$t> = $vals;
                let raw: Vec<u8> = vals
                    .iter()
                    .flat_map(|v| {
                        if little {
                            v.to_le_bytes()
                        } else {
                            v.to_be_bytes()
                        }
                    })
                    .collect();
                let bytes = one_matrix(little, $kind, &raw);
                let (arrays, _) = parse_mat(&bytes, Path::new("t.mat")).unwrap();
                let want: Vec<f64> = vals.iter().map(|&v| v as f64).collect();
                assert_eq!(arrays[0].data, want, "{} little={little}", stringify!($t));
                assert_eq!(arrays[0].dims, vec![1, vals.len()]);
            }
        };
    }
    case!(MI_INT8, i8, vec![-128, -1, 0, 5, 127]);
    case!(MI_UINT8, u8, vec![0, 1, 200, 255]);
    case!(MI_INT16, i16, vec![-32768, -300, 0, 300, 32767]);
    case!(MI_UINT16, u16, vec![0, 1, 40000, 65535]);
    case!(MI_INT32, i32, vec![i32::MIN, -70000, 0, 70000, i32::MAX]);
    case!(MI_UINT32, u32, vec![0, 1, 3_000_000_000, u32::MAX]);
    case!(MI_SINGLE, f32, vec![-1.5, 0.0, 0.1, 3.4e38]);
    case!(MI_INT64, i64, vec![-(1 << 53), -1, 0, 1 << 53]);
    case!(MI_UINT64, u64, vec![0, 1, 1 << 53]);
    case!(MI_DOUBLE, f64, vec![-0.25, 0.0, 1e-300, 6.02e23]);
}
