//! gridsim-server's HTTP listener (`--http`): /healthz, /metrics (parsed, with counts checked
//! against the calls this test makes), the dashboard's JSON and page, and the bearer token.
//! Starts the real binary. (The page in a real browser: client-py/tests/test_dashboard.py.)

use crate::server_support;

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::Duration;

use server_support::*;
use tonic::Code;

/// Status, headers (lower-cased names) and body of `GET path` (HTTP/1.1, one connection per call).
fn get(addr: &str, path: &str, authorization: Option<&str>) -> (u16, String, String) {
    let mut s = TcpStream::connect(addr).expect("connect to the HTTP listener");
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    let auth = authorization.map(|a| format!("Authorization: {a}\r\n")).unwrap_or_default();
    write!(s, "GET {path} HTTP/1.1\r\nHost: {addr}\r\n{auth}Connection: close\r\n\r\n").unwrap();
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).unwrap();
    let raw = String::from_utf8(raw).expect("utf-8 response");
    let (head, body) = raw.split_once("\r\n\r\n").expect("a header block");
    let status = head.split(' ').nth(1).unwrap().parse().unwrap();
    let head = head.to_ascii_lowercase();
    let body = if head.contains("transfer-encoding: chunked") { dechunk(body) } else { body.to_string() };
    (status, head, body)
}

fn dechunk(mut s: &str) -> String {
    let mut out = String::new();
    loop {
        let (size, rest) = s.split_once("\r\n").unwrap();
        let n = usize::from_str_radix(size.trim(), 16).unwrap();
        if n == 0 {
            return out;
        }
        out.push_str(&rest[..n]);
        s = &rest[n + 2..];
    }
}

/// The value of the sample `name{labels}` (labels as the text format writes them, sorted), if any.
fn sample(text: &str, series: &str) -> Option<f64> {
    text.lines().filter(|l| !l.starts_with('#')).find_map(|l| l.strip_prefix(series)?.strip_prefix(' ')?.trim().parse().ok())
}

fn json(body: &str) -> serde_json::Value {
    serde_json::from_str(body).unwrap_or_else(|e| panic!("{e}: {body}"))
}

