//! The gRPC co-simulation server (`gridsim.v1.GridSim`, see `proto/gridsim/v1/gridsim.proto`).
//! The only module of the crate that uses tokio and tonic.
//!
//! * [`pb`]: the generated messages, client and server (from OUT_DIR, built by `build.rs`).
//! * `convert`: protocol ↔ engine conversions, validating requests (`TryFrom`).
//! * [`error`]: [`SessionError`] and its one mapping to `tonic::Status`.
//! * [`cases`]: the cases, loaded once on first use and shared by their sessions.
//! * [`session`]: the sessions, each with its own lock; idle ones are reaped.
//! * [`snapshot`]: saved episode states that Reset continues from (`--max-snapshots`).
//! * [`pool`]: the simulation threads (`--threads`); every piece of simulation work runs there,
//!   stopped between integration steps at its call's deadline or when its client goes away.
//! * [`limits`]: the bounds on every request (the `--max-*` flags, `--request-timeout`).
//! * `fault`: a test-only fault hook (debug builds only).
//! * [`service`]: the service.
//! * [`serve`]: the server with health, reflection, optional TLS and bearer token, and graceful
//!   shutdown.
//! * [`metrics`], [`live`], [`http`]: Prometheus metrics, what the dashboard shows of each
//!   session, and the optional HTTP listener serving both (`--http`).

pub mod cases;
pub(crate) mod convert;
pub mod error;
mod fault;
pub mod http;
pub mod limits;
pub mod live;
pub mod metrics;
pub mod pool;
pub mod service;
pub mod session;
pub mod snapshot;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

pub use error::SessionError;

/// Generated code of `gridsim.v1`.
pub mod pb {
    tonic::include_proto!("gridsim.v1");
    /// The encoded descriptor set of gridsim.proto (served by reflection).
    pub const FILE_DESCRIPTOR_SET: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/gridsim_descriptor.bin"));
}

/// Server settings (the `gridsim-server` flags).
#[derive(Debug, Clone)]
pub struct ServerConfig {
    pub listen: SocketAddr,
    pub case_dirs: Vec<PathBuf>,
    pub max_sessions: usize,
    /// Sessions without a request for this long are closed.
    pub session_idle_timeout: Duration,
    /// PEM certificate chain and key: serve TLS.
    pub tls_cert: Option<PathBuf>,
    pub tls_key: Option<PathBuf>,
    /// Require `authorization: Bearer <token>` on GridSim calls.
    pub auth_token: Option<String>,
    /// After the shutdown signal, how long in-flight calls and open connections may take.
    pub shutdown_grace: Duration,
    /// Serve the dashboard, /metrics and /healthz over HTTP here (`--http`; off when None).
    pub http_listen: Option<SocketAddr>,
    /// Simulation threads: Steps, StepBatch items and Reset builds run on at most this many.
    pub threads: usize,
    /// Most snapshots held at once; Snapshot beyond it is RESOURCE_EXHAUSTED.
    pub max_snapshots: usize,
    /// The bounds on every request (`--max-*`, `--request-timeout`).
    pub limits: limits::Limits,
}

/// The default of `--threads`: the number of cores this process may use.
pub fn default_threads() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

