//! Fuzz target `cues`: see `myograsp::fuzzing::cues`.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| myograsp::fuzzing::cues(data));
