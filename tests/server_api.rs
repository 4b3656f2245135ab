//! gridsim-server end to end: the whole API on the embedded IEEE 9-bus case, every status code,
//! health, reflection, the bearer token and graceful shutdown. Starts the real binary.

use crate::server_support;

use server_support::*;
use tonic::Code;

fn code<T: std::fmt::Debug>(r: Result<T, tonic::Status>) -> (Code, String) {
    let s = r.expect_err("expected an error status");
    (s.code(), s.message().to_string())
}

/// The code and the `gridsim-error-reason` metadata of an error status.
fn code_reason<T: std::fmt::Debug>(r: Result<T, tonic::Status>) -> (Code, String) {
    let s = r.expect_err("expected an error status");
    let reason = s.metadata().get("gridsim-error-reason").map(|v| v.to_str().unwrap().to_string()).unwrap_or_default();
    (s.code(), reason)
}

#[tokio::test]
async fn whole_api_on_ieee9() {
    let server = TestServer::start(&[]);
    let mut c = server.client().await;

    let cases = c.list_cases(pb::ListCasesRequest {}).await.unwrap().into_inner().cases;
    let ieee9 = cases.iter().find(|k| k.name == "ieee9").expect("ieee9 listed");
    assert!(ieee9.available, "{}", ieee9.unavailable_reason);
    assert_eq!((ieee9.n_buses, ieee9.n_generators, ieee9.n_actions, ieee9.observation_size), (9, 3, 2, 3));
    assert_eq!(ieee9.observation_labels, ["vm_bus5", "vm_bus6", "vm_bus8"]);
    assert_eq!(ieee9.action_bounds.iter().map(|b| b.bus).collect::<Vec<_>>(), [2, 3]);
    for b in &ieee9.action_bounds {
        assert_eq!((b.vref_min, b.vref_max), (Some(0.9), Some(1.3)));
        assert!(b.initial_vref > 1.0 && b.initial_vref < 1.2, "{b:?}");
    }
    let sc = ieee9.default_scenario.as_ref().unwrap();
    assert_eq!((sc.agent_step_s, sc.warmup_s, sc.max_steps), (Some(1.0), Some(5.0), Some(50)));
    assert!(ieee9.presets.contains(&"case4".to_string()));

    // Case names match case-insensitively.
    let r = c.reset(reset_request("IEEE9", 11)).await.unwrap().into_inner();
    let id = r.session_id.clone();
    let obs = r.observation.unwrap();
    assert_eq!(obs.values.len(), 3);
    assert!((obs.time_s - 5.0).abs() < 1e-9 && obs.step == 0);
    assert_eq!(r.disturbances.len(), 1);
    let d = &r.disturbances[0];
    assert!([5, 6, 8].contains(&d.bus) && d.delta_q_mvar >= 35.0 && d.delta_q_mvar <= 65.0 && d.time_s == 5.0, "{d:?}");
    // The disturbance at the end of the warm-up is already in the first observation.
    let k = [5, 6, 8].iter().position(|&b| b == d.bus).unwrap();
    assert!(obs.values[k] < 0.99, "{:?}", obs.values);
    let aref: Vec<f64> = r.action_bounds.iter().map(|b| b.initial_vref).collect();

    let mut last = None;
    for step in 1..=50u32 {
        let s = c.step(pb::StepRequest { session_id: id.clone(), action: aref.clone() }).await.unwrap().into_inner();
        let info = s.info.clone().unwrap();
        assert_eq!((info.step, s.observation.as_ref().unwrap().step), (step, step));
        assert!((info.time_s - (5.0 + step as f64)).abs() < 1e-6);
        assert_eq!(info.integration_steps, 120);
        assert!(!s.terminated);
        assert_eq!(s.truncated, step == 50);
        let rc = info.reward_components.unwrap();
        assert!((rc.voltage + rc.action + rc.window_voltage + rc.window_rate + rc.divergence - s.reward).abs() < 1e-12);
        assert!(rc.voltage < 0.0 && rc.action == 0.0);
        assert!(!info.action_clipped);
        last = Some(s);
    }
    assert!(last.unwrap().truncated);
    let (cd, msg) = code(c.step(pb::StepRequest { session_id: id.clone(), action: aref.clone() }).await);
    assert_eq!(cd, Code::FailedPrecondition, "{msg}");
    assert!(msg.contains("truncated"), "{msg}");

    let o = c.observe(pb::ObserveRequest { session_id: id.clone() }).await.unwrap().into_inner();
    assert_eq!(o.bus_voltages.len(), 9);
    assert_eq!(o.machines.len(), 3);
    assert!(o.done && !o.terminated && o.step == 50 && (o.time_s - 55.0).abs() < 1e-6);
    assert_eq!(o.case, "ieee9");
    let m2 = o.machines.iter().find(|m| m.bus == 2).unwrap();
    assert!(m2.p_mw > 100.0 && (m2.vref_pu - aref[0]).abs() < 1e-12, "{m2:?}");

    // Reset the same session by id (case omitted: the session's), with the case 4 preset.
    let r2 = c.reset(pb::ResetRequest { session_id: id.clone(), preset: "case4".into(), ..Default::default() }).await.unwrap().into_inner();
    assert_eq!(r2.session_id, id);
    let q: Vec<(f64, f64)> = r2.disturbances.iter().map(|d| (d.time_s, d.delta_q_mvar)).collect();
    assert_eq!(q, [(5.0, 50.0), (20.0, 30.0), (35.0, 20.0)]);
    let s = c.step(pb::StepRequest { session_id: id.clone(), action: vec![2.0, 0.1] }).await.unwrap().into_inner();
    let info = s.info.unwrap();
    assert!(info.action_clipped && info.applied_action == [1.3, 0.9]);
    assert!(info.reward_components.unwrap().action < 0.0);

    c.close_session(pb::CloseSessionRequest { session_id: id.clone() }).await.unwrap();
    let (cd, _) = code(c.observe(pb::ObserveRequest { session_id: id.clone() }).await);
    assert_eq!(cd, Code::NotFound);
}

