//! Fuzz target `model`: see `myograsp::fuzzing::model`.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| myograsp::fuzzing::model(data));
