//! Fuzz target `scenario`: see gridsim::fuzzing::scenario.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| gridsim::fuzzing::scenario(data));
