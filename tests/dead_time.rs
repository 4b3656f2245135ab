//! A governor dead time (DEGOV's TD) keeps its history in a buffer sized when the simulation is
//! built: stepping through it does not allocate (counted with a global allocator wrapper), and
//! the engine torque reaches PMECH exactly TD late.

mod common;
mod counting_allocator;

use gridsim::dynamics::events::{Event, EventKind};
use gridsim::dynamics::{build, SimOptions};
use gridsim::io::dyr::{parse_dyr, DyrOptions};
use gridsim::io::raw::read_raw;

#[test]
fn a_dead_time_steps_without_allocating_and_delays_pmech() {
    counting_allocator::count_this_thread();
    let Some(dir) = common::require_data(&common::shared_dir().join("validation/psse/DEGOV"), "PSS/E DEGOV case") else { return };
    let net = read_raw(&dir.join("ThreeBusMulti.raw")).unwrap();
    // The DEGOV of the validation case with TD = 0.5 s instead of 0.
    let text = "101 'GENCLS' 1 0 0 /\n102 'GENCLS' 1 8 0.03 /\n102 'DEGOV' 1 0 0 0 18 12 5 0.2 0.5 2 -0.1 /\n";
    let dyr = parse_dyr(text, "degov_td.dyr", &DyrOptions::default()).unwrap();
    let dt = 1.0 / 240.0;
    let mut sim = build(&net, &dyr, SimOptions { dt, ..SimOptions::default() }).unwrap();
    let pmech0 = sim.unit_signals(102, "1").unwrap().pmech_mw;
    sim.schedule(&[Event { time: 1.0, kind: EventKind::TripBranch { from_bus: 101, to_bus: 102, circuit: "1".into() } }]);
    sim.run_until(1.1, |_| {}).unwrap();
    // Stepping a copy through the dead time: no allocation.
    let mut counted = sim.clone();
    let before = counting_allocator::allocations();
    for _ in 0..480 {
        counted.step().unwrap();
    }
    let during = counting_allocator::allocations() - before;
    assert_eq!(during, 0, "{during} allocations in 480 steps through a dead time");
    // The actuator moves from the trip on (t = 1 s); PMECH only from t = 1.5 s.
    let mut pmech = Vec::new();
    sim.run_until(3.0, |s| pmech.push((s.time(), s.unit_signals(102, "1").unwrap().pmech_mw))).unwrap();
    for &(t, p) in pmech.iter().filter(|(t, _)| *t < 1.5 - 1e-9) {
        assert!((p - pmech0).abs() < 1e-6, "t = {t}: {p} vs {pmech0}");
    }
    let late = pmech.iter().find(|(t, _)| *t > 2.0).unwrap();
    assert!((late.1 - pmech0).abs() > 1e-2, "{late:?} vs {pmech0}");
    // The same unit without the dead time: its PMECH has moved by t = 1.5 s.
    let text0 = text.replace(" 0.5 2 -0.1", " 0 2 -0.1");
    let mut undelayed =
        build(&net, &parse_dyr(&text0, "degov.dyr", &DyrOptions::default()).unwrap(), SimOptions { dt, ..SimOptions::default() }).unwrap();
    undelayed.schedule(&[Event { time: 1.0, kind: EventKind::TripBranch { from_bus: 101, to_bus: 102, circuit: "1".into() } }]);
    undelayed.run_until(1.4, |_| {}).unwrap();
    assert!((undelayed.unit_signals(102, "1").unwrap().pmech_mw - pmech0).abs() > 1e-3);
}
