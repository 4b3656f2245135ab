//! The study's IEEE 9-bus system in the time domain: a flat run stays flat, and the study's
//! reactive-load step behaves as the study describes.

use crate::common;

use gridsim::dynamics::events::{Event, EventKind};
use gridsim::dynamics::{build, SimOptions, Simulation};
use gridsim::io::dyr::{read_dyr, DyrOptions};
use gridsim::io::raw::read_raw;

fn ieee9() -> Simulation {
    let root = common::repo_root();
    let net = read_raw(&root.join("cases/ieee9/ieee9.raw")).unwrap();
    let dyr = read_dyr(&root.join("cases/ieee9/ieee9.dyr"), &DyrOptions::default()).unwrap();
    dyr.check_against(&net).unwrap();
    build(&net, &dyr, SimOptions::default()).unwrap()
}

/// The largest change of any bus voltage magnitude from its t = 0 value over a run to `t_end`.
fn max_voltage_drift(sim: &mut Simulation, t_end: f64) -> f64 {
    let v0: Vec<f64> = sim.bus_voltages().iter().map(|v| v.norm()).collect();
    let mut worst: f64 = 0.0;
    sim.run_until(t_end, |s| {
        for (a, b) in s.bus_voltages().iter().zip(&v0) {
            worst = worst.max((a.norm() - b).abs());
        }
    })
    .unwrap();
    worst
}

fn vm(sim: &Simulation, bus: u32) -> f64 {
    sim.bus_voltages()[sim.network().bus_index(bus).unwrap()].norm()
}

#[test]
fn no_disturbance_run_stays_flat_for_20_s() {
    let mut sim = ieee9();
    assert!(sim.init_report.limit_violations.is_empty(), "{:?}", sim.init_report.limit_violations);
    assert!(sim.init_report.network_mismatch_pu < 1e-8, "t=0 mismatch {}", sim.init_report.network_mismatch_pu);
    let worst = max_voltage_drift(&mut sim, 20.0);
    println!("9-bus flat run: max |V - V0| over 20 s = {worst:.2e} pu");
    assert!(worst < 1e-5, "drift {worst}");
}

#[test]
fn reactive_load_step_sags_buses_5_and_8_and_vref_raises_them() {
    // The study's episode: 5 s undisturbed, +90 Mvar at bus 5, then 50 s.
    let step = [Event { time: 5.0, kind: EventKind::ChangeLoad { bus: 5, id: None, delta_p_mw: 0.0, delta_q_mvar: 90.0 } }];
    let mut open_loop = ieee9();
    open_loop.schedule(&step);
    open_loop.run_until(55.0, |_| {}).unwrap();
    let (v5, v8) = (vm(&open_loop, 5), vm(&open_loop, 8));
    println!("9-bus +90 Mvar at bus 5, no control: V5 = {v5:.4}, V8 = {v8:.4} pu at 55 s");
    // Bus 5 leaves the 0.98-1.02 band and stays out. Bus 8, two buses away behind generator 2's
    // AVR, sags much less (the study reports it below 0.98 too; with the standard WSCC data and
    // IEEET1 KA = 20 it is not): it must still sag.
    assert!(v5 < 0.98, "V5 {v5} should end below the 0.98 pu band");
    let v8_0 = 1.0159;
    assert!(v8 < v8_0 - 0.01, "V8 should sag: {v8}");

    let mut controlled = ieee9();
    controlled.schedule(&step);
    controlled.run_until(6.0, |_| {}).unwrap();
    for bus in [2, 3] {
        let vref = controlled.unit_signals(bus, "1").unwrap().vref;
        controlled.apply(&EventKind::SetVref { bus, id: "1".into(), value: vref + 0.05 }).unwrap();
    }
    controlled.run_until(55.0, |_| {}).unwrap();
    let (c5, c8) = (vm(&controlled, 5), vm(&controlled, 8));
    println!("with Vref of gens 2 and 3 raised by 0.05 pu at 6 s: V5 = {c5:.4}, V8 = {c8:.4} pu");
    assert!(c5 > v5 + 0.01 && c8 > v8 + 0.005, "Vref steps should raise V5 ({v5} -> {c5}) and V8 ({v8} -> {c8})");
}

/// A stabilizer record whose input the engine has no equations for (IEEEST MODE 6, the
/// derivative of bus voltage) is refused when the simulation is built, naming the model, the
/// file and the unit; not run without its stabilizer.
#[test]
fn a_stabilizer_with_an_unsupported_input_is_refused_naming_it() {
    use gridsim::dynamics::SimError;
    use gridsim::io::dyr::parse_dyr;
    let root = common::repo_root();
    let net = read_raw(&root.join("cases/ieee9/ieee9.raw")).unwrap();
    let text = std::fs::read_to_string(root.join("cases/ieee9/ieee9.dyr")).unwrap()
        + "  2 'IEEEST' 1  6  0  1.013  0.013  0  0  1.013  0.113  0  0.02  0  0  1.65  1.65  3  0.1  -0.1  0  0  /\n";
    let dyr = parse_dyr(&text, "mode6.dyr", &DyrOptions::default()).unwrap();
    dyr.check_against(&net).unwrap();
    let supported = parse_dyr(&text.replace("'IEEEST' 1  6", "'IEEEST' 1  1"), "mode1.dyr", &DyrOptions::default()).unwrap();
    assert!(build(&net, &supported, SimOptions::default()).is_ok(), "the same record with MODE 1 runs");
    match build(&net, &dyr, SimOptions::default()) {
        Err(e @ SimError::UnsupportedModel { model: "IEEEST", bus: 2, .. }) => {
            let text = e.to_string();
            assert!(text.contains("mode6.dyr") && text.contains("IEEEST"), "{text}");
        }
        Err(e) => panic!("another error: {e}"),
        Ok(_) => panic!("built a simulation with an IEEEST of MODE 6"),
    }
}

/// An exciter whose equilibrium lies outside its regulator limits (gen 2's IEEET1 with VRMAX
/// = 1.5, below its initial VR): with the default policy the violated bound is moved out to the
/// initial value, and the case then starts in equilibrium, so a run without a disturbance stays
/// flat. (The step must use the widened bound everywhere: in the limited lag as in the state
/// clamp.)
#[test]
fn a_widened_initial_limit_holds_in_the_step_and_the_run_stays_flat() {
    use gridsim::io::dyr::parse_dyr;
    let root = common::repo_root();
    let net = read_raw(&root.join("cases/ieee9/ieee9.raw")).unwrap();
    let original = std::fs::read_to_string(root.join("cases/ieee9/ieee9.dyr")).unwrap();
    let record = "     2 'IEEET1' 1    0.0000       20.000       0.20000       5.0000";
    assert_eq!(original.matches(record).count(), 1);
    let text = original.replace(record, "     2 'IEEET1' 1    0.0000       20.000       0.20000       1.5000");
    let dyr = parse_dyr(&text, "vrmax.dyr", &DyrOptions::default()).unwrap();
    let mut sim = build(&net, &dyr, SimOptions::default()).unwrap();
    let violations = &sim.init_report.limit_violations;
    assert!(violations.iter().any(|(bus, _, model, _)| *bus == 2 && *model == "IEEET1"), "{violations:?}");
    assert!(sim.init_report.unresolved_violations.is_empty(), "{:?}", sim.init_report.unresolved_violations);
    let worst = max_voltage_drift(&mut sim, 10.0);
    println!("9-bus with gen 2's VRMAX widened at init: max |V - V0| over 10 s = {worst:.2e} pu");
    assert!(worst < 1e-5, "drift {worst}");
}
