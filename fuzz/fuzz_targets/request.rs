//! Fuzz target `request`: see gridsim::fuzzing::request.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| gridsim::fuzzing::request(data));
