//! gridsim-server under hostile or unlucky requests, end to end (the real binary): every request
//! beyond a server limit is refused naming the limit and its flag; a long Reset or Step stops at
//! its gRPC deadline (DEADLINE_EXCEEDED) or when its client goes away, leaving the session as it
//! was or closed, and the server stays responsive; a panic inside one session's step (a test-only
//! fault hook of debug builds) is INTERNAL for that call, closes that session only, in Step and
//! StepBatch alike.

use crate::common;
use crate::server_support;

use std::time::{Duration, Instant};

use server_support::*;
use tonic::transport::Channel;
use tonic::Code;

type Client = GridSimClient<Channel>;

fn reason(s: &tonic::Status) -> String {
    s.metadata().get("gridsim-error-reason").map(|v| v.to_str().unwrap().to_string()).unwrap_or_default()
}

fn with_timeout<T>(msg: T, timeout: Duration) -> tonic::Request<T> {
    let mut r = tonic::Request::new(msg);
    r.set_timeout(timeout);
    r
}

fn scenario_reset(session_id: &str, scenario: pb::Scenario) -> pb::ResetRequest {
    pb::ResetRequest {
        case: if session_id.is_empty() { "ieee9".into() } else { String::new() },
        session_id: session_id.into(),
        scenario: Some(scenario),
        ..Default::default()
    }
}

/// A 9-bus warm-up of 80,000 simulated seconds: 9.6 million integration steps, several seconds
/// of work on any machine (about 1 µs per step), allowed by the raised limits of `long_server`.
fn long_warmup() -> pb::Scenario {
    pb::Scenario {
        warmup_s: Some(80_000.0),
        disturbance: Some(pb::Disturbance { kind: Some(pb::disturbance::Kind::None(pb::NoDisturbance {})) }),
        ..Default::default()
    }
}

/// One simulation thread, so a job that did not stop would hold up every later call; limits
/// raised so that hour-long requests can be made.
fn long_server() -> TestServer {
    TestServer::start(&["--threads", "1", "--max-warmup-s", "100000", "--max-integration-steps", "100000000"])
}

type StepCall = tokio::task::JoinHandle<Result<tonic::Response<pb::StepResponse>, tonic::Status>>;

/// A new session whose one Step takes seconds (an 80,000 s agent step: 9.6 million integration
/// steps, about 1 µs each; 8,000 s took under half a second on a fast host), sent from a client of its own: the session id and the running call, 200 ms after it
/// was sent (the step then holds the session's episode).
async fn start_long_step(server: &TestServer, c: &mut Client) -> (String, StepCall) {
    let r = c.reset(scenario_reset("", pb::Scenario { agent_step_s: Some(80_000.0), ..Default::default() })).await.unwrap().into_inner();
    let (id, aref): (String, Vec<f64>) = (r.session_id, r.action_bounds.iter().map(|b| b.initial_vref).collect());
    let mut stepper = server.client().await;
    let req = pb::StepRequest { session_id: id.clone(), action: aref };
    let call = tokio::spawn(async move { stepper.step(req).await });
    tokio::time::sleep(Duration::from_millis(200)).await;
    (id, call)
}

