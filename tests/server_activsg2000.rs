//! gridsim-server with `--case-dir ../shared/cases`: the Texas 2000-bus case (ACTIVSg2000, third
//! party, not in the repository) with the project's scenario `cases/ACTIVSg2000/scenario.toml`.
//!
//! Skipped (with a message) when the case files are missing, except under CI=true. While the
//! engine cannot simulate one of the case's models yet, the server must say so with
//! FAILED_PRECONDITION naming the model, and the test prints SKIPPED; any other error fails.
//! Also a snapshot round trip: a session reset from a mid-episode snapshot continues exactly like
//! the original.

use crate::common;
use crate::server_support;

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
    let b = c
        .reset(pb::ResetRequest { case: "ACTIVSg2000".into(), snapshot_id: snap.snapshot_id.clone(), ..Default::default() })
        .await
        .unwrap()
        .into_inner();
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

/// Observation values and reward of a Step, bit for bit.
fn bits(s: &pb::StepResponse) -> Vec<u64> {
    let mut v: Vec<u64> = s.observation.as_ref().unwrap().values.iter().map(|x| x.to_bits()).collect();
    v.push(s.reward.to_bits());
    v
}

/// `steps` Steps at the initial Vref of a `test230` episode (+230 Mvar at 7069 at 5 s) of `case`.
async fn test230_trace(
    c: &mut GridSimClient<tonic::transport::Channel>,
    case: &str,
    steps: usize,
) -> (pb::ResetResponse, Vec<pb::StepResponse>) {
    let r = c.reset(pb::ResetRequest { case: case.into(), seed: 1, preset: "test230".into(), ..Default::default() }).await;
    let r = r.unwrap_or_else(|s| panic!("Reset {case}: {s:?}")).into_inner();
    assert!(!r.terminated, "{case}: {}", r.termination_reason);
    let aref: Vec<f64> = r.action_bounds.iter().map(|b| b.initial_vref).collect();
    let mut out = Vec::new();
    for k in 0..steps {
        let s = c.step(pb::StepRequest { session_id: r.session_id.clone(), action: aref.clone() }).await.unwrap().into_inner();
        assert!(!s.terminated, "{case} step {k}: {:?}", s.info);
        out.push(s);
    }
    c.close_session(pb::CloseSessionRequest { session_id: r.session_id.clone() }).await.unwrap();
    (r, out)
}

