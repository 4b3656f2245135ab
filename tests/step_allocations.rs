//! The integration step loop does not allocate: counted with a global allocator wrapper.

mod common;
mod counting_allocator;

use gridsim::dynamics::events::{Event, EventKind};
use gridsim::dynamics::{build, SimOptions};
use gridsim::io::dyr::{read_dyr, DyrOptions};
use gridsim::io::raw::read_raw;

/// One test only: the counter is global, and the harness allocates on its own thread when a
/// test ends (a second test would count those).
#[test]
fn stepping_does_not_allocate() {
    counting_allocator::count_this_thread();
    stepping_the_9_bus_case_does_not_allocate();
    stepping_a_case_with_renewable_units_does_not_allocate();
    stepping_a_der_a_unit_with_tripping_does_not_allocate();
}

fn stepping_the_9_bus_case_does_not_allocate() {
    let root = common::repo_root();
    let net = read_raw(&root.join("cases/ieee9/ieee9.raw")).unwrap();
    let dyr = read_dyr(&root.join("cases/ieee9/ieee9.dyr"), &DyrOptions::default()).unwrap();
    let mut sim = build(&net, &dyr, SimOptions::default()).unwrap();
    // Warm up past a load step (its refactorisation may size buffers once).
    sim.schedule(&[Event { time: 0.5, kind: EventKind::ChangeLoad { bus: 5, id: None, delta_p_mw: 0.0, delta_q_mvar: 90.0 } }]);
    sim.run_until(1.0, |_| {}).unwrap();
    let before = counting_allocator::allocations();
    for _ in 0..1200 {
        sim.step().unwrap();
    }
    let during = counting_allocator::allocations() - before;
    assert_eq!(during, 0, "{during} allocations in 1200 integration steps");
}

/// The same with converter-interfaced units (REGCA1/REECB1/REPCA1, current sources iterated with
/// the network solution) beside synchronous machines: the MultiGen validation case, after its
/// line trip.
fn stepping_a_case_with_renewable_units_does_not_allocate() {
    let Some(dir) = common::require_data(&common::shared_dir().join("validation/psse/MultiGen"), "PSS/E validation traces") else { return };
    let net = read_raw(&dir.join("FourBusMulti.raw")).unwrap();
    let dyr = read_dyr(&dir.join("FourBus_multigen.dyr"), &DyrOptions::default()).unwrap();
    let mut sim = build(&net, &dyr, SimOptions::default()).unwrap();
    sim.schedule(&[Event { time: 0.5, kind: EventKind::TripBranch { from_bus: 101, to_bus: 103, circuit: "1".into() } }]);
    sim.run_until(1.0, |_| {}).unwrap();
    let before = counting_allocator::allocations();
    for _ in 0..600 {
        sim.step().unwrap();
    }
    let during = counting_allocator::allocations() - before;
    assert_eq!(during, 0, "{during} allocations in 600 integration steps");
}

/// DER_A (DERA1) with voltage and frequency tripping on (discrete trip states updated at every
/// accepted step): the DERA validation case, after its line trip.
fn stepping_a_der_a_unit_with_tripping_does_not_allocate() {
    let Some(dir) = common::require_data(&common::shared_dir().join("validation/psse/DERA"), "PSS/E validation traces") else { return };
    let net = read_raw(&dir.join("ThreeBusMulti.raw")).unwrap();
    let dyr = read_dyr(&dir.join("ThreeBus_DERA1_FreqFlag0_psid.dyr"), &DyrOptions::default()).unwrap();
    let mut sim = build(&net, &dyr, SimOptions::default()).unwrap();
    sim.schedule(&[Event { time: 0.5, kind: EventKind::TripBranch { from_bus: 101, to_bus: 102, circuit: "1".into() } }]);
    sim.run_until(1.0, |_| {}).unwrap();
    let before = counting_allocator::allocations();
    for _ in 0..600 {
        sim.step().unwrap();
    }
    let during = counting_allocator::allocations() - before;
    assert_eq!(during, 0, "{during} allocations in 600 integration steps");
}