#[tokio::test]
async fn overrides_history_window_and_rewards() {
    let server = TestServer::start(&[]);
    let mut c = server.client().await;
    let req = pb::ResetRequest {
        case: "ieee9".into(),
        seed: 3,
        scenario: Some(pb::Scenario {
            max_steps: Some(6),
            monitored_buses: vec![4, 5, 6, 7, 8, 9],
            observation_history_s: Some(3.0),
            disturbance: Some(pb::Disturbance {
                kind: Some(pb::disturbance::Kind::RandomLoadStep(pb::RandomLoadStep {
                    buses: vec![pb::LoadStepRange { bus: 8, min_mvar: 40.0, max_mvar: 40.0 }],
                    bus: None,
                    time_s: Some(7.0),
                })),
            }),
            ..Default::default()
        }),
        reward: Some(pb::RewardConfig {
            kind: pb::RewardKind::Eq14 as i32,
            c3: Some(0.5),
            c4: Some(0.25),
            window_s: Some(2.0),
            ..Default::default()
        }),
        ..Default::default()
    };
    let r = c.reset(req).await.unwrap().into_inner();
    assert_eq!(r.observation.as_ref().unwrap().values.len(), 18);
    assert_eq!(r.observation_labels[6], "vm_bus4_lag1");
    let rw = r.reward.unwrap();
    assert_eq!((rw.kind, rw.c3, rw.c4, rw.c1), (pb::RewardKind::Eq14 as i32, Some(0.5), Some(0.25), Some(1.0)));
    assert_eq!(r.disturbances.len(), 1);
    assert_eq!((r.disturbances[0].bus, r.disturbances[0].time_s), (8, 7.0));
    // Undisturbed warm-up: the history is flat.
    let v = r.observation.unwrap().values;
    assert!((v[0] - v[6]).abs() < 1e-6 && (v[6] - v[12]).abs() < 1e-6);
    let aref: Vec<f64> = r.action_bounds.iter().map(|b| b.initial_vref).collect();
    let mut rates = Vec::new();
    for _ in 0..6 {
        let s = c.step(pb::StepRequest { session_id: r.session_id.clone(), action: aref.clone() }).await.unwrap().into_inner();
        let rc = s.info.unwrap().reward_components.unwrap();
        assert!(rc.window_voltage < 0.0);
        rates.push(rc.window_rate);
        let o = s.observation.unwrap().values;
        // The lag-1 block of this observation is the previous current block.
        assert_eq!(o.len(), 18);
    }
    // Flat before the step at 7 s, a rate term once it is inside the window.
    assert!(rates[0].abs() < 1e-6, "{rates:?}");
    assert!(rates[2] < -1e-3, "{rates:?}");
}

