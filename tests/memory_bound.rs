//! No input file makes a command use more than max(256 MB, 20 × the file's size), or take
//! more than 10 s to refuse it (`docs/reliability.md`). One test in its own binary: the peak
//! memory of this process's children is read with getrusage, which no other test can disturb.

use std::io::Write;
use std::process::Command;
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_myograsp");

fn el(out: &mut Vec<u8>, kind: u32, data: &[u8]) {
    out.extend_from_slice(&kind.to_le_bytes());
    out.extend_from_slice(&(data.len() as u32).to_le_bytes());
    out.extend_from_slice(data);
    while !out.len().is_multiple_of(8) {
        out.push(0);
    }
}

fn compressed(data: &[u8]) -> Vec<u8> {
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::best());
    z.write_all(data).unwrap();
    let packed = z.finish().unwrap();
    let mut out = Vec::new();
    out.extend_from_slice(&15u32.to_le_bytes());
    out.extend_from_slice(&(packed.len() as u32).to_le_bytes());
    out.extend_from_slice(&packed);
    out
}

fn header() -> Vec<u8> {
    let mut h = vec![b' '; 128];
    h[124..126].copy_from_slice(&0x0100u16.to_le_bytes());
    h[126..128].copy_from_slice(b"IM");
    h
}

/// A double matrix `name` of rows × cols zeros, as a miMATRIX element.
fn matrix(name: &str, rows: i32, cols: i32, values: usize) -> Vec<u8> {
    let mut m = Vec::new();
    el(&mut m, 6, &[6, 0, 0, 0, 0, 0, 0, 0]);
    let dims: Vec<u8> = [rows, cols].iter().flat_map(|d| d.to_le_bytes()).collect();
    el(&mut m, 5, &dims);
    el(&mut m, 1, name.as_bytes());
    el(&mut m, 9, &vec![0u8; values * 8]);
    let mut out = Vec::new();
    el(&mut out, 14, &m);
    out
}

fn peak_child_rss_bytes() -> u64 {
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: getrusage writes one rusage into the zeroed struct we own.
    let r = unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut u) };
    assert_eq!(r, 0);
    u.ru_maxrss as u64 * 1024 // kilobytes on Linux
}

#[test]
fn hostile_files_stay_within_the_memory_and_time_bound() {
    let dir = tempfile::tempdir().unwrap();
    let mut cases: Vec<(&str, Vec<u8>)> = Vec::new();
    // 1 GiB of compressed zeros: a 1 MB file.
    let mut f = header();
    f.extend(compressed(&vec![0u8; 1 << 30]));
    cases.push(("zeros.mat", f));
    // Compressed elements nested four deep, eight wide: 10 MiB at the bottom, 40 GiB in all.
    let mut level = {
        let mut l = Vec::new();
        el(&mut l, 99, &vec![0u8; (10 << 20) - 8]);
        l
    };
    for _ in 0..4 {
        level = compressed(&level).repeat(8);
    }
    let mut f = header();
    f.extend(level);
    cases.push(("nested.mat", f));
    // A matrix that claims 400 M samples (a continuous-layout `emg`) in a compressed element.
    let mut f = header();
    f.extend(compressed(&matrix("emg", 100_000_000, 4, 1 << 20)));
    cases.push(("claims.mat", f));
    // Dimensions whose product overflows.
    let mut f = header();
    f.extend(matrix("cyl_ch1", 1_824_726_041, 1_263_665_316, 4));
    cases.push(("overflow.mat", f));
    // Text files: a label change every sample (a trial per sample), 150 000 distinct labels,
    // and 20 000 channels for `plot` (its figure must stay small too).
    let mut flip = String::from("# myograsp recording v1\n# fs_hz: 500\ntrial,label,ch1,ch2\n");
    let mut i = 0usize;
    while flip.len() < 10_000_000 {
        flip += &format!("{},{},0.{i},0.5\n", i / 2, ["a", "b"][i % 2]);
        i += 1;
    }
    let mut names = String::from("# myograsp recording v1\n# fs_hz: 500\ntrial,label,ch1\n");
    for i in 0..150_000 {
        names += &format!("0,L{i},0.1\n");
    }
    let mut wide = String::from("# myograsp recording v1\n# fs_hz: 500\ntrial,label");
    for c in 1..=20_000 {
        wide += &format!(",ch{c}");
    }
    wide += "\n";
    for _ in 0..7 {
        wide += "0,a";
        wide += &",0.5".repeat(20_000);
        wide += "\n";
    }
    let texts: [(&str, String, &[&str]); 5] = [
        ("flip.csv", flip.clone(), &["features"]),
        ("flip_plot.csv", flip, &["plot"]),
        ("names.csv", names.clone(), &["features"]),
        ("names_plot.csv", names, &["plot"]),
        ("wide.csv", wide, &["plot"]),
    ];
    for (name, text, command) in &texts {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        let svg = dir.path().join("f.svg");
        let _ = std::fs::remove_file(&svg);
        let out_arg = if command[0] == "plot" {
            svg.clone()
        } else {
            dir.path().join("f.csv")
        };
        let t0 = Instant::now();
        let out = Command::new(BIN)
            .args(*command)
            .arg("--data")
            .arg(&p)
            .arg("--out")
            .arg(&out_arg)
            .output()
            .unwrap();
        let took = t0.elapsed();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            matches!(out.status.code(), Some(0 | 1)),
            "{name}: {:?} {err}",
            out.status
        );
        assert!(took < Duration::from_secs(10), "{name}: {took:?}");
        if let Ok(m) = std::fs::metadata(&svg) {
            assert!(m.len() <= 20 << 20, "{name}: a {} MB figure", m.len() >> 20);
        }
    }
    let mut largest = 0u64;
    for (name, bytes) in &cases {
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        largest = largest.max(bytes.len() as u64);
        let t0 = Instant::now();
        let out = Command::new(BIN)
            .args(["features", "--data"])
            .arg(&p)
            .arg("--out")
            .arg(dir.path().join("f.csv"))
            .output()
            .unwrap();
        let took = t0.elapsed();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {:?} {err}", out.status);
        assert!(err.contains(name), "{name}: {err}");
        assert!(took < Duration::from_secs(10), "{name}: {took:?}");
    }
    let largest = largest.max(10_000_000);
    let bound = (256u64 << 20).max(20 * largest);
    let peak = peak_child_rss_bytes();
    assert!(
        peak <= bound,
        "peak {} MB > bound {} MB",
        peak >> 20,
        bound >> 20
    );
    eprintln!(
        "peak child RSS {} MB (bound {} MB)",
        peak >> 20,
        bound >> 20
    );
}