#[tokio::test]
async fn metrics_count_the_calls_made() {
    let server = TestServer::start(&["--http", "127.0.0.1:0"]);
    let http = server.http_addr.clone().expect("the 'gridsim-server http on' line");
    let mut c = server.client().await;

    let (st, head, body) = get(&http, "/healthz", None);
    assert_eq!(st, 200, "{body}");
    assert!(head.contains("application/json"), "{head}");
    assert_eq!(json(&body)["status"], "serving");

    // Two sessions: 7 steps on one (then closed), 3 on the other, and one refused step.
    let (a, aref) = reset_ieee9(&mut c, 1).await;
    for _ in 0..7 {
        c.step(pb::StepRequest { session_id: a.clone(), action: aref.clone() }).await.unwrap();
    }
    let (b, _) = reset_ieee9(&mut c, 2).await;
    for _ in 0..3 {
        c.step(pb::StepRequest { session_id: b.clone(), action: vec![1.05, 1.02] }).await.unwrap();
    }
    c.step(pb::StepRequest { session_id: "no-such-session".into(), action: aref.clone() }).await.unwrap_err();
    c.close_session(pb::CloseSessionRequest { session_id: a.clone() }).await.unwrap();
    // A StepBatch of two items on session b (one good, one unknown session): one more step.
    let batch = c
        .step_batch(pb::StepBatchRequest {
            steps: vec![
                pb::StepRequest { session_id: b.clone(), action: vec![1.05, 1.02] },
                pb::StepRequest { session_id: "no-such-session".into(), action: vec![1.05, 1.02] },
            ],
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(batch.results.iter().map(|r| r.code).collect::<Vec<_>>(), vec![0, Code::NotFound as i32]);
    // The dashboard's last point is the batch's step.
    let last = batch.results[0].response.clone();
    let snap = c.snapshot(pb::SnapshotRequest { session_id: b.clone() }).await.unwrap().into_inner();

    let (st, head, text) = get(&http, "/metrics", None);
    assert_eq!(st, 200, "{text}");
    assert!(head.contains("content-type: text/plain; version=0.0.4"), "{head}");
    let m = |series: &str| sample(&text, series).unwrap_or_else(|| panic!("no sample {series} in\n{text}"));
    assert_eq!(m("gridsim_steps_total{case=\"ieee9\"}"), 11.0);
    assert_eq!(m("gridsim_snapshots"), 1.0);
    assert_eq!(m("gridsim_snapshot_memory_bytes"), snap.memory_bytes as f64);
    assert_eq!(m("gridsim_resets_total{case=\"ieee9\"}"), 2.0);
    assert_eq!(m("gridsim_sessions_created_total"), 2.0);
    assert_eq!(m("gridsim_sessions_closed_total"), 1.0);
    assert_eq!(m("gridsim_sessions_reaped_total"), 0.0);
    assert_eq!(m("gridsim_sessions_open"), 1.0);
    assert_eq!(m("gridsim_step_duration_seconds_count{case=\"ieee9\"}"), 11.0);
    assert_eq!(m("gridsim_reset_duration_seconds_count{case=\"ieee9\"}"), 2.0);
    // Every Step call is timed, the refused one too; it is also the only error.
    assert_eq!(m("gridsim_rpc_duration_seconds_count{method=\"Step\"}"), 11.0);
    assert_eq!(m("gridsim_rpc_duration_seconds_count{method=\"Reset\"}"), 2.0);
    assert_eq!(m("gridsim_rpc_errors_total{code=\"NotFound\",method=\"Step\"}"), 1.0);
    assert_eq!(text.lines().filter(|l| l.starts_with("gridsim_rpc_errors_total{")).count(), 1, "{text}");
    // 11 agent steps of 1 s each (10 Steps and the batch's good item).
    assert!((m("gridsim_simulated_seconds_total{case=\"ieee9\"}") - 11.0).abs() < 1e-6);
    let wall = m("gridsim_simulation_wall_seconds_total{case=\"ieee9\"}");
    assert!(
        wall > 0.0
            && wall
                <= m("gridsim_step_duration_seconds_sum{case=\"ieee9\"}") + m("gridsim_reset_duration_seconds_sum{case=\"ieee9\"}") + 1e-9
    );
    assert!(m("process_resident_memory_bytes") > 1e6);

    // The dashboard's JSON: the open session, its last step and its points.
    let (st, _, body) = get(&http, "/api/sessions", None);
    assert_eq!(st, 200, "{body}");
    let list = json(&body);
    let sessions = list["sessions"].as_array().unwrap();
    assert_eq!(sessions.len(), 1, "{body}");
    let s = &sessions[0];
    let last = last.unwrap();
    assert_eq!(
        (s["id"].as_str().unwrap(), s["case"].as_str().unwrap(), s["step"].as_u64().unwrap(), s["episode"].as_u64().unwrap()),
        (b.as_str(), "ieee9", 4, 1)
    );
    let rc = last.info.as_ref().unwrap().reward_components.unwrap();
    assert_eq!(s["last_reward"]["voltage"].as_f64().unwrap(), rc.voltage);
    assert_eq!(s["voltage_labels"], serde_json::json!(["vm_bus5", "vm_bus6", "vm_bus8"]));

    let (st, _, body) = get(&http, &format!("/api/sessions/{b}"), None);
    assert_eq!(st, 200, "{body}");
    let d = json(&body);
    let points = d["points"].as_array().unwrap();
    assert_eq!(points.iter().map(|p| p["step"].as_u64().unwrap()).collect::<Vec<_>>(), [0, 1, 2, 3, 4]);
    // serde_json's default float parsing may round the last bit: compare to 1e-12.
    let shown: Vec<f64> = points[4]["vm_pu"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    let sent = last.observation.unwrap().values;
    assert_eq!(shown.len(), sent.len());
    assert!(shown.iter().zip(&sent).all(|(a, b)| (a - b).abs() < 1e-12), "{shown:?} vs {sent:?}");
    assert_eq!(points[4]["vref_pu"], serde_json::json!([1.05, 1.02]));
    assert_eq!(d["voltage_band_pu"], serde_json::json!([0.98, 1.02]));
    assert!((d["return_so_far"].as_f64().unwrap() - points.iter().map(|p| p["reward"].as_f64().unwrap()).sum::<f64>()).abs() < 1e-12);
    let (_, _, body) = get(&http, &format!("/api/sessions/{b}?after=2"), None);
    assert_eq!(json(&body)["points"].as_array().unwrap().len(), 2);
    let (st, _, _) = get(&http, &format!("/api/sessions/{a}"), None);
    assert_eq!(st, 404);

    let (st, head, page) = get(&http, "/", None);
    assert_eq!(st, 200);
    assert!(head.contains("text/html"), "{head}");
    assert!(
        page.contains("<title>gridsim dashboard</title>") && page.contains("id=\"voltage-chart\"") && page.contains("function drawChart"),
        "{page}"
    );
    assert!(!page.contains("/*DASHBOARD_JS*/"));
}

#[tokio::test]
async fn the_token_guards_all_but_healthz_and_idle_sessions_are_counted_reaped() {
    let server = TestServer::start(&["--http", "127.0.0.1:0", "--auth-token", "s3cret", "--session-idle-timeout", "0.3"]);
    let http = server.http_addr.clone().unwrap();
    assert_eq!(get(&http, "/healthz", None).0, 200);
    for path in ["/", "/metrics", "/api/sessions", "/api/sessions/x"] {
        let (st, head, body) = get(&http, path, None);
        assert_eq!(st, 401, "{path}: {body}");
        assert!(head.contains("www-authenticate: bearer"), "{head}");
        assert!(body.contains("Authorization: Bearer"), "{body}");
        let (st, _, body) = get(&http, path, Some("Bearer nope"));
        assert_eq!(st, 401, "{path}");
        assert!(body.contains("wrong bearer token"), "{body}");
        assert_eq!(get(&http, &format!("{path}?token=nope"), None).0, 401, "{path}");
    }
    assert_eq!(get(&http, "/metrics", Some("Bearer s3cret")).0, 200);
    assert_eq!(get(&http, "/?token=s3cret", None).0, 200);
    assert_eq!(get(&http, "/api/sessions?token=s3cret", None).0, 200);

    // An unauthenticated gRPC call is counted as such; a session left idle is reaped.
    let channel = server.channel().await;
    let mut plain = GridSimClient::new(channel.clone());
    plain.list_cases(pb::ListCasesRequest {}).await.unwrap_err();
    let mut authed = GridSimClient::with_interceptor(channel, |mut r: tonic::Request<()>| {
        r.metadata_mut().insert("authorization", "Bearer s3cret".parse().unwrap());
        Ok(r)
    });
    authed.reset(reset_request("ieee9", 1)).await.unwrap();
    let mut reaped = 0.0;
    for _ in 0..50 {
        tokio::time::sleep(Duration::from_millis(100)).await;
        let (_, _, text) = get(&http, "/metrics", Some("Bearer s3cret"));
        reaped = sample(&text, "gridsim_sessions_reaped_total").unwrap();
        if reaped == 1.0 {
            assert_eq!(sample(&text, "gridsim_sessions_open"), Some(0.0));
            assert_eq!(sample(&text, "gridsim_rpc_errors_total{code=\"Unauthenticated\",method=\"ListCases\"}"), Some(1.0), "{text}");
            break;
        }
    }
    assert_eq!(reaped, 1.0);
}