#[tokio::test]
async fn requests_beyond_a_limit_are_refused_naming_the_limit_and_its_flag() {
    let server = TestServer::start(&[
        "--max-message-bytes",
        "65536",
        "--max-snapshot-memory-mb",
        "1",
        "--max-snapshots",
        "1000",
        "--max-batch-size",
        "4",
    ]);
    let mut c = server.client().await;
    let too_much = [
        (pb::Scenario { warmup_s: Some(601.0), ..Default::default() }, "--max-warmup-s"),
        (pb::Scenario { integration_step_s: Some(1e-5), ..Default::default() }, "--max-integration-steps"),
        (pb::Scenario { agent_step_s: Some(1000.0), ..Default::default() }, "--max-integration-steps"),
        (pb::Scenario { max_steps: Some(100_001), ..Default::default() }, "--max-episode-steps"),
        (pb::Scenario { observation_history_s: Some(1001.0), ..Default::default() }, "--max-history-steps"),
        (pb::Scenario { monitored_buses: vec![5; 4097], ..Default::default() }, "--max-monitored-buses"),
        (
            pb::Scenario { monitored_buses: vec![5; 500], observation_history_s: Some(500.0), ..Default::default() },
            "--max-observation-size",
        ),
        (
            pb::Scenario {
                disturbance: Some(pb::Disturbance {
                    kind: Some(pb::disturbance::Kind::Schedule(pb::LoadSchedule {
                        changes: vec![pb::LoadChange { time_s: 6.0, bus: 5, delta_p_mw: 0.0, delta_q_mvar: 1.0 }; 1001],
                    })),
                }),
                ..Default::default()
            },
            "--max-disturbance-changes",
        ),
    ];
    for (scenario, flag) in too_much {
        let t = Instant::now();
        let s = c.reset(scenario_reset("", scenario)).await.expect_err(flag);
        assert_eq!((s.code(), reason(&s).as_str()), (Code::InvalidArgument, "LIMIT_EXCEEDED"), "{flag}: {}", s.message());
        assert!(s.message().contains(flag) && s.message().contains("limit"), "{flag}: {}", s.message());
        assert!(t.elapsed() < Duration::from_secs(5), "{flag}: refused before any simulation");
    }
    let s = c
        .reset(pb::ResetRequest {
            case: "ieee9".into(),
            reward: Some(pb::RewardConfig { window_s: Some(5000.0), ..Default::default() }),
            ..Default::default()
        })
        .await
        .unwrap_err();
    assert!(s.code() == Code::InvalidArgument && s.message().contains("--max-history-steps"), "{}", s.message());
    // Within the limits the same fields are fine.
    let (id, aref) = {
        let r = c
            .reset(scenario_reset("", pb::Scenario { warmup_s: Some(20.0), observation_history_s: Some(3.0), ..Default::default() }))
            .await
            .unwrap()
            .into_inner();
        (r.session_id, r.action_bounds.iter().map(|b| b.initial_vref).collect::<Vec<_>>())
    };
    c.step(pb::StepRequest { session_id: id.clone(), action: aref.clone() }).await.unwrap();

    // Batch size.
    let items = (0..5).map(|k| pb::StepRequest { session_id: format!("s{k}"), action: aref.clone() }).collect();
    let s = c.step_batch(pb::StepBatchRequest { steps: items }).await.unwrap_err();
    assert_eq!((s.code(), reason(&s).as_str()), (Code::InvalidArgument, "LIMIT_EXCEEDED"), "{}", s.message());
    assert!(s.message().contains("--max-batch-size"), "{}", s.message());

    // Message size: a 100 kB request against a 64 KiB limit.
    let s = c.reset(pb::ResetRequest { case: "x".repeat(100_000), ..Default::default() }).await.unwrap_err();
    assert_eq!((s.code(), reason(&s).as_str()), (Code::ResourceExhausted, "MESSAGE_TOO_LARGE"), "{}", s.message());
    assert!(s.message().contains("--max-message-bytes") && s.message().contains("65536"), "{}", s.message());

    // Snapshot memory: snapshots are taken until the 1 MiB budget is spent.
    let mut held = 0u64;
    let refused = loop {
        match c.snapshot(pb::SnapshotRequest { session_id: id.clone() }).await {
            Ok(r) => {
                held += r.into_inner().memory_bytes;
                assert!(held <= 1 << 20, "{held} bytes held beyond the 1 MiB limit");
            }
            Err(s) => break s,
        }
    };
    assert_eq!((refused.code(), reason(&refused).as_str()), (Code::ResourceExhausted, "SNAPSHOT_MEMORY_FULL"), "{}", refused.message());
    assert!(refused.message().contains("--max-snapshot-memory-mb"), "{}", refused.message());
    let l = c.list_cases(pb::ListCasesRequest {}).await.unwrap().into_inner();
    assert_eq!(l.snapshot_memory_bytes, held);
    // The server is fine afterwards.
    c.step(pb::StepRequest { session_id: id, action: aref }).await.unwrap();
}

/// Times a call; returns its result and its wall time.
async fn timed<T>(f: impl std::future::Future<Output = T>) -> (T, Duration) {
    let t = Instant::now();
    let r = f.await;
    (r, t.elapsed())
}