/// The scenario file's `[variants.renewables]`: case `ACTIVSg2000-renewables` reads the folder's
/// DYR and then the project's renewables.dyr (built into the server; the folder has none). Its
/// episodes differ from the plain case's after the disturbance (the 98 renewable units respond),
/// and the plain case, reset before and after it, gives the same trajectory bit for bit (the two
/// cases share no warm-up state).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn activsg2000_with_renewables_is_a_case_of_its_own() {
    let Some(dir) = common::require_data(&common::activsg2000_dir(), "ACTIVSg2000 case folder") else { return };
    let case_dir = dir.parent().unwrap().to_str().unwrap().to_string();
    let server = TestServer::start(&["--case-dir", &case_dir]);
    let mut c = server.client().await;
    let (plain_r, plain) = test230_trace(&mut c, "ACTIVSg2000", 3).await;
    let t = std::time::Instant::now();
    let (ren_r, ren) = test230_trace(&mut c, "activsg2000-renewables", 3).await;
    println!(
        "renewables: first Reset {:.0} ms server-side, steps {:?} ms (plain: {:?} ms); total {:.1} s",
        ren_r.wall_ms,
        ren.iter().map(|s| s.info.as_ref().unwrap().wall_ms.round()).collect::<Vec<_>>(),
        plain.iter().map(|s| s.info.as_ref().unwrap().wall_ms.round()).collect::<Vec<_>>(),
        t.elapsed().as_secs_f64()
    );
    // Same scenario: the same observation layout, actions and disturbance.
    assert_eq!(ren_r.observation_labels, plain_r.observation_labels);
    assert_eq!(ren_r.action_bounds.iter().map(|b| b.bus).collect::<Vec<_>>(), [7099, 7310]);
    assert_eq!(ren_r.events, plain_r.events);
    // The renewable units' controls change the voltages after the step (README: by up to
    // 2.7e-4 pu at 7068), not the case: both stay within 1 % of each other.
    let mut max_diff: f64 = 0.0;
    for (p, r) in plain.iter().zip(&ren) {
        for (a, b) in p.observation.as_ref().unwrap().values.iter().zip(&r.observation.as_ref().unwrap().values) {
            max_diff = max_diff.max((a - b).abs());
        }
    }
    println!("max |V(renewables) - V(plain)| over 3 steps and 6 buses: {max_diff:.3e} pu");
    assert!(max_diff > 1e-5 && max_diff < 0.01, "{max_diff}");
    // A renewables step solves the network more often (the converters' current limits).
    let sol = |v: &[pb::StepResponse]| v.iter().map(|s| s.info.as_ref().unwrap().network_solutions).sum::<u64>();
    assert!(sol(&ren) > sol(&plain), "{} vs {}", sol(&ren), sol(&plain));
    // The plain case again (its warm-up cache hit): the same trajectory as before, bit for bit.
    let (_, again) = test230_trace(&mut c, "ACTIVSg2000", 3).await;
    assert_eq!(again.iter().map(bits).collect::<Vec<_>>(), plain.iter().map(bits).collect::<Vec<_>>());
    // Both are listed, with the same scenario and presets.
    let cases = c.list_cases(pb::ListCasesRequest {}).await.unwrap().into_inner().cases;
    let find = |n: &str| cases.iter().find(|k| k.name == n).unwrap_or_else(|| panic!("{n} not listed: {cases:?}")).clone();
    let (p, r) = (find("ACTIVSg2000"), find("ACTIVSg2000-renewables"));
    assert!(p.available && r.available, "{r:?}");
    assert_eq!((r.n_buses, r.n_generators, r.observation_size), (p.n_buses, p.n_generators, p.observation_size));
    assert_eq!(r.presets, p.presets);
    assert!(r.presets.contains(&"fault7413".to_string()));
}

