//! Scenario disturbances beyond load steps, end to end on the real gridsim-server: a bus fault
//! cleared by tripping a line (against `gridsim simulate` with the equivalent events TOML), branch
//! and generator trips, random contingencies drawn with the Reset seed, a fault that makes the
//! simulation diverge, and the INVALID_ARGUMENT / file:line errors of bad disturbances.

use crate::common;
use crate::server_support;

use std::collections::{BTreeSet, HashMap};

use server_support::*;
use tonic::Code;

/// Integration step of the 9-bus scenario (half a cycle).
const DT: f64 = 1.0 / 120.0;

fn scenario(disturbance: pb::disturbance::Kind) -> pb::Scenario {
    pb::Scenario { disturbance: Some(pb::Disturbance { kind: Some(disturbance) }), ..Default::default() }
}

fn request(seed: u64, preset: &str, scenario: Option<pb::Scenario>) -> pb::ResetRequest {
    pb::ResetRequest { case: "ieee9".into(), seed, preset: preset.into(), scenario, ..Default::default() }
}

fn branch(from_bus: u32, to_bus: u32) -> pb::BranchTrip {
    pb::BranchTrip { from_bus, to_bus, circuit: "1".into(), time_s: None }
}

fn bus_fault(bus: u32, clearing_time_s: f64) -> pb::BusFault {
    pb::BusFault { bus, clearing_time_s, ..Default::default() }
}

/// Bus number -> vm, and (bus, id) -> machine state, of an Observe.
struct State {
    time: f64,
    vm: HashMap<u32, f64>,
    machines: HashMap<u32, pb::MachineState>,
}

async fn observe(c: &mut GridSimClient<tonic::transport::Channel>, session: &str) -> State {
    let o = c.observe(pb::ObserveRequest { session_id: session.into() }).await.unwrap().into_inner();
    State {
        time: o.time_s,
        vm: o.bus_voltages.iter().map(|b| (b.bus, b.vm_pu)).collect(),
        machines: o.machines.into_iter().map(|m| (m.bus, m)).collect(),
    }
}

async fn step(c: &mut GridSimClient<tonic::transport::Channel>, session: &str, action: &[f64]) -> pb::StepResponse {
    c.step(pb::StepRequest { session_id: session.into(), action: action.to_vec() }).await.unwrap().into_inner()
}

/// The events TOML form of an episode event (`gridsim simulate --events`).
fn event_toml(e: &pb::DisturbanceEvent, time: f64) -> String {
    let mut s = format!("[[event]]\ntime = {time:?}\nkind = \"{}\"\n", e.kind);
    match e.kind.as_str() {
        "bus_fault" => s += &format!("bus = {}\nr = {:?}\nx = {:?}\n", e.bus, e.r_pu, e.x_pu),
        "clear_fault" => s += &format!("bus = {}\n", e.bus),
        "trip_branch" => s += &format!("from_bus = {}\nto_bus = {}\ncircuit = \"{}\"\n", e.from_bus, e.to_bus, e.circuit),
        "trip_generator" => s += &format!("bus = {}\nid = \"{}\"\n", e.bus, e.id),
        "change_load" => s += &format!("bus = {}\ndelta_p_mw = {:?}\ndelta_q_mvar = {:?}\n", e.bus, e.delta_p_mw, e.delta_q_mvar),
        other => panic!("unexpected event kind {other}"),
    }
    s + "\n"
}

