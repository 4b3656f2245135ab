//! The server's Prometheus metrics (served as text on the HTTP listener's `/metrics`).
//!
//! The service reports sessions, steps and resets through [`Metrics`]; every GridSim call's
//! latency and non-OK status are taken by [`RpcMetricsLayer`] around the gRPC server, so the
//! service's handlers need no bookkeeping of their own for them (interceptor refusals included).

use std::future::Future;
use std::pin::Pin;
use std::sync::Arc;
use std::task::{Context, Poll};
use std::time::{Duration, Instant};

use super::snapshot::SnapshotStore;
use prometheus::{HistogramOpts, HistogramVec, IntCounter, IntCounterVec, IntGauge, Opts, Registry};

use super::pb;
use super::session::{Session, SessionSet};
use crate::scenario::Episode;
use crate::sync::lock;

/// The GridSim methods, as the `method` label spells them. A fixed list keeps the label's values
/// bounded whatever paths clients send.
const METHODS: &[&str] = &["ListCases", "Reset", "Step", "Observe", "CloseSession", "StepBatch", "Snapshot", "DeleteSnapshot"];
const SERVICE_PREFIX: &str = "/gridsim.v1.GridSim/";

/// Latency buckets, s: 0.25 ms (a 9-bus step) to about 16 s (a 2000-bus reset on a slow machine).
fn latency_buckets() -> Vec<f64> {
    prometheus::exponential_buckets(0.000_25, 2.0, 17).expect("valid buckets")
}

/// Every metric of the server, registered in one registry.
pub struct Metrics {
    registry: Registry,
    sessions_open: IntGauge,
    sessions_created: IntCounter,
    sessions_closed: IntCounter,
    sessions_reaped: IntCounter,
    steps: IntCounterVec,
    resets: IntCounterVec,
    step_seconds: HistogramVec,
    reset_seconds: HistogramVec,
    simulation_wall_seconds: prometheus::CounterVec,
    simulated_seconds: prometheus::CounterVec,
    rpc_seconds: HistogramVec,
    rpc_errors: IntCounterVec,
    resident_memory_bytes: IntGauge,
    snapshots: IntGauge,
    snapshot_memory_bytes: IntGauge,
}

impl Default for Metrics {
    fn default() -> Self {
        Self::new()
    }
}

