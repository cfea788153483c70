//! Fuzz target `filters`: see `myograsp::fuzzing::filters`.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| myograsp::fuzzing::filters(data));
