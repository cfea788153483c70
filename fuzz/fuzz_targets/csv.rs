//! Fuzz target `csv`: see `myograsp::fuzzing::csv`.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| myograsp::fuzzing::csv(data));
