//! gridsim: a power-system transient-stability engine that reads PSS/E data, and the pieces the
//! co-simulation server is built from.
//!
//! The engine (everything in this crate except [`rpc`] and the binaries) is synchronous and free of
//! tokio/tonic so it can be tested and benchmarked on its own.
//!
//! * [`io`]: PSS/E RAW and DYR readers.
//! * [`network`]: the case as typed data and the admittance matrix.
//! * [`models`]: the dynamic device library, one file per PSS/E model.
//! * [`solver`]: the sparse LU wrapper (faer) with a symbolic factorisation reused across refactorisations.
//! * [`powerflow`]: Newton–Raphson power flow.
//! * [`dynamics`]: the time-domain simulation (network solution, devices, integration, the change
//!   queue of events, disturbances and actions).
//! * [`case`]: a case loaded for simulation (RAW + DYR read and cross-checked, power flow solved,
//!   the t = 0 simulation to copy): what the CLI and the server load cases through.
//! * [`scenario`] and [`reward`]: the co-simulation episodes (scenario, disturbances, rewards).
//! * [`heap`]: heap-size estimates (the server's snapshot memory accounting).
//! * [`sync`]: poison-tolerant locking (the one helper every `Mutex` goes through).
//! * [`rpc`]: the gRPC server (the only module that uses tokio/tonic).

pub mod case;
pub mod dynamics;
#[doc(hidden)]
pub mod fuzzing;
pub mod heap;
pub mod io;
pub mod models;
pub mod network;
pub mod powerflow;
pub mod reward;
pub mod rpc;
pub mod scenario;
pub mod solver;
pub mod sync;
pub(crate) mod vector;
