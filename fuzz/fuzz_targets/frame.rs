//! Fuzz target `frame`: see `myograsp::fuzzing::frame`.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| myograsp::fuzzing::frame(data));
