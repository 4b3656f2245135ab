//! Fuzz target `dyr`: see gridsim::fuzzing::dyr.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| gridsim::fuzzing::dyr(data));
