//! gridsim-server's StepBatch, snapshots and --threads, end to end on the embedded IEEE 9-bus
//! case: a batch gives exactly what separate Steps give, bad items fail alone with Step's codes,
//! batches that name the same sessions in different orders do not block each other; a session
//! reset from a snapshot continues exactly like the original; snapshot errors, bounds and
//! deletion. Starts the real binary.

use crate::server_support;

use server_support::*;
use tonic::transport::Channel;
use tonic::Code;

type Client = GridSimClient<Channel>;

/// A 9-bus episode with a history window and reward (14), so the whole state matters.
fn reset_with_history(seed: u64, max_steps: u32) -> pb::ResetRequest {
    pb::ResetRequest {
        case: "ieee9".into(),
        seed,
        scenario: Some(pb::Scenario { max_steps: Some(max_steps), observation_history_s: Some(3.0), ..Default::default() }),
        reward: Some(pb::RewardConfig { kind: pb::RewardKind::Eq14 as i32, ..Default::default() }),
        ..Default::default()
    }
}

async fn new_session(c: &mut Client, req: pb::ResetRequest) -> (String, Vec<f64>) {
    let r = c.reset(req).await.expect("reset").into_inner();
    (r.session_id, r.action_bounds.iter().map(|b| b.initial_vref).collect())
}

/// Everything of a step response except the wall time, with floats as bits (exact comparison).
fn fingerprint(s: &pb::StepResponse) -> Vec<u64> {
    let o = s.observation.as_ref().unwrap();
    let i = s.info.as_ref().unwrap();
    let rc = i.reward_components.as_ref().unwrap();
    let mut v: Vec<u64> = o.values.iter().map(|x| x.to_bits()).collect();
    v.extend([o.time_s.to_bits(), o.step as u64, s.reward.to_bits(), s.terminated as u64, s.truncated as u64]);
    v.extend([i.time_s.to_bits(), i.step as u64, i.integration_steps as u64, i.network_solutions, i.action_clipped as u64]);
    v.extend([rc.voltage, rc.action, rc.window_voltage, rc.window_rate, rc.divergence].map(f64::to_bits));
    v.extend(i.applied_action.iter().map(|x| x.to_bits()));
    v
}

