//! Fuzz target `protocol`: see `myograsp::fuzzing::protocol`.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| myograsp::fuzzing::protocol(data));
