//! Fuzz target `edf`: see `myograsp::fuzzing::edf`.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| myograsp::fuzzing::edf(data));