fn action(aref: &[f64], seed: u64, step: u32) -> Vec<f64> {
    // Different per session and step, one value outside the bounds now and then (clipping).
    aref.iter()
        .enumerate()
        .map(|(j, a)| a + 0.004 * ((seed as f64 + 1.0) * (step as f64 + 1.0 + j as f64)).sin() + if step == 3 { 0.5 } else { 0.0 })
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_batch_gives_exactly_what_separate_steps_give() {
    let server = TestServer::start(&["--threads", "2"]);
    let mut c = server.client().await;
    let seeds = [0u64, 1, 2, 3, 4, 5];
    let max_steps = 12;
    let mut single = Vec::new();
    let mut batched = Vec::new();
    for &seed in &seeds {
        single.push(new_session(&mut c, reset_with_history(seed, max_steps)).await);
        batched.push(new_session(&mut c, reset_with_history(seed, max_steps)).await);
    }
    for step in 0..max_steps {
        let mut expected = Vec::new();
        for ((id, aref), &seed) in single.iter().zip(&seeds) {
            let s = c.step(pb::StepRequest { session_id: id.clone(), action: action(aref, seed, step) }).await.unwrap().into_inner();
            expected.push(fingerprint(&s));
        }
        let req = pb::StepBatchRequest {
            steps: batched
                .iter()
                .zip(&seeds)
                .map(|((id, aref), &seed)| pb::StepRequest { session_id: id.clone(), action: action(aref, seed, step) })
                .collect(),
        };
        let results = c.step_batch(req).await.unwrap().into_inner().results;
        assert_eq!(results.len(), seeds.len());
        for (k, r) in results.iter().enumerate() {
            assert_eq!((r.code, r.message.as_str()), (0, ""), "step {step} item {k}");
            assert_eq!(fingerprint(r.response.as_ref().unwrap()), expected[k], "step {step}, seed {}: batch and Step differ", seeds[k]);
        }
        if step + 1 == max_steps {
            assert!(results.iter().all(|r| r.response.as_ref().unwrap().truncated));
        }
    }
    // After the end, every item is FAILED_PRECONDITION, as Step would say.
    let req = pb::StepBatchRequest {
        steps: batched.iter().map(|(id, aref)| pb::StepRequest { session_id: id.clone(), action: aref.clone() }).collect(),
    };
    for r in c.step_batch(req).await.unwrap().into_inner().results {
        assert_eq!(r.code, Code::FailedPrecondition as i32, "{}", r.message);
        assert!(r.message.contains("truncated") && r.response.is_none(), "{}", r.message);
    }
    // An empty batch is an empty answer.
    assert!(c.step_batch(pb::StepBatchRequest { steps: vec![] }).await.unwrap().into_inner().results.is_empty());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_items_fail_alone_with_the_codes_step_gives() {
    let server = TestServer::start(&["--max-sessions", "8"]);
    let mut c = server.client().await;
    let (good, aref) = new_session(&mut c, reset_request("ieee9", 1)).await;
    let (short, _) = new_session(&mut c, reset_request("ieee9", 2)).await;
    let (nan, _) = new_session(&mut c, reset_request("ieee9", 3)).await;
    let (ended, _) = new_session(
        &mut c,
        pb::ResetRequest { scenario: Some(pb::Scenario { max_steps: Some(1), ..Default::default() }), ..reset_request("ieee9", 4) },
    )
    .await;
    let (other, _) = new_session(&mut c, reset_request("ieee9", 5)).await;
    c.step(pb::StepRequest { session_id: ended.clone(), action: aref.clone() }).await.unwrap();

    let item = |id: &str, action: Vec<f64>| pb::StepRequest { session_id: id.into(), action };
    let steps = vec![
        item(&good, aref.clone()),
        item("no-such-session", aref.clone()),
        item(&short, vec![1.0]),
        item(&nan, vec![f64::NAN, 1.0]),
        item(&ended, aref.clone()),
        item(&format!(" {good}"), aref.clone()),
        item(&other, aref.clone()),
    ];
    let results = c.step_batch(pb::StepBatchRequest { steps }).await.unwrap().into_inner().results;
    let codes: Vec<i32> = results.iter().map(|r| r.code).collect();
    let want =
        [Code::Ok, Code::NotFound, Code::InvalidArgument, Code::InvalidArgument, Code::FailedPrecondition, Code::InvalidArgument, Code::Ok];
    assert_eq!(codes, want.map(|c| c as i32), "{results:?}");
    assert!(results[1].message.contains("no-such-session"), "{}", results[1].message);
    assert!(results[2].message.contains("expected 2 values"), "{}", results[2].message);
    assert!(results[3].message.contains("action[0]"), "{}", results[3].message);
    assert!(results[4].message.contains("truncated"), "{}", results[4].message);
    assert!(results[5].message.contains("steps[5]") && results[5].message.contains("steps[0]"), "{}", results[5].message);
    for (k, r) in results.iter().enumerate() {
        assert_eq!(r.response.is_some(), r.code == 0, "item {k}");
    }
    // The good items stepped once (the repeat did not step `good` again); the refused ones not.
    for (id, steps) in [(&good, 1), (&short, 0), (&nan, 0), (&other, 1)] {
        assert_eq!(c.observe(pb::ObserveRequest { session_id: id.clone() }).await.unwrap().into_inner().step, steps);
    }
    // The sessions of refused items still work.
    let r = c
        .step_batch(pb::StepBatchRequest { steps: vec![item(&short, aref.clone()), item(&nan, aref.clone())] })
        .await
        .unwrap()
        .into_inner();
    assert!(r.results.iter().all(|r| r.code == 0), "{r:?}");

    // More items than the server can hold sessions: the whole call is refused.
    let too_many: Vec<pb::StepRequest> = (0..9).map(|k| item(&format!("s{k}"), vec![])).collect();
    let s = c.step_batch(pb::StepBatchRequest { steps: too_many }).await.unwrap_err();
    assert_eq!(s.code(), Code::InvalidArgument);
    assert!(s.message().contains("steps") && s.message().contains("--max-sessions 8"), "{}", s.message());
}

/// Two clients batch the same sessions in opposite orders, and a third steps them one by one:
/// nothing deadlocks and every session ends with all its steps.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn concurrent_batches_over_the_same_sessions_do_not_deadlock() {
    let server = TestServer::start(&["--threads", "2"]);
    let mut c = server.client().await;
    let mut ids = Vec::new();
    let mut aref = Vec::new();
    for seed in 0..4 {
        let (id, a) = new_session(
            &mut c,
            pb::ResetRequest {
                scenario: Some(pb::Scenario { max_steps: Some(100), ..Default::default() }),
                ..reset_request("ieee9", seed)
            },
        )
        .await;
        ids.push(id);
        aref = a;
    }
    let batch = |order: Vec<String>, aref: Vec<f64>, mut c: Client| async move {
        for _ in 0..20 {
            let steps = order.iter().map(|id| pb::StepRequest { session_id: id.clone(), action: aref.clone() }).collect();
            let r = c.step_batch(pb::StepBatchRequest { steps }).await.unwrap().into_inner();
            assert!(r.results.iter().all(|r| r.code == 0), "{r:?}");
        }
    };
    let mut reversed = ids.clone();
    reversed.reverse();
    let single = {
        let (ids, aref, mut c) = (ids.clone(), aref.clone(), c.clone());
        async move {
            for _ in 0..10 {
                for id in &ids {
                    c.step(pb::StepRequest { session_id: id.clone(), action: aref.clone() }).await.unwrap();
                }
            }
        }
    };
    let all = async { tokio::join!(batch(ids.clone(), aref.clone(), c.clone()), batch(reversed, aref.clone(), c.clone()), single) };
    tokio::time::timeout(std::time::Duration::from_secs(120), all).await.expect("the batches finished (no deadlock)");
    for id in &ids {
        assert_eq!(c.observe(pb::ObserveRequest { session_id: id.clone() }).await.unwrap().into_inner().step, 50);
    }
}

#[tokio::test]
async fn threads_flag_is_validated_and_reported() {
    for bad in ["0", "-1", "many", "5000"] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_gridsim-server"))
            .args(["--listen", "127.0.0.1:0", &format!("--threads={bad}")])
            .output()
            .unwrap();
        assert!(!out.status.success(), "--threads {bad} was accepted");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("--threads"), "--threads {bad}: {err}");
    }
    let server = TestServer::start(&["--threads", "3"]);
    let r = server.client().await.list_cases(pb::ListCasesRequest {}).await.unwrap().into_inner();
    assert_eq!(r.threads, 3);
    let server = TestServer::start(&[]);
    let r = server.client().await.list_cases(pb::ListCasesRequest {}).await.unwrap().into_inner();
    assert_eq!(r.threads as usize, std::thread::available_parallelism().unwrap().get());
}