/// The fault preset on ieee9 (bolted fault at bus 7 at 5 s, cleared after 5 cycles by opening
/// line 5-7), observed every 4 integration steps: the voltage at bus 7 collapses during the fault
/// and recovers after the clearing, and every bus voltage and generator 2's angle, speed and
/// power agree with `gridsim simulate` given the episode's events (and the Vref the episode sets
/// at t = 0 and at each agent step) to the CSV's 8 decimals.
#[tokio::test]
async fn fault_cleared_by_a_line_trip_matches_gridsim_simulate() {
    let server = TestServer::start(&[]);
    let mut c = server.client().await;
    let agent_step = 4.0 * DT;
    let steps = 60; // 2 s after the warm-up
    let sc = pb::Scenario { agent_step_s: Some(agent_step), max_steps: Some(steps), ..Default::default() };
    let r = c.reset(request(0, "fault7", Some(sc))).await.unwrap().into_inner();
    assert!(!r.terminated, "{}", r.termination_reason);
    let kinds: Vec<(String, u32)> = r.events.iter().map(|e| (e.kind.clone(), e.bus)).collect();
    assert_eq!(kinds, [("bus_fault".to_string(), 7), ("clear_fault".to_string(), 7), ("trip_branch".to_string(), 0)]);
    assert_eq!(r.events[0].time_s, 5.0);
    assert!((r.events[1].time_s - (5.0 + 5.0 / 60.0)).abs() < 1e-12 && r.events[2].time_s == r.events[1].time_s);
    assert_eq!((r.events[2].from_bus, r.events[2].to_bus, r.events[2].circuit.as_str()), (5, 7, "1"));
    assert!(r.disturbances.is_empty(), "no load change in a fault episode");
    let Some(pb::disturbance::Kind::BusFault(f)) = r.scenario.as_ref().unwrap().disturbance.as_ref().unwrap().kind.clone() else {
        panic!("the scenario in force is the fault")
    };
    assert_eq!((f.bus, f.time_s, f.trip_branch.as_ref().map(|b| (b.from_bus, b.to_bus))), (7, Some(5.0), Some((5, 7))));
    let aref: Vec<f64> = r.action_bounds.iter().map(|b| b.initial_vref).collect();
    let gens: Vec<(u32, String)> = r.action_bounds.iter().map(|b| (b.bus, b.id.clone())).collect();

    // The episode, with the times at which each step (and so each Vref setting) started.
    let mut starts = vec![r.observation.as_ref().unwrap().time_s];
    let mut states = Vec::new();
    for k in 0..steps {
        let s = step(&mut c, &r.session_id, &aref).await;
        assert!(!s.terminated, "step {k}: {:?}", s.info);
        starts.push(s.info.as_ref().unwrap().time_s);
        states.push(observe(&mut c, &r.session_id).await);
    }
    starts.pop();

    // The dip during the fault and the recovery after it.
    let v7 = |t: f64| states.iter().find(|s| (s.time - t).abs() < 1e-6).unwrap().vm[&7];
    assert!(
        v7(5.0 + agent_step) < 0.01 && v7(5.0 + 2.0 * agent_step) < 0.01,
        "bolted fault: V7 {} {}",
        v7(5.0 + agent_step),
        v7(5.0 + 2.0 * agent_step)
    );
    let after = v7(5.0 + 3.0 * agent_step);
    assert!(after > 0.7, "cleared at 5.083 s: V7 at 5.1 s = {after}");
    let last = states.last().unwrap();
    assert!(last.vm[&7] > 0.95 && last.vm[&7] < 1.1, "V7 recovers: {}", last.vm[&7]);

    // The same disturbance through the CLI: the episode's events, the Vref set at t = 0 and at
    // each step's start (1e-10 s later, so that they sort after the disturbance events of the same
    // instant, the order in which the episode applies them).
    let dir = std::env::temp_dir().join(format!("gridsim-disturb-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut toml = String::new();
    for e in &r.events {
        toml += &event_toml(e, e.time_s);
    }
    for t in std::iter::once(0.0).chain(starts.iter().map(|t| t + 1e-10)) {
        for ((bus, id), a) in gens.iter().zip(&aref) {
            toml += &format!("[[event]]\ntime = {t:?}\nkind = \"set_vref\"\nbus = {bus}\nid = \"{id}\"\nvalue = {a:?}\n\n");
        }
    }
    let events = dir.join("events.toml");
    std::fs::write(&events, toml).unwrap();
    let csv = dir.join("out.csv");
    let root = common::repo_root();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_gridsim"))
        .args([
            "simulate",
            "--raw",
            root.join("cases/ieee9/ieee9.raw").to_str().unwrap(),
            "--dyr",
            root.join("cases/ieee9/ieee9.dyr").to_str().unwrap(),
        ])
        .args(["--events", events.to_str().unwrap(), "--t-end", &format!("{}", 5.0 + steps as f64 * agent_step)])
        // The server's episodes integrate as the CLI by default (scenario::STUDY_INTEGRATION).
        .args(["--integration", "ab2"])
        .args([
            "--channel",
            "vm:*",
            "--channel",
            "angle:2:1",
            "--channel",
            "speed:2:1",
            "--channel",
            "pelec:2:1",
            "--out",
            csv.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "gridsim simulate: {}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let fields: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let rows: Vec<Vec<f64>> = fields.iter().map(|f| f.iter().map(|x| x.parse().unwrap()).collect()).collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name} in {header:?}"));
    // Before the fault the CLI's bus 7 is at its power-flow voltage.
    assert!((rows[599][col("vm:7")] - 1.0258).abs() < 1e-3, "{}", rows[599][col("vm:7")]);
    let mut worst: f64 = 0.0;
    let mut compared = 0;
    for s in &states {
        let k = (s.time / DT).round() as usize;
        let (row, text) = (&rows[k], &fields[k]);
        assert!((row[0] - s.time).abs() < 1e-6, "row at {} for the step at {}", row[0], s.time);
        let g2 = &s.machines[&2];
        let mut pairs: Vec<(String, f64, f64)> = s.vm.iter().map(|(b, v)| (format!("vm:{b}"), row[col(&format!("vm:{b}"))], *v)).collect();
        pairs.push(("angle:2:1".into(), row[col("angle:2:1")], g2.angle_deg));
        pairs.push(("speed:2:1".into(), row[col("speed:2:1")], g2.speed_dev_pu));
        pairs.push(("pelec:2:1".into(), row[col("pelec:2:1")], g2.p_mw));
        for (name, cli, server) in pairs {
            let d = (cli - server).abs();
            worst = worst.max(d);
            assert!(d < 1e-8, "t = {:.4} s {name}: simulate {cli} vs server {server} (diff {d:e})", s.time);
            // The same engine path: the server's value printed as the CLI prints it is the CLI's text.
            assert_eq!(format!("{server:.8}"), text[col(&name)], "t = {:.4} s {name}", s.time);
            compared += 1;
        }
    }
    println!("fault7: {} steps, {compared} values compared: each prints as the CLI's CSV (8 decimals); largest |simulate - server| = {worst:.2e}", states.len());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A branch trip moves the voltages and the generators' powers away from the undisturbed
/// episode's; a generator trip takes its unit's power to 0 and the others pick it up while the
/// frequency falls.
#[tokio::test]
async fn branch_and_generator_trips_change_the_flows() {
    use pb::disturbance::Kind;
    let server = TestServer::start(&[]);
    let c = server.client().await;
    let sc = |k: Kind| Some(pb::Scenario { max_steps: Some(5), ..scenario(k) });
    let run = |req: pb::ResetRequest| {
        let mut c = c.clone();
        async move {
            let r = c.reset(req).await.unwrap().into_inner();
            let aref: Vec<f64> = r.action_bounds.iter().map(|b| b.initial_vref).collect();
            for _ in 0..3 {
                assert!(!step(&mut c, &r.session_id, &aref).await.terminated);
            }
            (r.events, observe(&mut c, &r.session_id).await)
        }
    };
    let (_, base) = run(request(0, "undisturbed", None)).await;
    let (ev, trip) = run(request(0, "", sc(Kind::BranchTrip(pb::BranchTrip { time_s: Some(5.5), ..branch(4, 5) })))).await;
    assert_eq!((ev.len(), ev[0].kind.as_str(), ev[0].time_s), (1, "trip_branch", 5.5));
    // Bus 5 is now fed through line 5-7 only: its voltage drops; generator 1 (at bus 4's end)
    // and generator 2 share the load differently.
    let dv5 = base.vm[&5] - trip.vm[&5];
    assert!(dv5 > 0.01, "V5 {} -> {}", base.vm[&5], trip.vm[&5]);
    let dp1 = trip.machines[&1].p_mw - base.machines[&1].p_mw;
    assert!(dp1.abs() > 0.5, "P1 {} -> {}", base.machines[&1].p_mw, trip.machines[&1].p_mw);
    println!(
        "trip 4-5: V5 {:.4} -> {:.4} pu, P1 {:.2} -> {:.2} MW",
        base.vm[&5], trip.vm[&5], base.machines[&1].p_mw, trip.machines[&1].p_mw
    );

    let (ev, gtrip) = run(request(0, "", sc(Kind::GeneratorTrip(pb::GeneratorTrip { bus: 3, id: String::new(), time_s: None })))).await;
    assert_eq!((ev.len(), ev[0].kind.as_str(), ev[0].bus, ev[0].id.as_str(), ev[0].time_s), (1, "trip_generator", 3, "1", 5.0));
    assert_eq!(gtrip.machines[&3].p_mw, 0.0, "the tripped unit injects nothing");
    let p12 = |s: &State| s.machines[&1].p_mw + s.machines[&2].p_mw;
    assert!(p12(&gtrip) > p12(&base) + 50.0, "generators 1 and 2 pick up the 85 MW: {} -> {}", p12(&base), p12(&gtrip));
    assert!(gtrip.machines[&1].speed_dev_pu < -1e-4, "the frequency falls: {}", gtrip.machines[&1].speed_dev_pu);
    println!("trip gen 3: P1+P2 {:.1} -> {:.1} MW, speed dev {:.2e} pu", p12(&base), p12(&gtrip), gtrip.machines[&1].speed_dev_pu);
}

/// The N-1 preset draws one line per episode with the Reset seed: the same seed the same line,
/// different seeds different lines (all six over 40 seeds); weights steer the draw.
#[tokio::test]
async fn random_contingencies_are_drawn_with_the_seed() {
    let server = TestServer::start(&[]);
    let mut c = server.client().await;
    let drawn = |r: &pb::ResetResponse| {
        assert_eq!(r.events.len(), 1, "{:?}", r.events);
        let e = &r.events[0];
        assert_eq!((e.kind.as_str(), e.time_s), ("trip_branch", 5.0));
        (e.from_bus, e.to_bus)
    };
    let mut seen = BTreeSet::new();
    let mut by_seed = Vec::new();
    for seed in 0..40 {
        let r = c.reset(request(seed, "n1_lines", None)).await.unwrap().into_inner();
        assert!(!r.terminated, "seed {seed}: {}", r.termination_reason);
        let d = drawn(&r);
        c.close_session(pb::CloseSessionRequest { session_id: r.session_id }).await.unwrap();
        seen.insert(d);
        by_seed.push(d);
    }
    assert_eq!(seen.len(), 6, "every line of the list is drawn over 40 seeds: {seen:?}");
    for seed in [0, 7, 39] {
        let r = c.reset(request(seed, "n1_lines", None)).await.unwrap().into_inner();
        assert_eq!(drawn(&r), by_seed[seed as usize], "seed {seed} draws the same line again");
        // The episode runs (an N-1 line trip of the 9-bus case is survivable).
        let aref: Vec<f64> = r.action_bounds.iter().map(|b| b.initial_vref).collect();
        assert!(!step(&mut c, &r.session_id, &aref).await.terminated);
        c.close_session(pb::CloseSessionRequest { session_id: r.session_id }).await.unwrap();
    }
    // Weights: only the third (5-7) can be drawn.
    let list: Vec<pb::Contingency> = [(4, 5), (5, 7), (6, 9)]
        .iter()
        .map(|&(f, t)| pb::Contingency { kind: Some(pb::contingency::Kind::BranchTrip(branch(f, t))) })
        .chain([pb::Contingency { kind: Some(pb::contingency::Kind::BusFault(bus_fault(8, 0.05))) }])
        .collect();
    for seed in 0..10 {
        let rc = pb::RandomContingency { contingencies: list.clone(), weights: vec![0.0, 2.5, 0.0, 0.0] };
        let r = c.reset(request(seed, "", Some(scenario(pb::disturbance::Kind::RandomContingency(rc))))).await.unwrap().into_inner();
        assert_eq!(drawn(&r), (5, 7));
        c.close_session(pb::CloseSessionRequest { session_id: r.session_id }).await.unwrap();
    }
    let rc = pb::RandomContingency { contingencies: list.clone(), weights: vec![0.0, 0.0, 0.0, 1.0] };
    let r = c.reset(request(3, "", Some(scenario(pb::disturbance::Kind::RandomContingency(rc))))).await.unwrap().into_inner();
    assert_eq!(r.events.iter().map(|e| e.kind.as_str()).collect::<Vec<_>>(), ["bus_fault", "clear_fault"]);
    assert!((r.events[1].time_s - 5.05).abs() < 1e-12);
}

/// A fault held for 2 s makes generator 2 lose synchronism: the step in which the simulation
/// diverges is terminated with the divergence penalty (no error, no crash), and the server goes on.
#[tokio::test]
async fn a_fault_that_diverges_ends_the_episode_with_the_penalty() {
    let server = TestServer::start(&[]);
    let mut c = server.client().await;
    let r = c.reset(request(0, "", Some(scenario(pb::disturbance::Kind::BusFault(bus_fault(7, 2.0)))))).await.unwrap().into_inner();
    assert!(!r.terminated);
    let aref: Vec<f64> = r.action_bounds.iter().map(|b| b.initial_vref).collect();
    let mut end = None;
    for _ in 0..50 {
        let s = step(&mut c, &r.session_id, &aref).await;
        if s.terminated {
            end = Some(s);
            break;
        }
    }
    let s = end.expect("a 2 s bolted fault at bus 7 diverges");
    assert_eq!(s.reward, -1000.0);
    let info = s.info.unwrap();
    assert!(info.termination_reason.contains("diverged"), "{}", info.termination_reason);
    println!("2 s fault at bus 7: terminated at t = {:.2} s: {}", info.time_s, info.termination_reason);
    assert!(s.observation.unwrap().values.iter().all(|v| v.is_finite()));
    let again = c.step(pb::StepRequest { session_id: r.session_id.clone(), action: aref.clone() }).await;
    assert_eq!(again.unwrap_err().code(), Code::FailedPrecondition);
    reset_ieee9(&mut c, 1).await;
}

/// Bad disturbances: INVALID_ARGUMENT naming the field.
#[tokio::test]
async fn bad_disturbances_are_invalid_arguments_naming_the_field() {
    use pb::disturbance::Kind;
    let server = TestServer::start(&[]);
    let mut c = server.client().await;
    let bt = |f: u32, t: u32, ckt: &str| pb::Contingency {
        kind: Some(pb::contingency::Kind::BranchTrip(pb::BranchTrip { circuit: ckt.into(), ..branch(f, t) })),
    };
    let rc =
        |contingencies: Vec<pb::Contingency>, weights: Vec<f64>| Kind::RandomContingency(pb::RandomContingency { contingencies, weights });
    let cases: Vec<(Kind, &str)> = vec![
        (Kind::BusFault(bus_fault(99, 0.1)), "disturbance.bus_fault.bus = 99"),
        (Kind::BusFault(bus_fault(7, -0.1)), "disturbance.bus_fault.clearing_time_s = -0.1"),
        (Kind::BusFault(bus_fault(7, 0.0)), "disturbance.bus_fault.clearing_time_s = 0"),
        (Kind::BusFault(bus_fault(7, f64::NAN)), "disturbance.bus_fault.clearing_time_s"),
        (Kind::BusFault(pb::BusFault { x_pu: -0.01, ..bus_fault(7, 0.1) }), "disturbance.bus_fault.x_pu = -0.01"),
        (Kind::BusFault(pb::BusFault { r_pu: f64::INFINITY, ..bus_fault(7, 0.1) }), "disturbance.bus_fault.r_pu = inf"),
        (Kind::BusFault(pb::BusFault { time_s: Some(-1.0), ..bus_fault(7, 0.1) }), "disturbance.bus_fault.time_s = -1"),
        (
            Kind::BusFault(pb::BusFault {
                trip_branch: Some(pb::BranchRef { from_bus: 5, to_bus: 9, circuit: String::new() }),
                ..bus_fault(7, 0.1)
            }),
            "disturbance.bus_fault.trip_branch: no branch 5-9 circuit 1",
        ),
        (Kind::BranchTrip(pb::BranchTrip { circuit: "2".into(), ..branch(4, 5) }), "disturbance.branch_trip: no branch 4-5 circuit 2"),
        (Kind::BranchTrip(branch(4, 99)), "disturbance.branch_trip: no branch 4-99"),
        (
            Kind::GeneratorTrip(pb::GeneratorTrip { bus: 3, id: "2".into(), time_s: None }),
            "disturbance.generator_trip: no generator at bus 3 id 2",
        ),
        (
            Kind::GeneratorTrip(pb::GeneratorTrip { bus: 5, id: String::new(), time_s: None }),
            "disturbance.generator_trip: no generator at bus 5 id 1",
        ),
        (rc(vec![], vec![]), "disturbance.random_contingency.contingencies is empty"),
        (
            rc(vec![bt(4, 5, "1"), bt(4, 5, "9")], vec![]),
            "disturbance.random_contingency.contingencies[1].branch_trip: no branch 4-5 circuit 9",
        ),
        (
            rc(vec![bt(4, 5, "1"), pb::Contingency { kind: None }], vec![]),
            "scenario.disturbance.random_contingency.contingencies[1]: set one of",
        ),
        (rc(vec![bt(4, 5, "1"), bt(5, 7, "1")], vec![1.0]), "disturbance.random_contingency.weights has 1 values for 2"),
        (rc(vec![bt(4, 5, "1"), bt(5, 7, "1")], vec![1.0, -1.0]), "disturbance.random_contingency.weights[1] = -1"),
        (rc(vec![bt(4, 5, "1"), bt(5, 7, "1")], vec![0.0, 0.0]), "disturbance.random_contingency.weights: at least one"),
    ];
    for (kind, field) in cases {
        let e = c.reset(request(0, "", Some(scenario(kind.clone())))).await.expect_err("a bad disturbance is refused");
        assert_eq!(e.code(), Code::InvalidArgument, "{kind:?}: {}", e.message());
        assert!(e.message().contains(field), "{kind:?}: the message names '{field}': {}", e.message());
        let reason = e.metadata().get("gridsim-error-reason").map(|v| v.to_str().unwrap().to_string()).unwrap_or_default();
        assert!(reason == "INVALID_SCENARIO" || reason == "INVALID_ARGUMENT", "{reason}");
        if reason == "INVALID_SCENARIO" {
            // The field the message starts with, for a client to branch on without parsing it.
            let named = e.metadata().get("gridsim-error-field").map(|v| v.to_str().unwrap().to_string()).unwrap_or_default();
            assert!(
                named.starts_with("disturbance.") && field.starts_with(&named),
                "{kind:?}: gridsim-error-field '{named}' for '{field}'"
            );
        }
    }
    // The server is unharmed.
    reset_ieee9(&mut c, 0).await;
}

/// A scenario file with a bad disturbance in a preset: the case does not load, and the message
/// names the file, the line of the offending key and the field.
#[tokio::test]
async fn a_bad_disturbance_in_a_scenario_file_names_its_line() {
    let root = std::env::temp_dir().join(format!("gridsim-disturb-toml-{}", std::process::id()));
    let ieee9 = common::repo_root().join("cases/ieee9");
    let base = std::fs::read_to_string(ieee9.join("scenario.toml")).unwrap();
    let bad = [
        (
            "[presets.bad.disturbance]\nkind = \"bus_fault\"\nbus = 7\nclearing_time_s = -0.05\n",
            4,
            "preset bad: disturbance.bus_fault.clearing_time_s = -0.05",
        ),
        (
            "[presets.bad.disturbance]\nkind = \"bus_fault\"\nbus = 42\nclearing_time_s = 0.05\n",
            3,
            "preset bad: disturbance.bus_fault.bus = 42",
        ),
        (
            "[presets.bad.disturbance]\nkind = \"generator_trip\"\nbus = 3\nid = \"7\"\n",
            1,
            "preset bad: disturbance.generator_trip: no generator at bus 3 id 7",
        ),
        (
            "[presets.bad.disturbance]\nkind = \"random_contingency\"\ncontingencies = []\n",
            3,
            "preset bad: disturbance.random_contingency.contingencies is empty",
        ),
    ];
    for (k, (text, offset, field)) in bad.iter().enumerate() {
        let dir = root.join(format!("Bad{k}"));
        std::fs::create_dir_all(&dir).unwrap();
        for f in ["ieee9.raw", "ieee9.dyr"] {
            std::fs::copy(ieee9.join(f), dir.join(f)).unwrap();
        }
        let toml = format!("{base}\n{text}");
        let header = toml.lines().position(|l| l == "[presets.bad.disturbance]").unwrap() + 1;
        std::fs::write(dir.join("scenario.toml"), &toml).unwrap();
        let server = TestServer::start(&["--case-dir", dir.parent().unwrap().to_str().unwrap()]);
        let mut c = server.client().await;
        let e = c.reset(pb::ResetRequest { case: format!("Bad{k}"), ..Default::default() }).await.expect_err("the case does not load");
        assert_eq!(e.code(), Code::FailedPrecondition, "{}", e.message());
        let at = format!("{}:{}: {field}", dir.join("scenario.toml").display(), header + offset - 1);
        assert!(e.message().contains(&at), "expected '{at}' in: {}", e.message());
        drop(server);
        let _ = std::fs::remove_dir_all(&dir);
    }
    let _ = std::fs::remove_dir_all(&root);
}

/// The 2000-bus presets: the fault at 7413 cleared by opening one of its double lines, and the
/// N-1 list near El Campo, run on the real case (skipped without the third-party files).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn activsg2000_fault_and_n1_presets_run() {
    let Some(dir) = common::require_data(&common::activsg2000_dir(), "ACTIVSg2000 case folder") else { return };
    let server = TestServer::start(&["--case-dir", dir.parent().unwrap().to_str().unwrap()]);
    let mut c = server.client().await;
    let req = |preset: &str, seed: u64| pb::ResetRequest { case: "ACTIVSg2000".into(), seed, preset: preset.into(), ..Default::default() };
    let r = match c.reset(req("fault7413", 0)).await {
        Ok(r) => r.into_inner(),
        Err(s) if s.code() == Code::FailedPrecondition && s.message().contains("cannot be simulated yet") => {
            println!("SKIPPED: {}", s.message());
            return;
        }
        Err(s) => panic!("Reset ACTIVSg2000 fault7413: {s:?}"),
    };
    assert_eq!(r.events.iter().map(|e| e.kind.as_str()).collect::<Vec<_>>(), ["bus_fault", "clear_fault", "trip_branch"]);
    let dip = r.observation.as_ref().unwrap().values[3]; // 7413, faulted at the end of the warm-up
    assert!(dip < 0.05, "V7413 during the bolted fault: {dip}");
    let aref: Vec<f64> = r.action_bounds.iter().map(|b| b.initial_vref).collect();
    let mut v = 0.0;
    for k in 0..3 {
        let s = step(&mut c, &r.session_id, &aref).await;
        assert!(!s.terminated, "step {k}: {:?}", s.info);
        v = s.observation.unwrap().values[3];
    }
    assert!(v > 0.9, "V7413 recovers after the clearing: {v}");
    println!("ACTIVSg2000 fault7413: V7413 {dip:.4} pu during the fault, {v:.4} pu 3 s later");
    let mut seen = BTreeSet::new();
    for seed in 0..4 {
        let r = c.reset(req("n1_el_campo", seed)).await.unwrap().into_inner();
        assert_eq!(r.events.len(), 1);
        seen.insert((r.events[0].from_bus, r.events[0].to_bus, r.events[0].circuit.clone()));
        let s = step(&mut c, &r.session_id, &aref).await;
        assert!(!s.terminated, "seed {seed}: {:?}", s.info);
    }
    assert!(seen.len() >= 2, "{seen:?}");
}
