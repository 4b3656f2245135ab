//! The Texas 2000-bus case (ACTIVSg2000) in the time domain, every DYR model included: a
//! no-disturbance run stays flat, and the study's reactive-load step at bus 7069 sags bus 7068,
//! which the AVRs pull back (further with the voltage references of 7099 and 7310 raised).
//!
//! Skipped with a message when the case is absent (`GRIDSIM_ACTIVSG2000_DIR`), a failure under
//! `CI=true`.

use crate::common;

use gridsim::dynamics::events::{Event, EventKind};
use gridsim::dynamics::{build, SimOptions, Simulation};
use gridsim::io::dyr::{read_dyr, DyrOptions};
use gridsim::io::raw::read_raw;

fn activsg2000() -> Option<Simulation> {
    let dir = common::require_data(&common::activsg2000_dir(), "ACTIVSg2000 case")?;
    let net = read_raw(&dir.join("ACTIVSg2000.RAW")).unwrap();
    let dyr = read_dyr(&dir.join("ACTIVSg2000.dyr"), &DyrOptions::default()).unwrap();
    Some(build(&net, &dyr, SimOptions::default()).unwrap())
}

fn vm(sim: &Simulation, bus: u32) -> f64 {
    sim.bus_voltages()[sim.network().bus_index(bus).unwrap()].norm()
}

#[test]
fn no_disturbance_run_stays_flat_for_20_s() {
    let Some(mut sim) = activsg2000() else { return };
    let r = &sim.init_report;
    assert!(r.network_mismatch_pu < 1e-8, "t = 0 mismatch {}", r.network_mismatch_pu);
    // The data's initial limit violations are all widened away (none left to pull a unit off
    // its initial point), and the fast EXAC2 exciters are sub-stepped.
    assert!(!r.limit_violations.is_empty());
    assert!(r.unresolved_violations.is_empty(), "{:?}", r.unresolved_violations);
    assert!(r.substepped_exciters.iter().any(|(bus, _, model, _)| *bus == 1079 && *model == "EXAC2"), "{:?}", r.substepped_exciters);
    assert_eq!(r.unmodelled_generators.len(), 98);
    // Every state starts at rest.
    let worst_dx = sim.state_derivatives().unwrap().into_iter().map(|d| d.dxdt.abs()).fold(0.0, f64::max);
    assert!(worst_dx < 1e-8, "largest initial derivative {worst_dx}");

    let v0: Vec<f64> = sim.bus_voltages().iter().map(|v| v.norm()).collect();
    let mut worst: f64 = 0.0;
    sim.run_until(20.0, |s| {
        for (a, b) in s.bus_voltages().iter().zip(&v0) {
            worst = worst.max((a.norm() - b).abs());
        }
    })
    .unwrap();
    println!("ACTIVSg2000 flat run: max |V - V0| over all buses and 20 s = {worst:.2e} pu");
    // Issue requirement 1e-4 pu, goal 1e-5 pu.
    assert!(worst < 1e-5, "drift {worst}");
}

/// Bus 7068's voltage through the study's disturbance (+230 Mvar at bus 7069 at t = 5 s, 55 s,
/// default (i, z) loads), optionally with VREF of 7099 and 7310 raised by `dv` at t = 6 s:
/// (V before, minimum, final).
fn reactive_step(mut sim: Simulation, dv: f64) -> (f64, f64, f64) {
    let mut events = vec![Event { time: 5.0, kind: EventKind::ChangeLoad { bus: 7069, id: None, delta_p_mw: 0.0, delta_q_mvar: 230.0 } }];
    if dv != 0.0 {
        for bus in [7099, 7310] {
            let vref = sim.unit_signals(bus, "1").unwrap().vref;
            events.push(Event { time: 6.0, kind: EventKind::SetVref { bus, id: "1".into(), value: vref + dv } });
        }
    }
    sim.schedule(&events);
    let v_before = vm(&sim, 7068);
    let mut v_min = f64::INFINITY;
    sim.run_until(55.0, |s| v_min = v_min.min(vm(s, 7068))).unwrap();
    (v_before, v_min, vm(&sim, 7068))
}

