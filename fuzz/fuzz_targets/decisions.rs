//! Fuzz target `decisions`: see `myograsp::fuzzing::decisions`.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| myograsp::fuzzing::decisions(data));
