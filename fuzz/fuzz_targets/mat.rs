//! Fuzz target `mat`: see `myograsp::fuzzing::mat`.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| myograsp::fuzzing::mat(data));