#[tokio::test]
async fn same_seed_same_trajectory() {
    let server = TestServer::start(&[]);
    let mut c = server.client().await;
    let run = |seed: u64| {
        let mut c = c.clone();
        async move {
            let (id, aref) = reset_ieee9(&mut c, seed).await;
            let mut out = Vec::new();
            for k in 0..10 {
                let a: Vec<f64> = aref.iter().map(|a| a + 0.005 * k as f64).collect();
                let s = c.step(pb::StepRequest { session_id: id.clone(), action: a }).await.unwrap().into_inner();
                out.extend(s.observation.unwrap().values);
                out.push(s.reward);
            }
            c.close_session(pb::CloseSessionRequest { session_id: id }).await.unwrap();
            out
        }
    };
    let a = run(42).await;
    let b = run(42).await;
    let other = run(43).await;
    assert_eq!(a, b);
    assert_ne!(a, other);
    let _ = c.list_cases(pb::ListCasesRequest {}).await.unwrap();
}

#[tokio::test]
async fn every_error_code() {
    let server = TestServer::start(&["--max-sessions", "2"]);
    let mut c = server.client().await;
    let (id, aref) = reset_ieee9(&mut c, 1).await;
    let step = |action: Vec<f64>| pb::StepRequest { session_id: id.clone(), action };

    // INVALID_ARGUMENT: NaN, Inf, wrong length, bad overrides.
    for bad in [vec![f64::NAN, 1.0], vec![1.0, f64::INFINITY], vec![1.0], vec![1.0, 1.0, 1.0]] {
        let (cd, msg) = code(c.step(step(bad.clone())).await);
        assert_eq!(cd, Code::InvalidArgument, "{bad:?}: {msg}");
        assert!(msg.contains("action"), "{msg}");
    }
    let overrides = [
        pb::Scenario { agent_step_s: Some(-1.0), ..Default::default() },
        pb::Scenario { monitored_buses: vec![99], ..Default::default() },
        pb::Scenario { controlled_generators: vec![pb::ControlledGenerator { bus: 5, ..Default::default() }], ..Default::default() },
        pb::Scenario { load_model: Some("x,y".into()), ..Default::default() },
        pb::Scenario { max_steps: Some(0), ..Default::default() },
        pb::Scenario { disturbance: Some(pb::Disturbance { kind: None }), ..Default::default() },
        pb::Scenario {
            disturbance: Some(pb::Disturbance {
                kind: Some(pb::disturbance::Kind::RandomLoadStep(pb::RandomLoadStep {
                    buses: vec![pb::LoadStepRange { bus: 5, min_mvar: 9.0, max_mvar: 1.0 }],
                    ..Default::default()
                })),
            }),
            ..Default::default()
        },
    ];
    for o in overrides {
        let req = pb::ResetRequest { case: "ieee9".into(), scenario: Some(o.clone()), ..Default::default() };
        let (cd, msg) = code(c.reset(req).await);
        assert_eq!(cd, Code::InvalidArgument, "{o:?}: {msg}");
    }
    let req = pb::ResetRequest {
        case: "ieee9".into(),
        reward: Some(pb::RewardConfig { c1: Some(f64::NAN), ..Default::default() }),
        ..Default::default()
    };
    let (cd, msg) = code(c.reset(req).await);
    assert_eq!(cd, Code::InvalidArgument);
    assert!(msg.contains("c1"), "{msg}");
    let req = pb::ResetRequest { case: "ieee9".into(), preset: "nope".into(), ..Default::default() };
    assert_eq!(code(c.reset(req).await).0, Code::InvalidArgument);
    assert_eq!(code(c.reset(reset_request("", 0)).await).0, Code::InvalidArgument);

    // NOT_FOUND: unknown session, unknown case, told apart by the reason metadata.
    let unknown_session = (Code::NotFound, "UNKNOWN_SESSION".to_string());
    let (cd, msg) = code(c.step(pb::StepRequest { session_id: "nope".into(), action: aref.clone() }).await);
    assert_eq!(cd, Code::NotFound);
    assert!(msg.contains("nope"));
    assert_eq!(code_reason(c.step(pb::StepRequest { session_id: "nope".into(), action: aref.clone() }).await), unknown_session);
    assert_eq!(code_reason(c.observe(pb::ObserveRequest { session_id: "nope".into() }).await), unknown_session);
    assert_eq!(code_reason(c.close_session(pb::CloseSessionRequest { session_id: "nope".into() }).await), unknown_session);
    let (cd, msg) = code(c.reset(reset_request("ieee14", 0)).await);
    assert_eq!(cd, Code::NotFound);
    assert!(msg.contains("ieee9"), "the message lists the cases: {msg}");
    assert_eq!(code_reason(c.reset(reset_request("ieee14", 0)).await), (Code::NotFound, "UNKNOWN_CASE".to_string()));
    let req = pb::ResetRequest { case: "ieee9".into(), session_id: "nope".into(), ..Default::default() };
    assert_eq!(code_reason(c.reset(req).await), unknown_session);

    // RESOURCE_EXHAUSTED at the third session.
    let (id2, _) = reset_ieee9(&mut c, 2).await;
    let (cd, msg) = code(c.reset(reset_request("ieee9", 3)).await);
    assert_eq!(cd, Code::ResourceExhausted, "{msg}");
    assert_eq!(code_reason(c.reset(reset_request("ieee9", 3)).await).1, "TOO_MANY_SESSIONS");
    // Resetting an existing session is still allowed, and closing frees a slot.
    let req = pb::ResetRequest { session_id: id2.clone(), ..Default::default() };
    c.reset(req).await.unwrap();
    c.close_session(pb::CloseSessionRequest { session_id: id2 }).await.unwrap();
    let (id3, _) = reset_ieee9(&mut c, 3).await;

    // FAILED_PRECONDITION: Step after the episode ended (here: terminated by divergence).
    let collapse = pb::ResetRequest {
        session_id: id3.clone(),
        scenario: Some(pb::Scenario {
            disturbance: Some(pb::Disturbance {
                kind: Some(pb::disturbance::Kind::Schedule(pb::LoadSchedule {
                    changes: vec![pb::LoadChange { time_s: 6.5, bus: 5, delta_p_mw: 5000.0, delta_q_mvar: 5000.0 }],
                })),
            }),
            ..Default::default()
        }),
        reward: Some(pb::RewardConfig { divergence_penalty: Some(1e6), ..Default::default() }),
        ..Default::default()
    };
    c.reset(collapse).await.unwrap();
    let mut terminated = false;
    for _ in 0..50 {
        let s = c.step(pb::StepRequest { session_id: id3.clone(), action: aref.clone() }).await.unwrap().into_inner();
        if s.terminated {
            assert_eq!(s.reward, -1e6);
            assert!(!s.info.unwrap().termination_reason.is_empty());
            terminated = true;
            break;
        }
    }
    assert!(terminated);
    let (cd, msg) = code(c.step(pb::StepRequest { session_id: id3.clone(), action: aref.clone() }).await);
    assert_eq!(cd, Code::FailedPrecondition);
    assert!(msg.contains("terminated"), "{msg}");
    assert_eq!(code_reason(c.step(pb::StepRequest { session_id: id3.clone(), action: aref.clone() }).await).1, "EPISODE_OVER");
    let o = c.observe(pb::ObserveRequest { session_id: id3 }).await.unwrap().into_inner();
    assert!(o.terminated && o.done);
    // The other session is untouched.
    c.step(step(aref.clone())).await.unwrap();
}

