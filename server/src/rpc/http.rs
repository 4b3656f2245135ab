//! The HTTP listener (`gridsim-server --http ADDR`, off by default): the dashboard page, the JSON
//! it polls, Prometheus metrics and a health check.
//!
//! | path                      | what                                                        |
//! |---------------------------|-------------------------------------------------------------|
//! | `/`                       | the dashboard (one page, embedded in the binary)            |
//! | `/api/sessions`           | the live sessions and their current episodes (JSON)         |
//! | `/api/sessions/{id}`      | one session with its latest steps; `?after=STEP` for newer  |
//! | `/metrics`                | Prometheus text format                                      |
//! | `/healthz`                | `{"status":"serving",…}`; open even with a token            |
//!
//! With `--auth-token` every path but `/healthz` needs the gRPC token, as
//! `Authorization: Bearer TOKEN` or once as `?token=TOKEN` (what a browser can send: the page keeps
//! it for its own requests and removes it from the address bar).

use std::collections::HashMap;
use std::net::SocketAddr;
use std::sync::{Arc, OnceLock};

use axum::extract::{Path, Query, Request, State};
use axum::http::{header, HeaderValue, StatusCode};
use axum::middleware::{self, Next};
use axum::response::{Html, IntoResponse, Response};
use axum::routing::get;
use axum::{Json, Router};
use serde::{Deserialize, Serialize};

use super::live::{EpisodeView, Point};
use super::metrics::Metrics;
use super::session::SessionSet;
use crate::sync::lock;

/// The band the dashboard draws around the voltages, pu.
pub const VOLTAGE_BAND_PU: [f64; 2] = [0.98, 1.02];

/// What the handlers read.
#[derive(Clone)]
pub struct HttpState {
    pub sessions: Arc<SessionSet>,
    pub metrics: Arc<Metrics>,
    pub snapshots: Arc<super::snapshot::SnapshotStore>,
    /// `Bearer TOKEN` when the server has a token.
    pub bearer: Option<String>,
}

/// The routes, with the token check in front of all but `/healthz`.
pub fn router(state: HttpState) -> Router {
    let guarded = Router::new()
        .route("/", get(dashboard))
        .route("/metrics", get(metrics))
        .route("/api/sessions", get(list_sessions))
        .route("/api/sessions/{id}", get(session_detail))
        .route_layer(middleware::from_fn_with_state(state.clone(), require_token));
    Router::new().route("/healthz", get(healthz)).merge(guarded).with_state(state)
}

/// Serves `router` on `listener` until the task is dropped or aborted.
pub async fn serve(listener: tokio::net::TcpListener, state: HttpState) {
    if let Err(e) = axum::serve(listener, router(state)).await {
        tracing::error!(error = %e, "HTTP listener failed");
    }
}

/// Warns, like the gRPC listener, when the HTTP listener is reachable beyond this machine.
pub fn warn_if_exposed(addr: SocketAddr, has_token: bool) {
    if !addr.ip().is_loopback() {
        tracing::warn!(http = %addr, auth = has_token, "HTTP dashboard listening beyond loopback: it is plain HTTP (no TLS), so the token and the data travel in clear; keep it on loopback or behind a TLS proxy on untrusted networks");
    }
}

async fn require_token(State(state): State<HttpState>, request: Request, next: Next) -> Response {
    let Some(expected) = &state.bearer else { return next.run(request).await };
    let from_header = request.headers().get(header::AUTHORIZATION).map(|v| v.as_bytes().to_vec());
    let from_query = Query::<HashMap<String, String>>::try_from_uri(request.uri())
        .ok()
        .and_then(|q| q.0.get("token").map(|t| format!("Bearer {t}").into_bytes()));
    let presented = from_header.or(from_query);
    match presented {
        Some(got) if super::token_matches(expected.as_bytes(), &got) => next.run(request).await,
        other => {
            let message = if other.is_some() {
                "wrong bearer token"
            } else {
                "this server requires 'Authorization: Bearer <token>' (or ?token=<token> in a browser)"
            };
            tracing::debug!(path = %request.uri().path(), "HTTP request refused: {message}");
            let mut r = (StatusCode::UNAUTHORIZED, format!("{message}\n")).into_response();
            r.headers_mut().insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
            r
        }
    }
}

async fn healthz(State(state): State<HttpState>) -> Json<serde_json::Value> {
    Json(serde_json::json!({ "status": "serving", "sessions": state.sessions.len(), "version": env!("CARGO_PKG_VERSION") }))
}

async fn metrics(State(state): State<HttpState>) -> impl IntoResponse {
    ([(header::CONTENT_TYPE, "text/plain; version=0.0.4; charset=utf-8")], state.metrics.render(&state.sessions, &state.snapshots))
}

/// The page, with its style and script inlined (so a `?token=` load needs no further requests
/// for assets).
async fn dashboard() -> Html<&'static str> {
    static PAGE: OnceLock<String> = OnceLock::new();
    Html(PAGE.get_or_init(|| {
        include_str!("dashboard/index.html")
            .replace("/*DASHBOARD_CSS*/", include_str!("dashboard/dashboard.css"))
            .replace("/*DASHBOARD_JS*/", include_str!("dashboard/dashboard.js"))
    }))
}

#[derive(Serialize)]
struct SessionSummary {
    id: String,
    case: String,
    #[serde(flatten)]
    episode: EpisodeView,
}

#[derive(Serialize)]
struct SessionList {
    sessions: Vec<SessionSummary>,
    max_sessions: usize,
}

async fn list_sessions(State(state): State<HttpState>) -> Json<SessionList> {
    let mut sessions: Vec<SessionSummary> = state
        .sessions
        .list()
        .iter()
        .map(|s| SessionSummary { id: s.id.clone(), case: lock(&s.case).name.clone(), episode: s.live.view() })
        .collect();
    sessions.sort_by(|a, b| (&a.case, &a.id).cmp(&(&b.case, &b.id)));
    Json(SessionList { sessions, max_sessions: state.sessions.max_sessions() })
}

#[derive(Deserialize)]
struct DetailQuery {
    /// Only the points of steps after this one (of the same episode).
    after: Option<u32>,
}

#[derive(Serialize)]
struct SessionDetail {
    id: String,
    case: String,
    #[serde(flatten)]
    episode: EpisodeView,
    voltage_band_pu: [f64; 2],
    points: Vec<Point>,
}

async fn session_detail(State(state): State<HttpState>, Path(id): Path<String>, Query(q): Query<DetailQuery>) -> Response {
    // Looked up without touching the session: watching it must not keep it from being reaped.
    let Some(s) = state.sessions.list().into_iter().find(|s| s.id == id) else {
        return (StatusCode::NOT_FOUND, format!("session {id:?} not found (closed, reaped or never created)\n")).into_response();
    };
    let (episode, points) = s.live.points_after(q.after);
    let case = lock(&s.case).name.clone();
    Json(SessionDetail { id: s.id.clone(), case, episode, voltage_band_pu: VOLTAGE_BAND_PU, points }).into_response()
}