impl Metrics {
    pub fn new() -> Self {
        let registry = Registry::new();
        fn reg<T: prometheus::core::Collector + Clone + 'static>(r: &Registry, c: T) -> T {
            r.register(Box::new(c.clone())).expect("metric names are unique");
            c
        }
        let gauge = |name: &str, help: &str| reg(&registry, IntGauge::new(name, help).unwrap());
        let counter = |name: &str, help: &str| reg(&registry, IntCounter::new(name, help).unwrap());
        let counter_vec =
            |name: &str, help: &str, labels: &[&str]| reg(&registry, IntCounterVec::new(Opts::new(name, help), labels).unwrap());
        let seconds_vec = |name: &str, help: &str| reg(&registry, prometheus::CounterVec::new(Opts::new(name, help), &["case"]).unwrap());
        let histogram_vec = |name: &str, help: &str, label: &str| {
            reg(&registry, HistogramVec::new(HistogramOpts::new(name, help).buckets(latency_buckets()), &[label]).unwrap())
        };
        Self {
            sessions_open: gauge("gridsim_sessions_open", "Sessions held now."),
            snapshots: gauge("gridsim_snapshots", "Snapshots held now (Snapshot RPC; bounded by --max-snapshots)."),
            snapshot_memory_bytes: gauge("gridsim_snapshot_memory_bytes", "Estimated memory of the snapshots held now, bytes."),
            sessions_created: counter("gridsim_sessions_created_total", "Sessions created (by a Reset without a session id)."),
            sessions_closed: counter("gridsim_sessions_closed_total", "Sessions closed by CloseSession."),
            sessions_reaped: counter("gridsim_sessions_reaped_total", "Sessions closed for being idle longer than --session-idle-timeout."),
            steps: counter_vec("gridsim_steps_total", "Agent steps made, by case.", &["case"]),
            resets: counter_vec("gridsim_resets_total", "Episodes started (successful Resets), by case.", &["case"]),
            step_seconds: histogram_vec(
                "gridsim_step_duration_seconds",
                "Wall time of a successful agent step (StepInfo.wall_ms), by case.",
                "case",
            ),
            reset_seconds: histogram_vec(
                "gridsim_reset_duration_seconds",
                "Wall time of a successful Reset (ResetResponse.wall_ms), by case.",
                "case",
            ),
            simulation_wall_seconds: seconds_vec(
                "gridsim_simulation_wall_seconds_total",
                "Wall time spent in successful steps and resets, by case.",
            ),
            simulated_seconds: seconds_vec("gridsim_simulated_seconds_total", "Simulated time advanced by agent steps, by case."),
            rpc_seconds: histogram_vec(
                "gridsim_rpc_duration_seconds",
                "Time from a GridSim request to its response, every status, by method.",
                "method",
            ),
            rpc_errors: counter_vec(
                "gridsim_rpc_errors_total",
                "GridSim calls answered with a status other than OK, by method and gRPC code.",
                &["method", "code"],
            ),
            resident_memory_bytes: gauge(
                "process_resident_memory_bytes",
                "Resident memory of the server process (VmRSS of /proc/self/status).",
            ),
            registry,
        }
    }

    /// A Reset succeeded on this session (a new one when it is the session's first).
    pub fn reset_done(&self, session: &Session, ep: &Episode, wall: Duration) {
        // `wall` is ResetResponse.wall_ms.
        let case = lock(&session.case).name.clone();
        if session.live.reset(ep) {
            self.sessions_created.inc();
        }
        self.resets.with_label_values(&[case.as_str()]).inc();
        self.reset_seconds.with_label_values(&[case.as_str()]).observe(wall.as_secs_f64());
        self.simulation_wall_seconds.with_label_values(&[case.as_str()]).inc_by(wall.as_secs_f64());
    }

    /// A step succeeded on this session (by Step or as an item of StepBatch): `r` is its answer.
    pub fn step_done(&self, session: &Session, r: &pb::StepResponse) {
        let case = lock(&session.case).name.clone();
        let advanced_s = session.live.step(r);
        let wall_s = r.info.as_ref().map_or(0.0, |i| i.wall_ms / 1e3);
        self.steps.with_label_values(&[case.as_str()]).inc();
        self.step_seconds.with_label_values(&[case.as_str()]).observe(wall_s);
        self.simulation_wall_seconds.with_label_values(&[case.as_str()]).inc_by(wall_s);
        self.simulated_seconds.with_label_values(&[case.as_str()]).inc_by(advanced_s.max(0.0));
    }

    pub fn session_closed(&self) {
        self.sessions_closed.inc();
    }

    pub fn session_reaped(&self) {
        self.sessions_reaped.inc();
    }

    /// One GridSim call answered (`code`: its gRPC status code).
    fn rpc_done(&self, method: &str, code: tonic::Code, elapsed: Duration) {
        self.rpc_seconds.with_label_values(&[method]).observe(elapsed.as_secs_f64());
        if code != tonic::Code::Ok {
            self.rpc_errors.with_label_values(&[method, &format!("{code:?}")]).inc();
        }
    }

    /// The metrics in Prometheus' text format, with the gauges read now.
    pub fn render(&self, sessions: &SessionSet, snapshots: &SnapshotStore) -> String {
        self.sessions_open.set(sessions.len() as i64);
        self.snapshots.set(snapshots.len() as i64);
        self.snapshot_memory_bytes.set(i64::try_from(snapshots.memory_bytes()).unwrap_or(i64::MAX));
        if let Some(rss) = resident_memory_bytes() {
            self.resident_memory_bytes.set(rss as i64);
        }
        prometheus::TextEncoder::new().encode_to_string(&self.registry.gather()).unwrap_or_else(|e| format!("# encoding failed: {e}\n"))
    }
}