#[tokio::test]
async fn health_reflection_token_and_graceful_shutdown() {
    use tonic_health::pb::health_client::HealthClient;
    use tonic_health::pb::{health_check_response::ServingStatus, HealthCheckRequest};
    use tonic_reflection::pb::v1::server_reflection_client::ServerReflectionClient;
    use tonic_reflection::pb::v1::server_reflection_request::MessageRequest;
    use tonic_reflection::pb::v1::server_reflection_response::MessageResponse;
    use tonic_reflection::pb::v1::ServerReflectionRequest;

    let mut server = TestServer::start(&["--auth-token", "s3cret", "--shutdown-grace", "60"]);
    let channel = server.channel().await;

    let mut health = HealthClient::new(channel.clone());
    for service in ["", "gridsim.v1.GridSim"] {
        let r = health.check(HealthCheckRequest { service: service.into() }).await.unwrap().into_inner();
        assert_eq!(r.status, ServingStatus::Serving as i32, "{service}");
    }

    let mut refl = ServerReflectionClient::new(channel.clone());
    let req = ServerReflectionRequest { host: String::new(), message_request: Some(MessageRequest::ListServices(String::new())) };
    let mut stream = refl.server_reflection_info(tokio_stream::iter(vec![req])).await.unwrap().into_inner();
    let resp = stream.message().await.unwrap().unwrap();
    let Some(MessageResponse::ListServicesResponse(list)) = resp.message_response else { panic!("{resp:?}") };
    let names: Vec<String> = list.service.into_iter().map(|s| s.name).collect();
    assert!(names.contains(&"gridsim.v1.GridSim".to_string()), "{names:?}");
    assert!(names.contains(&"grpc.health.v1.Health".to_string()), "{names:?}");
    let req = ServerReflectionRequest {
        host: String::new(),
        message_request: Some(MessageRequest::FileContainingSymbol("gridsim.v1.GridSim".into())),
    };
    let mut stream = refl.server_reflection_info(tokio_stream::iter(vec![req])).await.unwrap().into_inner();
    let resp = stream.message().await.unwrap().unwrap();
    assert!(matches!(resp.message_response, Some(MessageResponse::FileDescriptorResponse(f)) if !f.file_descriptor_proto.is_empty()));

    // The bearer token guards GridSim.
    let mut plain = GridSimClient::new(channel.clone());
    let (cd, _) = code(plain.list_cases(pb::ListCasesRequest {}).await);
    assert_eq!(cd, Code::Unauthenticated);
    let mut wrong = tonic::Request::new(pb::ListCasesRequest {});
    wrong.metadata_mut().insert("authorization", "Bearer nope".parse().unwrap());
    assert_eq!(code(plain.list_cases(wrong).await).0, Code::Unauthenticated);
    let mut authed = GridSimClient::with_interceptor(channel.clone(), |mut r: tonic::Request<()>| {
        r.metadata_mut().insert("authorization", "Bearer s3cret".parse().unwrap());
        Ok(r)
    });
    let cases = authed.list_cases(pb::ListCasesRequest {}).await.unwrap().into_inner().cases;
    assert!(cases.iter().any(|c| c.name == "ieee9"));

    // SIGTERM: the server stops cleanly. The wait runs off this runtime so the client's open
    // connection can process the server's GOAWAY meanwhile.
    let status = tokio::task::spawn_blocking(move || server.terminate()).await.unwrap();
    drop((health, refl, plain, authed, stream, channel));
    assert!(status.success(), "{status:?}");
}

