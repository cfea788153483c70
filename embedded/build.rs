//! Embeds one subject's decoder spec and the raw samples to decide, from files the host
//! wrote (`tests/embedded.rs` does): `MYOGRASP_SPEC` (a `DecoderSpec` as JSON) and
//! `MYOGRASP_SAMPLES` (trials of interleaved f64 frames, see `src/main.rs`). The spec is
//! embedded as CBOR.

use std::path::PathBuf;
use std::{env, fs};

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("OUT_DIR"));
    fs::write(out.join("memory.x"), include_bytes!("memory.x")).expect("memory.x");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    for (var, name) in [
        ("MYOGRASP_SPEC", "spec.cbor"),
        ("MYOGRASP_SAMPLES", "samples.bin"),
    ] {
        println!("cargo:rerun-if-env-changed={var}");
        let Some(path) = env::var_os(var) else {
            panic!(
                "{var} is not set: the firmware embeds a decoder spec and samples written by \
                 the host; `cargo test --profile checked --workspace --all-targets` \
                 (tests/embedded.rs) writes both and builds this crate"
            );
        };
        println!("cargo:rerun-if-changed={}", PathBuf::from(&path).display());
        let bytes = fs::read(&path)
            .unwrap_or_else(|e| panic!("{var}={}: {e}", PathBuf::from(&path).display()));
        let bytes = if var == "MYOGRASP_SPEC" {
            // Read as the core's type (so a spec that would not parse fails here, on the
            // host), then written as CBOR.
            let spec: myograsp_core::spec::DecoderSpec = serde_json::from_slice(&bytes)
                .unwrap_or_else(|e| panic!("{var}: not a decoder spec: {e}"));
            let mut cbor = Vec::new();
            ciborium::into_writer(&spec, &mut cbor).expect("CBOR");
            cbor
        } else {
            bytes
        };
        fs::write(out.join(name), bytes).expect("write embedded input");
    }
}