/// A case folder's own renewables.dyr replaces the project's; a bad one makes only the variant
/// unavailable (FAILED_PRECONDITION naming its file:line, as `gridsim simulate --dyr A --dyr B`
/// does), and so does a second file that gives a unit a second machine model (naming both files).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_bad_second_dyr_is_refused_naming_its_file_and_line() {
    let Some(dir) = common::require_data(&common::activsg2000_dir(), "ACTIVSg2000 case folder") else { return };
    let root = std::env::temp_dir().join(format!("gridsim-variants-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let case = root.join("ACTIVSg2000");
    std::fs::create_dir_all(&case).unwrap();
    for f in ["ACTIVSg2000.RAW", "ACTIVSg2000.dyr"] {
        std::os::unix::fs::symlink(dir.join(f).canonicalize().unwrap(), case.join(f)).unwrap();
    }
    let project = common::repo_root().join("cases/ACTIVSg2000");
    // The project's file and a record for a unit the RAW does not have.
    let renewables = std::fs::read_to_string(project.join("renewables.dyr")).unwrap();
    let bad_line = renewables.lines().count() + 1;
    std::fs::write(
        case.join("renewables.dyr"),
        format!("{renewables}99999 'REGCA1' '1' 1 0.02 10 0.9 0.4 1.22 1.2 0.8 0.4 -1.3 0.02 0.7 99 -99 0.7 /\n"),
    )
    .unwrap();
    // A second GENROU for unit 1048 '1' (the case's DYR opens with its GENROU).
    let case_dyr = std::fs::read_to_string(dir.join("ACTIVSg2000.dyr")).unwrap();
    let genrou: Vec<&str> = case_dyr.lines().take_while(|l| !l.trim_start().starts_with("1049")).collect();
    assert!(genrou[0].contains("1048 'GENROU' 1"), "{}", genrou[0]);
    std::fs::write(case.join("dup.dyr"), format!("{}\n", genrou.join("\n"))).unwrap();
    let scenario = std::fs::read_to_string(project.join("scenario.toml")).unwrap();
    std::fs::write(case.join("scenario.toml"), format!("{scenario}\n[variants.dup]\ndyr = [\"dup.dyr\"]\n")).unwrap();

    let server = TestServer::start(&["--case-dir", root.to_str().unwrap()]);
    let mut c = server.client().await;
    let err = c.reset(reset_request("ACTIVSg2000-renewables", 0)).await.unwrap_err();
    assert_eq!(err.code(), Code::FailedPrecondition, "{err:?}");
    let at = format!("{}:{bad_line}", case.join("renewables.dyr").display());
    assert!(err.message().contains(&at) && err.message().contains("bus 99999"), "expected {at}: {}", err.message());
    let err = c.reset(reset_request("ACTIVSg2000-dup", 0)).await.unwrap_err();
    assert_eq!(err.code(), Code::FailedPrecondition, "{err:?}");
    let (dup, first) = (format!("{}:1", case.join("dup.dyr").display()), format!("{}:1", case.join("ACTIVSg2000.dyr").display()));
    assert!(err.message().contains(&dup) && err.message().contains(&first), "expected {dup} and {first}: {}", err.message());
    // The plain case of the folder serves.
    let r = c.reset(reset_request("ACTIVSg2000", 0)).await;
    assert!(r.is_ok(), "{r:?}");
    let _ = std::fs::remove_dir_all(&root);
}

/// A case folder of one's own (no third-party data needed: the 9-bus files split in three): the
/// scenario file's `dyr` list names the case's DYR files, `[variants.gov]` adds one. The variant
/// holds every record of ieee9.dyr in its order, so its episode is the embedded case's bit for
/// bit; the case without governors is not.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_case_folder_names_its_dyr_files_and_variants() {
    let root = std::env::temp_dir().join(format!("gridsim-dyr-list-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let case = root.join("nine");
    std::fs::create_dir_all(&case).unwrap();
    let ieee9 = common::repo_root().join("cases/ieee9");
    std::fs::copy(ieee9.join("ieee9.raw"), case.join("nine.raw")).unwrap();
    let dyr = std::fs::read_to_string(ieee9.join("ieee9.dyr")).unwrap();
    let records: Vec<&str> = dyr.split_inclusive('/').collect();
    let of = |models: &[&str]| records.iter().filter(|r| models.iter().any(|m| r.contains(m))).copied().collect::<String>();
    std::fs::write(case.join("machines.dyr"), of(&["'GENSAL'", "'GENROU'"])).unwrap();
    std::fs::write(case.join("exciters.dyr"), of(&["'IEEET1'"])).unwrap();
    std::fs::write(case.join("governors.dyr"), of(&["'IEESGO'"])).unwrap();
    let scenario = std::fs::read_to_string(ieee9.join("scenario.toml")).unwrap();
    std::fs::write(
        case.join("scenario.toml"),
        format!("dyr = [\"machines.dyr\", \"exciters.dyr\"]\n{scenario}\n[variants.gov]\ndyr = [\"governors.dyr\"]\n"),
    )
    .unwrap();
    let server = TestServer::start(&["--case-dir", case.to_str().unwrap()]);
    let mut c = server.client().await;
    let trace = |case: &'static str| {
        let mut c = c.clone();
        async move {
            let r = c
                .reset(pb::ResetRequest { case: case.into(), seed: 1, preset: "case4".into(), ..Default::default() })
                .await
                .unwrap()
                .into_inner();
            let aref: Vec<f64> = r.action_bounds.iter().map(|b| b.initial_vref).collect();
            let mut out = Vec::new();
            for _ in 0..3 {
                out.push(bits(
                    &c.step(pb::StepRequest { session_id: r.session_id.clone(), action: aref.clone() }).await.unwrap().into_inner(),
                ));
            }
            out
        }
    };
    let (embedded, gov, plain) = (trace("ieee9").await, trace("nine-gov").await, trace("nine").await);
    assert_eq!(gov, embedded, "the variant reads all three files");
    assert_ne!(plain, embedded, "without governors the episode differs");
    let cases = c.list_cases(pb::ListCasesRequest {}).await.unwrap().into_inner().cases;
    assert_eq!(
        cases.iter().map(|k| (k.name.as_str(), k.available)).collect::<Vec<_>>(),
        [("ieee9", true), ("nine", true), ("nine-gov", true)]
    );
    let _ = std::fs::remove_dir_all(&root);
}
