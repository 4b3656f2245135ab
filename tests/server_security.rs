//! gridsim-server's security promises (docs/security.md), end to end on the real binary: the
//! bearer token guards every GridSim method (a missing, wrong, truncated or padded token is
//! UNAUTHENTICATED; health stays open); case names only select among the cases the operator
//! configured, so `../` and absolute names reach no file; ids with path characters are plain
//! unknown ids; a huge request field echoed in an error is cut so the status still arrives.

use crate::server_support;

use std::path::{Path, PathBuf};

use server_support::*;
use tonic::transport::Channel;
use tonic::Code;

fn reason(s: &tonic::Status) -> String {
    s.metadata().get("gridsim-error-reason").map(|v| v.to_str().unwrap().to_string()).unwrap_or_default()
}

fn with_auth<T>(msg: T, value: &str) -> tonic::Request<T> {
    let mut r = tonic::Request::new(msg);
    r.metadata_mut().insert("authorization", value.parse().unwrap());
    r
}

#[tokio::test]
async fn every_method_needs_the_exact_token() {
    let server = TestServer::start(&["--auth-token", "s3cret-t0ken"]);
    let channel = server.channel().await;
    let mut c = GridSimClient::new(channel.clone());
    let good = "Bearer s3cret-t0ken";
    let wrong = [
        "Bearer s3cret-t0kem", // same length, last byte differs
        "Bearer S3cret-t0ken", // first byte differs
        "Bearer s3cret-t0ke",  // a prefix
        "Bearer s3cret-t0ken0",
        "Bearer s3cret-t0ken ",
        "bearer s3cret-t0ken",
        "s3cret-t0ken",
        "Basic czNjcmV0LXQwa2Vu",
        "Bearer ",
        "",
    ];
    for value in wrong {
        let s = c.list_cases(with_auth(pb::ListCasesRequest {}, value)).await.unwrap_err();
        assert_eq!(s.code(), Code::Unauthenticated, "{value:?}: {}", s.message());
        assert!(!s.message().contains("s3cret"), "the message must not echo the token: {}", s.message());
    }
    // Every method is guarded, not just ListCases.
    let s = c.reset(reset_request("ieee9", 1)).await.unwrap_err();
    assert_eq!(s.code(), Code::Unauthenticated);
    let r = c.reset(with_auth(reset_request("ieee9", 1), good)).await.unwrap().into_inner();
    let id = r.session_id;
    let aref: Vec<f64> = r.action_bounds.iter().map(|b| b.initial_vref).collect();
    let bad = "Bearer s3cret-t0kem";
    let codes = [
        c.step(with_auth(pb::StepRequest { session_id: id.clone(), action: aref.clone() }, bad)).await.unwrap_err().code(),
        c.observe(with_auth(pb::ObserveRequest { session_id: id.clone() }, bad)).await.unwrap_err().code(),
        c.step_batch(with_auth(
            pb::StepBatchRequest { steps: vec![pb::StepRequest { session_id: id.clone(), action: aref.clone() }] },
            bad,
        ))
        .await
        .unwrap_err()
        .code(),
        c.snapshot(with_auth(pb::SnapshotRequest { session_id: id.clone() }, bad)).await.unwrap_err().code(),
        c.delete_snapshot(with_auth(pb::DeleteSnapshotRequest { snapshot_id: "x".into() }, bad)).await.unwrap_err().code(),
        c.close_session(with_auth(pb::CloseSessionRequest { session_id: id.clone() }, bad)).await.unwrap_err().code(),
    ];
    assert!(codes.iter().all(|&k| k == Code::Unauthenticated), "{codes:?}");
    // None of the refused calls touched the session: it is still at step 0.
    let o = c.observe(with_auth(pb::ObserveRequest { session_id: id.clone() }, good)).await.unwrap().into_inner();
    assert_eq!(o.step, 0);
    c.step(with_auth(pb::StepRequest { session_id: id, action: aref }, good)).await.unwrap();
    // Health stays open (for orchestrators' probes).
    use tonic_health::pb::health_client::HealthClient;
    let h = HealthClient::new(channel)
        .check(tonic_health::pb::HealthCheckRequest { service: "gridsim.v1.GridSim".into() })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(h.status, tonic_health::pb::health_check_response::ServingStatus::Serving as i32);
}

/// A fresh folder under the system's temporary folder.
fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gridsim-security-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn copy_ieee9(to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/ieee9");
    for f in ["ieee9.raw", "ieee9.dyr", "scenario.toml"] {
        std::fs::copy(src.join(f), to.join(f)).unwrap();
    }
}