#[test]
fn reactive_load_step_at_7069_sags_7068_and_the_avrs_recover_it() {
    let (Some(plain), Some(raised)) = (activsg2000(), activsg2000()) else {
        return;
    };
    // The two 55 s runs in parallel (the simulation is Send).
    let (a, b) = std::thread::scope(|s| {
        let a = s.spawn(|| reactive_step(plain, 0.0));
        let b = s.spawn(|| reactive_step(raised, 0.05));
        (a.join().unwrap(), b.join().unwrap())
    });
    let (v0, v_min, v_end) = a;
    let (_, v_min_raised, v_end_raised) = b;
    println!("V7068: before {v0:.4}, min {v_min:.4}, final {v_end:.4}; with VREF(7099, 7310) + 0.05 at 6 s: min {v_min_raised:.4}, final {v_end_raised:.4}");
    // The step sags 7068 by a few percent...
    assert!(v0 - v_min > 0.02, "sag {}", v0 - v_min);
    // ...and the AVRs pull it back part of the way, to a new steady value below the initial one.
    assert!(v_end - v_min > 0.002, "recovery {}", v_end - v_min);
    assert!(v_end < v0);
    // Raising the two references (after the minimum) recovers it further.
    assert!((v_min_raised - v_min).abs() < 1e-9, "the raise comes after the minimum");
    assert!(v_end_raised - v_end > 0.002, "raised {v_end_raised} vs {v_end}");
}

/// The case with its renewable units modelled: ACTIVSg2000.dyr plus the project's
/// cases/ACTIVSg2000/renewables.dyr (REGCA1 + REECA1/REECB1 + REPCA1 for the 98 in-service
/// generators that have no machine model), merged as `gridsim simulate --dyr A --dyr B` does.
fn activsg2000_with_renewables() -> Option<Simulation> {
    let dir = common::require_data(&common::activsg2000_dir(), "ACTIVSg2000 case")?;
    let net = read_raw(&dir.join("ACTIVSg2000.RAW")).unwrap();
    let mut dyr = read_dyr(&dir.join("ACTIVSg2000.dyr"), &DyrOptions::default()).unwrap();
    let renewables = read_dyr(&common::repo_root().join("cases/ACTIVSg2000/renewables.dyr"), &DyrOptions::default()).unwrap();
    let n = renewables.records.len();
    dyr.append(renewables);
    dyr.check_against(&net).unwrap();
    assert_eq!(n, 3 * 98, "one REGCA1 + REEC + REPCA1 set per unit without a machine model");
    Some(build(&net, &dyr, SimOptions::default()).unwrap())
}

#[test]
fn no_disturbance_run_with_renewables_stays_flat_for_20_s() {
    let Some(mut sim) = activsg2000_with_renewables() else { return };
    let r = &sim.init_report;
    assert!(r.network_mismatch_pu < 1e-8, "t = 0 mismatch {}", r.network_mismatch_pu);
    // Every in-service generator now has a model: none left as a constant source.
    assert!(r.unmodelled_generators.is_empty(), "{:?}", r.unmodelled_generators);
    assert!(r.unresolved_violations.is_empty(), "{:?}", r.unresolved_violations);
    let worst_dx = sim.state_derivatives().unwrap().into_iter().map(|d| d.dxdt.abs()).fold(0.0, f64::max);
    assert!(worst_dx < 1e-8, "largest initial derivative {worst_dx}");

    let v0: Vec<f64> = sim.bus_voltages().iter().map(|v| v.norm()).collect();
    let mut worst: f64 = 0.0;
    sim.run_until(20.0, |s| {
        for (a, b) in s.bus_voltages().iter().zip(&v0) {
            worst = worst.max((a.norm() - b).abs());
        }
    })
    .unwrap();
    println!("ACTIVSg2000 with renewables, flat run: max |V - V0| over all buses and 20 s = {worst:.2e} pu");
    // Issue 16 acceptance: 1e-4 pu.
    assert!(worst < 1e-4, "drift {worst}");
}
