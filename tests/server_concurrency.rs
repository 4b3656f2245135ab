//! gridsim-server under concurrency: 32 sessions stepping at once (one of them diverging), and a
//! client that disconnects mid-episode while others keep stepping (its session is reaped).

use crate::server_support;

use server_support::*;
use tonic::Code;

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn thirty_two_sessions_step_concurrently() {
    let server = TestServer::start(&["--max-sessions", "40"]);
    let base = server.client().await;
    let mut tasks = Vec::new();
    for k in 0..32u64 {
        let mut c = base.clone();
        tasks.push(tokio::spawn(async move {
            let seed = k % 4;
            let mut req = reset_request("ieee9", seed);
            if k == 31 {
                // This one collapses; the others must not notice.
                req.scenario = Some(pb::Scenario {
                    disturbance: Some(pb::Disturbance {
                        kind: Some(pb::disturbance::Kind::Schedule(pb::LoadSchedule {
                            changes: vec![pb::LoadChange { time_s: 8.0, bus: 5, delta_p_mw: 5000.0, delta_q_mvar: 5000.0 }],
                        })),
                    }),
                    ..Default::default()
                });
            }
            let r = c.reset(req).await.expect("reset").into_inner();
            let aref: Vec<f64> = r.action_bounds.iter().map(|b| b.initial_vref).collect();
            let mut trace = Vec::new();
            let mut ended = (false, false);
            for _ in 0..50 {
                let s =
                    c.step(pb::StepRequest { session_id: r.session_id.clone(), action: aref.clone() }).await.expect("step").into_inner();
                trace.push(s.reward);
                if s.terminated || s.truncated {
                    ended = (s.terminated, s.truncated);
                    break;
                }
            }
            c.close_session(pb::CloseSessionRequest { session_id: r.session_id }).await.expect("close");
            (k, seed, ended, trace)
        }));
    }
    let mut by_seed: std::collections::HashMap<u64, Vec<f64>> = Default::default();
    for t in tasks {
        let (k, seed, (terminated, truncated), trace) = t.await.unwrap();
        if k == 31 {
            assert!(terminated && !truncated, "session 31 diverges");
            continue;
        }
        assert!(truncated && !terminated && trace.len() == 50, "session {k}");
        // Sessions with the same seed and actions agree exactly, whatever ran beside them.
        let first = by_seed.entry(seed).or_insert_with(|| trace.clone());
        assert_eq!(*first, trace, "session {k} (seed {seed})");
    }
    assert_eq!(by_seed.len(), 4);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_that_disconnects_mid_episode_is_reaped() {
    let server = TestServer::start(&["--session-idle-timeout", "1"]);
    // Client A on its own connection: reset, three steps, then gone.
    let a_id = {
        let mut a = server.client().await;
        let (id, aref) = reset_ieee9(&mut a, 5).await;
        for _ in 0..3 {
            a.step(pb::StepRequest { session_id: id.clone(), action: aref.clone() }).await.unwrap();
        }
        id
    };
    // Client B keeps stepping meanwhile (on a new connection) and is never disturbed.
    let mut b = server.client().await;
    let (b_id, aref) = reset_ieee9(&mut b, 6).await;
    let mut steps = 0;
    let mut reaped = false;
    // Bounded: the reaper runs every 0.25 s with a 1 s timeout; give it up to 60 s of wall time.
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while std::time::Instant::now() < deadline {
        if steps == 50 {
            let r = b.reset(pb::ResetRequest { session_id: b_id.clone(), seed: 6, ..Default::default() }).await.unwrap();
            assert_eq!(r.into_inner().session_id, b_id);
            steps = 0;
        }
        b.step(pb::StepRequest { session_id: b_id.clone(), action: aref.clone() }).await.expect("B keeps working");
        steps += 1;
        // ListCases does not touch sessions (Observe would keep A alive).
        let live = b.list_cases(pb::ListCasesRequest {}).await.unwrap().into_inner().sessions;
        if live == 1 {
            reaped = true;
            break;
        }
        assert_eq!(live, 2);
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
    }
    assert!(reaped, "A's session was not reaped");
    let s = b.observe(pb::ObserveRequest { session_id: a_id.clone() }).await.unwrap_err();
    assert_eq!(s.code(), Code::NotFound);
    // B is still there.
    b.observe(pb::ObserveRequest { session_id: b_id }).await.unwrap();
}
