//! gridsim-server with `--case-dir ../shared/cases`: the Texas 2000-bus case (ACTIVSg2000, third
//! party, not in the repository) with the project's scenario `cases/ACTIVSg2000/scenario.toml`.
//!
//! Skipped (with a message) when the case files are missing, except under CI=true. While the
//! engine cannot simulate one of the case's models yet, the server must say so with
//! FAILED_PRECONDITION naming the model, and the test prints SKIPPED; any other error fails.
//! Also a snapshot round trip: a session reset from a mid-episode snapshot continues exactly like
//! the original.

mod common;
mod server_support;

use server_support::*;
use tonic::Code;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn activsg2000_is_served_lazily_with_the_projects_scenario() {
    let Some(dir) = common::require_data(&common::activsg2000_dir(), "ACTIVSg2000 case folder") else { return };
    let case_dir = dir.parent().unwrap().to_str().unwrap().to_string();
    let server = TestServer::start(&["--case-dir", &case_dir]);
    let mut c = server.client().await;

    let t = std::time::Instant::now();
    let r = c.reset(reset_request("activsg2000", 1)).await;
    let r = match r {
        Ok(r) => r.into_inner(),
        Err(s) if s.code() == Code::FailedPrecondition && s.message().contains("cannot be simulated yet") => {
            println!("SKIPPED: the engine cannot simulate ACTIVSg2000 yet: {}", s.message());
            // The listing says the same, and the embedded case still works.
            let cases = c.list_cases(pb::ListCasesRequest {}).await.unwrap().into_inner().cases;
            let k = cases.iter().find(|k| k.name == "ACTIVSg2000").expect("listed");
            assert!(!k.available && k.unavailable_reason.contains("cannot be simulated yet"), "{k:?}");
            reset_ieee9(&mut c, 0).await;
            return;
        }
        Err(s) => panic!("Reset ACTIVSg2000: {s:?}"),
    };
    println!("first Reset (load + build + 5 s warm-up): {:.0} ms, server-side {:.0} ms", t.elapsed().as_secs_f64() * 1e3, r.wall_ms);
    assert_eq!(r.observation.as_ref().unwrap().values.len(), 6);
    assert_eq!(r.action_bounds.iter().map(|b| b.bus).collect::<Vec<_>>(), [7099, 7310]);
    let aref: Vec<f64> = r.action_bounds.iter().map(|b| b.initial_vref).collect();
    for k in 0..3 {
        let s = c.step(pb::StepRequest { session_id: r.session_id.clone(), action: aref.clone() }).await.unwrap().into_inner();
        assert!(!s.terminated, "step {k}: {:?}", s.info);
        println!("step {k}: {:.1} ms, reward {:.4}", s.info.unwrap().wall_ms, s.reward);
    }
    // A snapshot round trip: the copy continues exactly like the original (bit for bit).
    let snap = c.snapshot(pb::SnapshotRequest { session_id: r.session_id.clone() }).await.unwrap().into_inner();
    assert_eq!(snap.step, 3);
    println!("snapshot: {:.2} MiB (estimate)", snap.memory_bytes as f64 / (1024.0 * 1024.0));
    assert!(snap.memory_bytes > 1 << 20, "a 2000-bus episode holds more than 1 MiB: {}", snap.memory_bytes);
    let actions: Vec<Vec<f64>> = (0..2).map(|k| aref.iter().map(|a| a + 0.01 * (k + 1) as f64).collect()).collect();
    let trace = |s: pb::StepResponse| {
        let mut v: Vec<u64> = s.observation.unwrap().values.iter().map(|x| x.to_bits()).collect();
        v.push(s.reward.to_bits());
        v.push(s.info.unwrap().network_solutions);
        v
    };
    let mut original = Vec::new();
    for a in &actions {
        original.push(trace(c.step(pb::StepRequest { session_id: r.session_id.clone(), action: a.clone() }).await.unwrap().into_inner()));
    }
    let t = std::time::Instant::now();
    let b = c.reset(pb::ResetRequest { case: "ACTIVSg2000".into(), snapshot_id: snap.snapshot_id.clone(), ..Default::default() }).await.unwrap().into_inner();
    println!("Reset from the snapshot: {:.1} ms, server-side {:.1} ms", t.elapsed().as_secs_f64() * 1e3, b.wall_ms);
    assert_eq!(b.observation.as_ref().unwrap().step, 3);
    let mut branch = Vec::new();
    for a in &actions {
        branch.push(trace(c.step(pb::StepRequest { session_id: b.session_id.clone(), action: a.clone() }).await.unwrap().into_inner()));
    }
    assert_eq!(branch, original, "the session reset from the snapshot differs from the original");
    c.delete_snapshot(pb::DeleteSnapshotRequest { snapshot_id: snap.snapshot_id }).await.unwrap();
    c.close_session(pb::CloseSessionRequest { session_id: b.session_id }).await.unwrap();

    let o = c.observe(pb::ObserveRequest { session_id: r.session_id.clone() }).await.unwrap().into_inner();
    assert_eq!(o.bus_voltages.len(), 2000);
    let cases = c.list_cases(pb::ListCasesRequest {}).await.unwrap().into_inner().cases;
    let k = cases.iter().find(|k| k.name == "ACTIVSg2000").unwrap();
    assert!(k.available);
    assert_eq!((k.n_buses, k.n_actions, k.observation_size), (2000, 2, 6));
    // A second session shares the parsed case: its Reset skips the load.
    let t = std::time::Instant::now();
    let r2 = c.reset(reset_request("ACTIVSg2000", 2)).await.unwrap().into_inner();
    println!("second Reset: {:.0} ms, server-side {:.0} ms", t.elapsed().as_secs_f64() * 1e3, r2.wall_ms);
}
