//! Fuzz target `grasps`: see `myograsp::fuzzing::grasps`.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| myograsp::fuzzing::grasps(data));
