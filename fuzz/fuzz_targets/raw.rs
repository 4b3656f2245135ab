//! Fuzz target `raw`: see gridsim::fuzzing::raw.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| gridsim::fuzzing::raw(data));