/// The server answers a normal Reset and Step promptly: its only simulation thread is free.
async fn assert_responsive(c: &mut Client, what: &str) {
    let ((id, aref), took) = timed(reset_ieee9(c, 3)).await;
    println!("{what}: a normal Reset took {:.0} ms", took.as_secs_f64() * 1e3);
    c.step(pb::StepRequest { session_id: id.clone(), action: aref }).await.unwrap();
    c.close_session(pb::CloseSessionRequest { session_id: id }).await.unwrap();
    // Seconds at most even on a loaded machine; the stopped work would hold the thread for hours.
    assert!(took < Duration::from_secs(10), "{what}: a normal Reset took {took:?}: the stopped work still holds the simulation thread");
}

/// Calls `f` until `done` holds for its result or `limit` has passed; returns the last result.
async fn eventually<T, F: std::future::Future<Output = T>>(limit: Duration, mut f: impl FnMut() -> F, done: impl Fn(&T) -> bool) -> T {
    let t = Instant::now();
    loop {
        let r = f().await;
        if done(&r) || t.elapsed() > limit {
            return r;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_long_reset_stops_at_its_deadline_and_the_server_stays_responsive() {
    let server = long_server();
    let mut c = server.client().await;
    // A new session: DEADLINE_EXCEEDED at about the deadline, and no session is created.
    let (r, took) = timed(c.reset(with_timeout(scenario_reset("", long_warmup()), Duration::from_millis(300)))).await;
    let s = r.expect_err("the warm-up takes seconds");
    assert_eq!((s.code(), reason(&s).as_str()), (Code::DeadlineExceeded, "DEADLINE_EXCEEDED"), "{}", s.message());
    assert!(s.message().contains("no session was created") && s.message().contains("grpc-timeout"), "{}", s.message());
    assert!(took < Duration::from_millis(1500), "answered after {took:?}");
    println!("Reset with a 300 ms deadline answered DEADLINE_EXCEEDED after {:.0} ms", took.as_secs_f64() * 1e3);
    assert_eq!(c.list_cases(pb::ListCasesRequest {}).await.unwrap().into_inner().sessions, 0);
    assert_responsive(&mut c, "after a stopped new-session Reset").await;

    // Restarting an existing session: stopped, the session keeps its episode, at its last step.
    let (id, aref) = reset_ieee9(&mut c, 1).await;
    for _ in 0..2 {
        c.step(pb::StepRequest { session_id: id.clone(), action: aref.clone() }).await.unwrap();
    }
    let before = c.observe(pb::ObserveRequest { session_id: id.clone() }).await.unwrap().into_inner();
    let s = c.reset(with_timeout(scenario_reset(&id, long_warmup()), Duration::from_millis(300))).await.unwrap_err();
    assert_eq!(s.code(), Code::DeadlineExceeded, "{}", s.message());
    assert!(s.message().contains("keeps its previous episode"), "{}", s.message());
    let after = c.observe(pb::ObserveRequest { session_id: id.clone() }).await.unwrap().into_inner();
    assert_eq!(
        (after.step, after.time_s.to_bits(), after.observation.unwrap().values),
        (2, before.time_s.to_bits(), before.observation.unwrap().values)
    );
    let s3 = c.step(pb::StepRequest { session_id: id.clone(), action: aref.clone() }).await.unwrap().into_inner();
    assert_eq!(s3.info.unwrap().step, 3);
    assert_responsive(&mut c, "after a stopped restart").await;

    // --request-timeout bounds a call that sets no deadline.
    let capped = TestServer::start(&[
        "--threads",
        "1",
        "--max-warmup-s",
        "100000",
        "--max-integration-steps",
        "100000000",
        "--request-timeout",
        "0.5",
    ]);
    let mut c2 = capped.client().await;
    let (r, took) = timed(c2.reset(scenario_reset("", long_warmup()))).await;
    let s = r.unwrap_err();
    assert_eq!(s.code(), Code::DeadlineExceeded, "{}", s.message());
    assert!(s.message().contains("--request-timeout"), "{}", s.message());
    assert!(took < Duration::from_secs(2), "answered after {took:?}");
    assert_responsive(&mut c2, "after a Reset stopped by --request-timeout").await;
}

/// An agent step of 9.6 million integration steps, stopped by a 400 ms deadline in
/// its middle: DEADLINE_EXCEEDED, and the session is closed (later calls say why); other
/// sessions go on.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_step_stopped_in_its_middle_closes_its_session_only() {
    let server = long_server();
    let mut c = server.client().await;
    let (other, aref) = reset_ieee9(&mut c, 2).await;
    let long_step = pb::Scenario { agent_step_s: Some(80_000.0), max_steps: Some(5), ..Default::default() };
    let r = c.reset(scenario_reset("", long_step.clone())).await.unwrap().into_inner();
    let id = r.session_id;
    let (res, took) =
        timed(c.step(with_timeout(pb::StepRequest { session_id: id.clone(), action: aref.clone() }, Duration::from_millis(400)))).await;
    let s = res.unwrap_err();
    assert_eq!((s.code(), reason(&s).as_str()), (Code::DeadlineExceeded, "DEADLINE_EXCEEDED"), "{}", s.message());
    assert!(s.message().contains("session was closed"), "{}", s.message());
    assert!(took < Duration::from_millis(1500), "answered after {took:?}");
    println!("Step with a 400 ms deadline answered DEADLINE_EXCEEDED after {:.0} ms", took.as_secs_f64() * 1e3);
    let gone = c.observe(pb::ObserveRequest { session_id: id.clone() }).await.unwrap_err();
    assert_eq!((gone.code(), reason(&gone).as_str()), (Code::NotFound, "UNKNOWN_SESSION"));
    assert!(gone.message().contains("was closed") && gone.message().contains("stopped in the middle"), "{}", gone.message());
    c.step(pb::StepRequest { session_id: other.clone(), action: aref.clone() }).await.expect("the other session goes on");

    // In a StepBatch: the long item is stopped and its session closed, the short one is made.
    let long = c.reset(scenario_reset("", long_step)).await.unwrap().into_inner().session_id;
    let batch = pb::StepBatchRequest {
        steps: vec![
            pb::StepRequest { session_id: long.clone(), action: aref.clone() },
            pb::StepRequest { session_id: other.clone(), action: aref.clone() },
        ],
    };
    let results = c.step_batch(with_timeout(batch, Duration::from_millis(400))).await.unwrap().into_inner().results;
    // The batch runs on one thread: the short item is made before or after the long one; if
    // after, the deadline had passed and it was not started (the session is unchanged).
    assert_eq!(results[0].code, Code::DeadlineExceeded as i32, "{:?}", results[0]);
    assert!(results[0].message.contains("session was closed"), "{}", results[0].message);
    let o = c.observe(pb::ObserveRequest { session_id: other.clone() }).await.unwrap().into_inner();
    match results[1].code {
        0 => assert_eq!(o.step, 2),
        code => {
            assert_eq!(code, Code::DeadlineExceeded as i32, "{:?}", results[1]);
            assert!(results[1].message.contains("not started"), "{}", results[1].message);
            assert_eq!(o.step, 1);
        }
    }
    assert_eq!(c.observe(pb::ObserveRequest { session_id: long }).await.unwrap_err().code(), Code::NotFound);
    assert_responsive(&mut c, "after stopped steps").await;
}

/// A client that goes away in the middle of a long Reset: the server stops the warm-up (its only
/// simulation thread is free again at once) and creates no session; in the middle of a long
/// Step: the step stops and its session is closed.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_that_goes_away_stops_its_work() {
    let server = long_server();
    let mut gone = server.client().await;
    let call = tokio::spawn(async move { gone.reset(scenario_reset("", long_warmup())).await });
    tokio::time::sleep(Duration::from_millis(400)).await;
    call.abort();
    let _ = call.await;
    let mut c = server.client().await;
    assert_responsive(&mut c, "after a cancelled Reset").await;
    // The cancellation reaches the server a moment later on a loaded machine: wait for it (a
    // warm-up that went on would create its session only after hours of simulated time).
    let sessions = eventually(
        Duration::from_secs(20),
        || {
            let mut c = c.clone();
            async move { c.list_cases(pb::ListCasesRequest {}).await.unwrap().into_inner().sessions }
        },
        |n| *n == 0,
    )
    .await;
    assert_eq!(sessions, 0);

    // A long Step (1e6 integration steps, seconds of work): a call that waits for its session
    // meanwhile ends at its own deadline; then the stepping client goes away, its step stops in
    // the middle and the session is closed.
    let (id, call) = start_long_step(&server, &mut c).await;
    let s = c.observe(with_timeout(pb::ObserveRequest { session_id: id.clone() }, Duration::from_millis(300))).await.unwrap_err();
    assert_eq!(s.code(), Code::DeadlineExceeded, "{}", s.message());
    assert!(s.message().contains("busy with another call"), "{}", s.message());
    // It was answered at its own deadline, while the step still runs (not once the step ended):
    // an order, not a duration, so that a loaded machine cannot fail it.
    assert!(!call.is_finished(), "the long step ended before the waiting call was answered");
    call.abort();
    let _ = call.await;
    // The server notices the cancellation a moment later; until then the session is busy.
    let gone = eventually(
        Duration::from_secs(20),
        || {
            let mut c = c.clone();
            let id = id.clone();
            async move { c.observe(with_timeout(pb::ObserveRequest { session_id: id }, Duration::from_millis(500))).await.map(|_| ()) }
        },
        |r| !matches!(r, Err(s) if s.code() == Code::DeadlineExceeded),
    )
    .await
    .expect_err("the session of the cancelled step is still there");
    assert_eq!(gone.code(), Code::NotFound, "{}", gone.message());
    assert!(gone.message().contains("stopped in the middle") && gone.message().contains("cancel"), "{}", gone.message());
    assert_responsive(&mut c, "after a cancelled Step").await;
}

/// A call that waits for a session's episode while the session is closed (by CloseSession here;
/// a step stopped in its middle or failing closes it the same way) is NOT_FOUND with why, not
/// answered from the episode of a session that is gone.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_call_waiting_for_a_session_closed_meanwhile_is_not_found() {
    let server = long_server();
    let mut c = server.client().await;
    let (id, step) = start_long_step(&server, &mut c).await;
    let mut observer = server.client().await;
    let oid = id.clone();
    let observe = tokio::spawn(async move { observer.observe(pb::ObserveRequest { session_id: oid }).await });
    tokio::time::sleep(Duration::from_millis(200)).await;
    c.close_session(pb::CloseSessionRequest { session_id: id.clone() }).await.unwrap();
    let s = observe.await.unwrap().expect_err("answered from a closed session");
    assert_eq!(s.code(), Code::NotFound, "{}", s.message());
    assert!(s.message().contains("CloseSession"), "{}", s.message());
    step.abort();
    let _ = step.await;
    assert_responsive(&mut c, "after the close").await;
}

