//! Fuzz target `events`: see gridsim::fuzzing::events.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| gridsim::fuzzing::events(data));
