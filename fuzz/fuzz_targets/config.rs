//! Fuzz target `config`: see `myograsp::fuzzing::config`.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| myograsp::fuzzing::config(data));