/// TLS with rustls: a CA and a server certificate made with the openssl command (skipped where
/// it is missing).
#[tokio::test]
async fn tls() {
    use tonic::transport::{Certificate, ClientTlsConfig};
    let dir = std::env::temp_dir().join(format!("gridsim-tls-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let sh = |cmd: &str| std::process::Command::new("sh").arg("-c").arg(cmd).current_dir(&dir).output();
    let script = "openssl req -x509 -newkey rsa:2048 -nodes -keyout ca.key -out ca.pem -days 1 -subj /CN=gridsim-test-ca 2>/dev/null \
        && openssl req -newkey rsa:2048 -nodes -keyout server.key -out server.csr -subj /CN=localhost 2>/dev/null \
        && printf 'subjectAltName=DNS:localhost,IP:127.0.0.1\\nbasicConstraints=CA:FALSE\\n' > ext.cnf \
        && openssl x509 -req -in server.csr -CA ca.pem -CAkey ca.key -CAcreateserial -out server.pem -days 1 -extfile ext.cnf 2>/dev/null";
    match sh(script) {
        Ok(o) if o.status.success() => {}
        _ => {
            println!("SKIPPED: the openssl command is not available to make test certificates");
            return;
        }
    }
    let cert = dir.join("server.pem");
    let key = dir.join("server.key");
    let server = TestServer::start(&["--tls-cert", cert.to_str().unwrap(), "--tls-key", key.to_str().unwrap()]);
    let ca = std::fs::read(dir.join("ca.pem")).unwrap();
    let tls = ClientTlsConfig::new().ca_certificate(Certificate::from_pem(ca)).domain_name("localhost");
    let channel = tonic::transport::Channel::from_shared(format!("https://{}", server.addr))
        .unwrap()
        .tls_config(tls)
        .unwrap()
        .connect()
        .await
        .expect("TLS connect");
    let mut c = GridSimClient::new(channel);
    let (id, aref) = reset_ieee9(&mut c, 1).await;
    c.step(pb::StepRequest { session_id: id, action: aref }).await.unwrap();
    // Plain text is refused by a TLS server.
    let plain = tonic::transport::Channel::from_shared(server.url()).unwrap().connect().await;
    if let Ok(ch) = plain {
        assert!(GridSimClient::new(ch).list_cases(pb::ListCasesRequest {}).await.is_err());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A case folder whose RAW cannot be parsed is listed as unavailable and its Reset is
/// FAILED_PRECONDITION (not UNAVAILABLE, which clients read as "no server") with the parser's
/// message; a bad scenario file stops the server at start.
#[tokio::test]
async fn unreadable_case_folder() {
    let root = std::env::temp_dir().join(format!("gridsim-cases-{}", std::process::id()));
    let dir = root.join("Broken");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("broken.raw"), "not a raw file\n").unwrap();
    std::fs::write(dir.join("broken.dyr"), "").unwrap();
    std::fs::write(dir.join("scenario.toml"), "monitored_buses = [1]\n").unwrap();
    let server = TestServer::start(&["--case-dir", root.to_str().unwrap()]);
    let mut c = server.client().await;
    let (cd, msg) = code(c.reset(reset_request("broken", 0)).await);
    assert_eq!(cd, Code::FailedPrecondition, "{msg}");
    assert!(msg.contains("broken.raw"), "{msg}");
    assert_eq!(code_reason(c.reset(reset_request("broken", 0)).await).1, "CASE_LOAD_FAILED");
    let cases = c.list_cases(pb::ListCasesRequest {}).await.unwrap().into_inner().cases;
    let b = cases.iter().find(|k| k.name == "Broken").unwrap();
    assert!(!b.available && b.unavailable_reason.contains("broken.raw"));
    assert!(cases.iter().find(|k| k.name == "ieee9").unwrap().available);
    drop(server);

    std::fs::write(dir.join("scenario.toml"), "bogus_field = 1\n").unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_gridsim-server"))
        .args(["--listen", "127.0.0.1:0", "--case-dir", root.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("bogus_field"));
    let _ = std::fs::remove_dir_all(&root);
}

/// A case whose DYR has a typo in a model name (the new user's mistake) is the case's fault:
/// FAILED_PRECONDITION with the loader's message (the DYR's path and line, the model, the nearest
/// known name), not UNAVAILABLE; the other cases keep working.
#[tokio::test]
async fn case_with_a_dyr_typo() {
    let root = std::env::temp_dir().join(format!("gridsim-typo-{}", std::process::id()));
    let dir = root.join("Typo9");
    std::fs::create_dir_all(&dir).unwrap();
    let ieee9 = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/ieee9");
    std::fs::copy(ieee9.join("ieee9.raw"), dir.join("ieee9.raw")).unwrap();
    std::fs::copy(ieee9.join("scenario.toml"), dir.join("scenario.toml")).unwrap();
    let dyr = std::fs::read_to_string(ieee9.join("ieee9.dyr")).unwrap();
    assert!(dyr.contains("'IEEET1'"));
    std::fs::write(dir.join("ieee9.dyr"), dyr.replacen("'IEEET1'", "'IEET1'", 1)).unwrap();
    let server = TestServer::start(&["--case-dir", root.to_str().unwrap()]);
    let mut c = server.client().await;
    let (cd, msg) = code(c.reset(reset_request("Typo9", 0)).await);
    assert_eq!(cd, Code::FailedPrecondition, "{msg}");
    let path = dir.join("ieee9.dyr").display().to_string();
    assert!(msg.contains(&format!("{path}:")), "the message gives the DYR's path and line: {msg}");
    assert!(msg.contains("'IEET1'") && msg.contains("did you mean 'IEEET1'"), "{msg}");
    assert_eq!(code_reason(c.reset(reset_request("Typo9", 0)).await), (Code::FailedPrecondition, "CASE_LOAD_FAILED".to_string()));
    reset_ieee9(&mut c, 1).await;
    let _ = std::fs::remove_dir_all(&root);
}

/// The server and the CLI load a case through the same checks: every DYR that `gridsim simulate`
/// refuses is refused by the server's Reset too (FAILED_PRECONDITION naming the DYR's path and
/// line), and the case folder of a good variant next to them still serves.
#[tokio::test]
async fn server_refuses_every_dyr_the_cli_refuses() {
    let root = std::env::temp_dir().join(format!("gridsim-bad-dyrs-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let ieee9 = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/ieee9");
    let dyr = std::fs::read_to_string(ieee9.join("ieee9.dyr")).unwrap();
    let exciter_of_gen3 = "     3 'IEEET1' 1    0.0000       20.000       0.20000       5.0000      -5.0000\n     1.0000       0.31400      0.63000E-01  0.35000      0.0000       1.5000\n     0.40180E-01  2.5000       0.19028    /\n";
    assert!(dyr.contains(exciter_of_gen3));
    // (case name, DYR text, what the message must name)
    let variants: Vec<(&str, String, &str)> = vec![
        ("Typo", dyr.replacen("'IEEET1'", "'IEET1'", 1), "'IEET1'"),
        ("UnknownMachine", format!("{dyr}{}", exciter_of_gen3.replacen("     3 'IEEET1' 1", "     7 'IEEET1' 1", 1)), "bus 7"),
        ("SecondExciter", format!("{dyr}{exciter_of_gen3}"), "IEEET1"),
        ("WrongMachineId", format!("{dyr}{}", exciter_of_gen3.replacen("'IEEET1' 1", "'IEEET1' 2", 1)), "bus 3"),
        ("ShortRecord", dyr.replacen("0.40180E-01  2.5000       0.19028    /", "0.40180E-01  2.5000   /", 1), "IEEET1"),
        // Parameter values the models cannot run with (CheckParams): the message names the field.
        (
            "InvertedLimits",
            dyr.replacen(exciter_of_gen3, &exciter_of_gen3.replacen("5.0000      -5.0000", "-6.0000      -5.0000", 1), 1),
            "VRMAX = -6.0000 is below VRMIN",
        ),
        ("ZeroInertia", dyr.replacen("0.50000E-01   3.3333", "0.50000E-01   0.0000", 1), "GENROU at bus 2 id 1: H = 0.0000 must be > 0"),
    ];
    for (name, text, _) in &variants {
        let dir = root.join(name);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::copy(ieee9.join("ieee9.raw"), dir.join("ieee9.raw")).unwrap();
        std::fs::copy(ieee9.join("scenario.toml"), dir.join("scenario.toml")).unwrap();
        std::fs::write(dir.join("ieee9.dyr"), text).unwrap();
    }
    let good = root.join("Good");
    std::fs::create_dir_all(&good).unwrap();
    for f in ["ieee9.raw", "ieee9.dyr", "scenario.toml"] {
        std::fs::copy(ieee9.join(f), good.join(f)).unwrap();
    }
    let server = TestServer::start(&["--case-dir", root.to_str().unwrap()]);
    let mut c = server.client().await;
    for (name, _, names) in &variants {
        let dir = root.join(name);
        let dyr_path = dir.join("ieee9.dyr");
        let cli = std::process::Command::new(env!("CARGO_BIN_EXE_gridsim"))
            .args(["simulate", "--raw"])
            .arg(dir.join("ieee9.raw"))
            .arg("--dyr")
            .arg(&dyr_path)
            .args(["--t-end", "0.1"])
            .output()
            .unwrap();
        let cli_err = String::from_utf8_lossy(&cli.stderr).to_string();
        assert!(!cli.status.success(), "{name}: the CLI accepted it");
        assert!(cli_err.contains(names), "{name}: CLI: {cli_err}");
        let (cd, msg) = code(c.reset(reset_request(name, 0)).await);
        assert_eq!(cd, Code::FailedPrecondition, "{name}: {msg}");
        let path = dyr_path.display().to_string();
        assert!(msg.contains(&format!("{path}:")), "{name}: the message gives the DYR's path and line: {msg}");
        assert!(msg.contains(names), "{name}: {msg}");
    }
    reset_ieee9(&mut c, 1).await;
    let good = c.reset(reset_request("Good", 0)).await;
    assert!(good.is_ok(), "{good:?}");
    let _ = std::fs::remove_dir_all(&root);
}

/// A log written to a file (not a terminal) has no ANSI colour codes.
#[test]
fn log_to_a_file_is_plain_text() {
    use std::io::{BufRead, BufReader};
    let log = std::env::temp_dir().join(format!("gridsim-log-{}.txt", std::process::id()));
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_gridsim-server"))
        .args(["--listen", "127.0.0.1:0"])
        .env("RUST_LOG", "info")
        .env_remove("NO_COLOR")
        .stdout(std::process::Stdio::piped())
        .stderr(std::fs::File::create(&log).unwrap())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    assert!(lines.next().unwrap().unwrap().starts_with("gridsim-server listening on "));
    std::process::Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap();
    assert!(child.wait().unwrap().success());
    let text = std::fs::read_to_string(&log).unwrap();
    let _ = std::fs::remove_file(&log);
    assert!(text.contains("INFO") && text.contains("SIGTERM"), "the log has the shutdown:\n{text}");
    assert!(!text.contains('\u{1b}'), "ANSI escape codes in a log file:\n{text:?}");
}

/// Starts gridsim-server with `args` and its log (stderr) in `log`: the server once it listens,
/// or its exit status and log when it stops first.
fn start_logged(args: &[&str], log: &std::path::Path) -> Result<TestServer, (std::process::ExitStatus, String)> {
    use std::io::{BufRead, BufReader};
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_gridsim-server"))
        .args(["--listen", "127.0.0.1:0"])
        .args(args)
        .env("RUST_LOG", "info")
        .stdout(std::process::Stdio::piped())
        .stderr(std::fs::File::create(log).unwrap())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    match lines.next() {
        Some(Ok(line)) if line.starts_with("gridsim-server listening on ") => {
            std::thread::spawn(move || for _ in lines {});
            let addr = line.trim_start_matches("gridsim-server listening on ").trim().to_string();
            Ok(TestServer { child, addr, http_addr: None })
        }
        _ => Err((child.wait().unwrap(), std::fs::read_to_string(log).unwrap())),
    }
}

/// --case-dir: a folder of case folders or a case folder itself; a case folder without
/// scenario.toml is served with the default scenario; a subfolder without a RAW file is reported;
/// a --case-dir that cannot be served stops the server at start, naming the folder and what is
/// missing.
#[tokio::test]
async fn case_dirs_are_served_or_refused_at_start() {
    let root = std::env::temp_dir().join(format!("gridsim-casedirs-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let ieee9 = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/ieee9");
    let parent = root.join("cases");
    let plain = parent.join("Plain9");
    std::fs::create_dir_all(&plain).unwrap();
    for f in ["ieee9.raw", "ieee9.dyr"] {
        std::fs::copy(ieee9.join(f), plain.join(f)).unwrap();
    }
    std::fs::create_dir_all(parent.join("notes")).unwrap();
    std::fs::write(parent.join("notes/README.md"), "not a case\n").unwrap();
    let log = root.join("server.log");

    let server = start_logged(&["--case-dir", parent.to_str().unwrap()], &log).unwrap_or_else(|(st, log)| panic!("{st}: {log}"));
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(
        text.lines().any(|l| l.contains("WARN") && l.contains("notes") && l.contains("no RAW file")),
        "the folder without a RAW is reported:\n{text}"
    );
    let mut c = server.client().await;
    let cases = c.list_cases(pb::ListCasesRequest {}).await.unwrap().into_inner().cases;
    let k = cases.iter().find(|k| k.name == "Plain9").expect("Plain9 served");
    assert!(k.available, "{}", k.unavailable_reason);
    // The default scenario: the load buses monitored, every generator with an exciter controlled.
    assert_eq!(k.observation_labels, ["vm_bus5", "vm_bus6", "vm_bus8"]);
    assert_eq!(
        k.action_bounds.iter().map(|b| (b.bus, b.vref_min, b.vref_max)).collect::<Vec<_>>(),
        [1, 2, 3].map(|b| (b, Some(0.9), Some(1.3)))
    );
    assert!(!cases.iter().any(|k| k.name == "notes"));
    let r = c.reset(reset_request("Plain9", 1)).await.unwrap().into_inner();
    assert!(r.disturbances.is_empty());
    let aref: Vec<f64> = r.action_bounds.iter().map(|b| b.initial_vref).collect();
    let s = c.step(pb::StepRequest { session_id: r.session_id, action: aref }).await.unwrap().into_inner();
    // Undisturbed at the initial Vrefs: the equilibrium holds.
    for (v, v0) in s.observation.unwrap().values.iter().zip(&r.observation.unwrap().values) {
        assert!((v - v0).abs() < 1e-3, "{v} vs {v0}");
    }
    drop(server);

    // The case folder itself.
    let server = start_logged(&["--case-dir", plain.to_str().unwrap()], &log).unwrap_or_else(|(st, log)| panic!("{st}: {log}"));
    let cases = server.client().await.list_cases(pb::ListCasesRequest {}).await.unwrap().into_inner().cases;
    assert!(cases.iter().any(|k| k.name == "Plain9" && k.available), "{cases:?}");
    drop(server);

    // Refused at start: a case folder with a RAW file and no DYR file, a folder without a case,
    // a folder that does not exist.
    let no_dyr = root.join("bad/NoDyr");
    std::fs::create_dir_all(&no_dyr).unwrap();
    std::fs::copy(ieee9.join("ieee9.raw"), no_dyr.join("ieee9.raw")).unwrap();
    let empty = root.join("empty");
    std::fs::create_dir_all(empty.join("docs")).unwrap();
    let missing = root.join("missing");
    for (dir, what) in
        [(root.join("bad"), "no DYR file"), (no_dyr.clone(), "no DYR file"), (empty.clone(), "no case in it"), (missing.clone(), "")]
    {
        let Err((status, text)) = start_logged(&["--case-dir", dir.to_str().unwrap()], &log) else {
            panic!("--case-dir {} was served", dir.display());
        };
        assert!(!status.success());
        let named = if dir == root.join("bad") { no_dyr.clone() } else { dir.clone() };
        assert!(text.contains(&named.display().to_string()) && text.contains(what), "--case-dir {}: {text}", dir.display());
    }
    let _ = std::fs::remove_dir_all(&root);
}
