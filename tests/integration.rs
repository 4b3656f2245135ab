//! The cross-component tests, one module per file of this folder, built as ONE test binary.
//!
//! Why one binary: each test binary links the whole engine and server and instantiates the tonic
//! client, tokio and the solvers again; fourteen of them cost minutes of a from-scratch test build
//! on 2 cores. The files stay as they were (run one with `cargo test -p gridsim --test
//! integration server_api::`). Kept apart, as binaries of their own: `validation_psse` (prints
//! the PSS/E comparison table), and `step_allocations` and `dead_time` (each installs a counting
//! global allocator, which a binary can have only one of).

// The helpers the files share, once for the whole binary (each file `use`s them).
mod common;
mod server_support;

#[path = "activsg2000_dynamics.rs"]
mod activsg2000_dynamics;
#[path = "cli.rs"]
mod cli;
#[path = "fuzz_regressions.rs"]
mod fuzz_regressions;
#[path = "ieee9_dynamics.rs"]
mod ieee9_dynamics;
#[path = "powerflow_reference.rs"]
mod powerflow_reference;
#[path = "server_activsg2000.rs"]
mod server_activsg2000;
#[path = "server_api.rs"]
mod server_api;
#[path = "server_batch.rs"]
mod server_batch;
#[path = "server_concurrency.rs"]
mod server_concurrency;
#[path = "server_disturbances.rs"]
mod server_disturbances;
#[path = "server_http.rs"]
mod server_http;
#[path = "server_reliability.rs"]
mod server_reliability;
#[path = "server_security.rs"]
mod server_security;