async fn reset_case(c: &mut GridSimClient<Channel>, case: &str) -> Result<pb::ResetResponse, tonic::Status> {
    c.reset(reset_request(case, 1)).await.map(|r| r.into_inner())
}

#[tokio::test]
async fn case_names_cannot_reach_files_outside_the_case_folders() {
    // cases/mycase is served; outside/secret is a valid case folder beside it that the operator
    // did not give the server.
    let root = temp_dir("paths");
    copy_ieee9(&root.join("cases/mycase"));
    copy_ieee9(&root.join("outside/secret"));
    let cases = root.join("cases");
    let server = TestServer::start(&["--case-dir", cases.to_str().unwrap()]);
    let mut c = server.client().await;
    reset_case(&mut c, "mycase").await.expect("the configured case is served");

    let secret = root.join("outside/secret");
    let names = [
        "../outside/secret".to_string(),
        "../../outside/secret".to_string(),
        "mycase/../../outside/secret".to_string(),
        "..".to_string(),
        ".".to_string(),
        "../secret".to_string(),
        "secret".to_string(),
        secret.to_str().unwrap().to_string(),
        format!("{}/", secret.display()),
        "%2e%2e/outside/secret".to_string(),
        "..\\outside\\secret".to_string(),
        "/etc/passwd".to_string(),
        "../../../../../../etc/passwd".to_string(),
        "mycase/ieee9.raw".to_string(),
        "mycase\0".to_string(),
    ];
    for name in &names {
        let s = reset_case(&mut c, name).await.expect_err(name);
        assert_eq!((s.code(), reason(&s).as_str()), (Code::NotFound, "UNKNOWN_CASE"), "{name:?}: {}", s.message());
        // The message lists the served names, never a path of the machine.
        assert!(!s.message().contains(root.to_str().unwrap()) || name.contains(root.to_str().unwrap()), "{name:?}: {}", s.message());
        assert!(!s.message().contains("root:"), "{}", s.message());
    }
    // ListCases names only what was configured.
    let listed: Vec<String> = c.list_cases(pb::ListCasesRequest {}).await.unwrap().into_inner().cases.into_iter().map(|k| k.name).collect();
    assert_eq!(listed, ["ieee9", "mycase"]);

    // Session and snapshot ids are keys, not paths.
    for id in ["../mycase", "/etc/passwd", "..", "mycase"] {
        let s = c.observe(pb::ObserveRequest { session_id: id.into() }).await.unwrap_err();
        assert_eq!(s.code(), Code::NotFound, "{id}");
        let s = c.reset(pb::ResetRequest { snapshot_id: id.into(), ..Default::default() }).await.unwrap_err();
        assert_eq!((s.code(), reason(&s).as_str()), (Code::NotFound, "UNKNOWN_SNAPSHOT"), "{id}");
        let s = c.delete_snapshot(pb::DeleteSnapshotRequest { snapshot_id: id.into() }).await.unwrap_err();
        assert_eq!(s.code(), Code::NotFound, "{id}");
    }
    // A preset name is looked up among the case's presets only.
    let s = c
        .reset(pb::ResetRequest { case: "mycase".into(), preset: "../../outside/secret/scenario".into(), ..Default::default() })
        .await
        .unwrap_err();
    assert_eq!(s.code(), Code::InvalidArgument, "{}", s.message());
    let _ = std::fs::remove_dir_all(&root);
}

/// An unknown case name of 1 MB (under the 4 MiB message limit) comes back in a status message
/// cut to 2 KiB: the status still reaches the client (an HTTP/2 header of 1 MB would not).
#[tokio::test]
async fn huge_fields_echoed_in_errors_are_cut() {
    let server = TestServer::start(&[]);
    let mut c = server.client().await;
    let s = reset_case(&mut c, &"../".repeat(350_000)).await.unwrap_err();
    assert_eq!((s.code(), reason(&s).as_str()), (Code::NotFound, "UNKNOWN_CASE"), "{}", &s.message()[..s.message().len().min(200)]);
    assert!(s.message().len() <= 2048, "{} bytes", s.message().len());
    let s = c.observe(pb::ObserveRequest { session_id: "é".repeat(500_000) }).await.unwrap_err();
    assert_eq!(s.code(), Code::NotFound);
    assert!(s.message().len() <= 2048);
    // The server is fine.
    reset_ieee9(&mut c, 1).await;
}