// -- snapshots --------------------------------------------------------------------------------

/// Steps `actions` on a session and returns the fingerprints.
async fn run_actions(c: &mut Client, id: &str, actions: &[Vec<f64>]) -> Vec<Vec<u64>> {
    let mut out = Vec::new();
    for a in actions {
        let s = c.step(pb::StepRequest { session_id: id.into(), action: a.clone() }).await.expect("step").into_inner();
        out.push(fingerprint(&s));
    }
    out
}

/// A snapshot taken mid-episode, then Reset(snapshot_id) and the same remaining actions, gives
/// the original's trajectory bit for bit: with a history window and reward (14), and with the
/// case 4 preset whose load changes at 20 s and 35 s are still to come.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_snapshot_continues_exactly_like_the_original() {
    let server = TestServer::start(&[]);
    let mut c = server.client().await;
    let case4 = pb::ResetRequest {
        preset: "case4".into(),
        scenario: Some(pb::Scenario { observation_history_s: Some(2.0), ..Default::default() }),
        ..reset_request("ieee9", 0)
    };
    for (what, req, before, after) in
        [("history window, eq. 14", reset_with_history(7, 30), 4, 26), ("case4, changes at 20 s and 35 s to come", case4, 5, 45)]
    {
        let (id, aref) = new_session(&mut c, req).await;
        let actions: Vec<Vec<f64>> = (0..before + after).map(|k| action(&aref, 9, k)).collect();
        run_actions(&mut c, &id, &actions[..before as usize]).await;
        let at_snapshot = c.observe(pb::ObserveRequest { session_id: id.clone() }).await.unwrap().into_inner();
        let snap = c.snapshot(pb::SnapshotRequest { session_id: id.clone() }).await.unwrap().into_inner();
        assert_eq!((snap.step, snap.time_s), (before, at_snapshot.time_s), "{what}");
        assert!(snap.memory_bytes > 1_000, "{what}: {} bytes", snap.memory_bytes);
        let original = run_actions(&mut c, &id, &actions[before as usize..]).await;
        assert_eq!(original.len(), after as usize);

        // A new session from the snapshot.
        let r = c.reset(pb::ResetRequest { snapshot_id: snap.snapshot_id.clone(), ..Default::default() }).await.unwrap().into_inner();
        assert_ne!(r.session_id, id);
        let o = r.observation.unwrap();
        assert_eq!(
            (o.step, o.time_s, &o.values),
            (before, at_snapshot.time_s, &at_snapshot.observation.as_ref().unwrap().values),
            "{what}"
        );
        assert!(!r.terminated);
        if what.starts_with("case4") {
            // Two of the load changes come after the snapshot: the copy carries them.
            let to_come: Vec<f64> = r.disturbances.iter().map(|d| d.time_s).filter(|&t| t > snap.time_s).collect();
            assert_eq!(to_come, [20.0, 35.0], "{what}");
        }
        let branch = run_actions(&mut c, &r.session_id, &actions[before as usize..]).await;
        assert_eq!(branch, original, "{what}: the branch differs from the original");
        // The original session restarted from it (case named, in other letters): the same again.
        let r2 = c
            .reset(pb::ResetRequest {
                session_id: id.clone(),
                case: "IEEE9".into(),
                snapshot_id: snap.snapshot_id.clone(),
                ..Default::default()
            })
            .await
            .unwrap()
            .into_inner();
        assert_eq!(r2.session_id, id);
        assert_eq!(r2.disturbances, r.disturbances);
        assert_eq!(run_actions(&mut c, &id, &actions[before as usize..]).await, original, "{what}: restarted session");
        // Stepping the branches did not change the snapshot: a third copy agrees too.
        c.close_session(pb::CloseSessionRequest { session_id: id.clone() }).await.unwrap();
        let r3 = c.reset(pb::ResetRequest { snapshot_id: snap.snapshot_id.clone(), ..Default::default() }).await.unwrap().into_inner();
        assert_eq!(run_actions(&mut c, &r3.session_id, &actions[before as usize..]).await, original, "{what}: third copy");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn snapshot_errors_bounds_and_delete() {
    let server = TestServer::start(&["--max-snapshots", "2"]);
    let mut c = server.client().await;
    let (id, aref) = reset_ieee9(&mut c, 1).await;
    c.step(pb::StepRequest { session_id: id.clone(), action: aref.clone() }).await.unwrap();
    let (cd, msg) = {
        let s = c.snapshot(pb::SnapshotRequest { session_id: "nope".into() }).await.unwrap_err();
        (s.code(), s.message().to_string())
    };
    assert_eq!(cd, Code::NotFound, "{msg}");
    assert!(msg.contains("nope"), "{msg}");

    let a = c.snapshot(pb::SnapshotRequest { session_id: id.clone() }).await.unwrap().into_inner();
    let b = c.snapshot(pb::SnapshotRequest { session_id: id.clone() }).await.unwrap().into_inner();
    assert_ne!(a.snapshot_id, b.snapshot_id);
    let s = c.snapshot(pb::SnapshotRequest { session_id: id.clone() }).await.unwrap_err();
    assert_eq!(s.code(), Code::ResourceExhausted, "{}", s.message());
    assert!(s.message().contains("--max-snapshots") && s.message().contains('2'), "{}", s.message());
    let l = c.list_cases(pb::ListCasesRequest {}).await.unwrap().into_inner();
    assert_eq!((l.snapshots, l.max_snapshots, l.snapshot_memory_bytes), (2, 2, a.memory_bytes + b.memory_bytes));

    // Fields a snapshot fixes must be unset; the case, if named, must be the snapshot's.
    let from = |f: fn(&mut pb::ResetRequest)| {
        let mut r = pb::ResetRequest { snapshot_id: a.snapshot_id.clone(), ..Default::default() };
        f(&mut r);
        r
    };
    type Change = fn(&mut pb::ResetRequest);
    let bad: [(&str, Change); 5] = [
        ("seed", |r| r.seed = 3),
        ("preset", |r| r.preset = "case4".into()),
        ("scenario", |r| r.scenario = Some(pb::Scenario::default())),
        ("reward", |r| r.reward = Some(pb::RewardConfig::default())),
        ("case 'nope'", |r| r.case = "nope".into()),
    ];
    for (field, f) in bad {
        let s = c.reset(from(f)).await.unwrap_err();
        assert_eq!(s.code(), Code::InvalidArgument, "{field}: {}", s.message());
        assert!(s.message().contains(field), "{field}: {}", s.message());
    }
    let s = c.reset(pb::ResetRequest { snapshot_id: "snap-nope".into(), ..Default::default() }).await.unwrap_err();
    assert_eq!(s.code(), Code::NotFound);
    assert!(s.message().contains("unknown snapshot 'snap-nope'"), "{}", s.message());

    // A snapshot outlives its session.
    c.close_session(pb::CloseSessionRequest { session_id: id.clone() }).await.unwrap();
    let r = c.reset(pb::ResetRequest { snapshot_id: a.snapshot_id.clone(), ..Default::default() }).await.unwrap().into_inner();
    assert_eq!(r.observation.unwrap().step, 1);

    // Delete: gone (NOT_FOUND for Reset and a second delete), and the slot is free again.
    c.delete_snapshot(pb::DeleteSnapshotRequest { snapshot_id: a.snapshot_id.clone() }).await.unwrap();
    let s = c.reset(pb::ResetRequest { snapshot_id: a.snapshot_id.clone(), ..Default::default() }).await.unwrap_err();
    assert_eq!(s.code(), Code::NotFound);
    let s = c.delete_snapshot(pb::DeleteSnapshotRequest { snapshot_id: a.snapshot_id.clone() }).await.unwrap_err();
    assert_eq!(s.code(), Code::NotFound);
    c.snapshot(pb::SnapshotRequest { session_id: r.session_id.clone() }).await.unwrap();
    let l = c.list_cases(pb::ListCasesRequest {}).await.unwrap().into_inner();
    assert_eq!(l.snapshots, 2);

    // A snapshot of an ended episode gives a session whose Step is FAILED_PRECONDITION.
    let (ended, aref) = new_session(
        &mut c,
        pb::ResetRequest { scenario: Some(pb::Scenario { max_steps: Some(1), ..Default::default() }), ..reset_request("ieee9", 2) },
    )
    .await;
    c.step(pb::StepRequest { session_id: ended.clone(), action: aref.clone() }).await.unwrap();
    c.delete_snapshot(pb::DeleteSnapshotRequest { snapshot_id: b.snapshot_id.clone() }).await.unwrap();
    let e = c.snapshot(pb::SnapshotRequest { session_id: ended }).await.unwrap().into_inner();
    let r = c.reset(pb::ResetRequest { snapshot_id: e.snapshot_id, ..Default::default() }).await.unwrap().into_inner();
    let s = c.step(pb::StepRequest { session_id: r.session_id, action: aref }).await.unwrap_err();
    assert_eq!(s.code(), Code::FailedPrecondition, "{}", s.message());

    let out = std::process::Command::new(env!("CARGO_BIN_EXE_gridsim-server"))
        .args(["--listen", "127.0.0.1:0", "--max-snapshots", "0"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--max-snapshots"), "{}", String::from_utf8_lossy(&out.stderr));
}
