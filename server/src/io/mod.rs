//! Readers for PSS/E files.

pub mod dyr;
pub mod raw;
pub mod raw_writer;