impl Default for ServerConfig {
    fn default() -> Self {
        Self {
            listen: SocketAddr::from(([127, 0, 0, 1], 50051)),
            case_dirs: Vec::new(),
            max_sessions: 256,
            session_idle_timeout: Duration::from_secs(600),
            tls_cert: None,
            tls_key: None,
            auth_token: None,
            shutdown_grace: Duration::from_secs(10),
            http_listen: None,
            threads: default_threads(),
            max_snapshots: 64,
            limits: limits::Limits::default(),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error("{0}")]
    Config(String),
    #[error("cannot listen on {addr}: {source}")]
    Bind { addr: SocketAddr, source: std::io::Error },
    #[error("transport: {0}")]
    Transport(#[from] tonic::transport::Error),
    #[error("reflection: {0}")]
    Reflection(#[from] tonic_reflection::server::Error),
}

/// Where the server listens, once it does (given to [`serve`]'s `on_bound`).
#[derive(Debug, Clone, Copy)]
pub struct BoundAddrs {
    pub grpc: SocketAddr,
    pub http: Option<SocketAddr>,
}

/// The `authorization` value that the token asks for.
fn token_header(token: &Option<String>) -> Option<String> {
    token.clone().filter(|t| !t.is_empty()).map(|t| format!("Bearer {t}"))
}

/// Compares in constant time: the work depends on the expected token's length only, never on
/// where the first difference is or on whether the lengths differ (the presented value is read
/// as if padded with zeros to that length).
fn token_matches(expected: &[u8], got: &[u8]) -> bool {
    let mut acc = 0u8;
    for (k, &e) in expected.iter().enumerate() {
        acc |= e ^ got.get(k).copied().unwrap_or(0);
    }
    let same_len = std::hint::black_box(expected.len() == got.len());
    std::hint::black_box(acc) == 0 && same_len
}

/// Serves until `shutdown` completes: then health goes NOT_SERVING, new connections are refused
/// and in-flight calls finish. `on_bound` gets the bound addresses (useful with port 0).
pub async fn serve(
    config: ServerConfig,
    on_bound: impl FnOnce(BoundAddrs),
    shutdown: impl std::future::Future<Output = ()>,
) -> Result<(), ServeError> {
    use tonic::transport::{Identity, Server, ServerTlsConfig};
    use tonic_health::ServingStatus;

    if config.max_sessions == 0 {
        return Err(ServeError::Config("--max-sessions must be at least 1".into()));
    }
    if config.max_snapshots == 0 {
        return Err(ServeError::Config("--max-snapshots must be at least 1".into()));
    }
    if config.session_idle_timeout.is_zero() {
        return Err(ServeError::Config("--session-idle-timeout must be positive".into()));
    }
    config.limits.validate().map_err(ServeError::Config)?;
    let limits = Arc::new(config.limits.clone());
    let pool = Arc::new(pool::SimPool::new(config.threads).map_err(ServeError::Config)?);
    let cases = Arc::new(CaseSetHandle::discover(&config.case_dirs).map_err(ServeError::Config)?);
    let sessions = Arc::new(session::SessionSet::new(config.max_sessions, config.session_idle_timeout));
    let metrics = Arc::new(metrics::Metrics::new());
    let snapshots = Arc::new(snapshot::SnapshotStore::with_memory_limit(config.max_snapshots, limits.max_snapshot_memory_bytes));

    let mut builder = Server::builder()
        .tcp_nodelay(true)
        .trace_fn(|req| tracing::info_span!("grpc", path = %req.uri().path()))
        .layer(metrics::RpcMetricsLayer(metrics.clone()))
        .layer(limits::RequestLimitsLayer { max_message_bytes: limits.max_message_bytes, request_timeout: limits.request_timeout });
    match (&config.tls_cert, &config.tls_key) {
        (Some(cert), Some(key)) => {
            let read = |p: &PathBuf| std::fs::read(p).map_err(|e| ServeError::Config(format!("{}: {e}", p.display())));
            let identity = Identity::from_pem(read(cert)?, read(key)?);
            builder = builder.tls_config(ServerTlsConfig::new().identity(identity))?;
        }
        (None, None) => {}
        _ => return Err(ServeError::Config("--tls-cert and --tls-key go together".into())),
    }
    if !config.listen.ip().is_loopback() && config.tls_cert.is_none() {
        tracing::warn!(listen = %config.listen, "listening beyond loopback without TLS: use --tls-cert/--tls-key (and --auth-token) on untrusted networks");
    }
    if !config.listen.ip().is_loopback() && config.auth_token.is_none() {
        tracing::warn!(listen = %config.listen, "listening beyond loopback without --auth-token: anyone who can reach the port can open sessions (see docs/security.md)");
    }

    let (health, health_service) = tonic_health::server::health_reporter();
    const SERVICE: &str = "gridsim.v1.GridSim";
    health.set_service_status(SERVICE, ServingStatus::Serving).await;
    health.set_service_status("", ServingStatus::Serving).await;
    let reflection_v1 = tonic_reflection::server::Builder::configure()
        .register_encoded_file_descriptor_set(pb::FILE_DESCRIPTOR_SET)
        .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
        .build_v1()?;
    let reflection_v1alpha = tonic_reflection::server::Builder::configure()
        .register_encoded_file_descriptor_set(pb::FILE_DESCRIPTOR_SET)
        .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
        .build_v1alpha()?;

    let token = token_header(&config.auth_token);
    let check = move |req: tonic::Request<()>| -> Result<tonic::Request<()>, tonic::Status> {
        let Some(expected) = &token else { return Ok(req) };
        match req.metadata().get("authorization") {
            Some(v) if token_matches(expected.as_bytes(), v.as_bytes()) => Ok(req),
            Some(_) => Err(tonic::Status::unauthenticated("wrong bearer token")),
            None => Err(tonic::Status::unauthenticated("this server requires 'authorization: Bearer <token>'")),
        }
    };
    let service = service::GridSimService {
        cases: cases.clone(),
        sessions: sessions.clone(),
        metrics: metrics.clone(),
        snapshots: snapshots.clone(),
        pool,
        limits: limits.clone(),
    };
    let grid = tonic::service::interceptor::InterceptedService::new(
        pb::grid_sim_server::GridSimServer::new(service).max_decoding_message_size(limits.max_message_bytes),
        check,
    );

    let listener = tokio::net::TcpListener::bind(config.listen).await.map_err(|source| ServeError::Bind { addr: config.listen, source })?;
    let addr = listener.local_addr().map_err(|source| ServeError::Bind { addr: config.listen, source })?;
    let incoming = tonic::transport::server::TcpIncoming::from(listener).with_nodelay(Some(true));
    let http = match config.http_listen {
        Some(at) => {
            let listener = tokio::net::TcpListener::bind(at).await.map_err(|source| ServeError::Bind { addr: at, source })?;
            let bound = listener.local_addr().map_err(|source| ServeError::Bind { addr: at, source })?;
            http::warn_if_exposed(bound, config.auth_token.is_some());
            let state = http::HttpState {
                sessions: sessions.clone(),
                metrics: metrics.clone(),
                snapshots: snapshots.clone(),
                bearer: token_header(&config.auth_token),
            };
            Some((bound, tokio::spawn(http::serve(listener, state))))
        }
        None => None,
    };

    // The reaper.
    let reaper = {
        let sessions = sessions.clone();
        let metrics = metrics.clone();
        tokio::spawn(async move {
            let mut tick = tokio::time::interval(sessions.reap_interval());
            // Sessions open at the last tick: when fewer are open now (closed or reaped), their
            // freed memory is returned to the system.
            let mut most_since_trim = 0usize;
            loop {
                tick.tick().await;
                for id in sessions.reap_idle() {
                    tracing::info!(session = %id, "idle session reaped");
                    metrics.session_reaped();
                }
                let open = sessions.len();
                if open < most_since_trim {
                    let _ = tokio::task::spawn_blocking(crate::heap::release_free_memory).await;
                }
                most_since_trim = open;
            }
        })
    };

    tracing::info!(%addr, cases = %cases.names(), max_sessions = config.max_sessions, idle_timeout_s = config.session_idle_timeout.as_secs_f64(), tls = config.tls_cert.is_some(), threads = config.threads, max_snapshots = config.max_snapshots, auth = config.auth_token.is_some(), http = ?http.as_ref().map(|h| h.0), "serving");
    on_bound(BoundAddrs { grpc: addr, http: http.as_ref().map(|h| h.0) });
    let health_for_shutdown = health.clone();
    let (signalled_tx, signalled_rx) = tokio::sync::oneshot::channel::<()>();
    let signal = async move {
        shutdown.await;
        tracing::info!("shutting down: health NOT_SERVING, finishing in-flight calls");
        health_for_shutdown.set_service_status(SERVICE, ServingStatus::NotServing).await;
        health_for_shutdown.set_service_status("", ServingStatus::NotServing).await;
        let _ = signalled_tx.send(());
    };
    let serving = builder
        .add_service(health_service)
        .add_service(reflection_v1)
        .add_service(reflection_v1alpha)
        .add_service(grid)
        .serve_with_incoming_shutdown(incoming, signal);
    // Clients that keep their connections open must not hold the server up forever.
    let grace = config.shutdown_grace;
    let deadline = async move {
        if signalled_rx.await.is_ok() {
            tokio::time::sleep(grace).await;
        } else {
            std::future::pending::<()>().await;
        }
    };
    let result = tokio::select! {
        r = serving => r,
        _ = deadline => {
            tracing::warn!(grace_s = grace.as_secs_f64(), "connections still open after the grace period: closing them");
            Ok(())
        }
    };
    reaper.abort();
    if let Some((_, task)) = http {
        task.abort();
    }
    tracing::info!(sessions = sessions.len(), "stopped");
    Ok(result?)
}

use cases::CaseSet as CaseSetHandle;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_loopback_and_the_embedded_case_loads() {
        let c = ServerConfig::default();
        assert!(c.listen.ip().is_loopback());
        let cases = cases::CaseSet::discover(&[]).unwrap();
        let ieee9 = cases.find("IEEE9").unwrap().load().unwrap();
        assert_eq!((ieee9.n_buses, ieee9.n_generators), (9, 3));
        assert!(cases.find("nope").is_err());
    }

    #[test]
    fn token_compare() {
        assert!(token_matches(b"Bearer x", b"Bearer x"));
        assert!(!token_matches(b"Bearer x", b"Bearer y"));
        assert!(!token_matches(b"Bearer x", b"Bearer xx"));
        assert!(!token_matches(b"Bearer x", b"Bearer "));
        assert!(!token_matches(b"Bearer x", b""));
        assert!(!token_matches(b"Bearer x\0", b"Bearer x"));
    }
}