/// VmRSS of /proc/self/status (Linux); None elsewhere.
fn resident_memory_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let kb = status.lines().find_map(|l| l.strip_prefix("VmRSS:"))?.trim().strip_suffix("kB")?.trim().parse::<u64>().ok()?;
    Some(kb * 1024)
}

/// Times every GridSim call and counts its non-OK statuses (a tower layer for tonic's server).
#[derive(Clone)]
pub struct RpcMetricsLayer(pub Arc<Metrics>);

impl<S> tower::Layer<S> for RpcMetricsLayer {
    type Service = RpcMetricsService<S>;
    fn layer(&self, inner: S) -> Self::Service {
        RpcMetricsService { inner, metrics: self.0.clone() }
    }
}

#[derive(Clone)]
pub struct RpcMetricsService<S> {
    inner: S,
    metrics: Arc<Metrics>,
}

impl<S, ReqBody, ResBody> tower::Service<axum::http::Request<ReqBody>> for RpcMetricsService<S>
where
    S: tower::Service<axum::http::Request<ReqBody>, Response = axum::http::Response<ResBody>>,
    S::Future: Send + 'static,
    S::Error: 'static,
    ResBody: 'static,
{
    type Response = S::Response;
    type Error = S::Error;
    type Future = Pin<Box<dyn Future<Output = Result<Self::Response, Self::Error>> + Send>>;

    fn poll_ready(&mut self, cx: &mut Context<'_>) -> Poll<Result<(), Self::Error>> {
        self.inner.poll_ready(cx)
    }

    fn call(&mut self, req: axum::http::Request<ReqBody>) -> Self::Future {
        let method = req.uri().path().strip_prefix(SERVICE_PREFIX).and_then(|m| METHODS.iter().find(|&&k| k == m).copied());
        let started = Instant::now();
        let response = self.inner.call(req);
        let metrics = self.metrics.clone();
        Box::pin(async move {
            let result = response.await;
            if let (Some(method), Ok(r)) = (method, &result) {
                // A unary call that fails is answered "trailers-only": its grpc-status is in the
                // headers. A successful one carries grpc-status 0 in the trailers, after the body.
                let code = r
                    .headers()
                    .get("grpc-status")
                    .and_then(|v| v.to_str().ok()?.parse::<i32>().ok())
                    .map(tonic::Code::from_i32)
                    .unwrap_or(tonic::Code::Ok);
                metrics.rpc_done(method, code, started.elapsed());
            }
            result
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_text_format_with_the_gauges() {
        let m = Metrics::new();
        m.session_closed();
        m.rpc_done("Step", tonic::Code::NotFound, Duration::from_millis(3));
        m.rpc_done("Step", tonic::Code::Ok, Duration::from_millis(1));
        let text = m.render(&SessionSet::new(4, Duration::from_secs(1)), &SnapshotStore::new(4));
        assert!(text.contains("gridsim_snapshots 0\n"), "{text}");
        assert!(text.contains("gridsim_sessions_closed_total 1\n"), "{text}");
        assert!(text.contains("gridsim_sessions_open 0\n"), "{text}");
        assert!(text.contains("gridsim_rpc_errors_total{code=\"NotFound\",method=\"Step\"} 1\n"), "{text}");
        assert!(text.contains("gridsim_rpc_duration_seconds_count{method=\"Step\"} 2\n"), "{text}");
        if cfg!(target_os = "linux") {
            let rss = text.lines().find_map(|l| l.strip_prefix("process_resident_memory_bytes ")).unwrap();
            assert!(rss.parse::<u64>().unwrap() > 1 << 20, "{rss}");
        }
    }
}