/// The panic fault hook (debug builds): a step whose first action value is 1.2345 panics inside
/// its simulation job.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_panic_in_one_sessions_step_closes_that_session_only() {
    if !cfg!(debug_assertions) {
        println!("SKIPPED: the fault hook exists in debug builds only");
        return;
    }
    const BOOM: f64 = 1.2345;
    let server = TestServer::start_with_env(&["--threads", "2"], &[("GRIDSIM_TEST_PANIC_ON_ACTION", "1.2345")]);
    let mut c = server.client().await;
    let (a, aref) = reset_ieee9(&mut c, 1).await;
    let (b, _) = reset_ieee9(&mut c, 2).await;
    let boom: Vec<f64> = std::iter::once(BOOM).chain(aref[1..].iter().copied()).collect();

    // Step: INTERNAL with the panic's message; the session is closed, the other goes on.
    let s = c.step(pb::StepRequest { session_id: a.clone(), action: boom.clone() }).await.unwrap_err();
    assert_eq!((s.code(), reason(&s).as_str()), (Code::Internal, "INTERNAL"), "{}", s.message());
    assert!(s.message().contains("fault injected") && s.message().contains("session was closed"), "{}", s.message());
    let gone = c.step(pb::StepRequest { session_id: a.clone(), action: aref.clone() }).await.unwrap_err();
    assert_eq!((gone.code(), reason(&gone).as_str()), (Code::NotFound, "UNKNOWN_SESSION"));
    assert!(gone.message().contains("failed inside the server"), "{}", gone.message());
    c.step(pb::StepRequest { session_id: b.clone(), action: aref.clone() }).await.expect("b goes on");

    // StepBatch (on the rayon pool): the panicking item alone is INTERNAL, its session closed.
    let (d, _) = reset_ieee9(&mut c, 3).await;
    let steps =
        vec![pb::StepRequest { session_id: b.clone(), action: aref.clone() }, pb::StepRequest { session_id: d.clone(), action: boom }];
    let results = c.step_batch(pb::StepBatchRequest { steps }).await.unwrap().into_inner().results;
    assert_eq!(results[0].code, 0, "{:?}", results[0]);
    assert_eq!(results[0].response.as_ref().unwrap().info.as_ref().unwrap().step, 2);
    assert_eq!(results[1].code, Code::Internal as i32, "{:?}", results[1]);
    assert!(results[1].message.contains("fault injected"), "{}", results[1].message);
    assert_eq!(c.observe(pb::ObserveRequest { session_id: d }).await.unwrap_err().code(), Code::NotFound);

    // The server and the other sessions go on; the pool threads survived both panics.
    let l = c.list_cases(pb::ListCasesRequest {}).await.unwrap().into_inner();
    assert_eq!(l.sessions, 1);
    let mut sessions = Vec::new();
    for seed in 0..4 {
        sessions.push(reset_ieee9(&mut c, seed).await.0);
    }
    let steps = sessions.iter().chain([&b]).map(|id| pb::StepRequest { session_id: id.clone(), action: aref.clone() }).collect();
    let results = c.step_batch(pb::StepBatchRequest { steps }).await.unwrap().into_inner().results;
    assert!(results.iter().all(|r| r.code == 0), "{results:?}");
}

/// The same deadline on the Texas 2000-bus case (skipped without its files, except under CI):
/// a Reset with an hour of warm-up and a 500 ms deadline.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn activsg2000_long_reset_stops_at_its_deadline() {
    let Some(dir) = common::require_data(&common::activsg2000_dir(), "ACTIVSg2000 case folder") else { return };
    let case_dir = dir.parent().unwrap().to_str().unwrap().to_string();
    let server =
        TestServer::start(&["--case-dir", &case_dir, "--threads", "1", "--max-warmup-s", "100000", "--max-integration-steps", "100000000"]);
    let mut c = server.client().await;
    // Load the case first (not interruptible, shared by every session).
    let cases = c.list_cases(pb::ListCasesRequest {}).await.unwrap().into_inner().cases;
    if !cases.iter().any(|k| k.name == "ACTIVSg2000" && k.available) {
        println!("SKIPPED: ACTIVSg2000 is not available: {cases:?}");
        return;
    }
    let req = pb::ResetRequest {
        case: "ACTIVSg2000".into(),
        scenario: Some(pb::Scenario { warmup_s: Some(3600.0), ..Default::default() }),
        ..Default::default()
    };
    let (r, took) = timed(c.reset(with_timeout(req, Duration::from_millis(500)))).await;
    let s = r.unwrap_err();
    assert_eq!(s.code(), Code::DeadlineExceeded, "{}", s.message());
    assert!(took < Duration::from_secs(2), "answered after {took:?}");
    println!(
        "ACTIVSg2000 Reset with a 500 ms deadline answered DEADLINE_EXCEEDED after {:.0} ms: {}",
        took.as_secs_f64() * 1e3,
        s.message()
    );
    assert_responsive(&mut c, "after a stopped ACTIVSg2000 Reset").await;
}

/// SIGTERM while a long Reset runs: the server stops accepting, gives the call --shutdown-grace
/// to finish, then drops it (its warm-up stops at the next integration step) and exits 0 well
/// within 10 s; the client is told the call failed.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_during_a_long_reset_exits_within_the_grace_period() {
    let mut server =
        TestServer::start(&["--threads", "1", "--max-warmup-s", "100000", "--max-integration-steps", "100000000", "--shutdown-grace", "1"]);
    let mut c = server.client().await;
    let call = tokio::spawn(async move { c.reset(scenario_reset("", long_warmup())).await });
    tokio::time::sleep(Duration::from_millis(300)).await;
    let t = Instant::now();
    let status = tokio::task::spawn_blocking(move || server.terminate()).await.unwrap();
    let took = t.elapsed();
    println!("SIGTERM during a long Reset: exited {status:?} after {:.0} ms", took.as_secs_f64() * 1e3);
    assert!(status.success(), "{status:?}");
    assert!(took < Duration::from_secs(5), "exited after {took:?}");
    let r = call.await.unwrap();
    assert!(r.is_err(), "the long Reset cannot have finished");
}
